"""Critical points on the dense grid (issue 14): how dense, what it moves, what it costs.

    python benchmarks/critical_dense.py                 # everything below (about 3 min), -> critical_dense_results.json
    python benchmarks/critical_dense.py --only spacing  # one part: spacing, steps, cost, recording

With ``aggregation = critical-points`` the simulation, recovery and histories run on ``(N_t - 1) f + 1`` samples,
``f`` the smallest integer making their spacing at most ``dense_spacing_s`` (om_flexarm.components.aggregations).
This script measures, at the critical-point optima of the paper's case found at N_t = 101 with the N_t samples
only (benchmarks/convergence_results.json, before the dense grid), where the located peak would be infeasible:

* ``spacing``: the most critical critical-point value located on grids of spacing 5 ms down to 0.25 ms, against
  the minimum of g on an independent 10 001-point simulation (rk4 at 0.05 ms; esdirk4: the same grid, so a
  0.05 ms step), for the vertical and horizontal readings and the faster T = 0.3 s motion (rk4), and the
  vertical reading with esdirk4 at its 2.5 ms schema default (the step is then min(2.5 ms, spacing));
* ``steps``: the integrator's step on the case's grid and on the dense grid at N_t = 101, 151, 201, 501, and how
  far the response moves on the case's samples (max |delta deviation| / 1 mm, max |delta g| over every history);
* ``cost``: median wall time of one simulation, one model evaluation (simulation, recovery, histories,
  critical points) and one gradient (FD partials: n_d simulations and the chain's analytic partials) of
  the problem, plain against dense, timed in turn at 15 designs not seen before (no cache), one process;
* ``recording``: the size of a recording of the final case (every output) plain against dense.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
import om_flexarm as fa                                                   # noqa: E402
from om_flexarm.constraints.critical_points import critical_points       # noqa: E402
from om_flexarm.problem.run import response_constraints                  # noqa: E402

RESULTS = ROOT / "benchmarks" / "critical_dense_results.json"
READINGS = {"vertical": (ROOT / "cases" / "two_link_deploy.toml", []),
            "horizontal": (ROOT / "cases" / "two_link_deploy_horizontal.toml", []),
            "fast": (ROOT / "cases" / "two_link_deploy.toml", ["trajectory.duration_s=0.3"])}
ESDIRK4 = ['simulation.integrator="esdirk4"', "simulation.max_step_s=2.5e-3"]
N_TS = (101, 151, 201, 501)
PLAIN = {"dense_spacing_s": 1.0}       # a spacing above every grid's: f = 1, the case's N_t samples only
REPS = 15


def optimum_mm(reading: str) -> list[float]:
    """The critical-point optimum of ``reading`` at N_t = 101 found before the dense grid (move-0.2-c3)."""
    rows = json.loads((ROOT / "benchmarks" / "convergence_results.json").read_text())["runs"]
    for r in rows:
        if (r["strategy"], r["reading"], r["aggregation"], r["n_t"]) == ("move-0.2-c3", reading, "critical-points",
                                                                          101) and "chain_n_t" not in r:
            return r["diameters_mm"]
    return {"vertical": [57.519008, 45.947752, 37.451311, 26.140300],   # the rows as first measured
            "horizontal": [46.428469, 37.709887, 32.468669, 22.949146],
            "fast": [67.963741, 54.006656, 44.396435, 30.577268]}[reading]


def load(reading, extra=()):
    path, overrides = READINGS[reading]
    return fa.load_case(path, overrides + list(extra))


def g_of(case, d_m):
    g, _ = response_constraints(case, case.simulate(d_m))
    return g


def spacing_part() -> list[dict]:
    rows = []
    for reading, extra in (("vertical", []), ("horizontal", []), ("fast", []), ("vertical", ESDIRK4)):
        d = np.array(optimum_mm(reading)) * 1e-3
        fine_step = [] if extra else ["simulation.max_step_s=5e-5"]
        ref = float(g_of(load(reading, extra + fine_step + ["simulation.n_time_points=10001"]), d).min())
        span = load(reading).duration_s
        for n in (101, 151, 201, 251, 301, 401, 501, 601, 1001, 2001):
            g = g_of(load(reading, extra + [f"simulation.n_time_points={n}"]), d)
            cp = float(critical_points(g)[0].min())
            rows.append(dict(reading=reading, integrator="esdirk4" if extra else "rk4", n_samples=n,
                             spacing_s=span / (n - 1), reference=ref, critical_point=cp, error=cp - ref,
                             grid_min_error=float(g.min()) - ref))
            print(f"{reading:>10} {rows[-1]['integrator']:>7} spacing {rows[-1]['spacing_s'] * 1e3:6.3f} ms: "
                  f"critical point - true min = {cp - ref:+.2e}", flush=True)
    return rows


def _steps(case):
    """The integrator's step (s) on the case's grid (rk4, esdirk4: the fixed step of fixed_substeps, design-free)."""
    from om_flexarm.model.integration import fixed_substeps
    t = case.time_grid_s
    return (t[-1] - t[0]) / ((len(t) - 1) * fixed_substeps(t, case.simulation))


def steps_part() -> list[dict]:
    from om_flexarm.components.aggregations import aggregation, aggregation_settings
    cp, settings = aggregation("critical-points"), aggregation_settings()
    rows = []
    for integrator, extra in (("rk4", []), ("esdirk4", ESDIRK4)):
        d = np.array(optimum_mm("vertical")) * 1e-3
        for n_t in N_TS:
            case = load("vertical", extra + [f"simulation.n_time_points={n_t}"])
            dense = cp.chain_case(case, settings)
            f = cp.dense_factor(case, settings)
            r0, r1 = case.simulate(d), dense.simulate(d)
            g0, g1 = response_constraints(case, r0)[0], response_constraints(dense, r1)[0][:, ::f]
            rows.append(dict(integrator=integrator, n_t=n_t, factor=f, n_dense=dense.simulation.n_time_points,
                             step_s=_steps(case), dense_step_s=_steps(dense),
                             max_deviation_change=float(np.max(np.abs(r1.deviation_m[::f] - r0.deviation_m)) / 1e-3),
                             max_g_change=float(np.max(np.abs(g1 - g0)))))
            print(f"{integrator:>7} N_t {n_t}: f = {f}, step {rows[-1]['step_s'] * 1e3:.4f} -> "
                  f"{rows[-1]['dense_step_s'] * 1e3:.4f} ms, max |dg| on the N_t samples {rows[-1]['max_g_change']:.1e}",
                  flush=True)
    return rows


def cost_part() -> list[dict]:
    """Plain and dense timed in turn at every design (so that the load of a shared machine hits both alike):
    median over REPS designs of the wall and the CPU time (time.process_time) of this process."""
    from om_flexarm.model.threads import single_threaded_blas
    rows = []
    d0 = np.array(optimum_mm("vertical"))
    rng = np.random.default_rng(1)
    with single_threaded_blas():
        for n_t in N_TS:
            case = load("vertical", [f"simulation.n_time_points={n_t}"])
            probs = {}
            for label, options in (("plain", PLAIN), ("dense", {})):
                prob = fa.build_problem(case, "critical-points", aggregation_options=options)
                prob.set_val("design.D", d0, units="mm")
                prob.run_model()                                  # compile and warm up
                prob.compute_totals()
                probs[label] = prob
            times = {(label, what): [] for label in probs for what in ("simulation", "model", "gradient")}
            for _ in range(REPS):
                d = d0 * (1 + 1e-3 * rng.standard_normal(d0.size))      # a design not seen before: no cache
                for label, prob in probs.items():
                    chain = prob.model.simulation.options["case"]
                    clock = [(time.perf_counter(), time.process_time())]
                    chain.simulate(d * 1e-3)
                    clock.append((time.perf_counter(), time.process_time()))
                    prob.set_val("design.D", d, units="mm")
                    prob.run_model()
                    clock.append((time.perf_counter(), time.process_time()))
                    prob.compute_totals()
                    clock.append((time.perf_counter(), time.process_time()))
                    for k, what in enumerate(("simulation", "model", "gradient")):
                        times[label, what].append((clock[k + 1][0] - clock[k][0], clock[k + 1][1] - clock[k][1]))
            for label, prob in probs.items():
                row = dict(n_t=n_t, grid=label, n_samples=prob.model.simulation.options["case"].simulation.n_time_points)
                for what in ("simulation", "model", "gradient"):
                    row[f"{what}_s"] = statistics.median(w for w, _ in times[label, what])
                    row[f"{what}_cpu_s"] = statistics.median(c for _, c in times[label, what])
                rows.append(row)
                print(f"N_t {n_t} {label:>5} ({row['n_samples']:4d} samples): simulation {row['simulation_s'] * 1e3:6.1f} "
                      f"ms (cpu {row['simulation_cpu_s'] * 1e3:6.1f}), model evaluation {row['model_s'] * 1e3:6.1f} ms "
                      f"(cpu {row['model_cpu_s'] * 1e3:6.1f}), gradient {row['gradient_s'] * 1e3:6.1f} ms "
                      f"(cpu {row['gradient_cpu_s'] * 1e3:6.1f})", flush=True)
    return rows


def recording_part() -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n_t in N_TS:
            case = load("vertical", [f"simulation.n_time_points={n_t}"])
            for label, options in (("plain", PLAIN), ("dense", {})):
                path = Path(tmp) / f"{n_t}_{label}.sql"
                prob = fa.build_problem(case, "critical-points", aggregation_options=options, recorder=path)
                prob.run_model()
                prob.record("final")
                prob.cleanup()
                rows.append(dict(n_t=n_t, grid=label, final_case_bytes=path.stat().st_size))
                print(f"N_t {n_t} {label:>5}: recording with the final case {path.stat().st_size / 1e6:.2f} MB",
                      flush=True)
    return rows


PARTS = {"spacing": spacing_part, "steps": steps_part, "cost": cost_part, "recording": recording_part}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--only", default=",".join(PARTS), help="comma-separated parts: " + ", ".join(PARTS))
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    out = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    for part in args.only.split(","):
        out[part] = PARTS[part]()
        out.setdefault("meta", {})[part] = time.strftime("%Y-%m-%d %H:%M")
        RESULTS.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
