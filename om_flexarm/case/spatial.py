"""Spatial case files (``[model] kind = "spatial"``): a 3-D arm of 12-DOF beams (om_flexarm.model.spatial).

The [[links]] and [model] tables take the keys of ``SCHEMA["spatial links"]`` and ``SCHEMA["spatial model"]``
(joint axes, offsets and rotations, sections, mode counts per family, tip bodies with inertia tensors, base
mounting, gravity as a 3-vector); every other table ([trajectory], [[tasks]], [simulation], [constraints],
[design], [actuators]) is the planar one.  :class:`SpatialCase` is a :class:`~om_flexarm.case.Case`:
``arm(D)`` gives the spatial :class:`~om_flexarm.model.spatial.arm.Arm`, ``simulate(D)`` its response, in
which the constrained stress is the von Mises equivalent stress ``sqrt(sigma^2 + 3 tau^2)`` at every ring
point of both nodes of every element (``equivalent_stress_Pa``) and the deviation the norm of the 3-D vector.

Sections: 'tube' and 'rectangular' are designed, 'given' (properties and stress points given) is fixed.  The
design vector is the outer dimension D of every designed segment (D11, D12, D21, ...), then with ``[design]
wall = "free"`` ([design] keys ``SCHEMA["spatial design"]``) the wall thickness t of each in the same order
(t11, t12, ...); a given link has no entry (:meth:`SpatialCase.split_design`).

Rigid links (``rigid = true``, keys ``SCHEMA["spatial rigid links"]``): a rigid body (mass, centre of mass and
inertia tensor in the link's axes) of any length, zero included, between two joints; no modes, no design
variables, no stress points, no nodes but its joint's (6 zero nodal displacements in the nodal recovery).

Joint drives and control, as in a planar case (docs/joints.md): the [[links]] keys ``joint_stiffness_Nm_rad``,
``joint_damping_Nms_rad``, ``rotor_inertia_kg_m2``, ``gear_ratio`` (a rigid link's too), ``[simulation] driving``
(``prescribed``, ``torque``, ``closed-loop``) and ``[control]``, checked by the planar rules (one line naming
the key); input shaping (``trajectory.shaping``) tuned to the spatial core's linearisation at the final pose.

Trajectories: the joint-space kinds (``joint_cycloidal``, ``joint_waypoints``) for any number of joints; the
Cartesian kinds only for a planar chain (two links, joint axes along the base z, no joint offsets or offset
rotations, no end-effector offset), whose plane is the base frame's x-y plane.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..model.arm import STANDARD_GRAVITY
from ..model.spatial import arm as sa
from ..model.spatial.dynamics import axis_rotation
from ..model.spatial.nodal import NodalLink, NodalRecovery
from ..model.spatial.sections import CircularTube, GivenSection, RectangularTube, SectionArrays
from ..model.integration import FIXED_STEP, SCIPY_METHODS, SimulationOptions
from ..model.trajectory import UnreachablePathError
from .case import (Case, ConstraintsCase, DesignCase, DutyCase, JointDriveCase, TrajectoryCase, _check_trajectory,
                   _control, _tasks, check_compiled_only, check_fatigue_materials, check_initial_diameters,
                   checked_actuators, checked_design, checked_tables, material_allowable, settle_simulation,
                   with_drives, with_materials)
from .kind import SPATIAL, ModelKind, SpatialCaseResponse  # noqa: F401  (SpatialCaseResponse: importable here)
from .schema import JOINT_DRIVE_KEYS, SCHEMA, CaseError, check_table, short_repr

SPATIAL_INTEGRATORS = FIXED_STEP + SCIPY_METHODS
# the spatial core's defaults where they differ from the schema's (planar) ones: esdirk4 at 0.5 ms, the step at
# which both spatial examples stay within 3e-4 of rk4 at 25 us (tests/test_spatial_integrators.py; at the
# schema's 2.5 ms the SCARA's torques are off by 1.1e-2: its first bending modes, 84 and 116 Hz, get five steps
# a period); an integrator named without a step: esdirk4 the same 0.5 ms, the trapezoidal rule the schema's step,
# rk4 and SciPy's (as before issue 21) 0.1 ms
SPATIAL_SIMULATION_DEFAULTS = {"integrator": "esdirk4", "max_step_s": 5e-4}
SPATIAL_DEFAULT_STEP_S = {"esdirk4": 5e-4, "trapezoidal": None}     # any other integrator: 1e-4


@dataclass(frozen=True)
class SpatialLinkCase(JointDriveCase):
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
    area_m2: float = 0.0
    Iy_m4: float = 0.0
    Iz_m4: float = 0.0
    J_m4: float = 0.0
    torsion_shear_radius_m: float = 0.0
    stress_points_m: tuple = ()
    stress_point_labels: tuple = ()
    material: str = ""
    basis: str = "static-corrected"    # the schema default; or "clamped-free" (om_flexarm.model.modes)
    rigid: bool = False                # a rigid body (SCHEMA["spatial rigid links"]): the three fields below
    mass_kg: float = 0.0
    center_of_mass_m: tuple = (0.0, 0.0, 0.0)
    inertia_kg_m2: tuple = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    @property
    def shear_modulus_Pa(self) -> float:
        return self.youngs_modulus_Pa / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def is_designed(self) -> bool:
        """A tube or rectangular link, sized by the design; a 'given' section and a rigid link are fixed."""
        return self.section in ("tube", "rectangular") and not self.rigid

    def rigid_link(self, tip_mass_kg: float = 0.0) -> sa.RigidLink:
        """The model's rigid link of a ``rigid = true`` link; ``tip_mass_kg``: a point mass at its far end (the
        next joint's drive with [drives]) added to its body."""
        m0, c0, J0 = self.mass_kg, np.array(self.center_of_mass_m, dtype=float), np.array(self.inertia_kg_m2)
        m = m0 + tip_mass_kg
        if tip_mass_kg > 0.0:
            tip = np.array([self.length_m, 0.0, 0.0])
            c = (m0 * c0 + tip_mass_kg * tip) / m
            J0 = J0 + sum(mi * (r @ r * np.eye(3) - np.outer(r, r)) for mi, r in ((m0, c0 - c), (tip_mass_kg, tip - c)))
            c0 = c
        return sa.RigidLink(self.length_m, sa.TipBody(m, J0, c0))

    def section_of(self, D: float = 1.0, t: float | None = None):
        """The section of outer dimension ``D`` (m: tube diameter or rectangle height) and wall thickness ``t``
        (m; None: ``wall_ratio D``); a given section whatever D and t."""
        if self.section == "given":
            return self.given_section()
        if self.section == "tube":
            return CircularTube(float(D), self.wall_ratio if t is None else float(t) / float(D), self.n_ring)
        return RectangularTube(self.aspect_ratio * D, float(D), self.wall_ratio * D if t is None else float(t))

    def given_section(self) -> GivenSection:
        labels = self.stress_point_labels or tuple(f"p{i + 1}" for i in range(len(self.stress_points_m)))
        return GivenSection(self.area_m2, self.Iy_m4, self.Iz_m4, self.J_m4, self.torsion_shear_radius_m,
                            tuple((label, y, z) for label, (y, z) in zip(labels, self.stress_points_m)))

    @property
    def point_labels(self) -> tuple[str, ...]:
        return () if self.rigid else self.section_of().section().point_labels

    @property
    def area_factor(self) -> float:
        """A / D^2 of the section at the fixed wall ratio (tube and rectangular sections scale with D)."""
        return self.section_of(1.0).section().area_m2

    @property
    def side_factor(self) -> float:
        """The smaller outer side over D: 1 for a tube, min(1, aspect_ratio) for a rectangle."""
        return 1.0 if self.section == "tube" else min(1.0, self.aspect_ratio)

    def free_wall_area(self, D, t):
        """Area A(D, t) with a free wall and its partials (dA/dD, dA/dt); complex-safe.  Tube: pi t (D - t);
        rectangle (b = aspect_ratio D, h = D): b h - (b - 2t)(h - 2t) = 2 t (b + h) - 4 t^2."""
        if self.section == "tube":
            return np.pi * t * (D - t), np.pi * t, np.pi * (D - 2.0 * t)
        s = 1.0 + self.aspect_ratio
        return 2.0 * t * s * D - 4.0 * t**2, 2.0 * s * t, 2.0 * s * D - 8.0 * t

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


