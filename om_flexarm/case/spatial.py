"""Spatial case files (``[model] kind = "spatial"``): a 3-D arm of 12-DOF beams (om_flexarm.model.spatial).

The [[links]] and [model] tables take the keys of ``SCHEMA["spatial links"]`` and ``SCHEMA["spatial model"]``
(joint axes, offsets and rotations, sections, mode counts per family, tip bodies with inertia tensors, base
mounting, gravity as a 3-vector); every other table ([trajectory], [[tasks]], [simulation], [constraints],
[design], [actuators]) is the planar one.  :class:`SpatialCase` is a :class:`~om_flexarm.case.Case`:
``arm(D)`` gives the spatial :class:`~om_flexarm.model.spatial.arm.Arm`, ``simulate(D)`` its response, in
which the constrained stress is the von Mises equivalent stress ``sqrt(sigma^2 + 3 tau^2)`` at every ring
point of both nodes of every element (``equivalent_stress_Pa``) and the deviation the norm of the 3-D vector.

Trajectories: the joint-space kinds (``joint_cycloidal``, ``joint_waypoints``) for any number of joints; the
Cartesian kinds only for a planar chain (two links, joint axes along the base z, no joint offsets or offset
rotations, no end-effector offset), whose plane is the base frame's x-y plane.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..model.arm import STANDARD_GRAVITY
from ..model.spatial import arm as sa
from ..model.spatial.dynamics import axis_rotation
from ..model.spatial.nodal import NodalLink, NodalRecovery
from ..model.spatial.recovery import SpatialResponse
from ..model.spatial.sections import CircularTube, RectangularTube
from ..model.spatial.simulate import SCIPY_METHODS
from ..model.spatial.simulate import SimulationOptions as SpatialSimulationOptions
from ..model.spatial.simulate import SimulationError as SpatialSimulationError
from ..model.spatial.simulate import simulate as spatial_simulate
from ..model.integration import SimulationError, SimulationOptions
from ..model.recovery import VALIDITY_LIMIT, require_small_deformation
from ..model.trajectory import UnreachablePathError
from .case import (ActuatorsCase, Case, ConstraintsCase, DesignCase, TrajectoryCase, _check_trajectory, _tasks,
                   checked_top_and_links)
from .schema import SCHEMA, CaseError, check_table

SPATIAL_INTEGRATORS = ("rk4",) + SCIPY_METHODS
# the spatial core's defaults where they differ from the schema's (planar) ones: its only fixed-step integrator
SPATIAL_SIMULATION_DEFAULTS = {"integrator": "rk4", "max_step_s": 1e-4}


@dataclass(frozen=True)
class SpatialLinkCase:
    length_m: float
    n_elements: int
    youngs_modulus_Pa: float
    density_kg_m3: float
    poisson_ratio: float
    section: str
    outer_diameters_m: tuple
    wall_ratio: float
    aspect_ratio: float
    n_ring: int
    joint_axis: tuple
    joint_offset_m: tuple
    joint_offset_axis: tuple
    joint_offset_angle_deg: float
    bending_z_modes: int
    bending_y_modes: int
    axial_modes: int
    torsion_modes: int
    modes_include_attached: bool
    tip_mass_kg: float
    tip_inertia_kg_m2: tuple
    tip_offset_m: tuple

    @property
    def shear_modulus_Pa(self) -> float:
        return self.youngs_modulus_Pa / (2.0 * (1.0 + self.poisson_ratio))

    def section_of(self, D: float):
        """The section of outer dimension ``D`` (m): tube diameter or rectangle height."""
        if self.section == "tube":
            return CircularTube(float(D), self.wall_ratio, self.n_ring)
        return RectangularTube(self.aspect_ratio * D, float(D), self.wall_ratio * D)

    @property
    def area_factor(self) -> float:
        """A / D^2 of the section (every section kind scales with D)."""
        return self.section_of(1.0).section().area_m2

    @property
    def joint_rotation(self) -> np.ndarray:
        return axis_rotation(_unit(self.joint_offset_axis), math.radians(self.joint_offset_angle_deg))


@dataclass(frozen=True)
class SpatialModelCase:
    kind: str
    gravity_m_s2: tuple
    base_position_m: tuple
    base_axis: tuple
    base_angle_deg: float
    end_effector_offset_m: tuple
    geometric_stiffening: bool
    rayleigh_alpha_1_s: float
    rayleigh_beta_s: float

    @property
    def base_rotation(self) -> np.ndarray:
        return axis_rotation(_unit(self.base_axis), math.radians(self.base_angle_deg))


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


@dataclass
class SpatialCaseResponse(SpatialResponse):
    """A spatial case's response: the core's :class:`SpatialResponse` with the weight and the summary of the
    planar ``Response`` (``max_abs_stress_Pa`` there is the largest von Mises equivalent stress)."""

    weight_N: float = 0.0
    link_lengths_m: tuple = ()

    @property
    def deformation_ratio(self) -> float:
        """The largest elastic deformation over the task: max over links, nodes and time of the nodal
        displacement (3-D) over its link's length, and of the nodal rotations (rad)."""
        worst = 0.0
        for d, length in zip(self.nodal_displacements, self.link_lengths_m):
            worst = max(worst, float(np.max(np.linalg.norm(d[..., :3], axis=-1))) / length,
                        float(np.max(np.abs(d[..., 3:]))))
        return worst

    def check_validity(self, limit: float = VALIDITY_LIMIT) -> "SpatialCaseResponse":
        """This response, or :class:`ValidityError` beyond the small-deformation range (as the planar one)."""
        return require_small_deformation(self, limit)

    @property
    def time_of_max_deviation_s(self) -> float:
        return float(self.t_s[int(np.argmax(self.deviation_m))])

    @property
    def max_abs_stress_Pa(self) -> float:
        return float(np.max(self.equivalent_stress_Pa))

    @property
    def critical_stress_point(self) -> str:
        j = int(np.argmax(self.equivalent_stress_Pa)) % self.equivalent_stress_Pa.shape[1]
        return self.stress_labels[j]

    def summary(self) -> dict:
        return {"weight_N": self.weight_N, "max_deviation_m": self.max_deviation_m,
                "time_of_max_deviation_s": self.time_of_max_deviation_s,
                "max_abs_stress_Pa": self.max_abs_stress_Pa, "critical_stress_point": self.critical_stress_point,
                "max_abs_normal_stress_Pa": float(np.max(np.abs(self.stress_Pa))),
                "max_shear_stress_Pa": float(np.max(self.shear_Pa)),
                "max_abs_torque_Nm": [float(v) for v in np.max(np.abs(self.torques_Nm), axis=0)],
                "frequencies_hz": [[float(f) for f in link] for link in self.frequencies_hz],
                "n_time_points": int(len(self.t_s)), "rhs_evaluations": self.rhs_evaluations, "wall_s": self.wall_s}


