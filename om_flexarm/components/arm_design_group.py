"""ArmDesignGroup: the design problem of one case (the paper's eq. 1), wired from the paper's steps.

    design (IndepVarComp, D in mm) -> geometry (SectionGeometry: A, I, c, weight)
                                   -> simulation (ArmSimulation: theta, nodal displacements, torques; FD partials)
                                   -> recovery (ResponseRecovery: fibre stresses, deviation; analytic partials)
                                   -> histories (ConstraintHistories: g >= 0)
                                   -> aggregate (the ``aggregation``'s component; none for 'all')

A case with several tasks (``[[tasks]]``) gets one such chain (simulation -> recovery -> histories ->
aggregate, a :class:`TaskChain`) per task, side by side in the ParallelGroup ``tasks`` (the multipoint
pattern): ``tasks.<name>.simulation``, ...; the design and the weight are shared and every task has its
own equivalent constraints.  A single task keeps the chain at the top of the group.

``aggregation`` names an entry of :data:`om_flexarm.components.aggregations.AGGREGATIONS` (the one registry
of equivalent constraints).  With ``declare_problem=True`` (default) the group declares its own design
variables (the diameters in mm, scaled by the initial design), its objective (the weight, scaled so that
SLSQP's first step is ``first_step_mm`` long, see :func:`objective_ref`) and the aggregation's
constraints, so that a Problem built by hand around it is a complete design problem that
:func:`om_flexarm.run_problem` can run and summarise.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import openmdao.api as om

from ..case import Case
from ..constraints.histories import settle_start
from .aggregations import aggregation, settings_with_rho
from .arm_simulation import ArmSimulation
from .buckling_stress import BucklingStress
from .constraint_histories import ConstraintHistories
from .drive_limits import DriveLimits
from .drive_sizing import DriveSizing
from .fatigue_damage import FatigueDamage
from . import options as _options
from .options import GROUP_OPTIONS, warn_old_name
from .options import declare as declare_options
from .response_recovery import ResponseRecovery
from .section_geometry import SectionGeometry
from .spatial_response_recovery import SpatialResponseRecovery
from .spatial_section_geometry import SpatialSectionGeometry

DERIVATIVES, METHODS = _options.DERIVATIVES, _options.METHODS     # re-exported (their home: options.py)


@dataclass(frozen=True)
class KindParts:
    """The components of a task chain that each model kind (:mod:`om_flexarm.case.kind`) has its own of:
    ``geometry`` (design -> sections, weight), ``recovery(case, normal_stress)`` (histories -> constrained
    stresses and deviation), what the recovery reads of the design (``recovery_design``: source in the group,
    input of the recovery) and its output of the normal stress (``normal_stress``, relative to a chain)."""

    geometry: type
    recovery: Callable
    recovery_design: tuple
    normal_stress: str


# by the kind's name (ModelKind.name): the one place the components keep what differs between the kinds
KIND_PARTS = {
    "planar": KindParts(SectionGeometry, lambda case, normal_stress: ResponseRecovery(case=case),
                        ("geometry.c", "c"), "recovery.stress"),          # the planar fibre stress is normal
    "spatial": KindParts(SpatialSectionGeometry,
                         lambda case, normal_stress: SpatialResponseRecovery(case=case, normal_stress=normal_stress),
                         ("design.D", "D"), "recovery.normal_stress"),
}


def kind_parts(case: Case) -> KindParts:
    """The components of ``case``'s model kind (:data:`KIND_PARTS`)."""
    return KIND_PARTS[case.kind.name]


SIMULATION_OPTIONS = ("fd_step", "fd_form", "fd_step_calc", "on_failure", "method", "derivatives")


