"""The one reader of recording files (.sql) for every figure and report.

A recording written by :func:`om_flexarm.build_problem` / :func:`om_flexarm.run_problem` holds one run:
driver cases (one per driver model evaluation, in order; SLSQP iterations and line-search trials alike,
told apart by the derivatives recorded at the iterations) and the problem case ``'final'`` with the full
histories of the optimum and, in its ``success`` field, whether the run converged.  :func:`read_run` returns them as
plain arrays; :func:`recorded_design` the design to re-simulate (the final one, or the last recorded
design of an interrupted run).
"""
from __future__ import annotations

import contextlib
import re
import sqlite3
from pathlib import Path

import numpy as np
import openmdao.api as om


class RecordingError(ValueError):
    """A file is not a usable om_flexarm recording; the message is one line naming the file."""


def run_label(aggregation: str, ks_rho=None) -> str:
    """The paper's row label: 'KS-30', 'MCC', ..."""
    if aggregation == "ks":
        return f"KS-{float(ks_rho):g}"
    return {"mcc": "MCC", "mcc-refined": "MCC-refined", "all": "all-points"}.get(aggregation, aggregation)


def _reader(path):
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: no such recording file")
    try:
        return om.CaseReader(str(path))
    except Exception as exc:   # sqlite3 and OpenMDAO raise many kinds for a file that is not a recording
        raise RecordingError(f"{path}: not a readable OpenMDAO recording ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0] if str(exc) else 'unreadable'})") from None


def recorded_case(path):
    """The Case and the design group's options recorded with the model (om.CaseReader model options)."""
    try:
        options = _reader(path).list_model_options(out_stream=None)
        group = next(o for o in options.values() if "case" in o and "aggregation" in o)   # the ArmDesignGroup
        return group["case"], group
    except RecordingError:
        raise
    except Exception as exc:
        raise RecordingError(f"{path}: not an om_flexarm recording (no design model recorded: "
                             f"{type(exc).__name__} {exc})") from None


def _driver_cases(reader, path):
    try:
        return reader.get_cases("driver", recurse=False)
    except Exception as exc:
        raise RecordingError(f"{path}: the driver cases cannot be read ({type(exc).__name__}: {exc})") from None


def read_run(path, label: str | None = None) -> dict:
    """Design history and final histories of one recording file.

    Keys: ``label``, ``path``, ``weight_N``, ``diameters_mm``, ``max_deviation_m``, ``max_abs_stress_Pa``
    (one entry per driver evaluation, in order), ``iteration`` (True where the evaluation is an SLSQP
    iterate, i.e. derivatives were computed there; all True when unknown), and from the final case, if
    any: ``t_s``, ``deviation_m``, ``stress_Pa`` (of the critical task, ``task``, for a multi-task
    design), ``final_weight_N``, ``final_diameters_mm``.
    """
    reader = _reader(path)
    case, root = recorded_case(path)
    driver = _driver_cases(reader, path)
    if label is None:
        # the group's option rho (ks_rho in recordings made before the options were declared once)
        label = run_label(root["aggregation"], root["rho"] if "rho" in root else root["ks_rho"])

    def series(name, units):
        return np.array([np.ravel(c.get_val(name, units=units)) for c in driver]).reshape(len(driver), -1)

    prefixes = task_prefixes(case)

    def worst(name, units):     # the largest over the tasks, per evaluation
        return np.max([series(f"{t}{name}", units)[:, 0] for t in prefixes], axis=0) if driver else np.zeros(0)

    run = {"label": label, "path": str(path), "case": case,
           "weight_N": series("geometry.weight", "N")[:, 0] if driver else np.zeros(0),
           "diameters_mm": series("design.D", "mm") if driver else np.zeros((0, case.n_design_variables)),
           "max_deviation_m": worst("recovery.max_deviation", "m"),
           "max_abs_stress_Pa": worst("recovery.max_abs_stress", "Pa")}
    run["iteration"] = _iterates(path, driver)
    problem = reader.list_cases("problem", out_stream=None)
    if problem:
        final = reader.get_case(problem[-1])
        # the final histories of the critical task (the one whose deviation comes closest to its limit)
        t = max(prefixes, key=lambda t: float(np.max(final.get_val(f"{t}recovery.deviation", units="m"))))
        run["task"] = t.split(".")[1] if t else ""
        run["t_s"] = final.get_val(f"{t}simulation.t", units="s")
        run["deviation_m"] = final.get_val(f"{t}recovery.deviation", units="m")
        run["stress_Pa"] = final.get_val(f"{t}recovery.stress", units="Pa")
        run["final_weight_N"] = float(final.get_val("geometry.weight", units="N")[0])
        run["final_diameters_mm"] = final.get_val("design.D", units="mm")
        run["converged"] = final_converged(final)
        count = re.search(r"\[(-?\d+) SLSQP iterations\]$", str(getattr(final, "msg", "") or ""))
        if count and int(count.group(1)) >= 0:
            run["iterations"] = int(count.group(1))     # as the optimiser reported it (problem.run records it)
    return run


