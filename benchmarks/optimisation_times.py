"""Time of one whole optimisation from the shipped start, planar and spatial, FD and exact (issue 21: the SCARA
within 3x the planar paper case).

    python benchmarks/optimisation_times.py                      # every row, about 20-40 min of CPU
    python benchmarks/optimisation_times.py --only scara,paper   # rows whose name contains a substring

Each row runs ``python -m om_flexarm optimize CASE --json --quiet [--derivatives exact] [--set ...]`` in a child
process, after one ``simulate`` of the same case and settings in another child has compiled (or loaded) every
kernel the run needs, so the timed run spends no time compiling; the time is the child's CPU time (user + sys,
``resource.getrusage(RUSAGE_CHILDREN)``: steadier than wall time on a shared machine) and its wall time.  The
rows are the shipped cases as they ship (the spatial examples name rk4 at 0.1 ms) and with the spatial default
integrator (esdirk4 at 0.5 ms, the step validated against rk4 at 25 us in tests/test_spatial_integrators.py).
Results are merged, one object per row name, into benchmarks/optimisation_times.json with the load average before
and after each run.  A benchmark, not a test: nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
OUT = HERE / "optimisation_times.json"
DEFAULT_SPATIAL = ["simulation.integrator=esdirk4", "simulation.max_step_s=5e-4"]

ROWS = [  # (name, case, derivatives, overrides)
    ("paper planar fd", "cases/two_link_deploy.toml", "fd-partials", []),
    ("paper planar exact", "cases/two_link_deploy.toml", "exact", []),
    ("scara shipped fd", "cases/scara_pick.toml", "fd-partials", []),
    ("scara shipped exact", "cases/scara_pick.toml", "exact", []),
    ("scara esdirk4 fd", "cases/scara_pick.toml", "fd-partials", DEFAULT_SPATIAL),
    ("scara esdirk4 exact", "cases/scara_pick.toml", "exact", DEFAULT_SPATIAL),
    ("articulated esdirk4 fd", "cases/articulated_3dof.toml", "fd-partials", DEFAULT_SPATIAL),
    ("articulated esdirk4 exact", "cases/articulated_3dof.toml", "exact", DEFAULT_SPATIAL),
    ("articulated shipped fd", "cases/articulated_3dof.toml", "fd-partials", []),
    ("articulated shipped exact", "cases/articulated_3dof.toml", "exact", []),
]


def _child(args) -> tuple[subprocess.CompletedProcess, float, float]:
    """Run ``python -m om_flexarm ARGS`` from the checkout; return it, its CPU time and its wall time."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-m", "om_flexarm", *args], cwd=ROOT, env=env, capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return done, cpu, wall


def run_row(name, case, derivatives, overrides) -> dict:
    sets = [a for o in overrides for a in ("--set", o)]
    warm, _, _ = _child(["simulate", case, "--json", *sets])          # compiles or loads the kernels
    if warm.returncode != 0:
        raise SystemExit(f"{name}: simulate failed: {warm.stderr.strip().splitlines()[-1:]}")
    if derivatives == "exact":                                            # the tangent kernels too
        _child(["optimize", case, "--json", "--quiet", "--derivatives", "exact", "--maxiter", "1",
                "--confirm-restarts", "0", *sets])
    load0 = os.getloadavg()[0]
    done, cpu, wall = _child(["optimize", case, "--json", "--quiet", "--derivatives", derivatives, *sets])
    if done.returncode not in (0, 1):
        raise SystemExit(f"{name}: optimize failed: {done.stderr.strip().splitlines()[-1:]}")
    result = json.loads(done.stdout)
    return {"command": " ".join(["python -m om_flexarm optimize", case, "--json --quiet --derivatives",
                                 derivatives, *sets]),
            "weight_N": result.get("weight_N"), "success": result.get("success"),
            "iterations": result.get("iterations"), "cpu_s": round(cpu, 2), "wall_s": round(wall, 2),
            "load_average_1min": [round(load0, 2), round(os.getloadavg()[0], 2)]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", default="", help="comma-separated substrings of the row names to run")
    parser.add_argument("--label", default="", help="a prefix for the row names in the results file")
    parser.add_argument("--out", default=str(OUT))
    args = parser.parse_args(argv)
    rows = [r for r in ROWS if not args.only or any(s in r[0] for s in args.only.split(","))]
    out = Path(args.out)
    data = json.loads(out.read_text()) if out.exists() else {}
    data.setdefault("command", "python benchmarks/optimisation_times.py")
    data.setdefault("time", "the optimize child's CPU time (user + sys), kernels compiled beforehand")
    data.setdefault("rows", {})
    for name, case, derivatives, overrides in rows:
        row = run_row(name, case, derivatives, overrides)
        data["rows"][f"{args.label}{name}"] = row
        out.write_text(json.dumps(data, indent=1) + "\n")
        print(f"{name:28s} {row['cpu_s']:8.1f} s cpu {row['wall_s']:8.1f} s wall  {row['weight_N']:.6f} N "
              f"{row['iterations']} it  (load {row['load_average_1min'][0]:.1f})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
