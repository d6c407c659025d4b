"""Convergence study (issue 14): which optimiser set-up makes every aggregation converge at every N_t.

    python benchmarks/convergence_study.py                          # the default matrix (see below)
    python benchmarks/convergence_study.py --strategies slsqp,move-0.2 --aggregations critical-points \\
        --n-t 101,151 --readings vertical                           # a subset
    python benchmarks/convergence_study.py --report                 # only rebuild the table in docs/convergence.md

Every run starts from the 50 mm design of the paper's case (``cases/two_link_deploy.toml``, the vertical
reading; ``--readings horizontal`` takes ``cases/two_link_deploy_horizontal.toml``, ``fast`` the vertical
reading with the faster T = 0.3 s motion of docs/aggregation.md) with FD partials of the simulation, and
is re-simulated on a 10x finer time grid (``fine_grid_check``).  Runs are sequential, one process; a row already in the results file is not run again (``--rerun`` runs it again), so an
interrupted study resumes.  Results: ``benchmarks/convergence_results.json``, one row per (strategy,
reading, aggregation, N_t).

Strategies (``--strategies``):

* ``slsqp``: SLSQP as before this study (``build_problem(..., move_limit=None)``);
* ``move-F``: SLSQP with the move limit ``F`` (every step at most the fraction ``F`` of each current
  diameter; :mod:`om_flexarm.problem.move_limit`), one SLSQP run, BFGS memory kept;
* ``move-F-cN``: the same, SLSQP's success confirmed by up to ``N`` restarts from its end (the default
  optimiser is ``move-0.2-c3``);
* ``move-abs-F``, ``move-abs-F-cN``: the same with a fixed half-width ``F`` of the initial diameters (not
  relative to the current one);
* ``confirm-N``: the confirming restarts without a move limit;
* ``restart-F``: an outer loop of SLSQP runs, each on the box ``x +- F |x|`` around the last run's end
  (each run restarts SLSQP's BFGS from the identity), until a run ends inside its box;
* ``trust-constr``: scipy's trust-region interior-point method through ``ScipyOptimizeDriver``;
* ``step-S``: plain SLSQP with the objective scaled for a first step of ``S`` mm (``first_step_mm``,
  default 1).

A run counts as good when it converged (``success``), meets its own equivalent constraints
(``constraint_min >= -OWN_TOL``) and its weight is within 0.1 % of the best known optimum: the lightest
such run of any strategy for that aggregation, reading and N_t.  Whether the optimum is also feasible
between the samples (``fine_constraint_min >= -FEASIBLE_TOL``) is reported beside it: that is a property of
the aggregation at that N_t (critical points at N_t = 101 interpolate a peak from samples 5 ms apart),
which no optimiser changes.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from om_flexarm.problem.move_limit import MoveLimitedSLSQP        # noqa: E402  (after the path above)
READINGS = {"vertical": (ROOT / "cases" / "two_link_deploy.toml", []),
            "horizontal": (ROOT / "cases" / "two_link_deploy_horizontal.toml", []),
            "fast": (ROOT / "cases" / "two_link_deploy.toml", ["trajectory.duration_s=0.3"])}   # issue 6's harder case
RESULTS = ROOT / "benchmarks" / "convergence_results.json"
DOC = ROOT / "docs" / "convergence.md"
AGGREGATIONS = ["critical-points", "ks-adaptive", "ks", "mcc"]
N_TS = [101, 151, 201, 501]
STRATEGIES = ["slsqp", "move-0.2-c3"]
DOC_STRATEGIES = ["slsqp", "move-0.2-c3"]     # the runs listed one by one in docs/convergence.md (before, after)
RHO = 50.0
FEASIBLE_TOL = 1e-4        # fine-grid worst constraint >= -1e-4 (0.1 um of the 1 mm deviation) counts as feasible
WEIGHT_TOL = 1e-3          # within 0.1 % of the best known optimum
OWN_TOL = 1e-5             # the run's own equivalent constraints met to this (SLSQP's tolerance is 1e-6)
LABELS = {"critical-points": "critical points", "ks-adaptive": "adaptive KS", "ks": "KS-50", "mcc": "MCC"}


class _RestartBox(str):
    """Outer loop of SLSQP runs on a moving box (a scipy custom minimiser that OpenMDAO takes for SLSQP)."""

    def __new__(cls, fraction):
        obj = super().__new__(cls, "SLSQP")
        obj.fraction = fraction
        return obj

    def __call__(self, fun, x0, args=(), jac=None, hess=None, hessp=None, bounds=None, constraints=(),
                 callback=None, **options):
        from scipy.optimize import OptimizeResult, minimize
        tol = options.pop("tol", None)
        maxiter = int(options.pop("maxiter", 100))
        lb = np.array([-np.inf if b[0] is None else b[0] for b in bounds])
        ub = np.array([np.inf if b[1] is None else b[1] for b in bounds])
        x, nit, nfev, njev, rounds = np.asarray(x0, float), 0, 0, 0, 0
        while True:
            r = self.fraction * np.maximum(np.abs(x), 0.1)
            lo, hi = np.maximum(lb, x - r), np.minimum(ub, x + r)
            res = minimize(fun, x, args=args, method="SLSQP", jac=jac, bounds=list(zip(lo, hi)),
                           constraints=constraints, tol=tol, options={**options, "maxiter": max(maxiter - nit, 1)})
            rounds += 1
            nit, nfev, njev = nit + int(res.nit), nfev + int(res.nfev), njev + int(res.njev)
            edge = 1e-6 * np.maximum(np.abs(res.x), 1.0)
            at_face = np.any(((res.x - lo < edge) & (lo > lb)) | ((hi - res.x < edge) & (hi < ub)))
            x = np.asarray(res.x, float)
            if (res.success and not at_face) or nit >= maxiter or res.status not in (0, 9, 8):
                break
        out = OptimizeResult(dict(res))
        out.update(nit=nit, nfev=nfev, njev=njev, rounds=rounds,
                   success=bool(res.success and not at_face),
                   message=f"{res.message} ({rounds} box rounds)")
        return out


class _AbsoluteMove(MoveLimitedSLSQP):
    """SLSQP with a move limit of fixed half-width (driver-scaled units: a fraction of the initial design)."""

    def rows(self, n):
        jac = np.vstack([np.eye(n), -np.eye(n)])
        return {"type": "ineq", "fun": lambda x: np.full(2 * n, self.fraction), "jac": lambda x: jac}


def build(strategy: str, case, aggregation: str):
    """The design problem of ``case`` with ``strategy``'s optimiser set-up."""
    import openmdao.api as om
    from om_flexarm.problem import build_problem
    kwargs = dict(aggregation=aggregation, rho=RHO)
    if strategy == "slsqp" or strategy.startswith("restart-") or strategy.startswith("move-abs-") \
            or strategy == "trust-constr":
        prob = build_problem(case, move_limit=None, **kwargs)
    elif m := re.fullmatch(r"move-([0-9.]+)(?:-c([0-9]+))?", strategy):
        prob = build_problem(case, move_limit=float(m.group(1)), confirm_restarts=int(m.group(2) or 0), **kwargs)
    elif m := re.fullmatch(r"confirm-([0-9]+)", strategy):      # restarts without a move limit
        prob = build_problem(case, move_limit=1e9, confirm_restarts=int(m.group(1)), **kwargs)
    elif m := re.fullmatch(r"step-([0-9.]+)", strategy):
        prob = build_problem(case, move_limit=None, first_step_mm=float(m.group(1)), **kwargs)
    else:
        raise ValueError(f"--strategies: unknown strategy {strategy!r}")
    optimizer = None
    if m := re.fullmatch(r"restart-([0-9.]+)", strategy):
        optimizer = _RestartBox(float(m.group(1)))
    elif m := re.fullmatch(r"move-abs-([0-9.]+)(?:-c([0-9]+))?", strategy):
        optimizer = _AbsoluteMove(float(m.group(1)), int(m.group(2) or 0))
    elif strategy == "trust-constr":
        optimizer = "trust-constr"
    if optimizer is not None:
        prob.driver = om.ScipyOptimizeDriver(optimizer=optimizer, tol=1e-6, maxiter=100 if optimizer != "trust-constr"
                                             else 500, disp=False)
        prob.driver.options["singular_jac_behavior"] = "ignore"
        prob.setup()
        prob.set_val("design.D", case.initial_diameters_m * 1e3, units="mm")
    return prob


