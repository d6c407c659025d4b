"""ProgressReporter: one line per optimiser iteration, printed while the driver runs.

    iter   3  evals   5  weight  14.2312 N  worst g -0.01234 (deviation at t = 0.4425 s)     1.8 s

* ``iter``: SLSQP major iteration (0 is the initial design).  SLSQP computes one gradient per major
  iteration, at the point its line search accepted, so the reporter prints a line when the driver records
  derivatives (``recording_options['record_derivatives']``, which :func:`om_flexarm.build_problem` turns on
  with ``progress=True``; the .sql recorder then also keeps the total derivatives of every iteration);
* ``evals``: driver model evaluations so far (line-search trials included): the number of driver cases in
  the recording file;
* ``weight``: the structural weight of the latest evaluated design;
* ``worst g``: the smallest normalised constraint ``g`` over every constraint history and time point
  (feasible when >= 0), whatever the aggregation, and which one it is: ``deviation`` or
  ``stress L2E2N1-top`` (``+``: the tension limit, ``-``: the compression limit) and when;
* the elapsed wall time since the driver started.

A header line explains the columns once; at the first iteration one line says how many constraint values
have a zero gradient (unused critical-point slots, unstressed points), which OpenMDAO would otherwise
report as a ``DerivativesWarning`` listing their indices (:func:`om_flexarm.build_problem` silences it).  With ``ks-adaptive`` the iteration and evaluation counts and the
clock run on across the SLSQP restarts (a line between them says that rho was raised, and to what).

The reporter reads the model's current values (``histories.g``) instead of the recorded data, so it does
not depend on what the driver records.  It is an OpenMDAO case recorder that stores nothing.
"""
from __future__ import annotations

import io
import sys
import time

import numpy as np
from openmdao.recorders.case_recorder import CaseRecorder


def constraint_name(label: str) -> str:
    """Short name of a constraint row label: 'deviation', 'stress L2E2N1-top +' or 'stress ... -'."""
    if label == "deviation":
        return label
    point, _, limit = label.partition(" ")
    return f"stress {point} {'+' if '<=' in limit else '-'}"


def worst_constraint(g, labels, t=None) -> tuple[float, str]:
    """The smallest entry of the constraint histories ``g`` (n_c, N_t) and its description."""
    g = np.atleast_2d(np.asarray(g, dtype=float))
    j, n = np.unravel_index(int(np.argmin(g)), g.shape)
    where = constraint_name(labels[j]) if labels is not None else f"constraint {j}"
    if t is not None:
        where += f" at t = {float(t[n]):.4f} s"
    return float(g[j, n]), where


HEADER = ("  one line per SLSQP iteration: weight = the objective; worst g = the smallest normalised constraint "
          "over every\n  stress point and time (g >= 0 feasible, g < 0 violated; 0.001 = 1 um of deviation or "
          "0.1 % of the allowable\n  stress), with where and when; evals = model evaluations, line-search trials "
          "included")


def zero_gradient_rows(totals: dict, objectives=()) -> tuple[int, int]:
    """(constraint rows whose gradient is zero in every design variable, all constraint rows) of a
    ``{(of, wrt): array}`` total-derivative dict (OpenMDAO's ``flat_dict_structured_key``)."""
    nonzero = {}
    for key, value in totals.items():
        of = key[0] if isinstance(key, tuple) else str(key).split("!")[0]
        if of in objectives:
            continue
        v = np.asarray(value, dtype=float)
        rows = np.any(v.reshape(v.shape[0], -1) != 0.0, axis=1) if v.ndim else np.atleast_1d(v != 0.0)
        nonzero[of] = rows if of not in nonzero else (nonzero[of] | rows)
    total = sum(r.size for r in nonzero.values())
    return int(total - sum(int(r.sum()) for r in nonzero.values())), int(total)


