"""Peer comparison: the paper's deployment simulated with Exudyn (optional ``bench`` extra).

Model (written for this benchmark from Exudyn's item reference; no Exudyn example code is used):

* each link is a chain of ``ObjectBeamGeometricallyExact2D`` elements (Simo-Reissner beam, nodes of type
  ``NodeRigidBody2D`` with coordinates x, y, phi) with the tube's EA, EI, rho A and rho I; the shear
  stiffness is set ``shear_factor`` (10) times the physical kappa G A (kappa = 0.5, thin tube) so that the
  beam behaves as om_flexarm's Euler-Bernoulli beams (physical shear flexibility would add ~1 % to the
  deviation; factor 100 changes the result by 0.02 % but makes Exudyn's Newton iterations struggle);
* the joints are driven kinematically: the base node is pinned (x = y = 0) and its rotation follows
  theta_1(t) - theta_1(0); the first node of link 2 shares the position of the last node of link 1 and
  its rotation is that node's rotation plus theta_2(t) - theta_2(0) (om_flexarm's link frame rides on
  the deformed tip of the previous link: same kinematics);  the prescribed angles come from
  ``case.make_trajectory().joint_motion(t)`` (the rigid inverse kinematics of the cycloidal line);
* the actuator (2 kg) and the end effector (1 kg) are ``ObjectRigidBody2D`` point masses sharing the
  joint nodes;
* implicit generalized-alpha integration with a fixed step, the end-effector position is sampled on
  om_flexarm's output grid (N_t = 201), and the deviation is |r_E - r_E,rigid|.

Run: ``python benchmarks/peer_exudyn.py [--quick]`` (writes benchmarks/peer_exudyn.json).
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
CASE = ROOT / "cases" / "two_link_deploy_horizontal.toml"   # the Exudyn model has no gravity
# our fast setting: implicit trapezoidal rule, two steps per output interval (docs/performance.md)
FAST = ['simulation.integrator="trapezoidal"', "simulation.max_step_s=1.25e-3"]
RK4 = ['simulation.integrator="rk4"', "simulation.max_step_s=1e-4"]   # "the paper case" rows: 0.1's rk4
VERBOSE = 0
MODIFIED_NEWTON = False


def import_exudyn(fast: bool = True):
    if fast:
        sys.exudynFast = True  # Exudyn's documented switch to its module without range checks
    import exudyn
    return exudyn


def tube_section(D, wall_ratio, E, rho, nu=0.33):
    t = wall_ratio * D
    d = D - 2 * t
    A = math.pi / 4 * (D**2 - d**2)
    I = math.pi / 64 * (D**4 - d**4)
    G = E / (2 * (1 + nu))
    return dict(A=A, I=I, EA=E * A, EI=E * I, rhoA=rho * A, rhoI=rho * I, kGA=0.5 * G * A)


def build_and_solve(case, n_el_per_link: int, steps: int, shear_factor: float = 10.0,
                    spectral_radius: float = 0.9, fast: bool = True, newton_rtol: float = 1e-6,
                    newton_atol: float = 1e-6, table_dt: float = 1e-4, linear_solver: str = "EXUdense",
                    modified_newton: bool | None = None, prestep_offsets: bool = False,
                    adaptive_step: bool = True):
    """One Exudyn simulation; returns (t, r_E (n, 2), wall_s of SolveDynamic, wall_s of set-up).

    ``linear_solver`` names an ``exudyn.LinearSolverType`` (EXUdense, EigenDense, EigenSparse);
    ``modified_newton`` None keeps this module's MODIFIED_NEWTON; ``prestep_offsets`` sets the joint-angle
    offsets of the constraints once per step in a pre-step user function (to the angle at the step's end) instead
    of evaluating an offset user function at every Newton iteration; ``adaptive_step`` False stops Exudyn from
    halving a step whose Newton iteration fails (the run then fails instead of silently taking more steps)."""
    exu = import_exudyn(fast)
    import exudyn.itemInterface as ii

    t_setup = time.perf_counter()
    traj = case.make_trajectory()
    T = case.trajectory.duration_s
    n_out = case.simulation.n_time_points
    th0 = np.asarray(traj.joint_motion(0.0)[0], dtype=float)
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddNode(ii.NodePointGround(referenceCoordinates=[0.0, 0.0, 0.0]))
    m_ground = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=ground, coordinate=0))

    origin = np.zeros(2)
    phi = 0.0
    link_nodes = []
    for k, link in enumerate(case.links):
        phi += th0[k]
        D = link.outer_diameters_m[0]
        s = tube_section(D, link.wall_ratio, link.youngs_modulus_Pa, link.density_kg_m3)
        L = link.length_m
        le = L / n_el_per_link
        u = np.array([math.cos(phi), math.sin(phi)])
        nodes = [mbs.AddNode(ii.NodeRigidBody2D(referenceCoordinates=[*(origin + i * le * u), 0.0]))
                 for i in range(n_el_per_link + 1)]
        for i in range(n_el_per_link):
            mbs.AddObject(ii.ObjectBeamGeometricallyExact2D(
                nodeNumbers=[nodes[i], nodes[i + 1]], length=le, massPerLength=s["rhoA"],
                crossSectionInertia=s["rhoI"], bendingStiffness=s["EI"],
                axialStiffness=s["EA"], shearStiffness=shear_factor * s["kGA"]))
        if link.tip_mass_kg > 0:
            mbs.AddObject(ii.ObjectRigidBody2D(mass=link.tip_mass_kg,
                                               inertia=max(link.tip_rotary_inertia_kg_m2, 1e-12),
                                               nodeNumber=nodes[-1]))
        link_nodes.append(nodes)
        origin = origin + L * u

    def coord(node, c):
        return mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=node, coordinate=c))

    # prescribed joint angles: om_flexarm's joint_motion tabulated once on a fine grid, then cubic Hermite
    # interpolation (theta and theta_dot) in plain Python inside Exudyn's offset user functions; with
    # table_dt = 1e-4 s its error is ~1e-14 rad (checked against joint_motion at random times)
    n_tab = int(round(T / table_dt))
    t_tab = np.linspace(0.0, T, n_tab + 1)
    TH, THD, _ = traj.joint_motion(t_tab)
    h_tab = T / n_tab
    tables = [(list(TH[:, k] - th0[k]), list(THD[:, k] * h_tab)) for k in range(len(case.links))]

    def angle_offset(k):
        p, m = tables[k]

        def uf(mbs_, t, itemNumber, lOffset):
            x = t / h_tab
            i = min(max(int(x), 0), n_tab - 1)
            u = x - i
            u2 = u * u
            u3 = u2 * u
            return ((2 * u3 - 3 * u2 + 1) * p[i] + (u3 - 2 * u2 + u) * m[i] + (-2 * u3 + 3 * u2) * p[i + 1]
                    + (u3 - u2) * m[i + 1])
        return uf

    def offset_kw(k):
        return {} if prestep_offsets else dict(offsetUserFunction=angle_offset(k))

    angle_constraints = []
    base = link_nodes[0][0]
    for c in (0, 1):
        mbs.AddObject(ii.CoordinateConstraint(markerNumbers=[m_ground, coord(base, c)]))
    angle_constraints.append(mbs.AddObject(ii.CoordinateConstraint(markerNumbers=[m_ground, coord(base, 2)],
                                                                   **offset_kw(0))))
    for k in range(1, len(link_nodes)):
        a, b = link_nodes[k - 1][-1], link_nodes[k][0]
        for c in (0, 1):
            mbs.AddObject(ii.CoordinateConstraint(markerNumbers=[coord(a, c), coord(b, c)]))
        angle_constraints.append(mbs.AddObject(ii.CoordinateConstraint(markerNumbers=[coord(a, 2), coord(b, 2)],
                                                                       **offset_kw(k))))
    if prestep_offsets:
        offsets = [angle_offset(k) for k in range(len(link_nodes))]
        def prestep(mbs_, t):
            # Exudyn passes the time the step is solved for: the result is bit-identical to the offset user
            # functions (checked on 4 elements/link, 200 steps; tests/test_peer_work_precision.py)
            for k, obj in enumerate(angle_constraints):
                mbs_.SetObjectParameter(obj, "offset", offsets[k](mbs_, t, obj, 0.0))
            return True
        mbs.SetPreStepUserFunction(prestep)
    tip = link_nodes[-1][-1]
    sensor = mbs.AddSensor(ii.SensorNode(nodeNumber=tip, outputVariableType=exu.OutputVariableType.Position,
                                         storeInternal=True, writeToFile=False))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.timeIntegration.endTime = T
    ss.timeIntegration.numberOfSteps = steps
    ss.timeIntegration.verboseMode = VERBOSE
    ss.timeIntegration.generalizedAlpha.spectralRadius = spectral_radius
    ss.timeIntegration.newton.useModifiedNewton = MODIFIED_NEWTON if modified_newton is None else modified_newton
    ss.timeIntegration.adaptiveStep = adaptive_step
    ss.linearSolver.solverType = getattr(exu.LinearSolverType, linear_solver)
    ss.timeIntegration.newton.relativeTolerance = newton_rtol
    ss.timeIntegration.newton.absoluteTolerance = newton_atol
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = T / (n_out - 1)
    ss.show.computationTime = False
    ss.show.statistics = False
    setup_s = time.perf_counter() - t_setup
    start = time.perf_counter()
    mbs.SolveDynamic(ss, showHints=VERBOSE > 0)
    solve_s = time.perf_counter() - start
    data = np.asarray(mbs.GetSensorStoredData(sensor))
    return data[:, 0], data[:, 1:3], solve_s, setup_s


def deviation(case, t, rE):
    from om_flexarm.model.trajectory import forward_kinematics
    traj = case.make_trajectory()
    lengths = [l.length_m for l in case.links]
    rigid = forward_kinematics(lengths, traj.joint_motion(t)[0])[:, -1, :]
    return np.linalg.norm(rE - rigid, axis=1)


def timed_ours(case, repeats):
    import om_flexarm as of
    of.simulate(case)  # compile / warm
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = of.simulate(case)
        walls.append(time.perf_counter() - t0)
    return r.max_deviation_m, statistics.median(walls)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer refinements and repeats")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--out", default=str(HERE / "peer_exudyn.json"))
    args = ap.parse_args(argv)
    import exudyn
    import om_flexarm as of

    repeats = args.repeats or (3 if args.quick else 7)
    case = of.load_case(CASE, RK4)
    ours_dev, ours_s = timed_ours(case, repeats)
    # our own converged value (8 elements, 6 bending + 2 axial modes per link) as the common reference
    ref_case = of.load_case(CASE, RK4 + ["links.*.n_elements=8", "links.*.bending_modes=6", "links.*.axial_modes=2",
                                   "simulation.max_step_s=1e-5"])
    ref_dev = of.simulate(ref_case).max_deviation_m
    print(f"om_flexarm paper case: {ours_dev * 1e3:.4f} mm in {ours_s * 1e3:.1f} ms (median of {repeats}); "
          f"refined reference {ref_dev * 1e3:.4f} mm")
    # step counts are multiples of N_t - 1 = 200 so that the sensor samples om_flexarm's output grid
    grid = [(2, 200), (2, 400), (2, 1000), (4, 200), (4, 400), (4, 1000), (8, 400), (8, 1000)]
    if not args.quick:
        grid += [(8, 2000), (16, 2000)]
    rows = []
    for n_el, steps in grid:
        try:
            t, rE, solve_s, setup_s = build_and_solve(case, n_el, steps)
            dev = float(deviation(case, t, rE).max())
            rows.append(dict(n_el_per_link=n_el, steps=steps, max_deviation_m=dev, solve_s=solve_s,
                             setup_s=setup_s, rel_to_ours=dev / ours_dev - 1, rel_to_reference=dev / ref_dev - 1))
            print(f"exudyn {n_el:3d} el/link {steps:5d} steps: {dev * 1e3:.4f} mm ({(dev / ours_dev - 1) * 100:+.2f} % "
                  f"vs ours) solve {solve_s * 1e3:.1f} ms", flush=True)
        except Exception as exc:  # a failed Newton iteration etc.
            rows.append(dict(n_el_per_link=n_el, steps=steps, error=str(exc)))
            print(f"exudyn {n_el} el/link {steps} steps: FAILED {exc}", flush=True)
    # matched accuracy: within 1 % of our paper-case value AND within 1 % of Exudyn's own finest model
    # (each code then sits within 1 % of its converged answer, and those agree to better than 1 %)
    good = [r for r in rows if "error" not in r]
    finest = max(good, key=lambda r: (r["n_el_per_link"], r["steps"]))
    for r in good:
        r["rel_to_exudyn_finest"] = r["max_deviation_m"] / finest["max_deviation_m"] - 1
    ok = [r for r in good if abs(r["rel_to_ours"]) <= 0.01 and abs(r["rel_to_exudyn_finest"]) <= 0.01]
    matched = None
    if ok:
        best = min(ok, key=lambda r: r["solve_s"])
        walls = []
        for _ in range(repeats):
            t, rE, solve_s, setup_s = build_and_solve(case, best["n_el_per_link"], best["steps"])
            walls.append(solve_s + setup_s)
        fast_dev, fast_s = timed_ours(of.load_case(CASE, FAST), repeats)
        matched = dict(best, exudyn_median_s=statistics.median(walls), ours_median_s=ours_s,
                       ratio_exudyn_over_ours=statistics.median(walls) / ours_s,
                       ours_fast_overrides=FAST, ours_fast_max_deviation_m=fast_dev,
                       ours_fast_rel_to_ours=fast_dev / ours_dev - 1, ours_fast_median_s=fast_s,
                       ratio_exudyn_over_ours_fast=statistics.median(walls) / fast_s)
        print(f"matched accuracy: exudyn {best['n_el_per_link']} el/link, {best['steps']} steps, "
              f"{matched['exudyn_median_s'] * 1e3:.1f} ms vs ours {ours_s * 1e3:.1f} ms (rk4): "
              f"ratio {matched['ratio_exudyn_over_ours']:.2f}; ours trapezoidal {fast_s * 1e3:.1f} ms "
              f"({(fast_dev / ours_dev - 1) * 100:+.2f} % vs rk4): ratio {matched['ratio_exudyn_over_ours_fast']:.2f}")
    out = dict(exudyn_version=exudyn.__version__, ours_max_deviation_m=ours_dev, ours_median_s=ours_s,
               reference_max_deviation_m=ref_dev, exudyn_finest=finest, repeats=repeats, sweep=rows, matched=matched,
               settings=dict(shear_factor=10.0, spectral_radius=0.9, newton_rtol=1e-6, newton_atol=1e-6,
                             modified_newton=MODIFIED_NEWTON, fast_module=True))
    Path(args.out).write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
