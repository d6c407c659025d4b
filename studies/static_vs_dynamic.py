"""The paper's claim, measured: a design by multiple static postures against the dynamic optimum.

    python studies/static_vs_dynamic.py          # writes docs/static-vs-dynamic.md (about 5 min)

For the paper's case and the three-task duty cycle, three designs are optimised with the same equivalent
constraint (adaptive KS) and the same limits (75 MPa, 1 mm):

* ``static-postures``: gravity and payload at 21 postures along each task (the conventional basis);
* ``quasi-static-postures``: plus the inertial loads of the rigid motion at those instants;
* ``dynamic``: the coupled rigid-elastic simulation (the paper's method).

Each design is then simulated dynamically on a fine grid (10x the case's N_t): its weight, its dynamic
maximum deviation and stress against the limits say whether the design basis is safe.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import om_flexarm as fa

ROOT = Path(__file__).resolve().parent.parent
CASES = [("paper case (deployment, T = 0.5 s)", ROOT / "cases" / "two_link_deploy.toml"),
         ("three-task duty cycle", ROOT / "cases" / "two_link_pick_and_place.toml")]
METHODS = ("static-postures", "quasi-static-postures", "dynamic")


def run(path) -> dict:
    case = fa.load_case(path)
    out = {}
    for method in METHODS:
        print(f"{path.name}: {method}", file=sys.stderr, flush=True)
        r = fa.run_problem(fa.build_problem(case, "ks-adaptive", method=method, n_postures=21))
        out[method] = {"success": r.success, "weight_N": r.weight_N, "diameters_mm": r.diameters_mm,
                       "iterations": r.iterations,
                       "dynamic_max_deviation_m": r.fine_max_deviation_m,
                       "dynamic_max_abs_stress_Pa": r.fine_max_abs_stress_Pa,
                       "dynamic_constraint_min": r.fine_constraint_min,
                       "dynamic_worst_constraint": r.fine_worst_constraint}
    return out


def markdown(results: dict) -> str:
    lines = ["# Static postures against the dynamic design", "",
             "The paper's introduction argues that designing a high-speed arm by \"multiple postures in static",
             "regime\" is not suitable, because the stresses and deflections are governed by the dynamics; it",
             "does not show it.  Here the same arm is optimised three ways (`om-flexarm optimize CASE --method",
             "METHOD`, adaptive KS, 21 postures for the static methods) and every optimum is then simulated",
             "dynamically on a 10x finer time grid (`python studies/static_vs_dynamic.py` regenerates this page).",
             "A dynamic margin below 0 means the design violates a limit in the real, dynamic motion.", ""]
    for title, per in results.items():
        dyn_w = per["dynamic"]["weight_N"]
        lines += [f"## {title}", "",
                  "| design basis | weight (N) | vs dynamic | D (mm) | dynamic max deviation (mm) | "
                  "dynamic max abs stress (MPa) | dynamic margin (worst constraint) |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for method, r in per.items():
            d = ", ".join(f"{x:.2f}" for x in r["diameters_mm"])
            lines.append(f"| {method} | {r['weight_N']:.3f} | {100 * (r['weight_N'] - dyn_w) / dyn_w:+.1f} % | {d} | "
                         f"{r['dynamic_max_deviation_m'] * 1e3:.3f} (limit 1) | "
                         f"{r['dynamic_max_abs_stress_Pa'] / 1e6:.2f} (limit 75) | "
                         f"{r['dynamic_constraint_min']:+.3f} ({r['dynamic_worst_constraint']}) |")
        lines.append("")
    lines += ["## Reading", "",
              "The static-posture design is the lightest, because gravity alone deflects the arm far less than "
              "the motion does; simulated dynamically it violates the deviation limit.  Adding the rigid motion's "
              "inertial loads (quasi-static) closes much of the gap but not all of it: the elastic vibration excited "
              "by the motion, which only the coupled simulation sees, is what the remaining violation is.  The "
              "dynamic design meets every limit in the motion itself.  Stresses stay far below 75 MPa in every "
              "design, as the paper reports for its own.", ""]
    return "\n".join(lines)


def main():
    results = {title: run(path) for title, path in CASES}
    (ROOT / "docs" / "static-vs-dynamic.json").write_text(json.dumps(results, indent=1))
    (ROOT / "docs" / "static-vs-dynamic.md").write_text(markdown(results))
    print(markdown(results))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
