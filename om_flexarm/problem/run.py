"""run_problem: run any design Problem whose model holds an :class:`~om_flexarm.components.ArmDesignGroup`,
record its optimum, check it on a finer time grid and summarise it (:class:`OptimizationResult`).

Everything it needs is read from the group (case, aggregation and its settings, derivatives) and the
driver (its result and recorders), so a Problem built by hand works as well as one from
:func:`om_flexarm.build_problem`.
"""
from __future__ import annotations

import contextlib
import sys
import time
import weakref
from dataclasses import asdict, dataclass, field

import numpy as np
import openmdao.api as om
from openmdao.utils.record_util import create_local_meta

from ..case import Case
from ..components.arm_design_group import ArmDesignGroup, drive_output
from ..components.drive_limits import drive_limit_labels, drive_limit_values
from ..components.arm_simulation import MODEL_FAILURES
from ..case.drives import drive_torque
from ..constraints.histories import (SETTLE_LABEL, buckling_rows, constraint_histories, constraint_labels, rms_torque,
                                    settle_row, settle_start, settling, torque_histories,
                                    torque_labels)
from ..model.buckling import buckling_check, critical_stresses
from ..model.fatigue import fatigue_check
from ..model.recovery import ValidityError
from ..model.threads import single_threaded_blas
from ..model.trajectory import ShapedTrajectory
from .adaptive import run_driver_adaptive
from .move_limit import MoveLimitedSLSQP
from .progress import BannerFilter