@dataclass(frozen=True)
class SpatialCase(Case):
    """A validated spatial case; ``links`` are :class:`SpatialLinkCase`, ``model`` a :class:`SpatialModelCase`."""

    @property
    def is_spatial(self) -> bool:
        return True

    @property
    def segments(self) -> list[np.ndarray]:
        """Index into D of every element's design variable, per link."""
        out, start = [], 0
        for link in self.links:
            n_d = len(link.outer_diameters_m)
            out.append(start + np.repeat(np.arange(n_d), link.n_elements // n_d))
            start += n_d
        return out

    def arm(self, diameters_m=None) -> sa.Arm:
        diameters = self.split_diameters(self.initial_diameters_m if diameters_m is None else diameters_m)
        links, joints = [], []
        for link, d in zip(self.links, diameters):
            per = link.n_elements // len(d)
            sections = tuple(link.section_of(float(di)) for di in d for _ in range(per))
            tip = sa.TipBody(link.tip_mass_kg, np.array(link.tip_inertia_kg_m2), np.array(link.tip_offset_m))
            links.append(sa.Link(link.length_m, sections, link.youngs_modulus_Pa, link.shear_modulus_Pa,
                                 link.density_kg_m3, tip, n_bending_z=link.bending_z_modes,
                                 n_bending_y=link.bending_y_modes, n_axial=link.axial_modes,
                                 n_torsion=link.torsion_modes, modes_include_attached=link.modes_include_attached))
            joints.append(sa.Joint(np.array(link.joint_axis), np.array(link.joint_offset_m), link.joint_rotation))
        m = self.model
        return sa.Arm(tuple(links), tuple(joints), base_position_m=np.array(m.base_position_m),
                      base_rotation=m.base_rotation, gravity_m_s2=np.array(m.gravity_m_s2),
                      geometric_stiffening=m.geometric_stiffening, rayleigh_alpha_1_s=m.rayleigh_alpha_1_s,
                      rayleigh_beta_s=m.rayleigh_beta_s, end_effector_offset_m=np.array(m.end_effector_offset_m))

    @property
    def spatial_options(self) -> SpatialSimulationOptions:
        s = self.simulation
        return SpatialSimulationOptions(**{f.name: getattr(s, f.name) for f in fields(SpatialSimulationOptions)})

    def simulate(self, diameters_m=None) -> SpatialCaseResponse:
        """The spatial simulation of the case's (first) task (core: :func:`om_flexarm.model.spatial.simulate`);
        a failure of the integration is raised as :class:`om_flexarm.SimulationError`."""
        arm = self.arm(diameters_m)
        try:
            r = spatial_simulate(arm, self.make_trajectory(), self.spatial_options)
        except SpatialSimulationError as exc:
            raise SimulationError(str(exc)) from exc
        return SpatialCaseResponse(**{f.name: getattr(r, f.name) for f in fields(SpatialResponse)},
                                   weight_N=arm.structural_mass_kg * STANDARD_GRAVITY,
                                   link_lengths_m=tuple(link.length_m for link in self.links))

    def weight_N(self, diameters_m=None) -> float:
        d = self.initial_diameters_m if diameters_m is None else np.asarray(diameters_m, dtype=float)
        return float(STANDARD_GRAVITY * sum(
            link.density_kg_m3 * link.area_factor * link.length_m / link.n_elements * np.sum(d[seg] ** 2)
            for link, seg in zip(self.links, self.segments)))

    def nodal_recovery(self) -> NodalRecovery:
        """The nodal-displacement recovery of this arm (stresses scale with each segment's D)."""
        links = []
        for link, seg in zip(self.links, self.segments):
            unit = link.section_of(1.0).section()
            links.append(NodalLink(link.length_m, link.n_elements, link.youngs_modulus_Pa, link.shear_modulus_Pa,
                                   np.array(unit.points_y_m), np.array(unit.points_z_m), unit.torsion_shear_radius_m,
                                   unit.point_labels, seg, _unit(link.joint_axis), np.array(link.joint_offset_m),
                                   link.joint_rotation))
        m = self.model
        return NodalRecovery(links, np.array(m.base_position_m), m.base_rotation, np.array(m.end_effector_offset_m))

    @property
    def stress_labels(self) -> tuple[str, ...]:
        out = []
        for k, link in enumerate(self.links):
            names = link.section_of(1.0).section().point_labels
            out += [f"L{k + 1}E{e + 1}N{e + end}-{p}" for e in range(link.n_elements) for end in range(2)
                    for p in names]
        return tuple(out)

    @property
    def n_nodal_dofs(self) -> int:
        return sum(6 * (link.n_elements + 1) for link in self.links)

    @property
    def is_planar_chain(self) -> bool:
        """Two links turning about the base z axis with no offsets: the Cartesian trajectories apply."""
        return len(self.links) == 2 and not any(self.model.end_effector_offset_m) and all(
            np.allclose(_unit(link.joint_axis), [0, 0, 1]) and not any(link.joint_offset_m)
            and link.joint_offset_angle_deg == 0.0 for link in self.links)


def _check_link(link: SpatialLinkCase, where: str, source: str) -> None:
    def fail(key, expected, got):
        raise CaseError(f"{source}: {where}.{key}: expected {expected}, got {got}")

    n_d, n_el = len(link.outer_diameters_m), link.n_elements
    if n_d == 0 or n_el % n_d:
        fail("n_elements", f"a multiple of the number of diameters ({n_d})", n_el)
    for key, per in (("bending_z_modes", 2), ("bending_y_modes", 2), ("axial_modes", 1), ("torsion_modes", 1)):
        if getattr(link, key) > per * n_el:
            fail(key, f"at most {per * n_el} ({per} per element)", getattr(link, key))
    for key in ("joint_axis", "joint_offset_axis"):
        if not np.linalg.norm(getattr(link, key)) > 0:
            fail(key, "a non-zero vector", list(getattr(link, key)))
    if link.n_ring % 2:
        fail("n_ring", "an even number of ring points", link.n_ring)
    if link.section == "rectangular" and not 2.0 * link.wall_ratio < min(link.aspect_ratio, 1.0):
        fail("wall_ratio", f"less than half the smaller side over D ({0.5 * min(link.aspect_ratio, 1.0):g})",
             f"{link.wall_ratio:g}")
    J = np.array(link.tip_inertia_kg_m2)
    scale = max(1.0, float(np.abs(J).max())) if J.size else 1.0
    if J.shape != (3, 3) or not np.allclose(J, J.T, rtol=0, atol=1e-14 * scale) \
            or np.linalg.eigvalsh(0.5 * (J + J.T)).min() < -1e-14 * scale:
        fail("tip_inertia_kg_m2", "a symmetric positive semi-definite 3x3 tensor", [list(r) for r in link.tip_inertia_kg_m2])


def spatial_case_from_dict(data: dict, source: str = "<case>") -> SpatialCase:
    """Validate a parsed spatial case document (``[model] kind = "spatial"``) and build the :class:`SpatialCase`."""
    top, tables = checked_top_and_links(data, "spatial links", source)
    links = []
    for where, values in tables:
        values["tip_inertia_kg_m2"] = tuple(tuple(row) for row in values["tip_inertia_kg_m2"])
        link = SpatialLinkCase(**values)
        _check_link(link, where, source)
        links.append(link)
    n = len(links)
    model = SpatialModelCase(**check_table(data["model"], SCHEMA["spatial model"], "model", source))
    if not np.linalg.norm(model.base_axis) > 0:
        raise CaseError(f"{source}: model.base_axis: expected a non-zero vector, got {list(model.base_axis)}")
    tasks = _tasks(data, n, source)
    sections = {}
    for name in ("trajectory", "simulation", "constraints", "design", "actuators"):
        if name == "trajectory" and name not in data:
            if tasks:
                continue
            raise CaseError(f"{source}: trajectory: missing table, expected [trajectory] (or [[tasks]])")
        sections[name] = check_table(data.get(name, {}), SCHEMA[name], name, source)
    tr = TrajectoryCase(**sections["trajectory"]) if "trajectory" in sections else tasks[0].trajectory
    if "trajectory" in sections:
        _check_trajectory(tr, n, source, "trajectory")
    actuators = ActuatorsCase(**sections["actuators"])
    for key in ("peak_torque_Nm", "rms_torque_Nm"):
        if getattr(actuators, key) and len(getattr(actuators, key)) != n:
            raise CaseError(f"{source}: actuators.{key}: expected {n} values (one per joint, 0 for no limit), "
                            f"got {len(getattr(actuators, key))}")
    design = DesignCase(**sections["design"])
    if design.lower_m > design.upper_m:
        raise CaseError(f"{source}: design.lower_m: expected <= design.upper_m ({design.upper_m:g}), "
                        f"got {design.lower_m:g}")
    sim = sections["simulation"]
    given = data.get("simulation", {})
    sim.update({key: value for key, value in SPATIAL_SIMULATION_DEFAULTS.items() if key not in given})
    if sim["integrator"] not in SPATIAL_INTEGRATORS:
        raise CaseError(f"{source}: simulation.integrator: expected one of {', '.join(SPATIAL_INTEGRATORS)} for a "
                        f"spatial case, got {sim['integrator']!r}")
    case = SpatialCase(name=top["name"], description=top["description"], links=tuple(links), trajectory=tr,
                       model=model, simulation=SimulationOptions(**sim),
                       constraints=ConstraintsCase(**sections["constraints"]), design=design, source=source,
                       tasks=tasks, actuators=actuators)
    for k, link in enumerate(links, start=1):
        for d in link.outer_diameters_m:
            if not design.lower_m <= d <= design.upper_m:
                raise CaseError(f"{source}: links.{k}.outer_diameters_m: expected values within the design bounds "
                                f"[{design.lower_m:g}, {design.upper_m:g}] m, got {d:g}")
    if sum(l.bending_z_modes + l.bending_y_modes + l.axial_modes + l.torsion_modes for l in links) == 0:
        raise CaseError(f"{source}: links.*.bending_z_modes: expected at least one elastic mode in the arm, got none")
    for k, task in enumerate(case.task_list):
        where = f"tasks.{k + 1}" if tasks else "trajectory"
        if task.trajectory.kind.startswith("cartesian") and not case.is_planar_chain:
            raise CaseError(f"{source}: {where}.kind: expected 'joint_cycloidal' or 'joint_waypoints' for a spatial "
                            f"arm that is not a planar two-link chain (joint axes along z, no offsets), got "
                            f"{task.trajectory.kind!r}")
        try:
            case.for_task(k).make_trajectory()
        except UnreachablePathError as exc:
            raise CaseError(f"{source}: {where}: {exc}") from None
    return case
