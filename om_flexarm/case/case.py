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
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from ..model.arm import Arm, Link
from ..model.integration import COMPILED_ONLY, FIXED_STEP, SimulationOptions
from ..model.invariants import stress_points_of
from ..model.joints import Controller, Joint
from ..model.materials import MATERIALS, material
from ..model.sections import Tube
from ..model.sensitivity import SectionTangent
from ..model.linear_modes import first_mode
from ..model.trajectory import (CartesianLineCycloidal, JointCycloidal, ShapedTrajectory, UnreachablePathError,
                                forward_kinematics, shaper)
from ..model.waypoints import CartesianWaypoints, JointWaypoints
from .drives import DrivesCase, drives_from_table
from .kind import PLANAR, HasKind, ModelKind
from .schema import SCHEMA, CaseError, check_table, short_repr


def joint_of(link) -> Joint:
    """The drive train of the joint at the base of ``link`` (a planar or spatial link table, its keys
    ``joint_stiffness_Nm_rad``, ``joint_damping_Nms_rad``, ``rotor_inertia_kg_m2``, ``gear_ratio``)."""
    return Joint(link.joint_stiffness_Nm_rad, link.joint_damping_Nms_rad, link.rotor_inertia_kg_m2, link.gear_ratio)


@dataclass(frozen=True, kw_only=True)
class JointDriveCase:
    """The drive train of the joint at a link's base, the [[links]] keys :data:`~om_flexarm.case.schema.
    JOINT_DRIVE_KEYS` of a planar and of a spatial link table (om_flexarm.model.joints: 0 stiffness is rigid)."""

    joint_stiffness_Nm_rad: float = 0.0
    joint_damping_Nms_rad: float = 0.0
    rotor_inertia_kg_m2: float = 0.0
    gear_ratio: float = 1.0

    @property
    def joint(self) -> Joint:
        """The drive train of the joint at this link's base (:class:`om_flexarm.model.joints.Joint`)."""
        return joint_of(self)


@dataclass(frozen=True)
class LinkCase(JointDriveCase):
    length_m: float
    n_elements: int
    youngs_modulus_Pa: float
    density_kg_m3: float
    wall_ratio: float
    outer_diameters_m: tuple[float, ...]
    tip_mass_kg: float
    tip_rotary_inertia_kg_m2: float
    n_bending_modes: int          # case-file key ``bending_modes``
    n_axial_modes: int            # case-file key ``axial_modes``
    modes_include_attached: bool
    material: str = ""            # a name of om_flexarm.model.materials.MATERIALS, "" for the raw numbers
    basis: str = "static-corrected"   # the schema default; or "clamped-free" (om_flexarm.model.modes)


# case-file keys of a [[links]] table whose quantity is named otherwise in the model (Link, LinkInvariants)
LINK_KEY_TO_FIELD = {"bending_modes": "n_bending_modes", "axial_modes": "n_axial_modes"}


@dataclass(frozen=True)
class TrajectoryCase:
    kind: str
    duration_s: float
    initial_joint_angles_deg: tuple[float, ...]
    displacement_m: tuple[float, ...]
    final_joint_angles_deg: tuple[float, ...]
    waypoints_deg: tuple[tuple[float, ...], ...] = ()
    waypoints_m: tuple[tuple[float, ...], ...] = ()
    segment_durations_s: tuple[float, ...] = ()
    dwell_s: tuple[float, ...] = ()
    blend: str = "cycloidal"
    shaping: str = "none"                  # input shaping, "zv" | "zvd" (om_flexarm.model.trajectory.shaper)


@dataclass(frozen=True)
class TaskCase:
    """One task of a duty cycle: a motion and the payload carried at the end effector during it."""

    name: str
    payload_kg: float
    trajectory: TrajectoryCase


@dataclass(frozen=True)
class ActuatorsCase:
    """Joint torque limits (N m), one per joint from the base; 0 means no limit, () no limits at all."""

    peak_torque_Nm: tuple[float, ...] = ()
    rms_torque_Nm: tuple[float, ...] = ()

    def limited(self, which: str) -> tuple[int, ...]:
        """Indices of the joints with a ``'peak'`` or ``'rms'`` limit."""
        values = self.peak_torque_Nm if which == "peak" else self.rms_torque_Nm
        return tuple(i for i, v in enumerate(values) if v > 0)


@dataclass(frozen=True)
class ModelCase:
    gravity_m_s2: tuple[float, float]
    geometric_stiffening: bool
    rayleigh_alpha_1_s: float
    rayleigh_beta_s: float
    kind: str = "planar"


@dataclass(frozen=True)
class ConstraintsCase:
    allowable_stress_Pa: float
    max_deviation_m: float
    local_buckling: bool = True            # local buckling of the designed walls as a constraint (always reported)
    fatigue_life_h: float = 0.0            # required fatigue life, h (0: reported only)
    settle_time_s: float = 0.0             # settling: after T + settle_time_s the deviation stays within ...
    settle_tolerance_m: float = 0.0        # ... this tolerance (0: no settling constraint; docs/settling.md)

    @property
    def settling(self) -> bool:
        """The settling constraint is on (a tolerance is given)."""
        return self.settle_tolerance_m > 0.0


@dataclass(frozen=True)
class DutyCase:
    """How often the duty cycle (every task in order) runs: 0 cycles per hour means back to back."""

    cycles_per_hour: float = 0.0


@dataclass(frozen=True)
class DesignCase:
    lower_m: float
    upper_m: float
    objective: str = "link-weight"          # or 'moving-mass' (links plus drives), 'cycle-time', 'weight-and-time'
    gains: str = "fixed"                    # or 'free': the [control] gains are design variables (co-design)
    gain_range: float = 10.0                # free gains within g0 / gain_range ... g0 * gain_range
    max_weight_N: float = 0.0               # the links' weight limit of the time objectives (0: none)
    time_weight_N_s: float = 0.0            # 'weight-and-time': objective W + time_weight_N_s T
    min_duration_s: float = 0.05            # bounds of the motion time T when it is a design variable
    max_duration_s: float = 10.0

    @property
    def gains_free(self) -> bool:
        return self.gains == "free"

    @property
    def duration_free(self) -> bool:
        """The motion time T is a design variable (the 'cycle-time' and 'weight-and-time' objectives)."""
        return self.objective in TIME_OBJECTIVES