def task_prefixes(case) -> tuple[str, ...]:
    """The model paths of a recorded case's task chains: ('',) for one task, ('tasks.<name>.', ...)."""
    return tuple(f"tasks.{t.name}." for t in case.task_list) if case.is_multi_task else ("",)


def _iterates(path, driver) -> np.ndarray:
    """True for the driver cases at which the driver computed derivatives (SLSQP's iterates; the others
    are line-search trials); all True when the recording holds no derivatives.

    The derivative records are matched by their ``counter``: OpenMDAO stores them under the counter of the
    driver case they were computed at, while their ``iteration_coordinate`` already names the next case
    (the driver counts the evaluation before the gradient is computed), so ``Case.derivatives`` of a
    driver case is not the way to find them.
    """
    try:
        with contextlib.closing(sqlite3.connect(f"file:{Path(path).resolve()}?mode=ro", uri=True)) as con:
            counters = {int(row[0]) for row in con.execute("SELECT counter FROM driver_derivatives")}
    except sqlite3.Error:
        counters = set()
    if not counters:
        return np.ones(len(driver), dtype=bool)
    return np.array([int(c.counter) in counters for c in driver], dtype=bool)


def recorded_design(path):
    """(case, diameters (m), description) of the final design in a recording file ('optimum' when the run
    converged, 'final design, not converged' when not), else its last driver case (an interrupted run)."""
    case = recorded_case(path)[0]
    reader = _reader(path)
    problem = reader.list_cases("problem", out_stream=None)
    if problem:
        final = reader.get_case(problem[-1])
        what = "optimum" if final_converged(final) else "final design, not converged"
        return _codesigned(case, final), final.get_val("design.D", units="m"), what
    driver = reader.list_cases("driver", recurse=False, out_stream=None)
    if not driver:
        raise RecordingError(f"{path}: no design recorded yet (the run stopped before its first evaluation)")
    last = reader.get_case(driver[-1])
    return _codesigned(case, last), last.get_val("design.D", units="m"), "last recorded design (interrupted run)"


def _codesigned(case, recorded):
    """``case`` at the recorded case's controller gains and motion time where they were designed
    (docs/co-design.md): the figures of a co-designed optimum simulate what was optimised."""
    if case.design.gains_free:
        ki = recorded.get_val("design.ki", units="N*m/(rad*s)") if case.integral_joints else None
        case = case.with_gains(recorded.get_val("design.kp", units="N*m/rad"),
                               recorded.get_val("design.kd", units="N*m*s/rad"), ki)
    if case.design.duration_free:
        case = case.with_duration(float(recorded.get_val("design.T", units="s")[0]))
    return case


def final_converged(final) -> bool:
    """Whether the run of a recorded final case converged (:func:`om_flexarm.run_problem` records it in the
    case's ``success`` field)."""
    return bool(getattr(final, "success", 1))