@dataclass(frozen=True)
class SpatialDesignCase(DesignCase):
    """[design] of a spatial case: the outer dimensions' bounds and the wall mode (``SCHEMA["spatial design"]``)."""

    wall: str = "ratio"
    wall_lower_m: float = 0.0005
    wall_upper_m: float = 0.05
    max_wall_ratio: float = 0.4


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class SpatialCase(Case):
    """A validated spatial case; ``links`` are :class:`SpatialLinkCase`, ``model`` a :class:`SpatialModelCase`."""

    @property
    def kind(self) -> ModelKind:
        """The spatial model kind (:data:`om_flexarm.case.kind.SPATIAL`)."""
        return SPATIAL

    # ------------------------------------------------------------------ the design vector
    # x = [D of every designed segment, link by link (D11, D12, D21, ...)] then, with [design] wall = "free",
    # [t of the same segments in the same order (t11, t12, t21, ...)].  A 'given' link has no entry.
    @property
    def wall_free(self) -> bool:
        """[design] wall = "free": every designed segment's wall thickness is a design variable too."""
        return self.design.wall == "free"

    @property
    def n_outer_dimensions(self) -> int:
        return sum(len(link.outer_diameters_m) for link in self.links)

    @property
    def n_design_variables(self) -> int:
        return self.n_outer_dimensions * (2 if self.wall_free else 1)

    @property
    def initial_diameters_m(self) -> np.ndarray:
        """The initial design vector (m): the outer dimensions, then (free walls) t = wall_ratio D."""
        d = [np.asarray(link.outer_diameters_m, dtype=float) for link in self.links]
        if self.wall_free:
            d += [link.wall_ratio * np.asarray(link.outer_diameters_m, dtype=float) for link in self.links]
        return np.concatenate(d)

    @property
    def design_labels(self) -> tuple[str, ...]:
        names = ("D", "t") if self.wall_free else ("D",)
        return tuple(f"{name}{k + 1}{i + 1}" for name in names for k, link in enumerate(self.links)
                     for i in range(len(link.outer_diameters_m)))

    @property
    def design_bounds_m(self):
        """(lower, upper) of the design vector, m: floats for outer dimensions only, arrays with free walls."""
        d = self.design
        if not self.wall_free:
            return d.lower_m, d.upper_m
        n = self.n_outer_dimensions
        return (np.concatenate([np.full(n, d.lower_m), np.full(n, d.wall_lower_m)]),
                np.concatenate([np.full(n, d.upper_m), np.full(n, d.wall_upper_m)]))

    @property
    def segments(self) -> list[np.ndarray]:
        """Index into the design vector of every element's outer dimension D, per link (empty: 'given')."""
        out, start = [], 0
        for link in self.links:
            n_d = len(link.outer_diameters_m)
            out.append(start + np.repeat(np.arange(n_d), link.n_elements // n_d) if n_d else
                       np.zeros(0, dtype=int))
            start += n_d
        return out

    @property
    def wall_segments(self) -> list:
        """Index into the design vector of every element's wall thickness t, per link (None: not a variable)."""
        n = self.n_outer_dimensions
        return [n + seg if self.wall_free and link.is_designed else None
                for link, seg in zip(self.links, self.segments)]

    def split_design(self, x) -> list[tuple]:
        """The design vector (m) per link: ``(D, t)`` arrays of its segments (``t`` None at the fixed wall ratio;
        both empty for a 'given' link).  A wrong count, bounds outside the schema's or a wall of half the
        smaller side or more is a one-line CaseError."""
        d = self.design_vector(x, f"design values in m ({', '.join(self.design_labels)})")
        n = self.n_outer_dimensions
        outer, walls = d[:n], d[n:]
        self.check_outer_diameters(outer)
        out, start = [], 0
        for link in self.links:
            k = len(link.outer_diameters_m)
            D = outer[start:start + k]
            t = walls[start:start + k] if self.wall_free else None
            if t is not None and (not np.all(np.isfinite(t)) or np.any(t <= 0)
                                  or np.any(2.0 * t >= link.side_factor * D)):
                raise CaseError(f"{self.source}: diameters: expected wall thicknesses t in m, 0 < t < half the "
                                f"smaller outer side, got t = {short_repr(t.tolist())} for D = "
                                f"{short_repr(D.tolist())}")
            out.append((D, t))
            start += k
        return out

    def split_diameters(self, diameters_m) -> list[np.ndarray]:
        """The outer dimensions D per link (checked as :meth:`split_design`)."""
        return [D for D, _ in self.split_design(diameters_m)]

    def section_tangents(self, diameters_m=None) -> list:
        """The derivative of every link's section arrays with respect to each design variable (in the order of
        :attr:`design_labels`), for :func:`~om_flexarm.model.spatial.sensitivity.simulate_with_sensitivities`.

        Every section kind here is homogeneous in its outer dimension D (wall, width and stress points scale
        with it), so a property of degree p in length (A: 2, I_y, I_z, J, I_p: 4, the shear radius and the
        stress points: 1) has the exact derivative p * value / D.  A 'given' link has no design variable (zero
        derivatives); free walls break the homogeneity and are refused (a CaseError)."""
        if self.wall_free:
            raise CaseError(f"{self.source}: design.wall: exact derivatives need the fixed wall ratio ('ratio'), "
                            "got 'free'")
        d = self.initial_diameters_m if diameters_m is None else np.asarray(diameters_m, dtype=float)
        arrays = [None if link.rigid else link.section_arrays for link in self.arm(d).links]
        degree = {"A": 2, "Iy": 4, "Iz": 4, "J": 4, "Ip": 4, "r_t": 1, "py": 1, "pz": 1}
        tangents = []
        for j in range(d.size):
            direction = []
            for sec, seg in zip(arrays, self.segments):
                if sec is None:                     # a rigid link: nothing to differentiate
                    direction.append(None)
                    continue
                own = (seg == j).astype(float) if seg.size else np.zeros(sec.A.size)
                values = {name: (p * getattr(sec, name) / d[j]) * (own[:, None] if name in ("py", "pz") else own)
                          for name, p in degree.items()}
                direction.append(SectionArrays(**values, labels=sec.labels))
            tangents.append(direction)
        return tangents

    def arm(self, diameters_m=None) -> sa.Arm:
        design = self.split_design(self.initial_diameters_m if diameters_m is None else diameters_m)
        links, joints = [], []
        for link, (d, t), tip_mass in zip(self.links, design, self.tip_masses_kg):
            joints.append(sa.Joint(np.array(link.joint_axis), np.array(link.joint_offset_m), link.joint_rotation))
            if link.rigid:
                links.append(link.rigid_link(tip_mass))
                continue
            if link.is_designed:
                per = link.n_elements // len(d)
                walls = [None] * len(d) if t is None else [float(ti) for ti in t]
                sections = tuple(link.section_of(float(di), ti) for di, ti in zip(d, walls) for _ in range(per))
            else:
                sections = (link.given_section(),) * link.n_elements
            tip = sa.TipBody(tip_mass, np.array(link.tip_inertia_kg_m2), np.array(link.tip_offset_m))
            links.append(sa.Link(link.length_m, sections, link.youngs_modulus_Pa, link.shear_modulus_Pa,
                                 link.density_kg_m3, tip, n_bending_z=link.bending_z_modes,
                                 n_bending_y=link.bending_y_modes, n_axial=link.axial_modes,
                                 n_torsion=link.torsion_modes, modes_include_attached=link.modes_include_attached,
                                 basis=link.basis))
        m = self.model
        return sa.Arm(tuple(links), tuple(joints), base_position_m=np.array(m.base_position_m),
                      base_rotation=m.base_rotation, gravity_m_s2=np.array(m.gravity_m_s2),
                      geometric_stiffening=m.geometric_stiffening, rayleigh_alpha_1_s=m.rayleigh_alpha_1_s,
                      rayleigh_beta_s=m.rayleigh_beta_s, end_effector_offset_m=np.array(m.end_effector_offset_m),
                      joint_drives=self.joints)

    @property
    def spatial_options(self) -> SimulationOptions:
        """The options of the spatial simulation: :attr:`Case.output_options` (one SimulationOptions for both
        kinds; the name is kept for scripts)."""
        return self.output_options

    def weight_N(self, diameters_m=None) -> float:
        """Structural weight (N) of the design vector (m): g sum rho A L_e over the elements."""
        d = self.initial_diameters_m if diameters_m is None else np.asarray(diameters_m, dtype=float)
        return float(STANDARD_GRAVITY * sum(self._link_mass(link, d, seg, wall)
                                            for link, seg, wall in zip(self.links, self.segments, self.wall_segments)))

    @staticmethod
    def _link_mass(link, d, seg, wall):
        if link.rigid:                      # a body, as a tip body: no part of the structural weight
            return 0.0
        if not link.is_designed:
            return link.density_kg_m3 * link.area_m2 * link.length_m
        if wall is None:
            return link.density_kg_m3 * link.area_factor * link.length_m / link.n_elements * np.sum(d[seg] ** 2)
        return link.density_kg_m3 * link.length_m / link.n_elements * np.sum(link.free_wall_area(d[seg], d[wall])[0])

    def nodal_recovery(self) -> NodalRecovery:
        """The nodal-displacement recovery of this arm: the stress points and the shear radius of a designed
        section scale with its segment's D (a rectangle's shear radius with a free wall is Bredt's of D and
        t); a given section's are fixed."""
        links = []
        for link, seg, wall in zip(self.links, self.segments, self.wall_segments):
            if link.rigid:                  # one node (its joint's), no element, no stress point
                links.append(NodalLink(link.length_m, 0, 1.0, 1.0, np.zeros(0), np.zeros(0), 0.0, (),
                                       np.zeros(0, dtype=int), _unit(link.joint_axis), np.array(link.joint_offset_m),
                                       link.joint_rotation))
                continue
            unit = link.section_of(1.0).section()      # D = 1 m (a given section: itself)
            bredt = wall is not None and link.section == "rectangular"
            links.append(NodalLink(link.length_m, link.n_elements, link.youngs_modulus_Pa, link.shear_modulus_Pa,
                                   np.array(unit.points_y_m), np.array(unit.points_z_m),
                                   1.0 if bredt else unit.torsion_shear_radius_m, unit.point_labels,
                                   seg if link.is_designed else np.full(link.n_elements, -1),
                                   _unit(link.joint_axis), np.array(link.joint_offset_m), link.joint_rotation,
                                   wall_segment=wall if bredt else None,
                                   aspect_ratio=link.aspect_ratio if bredt else 0.0))
        m = self.model
        return NodalRecovery(links, np.array(m.base_position_m), m.base_rotation, np.array(m.end_effector_offset_m))

    @property
    def stress_labels(self) -> tuple[str, ...]:
        out = []
        for k, link in enumerate(self.links):
            names = link.point_labels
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
    if link.is_designed:
        if n_d == 0:
            key = next(k for k in SCHEMA["spatial links"] if k.name == "outer_diameters_m")
            raise CaseError(f"{source}: {where}.outer_diameters_m: missing key, expected {key.expectation()} in m "
                            f"(section {link.section!r} is designed)")
        if n_el % n_d:
            fail("n_elements", f"a multiple of the number of diameters ({n_d})", n_el)
        for key in GIVEN_KEYS:
            if getattr(link, key):
                fail(key, "no value unless section = 'given' (a tube or rectangular section is sized by the design)",
                     short_repr(getattr(link, key)))
    else:
        _check_given(link, fail)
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
    _check_inertia(link.tip_inertia_kg_m2, "tip_inertia_kg_m2", fail)


def _check_inertia(value, key, fail) -> None:
    J = np.array(value, dtype=float)
    scale = max(1.0, float(np.abs(J).max())) if J.size else 1.0
    if J.shape != (3, 3) or not np.allclose(J, J.T, rtol=0, atol=1e-14 * scale) \
            or np.linalg.eigvalsh(0.5 * (J + J.T)).min() < -1e-14 * scale:
        fail(key, "a symmetric positive semi-definite 3x3 tensor", [list(r) for r in value])


def _rigid_link(raw: dict, where: str, source: str) -> SpatialLinkCase:
    """A ``rigid = true`` [[links]] table: its keys (``SCHEMA["spatial rigid links"]``) checked, a key of a
    flexible link refused by name, the inertia tensor symmetric positive semi-definite."""
    rigid_keys = {k.name for k in SCHEMA["spatial rigid links"]}
    for key in raw:
        if key not in rigid_keys and any(k.name == key for k in SCHEMA["spatial links"]):
            raise CaseError(f"{source}: {where}.{key}: expected no value with rigid = true (a rigid link has no "
                            f"beam: no sections, diameters, material, modes or basis; give mass_kg, "
                            f"center_of_mass_m, inertia_kg_m2), got {short_repr(raw[key])}")
    values = check_table(raw, SCHEMA["spatial rigid links"], where, source)

    def fail(key, expected, got):
        raise CaseError(f"{source}: {where}.{key}: expected {expected}, got {got}")

    _check_inertia(values["inertia_kg_m2"], "inertia_kg_m2", fail)
    for key in ("joint_axis", "joint_offset_axis"):
        if not np.linalg.norm(values[key]) > 0:
            fail(key, "a non-zero vector", list(values[key]))
    zero3 = ((0.0, 0.0, 0.0),) * 3
    return SpatialLinkCase(
        length_m=values["length_m"], n_elements=0, youngs_modulus_Pa=0.0, density_kg_m3=0.0, poisson_ratio=0.3,
        section="rigid", outer_diameters_m=(), wall_ratio=0.1, aspect_ratio=1.0, n_ring=8,
        joint_axis=values["joint_axis"], joint_offset_m=values["joint_offset_m"],
        joint_offset_axis=values["joint_offset_axis"], joint_offset_angle_deg=values["joint_offset_angle_deg"],
        bending_z_modes=0, bending_y_modes=0, axial_modes=0, torsion_modes=0, modes_include_attached=False,
        tip_mass_kg=0.0, tip_inertia_kg_m2=zero3, tip_offset_m=(0.0, 0.0, 0.0), rigid=True,
        mass_kg=values["mass_kg"], center_of_mass_m=values["center_of_mass_m"],
        inertia_kg_m2=tuple(tuple(float(v) for v in row) for row in values["inertia_kg_m2"]),
        **{key: values[key] for key in JOINT_DRIVE_KEYS})


def _is_rigid(raw) -> bool:
    return isinstance(raw, dict) and raw.get("rigid") is True


GIVEN_KEYS = ("area_m2", "Iy_m4", "Iz_m4", "J_m4", "torsion_shear_radius_m", "stress_points_m", "stress_point_labels")
_REL = 1e-9       # relative slack of the consistency checks of a given section (exact values pass)


def _check_given(link: SpatialLinkCase, fail) -> None:
    """A 'given' section: no design variables, positive properties, J <= I_y + I_z, I_y + I_z >= A^2 / (2 pi),
    at least one finite stress point [y, z], distinct labels, one per point."""
    if link.outer_diameters_m:
        fail("outer_diameters_m", "none with section = 'given' (a given section is fixed, not designed)",
             list(link.outer_diameters_m))
    units = {"area_m2": "m^2", "Iy_m4": "m^4", "Iz_m4": "m^4", "J_m4": "m^4", "torsion_shear_radius_m": "m"}
    for key, unit in units.items():
        if not getattr(link, key) > 0:
            fail(key, f"a positive number in {unit} with section = 'given' (missing or zero)", getattr(link, key))
    A, Iy, Iz, J = link.area_m2, link.Iy_m4, link.Iz_m4, link.J_m4
    if J > (Iy + Iz) * (1.0 + _REL):
        fail("J_m4", f"at most Iy_m4 + Iz_m4 = {Iy + Iz:.6g} m^4 (the polar moment; equal for a circular section)",
             f"{J:.6g}")
    if Iy + Iz < A**2 / (2.0 * math.pi) * (1.0 - _REL):
        fail("Iy_m4", f"Iy_m4 + Iz_m4 >= area_m2^2 / (2 pi) = {A**2 / (2.0 * math.pi):.6g} m^4 (a solid disc "
                      f"has the least polar moment of any section of its area)", f"{Iy:.6g} + {Iz:.6g}")
    points = link.stress_points_m
    if not points or any(len(p) != 2 for p in points):
        fail("stress_points_m", "at least one stress point [y, z] in m", [list(p) for p in points])
    labels = link.stress_point_labels
    if labels and len(labels) != len(points):
        fail("stress_point_labels", f"one label per stress point ({len(points)})", list(labels))
    if labels and (len(set(labels)) != len(labels) or not all(lab and lab.isprintable() for lab in labels)):
        fail("stress_point_labels", "distinct, non-empty printable labels", list(labels))


def _check_free_walls(case: "SpatialCase", source: str) -> None:
    """[design] wall = "free": the wall bounds in order, and every designed link's initial wall
    t = wall_ratio D within them and within max_wall_ratio of its smaller side."""
    d = case.design
    if d.wall_lower_m > d.wall_upper_m:
        raise CaseError(f"{source}: design.wall_lower_m: expected <= design.wall_upper_m ({d.wall_upper_m:g}), "
                        f"got {d.wall_lower_m:g}")
    for k, link in enumerate(case.links, start=1):
        if not link.is_designed:
            continue
        if link.wall_ratio > d.max_wall_ratio * link.side_factor:
            raise CaseError(f"{source}: links.{k}.wall_ratio: expected at most design.max_wall_ratio * the smaller "
                            f"side over D = {d.max_wall_ratio * link.side_factor:g} with free walls, got "
                            f"{link.wall_ratio:g}")
        for D in link.outer_diameters_m:
            t = link.wall_ratio * D
            if not d.wall_lower_m <= t <= d.wall_upper_m:
                raise CaseError(f"{source}: links.{k}.wall_ratio: expected initial walls wall_ratio * D within the "
                                f"wall bounds [{d.wall_lower_m:g}, {d.wall_upper_m:g}] m (design.wall = 'free'), "
                                f"got {t:g} m for D = {D:g} m")


def spatial_case_from_dict(data: dict, source: str = "<case>") -> SpatialCase:
    """Validate a parsed spatial case document (``[model] kind = "spatial"``) and build the :class:`SpatialCase`."""
    top = check_table(data, SCHEMA[""], "", source)
    raw_links = data.get("links")
    if not isinstance(raw_links, list) or not raw_links:
        raise CaseError(f"{source}: links: expected one or more [[links]] tables, got {short_repr(raw_links)}")
    data = material_allowable(data, [raw for raw in raw_links if not _is_rigid(raw)], source)
    links = []
    for k, raw in enumerate(raw_links):
        where = f"links.{k + 1}"
        if _is_rigid(raw):
            links.append(_rigid_link(raw, where, source))
            continue
        values = check_table(with_materials(raw, True, where, source), SCHEMA["spatial links"], where, source)
        values["tip_inertia_kg_m2"] = tuple(tuple(row) for row in values["tip_inertia_kg_m2"])
        link = SpatialLinkCase(**values)
        _check_link(link, where, source)
        links.append(link)
    n = len(links)
    model = SpatialModelCase(**check_table(data["model"], SCHEMA["spatial model"], "model", source))
    if not np.linalg.norm(model.base_axis) > 0:
        raise CaseError(f"{source}: model.base_axis: expected a non-zero vector, got {list(model.base_axis)}")
    reach = sum(link.length_m for link in links)
    offset = float(np.linalg.norm(model.end_effector_offset_m))
    if offset > reach:      # a rigid lever longer than the arm: its deviation is the tip's rotation times it
        raise CaseError(f"{source}: model.end_effector_offset_m: expected a point within the arm's length of the "
                        f"last tip (|offset| <= {reach:g} m, the sum of links.*.length_m), got |offset| = "
                        f"{offset:.6g} m")
    tasks = _tasks(data, n, source)
    sections = checked_tables(data, ("trajectory", "simulation", "constraints", "design", "actuators"), tasks,
                              source, {"design": "spatial design"})
    tr = TrajectoryCase(**sections["trajectory"]) if "trajectory" in sections else tasks[0].trajectory
    if "trajectory" in sections:
        _check_trajectory(tr, n, source, "trajectory")
    actuators = checked_actuators(sections["actuators"], n, source)
    design = checked_design(SpatialDesignCase, sections["design"], source)
    sim = sections["simulation"]
    given = data.get("simulation", {})
    defaults = dict(SPATIAL_SIMULATION_DEFAULTS)
    step = SPATIAL_DEFAULT_STEP_S.get(given.get("integrator", defaults["integrator"]), 1e-4)
    if step is None:
        defaults.pop("max_step_s")
    else:
        defaults["max_step_s"] = step
    sim.update({key: value for key, value in defaults.items() if key not in given})
    sim["settle_time_s"] = settle_simulation(sim["settle_time_s"], sections["constraints"], source)
    sim["control"] = _control(data, sim, tuple(links), actuators, source)     # the planar keys and checks
    if sim["integrator"] not in SPATIAL_INTEGRATORS:
        raise CaseError(f"{source}: simulation.integrator: expected one of {', '.join(SPATIAL_INTEGRATORS)} for a "
                        f"spatial case, got {sim['integrator']!r}")
    check_compiled_only(sim, source)
    case = SpatialCase(name=top["name"], description=top["description"], links=tuple(links), trajectory=tr,
                       model=model, simulation=SimulationOptions(**sim),
                       constraints=ConstraintsCase(**sections["constraints"]), design=design, source=source,
                       tasks=tasks, actuators=actuators)
    case = replace(case, duty=DutyCase(**check_table(data.get("duty", {}), SCHEMA["duty"], "duty", source)))
    check_fatigue_materials(case, source)
    check_initial_diameters(links, design, source)
    if not any(link.is_designed for link in links):
        raise CaseError(f"{source}: links.*.section: expected at least one designed link ('tube' or 'rectangular'), "
                        f"got only 'given' sections (nothing to design)")
    if case.wall_free:
        _check_free_walls(case, source)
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
    return with_drives(case, data, source)