TIME_OBJECTIVES = ("cycle-time", "weight-and-time")


@dataclass(frozen=True)
class Case(HasKind):
    """A validated case.  ``arm(diameters_m)`` gives the physical model of one design; ``kind`` the model kind
    that simulates it (:mod:`om_flexarm.case.kind`)."""

    name: str
    description: str
    links: tuple[LinkCase, ...]
    trajectory: TrajectoryCase
    model: ModelCase
    simulation: SimulationOptions
    constraints: ConstraintsCase
    design: DesignCase
    source: str = "<case>"
    tasks: tuple[TaskCase, ...] = ()           # () : one task, ``trajectory``
    task_view: bool = False                    # made by for_task: one task's case, its payload already added
    actuators: ActuatorsCase = ActuatorsCase()
    drives: DrivesCase | None = None           # [drives]: drives sized by their loads (case.drives)

    @property
    def tip_masses_kg(self) -> tuple[float, ...]:
        """The tip mass of every link in the model: its ``tip_mass_kg``, with [drives] the drive it carries
        at its current size (:meth:`DrivesCase.tip_masses_kg`)."""
        masses = tuple(float(link.tip_mass_kg) for link in self.links)
        return masses if self.drives is None else self.drives.tip_masses_kg(masses)

    def with_drive_sizes(self, rated_torque_Nm) -> "Case":
        """This case with its sized drives at the given rated torques (N m, one per joint)."""
        return replace(self, drives=self.drives.sized(rated_torque_Nm))

    duty: DutyCase = DutyCase()

    @property
    def cycles_per_hour(self) -> float:
        """Duty cycles per hour: [duty] cycles_per_hour, or back to back (3600 s over one cycle of every task)."""
        if self.duty.cycles_per_hour > 0:
            return float(self.duty.cycles_per_hour)
        # with a settling constraint a move ends when it has settled (T + [constraints] settle_time_s), not when its
        # simulated window does
        rest = self.constraints.settle_time_s if self.constraints.settling else self.simulation.settle_time_s
        cycle_s = sum(float(self.for_task(k).make_trajectory().duration_s) + rest for k in range(len(self.task_list)))
        return 3600.0 / cycle_s

    @property
    def task_list(self) -> tuple[TaskCase, ...]:
        """The case's tasks: its [[tasks]], or the one task of its [trajectory] (named 'task', no payload)."""
        return self.tasks or (TaskCase("task", 0.0, self.trajectory),)

    @property
    def is_multi_task(self) -> bool:
        return len(self.tasks) > 1

    def for_task(self, task: int | str) -> "Case":
        """The single-task case of task ``task`` (index or name): its trajectory, its payload added to the
        last link's tip mass.  Asked of a case that is already one task's (``task_view``), it returns that case
        itself: the payload is added once."""
        tasks = self.task_list
        index = task if isinstance(task, int) else [t.name for t in tasks].index(task)
        t = tasks[index]
        if self.task_view:
            return self
        links = self.links[:-1] + (replace(self.links[-1], tip_mass_kg=self.links[-1].tip_mass_kg + t.payload_kg),)
        return replace(self, name=f"{self.name}:{t.name}" if self.tasks else self.name, links=links,
                       trajectory=t.trajectory, tasks=(t,) if self.tasks else (), task_view=True)

    @property
    def kind(self) -> ModelKind:
        """The case's model kind (:mod:`om_flexarm.case.kind`): planar here, spatial for a
        :class:`~om_flexarm.case.spatial.SpatialCase` (``[model] kind = "spatial"``)."""
        return PLANAR

    def simulate(self, diameters_m=None):
        """The simulated response of the case's (first) task for the given diameters (m; initial if None);
        a failure of the integration is raised as :class:`om_flexarm.SimulationError`."""
        return self.kind.simulate(self, diameters_m)

    def check_budget(self) -> None:
        """Refuse (:class:`om_flexarm.BudgetError`) a case whose simulation at the initial design would exceed
        the work or memory budget (:mod:`om_flexarm.model.budget`), before anything is integrated."""
        self.kind.check_budget(self)

    @property
    def settle_window_s(self) -> float:
        """The simulated settle window after the motion, s: ``simulation.settle_time_s`` rounded up to a whole
        number of the motion's sample spacings T / (N_t - 1) (:func:`settle_samples`)."""
        return settle_samples(self.duration_s, self.simulation.settle_time_s, self.simulation.n_time_points)[1]

    @property
    def n_output_points(self) -> int:
        """Output time points of one simulation: the motion's N_t samples and the settle window's."""
        return self.simulation.n_time_points + settle_samples(
            self.duration_s, self.simulation.settle_time_s, self.simulation.n_time_points)[0]

    @property
    def output_options(self) -> SimulationOptions:
        """The simulation options of the model (:func:`~om_flexarm.model.integration.simulate_arm`), whose
        ``n_time_points`` counts the uniform grid over the motion and the settle window together
        (:attr:`n_output_points` on [0, T + :attr:`settle_window_s`])."""
        s = self.simulation
        if s.settle_time_s <= 0.0:
            return s
        return replace(s, n_time_points=self.n_output_points, settle_time_s=self.settle_window_s)

    def with_motion_points(self, n_time_points: int) -> "Case":
        """This case with ``n_time_points`` samples over the motion and its settle window (already rounded to
        the case's own spacing, so that a finer grid ``f (N_t - 1) + 1`` holds every sample of this one)."""
        sim = replace(self.simulation, n_time_points=int(n_time_points), settle_time_s=self.settle_window_s)
        return replace(self, simulation=sim)

    def weight_N(self, diameters_m=None) -> float:
        """Structural weight of the arm at the given diameters (m), N."""
        return self.arm(diameters_m).weight_N

    @property
    def n_design_variables(self) -> int:
        return sum(len(link.outer_diameters_m) for link in self.links)

    @property
    def initial_diameters_m(self) -> np.ndarray:
        return np.concatenate([link.outer_diameters_m for link in self.links])

    @property
    def wall_free(self) -> bool:
        """Wall thicknesses among the design variables (a spatial case with ``[design] wall = "free"``)."""
        return False

    @property
    def design_bounds_m(self):
        """(lower, upper) bounds of the design vector, m: numbers for every variable, or arrays per variable."""
        return self.design.lower_m, self.design.upper_m

    @property
    def design_labels(self) -> tuple[str, ...]:
        return tuple(f"D{k + 1}{i + 1}" for k, link in enumerate(self.links)
                     for i in range(len(link.outer_diameters_m)))

    @property
    def duration_s(self) -> float:
        """Duration T of the case's (first) task's motion, s."""
        return float(self.make_trajectory().duration_s)

    @property
    def time_grid_s(self) -> np.ndarray:
        """The uniform output grid, s: the motion's N_t samples on [0, T] and, after them, the settle window's
        at the same spacing (:attr:`n_output_points` in all)."""
        return np.linspace(0.0, self.duration_s + self.settle_window_s, self.n_output_points)

    @property
    def stress_labels(self) -> tuple[str, ...]:
        """Labels of the stress points, in the order of ``Response.stress_Pa`` (no model is built)."""
        return tuple(p.label for k, link in enumerate(self.links) for p in stress_points_of(k + 1, link.n_elements))

    @property
    def n_nodal_dofs(self) -> int:
        """Size of the stacked nodal displacements of all links, root nodes included (3 per node)."""
        return sum(3 * (link.n_elements + 1) for link in self.links)

    def design_vector(self, x, what: str = "outer diameters in m") -> np.ndarray:
        """The design vector ``x`` as :attr:`n_design_variables` floats, or a one-line CaseError (``what`` names
        the values); both kinds' (:meth:`split_diameters`, the spatial ``split_design``)."""
        try:
            d = np.asarray(x, dtype=float).ravel()
        except (TypeError, ValueError):
            raise CaseError(f"{self.source}: diameters: expected {self.n_design_variables} {what}, "
                            f"got {short_repr(x)}") from None
        if d.size != self.n_design_variables:
            raise CaseError(f"{self.source}: diameters: expected {self.n_design_variables} values "
                            f"({', '.join(self.design_labels)}), got {d.size}")
        return d

    def check_outer_diameters(self, d) -> None:
        """Outer diameters (m) within the schema's bounds, or a one-line CaseError."""
        key = next(k for k in SCHEMA["links"] if k.name == "outer_diameters_m")    # the schema's bounds
        if not np.all(np.isfinite(d)) or np.any(d < key.lo) or np.any(d > key.hi):
            raise CaseError(f"{self.source}: diameters: expected outer diameters in m from {key.lo:g} to "
                            f"{key.hi:g}, got {short_repr(d.tolist())}")

    def split_diameters(self, diameters_m) -> list[np.ndarray]:
        d = self.design_vector(diameters_m)
        self.check_outer_diameters(d)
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
        for link, d, tip_mass in zip(self.links, diameters, self.tip_masses_kg):
            per_element = np.repeat(d, link.n_elements // len(d))
            links.append(Link(link.length_m, link.n_elements, link.youngs_modulus_Pa, link.density_kg_m3,
                              Tube(link.wall_ratio).properties(per_element), tip_mass,
                              link.tip_rotary_inertia_kg_m2, n_bending_modes=link.n_bending_modes,
                              n_axial_modes=link.n_axial_modes, modes_include_attached=link.modes_include_attached,
                              basis=link.basis))
        m = self.model
        return Arm(tuple(links), m.gravity_m_s2, m.geometric_stiffening, m.rayleigh_alpha_1_s, m.rayleigh_beta_s,
                   joints=self.joints)

    @property
    def joints(self) -> tuple:
        """The joints' drive trains (:class:`~om_flexarm.model.joints.Joint`, from the base); () when every joint is
        rigid without a rotor (today's model, unchanged).  With [drives], a catalog unit whose torsional stiffness is
        given makes its joint flexible at that stiffness where the link names none (``joint_stiffness_Nm_rad``);
        its rotor inertia stays in the drive's torque (``tau + J theta_ddot``), not in the model."""
        joints = tuple(link.joint for link in self.links)
        if self.drives is not None:
            props = self.drives.properties()
            joints = tuple(replace(j, stiffness_Nm_rad=p.torsional_stiffness_Nm_rad)
                           if not j.flexible and p.torsional_stiffness_Nm_rad > 0 else j for j, p in zip(joints, props))
            if any(j.flexible for j in joints) and not all(j.flexible for j in joints):
                k = next(i for i, j in enumerate(joints) if not j.flexible)
                raise CaseError(f"{self.source}: drives: expected a torsional stiffness for every joint or for none "
                                f"(flexible and rigid joints are not mixed), got none for joint {k + 1} "
                                f"({props[k].name}; give links.{k + 1}.joint_stiffness_Nm_rad)")
        return () if all(not j.flexible and j.reflected_inertia_kg_m2 == 0 for j in joints) else joints

    def section_tangents(self, diameters_m=None) -> list:
        """The derivative of every link's element sections with respect to each design variable, in the order
        of :attr:`design_labels`: one list of :class:`~om_flexarm.model.sensitivity.SectionTangent` (one per
        link) per design variable, for :func:`~om_flexarm.model.sensitivity.simulate_with_sensitivities`."""
        diameters = self.split_diameters(self.initial_diameters_m if diameters_m is None else diameters_m)
        tangents = []
        for k, (link, d) in enumerate(zip(self.links, diameters)):
            per = link.n_elements // len(d)
            dA, dI, dc = Tube(link.wall_ratio).derivatives(d)
            for s in range(len(d)):
                direction = [SectionTangent(*(np.zeros(other.n_elements) for _ in range(3))) for other in self.links]
                own = slice(s * per, (s + 1) * per)
                for values, rate in zip(direction[k], (dA[s], dI[s], dc[s])):
                    values[own] = rate
                tangents.append(direction)
        return tangents

    # ------------------------------------------------------------------ co-design (docs/co-design.md)
    @property
    def gain_labels(self) -> tuple[str, ...]:
        """Labels of the free controller gains ([design] gains = "free"), in the order of :meth:`gain_vector`:
        kp of every joint, kd of every joint, then ki of the joints whose ki is > 0; () with fixed gains."""
        if not self.design.gains_free:
            return ()
        n, ctrl = len(self.links), self.simulation.control
        return (tuple(f"kp{j + 1}" for j in range(n)) + tuple(f"kd{j + 1}" for j in range(n))
                + tuple(f"ki{j + 1}" for j, v in enumerate(ctrl.ki_Nm_rad_s) if v > 0))

    @property
    def integral_joints(self) -> tuple[int, ...]:
        """Joints (from 0) whose controller has integral action (ki > 0)."""
        ctrl = self.simulation.control
        return () if ctrl is None else tuple(j for j, v in enumerate(ctrl.ki_Nm_rad_s) if v > 0)

    def with_gains(self, kp_Nm_rad, kd_Nms_rad, ki_Nm_rad_s=None) -> "Case":
        """This case with the controller's gains replaced (SI units, one per joint; ``ki`` one per joint too,
        None: unchanged)."""
        ctrl = self.simulation.control
        if ctrl is None:
            raise CaseError(f"{self.source}: control: the gains need simulation.driving = 'closed-loop' and a "
                            f"[control] table")
        values = {"kp_Nm_rad": tuple(float(v) for v in np.ravel(kp_Nm_rad)),
                  "kd_Nms_rad": tuple(float(v) for v in np.ravel(kd_Nms_rad))}
        if ki_Nm_rad_s is not None:
            values["ki_Nm_rad_s"] = tuple(float(v) for v in np.ravel(ki_Nm_rad_s))
        return replace(self, simulation=replace(self.simulation, control=replace(ctrl, **values)))

    def with_duration(self, duration_s: float) -> "Case":
        """This case with its (single) task's motion time scaled to ``duration_s``: the same path and profile in
        the scaled time ``t T0 / T`` (every segment and dwell of a waypoint task scaled alike), so that the
        reference on the normalised grid ``t / T`` is unchanged and its rates scale with ``T0 / T``.  The
        integrators' ``max_step_s`` scales with it, so that the fixed steps per sample stay as many as at T0 and
        the response is smooth in T (a step count that jumped with T would make its finite differences jump)."""
        factor = float(duration_s) / self.duration_s
        if not (math.isfinite(factor) and factor > 0):
            raise CaseError(f"{self.source}: trajectory.duration_s: expected a positive motion time, got "
                            f"{duration_s!r}")
        tr = scaled_trajectory(self.trajectory, factor)
        tasks = tuple(replace(t, trajectory=scaled_trajectory(t.trajectory, factor)) for t in self.tasks)
        sim = replace(self.simulation, max_step_s=self.simulation.max_step_s * factor)
        return replace(self, trajectory=tr, tasks=tasks, simulation=sim)

    def make_trajectory(self):
        """The trajectory of the case's (first) task; built once per trajectory and arm geometry.  With
        ``[trajectory] shaping`` the reference is shaped for the first mode of the case's design (its links'
        ``outer_diameters_m``) at the final pose (:func:`shaped_trajectory`; built once per case)."""
        base = trajectory_of(self.trajectory, tuple(link.length_m for link in self.links))
        if self.trajectory.shaping == "none":
            return base
        return shaped_trajectory(base, self.trajectory.shaping, self)

    def at_design(self, diameters_m) -> "Case":
        """This case with ``diameters_m`` (m) as its links' diameters: its design, to which a shaped reference is
        tuned (``simulate --diameters-mm``)."""
        parts = self.split_diameters(diameters_m)
        return replace(self, links=tuple(replace(link, outer_diameters_m=tuple(float(v) for v in d))
                                         for link, d in zip(self.links, parts)))


def scaled_trajectory(tr: TrajectoryCase, factor: float) -> TrajectoryCase:
    """``tr`` with its time scaled by ``factor`` (T -> factor T): the duration of a cycloidal or Cartesian-line
    motion, every segment duration and dwell of a waypoint motion."""
    if tr.kind in ("cartesian_line", "joint_cycloidal"):
        return replace(tr, duration_s=tr.duration_s * factor)
    return replace(tr, segment_durations_s=tuple(v * factor for v in tr.segment_durations_s),
                   dwell_s=tuple(v * factor for v in tr.dwell_s))


def settle_samples(duration_s: float, settle_time_s: float, n_time_points: int) -> tuple[int, float]:
    """(samples, window) of a settle window after a motion of ``duration_s`` sampled at ``n_time_points``:
    the window is sampled at the motion's spacing h = T / (N_t - 1) and ends on a sample, ``samples =
    ceil(settle / h)`` and ``window = samples h`` (at most one spacing longer than asked).  The motion keeps
    its N_t samples, so a settle window only adds samples (before, the N_t samples were spread over T +
    settle and the motion's peaks fell between them)."""
    if settle_time_s <= 0.0:
        return 0, 0.0
    h = duration_s / (n_time_points - 1)
    samples = max(1, math.ceil(settle_time_s / h - 1e-9))
    return samples, samples * h


_SHAPED: dict = {}
SHAPED_ENTRIES = 32           # shaped references kept (one per case, design and task)


def shaped_trajectory(base, kind: str, case: "Case") -> ShapedTrajectory:
    """``base`` shaped (``kind``: 'zv' or 'zvd', :func:`~om_flexarm.model.trajectory.shaper`) for the first mode
    of ``case``'s arm at its design, linearised at the final pose under the case's driving
    (:func:`~om_flexarm.model.linear_modes.first_mode`); remembered for the last few designs, so that a case's
    trajectory is one object for every use (the joint-motion cache of the integration keys on it)."""
    key = (id(base), kind, case.simulation, case.links, case.model, case.tip_masses_kg)
    hit = _SHAPED.get(key)
    if hit is not None and hit.base is base:
        return hit
    theta_final = np.asarray(base.joint_motion(float(base.duration_s))[0], dtype=float)
    omega, zeta = first_mode(case.kind.model(case.arm()), case.simulation, theta_final)
    shaped = ShapedTrajectory(base, shaper(kind, omega, zeta))
    _SHAPED[key] = shaped
    while len(_SHAPED) > SHAPED_ENTRIES:
        _SHAPED.pop(next(iter(_SHAPED)))
    return shaped


@lru_cache(maxsize=64)
def trajectory_of(tr: TrajectoryCase, lengths_m: tuple[float, ...]):
    """The joint motion of a validated trajectory table (the inverse kinematics of the Cartesian kinds is
    solved once per table and arm: this is cached)."""
    theta0 = tuple(math.radians(a) for a in tr.initial_joint_angles_deg)
    if tr.kind == "cartesian_line":
        return CartesianLineCycloidal(lengths_m, theta0, tuple(tr.displacement_m), tr.duration_s)
    if tr.kind == "joint_cycloidal":
        return JointCycloidal(theta0, tuple(math.radians(a) for a in tr.final_joint_angles_deg), tr.duration_s)
    durations = tr.segment_durations_s[0] if len(tr.segment_durations_s) == 1 else list(tr.segment_durations_s)
    dwell = (tr.dwell_s[0] if len(tr.dwell_s) == 1 else list(tr.dwell_s)) if tr.dwell_s else 0.0
    if tr.kind == "joint_waypoints":
        points = np.radians(np.vstack([tr.initial_joint_angles_deg, tr.waypoints_deg]))
        return JointWaypoints(points, durations, dwell, tr.blend)
    start = forward_kinematics(lengths_m, theta0)[-1]
    return CartesianWaypoints(lengths_m, np.asarray(theta0), np.vstack([start, tr.waypoints_m]), durations, dwell,
                              tr.blend)


MATERIAL_KEYS = {"youngs_modulus_Pa": "youngs_modulus_Pa", "density_kg_m3": "density_kg_m3",
                 "poisson_ratio": "poisson_ratio"}     # link key -> Material field


def with_materials(raw: dict, spatial: bool, where: str, source: str) -> dict:
    """A raw [[links]] table with the numbers of its ``material`` filled in (a copy; unchanged without one).
    A raw key given as well must equal the material's value (relative 1e-9): anything else is a one-line
    CaseError, as is an unknown name (the known ones listed)."""
    if not isinstance(raw, dict) or "material" not in raw:
        return raw
    name = raw["material"]
    if not isinstance(name, str):
        raise CaseError(f"{source}: {where}.material: expected a material name, got {short_repr(name)}")
    if name == "":
        return raw
    if name not in MATERIALS:
        raise CaseError(f"{source}: {where}.material: expected one of {', '.join(MATERIALS)} "
                        f"(om_flexarm.model.materials), got {short_repr(name)}")
    mat = material(name)
    out = dict(raw)
    for key, field_name in MATERIAL_KEYS.items():
        if key == "poisson_ratio" and not spatial:
            continue
        value = getattr(mat, field_name)
        given = out.get(key)
        if given is None:
            out[key] = value
        elif not (isinstance(given, (int, float)) and not isinstance(given, bool)
                  and math.isclose(float(given), value, rel_tol=1e-9)):
            raise CaseError(f"{source}: {where}.{key}: expected no value or {value:g} (that of material {name!r}), "
                            f"got {short_repr(given)}: give the material or the raw numbers")
    return out


def material_allowable(data: dict, raw_links: list, source: str) -> dict:
    """``data`` with [constraints] allowable_stress_Pa set to the smallest allowable of the links' materials
    when every link names one and the case gives none (``data`` itself otherwise)."""
    names = [raw.get("material", "") if isinstance(raw, dict) else "" for raw in raw_links]
    constraints = data.get("constraints", {})
    if not all(isinstance(n, str) and n in MATERIALS for n in names) or not isinstance(constraints, dict) \
            or "allowable_stress_Pa" in constraints:
        return data
    return {**data, "constraints": {**constraints,
                                    "allowable_stress_Pa": min(MATERIALS[n].allowable_stress_Pa for n in names)}}


def check_fatigue_materials(case, source: str) -> None:
    """A fatigue-life requirement needs at least one link with a material (its S-N curve)."""
    if case.constraints.fatigue_life_h > 0 and not any(link.material for link in case.links):
        raise CaseError(f"{source}: constraints.fatigue_life_h: expected links.K.material on at least one link (the "
                        f"S-N curve of the fatigue constraint), got none")


def checked_top_and_links(data: dict, links_table: str, source: str):
    """The checked top-level keys of a case document and its ``[[links]]`` tables checked against
    ``SCHEMA[links_table]``, as ``(top, [(where, values), ...])``; a link's ``material`` fills in its raw
    numbers (:func:`with_materials`)."""
    top = check_table(data, SCHEMA[""], "", source)
    raw_links = data.get("links")
    if not isinstance(raw_links, list) or not raw_links:
        raise CaseError(f"{source}: links: expected one or more [[links]] tables, got {short_repr(raw_links)}")
    raw_links = [with_materials(raw, links_table == "spatial links", f"links.{k + 1}", source)
                 for k, raw in enumerate(raw_links)]
    return top, [(f"links.{k + 1}", check_table(raw, SCHEMA[links_table], f"links.{k + 1}", source))
                 for k, raw in enumerate(raw_links)]


def checked_tables(data: dict, names, tasks, source: str, schema_of: dict | None = None) -> dict:
    """The tables ``names`` of a case document, each checked against its SCHEMA table (``schema_of``: the SCHEMA
    key of a table whose own name is not it); [trajectory] may be left out when [[tasks]] give the motions."""
    sections = {}
    for name in names:
        if name == "trajectory" and name not in data:
            if tasks:
                continue
            raise CaseError(f"{source}: trajectory: missing table, expected [trajectory] (or [[tasks]])")
        sections[name] = check_table(data.get(name, {}), SCHEMA[(schema_of or {}).get(name, name)], name, source)
    return sections


def checked_actuators(table: dict, n: int, source: str) -> ActuatorsCase:
    """[actuators] of an arm of ``n`` joints: each list of torque limits is empty or has one value per joint."""
    actuators = ActuatorsCase(**table)
    for key in ("peak_torque_Nm", "rms_torque_Nm"):
        if getattr(actuators, key) and len(getattr(actuators, key)) != n:
            raise CaseError(f"{source}: actuators.{key}: expected {n} values (one per joint, 0 for no limit), "
                            f"got {len(getattr(actuators, key))}")
    return actuators


def checked_design(design_class, table: dict, source: str):
    """[design] as ``design_class`` (the planar :class:`DesignCase` or the spatial one), its bounds in order."""
    design = design_class(**table)
    if design.lower_m > design.upper_m:
        raise CaseError(f"{source}: design.lower_m: expected <= design.upper_m ({design.upper_m:g}), "
                        f"got {design.lower_m:g}")
    return design


def check_compiled_only(sim: dict, source: str) -> None:
    """An integrator that runs in the compiled kernel only (:data:`COMPILED_ONLY`) needs that kernel."""
    if sim["integrator"] in COMPILED_ONLY and sim["kernel"] != "compiled":
        raise CaseError(f"{source}: simulation.kernel: expected 'compiled' with integrator {sim['integrator']!r} (it "
                        f"runs in the compiled kernel only), got {sim['kernel']!r}")


def check_initial_diameters(links, design, source: str) -> None:
    """Every link's initial outer diameters within the design bounds."""
    for k, link in enumerate(links, start=1):
        for d in link.outer_diameters_m:
            if not design.lower_m <= d <= design.upper_m:
                raise CaseError(f"{source}: links.{k}.outer_diameters_m: expected values within the design bounds "
                                f"[{design.lower_m:g}, {design.upper_m:g}] m, got {d:g}")


def planar_case_from_dict(data: dict, source: str = "<case>") -> Case:
    """Validate a parsed TOML document of a planar arm and build its :class:`Case`
    (:func:`om_flexarm.case.document.case_from_dict` chooses between planar and spatial)."""
    top, tables = checked_top_and_links(data, "links", source)
    data = material_allowable(data, data["links"], source)
    links = []
    for where, values in tables:
        link = LinkCase(**{LINK_KEY_TO_FIELD.get(key, key): value for key, value in values.items()})
        n_d = len(link.outer_diameters_m)
        if n_d == 0 or link.n_elements % n_d:
            raise CaseError(f"{source}: {where}.n_elements: expected a multiple of the number of diameters "
                            f"({n_d}), got {link.n_elements}")
        if link.n_bending_modes > 2 * link.n_elements:
            raise CaseError(f"{source}: {where}.bending_modes: expected at most {2 * link.n_elements} "
                            f"(2 per element), got {link.n_bending_modes}")
        if link.n_axial_modes > link.n_elements:
            raise CaseError(f"{source}: {where}.axial_modes: expected at most {link.n_elements} "
                            f"(1 per element), got {link.n_axial_modes}")
        links.append(link)
    tasks = _tasks(data, len(links), source)
    sections = checked_tables(data, ("trajectory", "model", "simulation", "constraints", "design", "actuators"),
                              tasks, source)
    tr = TrajectoryCase(**sections["trajectory"]) if "trajectory" in sections else tasks[0].trajectory
    n = len(links)
    actuators = checked_actuators(sections["actuators"], n, source)
    if "trajectory" in sections:
        _check_trajectory(tr, n, source, "trajectory")
    design = checked_design(DesignCase, sections["design"], source)
    sim = sections["simulation"]
    sim["settle_time_s"] = settle_simulation(sim["settle_time_s"], sections["constraints"], source)
    sim["control"] = _control(data, sim, tuple(links), actuators, source)
    check_compiled_only(sim, source)
    case = Case(name=top["name"], description=top["description"], links=tuple(links), trajectory=tr,
                model=ModelCase(**sections["model"]), simulation=SimulationOptions(**sim),
                constraints=ConstraintsCase(**sections["constraints"]), design=design, source=source,
                tasks=tasks, actuators=actuators)
    case = replace(case, duty=DutyCase(**check_table(data.get("duty", {}), SCHEMA["duty"], "duty", source)))
    check_fatigue_materials(case, source)
    check_initial_diameters(links, design, source)
    if sum(link.n_bending_modes + link.n_axial_modes for link in links) == 0:
        raise CaseError(f"{source}: links.*.bending_modes: expected at least one elastic mode in the arm, got none")
    for k in range(len(case.task_list)):
        try:
            case.for_task(k).make_trajectory()
        except (UnreachablePathError, ValueError) as exc:      # ValueError: trajectory.shaping (linear_modes)
            where = f"tasks.{k + 1} ({case.task_list[k].name}): " if tasks else ""
            raise CaseError(f"{source}: {where}{exc}") from None
    return with_drives(case, data, source)


def check_codesign(case: Case, data: dict, source: str) -> None:
    """The co-design keys of [design] (gains, the time objectives) against the rest of the case: a setting that
    contradicts another, or one that another would make ignored, is a one-line CaseError."""
    d, sim = case.design, case.simulation

    def fail(key, expected, got):
        raise CaseError(f"{source}: {key}: expected {expected}, got {got}")

    if d.gains_free:
        if sim.driving != "closed-loop":
            fail("design.gains", "'fixed' without simulation.driving = 'closed-loop' (no controller gains to "
                 "design)", "'free'")
        ctrl = sim.control
        for key in ("kp_Nm_rad", "kd_Nms_rad"):
            if not all(v > 0 for v in getattr(ctrl, key)):
                fail(f"control.{key}", "gains > 0 with design.gains = 'free' (each is scaled by its initial value)",
                     list(getattr(ctrl, key)))
    time_free = d.duration_free
    if d.objective == "cycle-time" and not d.max_weight_N > 0:
        fail("design.max_weight_N", "a weight limit > 0 N with design.objective = 'cycle-time' (else the "
             "shortest motion is that of the heaviest arm)", "none")
    if d.max_weight_N > 0 and not time_free:
        fail("design.max_weight_N", f"0 (none) with design.objective {d.objective!r} (the weight limit belongs to "
             f"'cycle-time' and 'weight-and-time')", f"{d.max_weight_N:g}")
    if d.objective == "weight-and-time" and not d.time_weight_N_s > 0:
        fail("design.time_weight_N_s", "a weight per second > 0 with design.objective = 'weight-and-time'", "none")
    if d.time_weight_N_s > 0 and d.objective != "weight-and-time":
        fail("design.time_weight_N_s", f"0 (none) with design.objective {d.objective!r} (it weighs T in "
             f"'weight-and-time')", f"{d.time_weight_N_s:g}")
    if not time_free:
        return
    if d.min_duration_s > d.max_duration_s:
        fail("design.min_duration_s", f"<= design.max_duration_s ({d.max_duration_s:g})", f"{d.min_duration_s:g}")
    if case.tasks:
        fail("design.objective", f"'link-weight' with [[tasks]] (the motion time as a design variable is that of "
             f"one [trajectory])", repr(d.objective))
    if sim.settle_time_s > 0:
        fail("simulation.settle_time_s", f"0 with design.objective {d.objective!r} (the settle window's samples "
             f"would change with T)", f"{sim.settle_time_s:g}")
    if "drives" in data:
        fail("design.objective", f"'link-weight' or 'moving-mass' with [drives] (their speed limits are on the "
             f"given motion)", repr(d.objective))
    if not d.min_duration_s <= case.duration_s <= d.max_duration_s:
        fail("trajectory.duration_s", f"a motion time within [design.min_duration_s, design.max_duration_s] = "
             f"[{d.min_duration_s:g}, {d.max_duration_s:g}] s (the initial T)", f"{case.duration_s:g}")


def with_drives(case: Case, data: dict, source: str) -> Case:
    """``case`` with its validated ``[drives]`` (none: unchanged), and ``[design] objective`` checked."""
    check_codesign(case, data, source)
    if "drives" not in data:
        if case.design.objective == "moving-mass":
            raise CaseError(f"{source}: design.objective: expected 'link-weight' without a [drives] table (the "
                            f"moving mass is the links plus the drives), got 'moving-mass'")
        return case
    shaped = [k for k, t in enumerate(case.task_list) if t.trajectory.shaping != "none"]
    if shaped:       # a drive's size moves the modes: its shaper, and the motion's time, would move with the design
        where = f"tasks.{shaped[0] + 1}" if case.tasks else "trajectory"
        raise CaseError(f"{source}: {where}.shaping: expected 'none' with [drives] (the sized drives move the modes "
                        f"the shaper is tuned to), got {case.task_list[shaped[0]].trajectory.shaping!r}")
    if case.simulation.driving != "prescribed":
        raise CaseError(f"{source}: simulation.driving: expected 'prescribed' with [drives] (the drive limits are "
                        f"on the prescribed motion's torques and speeds), got {case.simulation.driving!r}")
    case = replace(case, drives=drives_from_table(data["drives"], len(case.links), source))
    case.joints                      # the catalog's stiffnesses: every joint flexible or none (a CaseError)
    return case


def settle_simulation(simulated_s: float, constraints: dict, source: str) -> float:
    """The simulated window after the motion (``[simulation] settle_time_s``) with a settling constraint
    (``[constraints] settle_tolerance_m > 0``): as given when it is longer than ``[constraints] settle_time_s``,
    twice that settle time when it is 0; anything else is a one-line CaseError (the constraint would have no
    sample).  Without a settling constraint, as given."""
    settle, tolerance = constraints["settle_time_s"], constraints["settle_tolerance_m"]
    if settle > 0 and not tolerance > 0:
        raise CaseError(f"{source}: constraints.settle_tolerance_m: expected a tolerance > 0 m with "
                        f"constraints.settle_time_s = {settle:g} s, got 0")
    if not tolerance > 0:
        return simulated_s
    if simulated_s > settle:
        return simulated_s
    if simulated_s == 0.0 and settle > 0:
        return 2.0 * settle
    raise CaseError(f"{source}: simulation.settle_time_s: expected more than constraints.settle_time_s "
                    f"({settle:g} s; or 0, which simulates twice that) with a settling tolerance, got {simulated_s:g}")


def _control(data: dict, sim: dict, links: tuple[LinkCase, ...], actuators: ActuatorsCase, source: str):
    """The validated [control] table (a :class:`~om_flexarm.model.joints.Controller`; None without
    closed-loop driving), and the joint keys of [[links]] checked against the driving."""
    n = len(links)
    flexible = [link.joint_stiffness_Nm_rad > 0 for link in links]
    if any(flexible) and not all(flexible):
        k = flexible.index(False) + 1
        raise CaseError(f"{source}: links.{k}.joint_stiffness_Nm_rad: expected a stiffness > 0 on every link or on none "
                        f"(flexible and rigid joints are not mixed), got 0")
    for k, link in enumerate(links, start=1):
        if link.joint_damping_Nms_rad > 0 and not flexible[k - 1]:
            raise CaseError(f"{source}: links.{k}.joint_damping_Nms_rad: expected 0 on a rigid joint "
                            f"(joint_stiffness_Nm_rad = 0), got {link.joint_damping_Nms_rad:g}")
        if flexible[k - 1] and sim["driving"] != "prescribed" and not link.rotor_inertia_kg_m2 > 0:
            raise CaseError(f"{source}: links.{k}.rotor_inertia_kg_m2: expected a rotor inertia > 0 on a flexible joint "
                            f"with driving {sim['driving']!r} (the motor side is free), got 0")
    drive_model = sim["driving"] == "closed-loop" or any(flexible) or (
        sim["driving"] == "torque" and any(link.rotor_inertia_kg_m2 > 0 for link in links))
    if drive_model and (sim["integrator"] not in FIXED_STEP or sim["kernel"] != "compiled"):
        raise CaseError(f"{source}: simulation.integrator: expected a compiled fixed-step integrator "
                        f"({', '.join(FIXED_STEP)}) with flexible joints or closed-loop driving, got "
                        f"{sim['integrator']!r} with kernel {sim['kernel']!r}")
    if "control" not in data:
        if sim["driving"] == "closed-loop":
            raise CaseError(f"{source}: control: missing table, expected [control] (the controller's gains) with "
                            f"simulation.driving = 'closed-loop'")
        return None
    if sim["driving"] != "closed-loop":
        raise CaseError(f"{source}: simulation.driving: expected 'closed-loop' with a [control] table, "
                        f"got {sim['driving']!r}")
    values = check_table(data["control"], SCHEMA["control"], "control", source)
    for key in ("kp_Nm_rad", "kd_Nms_rad", "ki_Nm_rad_s", "peak_torque_Nm"):
        if (values[key] or key in ("kp_Nm_rad", "kd_Nms_rad")) and len(values[key]) != n:
            raise CaseError(f"{source}: control.{key}: expected {n} values (one per joint from the base), "
                            f"got {len(values[key])}")
    if not values["peak_torque_Nm"]:
        values["peak_torque_Nm"] = actuators.peak_torque_Nm
    return Controller(**values)


def _tasks(data: dict, n_links: int, source: str) -> tuple[TaskCase, ...]:
    """The validated [[tasks]] of a case document (() when it has none)."""
    raw = data.get("tasks")
    if raw is None:
        return ()
    if not isinstance(raw, list) or not raw:
        raise CaseError(f"{source}: tasks: expected one or more [[tasks]] tables, got {raw!r}")
    tasks, names = [], set()
    for k, table in enumerate(raw):
        where = f"tasks.{k + 1}"
        values = check_table(table, SCHEMA["tasks"], where, source)
        name = values.pop("name")
        if not (name[:1].isascii() and name[:1].isalpha() and all(c.isascii() and (c.isalnum() or c == "_")
                                                                   for c in name)):
            raise CaseError(f"{source}: {where}.name: expected a letter, then letters, digits or '_', got {name!r}")
        if name in names:
            raise CaseError(f"{source}: {where}.name: expected a name no other task has, got {name!r} twice")
        names.add(name)
        payload = values.pop("payload_kg")
        tr = TrajectoryCase(**values)
        _check_trajectory(tr, n_links, source, where)
        tasks.append(TaskCase(name, payload, tr))
    return tuple(tasks)


def _check_trajectory(tr: TrajectoryCase, n: int, source: str, where: str) -> None:
    def fail(key, expected, got):
        raise CaseError(f"{source}: {where}.{key}: expected {expected}, got {got}")

    if tr.kind in ("cartesian_line", "joint_cycloidal") and not tr.duration_s > 0:
        fail("duration_s", f"a duration > 0 s for kind {tr.kind!r}", "none")
    if tr.kind in ("joint_waypoints", "cartesian_waypoints"):
        points = tr.waypoints_deg if tr.kind == "joint_waypoints" else tr.waypoints_m
        key = "waypoints_deg" if tr.kind == "joint_waypoints" else "waypoints_m"
        width = n if tr.kind == "joint_waypoints" else 2
        if not points:
            fail(key, f"one or more waypoints for kind {tr.kind!r}", "none")
        if len(points[0]) != width:
            fail(key, f"{width} values per waypoint", f"{len(points[0])}")
        if tr.kind == "cartesian_waypoints" and n != 2:
            fail("kind", f"'joint_waypoints' for a {n}-link arm ('cartesian_waypoints' needs two links in the "
                 "plane)", "'cartesian_waypoints'")
        if len(tr.segment_durations_s) not in (1, len(points)):
            fail("segment_durations_s", f"1 or {len(points)} durations (one per segment)",
                 f"{len(tr.segment_durations_s)}")
        if len(tr.dwell_s) not in (0, 1, len(points) + 1):
            fail("dwell_s", f"1 value (every interior waypoint) or {len(points) + 1} (start to end)",
                 f"{len(tr.dwell_s)}")
        if tr.duration_s:
            fail("duration_s", f"no value for kind {tr.kind!r} (its segments and dwells give it)", f"{tr.duration_s:g}")
    if len(tr.initial_joint_angles_deg) != n:
        raise CaseError(f"{source}: {where}.initial_joint_angles_deg: expected {n} angles (one per link), "
                        f"got {len(tr.initial_joint_angles_deg)}")
    if tr.kind == "cartesian_line" and n != 2:
        raise CaseError(f"{source}: {where}.kind: expected 'joint_cycloidal' for a {n}-link arm "
                        f"('cartesian_line' needs two links), got 'cartesian_line'")
    if tr.kind == "joint_cycloidal" and len(tr.final_joint_angles_deg) != n:
        raise CaseError(f"{source}: {where}.final_joint_angles_deg: expected {n} angles, "
                        f"got {len(tr.final_joint_angles_deg)}")