def objective_ref(case: Case, first_step_mm: float = 1.0) -> float:
    """Objective ``ref`` (N) for which SLSQP's first step, -grad f, is ``first_step_mm`` long.

    Design variables use ``ref = `` the initial diameters (x = 1 at the start); with SLSQP's identity
    initial Hessian the first step is ``-grad f`` in scaled variables.  Larger first steps (3-10 mm) were
    tried on the paper's case: SLSQP then overshoots into the region where the deviation constraint is
    strongly nonlinear and may stop, 'successfully', at a heavier design; with 1 mm all four Table 1 runs
    converge in 20-27 iterations, ordered as in the paper.
    """
    if not (isinstance(first_step_mm, (int, float)) and np.isfinite(first_step_mm) and first_step_mm > 0):
        raise ValueError(f"first_step_mm: expected a positive number of mm, got {first_step_mm!r}")
    d0 = case.initial_diameters_m
    grad = np.empty(d0.size)
    h = 1e-6
    for i in range(d0.size):
        e = np.zeros(d0.size)
        e[i] = h
        grad[i] = (case.weight_N(d0 + e) - case.weight_N(d0 - e)) / (2 * h) * 1e-3  # N/mm
    ref_mm = d0 * 1e3
    return float(np.linalg.norm(ref_mm**2 * grad) / first_step_mm)


def add_task_chain(group: om.Group, case: Case, opts, agg, settings, declare: bool) -> None:
    """Add the chain simulation -> recovery -> histories -> aggregate of a single-task ``case`` to ``group``;
    its inputs ``simulation.D`` (m) and ``recovery.c`` are connected by the caller.  ``opts`` holds the
    simulation's :data:`SIMULATION_OPTIONS`.  A dense aggregation (critical points) runs the chain of a dynamic
    design on its dense grid (:meth:`Aggregation.chain_case`); its constraints do not change in number."""
    n_t = case.n_output_points          # the case's samples, settle window included (the bound of ks-lower)
    case.kind.check_method(case, opts["method"])      # a CaseError where the kind has no such design basis
    if opts["method"] == "dynamic":
        case = agg.chain_case(case, settings)
    n_chain = case.n_output_points
    group.add_subsystem("simulation", ArmSimulation(case=case, fd_step=opts["fd_step"], fd_form=opts["fd_form"],
                                                    fd_step_calc=opts["fd_step_calc"], on_failure=opts["on_failure"],
                                                    method=opts["method"],
                                                    derivatives=opts["derivatives"]))
    buckling = case.constraints.local_buckling
    group.add_subsystem("recovery", kind_parts(case).recovery(case, needs_normal_stress(case)))
    act = case.actuators
    hist = group.add_subsystem("histories", ConstraintHistories(
        n_time_points=n_chain, stress_labels=case.stress_labels,
        allowable_stress_Pa=float(case.constraints.allowable_stress_Pa),
        max_deviation_m=float(case.constraints.max_deviation_m),
        peak_torque_Nm=tuple(act.peak_torque_Nm), rms_torque_Nm=tuple(act.rms_torque_Nm), buckling=buckling,
        **settle_options(case)))
    if buckling:
        group.connect(normal_stress_output(case), "histories.normal_stress")
    for name in ("theta", "nodal_displacements", "failed"):
        group.connect(f"simulation.{name}", f"recovery.{name}")
    group.connect("recovery.stress", "histories.stress")
    group.connect("recovery.deviation", "histories.deviation")
    if act.limited("peak") or act.limited("rms"):
        group.connect("simulation.torque", "histories.torque")
    component = agg.make(len(hist.labels), n_chain, settings)
    if component is not None:
        group.add_subsystem("aggregate", component)
        group.connect("histories.g", "aggregate.g")
    if declare:
        agg.add_constraint(group, n_t, settings)
        if act.limited("rms"):
            group.add_constraint("histories.g_rms", lower=0.0)
    if case.drives is not None:
        add_drive_limits(group, case, agg, settings, n_t, declare)