def run_one(strategy: str, reading: str, aggregation: str, n_t: int) -> dict:
    import om_flexarm as fa
    from om_flexarm.problem import run_problem
    warnings.filterwarnings("ignore")
    path, overrides = READINGS[reading]
    case = fa.load_case(path, overrides + [f"simulation.n_time_points={n_t}"])
    start = time.perf_counter()
    prob = build(strategy, case, aggregation)
    chain_n_t = int(prob.model.simulation.options["case"].simulation.n_time_points)   # critical points: dense
    r = run_problem(prob).to_dict()
    keep = ("success", "exit_status", "message", "weight_N", "diameters_mm", "iterations", "model_evaluations",
            "gradient_evaluations", "simulations", "simulation_failures", "constraint_min", "fine_constraint_min",
            "fine_worst_constraint", "fine_max_deviation_m", "rho_history", "wall_s")
    out = {"strategy": strategy, "reading": reading, "aggregation": aggregation, "n_t": n_t}
    out.update({k: r[k] for k in keep})
    out["chain_n_t"] = chain_n_t        # the samples the chain ran on (rows without it: N_t, before the dense grid)
    out["total_s"] = time.perf_counter() - start
    return out


def key(row) -> tuple:
    return row["strategy"], row["reading"], row["aggregation"], row["n_t"]


