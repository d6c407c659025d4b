"""Where the exact gradient's time goes (issue 14): the parts of ``simulate_with_sensitivities`` timed one by one.

    python benchmarks/sensitivity_breakdown.py                      # esdirk4, 4 and 16 design variables
    python benchmarks/sensitivity_breakdown.py --integrator rk4 --segments 2

The paper's case with 8 elements per link (as benchmarks/sensitivity_bench.py), given the primal's response and
``ArmDynamics`` as the simulation component calls it.  Each round runs one simulation, the whole gradient and
each part of it in turn (the parts call the same private functions in the same order as the gradient); the
medians are reported in simulations of the same rounds.  A benchmark, not a test.
"""
from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import om_flexarm as fa                                                        # noqa: E402
from om_flexarm.model import kernel, kernel_tangent, sensitivity as sv          # noqa: E402
from om_flexarm.model.dynamics import ArmDynamics                              # noqa: E402
from om_flexarm.model.integration import (TRAPEZOIDAL_ITERATIONS, DIRK_METHODS, _simulate_compiled,  # noqa: E402
                                          _simulate_dirk, simulate_arm)
from om_flexarm.model.threads import single_threaded_blas                      # noqa: E402
from sensitivity_bench import SETTINGS, case_with_segments                     # noqa: E402


def breakdown(case, rounds: int) -> dict:
    d = case.initial_diameters_m
    arm, trajectory, options = case.arm(d), case.make_trajectory(), case.simulation
    dyn = ArmDynamics(arm)
    response = simulate_arm(arm, trajectory, options, dynamics=dyn)
    tangents = case.section_tangents(d)
    integrate = _simulate_dirk if options.integrator in DIRK_METHODS else _simulate_compiled
    theta0, eta0 = trajectory.joint_motion(0.0)[0], response.eta[0]
    nm, P = dyn.n_modes, d.size
    state = {}

    def link_tangents():
        state["lt"] = sv._link_tangents(arm, dyn, tangents)

    def lane_invariants():
        state["arm_r"] = kernel.pack(dyn)
        state["lanes"] = sv._lane_invariants(state["arm_r"], dyn, state["lt"], P)

    def static():
        state["deta0"] = sv._static_deflection_tangents(state["arm_r"], state["lanes"][0], dyn, theta0, eta0)

    def tangent_integration():
        darm, dK, dD = state["lanes"]
        dx0 = np.zeros((2 * nm, P))
        dx0[:nm] = state["deta0"]
        run = kernel_tangent.LaneRun(darm, dx0, dK, dD, dyn.K, dyn.D, TRAPEZOIDAL_ITERATIONS)
        integrate(dyn, trajectory, response.t_s, theta0, eta0, options, lanes=run, arm=state["arm_r"])

    parts = {"derivatives of K, M, the modes and the invariants (_link_tangents)": link_tangents,
             "packing the lanes (pack, _lane_invariants)": lane_invariants,
             "static deflection and its Jacobian": static,
             "tangent integration (its real stages included)": tangent_integration}
    whole = {"simulation": lambda: simulate_arm(case.arm(d), trajectory, options),
             "gradient": lambda: sv.simulate_with_sensitivities(case.arm(d), trajectory, case.section_tangents(d),
                                                                options, dynamics=dyn, response=response)}
    fns = {**whole, **parts}
    for fn in fns.values():                 # warm-up (compile), and the parts' inputs
        fn()
    times = {name: [] for name in fns}
    for _ in range(rounds):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    med = {name: statistics.median(t) for name, t in times.items()}
    return {name: med[name] / med["simulation"] for name in fns} | {"simulation_s": med["simulation"]}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--integrator", default="esdirk4", choices=tuple(SETTINGS))
    parser.add_argument("--segments", default="2,8", help="design segments per link (default 2,8: 4 and 16 DV)")
    parser.add_argument("--rounds", type=int, default=21)
    args = parser.parse_args(argv)
    base = fa.load_case(ROOT / "cases" / "two_link_deploy.toml")
    with single_threaded_blas():
        for segments in (int(s) for s in args.segments.split(",")):
            case = case_with_segments(base, segments)
            case = dataclasses.replace(case, simulation=dataclasses.replace(case.simulation,
                                                                            **SETTINGS[args.integrator]))
            row = breakdown(case, args.rounds)
            print(f"{args.integrator}, {case.initial_diameters_m.size} DV (simulation "
                  f"{row.pop('simulation_s') * 1e3:.2f} ms), in simulations:")
            for name, value in row.items():
                print(f"  {value:5.2f}  {name}")


if __name__ == "__main__":
    main()