@dataclass
class OptimizationResult:
    """What one optimisation run found, in SI units except the diameters (mm)."""

    aggregation: str
    ks_rho: float | None
    derivatives: str
    success: bool
    exit_status: str
    message: str
    weight_N: float
    diameters_mm: list
    iterations: int                 # SLSQP major iterations (comparable with the paper's NLPQL count)
    model_evaluations: int          # driver model evaluations (one recorded driver case each)
    gradient_evaluations: int
    simulations: int                # simulations actually run, finite differences included
    simulation_failures: int
    max_deviation_m: float          # on the N_t samples; with a posture method, the dynamic check's (fine grid)
    max_abs_stress_Pa: float        # ... likewise
    critical_stress_point: str
    # three kinds of margin (g >= 0 feasible), each the smallest over the tasks:
    constraint_min: float           # the optimiser's aggregated (equivalent) constraint g_bar, what SLSQP holds >= 0
    wall_s: float
    recorder: str | None = None
    design_labels: list = field(default_factory=list)
    # the optimum re-simulated on a 10x finer time grid (fine_grid_check)
    fine_n_time_points: int = 0
    fine_constraint_min: float | None = None   # the true worst constraint between the samples (>= 0 feasible)
    fine_worst_constraint: str = ""
    fine_max_deviation_m: float | None = None
    fine_max_abs_stress_Pa: float | None = None
    fine_critical_stress_point: str = ""
    fine_active_constraints: dict = field(default_factory=dict)   # label -> margin, active or violated
    fine_near_constraints: dict = field(default_factory=dict)     # label -> margin, within 5 % of the limit
    fine_validity: str = ""          # why the final design is outside the model's validity range ("" if inside)
    rho_history: list = field(default_factory=list)   # ks-adaptive: rho of each SLSQP round
    optimizer: str = "SLSQP"   # 'SLSQP', or 'SLSQP, move limit 0.2, up to 3 confirming restarts' (problem.move_limit)
    critical_task: str = ""          # the task with the smallest fine-grid margin (else the sampled one)
    task_constraint_min: dict = field(default_factory=dict)   # task name -> its aggregated constraint g_bar
    sampled_constraint_min: float | None = None   # min of every constraint history over the model's samples
    task_sampled_constraint_min: dict = field(default_factory=dict)   # task name -> its sampled minimum
    task_fine_constraint_min: dict = field(default_factory=dict)      # task name -> its fine-grid minimum
    feasible: bool | None = None    # the fine-grid check found no violated constraint (None: not checked)
    method: str = "dynamic"         # the design basis (build_problem's method)
    # a posture method (static-postures, quasi-static-postures): the posture model's own numbers at the optimum
    # (max_deviation_m and max_abs_stress_Pa are then the dynamic check's)
    posture_max_deviation_m: float | None = None
    posture_max_abs_stress_Pa: float | None = None
    posture_critical_stress_point: str = ""
    objective: str = "link-weight"  # what was minimised ([design] objective): 'link-weight', 'moving-mass', ...
    objective_N: float | None = None                  # its value at the final design (N; None for 'cycle-time')
    # co-design (docs/co-design.md): the free controller gains (label -> SI value) and the motion time T
    gains: dict = field(default_factory=dict)
    duration_s: float | None = None
    drives: list = field(default_factory=list)        # [drives]: one entry per joint (drive_entries)
    drive_mass_kg: float | None = None                # [drives]: the mass of every drive
    continuous_design: dict = field(default_factory=dict)   # --drives catalog: the continuous optimum snapped from
    # design checks of the optimum on the fine grid (om_flexarm.model.buckling, om_flexarm.model.fatigue)
    buckling_margin_min: float | None = None    # 1 - compressive stress / local buckling stress (>= 0 holds)
    buckling_critical_point: str = ""
    fatigue_life_h: float | None = None         # shortest fatigue life over the duty cycle (None: not evaluated)
    fatigue_critical_point: str = ""
    fatigue_checks: dict = field(default_factory=dict)   # cycles per hour, required-life margin, notes
    # the post-motion window of the optimum on the fine-grid check (settling_report, the keys `simulate` reports;
    # with [[tasks]] the worst over them, each task's in task_settling); absent from to_dict() without a window
    max_deviation_in_motion_m: float | None = None
    residual_amplitude_m: float | None = None
    post_motion_window_s: float | None = None
    settle_tolerance_m: float | None = None      # with a tolerance: settling_time_s (None there: not settled)
    settling_time_s: float | None = None
    shaping: dict = field(default_factory=dict)  # [trajectory] shaping: the shaper and its cycle-time penalty
    task_settling: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """A JSON-ready dict: non-finite numbers become None; the settling keys only where the case simulates a
        window after the motion (``settle_tolerance_m`` and ``settling_time_s`` only with a tolerance), as in
        ``simulate``'s JSON."""
        def clean(v):
            if isinstance(v, float) and not np.isfinite(v):
                return None
            if isinstance(v, list):
                return [clean(x) for x in v]
            return v
        out = {k: clean(v) for k, v in asdict(self).items()}
        absent = [k for k in ("shaping", "task_settling") if not out[k]]
        if self.post_motion_window_s is None:
            absent += ["max_deviation_in_motion_m", "residual_amplitude_m", "post_motion_window_s"]
        if self.settle_tolerance_m is None:
            absent += ["settle_tolerance_m", "settling_time_s"]
        return {k: v for k, v in out.items() if k not in absent}


def _gains(case: Case) -> dict:
    """The free controller gains of ``case`` (at the final design), label -> SI value ({} with fixed gains)."""
    if not case.design.gains_free:
        return {}
    ctrl = case.simulation.control
    values = list(ctrl.kp_Nm_rad) + list(ctrl.kd_Nms_rad) + [ctrl.ki_Nm_rad_s[j] for j in case.integral_joints]
    return {label: float(v) for label, v in zip(case.gain_labels, values)}


def optimizer_label(driver) -> str:
    """The driver's optimiser in words: 'SLSQP, move limit 0.2, up to 3 confirming restarts', 'SLSQP', ...
    (the restarts run only while SLSQP succeeds and a restart moves the objective; the result's message says
    how many ran)."""
    opt = driver.options["optimizer"] if "optimizer" in driver.options else type(driver).__name__
    if isinstance(opt, MoveLimitedSLSQP):
        return f"SLSQP, move limit {opt.fraction:g}, up to {opt.confirm} confirming restarts"
    return str(opt)


