"""run_problem: run any design Problem whose model holds an :class:`~om_flexarm.components.ArmDesignGroup`,
record its optimum, check it on a finer time grid and summarise it (:class:`OptimizationResult`).

Everything it needs is read from the group (case, aggregation and its settings, derivatives) and the
driver (its result and recorders), so a Problem built by hand works as well as one from
:func:`om_flexarm.build_problem`.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import asdict, dataclass, field

import numpy as np
import openmdao.api as om

from ..case import Case
from ..components.arm_design_group import ArmDesignGroup
from ..components.arm_simulation import MODEL_FAILURES
from ..constraints.histories import constraint_histories, constraint_labels
from ..model.integration import simulate_arm
from ..model.threads import single_threaded_blas
from .adaptive import run_driver_adaptive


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
    max_deviation_m: float
    max_abs_stress_Pa: float
    critical_stress_point: str
    constraint_min: float           # the smallest equivalent constraint (feasible when >= 0)
    wall_s: float
    recorder: str | None = None
    design_labels: list = field(default_factory=list)
    # the optimum re-simulated on a 10x finer time grid (fine_grid_check)
    fine_n_time_points: int = 0
    fine_constraint_min: float | None = None   # the true worst constraint between the samples (>= 0 feasible)
    fine_worst_constraint: str = ""
    fine_max_deviation_m: float | None = None
    fine_max_abs_stress_Pa: float | None = None
    rho_history: list = field(default_factory=list)   # ks-adaptive: rho of each SLSQP round

    def to_dict(self) -> dict:
        """A JSON-ready dict: non-finite numbers become None."""
        def clean(v):
            if isinstance(v, float) and not np.isfinite(v):
                return None
            if isinstance(v, list):
                return [clean(x) for x in v]
            return v
        return {k: clean(v) for k, v in asdict(self).items()}


def design_group(prob: om.Problem) -> ArmDesignGroup:
    """The ArmDesignGroup of ``prob``'s model (the model itself or a subsystem); exactly one is expected."""
    groups = [s for s in prob.model.system_iter(include_self=True, recurse=True, typ=ArmDesignGroup)]
    if len(groups) != 1:
        raise ValueError(f"run_problem: expected a model with one ArmDesignGroup, found {len(groups)}")
    return groups[0]


def fine_case(case: Case, factor: int = 10) -> Case:
    """``case`` with ``factor (N_t - 1) + 1`` output time points (the same integrator and step)."""
    n = factor * (case.simulation.n_time_points - 1) + 1
    return dataclasses.replace(case, simulation=dataclasses.replace(case.simulation, n_time_points=n))


def fine_grid_check(case: Case, diameters_m, factor: int = 10) -> dict:
    """Re-simulate a design on a ``factor`` times finer output grid: the true worst constraint.

    Returns ``fine_n_time_points``, ``fine_constraint_min`` (min over every history and time point of the
    normalised constraints, feasible when >= 0), ``fine_worst_constraint`` (its label),
    ``fine_max_deviation_m`` and ``fine_max_abs_stress_Pa``.
    """
    fine = fine_case(case, factor)
    r = simulate_arm(fine.arm(np.asarray(diameters_m, dtype=float)), fine.make_trajectory(),
                     fine.simulation).check_validity()
    g = constraint_histories(r.stress_Pa, r.deviation_m, float(case.constraints.allowable_stress_Pa),
                             float(case.constraints.max_deviation_m))
    j, _ = np.unravel_index(np.argmin(g), g.shape)
    return {"fine_n_time_points": int(fine.simulation.n_time_points),
            "fine_constraint_min": float(g.min()),
            "fine_worst_constraint": constraint_labels(case.stress_labels)[j],
            "fine_max_deviation_m": float(np.max(r.deviation_m)),
            "fine_max_abs_stress_Pa": float(np.max(np.abs(r.stress_Pa)))}


def _recorder_files(prob: om.Problem) -> list[str]:
    # OpenMDAO keeps a driver's recorders in its recording manager (no public accessor)
    return [str(r._filepath) for r in prob.driver._rec_mgr if isinstance(r, om.SqliteRecorder)]