def settle_options(case: Case) -> dict:
    """The settling row's options of :class:`ConstraintHistories` on ``case``'s output grid (none without a
    settling tolerance): the tolerance and the first sample at or after T + ``[constraints] settle_time_s``."""
    c = case.constraints
    if not c.settling:
        return {}
    start = settle_start(case.time_grid_s, case.duration_s, c.settle_time_s)
    if start >= case.n_output_points:       # a hand-built case (a case file's window is set by its loader)
        raise ValueError(f"simulation.settle_time_s: expected a window after the motion longer than "
                         f"constraints.settle_time_s ({c.settle_time_s:g} s), got {case.settle_window_s:g} s")
    return {"settle_tolerance_m": float(c.settle_tolerance_m), "settle_start": start}


def drive_output(agg) -> str:
    """The constrained output of the drive-limit histories for aggregation ``agg`` (relative to a chain)."""
    return "drive_limits.g" if agg.output == "histories.g" else agg.output.replace("aggregate.", "drive_aggregate.", 1)


def add_drive_limits(group: om.Group, case: Case, agg, settings, n_t: int, declare: bool) -> None:
    """[drives]: the drive limits of one task (``drive_limits``, on the chain's grid) and their aggregate over
    time (``drive_aggregate``, the case's aggregation); the ratings are connected by the caller."""
    t = case.time_grid_s
    _, qd, qdd = case.make_trajectory().joint_motion(t)
    n = case.drives.n_joints
    group.add_subsystem("drive_limits", DriveLimits(theta_dot=np.asarray(qd, dtype=float).reshape(len(t), n),
                                                     theta_ddot=np.asarray(qdd, dtype=float).reshape(len(t), n)))
    group.connect("simulation.torque", "drive_limits.torque")
    component = agg.make(2 * n, len(t), settings)
    if component is not None:
        group.add_subsystem("drive_aggregate", component)
        group.connect("drive_limits.g", "drive_aggregate.g")
    if declare:
        key = "lower" if agg.sense == "lower" else "upper"
        group.add_constraint(drive_output(agg), **{key: agg.bound(n_t, settings)}, ref=agg.ref(settings))
        group.add_constraint("drive_limits.g_rms", lower=0.0)
        sized = list(case.drives.sized_joints)
        if sized:       # a fixed unit's speed limit does not depend on the design: checked, not constrained
            group.add_constraint("drive_limits.g_speed", lower=0.0, indices=sized)


def needs_normal_stress(case: Case) -> bool:
    """The buckling or fatigue constraint is on: the chain's recovery outputs the normal stress."""
    return bool(case.constraints.local_buckling or case.constraints.fatigue_life_h > 0)


def normal_stress_output(case: Case) -> str:
    """The recovery output of the normal stress (the planar fibre stress is one)."""
    return kind_parts(case).normal_stress


class TaskChain(om.Group):
    """One task's chain (simulation -> recovery -> histories -> aggregate) in a multi-task design."""

    def initialize(self):
        self.options.declare("case", types=Case, desc="the single-task case of this task (Case.for_task)")
        declare_options(self.options, ("aggregation",))
        self.options.declare("settings", types=dict, desc="aggregation settings (aggregation_settings)")
        self.options.declare("simulation_options", types=dict,
                             desc="the simulation's options (SIMULATION_OPTIONS)")
        self.options.declare("declare_problem", types=bool, default=True, desc="declare the task's constraints")

    def setup(self):
        o = self.options
        add_task_chain(self, o["case"], o["simulation_options"], aggregation(o["aggregation"]), o["settings"],
                       o["declare_problem"])