def design_group(prob: om.Problem) -> ArmDesignGroup:
    """The ArmDesignGroup of ``prob``'s model (the model itself or a subsystem); exactly one is expected."""
    groups = [s for s in prob.model.system_iter(include_self=True, recurse=True, typ=ArmDesignGroup)]
    if len(groups) != 1:
        raise ValueError(f"run_problem: expected a model with one ArmDesignGroup, found {len(groups)}")
    return groups[0]


def fine_case(case: Case, factor: int = 10) -> Case:
    """``case`` with ``factor (N_t - 1) + 1`` output time points (the same integrator and step)."""
    return case.with_motion_points(factor * (case.simulation.n_time_points - 1) + 1)


def response_constraints(case: Case, response, design_m=None) -> tuple[np.ndarray, tuple[str, ...]]:
    """Every normalised constraint of ``case`` on a response (feasible when >= 0) and its labels: the
    histories (stresses, deviation, peak torques, local buckling with ``[constraints] local_buckling``, for
    which ``design_m`` is the response's design vector in m) and the RMS torques (constant rows)."""
    stress = response.constrained_stress_Pa      # the kind's (om_flexarm.case.kind): von Mises in 3-D
    g = constraint_histories(stress, response.deviation_m, float(case.constraints.allowable_stress_Pa),
                             float(case.constraints.max_deviation_m))
    labels = constraint_labels(case.stress_labels)
    act = case.actuators
    if act.limited("peak"):
        g = np.vstack([g, torque_histories(response.torques_Nm, act.limited("peak"), act.peak_torque_Nm)])
        labels += torque_labels(act.limited("peak"))
    if case.constraints.local_buckling:       # the buckling rows of the histories (normal stress in both models)
        if design_m is None:
            raise ValueError("response_constraints: expected the design vector (design_m) of a case with "
                             "constraints.local_buckling")
        g = np.vstack([g, buckling_rows(response.stress_Pa, critical_stresses(case, np.asarray(design_m, float)))])
        labels += tuple(f"{p} buckling" for p in case.stress_labels)
    c = case.constraints
    if c.settling:                        # after the buckling rows, as in ConstraintHistories
        start = settle_start(response.t_s, case.duration_s, c.settle_time_s)
        g = np.vstack([g, settle_row(response.deviation_m, start, float(c.settle_tolerance_m))])
        labels += (SETTLE_LABEL,)
    rms = act.limited("rms")
    if rms:
        margin = 1.0 - rms_torque(response.torques_Nm[:, list(rms)]) / np.asarray([act.rms_torque_Nm[j] for j in rms])
        g = np.vstack([g, np.repeat(margin[:, None], g.shape[1], axis=1)])
        labels += tuple(f"joint {j + 1} rms(tau)<=limit" for j in rms)
    if case.drives is not None:          # the drives at their sizes in the case (Case.with_drive_sizes)
        g_d, g_rms, g_speed = _drive_values(case, response)
        g = np.vstack([g, g_d, np.repeat(np.concatenate([g_rms, g_speed])[:, None], g.shape[1], axis=1)])
        labels += drive_limit_labels(case.drives.n_joints)
    return g, labels


def settling_report(case: Case, response) -> dict:
    """The post-motion window of a response of single-task ``case`` (:func:`om_flexarm.constraints.histories.settling`:
    the peak during the motion, the residual amplitude after T + settle time, the settling time with a tolerance);
    {} without a simulated window after the motion."""
    c = case.constraints
    out = settling(response.t_s, response.deviation_m, case.duration_s, c.settle_time_s, c.settle_tolerance_m)
    trajectory = case.make_trajectory()
    if isinstance(trajectory, ShapedTrajectory):        # [trajectory] shaping: the shaper and its cycle-time penalty
        out["shaping"] = trajectory.shaper.summary()
    return out