def run_problem(prob: om.Problem, final_case: str = "final", progress=None) -> OptimizationResult:
    """Run the driver, record the final design as the problem case ``final_case``, close the recorders.

    ``progress``: a stream for the adaptive-KS round lines (default: stdout when the problem prints
    progress lines, else silent).  BLAS runs single-threaded (:mod:`om_flexarm.model.threads`), so the
    numbers do not depend on the thread settings.  A recorded problem runs once: a second call raises
    RuntimeError (its recorders are closed after the first run; it would record nothing).
    """
    group = design_group(prob)
    if getattr(prob, "_om_flexarm_finished", False):
        raise RuntimeError("run_problem: this recorded problem has run already and its recording is closed; a "
                           "second run would record nothing: build a new problem (om_flexarm.build_problem)")
    recorded = bool(_recorder_files(prob))
    with single_threaded_blas():
        out = _run(prob, group, final_case, progress)
    prob._om_flexarm_finished = recorded
    return out


def _run(prob, group, final_case, progress) -> OptimizationResult:
    p = f"{group.pathname}." if group.pathname else ""
    case, agg, settings = group.options["case"], group.aggregation, group.settings
    sim = group.simulation
    sims0, fails0 = sim.n_simulations, sim.n_failures
    recorders = _recorder_files(prob)
    if progress is None and any(type(r).__name__ == "ProgressReporter" for r in prob.driver._rec_mgr):
        progress = True
    start = time.perf_counter()
    if agg.adaptive:
        result = run_driver_adaptive(prob, group, settings, progress=progress)
    else:
        result = prob.run_driver()
    wall = time.perf_counter() - start
    # leave the model at the optimum (SLSQP's last evaluation may be a line-search trial point)
    prob.run_model(reset_iter_counts=False)
    if recorders:
        prob.record(final_case)
    scipy_result = getattr(prob.driver, "_scipy_optimize_result", None)
    values = prob.get_val(f"{p}{agg.output}")
    g_bar = agg.margins(values, case.simulation.n_time_points, settings)
    failed = bool(prob.get_val(f"{p}simulation.failed")[0] > 0)
    if failed:
        fine = {"fine_worst_constraint": "not checked: the simulation failed at the final design"}
    else:
        try:
            fine = fine_grid_check(case, prob.get_val(f"{p}design.D", units="m"))
        except MODEL_FAILURES as exc:
            fine = {"fine_worst_constraint": f"not checked: the fine-grid simulation failed ({exc})"}
    response = sim.last_response
    out = OptimizationResult(
        aggregation=agg.name, derivatives=group.options["derivatives"],
        ks_rho=float(group.aggregate.options["rho"]) if agg.uses_rho else None,
        success=bool(result.success) and not failed, exit_status=str(result.exit_status),
        message=str(getattr(result, "message", getattr(scipy_result, "message", ""))),
        weight_N=float(prob.get_val(f"{p}geometry.weight", units="N")[0]),
        diameters_mm=[float(d) for d in prob.get_val(f"{p}design.D", units="mm")],
        iterations=int(getattr(result, "nit", getattr(scipy_result, "nit", -1))),
        model_evaluations=int(result.model_evals),
        gradient_evaluations=int(result.deriv_evals), simulations=sim.n_simulations - sims0,
        simulation_failures=sim.n_failures - fails0,
        max_deviation_m=float(prob.get_val(f"{p}recovery.max_deviation", units="m")[0]),
        max_abs_stress_Pa=float(prob.get_val(f"{p}recovery.max_abs_stress", units="Pa")[0]),
        critical_stress_point=response.critical_stress_point if response is not None and not failed else "",
        constraint_min=float(np.min(g_bar)), wall_s=wall, recorder=recorders[0] if recorders else None,
        design_labels=list(case.design_labels), **fine,
        rho_history=list(getattr(result, "rho_history", [])))
    prob.cleanup()
    return out