class ArmDesignGroup(om.Group):
    """Design variables, weight, simulated response, recovered stresses and deviation, constraint histories
    and their aggregation over time."""

    def __init__(self, **kwargs):
        if "ks_rho" in kwargs:          # the old name of the option rho (still works, with a DeprecationWarning)
            warn_old_name("ks_rho")
            old, rho = kwargs.pop("ks_rho"), kwargs.get("rho")
            if old is not None and rho is not None and old != rho:
                raise ValueError(f"ks_rho = {old!r} and rho = {rho!r}: the KS factor given twice with two values "
                                 f"(ks_rho is the old name of rho); pass rho")
            kwargs["rho"] = old if rho is None else rho
        super().__init__(**kwargs)

    def initialize(self):
        self.options.declare("case", types=Case, desc="the validated case")
        # aggregation, rho, derivatives, method, first_step_mm, on_failure, fd_step, fd_form, fd_step_calc: the
        # design problem's options, declared once (om_flexarm.components.options); rho None: aggregation_options'
        # rho, default 50 (both with two values: refused)
        declare_options(self.options, GROUP_OPTIONS)
        self.options.declare("aggregation_options", types=dict, default={},
                             desc="settings of the aggregation (see aggregation_settings)")
        self.options.declare("declare_problem", types=bool, default=True,
                             desc="declare the design variables, objective and constraints")

    @property
    def aggregation(self):
        """The registry entry of this group's aggregation."""
        return aggregation(self.options["aggregation"])

    @property
    def objective_output(self) -> str:
        """The objective's output: the links' weight, or with ``[design] objective = "moving-mass"`` the
        weight of the links and the drives (N), with ``"cycle-time"`` the motion time T (s), with
        ``"weight-and-time"`` the weighted sum W + time_weight_N_s T (N)."""
        return {"moving-mass": "objective.moving_weight", "cycle-time": "design.T",
                "weight-and-time": "objective.weight_and_time"}.get(self.options["case"].design.objective,
                                                                    "geometry.weight")

    @property
    def objective_units(self) -> str:
        """The objective's units: s for 'cycle-time', N otherwise."""
        return "s" if self.options["case"].design.objective == "cycle-time" else "N"

    def codesigned_case(self, case: Case, get) -> Case:
        """``case`` at the current co-design variables of this group (the controller's gains, the motion time),
        ``get(name, units)`` reading this group's outputs; ``case`` itself where there are none."""
        if case.design.gains_free:
            ki = get("design.ki", "N*m/(rad*s)") if case.integral_joints else None
            case = case.with_gains(get("design.kp", "N*m/rad"), get("design.kd", "N*m*s/rad"), ki)
        if case.design.duration_free:
            case = case.with_duration(float(get("design.T", "s")[0]))
        return case

    @property
    def task_prefixes(self) -> tuple[str, ...]:
        """Path of each task's chain relative to this group: ('',) for one task, ('tasks.<name>.', ...)."""
        case = self.options["case"]
        if not case.is_multi_task:
            return ("",)
        return tuple(f"tasks.{t.name}." for t in case.task_list)

    def drive_aggregates(self) -> list:
        """The aggregate of the drive limits of every task ([drives] with an aggregating component; else [])."""
        case = self.options["case"]
        if case.drives is None or self.aggregation.output == "histories.g":
            return []
        return self.task_subsystems("drive_aggregate")

    @property
    def task_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.options["case"].task_list)

    def task_subsystems(self, name: str) -> list:
        """The subsystem ``name`` ('simulation', 'aggregate', ...) of every task's chain, in task order."""
        out = []
        for prefix in self.task_prefixes:
            system = self
            for part in (prefix + name).split("."):
                system = getattr(system, part)
            out.append(system)
        return out

    @property
    def settings(self) -> dict:
        """The aggregation settings in force (rho included)."""
        rho = self.options["rho"]
        return settings_with_rho(self.options["aggregation_options"], None if rho is None else float(rho))

    def setup(self):
        opts = self.options
        case = opts["case"]
        agg, settings = self.aggregation, self.settings
        design = self.add_subsystem("design", om.IndepVarComp())
        what = ("outer dimensions, then wall thicknesses, of the design segments" if case.wall_free
                else "outer diameters of the design segments")
        design.add_output("D", val=case.initial_diameters_m * 1e3, units="mm",
                          desc=f"{what} (" + ", ".join(case.design_labels) + ")")
        self.add_subsystem("geometry", kind_parts(case).geometry(case=case))
        codesign = self._add_codesign_outputs(case, design)
        drives = case.drives
        if drives is not None:
            design.add_output("T_drive", val=np.asarray(drives.rated_torque_Nm), units="N*m",
                              desc="rated torque of each joint's drive, from the base")
            self.add_subsystem("drive_sizing", DriveSizing(drives=drives))
            self.connect("design.T_drive", "drive_sizing.rated_torque")
        if case.constraints.local_buckling:        # before the tasks: their histories read its sigma_cr
            self.add_subsystem("buckling", BucklingStress(case=case))
        recovery_design_input = kind_parts(case).recovery_design
        if case.is_multi_task:
            tasks = self.add_subsystem("tasks", om.ParallelGroup())
            for k, task in enumerate(case.task_list):
                tasks.add_subsystem(task.name, TaskChain(
                    case=case.for_task(k), aggregation=opts["aggregation"], settings=settings,
                    simulation_options={k_: opts[k_] for k_ in SIMULATION_OPTIONS},
                    declare_problem=opts["declare_problem"]))
                self.connect("design.D", f"tasks.{task.name}.simulation.D")
                self.connect(recovery_design_input[0], f"tasks.{task.name}.recovery." + recovery_design_input[1])
        else:
            add_task_chain(self, case.for_task(0), opts, agg, settings, opts["declare_problem"])
            self.connect("design.D", "simulation.D")
            self.connect(recovery_design_input[0], "recovery." + recovery_design_input[1])
        self.connect("design.D", "geometry.D")
        for name in codesign:
            for prefix in self.task_prefixes:
                self.connect(f"design.{name}", f"{prefix}simulation.{name}")
        if drives is not None:
            for prefix in self.task_prefixes:
                self.connect("design.T_drive", f"{prefix}simulation.drive_rated_torque")
                for name in ("peak_torque", "rated_torque_limit", "rotor_inertia", "max_speed"):
                    self.connect(f"drive_sizing.{name}", f"{prefix}drive_limits.{name}")
        if case.design.objective == "moving-mass":
            self.add_subsystem("objective", om.ExecComp("moving_weight = link_weight + drive_weight",
                                                        moving_weight={"units": "N"}, link_weight={"units": "N"},
                                                        drive_weight={"units": "N"}))
            self.connect("geometry.weight", "objective.link_weight")
            self.connect("drive_sizing.weight", "objective.drive_weight")
        if case.design.objective == "weight-and-time":
            w = float(case.design.time_weight_N_s)
            self.add_subsystem("objective", om.ExecComp(f"weight_and_time = weight + {w!r} * T",
                                                        weight_and_time={"units": "N"}, weight={"units": "N"},
                                                        T={"units": "s"}))
            self.connect("geometry.weight", "objective.weight")
            self.connect("design.T", "objective.T")
        self._add_design_checks(case, opts)
        if opts["declare_problem"]:
            d0_mm = case.initial_diameters_m * 1e3
            lower_m, upper_m = case.design_bounds_m
            self.add_design_var("design.D", lower=lower_m * 1e3, upper=upper_m * 1e3, ref=d0_mm, units="mm")
            self._declare_codesign(case, codesign)      # after the diameters: the design vector starts with D
            if case.design.objective == "cycle-time":
                # scaled so that SLSQP's first step shortens T by a tenth of T0 (x_T = T / T0 = 1 at the start)
                self.add_objective("design.T", ref=10.0 * case.duration_s, units="s")
            else:
                self.add_objective(self.objective_output, ref=objective_ref(case, opts["first_step_mm"]), units="N")
            if drives is not None and drives.sized_joints:
                sized = list(drives.sized_joints)
                lo, hi = drives.catalog.rated_range_Nm
                self.add_design_var("design.T_drive", lower=lo, upper=hi, indices=sized, units="N*m",
                                    ref=np.asarray(drives.rated_torque_Nm)[sized])
            if case.wall_free:
                # t <= max_wall_ratio * side: linear, so SLSQP's iterates keep every section valid
                self.add_constraint("geometry.wall_margin", lower=0.0, linear=True, ref=1e-3, units="m")
        if opts["declare_problem"] and case.constraints.fatigue_life_h > 0:
            self.add_constraint("fatigue.g", lower=0.0)
        if opts["derivatives"] == "fd-totals":
            self.approx_totals(method="fd", step=opts["fd_step"], form=opts["fd_form"],
                               step_calc=opts["fd_step_calc"])

    def _add_codesign_outputs(self, case: Case, design) -> dict:
        """The co-design variables' outputs of ``design`` ([design] gains = "free": kp, kd (and ki) per joint in
        SI units; a time objective: the motion time T), as {name: initial value}."""
        out = {}
        if case.design.gains_free:
            ctrl = case.simulation.control
            out["kp"] = np.asarray(ctrl.kp_Nm_rad, dtype=float)
            out["kd"] = np.asarray(ctrl.kd_Nms_rad, dtype=float)
            design.add_output("kp", val=out["kp"], units="N*m/rad", desc="proportional gain of each joint")
            design.add_output("kd", val=out["kd"], units="N*m*s/rad", desc="derivative gain of each joint")
            if case.integral_joints:
                out["ki"] = np.asarray(ctrl.ki_Nm_rad_s, dtype=float)
                design.add_output("ki", val=out["ki"], units="N*m/(rad*s)", desc="integral gain of each joint")
        if case.design.duration_free:
            out["T"] = np.array([case.duration_s])
            design.add_output("T", val=case.duration_s, units="s", desc="motion time T of the task")
        return out

    def _declare_codesign(self, case: Case, codesign: dict) -> None:
        """The co-design variables as design variables, each scaled by its initial value (x = 1 at the start, so
        that the move limit moves a gain by at most that fraction of itself per step: log-like steps), the
        gains within a factor ``gain_range`` of their initial values, T within [min_duration_s, max_duration_s];
        and the weight limit of the time objectives."""
        d = case.design
        units = {"kp": "N*m/rad", "kd": "N*m*s/rad", "ki": "N*m/(rad*s)", "T": "s"}
        for name, g0 in codesign.items():
            if name == "T":
                self.add_design_var("design.T", lower=d.min_duration_s, upper=d.max_duration_s, ref=g0[0],
                                    units="s")
                continue
            idx = list(case.integral_joints) if name == "ki" else list(range(g0.size))
            g = g0[idx]
            self.add_design_var(f"design.{name}", lower=g / d.gain_range, upper=g * d.gain_range, ref=g,
                                indices=idx, units=units[name])
        if d.max_weight_N > 0:
            self.add_constraint("geometry.weight", upper=d.max_weight_N, ref=d.max_weight_N, units="N")

    def _add_design_checks(self, case: Case, opts) -> None:
        """The connections of the buckling stress of every stress point (``buckling``, to every task's histories)
        and the fatigue constraint over the duty cycle (``fatigue``, after the tasks: from every task's normal
        stress), when the case asks."""
        if case.constraints.local_buckling:
            self.connect("design.D", "buckling.D")
            for prefix in self.task_prefixes:
                self.connect("buckling.sigma_cr", f"{prefix}histories.sigma_cr")
        if case.constraints.fatigue_life_h > 0:
            agg, settings = self.aggregation, self.settings
            n_t = tuple((agg.chain_case(case.for_task(k), settings) if opts["method"] == "dynamic"
                         else case.for_task(k)).simulation.n_time_points for k in range(len(case.task_list)))
            self.add_subsystem("fatigue", FatigueDamage(case=case, n_time_points=n_t))
            for k, prefix in enumerate(self.task_prefixes):
                self.connect(f"{prefix}{normal_stress_output(case)}", f"fatigue.stress_{k}")