def worst_settling(reports: dict) -> dict:
    """The post-motion windows of several tasks (name -> :func:`settling_report`) in one: the largest peak during
    the motion and residual amplitude, the shortest simulated window, the longest settling time (None if a task
    has not settled), and ``task_settling``, each task's report."""
    if not reports:
        return {}
    rs = list(reports.values())
    out = {"max_deviation_in_motion_m": max(r["max_deviation_in_motion_m"] for r in rs),
           "post_motion_window_s": min(r["post_motion_window_s"] for r in rs),
           "residual_amplitude_m": (None if any(r["residual_amplitude_m"] is None for r in rs) else
                                    max(r["residual_amplitude_m"] for r in rs)),
           "task_settling": dict(reports)}
    if all("settling_time_s" in r for r in rs):
        times = [r["settling_time_s"] for r in rs]
        out.update({"settle_tolerance_m": rs[0]["settle_tolerance_m"],
                    "settling_time_s": None if None in times else max(times)})
    return out


def _drive_motion(case: Case, t_s):
    n = case.drives.n_joints
    _, qd, qdd = case.make_trajectory().joint_motion(np.asarray(t_s))
    return np.asarray(qd, dtype=float).reshape(len(t_s), n), np.asarray(qdd, dtype=float).reshape(len(t_s), n)


def _drive_values(case: Case, response):
    props = case.drives.properties()
    qd, qdd = _drive_motion(case, response.t_s)
    return drive_limit_values(response.torques_Nm, qd, qdd, np.array([p.peak_torque_Nm for p in props]),
                              np.array([p.rated_torque_Nm for p in props]),
                              np.array([p.rotor_inertia_kg_m2 for p in props]),
                              np.array([p.max_speed_rad_s for p in props]))


def drive_usage(case: Case, response) -> dict:
    """What the task asks of each drive (N m, rad/s): ``peak`` max |tau + J theta_ddot|, ``rms`` its RMS,
    ``speed`` max |theta_dot|, ``line`` max (|tau_drive| / peak + |theta_dot| / max speed) (at most 1 on the
    drive's torque-speed line), one value per joint."""
    props = case.drives.properties()
    qd, qdd = _drive_motion(case, response.t_s)
    tau = drive_torque(response.torques_Nm, qdd, [p.rotor_inertia_kg_m2 for p in props])
    line = (np.abs(tau) / np.array([p.peak_torque_Nm for p in props])
            + np.abs(qd) / np.array([p.max_speed_rad_s for p in props]))
    return {"peak": np.max(np.abs(tau), axis=0), "rms": rms_torque(tau), "speed": np.max(np.abs(qd), axis=0),
            "line": np.max(line, axis=0)}


def drive_entries(case: Case, usages) -> list[dict]:
    """The JSON ``drives`` of a design: one entry per joint with its drive and what the tasks ask of it (the
    largest over ``usages``, one :func:`drive_usage` per task)."""
    out = []
    for j, p in enumerate(case.drives.properties()):
        out.append({"joint": j + 1, "name": p.name, "sized": p.sized, "rated_torque_Nm": p.rated_torque_Nm,
                    "peak_torque_Nm": p.peak_torque_Nm, "max_speed_rad_s": p.max_speed_rad_s, "mass_kg": p.mass_kg,
                    "rotor_inertia_kg_m2": p.rotor_inertia_kg_m2,
                    "carried_by": "ground" if j == 0 else f"tip of link {j}",
                    "peak_torque_used": max(float(u["peak"][j]) for u in usages) if usages else None,
                    "rms_torque_used": max(float(u["rms"][j]) for u in usages) if usages else None,
                    "peak_speed_used_rad_s": max(float(u["speed"][j]) for u in usages) if usages else None,
                    "torque_speed_used": max(float(u["line"][j]) for u in usages) if usages else None})
    return out


