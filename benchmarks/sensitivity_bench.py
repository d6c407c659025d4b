"""Cost of the design gradient: exact sensitivities against forward finite differences (issue 14).

    python benchmarks/sensitivity_bench.py            # ~2 min on a 2-core machine
    python benchmarks/sensitivity_bench.py --repeats 3 --segments 1,2,4

For the paper's case (cases/two_link_deploy.toml, prescribed joint motion, 201 output points) with 8 elements per
link and 1, 2, 4, 8 design segments per link (2 to 16 design variables), each at the case's rk4, the
trapezoidal rule (1.25 ms steps) and esdirk4 (2.5 ms, the planar schema default), it times (medians of ``--repeats``
rounds, after a warm-up that compiles; each round runs the three below in turn):

* one simulation (``simulate_arm``);
* the gradient of every output history by forward differences: one more simulation per design variable;
* the exact gradient (``simulate_with_sensitivities`` given the response and the ``ArmDynamics`` the simulation
  was run with, as the simulation component calls it: the component keeps the primal's dynamics, so the modes
  and invariants are not built again; the tangent kernel integrates the real states beside the derivatives,
  but ``simulate_arm`` is not called again);
* one evaluation of the equations of motion against its tangent with 4 directions (``eom``).

It writes benchmarks/sensitivity_results.json and docs/figures/sensitivity_scaling.png.  A benchmark, not a test:
nothing here asserts a time; the ratios are measured in the same run.
"""
from __future__ import annotations

import argparse
import dataclasses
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

import om_flexarm as fa                                               # noqa: E402
from om_flexarm.model.dynamics import ArmDynamics                   # noqa: E402
from om_flexarm.model.integration import simulate_arm                # noqa: E402
from om_flexarm.model.sensitivity import simulate_with_sensitivities  # noqa: E402
from om_flexarm.model.threads import single_threaded_blas             # noqa: E402

SETTINGS = {"rk4": dict(integrator="rk4", max_step_s=1e-4),
            "trapezoidal": dict(integrator="trapezoidal", max_step_s=1.25e-3),
            "esdirk4": dict(integrator="esdirk4", max_step_s=2.5e-3)}


def case_with_segments(base, segments: int, elements: int = 8):
    links = tuple(dataclasses.replace(link, n_elements=elements, outer_diameters_m=(0.05,) * segments)
                  for link in base.links)
    return dataclasses.replace(base, links=links)


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def median_times(fns, repeats: int) -> list:
    """Median wall time of each of ``fns``, run in turn ``repeats`` rounds."""
    times = [[] for _ in fns]
    for _ in range(repeats):
        for fn, record in zip(fns, times):
            start = time.perf_counter()
            fn()
            record.append(time.perf_counter() - start)
    return [statistics.median(t) for t in times]


def measure(case, repeats: int) -> dict:
    d = case.initial_diameters_m
    arm, trajectory, options = case.arm(d), case.make_trajectory(), case.simulation
    tangents = case.section_tangents(d)
    dynamics = ArmDynamics(arm)         # what ArmSimulation keeps of the primal for compute_partials
    response = simulate_arm(arm, trajectory, options, dynamics=dynamics)
    simulate_with_sensitivities(arm, trajectory, tangents, options, dynamics=dynamics,
                                response=response)                                           # warm-up (compile)

    def simulation():
        simulate_arm(case.arm(d), trajectory, options)

    def forward_differences():
        for j in range(d.size):
            step = d.copy()
            step[j] *= 1.0 + 1e-6
            simulate_arm(case.arm(step), trajectory, options)

    def exact():
        simulate_with_sensitivities(case.arm(d), trajectory, case.section_tangents(d), options, dynamics=dynamics,
                                    response=response)
    # interleaved, one of each per round, so that a change of the machine's load hits all three alike
    sim, fd, ex = median_times((simulation, forward_differences, exact), repeats)
    return dict(n_design_variables=int(d.size), simulation_s=sim, fd_gradient_s=fd, exact_gradient_s=ex,
                fd_over_simulation=fd / sim, exact_over_simulation=ex / sim)


