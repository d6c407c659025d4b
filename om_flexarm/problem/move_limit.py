"""SLSQP with a move limit: every step of the design variables bounded, SLSQP's BFGS memory kept.

scipy's SLSQP has no bound on its step.  Far from the optimum its quasi-Newton QP can ask for a step
that a strongly nonlinear constraint does not follow: on the paper's case with critical-point
constraints at N_t = 101 one step takes two diameters from 46 and 26 mm to the 5 mm bounds, where the
arm's deformation is outside the model and SLSQP stops at 43 N (docs/convergence.md).

The limit here is a box of half-width ``r_i = fraction * max(|x_i|, floor)`` around the current iterate
``x`` (the driver-scaled design variables; :func:`om_flexarm.build_problem` scales each diameter by its
initial value, so ``r`` is that fraction of the current diameter).  It reaches SLSQP as ``2 n`` extra
inequality rows whose *value* is ``r(x)`` at every design and whose *Jacobian* is ``+I`` and ``-I``:

* the QP subproblem at ``x_k`` linearises every row as ``r(x_k) + C s >= 0``, i.e. ``-r <= s <= r``:
  each component of the step is bounded, around the current iterate (the box follows the iterate);
* the rows are positive at every design, so they never add to the line search's merit function, and
  SLSQP's relaxation of an inconsistent QP (``max(-c, 0)``) never relaxes them: the bound always holds;
* their Jacobians are constant, so they cancel in the Lagrangian-gradient differences of the BFGS update:
  the Hessian approximation is that of one uninterrupted SLSQP run (unlike restarting SLSQP on a moving
  box, which starts every run from the identity);
* at an optimum of the design problem the QP step is zero, the rows are inactive and their multipliers
  zero: the optimum is that of the problem without the limit; the rows change the path, not the end.

The rows are not a constraint of the design problem: the driver records only the model's constraints.

Confirming restarts.  SLSQP also reports success when one step changes the objective by less than its
``tol``, which a short line-search step can give far from any optimum (the study in docs/convergence.md
saw KS-50 stop at 28.75 N and critical points at 14.70 N, optima 11.73 and 11.59 N).  So after a run that
reports success, SLSQP is restarted from its end (from the identity Hessian); at an optimum the QP step
is zero whatever the Hessian, and the restart stops in one or two iterations.  A restart that changes the
objective by at most ``stationary`` of it (plus ``tol``) confirms the run; one that finds a lower
objective and converges is confirmed by the next restart; one that leaves and fails refutes the success
(the run is reported as not converged, with the converged run's design).

:class:`MoveLimitedSLSQP` is a scipy *custom minimiser* (``scipy.optimize.minimize(method=callable)``)
that is also the string ``'SLSQP'``, so it is given to ``om.ScipyOptimizeDriver(optimizer=...)``
unchanged: the driver treats it as SLSQP (gradients, bounds, inequality constraints, its case names
``ScipyOptimize_SLSQP|k``) and scipy calls it with the driver's objective, gradient, bounds and
constraints, to which it adds the move-limit rows before running scipy's own SLSQP.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from ..components.options import DEFAULT_CONFIRM, DEFAULT_MOVE_LIMIT  # noqa: F401  (declared there, once)

STATIONARY = 1e-4            # ... a restart changing the objective by at most this fraction confirms it
CONFIRM_ITERATIONS = 5       # iterations a confirming restart may take beyond an exhausted maxiter
CRAWL_WINDOW = 10            # a crawl: over this many iterations ...
CRAWL_PROGRESS = 0.01        # ... the objective fell by less than this fraction of it ...
CRAWL_EVALUATIONS = 3.0      # ... and every iteration's line search took this many evaluations on average
CRAWL_FALLING = 0.8          # ... while it fell at this fraction of them, at least (a zig-zag is not a crawl)
CRAWL_RESTARTS = 2           # restarts from a crawl, at most, in one optimisation
FLOOR = 0.1       # |x| below this (a tenth of the initial design in build_problem's scaling) counts as FLOOR


def _fraction(value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ValueError(f"move_limit: expected a positive fraction of the design variables (e.g. "
                         f"{DEFAULT_MOVE_LIMIT}), got {value!r}")
    return float(value)


def _confirm(value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ValueError(f"confirm_restarts: expected an integer >= 0 (restarts that confirm SLSQP's success), "
                         f"got {value!r}")
    return value


def move_limit_room(x, fraction: float, floor: float = FLOOR) -> np.ndarray:
    """Half-width of the move-limit box around ``x``: ``fraction * max(|x_i|, floor)``."""
    return fraction * np.maximum(np.abs(np.asarray(x, dtype=float)), floor)


def move_limit_rows(n: int, fraction: float, floor: float = FLOOR) -> dict:
    """The move limit as one scipy inequality constraint of ``2 n`` rows: value ``r(x)`` twice, Jacobian
    ``[+I; -I]``, so that SLSQP's QP subproblem at ``x`` holds ``-r(x) <= s <= r(x)``."""
    fraction = _fraction(fraction)
    jac = np.vstack([np.eye(n), -np.eye(n)])

    def room(x):
        r = move_limit_room(x, fraction, floor)
        return np.concatenate([r, r])

    return {"type": "ineq", "fun": room, "jac": lambda x: jac}