ACTIVE_MARGIN = 1e-3   # a constraint with a margin below this is active (or violated) at a design
NEAR_MARGIN = 0.05     # ... and below this, near its limit (named beside the violated ones of an infeasible end)


def fine_grid_check(case: Case, diameters_m, factor: int = 10, keep_stress: bool = False) -> dict:
    """Re-simulate a design on a ``factor`` times finer output grid: the true worst constraint.

    Returns ``fine_n_time_points``, ``fine_constraint_min`` (min over every constraint and time point,
    feasible when >= 0), ``fine_worst_constraint`` (its label), ``fine_max_deviation_m`` and
    ``fine_max_abs_stress_Pa``, ``settling`` (:func:`settling_report` of the fine response: {} without a window
    after the motion), and ``fine_active_constraints``: label -> margin of the (at most 8) most
    critical constraints whose margin is below :data:`ACTIVE_MARGIN` (active, or violated when < 0), and the
    local buckling check (``buckling_margin_min``, ``buckling_critical_point``, ``buckling_stress_min_Pa``;
    :mod:`om_flexarm.model.buckling`); ``keep_stress``: also the normal-stress history (``_normal_stress``).
    """
    fine = fine_case(case, factor)
    r = fine.simulate(np.asarray(diameters_m, dtype=float))
    g, labels = response_constraints(case, r, diameters_m)
    try:
        r.check_validity()
        validity = ""
    except ValidityError as exc:        # the margins are still reported (they say what is violated)
        validity = str(exc)
    j, _ = np.unravel_index(np.argmin(g), g.shape)
    row_min = g.min(axis=1)
    active = [k for k in np.argsort(row_min) if row_min[k] < ACTIVE_MARGIN][:8]
    near = [k for k in np.argsort(row_min) if ACTIVE_MARGIN <= row_min[k] < NEAR_MARGIN][:8]
    return {"fine_n_time_points": int(fine.n_output_points),
            "fine_constraint_min": float(g.min()),
            "fine_worst_constraint": labels[j],
            "fine_active_constraints": {labels[k]: float(row_min[k]) for k in active},
            "fine_near_constraints": {labels[k]: float(row_min[k]) for k in near},
            "fine_max_deviation_m": float(np.max(r.deviation_m)),
            "fine_max_abs_stress_Pa": float(r.max_abs_stress_Pa),
            "fine_critical_stress_point": str(r.critical_stress_point),
            "fine_validity": validity,
            **({"drive_usage": drive_usage(case, r)} if case.drives is not None else {}),
            "settling": settling_report(case, r),     # {} without a window after the motion
            **buckling_check(case, diameters_m, r.stress_Pa),      # the normal (fibre) stress in both models
            **({"_normal_stress": r.stress_Pa} if keep_stress else {})}


def _design_checks(case: Case, checks: list) -> dict:
    """Buckling (the smallest margin over the tasks) and fatigue (one duty cycle of every task) of the fine-grid
    checks; every ``fine_grid_check``'s private stress history is removed."""
    stresses = [c.pop("_normal_stress") for c in checks]
    k = int(np.argmin([c["buckling_margin_min"] for c in checks]))
    prefix = f"{case.task_list[k].name}: " if case.is_multi_task else ""
    out = {"buckling_margin_min": checks[k]["buckling_margin_min"],
           "buckling_critical_point": prefix + checks[k]["buckling_critical_point"]}
    for c in checks:
        for key in ("buckling_margin_min", "buckling_critical_point", "buckling_stress_min_Pa"):
            c.pop(key, None)
    fat = fatigue_check(case, stresses)
    out["fatigue_life_h"] = fat.pop("fatigue_life_h")
    out["fatigue_critical_point"] = fat.pop("fatigue_critical_point")
    out["fatigue_checks"] = fat
    return out