def eom_ratio(case, lanes: int = 4, calls: int = 100000, repeats: int = 3) -> dict:
    """Time of one evaluation of the equations of motion and of its tangent with ``lanes`` directions."""
    from numba import njit
    from om_flexarm.model import kernel, kernel_tangent
    from om_flexarm.model.dynamics import ArmDynamics
    dyn = ArmDynamics(case.arm())
    arm = kernel.pack(dyn)
    darm = kernel_tangent.lanes([arm] * lanes)
    work, tw = kernel.workspace(arm, dyn.n), kernel_tangent.tangent_workspace(arm, dyn.n, lanes)
    rng = np.random.default_rng(0)
    th, thd = np.array([2.0, -2.5]), np.array([1.0, 2.0])
    eta, eta_dot = 1e-4 * rng.random(dyn.n_modes), 1e-3 * rng.random(dyn.n_modes)
    deta, deta_dot = rng.random((dyn.n_modes, lanes)), rng.random((dyn.n_modes, lanes))

    @njit
    def primal(count, arm, th, eta, thd, eta_dot, work):
        for _ in range(count):
            kernel.eom(arm, th, eta, thd, eta_dot, work)

    @njit
    def tangent(count, arm, darm, th, eta, deta, thd, eta_dot, deta_dot, work, tw):
        for _ in range(count):
            kernel_tangent.eom_tangent(arm, darm, th, eta, deta, thd, eta_dot, deta_dot, work, tw)
    p_args = (arm, th, eta, thd, eta_dot, work)
    t_args = (arm, darm, th, eta, deta, thd, eta_dot, deta_dot, work, tw)
    primal(10, *p_args)
    tangent(10, *t_args)
    p = median_time(lambda: primal(calls, *p_args), repeats) / calls
    t = median_time(lambda: tangent(calls, *t_args), repeats) / calls
    return dict(lanes=lanes, eom_us=p * 1e6, eom_tangent_us=t * 1e6, ratio=t / p)


def plot(results, out_path):
    from om_flexarm.figures.style import new_figure, save
    fig = new_figure((6.4, 4.2))
    ax = fig.add_subplot(111)
    for k, (name, rows) in enumerate(results.items()):
        n = [r["n_design_variables"] for r in rows]
        ax.plot(n, [r["fd_over_simulation"] for r in rows], "o--", color=f"C{k}", label=f"forward FD, {name}")
        ax.plot(n, [r["exact_over_simulation"] for r in rows], "s-", color=f"C{k}", label=f"exact, {name}")
    ax.set_xscale("log", base=2)
    ax.set_xlabel("design variables (1, 2, 4, 8 segments per link)")
    ax.set_ylabel("gradient time / one simulation")
    ax.set_title("Cost of the gradient of every history (paper case, 8 elements per link)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return save(fig, out_path)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per median (default 5)")
    parser.add_argument("--segments", default="1,2,4,8", help="design segments per link (default 1,2,4,8)")
    args = parser.parse_args(argv)
    base = fa.load_case(ROOT / "cases" / "two_link_deploy.toml")
    results = {}
    with single_threaded_blas():
        for name, setting in SETTINGS.items():
            rows = []
            for segments in (int(s) for s in args.segments.split(",")):
                case = case_with_segments(base, segments)
                case = dataclasses.replace(case, simulation=dataclasses.replace(case.simulation, **setting))
                row = measure(case, args.repeats)
                rows.append(row)
                print(f"{name:12s} {row['n_design_variables']:3d} DV: simulation {row['simulation_s'] * 1e3:7.1f} ms, "
                      f"FD gradient {row['fd_over_simulation']:5.2f} x, exact {row['exact_over_simulation']:5.2f} x",
                      flush=True)
            results[name] = rows
    eom = eom_ratio(base)
    print(f"eom: {eom['eom_us']:.2f} us, its tangent with {eom['lanes']} lanes {eom['eom_tangent_us']:.2f} us "
          f"({eom['ratio']:.2f} x)")
    out = dict(load_average=os.getloadavg(), repeats=args.repeats, date=time.strftime("%Y-%m-%d %H:%M:%S"),
               results=results, eom=eom)
    (HERE / "sensitivity_results.json").write_text(json.dumps(out, indent=1))
    print("wrote", HERE / "sensitivity_results.json", plot(results, ROOT / "docs" / "figures" / "sensitivity_scaling.png"))


if __name__ == "__main__":
    main()