class MoveLimitedSLSQP(str):
    """SLSQP with the move limit ``fraction``, its success confirmed by restarts (see the module): equal to
    the string ``'SLSQP'`` for OpenMDAO, a custom minimiser for scipy.

    ``om.ScipyOptimizeDriver(optimizer=MoveLimitedSLSQP(0.2))`` runs SLSQP whose every step moves each
    driver-scaled design variable by at most 20 % of its current magnitude.  ``confirm``: how many times
    SLSQP may be restarted from the end of a successful run; ``stationary``: a restart that changes the
    objective by at most this fraction (plus SLSQP's ``tol``) confirms the run it started from.
    ``confirm=0``: one SLSQP run.  The driver's ``maxiter`` bounds the iterations of all runs together,
    except that a confirming restart may take up to :data:`CONFIRM_ITERATIONS` once it is used up (an
    optimum is confirmed in one or two).
    """

    def __new__(cls, fraction: float = DEFAULT_MOVE_LIMIT, confirm: int = DEFAULT_CONFIRM,
                stationary: float = STATIONARY):
        obj = super().__new__(cls, "SLSQP")
        obj.fraction = _fraction(fraction)
        obj.confirm = _confirm(confirm)
        obj.stationary = float(stationary)
        return obj

    def __reduce__(self):
        return (type(self), (self.fraction, self.confirm, self.stationary))

    def __repr__(self):
        return f"MoveLimitedSLSQP({self.fraction:g}, confirm={self.confirm})"

    def rows(self, n: int) -> dict:
        """The move-limit rows for ``n`` design variables (:func:`move_limit_rows`)."""
        return move_limit_rows(n, self.fraction)

    def __call__(self, fun, x0, args=(), jac=None, hess=None, hessp=None, bounds=None, constraints=(),
                 callback=None, **options):
        tol = options.pop("tol", None)
        maxiter = int(options.pop("maxiter", 100))
        cons = [constraints] if isinstance(constraints, dict) else list(constraints or ())
        cons.append(self.rows(np.size(x0)))
        evaluated = {}

        counts = {"evaluations": 0}

        def objective(x, *a):
            evaluated["x"] = np.array(x, dtype=float)
            counts["evaluations"] += 1
            return fun(x, *a)

        def run(x, iterations):
            history, crawled = [], []                    # (objective, evaluations so far) at every iterate

            def watch(intermediate_result):
                if callback is not None:
                    callback(np.copy(intermediate_result.x))
                history.append((float(intermediate_result.fun), counts["evaluations"]))
                if len(history) > CRAWL_WINDOW and _crawling(history[-CRAWL_WINDOW - 1:]):
                    crawled.append(len(history))
                    raise StopIteration                  # scipy ends the run at this iterate

            result = minimize(objective, x, args=args, method="SLSQP", jac=jac, bounds=bounds, constraints=cons,
                              tol=tol, callback=watch, options={**options, "maxiter": iterations})
            result.crawled = bool(crawled)
            return result

        runs = [run(np.asarray(x0, dtype=float), maxiter)]
        while runs[-1].crawled and sum(r.crawled for r in runs) <= CRAWL_RESTARTS:
            left = maxiter - sum(int(r.nit) for r in runs)
            if left <= 0:
                break
            runs.append(run(runs[-1].x, left))           # from the identity Hessian again
        kept, note = runs[-1], ""
        first_confirm = len(runs)
        while kept.success and len(runs) <= self.confirm:
            # the rest of the budget, and at least CONFIRM_ITERATIONS: at an optimum a restart takes one or two
            restart = run(kept.x, max(maxiter - sum(int(r.nit) for r in runs), CONFIRM_ITERATIONS))
            runs.append(restart)
            if abs(restart.fun - kept.fun) <= self.stationary * abs(kept.fun) + (tol or 0.0):
                kept = restart if restart.success else kept        # confirmed: the restart stayed
                note = (f"confirmed by a restart ({len(runs) - first_confirm} of at most {self.confirm}); "
                        f"{len(runs)} SLSQP runs in all")
                break
            if not restart.success:                  # it left, and failed: not an optimum SLSQP can confirm
                change = (restart.fun - kept.fun) / abs(kept.fun) if kept.fun else restart.fun - kept.fun
                kept = _failed(kept, f"SLSQP's success not confirmed: a restart changed the objective by "
                                     f"{change:+.2g} and failed ({restart.message}); the design is that of the "
                                     f"converged run")
                break
            kept = restart                                         # it found another optimum: confirm that one
        else:
            if kept.success and self.confirm:
                kept = _failed(kept, f"SLSQP's success not confirmed: each of {self.confirm} restarts "
                                     f"changed the objective")
        if "x" in evaluated and not np.array_equal(evaluated["x"], kept.x):
            fun(kept.x, *args)                                     # leave the model at the design returned
        kept.nit = sum(int(r.nit) for r in runs)
        kept.nfev = sum(int(r.nfev) for r in runs)
        kept.njev = sum(int(r.njev) for r in runs)
        kept.runs = len(runs)
        if note:
            kept.message = f"{kept.message} ({note})"
        return kept


def _crawling(window) -> bool:
    """``window``: (objective, evaluations) at consecutive iterates.  True when SLSQP crawls: the objective
    fell at most iterations (:data:`CRAWL_FALLING`), but by less than :data:`CRAWL_PROGRESS` of it over the
    window, while every iteration's line search backtracked (:data:`CRAWL_EVALUATIONS` evaluations each on average).  Seen on the T = 0.3 s motion with
    KS-50: 40 iterations of 4 evaluations each from 32.0 to 31.8 N, where the optimum is 25.2 N; the BFGS
    matrix is then so poor that only a restart from the identity leaves (docs/convergence.md)."""
    (f0, e0), (f1, e1) = window[0], window[-1]
    steps = len(window) - 1
    falls = sum(b[0] < a[0] for a, b in zip(window, window[1:]))
    falling = falls >= CRAWL_FALLING * steps                          # not the zig-zag at a kink (MCC)
    return falling and (f0 - f1) < CRAWL_PROGRESS * abs(f0) and (e1 - e0) >= CRAWL_EVALUATIONS * steps


def _failed(result, message):
    result.success, result.status, result.message = False, 9, message
    return result