def _recorder_files(prob: om.Problem) -> list[str]:
    # OpenMDAO keeps a driver's recorders in its recording manager (no public accessor)
    return [str(r._filepath) for r in prob.driver._rec_mgr if isinstance(r, om.SqliteRecorder)]


ITERATIONS_NOTE = " [{} SLSQP iterations]"      # appended to the recorded message; figures.recordings reads it


def _record_final(prob: om.Problem, name: str, success: bool, message: str, iterations: int):
    """Record the problem case ``name`` with the run's outcome in the case's own ``success`` and ``msg``
    fields (``om.CaseReader(...).get_case('final').success``), which Problem.record leaves at 1 and ''; the
    message ends with the SLSQP iteration count as the optimiser reported it (:data:`ITERATIONS_NOTE`)."""
    meta = create_local_meta(name)
    meta["success"], meta["msg"] = int(success), message + ITERATIONS_NOTE.format(iterations)
    prob._get_recorder_metadata = lambda case_name: meta      # the instance hook Problem.record asks
    try:
        prob.record(name)
    finally:
        del prob._get_recorder_metadata


_FINISHED = weakref.WeakSet()      # recorded problems that have run (their recorders are closed)


def run_problem(prob: om.Problem, final_case: str = "final", progress=None) -> OptimizationResult:
    """Run the driver, record the final design as the problem case ``final_case`` (its ``success`` and
    ``msg`` fields say whether the run converged), close the recorders.

    ``progress``: a stream for the adaptive-KS round lines (default: stdout when the problem prints
    progress lines, else silent).  BLAS runs single-threaded (:mod:`om_flexarm.model.threads`), so the
    numbers do not depend on the thread settings.  A recorded problem runs once: a second call raises
    RuntimeError (its recorders are closed after the first run; it would record nothing).
    """
    group = design_group(prob)
    if prob in _FINISHED:
        raise RuntimeError("run_problem: this recorded problem has run already and its recording is closed; a "
                           "second run would record nothing: build a new problem (om_flexarm.build_problem)")
    recorded = bool(_recorder_files(prob))
    with single_threaded_blas():
        out = _run(prob, group, final_case, progress)
    if recorded:
        _FINISHED.add(prob)
    return out