def load() -> list[dict]:
    return json.loads(RESULTS.read_text())["runs"] if RESULTS.exists() else []


def save(rows: list[dict]) -> None:
    import numba
    import openmdao
    import scipy
    rows = sorted(rows, key=lambda r: (r["strategy"], r["reading"], r["aggregation"], r["n_t"]))
    meta = {"command": "python benchmarks/convergence_study.py", "feasible_tol": FEASIBLE_TOL,
            "weight_tol": WEIGHT_TOL, "rho": RHO, "scipy": scipy.__version__, "openmdao": openmdao.__version__,
            "numba": numba.__version__, "date": time.strftime("%Y-%m-%d %H:%M")}
    RESULTS.write_text(json.dumps({"meta": meta, "runs": rows}, indent=1) + "\n")


def own_feasible(row) -> bool:
    """The final design meets the run's own equivalent constraints (SLSQP's tolerance)."""
    return row.get("constraint_min") is not None and row["constraint_min"] >= -OWN_TOL


def fine_feasible(row) -> bool:
    return row["fine_constraint_min"] is not None and row["fine_constraint_min"] >= -FEASIBLE_TOL


def best_weights(rows) -> dict:
    """(reading, aggregation, N_t) -> the lightest weight of a converged run that meets its own constraints
    (the best known optimum of that aggregation at that N_t)."""
    best = {}
    for r in rows:
        if r["success"] and own_feasible(r):
            k = (r["reading"], r["aggregation"], r["n_t"])
            best[k] = min(best.get(k, np.inf), r["weight_N"])
    return best


def verdict(row, best) -> str:
    """'good' (converged, meets its own constraints, within 0.1 % of the best known optimum), or why not."""
    why = []
    if not row["success"]:
        why.append("not converged")
    if not own_feasible(row):
        why.append("infeasible")
    b = best.get((row["reading"], row["aggregation"], row["n_t"]))
    if b is not None and row["weight_N"] > b * (1 + WEIGHT_TOL):
        why.append(f"+{(row['weight_N'] / b - 1) * 100:.1f} %")
    return "good" if not why else ", ".join(why)


REQUIRED = ("critical-points", "ks-adaptive", "ks")     # the aggregations the slow test holds to every N_t


