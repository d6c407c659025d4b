"""Cost of the spatial exact gradient in simulations (issue 21: goal at most 2), both examples, lanes and complex step.

    python benchmarks/sensitivity_spatial.py                 # SCARA and articulated as shipped, ~3 min warm
    python benchmarks/sensitivity_spatial.py --cases scara_pick --rounds 5 --label before
    python benchmarks/sensitivity_spatial.py --integrator esdirk4 --max-step-s 5e-4 --methods lanes --label after-esdirk4

For each example (cases/scara_pick.toml, cases/articulated_3dof.toml, their shipped integrator, step, basis and
design, or the integrator and step given by ``--integrator``, ``--max-step-s``) it times, as the simulation component calls them (``case.kind``: the dynamics of the design built once,
the gradient given the primal's response and dynamics):

* one simulation (``kind.simulate``);
* the exact gradient of every history by the forward lanes tangent (``method='lanes'``, the default);
* the same by the complex-step kernel (``method='complex'``, the lanes' check), once per design variable
  (left out with ``--methods lanes``).

Medians of ``--rounds`` rounds after a warm-up that compiles; each round runs the three in turn, so the ratios
(gradient time over simulation time) are measured under the same load.  It merges a row per case and label into
benchmarks/sensitivity_spatial.json.  A benchmark, not a test: nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

import om_flexarm as fa                                                        # noqa: E402
from om_flexarm.model.spatial.sensitivity import simulate_with_sensitivities   # noqa: E402
from om_flexarm.model.threads import single_threaded_blas                      # noqa: E402

OUT = HERE / "sensitivity_spatial.json"


def measure(name: str, rounds: int, overrides=(), methods=("lanes", "complex")) -> dict:
    case = fa.load_case(ROOT / "cases" / f"{name}.toml", list(overrides))
    kind = case.kind
    d = case.initial_diameters_m
    dyn = kind.dynamics(case, d)
    arm, motion, options, tangents = case.arm(d), case.make_trajectory(), case.output_options, case.section_tangents(d)
    response = kind.simulate(case, d, dynamics=dyn)

    def gradient(method):
        return lambda: simulate_with_sensitivities(arm, motion, tangents, options, response=response, dynamics=dyn,
                                                   method=method)

    fns = {"simulation": lambda: kind.simulate(case, d, dynamics=dyn)}
    fns.update({method: gradient(method) for method in methods})
    for fn in fns.values():                 # warm-up: compile
        fn()
    times = {key: [] for key in fns}
    for _ in range(rounds):
        for key, fn in fns.items():
            start = time.process_time()
            fn()
            times[key].append(time.process_time() - start)
    med = {key: statistics.median(t) for key, t in times.items()}
    row = {"case": name, "integrator": options.integrator, "max_step_s": options.max_step_s,
           "design_variables": int(d.size), "n_modes": int(dyn.n_modes), "rounds": rounds,
           "simulation_cpu_s": med["simulation"]}
    for method in methods:
        row[f"{method}_cpu_s"] = med[method]
    for method in methods:
        row[f"{method}_in_simulations"] = med[method] / med["simulation"]
    return row


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", default="scara_pick,articulated_3dof")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--label", default="after", help="the row's label in the results file (e.g. before, after)")
    parser.add_argument("--integrator", help="[simulation] integrator instead of the case's (e.g. esdirk4)")
    parser.add_argument("--max-step-s", type=float, help="[simulation] max_step_s instead of the case's")
    parser.add_argument("--methods", default="lanes,complex", help="the gradients to time: lanes, complex or both")
    parser.add_argument("--out", default=str(OUT))
    args = parser.parse_args(argv)
    overrides = []
    if args.integrator:
        overrides.append(f'simulation.integrator="{args.integrator}"')
    if args.max_step_s:
        overrides.append(f"simulation.max_step_s={args.max_step_s!r}")
    methods = tuple(m for m in args.methods.split(",") if m)
    if not methods or any(m not in ("lanes", "complex") for m in methods):
        parser.error(f"--methods: expected lanes, complex or lanes,complex, got {args.methods!r}")
    out = Path(args.out)
    results = json.loads(out.read_text()) if out.exists() else {}
    results.setdefault("command", "python benchmarks/sensitivity_spatial.py")
    results.setdefault("rows", {})
    with single_threaded_blas():
        for name in args.cases.split(","):
            row = measure(name, args.rounds, overrides, methods)
            row["load_average_1min"] = os.getloadavg()[0]
            row["time"] = "process CPU time (time.process_time), medians"
            results["rows"][f"{args.label}:{name}"] = row
            print(f"{args.label} {name} ({row['integrator']} {row['max_step_s']:g} s, {row['design_variables']} DV, "
                  f"{row['n_modes']} modes): simulation {row['simulation_cpu_s'] * 1e3:.0f} ms cpu, gradient "
                  + ", ".join(f"{m} {row[m + '_in_simulations']:.2f}" for m in methods)
                  + f" simulations (load {row['load_average_1min']:.1f})", flush=True)
    out.write_text(json.dumps(results, indent=1) + "\n")


if __name__ == "__main__":
    main()
