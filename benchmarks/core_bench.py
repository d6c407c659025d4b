"""Time per simulation through the planar and the spatial core, medians of several runs in one process.

    python benchmarks/core_bench.py [--runs 7] [--label after] [--out benchmarks/core_results.json] [--root DIR]

(``--root``: the checkout to measure, by default this one; ``--root OLD_CHECKOUT --label before`` measured the
code before issue 21.)

Each row simulates one shipped case at its initial design with the integrator (and step) named (``--set``
overrides; rk4 at the case's step), once to warm up
(the compilation and numba's cache loading are not timed), then ``--runs`` times; the times are
``Response.wall_s`` (the simulation's own time, without compilation), the process's CPU time of the whole call
(steadier than wall time on a shared machine) and the whole call's wall clock.  Rows
whose integrator the checkout does not offer (the spatial esdirk4 before issue 21) are reported as such.
Results are appended under ``--label`` to ``--out`` (one JSON object per label).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

ROWS = [  # (name, case, overrides)
    ("paper planar esdirk4", "cases/two_link_deploy.toml", ["simulation.integrator=esdirk4"]),
    ("paper planar rk4", "cases/two_link_deploy.toml", ["simulation.integrator=rk4"]),
    ("paper spatial-core rk4", "cases/two_link_deploy_spatial.toml", ["simulation.integrator=rk4"]),
    ("paper spatial-core esdirk4", "cases/two_link_deploy_spatial.toml", ["simulation.integrator=esdirk4",
                                                                          "simulation.max_step_s=2.5e-3"]),
    ("scara rk4", "cases/scara_pick.toml", ["simulation.integrator=rk4"]),
    ("scara esdirk4", "cases/scara_pick.toml", ["simulation.integrator=esdirk4", "simulation.max_step_s=5e-4"]),
    ("articulated rk4", "cases/articulated_3dof.toml", ["simulation.integrator=rk4"]),
    ("articulated esdirk4", "cases/articulated_3dof.toml", ["simulation.integrator=esdirk4",
                                                            "simulation.max_step_s=5e-4"]),
    ("six-axis esdirk4", "cases/six_axis_pick.toml", []),          # as shipped: esdirk4 at 1 ms
]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--label", default="after")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "core_results.json"))
    parser.add_argument("--only", default="", help="comma-separated substrings of the row names to run")
    parser.add_argument("--root", default=str(ROOT), help="the checkout to measure (default: this one)")
    args = parser.parse_args(argv)
    root = Path(args.root).resolve()
    sys.path.insert(0, str(root))
    from om_flexarm import load_case, simulate
    import om_flexarm
    print(f"om_flexarm from {Path(om_flexarm.__file__).parent}", flush=True)
    rows = [r for r in ROWS if not args.only or any(s in r[0] for s in args.only.split(","))]
    results = {}
    for name, path, overrides in rows:
        try:
            case = load_case(root / path, overrides)
        except Exception as exc:        # an integrator this checkout does not offer
            results[name] = {"unavailable": str(exc).splitlines()[0][:200]}
            print(f"{name:28s} unavailable: {results[name]['unavailable']}", flush=True)
            continue
        simulate(case)                  # warm-up: compilation and cache loading
        wall, call, cpu = [], [], []
        for _ in range(args.runs):
            t0, c0 = time.perf_counter(), time.process_time()
            r = simulate(case)
            call.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            wall.append(r.wall_s)
        results[name] = {"median_wall_s": statistics.median(wall), "median_call_s": statistics.median(call),
                         "median_cpu_s": statistics.median(cpu),
                         "min_wall_s": min(wall), "runs": args.runs, "rhs_evaluations": r.rhs_evaluations,
                         "max_deviation_m": float(r.deviation_m.max())}
        row = results[name]
        print(f"{name:28s} {1e3 * row['median_wall_s']:9.1f} ms  (cpu {1e3 * row['median_cpu_s']:.1f} ms, call "
              f"{1e3 * row['median_call_s']:.1f} ms, {r.rhs_evaluations} rhs, max deviation "
              f"{1e3 * row['max_deviation_m']:.5f} mm)", flush=True)
    out = Path(args.out)
    data = json.loads(out.read_text()) if out.exists() else {}
    data[args.label] = results
    out.write_text(json.dumps(data, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