def summary(rows) -> str:
    """One line per strategy and reading: how many runs are good, converged, fine-grid feasible, the cost."""
    best = best_weights(rows)
    strategies = list(dict.fromkeys(r["strategy"] for r in sorted(rows, key=lambda r: r["strategy"])))
    lines = ["| strategy | reading | good: CP, adaptive KS, KS-50 | good: MCC | converged | fine-grid feasible "
             "| iterations (sum; CP, adaptive KS, KS-50) | simulations (sum) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for s in strategies:
        for reading in READINGS:
            rs = [r for r in rows if r["strategy"] == s and r["reading"] == reading]
            if not rs:
                continue
            req = [r for r in rs if r["aggregation"] in REQUIRED]
            mcc = [r for r in rs if r["aggregation"] == "mcc"]
            good = lambda group: f"{sum(verdict(r, best) == 'good' for r in group)}/{len(group)}"
            lines.append(f"| {s} | {reading} | {good(req)} | {good(mcc) if mcc else '-'} | "
                         f"{sum(r['success'] for r in rs)}/{len(rs)} | {sum(fine_feasible(r) for r in rs)}/{len(rs)} | "
                         f"{sum(r['iterations'] for r in req)} | {sum(r['simulations'] for r in req)} |")
    return "\n".join(lines)


def table(rows, strategies=None) -> str:
    """The markdown tables: the summary and one row per run (of ``strategies``, default all)."""
    best = best_weights(rows)
    chosen = [r for r in rows if strategies is None or r["strategy"] in strategies]
    order = list(dict.fromkeys(strategies or sorted({r["strategy"] for r in rows})))
    lines = [summary(rows), "", "| strategy | reading | aggregation | N_t | weight (N) | best known (N) | iterations "
             "| simulations | exit | fine g | verdict |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in sorted(chosen, key=lambda r: (order.index(r["strategy"]), r["reading"],
                                           AGGREGATIONS.index(r["aggregation"]) if r["aggregation"] in AGGREGATIONS
                                           else 99, r["n_t"])):
        b = best.get((r["reading"], r["aggregation"], r["n_t"]))
        fine = "n/a" if r["fine_constraint_min"] is None else f"{r['fine_constraint_min']:+.1e}"
        lines.append(f"| {r['strategy']} | {r['reading']} | {LABELS.get(r['aggregation'], r['aggregation'])} | "
                     f"{r['n_t']} | {r['weight_N']:.4f} | {'-' if b is None else f'{b:.4f}'} | {r['iterations']} | "
                     f"{r['simulations']} | {r['exit_status']} | {fine} | {verdict(r, best)} |")
    return "\n".join(lines)


BEGIN, END = "<!-- convergence table: generated by benchmarks/convergence_study.py -->", "<!-- end of table -->"


def write_report(rows) -> None:
    text = DOC.read_text() if DOC.exists() else f"# Convergence\n\n{BEGIN}\n{END}\n"
    head, _, rest = text.partition(BEGIN)
    _, _, tail = rest.partition(END)
    DOC.write_text(f"{head}{BEGIN}\n{table(rows, DOC_STRATEGIES)}\n{END}{tail}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--strategies", default=",".join(STRATEGIES))
    ap.add_argument("--aggregations", default=",".join(AGGREGATIONS))
    ap.add_argument("--n-t", default=",".join(map(str, N_TS)))
    ap.add_argument("--readings", default="vertical")
    ap.add_argument("--rerun", action="store_true", help="run rows already in the results file again")
    ap.add_argument("--report", action="store_true", help="only rebuild the table in docs/convergence.md")
    args = ap.parse_args(argv)
    rows = load()
    if not args.report:
        done = {key(r) for r in rows}
        for s in args.strategies.split(","):
            for reading in args.readings.split(","):
                for agg in args.aggregations.split(","):
                    for n_t in map(int, args.n_t.split(",")):
                        k = (s, reading, agg, n_t)
                        if k in done and not args.rerun:
                            continue
                        r = run_one(*k)
                        rows = [x for x in load() if key(x) != k] + [r]     # the file may have grown meanwhile
                        save(rows)
                        print(f"{s:>14} {reading:>10} {agg:>16} {n_t:4d}: {r['weight_N']:8.4f} N "
                              f"{r['iterations']:3d} it {r['simulations']:4d} sims {r['exit_status']:>7} "
                              f"fine g {r['fine_constraint_min'] if r['fine_constraint_min'] is not None else float('nan'):+.1e}"
                              f"  {r['total_s']:5.1f} s", flush=True)
    print(table(rows))
    write_report(rows)


if __name__ == "__main__":
    main()
