"""Where one evaluation of the spatial lanes tangent spends its time (issue 21: the exact gradient's cost).

    python benchmarks/tangent_micro.py                           # SCARA, lanes 0 1 2 4 8
    python benchmarks/tangent_micro.py --case articulated_3dof --lanes 6

Every figure is one call timed inside a compiled loop (``--reps`` calls, the median of ``--rounds`` loops), so no
Python call or unboxing of the invariants' tuples is counted (inside the tangent integrators there is none):

* ``eom``: the real equations of motion (:func:`om_flexarm.model.spatial.kernel.eom`);
* ``residual_tangent`` and ``eom_tangent`` with P lanes (P = 0: their real pass and loop overhead alone), the
  former also on the sparse lanes of :func:`~om_flexarm.model.spatial.kernel_tangent.lane_work` (the integrators');
* ``accumulate (dM)`` and ``residual (dr)``: one body's share of :func:`eom_tangent` (``M += T^T Mz T`` and its
  lanes) and of :func:`residual_tangent` (``d T^T (Mz T y_dot - force)``) at the state the pass leaves (the
  last body), times the bodies of the arm;
* ``ldl_solve_lanes``: the modal mass matrix's factor applied to P lanes;
* ``newton dM lanes``: the part of the Newton correction's lanes that reads the mass matrix's lanes
  (``dM_mm (W - dv)``, m x m x P multiply-adds).

The case's own design, a random state (small modal amplitudes, joint rates of a few rad/s) and random
accelerations.  A benchmark, not a test: nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import om_flexarm as fa                                                        # noqa: E402
from om_flexarm.model.sensitivity import COMPLEX_STEP                          # noqa: E402
from om_flexarm.model.spatial import kernel, kernel_tangent as kt              # noqa: E402
from om_flexarm.model.spatial.dynamics import SpatialDynamics                  # noqa: E402
from om_flexarm.model.spatial.sensitivity import _stepped_dynamics, lane_invariants   # noqa: E402

njit = kernel.njit


@njit
def _loop_eom(model, work, th, eta, thd, etad, reps):
    for _ in range(reps):
        kernel.eom(model, work, th, eta, thd, etad)


@njit
def _loop_residual(model, dmodel, work, tw, th, eta, deta, thd, etad, detad, reps):
    for _ in range(reps):
        kt.residual_tangent(model, dmodel, work, tw, th, eta, deta, thd, etad, detad)


@njit
def _loop_eom_tangent(model, dmodel, work, tw, th, eta, deta, thd, etad, detad, reps):
    for _ in range(reps):
        kt.eom_tangent(model, dmodel, work, tw, th, eta, deta, thd, etad, detad)


@njit
def _loop_accumulate(work, tw, nz, off, mk, na, reps):
    for _ in range(reps):
        kt._accumulate_t(work.M, work.f, tw.dM, tw.df, tw.Fv, tw.Fo, tw.dFv, tw.dFo, tw.Mz, tw.dMz, tw.force,
                         tw.dforce, nz, off, mk, tw.G, tw.dG, tw.act, na, True)


@njit
def _loop_residual_body(tw, nz, off, mk, na, reps):
    for _ in range(reps):
        kt._residual_t(tw, tw.Fv, tw.Fo, tw.dFv, tw.dFo, tw.Mz, tw.dMz, tw.force, tw.dforce, nz, off, mk, tw.act,
                       na, True)


@njit
def _loop_ldl(ws, m, B, X, reps):
    for _ in range(reps):
        kt.ldl_solve_lanes(ws, m, B, X)


@njit
def _loop_newton_dM(dM, lo, m, u, col, reps):
    P = col.shape[1]
    for _ in range(reps):
        for r in range(m):
            for c in range(m):
                v = u[c]
                for p in range(P):
                    col[r, p] += dM[lo + r, lo + c, p] * v


def _per_call(fn, args, reps, rounds):
    fn(*args, 1)                                   # compile
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        fn(*args, reps)
        times.append((time.perf_counter() - start) / reps)
    return statistics.median(times) * 1e6


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--case", default="scara_pick")
    parser.add_argument("--lanes", default="0,1,2,4,8", help="lane counts P to time")
    parser.add_argument("--reps", type=int, default=2000)
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)
    case = fa.load_case(ROOT / "cases" / f"{args.case}.toml")
    d = case.initial_diameters_m
    arm = case.arm(d)
    dyn = SpatialDynamics(arm)
    h = COMPLEX_STEP
    stepped = [_stepped_dynamics(dyn, arm, t, h)[0] for t in case.section_tangents(d)]
    real = kernel.pack(dyn)
    full = lane_invariants(real, stepped, h)
    N, nm, n = dyn.n_links, dyn.n_modes, dyn.n
    rng = np.random.default_rng(7)
    th, thd = rng.normal(size=N), 3.0 * rng.normal(size=N)
    eta, etad = 1e-3 * rng.normal(size=nm), 0.1 * rng.normal(size=nm)
    work = kernel.workspace(real, n)
    reps, rounds = args.reps, args.rounds
    bodies = N + int(np.count_nonzero(real.has_tip_body))
    print(f"{args.case}: {N} joints, {nm} modes (n = {n}), {bodies} bodies; us per call")
    print(f"  eom (real)                       {_per_call(_loop_eom, (real, work, th, eta, thd, etad), reps, rounds):8.2f}")
    for P in (int(p) for p in args.lanes.split(",")):
        idx = [j % full.SN.shape[-1] for j in range(P)]      # the case's directions, repeated past their count
        dmodel = kernel.SpatialInvariants(*(np.ascontiguousarray(a[..., idx]) if isinstance(a, np.ndarray)
                                            and a.dtype.kind == "f" else a for a in full))
        deta, detad = 1e-3 * rng.normal(size=(nm, P)), 0.1 * rng.normal(size=(nm, P))
        tw = kt.tangent_work(real, n, P)
        tw.acc[:] = np.concatenate([rng.normal(size=N), 10.0 * rng.normal(size=nm)])
        targs = (real, dmodel, work, tw, th, eta, deta, thd, etad, detad)
        res = _per_call(_loop_residual, targs, reps, rounds)
        full_t = _per_call(_loop_eom_tangent, targs, reps, rounds)
        sparse = kt.lane_work(real, dmodel, n, P) if hasattr(kt, "lane_work") else tw
        sparse.acc[:] = tw.acc
        res_s = _per_call(_loop_residual, (real, dmodel, work, sparse, th, eta, deta, thd, etad, detad), reps, rounds)
        # the last body's state, as the pass leaves it: its share timed alone
        mk = int(real.n_modes[-1])
        off = int(real.eta_start[-1])
        na = kt._active(tw.act, N, N, off + mk, n)
        acc_b = _per_call(_loop_accumulate, (work, tw, 6 + mk, off, mk, na), reps, rounds)
        res_b = _per_call(_loop_residual_body, (tw, 6 + mk, off, mk, na), reps, rounds)
        line = (f"  P = {P}: residual_tangent {res:8.2f} (sparse lanes {res_s:8.2f})   eom_tangent {full_t:8.2f}   one link body's "
                f"accumulate (dM) {acc_b:7.2f}, residual (dr) {res_b:7.2f}")
        if P:
            L = np.tril(rng.normal(size=(nm, nm)), -1) + np.eye(nm) * 3.0
            ws = L.ravel().copy()
            B, X = rng.normal(size=(nm, P)), np.zeros((nm, P))
            col = np.zeros((nm, P))
            line += (f", ldl_solve_lanes {_per_call(_loop_ldl, (ws, nm, B, X), reps, rounds):6.2f}"
                     f", newton dM lanes {_per_call(_loop_newton_dM, (tw.dM, N, nm, rng.normal(size=nm), col), reps, rounds):6.2f}")
        print(line, flush=True)


if __name__ == "__main__":
    main()