def _run(prob, group, final_case, progress) -> OptimizationResult:
    p = f"{group.pathname}." if group.pathname else ""
    case, agg, settings = group.options["case"], group.aggregation, group.settings
    sims = group.task_subsystems("simulation")
    sims0 = [(s.n_simulations, s.n_failures) for s in sims]
    recorders = _recorder_files(prob)
    if progress is None and any(type(r).__name__ == "ProgressReporter" for r in prob.driver._rec_mgr):
        progress = True
    start = time.perf_counter()
    # ScipyOptimizeDriver prints its own 'Optimization FAILED.' banner; the result says it once, in our words
    with contextlib.redirect_stdout(BannerFilter(sys.stdout)):
        if agg.adaptive:
            result = run_driver_adaptive(prob, group, settings, progress=progress)
        else:
            result = prob.run_driver()
        sys.stdout.flush()
    wall = time.perf_counter() - start
    # leave the model at the optimum (SLSQP's last evaluation may be a line-search trial point)
    prob.run_model(reset_iter_counts=False)
    scipy_result = getattr(prob.driver, "_scipy_optimize_result", None)
    names = group.task_names
    if case.drives is not None:           # the drives at the final sizes
        case = case.with_drive_sizes(prob.get_val(f"{p}design.T_drive", units="N*m"))
    case = group.codesigned_case(case, lambda name, units: prob.get_val(f"{p}{name}", units=units))
    margins, sampled = {}, {}        # the aggregated constraint g_bar, and the minimum over the samples
    for k, (name, task) in enumerate(zip(names, group.task_prefixes)):
        n_t = case.for_task(k).n_output_points
        values = [np.min(agg.margins(prob.get_val(f"{p}{task}{agg.output}"), n_t, settings))]
        samples = [np.min(prob.get_val(f"{p}{task}histories.g"))]
        if case.actuators.limited("rms"):
            values.append(np.min(prob.get_val(f"{p}{task}histories.g_rms")))
            samples.append(values[-1])
        if case.drives is not None:
            values.append(np.min(agg.margins(prob.get_val(f"{p}{task}{drive_output(agg)}"), n_t, settings)))
            values.append(np.min(prob.get_val(f"{p}{task}drive_limits.g_rms")))
            values.append(np.min(prob.get_val(f"{p}{task}drive_limits.g_speed")))
            samples += values[-2:]
        margins[name] = float(min(values))
        sampled[name] = float(min(samples))
    failed = any(prob.get_val(f"{p}{t}simulation.failed")[0] > 0 for t in group.task_prefixes)
    success = bool(result.success) and not failed
    message = str(getattr(result, "message", getattr(scipy_result, "message", "")))
    checks = []
    usages = []                           # [drives]: what each task asks of the drives (fine grid)
    if failed:
        fine = {"fine_worst_constraint": "not checked: the simulation failed at the final design"}
    else:
        try:
            checks = [fine_grid_check(case.for_task(k), prob.get_val(f"{p}design.D", units="m"), keep_stress=True)
                      for k in range(len(names))]
            usages = [c.pop("drive_usage") for c in checks if "drive_usage" in c]
            settles = {n: c.pop("settling") for n, c in zip(names, checks)}
            design_checks = _design_checks(case, checks)
            k_fine = int(np.argmin([c["fine_constraint_min"] for c in checks]))
            fine = dict(checks[k_fine])
            fine.update(design_checks)
            if case.is_multi_task:
                fine.update(worst_settling({n: r for n, r in settles.items() if r}))
            else:
                fine.update(settles[names[0]])
            if case.is_multi_task:
                fine["fine_worst_constraint"] = f"{names[k_fine]}: {fine['fine_worst_constraint']}"
                fine["fine_max_deviation_m"] = max(c["fine_max_deviation_m"] for c in checks)
                k_stress = int(np.argmax([c["fine_max_abs_stress_Pa"] for c in checks]))
                fine["fine_max_abs_stress_Pa"] = checks[k_stress]["fine_max_abs_stress_Pa"]
                fine["fine_critical_stress_point"] = f"{names[k_stress]}: {checks[k_stress]['fine_critical_stress_point']}"
                for key in ("fine_active_constraints", "fine_near_constraints"):
                    fine[key] = {f"{n}: {label}": v for n, c in zip(names, checks) for label, v in c[key].items()}
                fine["fine_validity"] = "; ".join(f"{n}: {c['fine_validity']}" for n, c in zip(names, checks)
                                                  if c["fine_validity"])
        except MODEL_FAILURES as exc:      # e.g. the final design is outside the small-deformation range
            checks = []
            fine = {"fine_worst_constraint": f"not checked: the fine-grid simulation failed ({exc})"}
            success = False
            message += f"; the final design cannot be checked: {exc}"
    if fine.get("fine_validity"):
        success = False
        message += f"; the final design is outside the model's range: {fine['fine_validity']}"
    if case.wall_free:          # t <= max_wall_ratio * side, a linear constraint SLSQP keeps; said if it did not
        margin = prob.get_val(f"{p}geometry.wall_margin", units="m")
        if np.min(margin) < -1e-9:
            success = False
            worst = int(np.argmin(margin))
            message += (f"; wall {case.design_labels[case.n_outer_dimensions + worst]} above design.max_wall_ratio "
                        f"by {-margin[worst] * 1e3:.3g} mm")
    task_fine = {n: c["fine_constraint_min"] for n, c in zip(names, checks)}
    critical = min(task_fine or sampled, key=(task_fine or sampled).get)
    k_crit = names.index(critical)
    response = sims[k_crit].last_response
    violated = [f"{label} ({v:+.3g})" for label, v in fine.get("fine_active_constraints", {}).items() if v < 0]
    if violated:
        message += "; infeasible at the final design: " + ", ".join(violated)
        near = [f"{label} ({v:+.3g})" for label, v in fine.get("fine_near_constraints", {}).items()]
        if near:
            message += "; near their limits there: " + ", ".join(near)
    if fine.get("fatigue_checks", {}).get("fatigue_margin", 0.0) < 0:      # the fine grid's peaks are higher
        message += (f"; fatigue life on the fine grid {fine['fatigue_life_h']:.4g} h, below the required "
                    f"{case.constraints.fatigue_life_h:g} h")
    feasible = (not violated) if checks else None
    if recorders:
        _record_final(prob, final_case, success, message, int(getattr(result, "nit", getattr(scipy_result, "nit", -1))))
    method = group.options["method"]
    model_deviation = max(float(prob.get_val(f"{p}{t}recovery.max_deviation", units="m")[0])
                          for t in group.task_prefixes)
    model_stress = max(float(prob.get_val(f"{p}{t}recovery.max_abs_stress", units="Pa")[0])
                       for t in group.task_prefixes)
    stress_point = response.critical_stress_point if response is not None and not failed else ""
    posture = {}
    if method != "dynamic":      # the posture model's numbers are named so; the plain ones are the dynamic check's
        posture = {"posture_max_deviation_m": model_deviation, "posture_max_abs_stress_Pa": model_stress,
                   "posture_critical_stress_point": stress_point}
        model_deviation = fine.get("fine_max_deviation_m") if checks else float("nan")
        model_stress = fine.get("fine_max_abs_stress_Pa") if checks else float("nan")
        stress_point = fine.get("fine_critical_stress_point", "")
    drives = {}
    if case.drives is not None:
        drives = {"drives": drive_entries(case, usages),
                  "drive_mass_kg": float(sum(d.mass_kg for d in case.drives.properties()))}
    out = OptimizationResult(
        aggregation=agg.name, derivatives=group.options["derivatives"],
        ks_rho=float(group.task_subsystems("aggregate")[0].options["rho"]) if agg.uses_rho else None,
        success=success, exit_status=str(result.exit_status), message=message,
        weight_N=float(prob.get_val(f"{p}geometry.weight", units="N")[0]),
        diameters_mm=[float(d) for d in prob.get_val(f"{p}design.D", units="mm")],
        iterations=int(getattr(result, "nit", getattr(scipy_result, "nit", -1))),
        model_evaluations=int(result.model_evals),
        gradient_evaluations=int(result.deriv_evals),
        simulations=sum(s.n_simulations - n0 for s, (n0, _) in zip(sims, sims0)),
        simulation_failures=sum(s.n_failures - f0 for s, (_, f0) in zip(sims, sims0)),
        max_deviation_m=model_deviation, max_abs_stress_Pa=model_stress,
        critical_stress_point=stress_point,
        constraint_min=min(margins.values()), wall_s=wall, recorder=recorders[0] if recorders else None,
        design_labels=list(case.design_labels), **fine,
        rho_history=list(getattr(result, "rho_history", [])), optimizer=optimizer_label(prob.driver),
        critical_task=critical if case.is_multi_task else "", task_constraint_min=margins if case.is_multi_task else {},
        sampled_constraint_min=min(sampled.values()),
        task_sampled_constraint_min=sampled if case.is_multi_task else {},
        task_fine_constraint_min=task_fine if case.is_multi_task else {},
        feasible=feasible, method=method, **posture,
        objective=case.design.objective,
        objective_N=(None if group.objective_units != "N" else
                     float(prob.get_val(f"{p}{group.objective_output}", units="N")[0])),
        gains=_gains(case), duration_s=float(case.duration_s),
        **drives)
    prob.cleanup()
    return out
