"""The SCARA example (cases/scara_pick.toml, the spatial kind) on compliant drives under PD + feedforward: the
structure designed first and the gains tuned afterwards, against both designed together (issue 24's co-design, in
the spatial kind; the paper's planar arm is studies/co_design.py).

* sequential: ``om-flexarm optimize`` with the case's gains fixed (minimum link weight, stress and deviation
  constraints), then the gains tuned for that structure (the smallest max deviation, Nelder-Mead on the log gains
  within the free gains' range);
* simultaneous: the same problem with ``[design] gains = "free"`` (the gains beside the diameters).

The drives: joints of 1e5 N m/rad (5 N m s/rad), rotors of 5e-5 kg m^2 behind 100:1 gears, PD on the motor angle
kp = (5e3, 2e3) N m/rad, kd = (100, 40) N m s/rad plus the rigid inverse dynamics; esdirk4 at 0.5 ms (the spatial
default) on 81 output points.  Writes studies/scara_co_design_results.json; ``--markdown`` prints the table of
docs/spatial.md from it.

    python studies/scara_co_design.py [--markdown]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import om_flexarm as fa  # noqa: E402

CASE = ROOT / "cases" / "scara_pick.toml"
RESULTS = Path(__file__).with_name("scara_co_design_results.json")
DRIVES = ["simulation.driving='closed-loop'", "links.*.joint_stiffness_Nm_rad=1e5",
          "links.*.joint_damping_Nms_rad=5", "links.*.rotor_inertia_kg_m2=5e-5", "links.*.gear_ratio=100",
          "control.kp_Nm_rad=[5e3, 2e3]", "control.kd_Nms_rad=[100, 40]", "simulation.integrator='esdirk4'",
          "simulation.max_step_s=5e-4", "simulation.n_time_points=81"]


def design_numbers(case, diameters_m) -> dict:
    r = case.simulate(diameters_m)
    ctrl = case.simulation.control
    return {"weight_N": float(case.weight_N(diameters_m)), "diameters_mm": [float(d) * 1e3 for d in diameters_m],
            "kp_Nm_rad": list(ctrl.kp_Nm_rad), "kd_Nms_rad": list(ctrl.kd_Nms_rad),
            "max_deviation_mm": r.max_deviation_m * 1e3, "max_stress_MPa": r.max_abs_stress_Pa * 1e-6,
            "peak_torque_Nm": [float(v) for v in np.max(np.abs(r.torques_Nm), axis=0)],
            "max_tracking_error_mrad": [v * 1e3 for v in r.summary()["max_abs_tracking_error_rad"]]}


def run() -> dict:
    from scipy.optimize import minimize
    fixed = fa.load_case(CASE, DRIVES)
    clock = time.perf_counter()
    seq = fa.run_problem(fa.build_problem(fixed))
    d = np.array(seq.diameters_mm) * 1e-3
    structure = {**design_numbers(fixed, d), "success": bool(seq.success), "wall_s": time.perf_counter() - clock}
    ctrl = fixed.simulation.control
    g0 = np.log(np.array(ctrl.kp_Nm_rad + ctrl.kd_Nms_rad))
    span = np.log(fixed.design.gain_range)

    def deviation(x):
        g = np.exp(x)
        return fixed.with_gains(g[:2], g[2:]).simulate(d).max_deviation_m

    clock = time.perf_counter()
    tuned = minimize(deviation, g0, method="Nelder-Mead", bounds=[(v - span, v + span) for v in g0],
                     options={"maxfev": 120, "xatol": 1e-3, "fatol": 1e-9})
    g = np.exp(tuned.x)
    after = {**design_numbers(fixed.with_gains(g[:2], g[2:]), d), "wall_s": time.perf_counter() - clock}
    free = fa.load_case(CASE, DRIVES + ["design.gains='free'"])
    clock = time.perf_counter()
    co = fa.run_problem(fa.build_problem(free))
    gains = co.gains
    together_case = free.with_gains([gains["kp1"], gains["kp2"]], [gains["kd1"], gains["kd2"]])
    together = {**design_numbers(together_case, np.array(co.diameters_mm) * 1e-3), "success": bool(co.success),
                "wall_s": time.perf_counter() - clock}
    return {"command": "python studies/scara_co_design.py", "overrides": DRIVES, "structure_first": structure,
            "gains_tuned_after": after, "together": together}


def markdown(res: dict) -> str:
    rows = [("structure first (the case's gains)", res["structure_first"]),
            ("... then the gains tuned", res["gains_tuned_after"]), ("designed together", res["together"])]
    out = ["| design | weight (N) | D (mm) | kp (N m/rad) | kd (N m s/rad) | max deviation (mm) | peak torque (N m) |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for name, r in rows:
        out.append(f"| {name} | {r['weight_N']:.3f} | {', '.join(f'{v:.2f}' for v in r['diameters_mm'])} | "
                   f"{', '.join(f'{v:.3g}' for v in r['kp_Nm_rad'])} | {', '.join(f'{v:.3g}' for v in r['kd_Nms_rad'])} | "
                   f"{r['max_deviation_mm']:.4f} | {', '.join(f'{v:.1f}' for v in r['peak_torque_Nm'])} |")
    return "\n".join(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--markdown", action="store_true", help="print the table from the stored results")
    args = ap.parse_args(argv)
    if args.markdown:
        print(markdown(json.loads(RESULTS.read_text())))
        return 0
    res = run()
    RESULTS.write_text(json.dumps(res, indent=1) + "\n")
    print(markdown(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