class BannerFilter(io.TextIOBase):
    """A text stream that passes everything on to ``target`` except ScipyOptimizeDriver's own three-line
    banner ``Optimization FAILED.`` / message / dashes, which OpenMDAO prints whatever ``disp`` says;
    :func:`om_flexarm.run_problem` reports the outcome itself (``success``, ``message``)."""

    def __init__(self, target):
        super().__init__()
        self._target = target
        self._buffer = ""
        self._skip = 0

    def write(self, text):
        self._buffer += text
        *lines, self._buffer = self._buffer.split("\n")
        for line in lines:
            if line.strip() == "Optimization FAILED.":
                self._skip = 2
            elif self._skip:
                self._skip -= 1 if line.strip() else 0
            else:
                self._target.write(line + "\n")
        return len(text)

    def flush(self):
        if self._buffer and not self._skip:
            self._target.write(self._buffer)
            self._buffer = ""
        self._target.flush()


class ProgressReporter(CaseRecorder):
    """Prints one line per optimiser iteration (see the module docstring); stores nothing."""

    def __init__(self, stream=None):
        super().__init__(record_viewer_data=False)
        self._stream = stream
        self._start = time.perf_counter()
        self._evals = 0
        self._iteration = 0
        self._model = None
        self._started = False
        self._noted_zero_rows = False

    def startup(self, recording_requester, comm=None):
        super().startup(recording_requester, comm)
        problem = getattr(recording_requester, "_problem", None)
        self._model = problem().model if problem is not None else None
        if self._started:                 # a restart (ks-adaptive): the counts and the clock run on
            return
        self._started = True
        self._start = time.perf_counter()
        self._evals = 0
        self._iteration = 0
        print(HEADER, file=self._stream or sys.stdout, flush=True)

    def record_iteration_driver(self, recording_requester, data, metadata):
        self._evals += 1

    def record_derivatives_driver(self, recording_requester, data, metadata):
        stream = self._stream or sys.stdout
        if not self._noted_zero_rows:
            self._noted_zero_rows = True
            zero, total = zero_gradient_rows(data, getattr(recording_requester, "_objs", {}))
            if zero:
                print(f"  note: {zero} of {total} constraint values have a zero gradient here (unused critical-"
                      "point slots, or\n  stress points that carry no stress): expected, not an error",
                      file=stream, flush=True)
        print(self.line(), file=stream, flush=True)
        self._iteration += 1

    def line(self) -> str:
        """The progress line of the model's current values."""
        model = self._model
        weight, worst, where = float("nan"), float("nan"), "?"
        if model is not None:
            weight = float(model.get_val("geometry.weight", units="N")[0])
            prefixes = getattr(model, "task_prefixes", ("",))
            worst = np.inf
            for prefix, name in zip(prefixes, getattr(model, "task_names", ("",))):
                g_task, w_task = worst_constraint(model.get_val(f"{prefix}histories.g"),
                                                  model._get_subsystem(f"{prefix}histories").labels,
                                                  model.get_val(f"{prefix}simulation.t", units="s"))
                if model.get_val(f"{prefix}simulation.failed")[0] > 0:
                    g_task, w_task = -np.inf, "the simulation FAILED: penalty values"
                if g_task < worst:
                    worst, where = g_task, (f"{name}: {w_task}" if prefix else w_task)
        return (f"  iter {self._iteration:3d}  evals {self._evals:3d}  weight {weight:9.4f} N  "
                f"worst g {worst:+.5f} ({where})  {time.perf_counter() - self._start:7.1f} s")

    def record_metadata_system(self, system, run_number=None):
        pass

    def record_metadata_solver(self, solver, run_number=None):
        pass

    def record_iteration_system(self, recording_requester, data, metadata):
        pass

    def record_iteration_solver(self, recording_requester, data, metadata):
        pass

    def record_iteration_problem(self, recording_requester, data, metadata):
        pass

    def record_viewer_data(self, model_viewer_data):
        pass
