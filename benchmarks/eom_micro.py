"""Micro-benchmark of one right-hand side: the compiled equations of motion and the LDL^T solve of the Newton
matrix, per call, in a compiled loop.

    python benchmarks/eom_micro.py [--root DIR] [--reps 4000] [--repeat 7] [CASE ...]

For each case (default: the planar paper case, the paper case through the spatial core, the SCARA, the
articulated and the six-axis arm) at its initial design: the kernel's invariants (``pack``), one random state
(seed 0: joint angles and rates of order one, modal coordinates 1e-3, modal rates 1e-2), then the best of
``--repeat`` loops of ``--reps`` calls (the thread's CPU time: steadier than the wall clock on a shared
machine) of

* ``eom``: the planar :func:`om_flexarm.model.kernel.eom` or the spatial
  :func:`om_flexarm.model.spatial.kernel.eom` (the mass matrix and the forces);
* ``ldl``: :func:`om_flexarm.model.integrators.chol_solve` of the modal block of that mass matrix plus the
  identity (the size and structure of the integrators' Newton matrix ``M + a D + a^2 K``).

``--root``: the checkout to measure (default: this one), e.g. a copy of an older commit for a before/after pair
(a fresh ``NUMBA_CACHE_DIR`` for it, so that it compiles its own kernels).  The loops are compiled here without a
cache (a few seconds per case).  Prints one line per case: n (generalised speeds), the modal count m, the time
per ``eom`` and per ``ldl`` call in microseconds.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASES = ["cases/two_link_deploy.toml", "cases/two_link_deploy_spatial.toml", "cases/scara_pick.toml",
         "cases/articulated_3dof.toml", "cases/six_axis_pick.toml"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", default=CASES, help="case files (relative to --root)")
    parser.add_argument("--root", default=str(ROOT), help="the checkout to measure (default: this one)")
    parser.add_argument("--reps", type=int, default=4000, help="calls per timed loop")
    parser.add_argument("--repeat", type=int, default=7, help="timed loops per figure (the best is reported)")
    args = parser.parse_args(argv)
    root = Path(args.root).resolve()
    sys.path.insert(0, str(root))
    from numba import njit

    import om_flexarm
    from om_flexarm import load_case
    from om_flexarm.model import integrators
    from om_flexarm.model import kernel as planar
    from om_flexarm.model.spatial import kernel as spatial
    print(f"om_flexarm from {Path(om_flexarm.__file__).parent}", flush=True)

    @njit
    def loop_spatial(model, work, th, eta, thd, etad, reps):
        for _ in range(reps):
            spatial.eom(model, work, th, eta, thd, etad)

    @njit
    def loop_planar(arm, work, th, eta, thd, etad, reps):
        for _ in range(reps):
            planar.eom(arm, th, eta, thd, etad, work)

    @njit
    def loop_solve(S, b, ws, x, reps):
        for _ in range(reps):
            integrators.chol_solve(S, b, 0, S.shape[0], ws, x)

    def best(fn, *a):
        fn(*a[:-1], 10)
        times = []
        for _ in range(args.repeat):
            t = time.thread_time()
            fn(*a[:-1], a[-1])
            times.append((time.thread_time() - t) / a[-1])
        return min(times) * 1e6

    print(f"{'case':40s} {'n':>3s} {'m':>3s} {'eom us':>8s} {'ldl us':>8s}")
    for path in args.cases:
        case = load_case(root / path)
        dyn = case.kind.dynamics(case)
        N, nm = dyn.n_links, dyn.n_modes
        rng = np.random.default_rng(0)
        th, thd = rng.normal(size=N), rng.normal(size=N)
        eta, etad = 1e-3 * rng.normal(size=nm), 1e-2 * rng.normal(size=nm)
        if case.kind.name == "spatial":
            model = spatial.pack(dyn)
            work = spatial.workspace(model, dyn.n)
            t_eom = best(loop_spatial, model, work, th, eta, thd, etad, args.reps)
        else:
            model = planar.pack(dyn)
            work = planar.workspace(model, dyn.n)
            t_eom = best(loop_planar, model, work, th, eta, thd, etad, args.reps)
        S = np.ascontiguousarray(work.M[N:, N:]) + np.eye(nm)
        t_ldl = best(loop_solve, S, np.ones(nm), np.zeros(nm * nm), np.zeros(nm), args.reps)
        print(f"{path:40s} {dyn.n:3d} {nm:3d} {t_eom:8.2f} {t_ldl:8.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
