"""The spatial histories of the shipped spatial cases, saved on one checkout and compared on another: the check
that a reorganised spatial kernel computes what the code before it did.

    python benchmarks/core_histories.py save FILE.npz [--root DIR]
    python benchmarks/core_histories.py compare FILE.npz [--tol 1e-10]

Each run simulates SCARA, articulated, the paper case through the spatial core and the six-axis arm, with rk4
and esdirk4 (the SCARA also with free joints, esdirk4; rk4 at 0.1 ms diverges there), and the planar paper
case with rk4, esdirk4 and the trapezoidal rule, and keeps the modal histories, the joint
torques, the end-effector deviation and the equivalent stresses; ``compare`` prints the largest deviation of
each, relative to the history's largest magnitude, and fails above ``--tol``.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

RUNS = [  # (name, case, overrides)
    ("scara-rk4", "cases/scara_pick.toml", ["simulation.integrator=rk4"]),
    ("scara-esdirk4", "cases/scara_pick.toml", ["simulation.integrator=esdirk4", "simulation.max_step_s=5e-4"]),
    ("scara-torque-esdirk4", "cases/scara_pick.toml", ["simulation.integrator=esdirk4",
                                                        "simulation.max_step_s=5e-4",
                                                        "simulation.driving=torque"]),
    ("articulated-rk4", "cases/articulated_3dof.toml", ["simulation.integrator=rk4"]),
    ("articulated-esdirk4", "cases/articulated_3dof.toml", ["simulation.integrator=esdirk4",
                                                            "simulation.max_step_s=5e-4"]),
    ("paper-spatial-rk4", "cases/two_link_deploy_spatial.toml", ["simulation.integrator=rk4"]),
    ("paper-spatial-esdirk4", "cases/two_link_deploy_spatial.toml", ["simulation.integrator=esdirk4",
                                                                    "simulation.max_step_s=2.5e-3"]),
    ("six-axis-rk4", "cases/six_axis_pick.toml", ["simulation.integrator=rk4", "simulation.max_step_s=1e-4"]),
    ("six-axis-esdirk4", "cases/six_axis_pick.toml", []),
    # the planar core (the shared integrators' compile-time changes must leave it bit-identical)
    ("planar-paper-rk4", "cases/two_link_deploy.toml", ["simulation.integrator=rk4"]),
    ("planar-paper-esdirk4", "cases/two_link_deploy.toml", ["simulation.integrator=esdirk4"]),
    ("planar-paper-trapezoidal", "cases/two_link_deploy.toml", ["simulation.integrator=trapezoidal"]),
]
FIELDS = ("eta", "eta_dot", "theta_rad", "torques_Nm", "deviation_m", "stress_Pa", "equivalent_stress_Pa")


def histories(root: Path) -> dict:
    sys.path.insert(0, str(root))
    from om_flexarm import load_case
    out = {}
    for name, path, overrides in RUNS:
        case = load_case(root / path, overrides)
        r = case.simulate(None)
        for f in FIELDS:
            if hasattr(r, f):
                out[f"{name}/{f}"] = np.asarray(getattr(r, f), dtype=float)
        print(f"{name}: {r.rhs_evaluations} rhs", flush=True)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("action", choices=("save", "compare"))
    p.add_argument("file")
    p.add_argument("--root", default=str(ROOT))
    p.add_argument("--tol", type=float, default=1e-10)
    p.add_argument("--only", default="")
    a = p.parse_args(argv)
    global RUNS
    if a.only:
        RUNS = [r for r in RUNS if any(s in r[0] for s in a.only.split(","))]
    h = histories(Path(a.root).resolve())
    if a.action == "save":
        np.savez(a.file, **h)
        return 0
    ref = np.load(a.file)
    worst = 0.0
    for key, val in h.items():
        if key not in ref:
            continue
        r = ref[key]
        scale = max(float(np.max(np.abs(r))), 1e-300)
        d = float(np.max(np.abs(val - r))) / scale if r.size else 0.0
        worst = max(worst, d)
        print(f"{key:40s} {d:.2e}")
    print(f"largest relative deviation {worst:.2e} (tolerance {a.tol:.0e})")
    return 0 if worst <= a.tol else 1


if __name__ == "__main__":
    sys.exit(main())
