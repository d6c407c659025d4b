"""Case files: a TOML description of an arm, its task and its design problem, validated into dataclasses.

Every key is declared once in :data:`SCHEMA` (type, unit, default, bounds, meaning); the loader, the
``--set`` overrides of the command line and ``docs/case-reference.md`` all read that one table.  Errors
name the file, the key path and what was expected, in one line (:class:`CaseError`).

Design variables are the outer diameters of each link's segments, ``links.K.outer_diameters_m``, in
order D11, D12, D21, ... (the paper's D_ki).  A link's ``n_elements`` must be a multiple of its number of
diameters; each diameter then covers that many equal consecutive elements, so that meshes can be refined
without changing the design problem.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.arm import Arm, Link
from ..model.integration import SimulationOptions
from ..model.invariants import stress_points_of
from ..model.sections import Tube
from ..model.trajectory import CartesianLineCycloidal, JointCycloidal, UnreachablePathError
from .schema import SCHEMA, CaseError, check_table, short_repr


@dataclass(frozen=True)
class LinkCase:
    length_m: float
    n_elements: int
    youngs_modulus_Pa: float
    density_kg_m3: float
    wall_ratio: float
    outer_diameters_m: tuple[float, ...]
    tip_mass_kg: float
    tip_rotary_inertia_kg_m2: float
    bending_modes: int
    axial_modes: int
    modes_include_attached: bool


@dataclass(frozen=True)
class TrajectoryCase:
    kind: str
    duration_s: float
    initial_joint_angles_deg: tuple[float, ...]
    displacement_m: tuple[float, ...]
    final_joint_angles_deg: tuple[float, ...]


@dataclass(frozen=True)
class ModelCase:
    gravity_m_s2: tuple[float, float]
    geometric_stiffening: bool
    rayleigh_alpha_1_s: float
    rayleigh_beta_s: float


@dataclass(frozen=True)
class ConstraintsCase:
    allowable_stress_Pa: float
    max_deviation_m: float


@dataclass(frozen=True)
class DesignCase:
    lower_m: float
    upper_m: float


@dataclass(frozen=True)
class Case:
    """A validated case.  ``arm(diameters_m)`` gives the physical model of one design."""

    name: str
    description: str
    links: tuple[LinkCase, ...]
    trajectory: TrajectoryCase
    model: ModelCase
    simulation: SimulationOptions
    constraints: ConstraintsCase
    design: DesignCase
    source: str = "<case>"

    @property
    def n_design_variables(self) -> int:
        return sum(len(link.outer_diameters_m) for link in self.links)

    @property
    def initial_diameters_m(self) -> np.ndarray:
        return np.concatenate([link.outer_diameters_m for link in self.links])

    @property
    def design_labels(self) -> tuple[str, ...]:
        return tuple(f"D{k + 1}{i + 1}" for k, link in enumerate(self.links)
                     for i in range(len(link.outer_diameters_m)))

    @property
    def stress_labels(self) -> tuple[str, ...]:
        """Labels of the stress points, in the order of ``Response.stress_Pa`` (no model is built)."""
        return tuple(p.label for k, link in enumerate(self.links) for p in stress_points_of(k + 1, link.n_elements))

    @property
    def n_nodal_dofs(self) -> int:
        """Size of the stacked nodal displacements of all links, root nodes included (3 per node)."""
        return sum(3 * (link.n_elements + 1) for link in self.links)

    def split_diameters(self, diameters_m) -> list[np.ndarray]:
        try:
            d = np.asarray(diameters_m, dtype=float).ravel()
        except (TypeError, ValueError):
            raise CaseError(f"{self.source}: diameters: expected {self.n_design_variables} outer diameters in m, "
                            f"got {short_repr(diameters_m)}") from None
        if d.size != self.n_design_variables:
            raise CaseError(f"{self.source}: diameters: expected {self.n_design_variables} values "
                            f"({', '.join(self.design_labels)}), got {d.size}")
        key = next(k for k in SCHEMA["links"] if k.name == "outer_diameters_m")    # the schema's bounds
        if not np.all(np.isfinite(d)) or np.any(d < key.lo) or np.any(d > key.hi):
            raise CaseError(f"{self.source}: diameters: expected outer diameters in m from {key.lo:g} to "
                            f"{key.hi:g}, got {short_repr(d.tolist())}")
        out, start = [], 0
        for link in self.links:
            n = len(link.outer_diameters_m)
            out.append(d[start:start + n])
            start += n
        return out

    def arm(self, diameters_m=None) -> Arm:
        """The physical arm for the given diameters (m); the case's initial design by default."""
        diameters = self.split_diameters(self.initial_diameters_m if diameters_m is None else diameters_m)
        links = []
        for link, d in zip(self.links, diameters):
            per_element = np.repeat(d, link.n_elements // len(d))
            links.append(Link(link.length_m, link.n_elements, link.youngs_modulus_Pa, link.density_kg_m3,
                              Tube(link.wall_ratio).properties(per_element), link.tip_mass_kg,
                              link.tip_rotary_inertia_kg_m2, link.bending_modes, link.axial_modes,
                              link.modes_include_attached))
        m = self.model
        return Arm(tuple(links), m.gravity_m_s2, m.geometric_stiffening, m.rayleigh_alpha_1_s, m.rayleigh_beta_s)

    def make_trajectory(self):
        tr = self.trajectory
        theta0 = tuple(math.radians(a) for a in tr.initial_joint_angles_deg)
        if tr.kind == "cartesian_line":
            return CartesianLineCycloidal(tuple(link.length_m for link in self.links), theta0,
                                          tuple(tr.displacement_m), tr.duration_s)
        return JointCycloidal(theta0, tuple(math.radians(a) for a in tr.final_joint_angles_deg), tr.duration_s)


def case_from_dict(data: dict, source: str = "<case>") -> Case:
    """Validate a parsed TOML document and build the :class:`Case`."""
    top = check_table(data, SCHEMA[""], "", source)
    raw_links = data.get("links")
    if not isinstance(raw_links, list) or not raw_links:
        raise CaseError(f"{source}: links: expected one or more [[links]] tables, got {raw_links!r}")
    links = []
    for k, raw in enumerate(raw_links):
        where = f"links.{k + 1}"
        values = check_table(raw, SCHEMA["links"], where, source)
        link = LinkCase(**values)
        n_d = len(link.outer_diameters_m)
        if n_d == 0 or link.n_elements % n_d:
            raise CaseError(f"{source}: {where}.n_elements: expected a multiple of the number of diameters "
                            f"({n_d}), got {link.n_elements}")
        if link.bending_modes > 2 * link.n_elements:
            raise CaseError(f"{source}: {where}.bending_modes: expected at most {2 * link.n_elements} "
                            f"(2 per element), got {link.bending_modes}")
        if link.axial_modes > link.n_elements:
            raise CaseError(f"{source}: {where}.axial_modes: expected at most {link.n_elements} "
                            f"(1 per element), got {link.axial_modes}")
        links.append(link)
    sections = {}
    for name in ("trajectory", "model", "simulation", "constraints", "design"):
        if name == "trajectory" and name not in data:
            raise CaseError(f"{source}: trajectory: missing table, expected [trajectory]")
        sections[name] = check_table(data.get(name, {}), SCHEMA[name], name, source)
    tr = TrajectoryCase(**sections["trajectory"])
    n = len(links)
    if len(tr.initial_joint_angles_deg) != n:
        raise CaseError(f"{source}: trajectory.initial_joint_angles_deg: expected {n} angles (one per link), "
                        f"got {len(tr.initial_joint_angles_deg)}")
    if tr.kind == "cartesian_line" and n != 2:
        raise CaseError(f"{source}: trajectory.kind: expected 'joint_cycloidal' for a {n}-link arm "
                        f"('cartesian_line' needs two links), got 'cartesian_line'")
    if tr.kind == "joint_cycloidal" and len(tr.final_joint_angles_deg) != n:
        raise CaseError(f"{source}: trajectory.final_joint_angles_deg: expected {n} angles, "
                        f"got {len(tr.final_joint_angles_deg)}")
    design = DesignCase(**sections["design"])
    if design.lower_m > design.upper_m:
        raise CaseError(f"{source}: design.lower_m: expected <= design.upper_m ({design.upper_m:g}), "
                        f"got {design.lower_m:g}")
    sim = sections["simulation"]
    if sim["integrator"] == "trapezoidal" and sim["kernel"] != "compiled":
        raise CaseError(f"{source}: simulation.kernel: expected 'compiled' with integrator 'trapezoidal' (it runs "
                        f"in the compiled kernel only), got {sim['kernel']!r}")
    case = Case(name=top["name"], description=top["description"], links=tuple(links), trajectory=tr,
                model=ModelCase(**sections["model"]), simulation=SimulationOptions(**sim),
                constraints=ConstraintsCase(**sections["constraints"]), design=design, source=source)
    for link, k in zip(links, range(1, n + 1)):
        for d in link.outer_diameters_m:
            if not design.lower_m <= d <= design.upper_m:
                raise CaseError(f"{source}: links.{k}.outer_diameters_m: expected values within the design bounds "
                                f"[{design.lower_m:g}, {design.upper_m:g}] m, got {d:g}")
    if sum(link.bending_modes + link.axial_modes for link in links) == 0:
        raise CaseError(f"{source}: links.*.bending_modes: expected at least one elastic mode in the arm, got none")
    try:
        case.make_trajectory()
    except UnreachablePathError as exc:
        raise CaseError(f"{source}: {exc}") from None
    return case


