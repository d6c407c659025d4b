"""Verification study of the dynamics core and the interpretation study of the paper's example.

Regenerate docs/verification.md and docs/figures/deviation_initial.png with

    python studies/verification_study.py

(about 10-20 minutes with the pure-Python right-hand side; every simulation result is cached in
``--cache`` (default ``studies/.cache/verification.json``, untracked), so a re-run only computes what is missing;
``--fresh`` ignores the cache; ``--only figure`` redraws docs/figures/deviation_initial.png alone, from
three simulations).  The analytic reference values come from the test modules in ``tests/``
(they are independent of the code under test: closed forms, frequency equations, published data).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

import om_flexarm as fa  # noqa: E402

# the switches below are taken from the horizontal-plane reading (all switches off); the default case file,
# cases/two_link_deploy.toml, is that reading with gravity along -Y (chosen in docs/reproduction.md)
CASE = ROOT / "cases" / "two_link_deploy_horizontal.toml"
# the model is verified with the converged reference integrator, rk4 at 0.1 ms (the case file's; the schema's
# default since 0.2 is esdirk4, whose own error docs/performance.md measures)
RK4 = ['simulation.integrator="rk4"', "simulation.max_step_s=1e-4"]
DOC = ROOT / "docs" / "verification.md"
FIG_DIR = ROOT / "docs" / "figures"
COMMAND = "python studies/verification_study.py"

INITIAL_MM = (50.0, 50.0, 50.0, 50.0)
MCC_MM = (54.266, 44.150, 37.552, 26.315)
DESIGNS = {"initial (all 50 mm)": INITIAL_MM, "MCC (Table 1)": MCC_MM}

G_Y = "model.gravity_m_s2=[0.0,-9.81]"
G_X = "model.gravity_m_s2=[-9.81,0.0]"
G_PX = "model.gravity_m_s2=[9.81,0.0]"
G_PY = "model.gravity_m_s2=[0.0,9.81]"
A05 = "trajectory.displacement_m=[0.5,0.5]"
ATT = "links.*.modes_include_attached=true"
FULL = ("links.*.bending_modes=4", "links.*.axial_modes=2", "simulation.max_step_s=2.5e-5")
TORQUE = 'simulation.driving="torque"'
DISP = 'simulation.deviation="displacement"'
UNDEF = 'simulation.initial_state="undeformed"'

# (label, overrides): one switch at a time from the case file's defaults
SWITCHES = [
    ("default: 0.6 m, horizontal plane, beam-only modes, 3 modes, prescribed, position", ()),
    ("amplitude 0.5 m", (A05,)),
    ("gravity -Y, static start", (G_Y,)),
    ("gravity -Y, undeformed start", (G_Y, UNDEF)),
    ("gravity +Y, static start", (G_PY,)),
    ("gravity -X, static start", (G_X,)),
    ("gravity +X, static start", (G_PX,)),
    ("modes with attached masses", (ATT,)),
    ("full FE basis (4 bending + 2 axial per link)", FULL),
    ("torque-driven (open-loop rigid torques)", (TORQUE,)),
    ("deviation from displacements since t = 0", (DISP,)),
]
# combinations of switches
COMBOS = [
    ("gravity -Y + displacement reading", (G_Y, DISP)),
    ("gravity -Y + undeformed start + displacement reading", (G_Y, UNDEF, DISP)),
    ("gravity -Y + amplitude 0.5 m", (G_Y, A05)),
    ("gravity -Y + amplitude 0.5 m + displacement reading", (G_Y, A05, DISP)),
    ("gravity -Y + undeformed start + amplitude 0.5 m", (G_Y, UNDEF, A05)),
    ("gravity -X + displacement reading", (G_X, DISP)),
    ("gravity -Y + attached-mass modes", (G_Y, ATT)),
    ("gravity -Y + attached-mass modes + full basis", (G_Y, ATT) + FULL),
    ("attached-mass modes + full basis", (ATT,) + FULL),
    ("amplitude 0.5 m + attached-mass modes + full basis", (A05, ATT) + FULL),
    ("gravity -Y + torque-driven", (G_Y, TORQUE)),
    ("gravity -X + full basis", (G_X,) + FULL),
    ("gravity -Y + full basis + displacement reading", (G_Y, DISP) + FULL),
    ("gravity -Y + full basis + amplitude 0.5 m", (G_Y, A05) + FULL),
    ("gravity -Y + undeformed start + amplitude 0.5 m + full basis", (G_Y, UNDEF, A05) + FULL),
    ("gravity -Y + undeformed start + amplitude 0.5 m + attached-mass modes", (G_Y, UNDEF, A05, ATT)),
]


# ------------------------------------------------------------------------------------------ cache
class Cache:
    def __init__(self, path: Path, fresh: bool):
        self.path = path
        self.data = {} if fresh or not path.exists() else json.loads(path.read_text())

    def get(self, key, compute):
        if key not in self.data:
            t0 = time.perf_counter()
            value = compute()
            print(f"  [{time.perf_counter() - t0:6.1f} s] {key}", flush=True)
            self.data[key] = value
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.path.write_text(json.dumps(self.data, indent=1))
        return self.data[key]


def run_case(overrides, diameters_mm, keep_history=False):
    case = fa.load_case(CASE, RK4 + list(overrides))
    r = fa.simulate(case, np.asarray(diameters_mm) * 1e-3)
    out = {"max_deviation_m": r.max_deviation_m, "time_of_max_deviation_s": r.time_of_max_deviation_s,
           "max_abs_stress_Pa": r.max_abs_stress_Pa, "critical_stress_point": r.critical_stress_point,
           "time_of_max_stress_s": float(r.t_s[int(np.argmax(np.max(np.abs(r.stress_Pa), axis=1)))]),
           "weight_N": r.weight_N, "wall_s": r.wall_s, "rhs_evaluations": r.rhs_evaluations,
           "deviation_at_0_m": float(r.deviation_m[0])}
    if keep_history:
        out["t_s"] = r.t_s.tolist()
        out["deviation_m"] = r.deviation_m.tolist()
    return out


def run_key(design, overrides):
    return "sim|" + ",".join(f"{d:g}" for d in design) + "|" + ";".join(overrides)


def interpretation_rows(cache):
    rows = []
    for label, ov in SWITCHES + COMBOS:
        res = {}
        for dname, d in DESIGNS.items():
            keep = (d == INITIAL_MM and not ov)
            res[dname] = cache.get(run_key(d, ov), lambda d=d, ov=ov, keep=keep: run_case(ov, d, keep))
        rows.append((label, ov, res))
    return rows


# ------------------------------------------------------------------------------------------ main
def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cache", type=Path, default=ROOT / "studies" / ".cache" / "verification.json",
                   help="results of earlier runs (default: studies/.cache/verification.json)")
    p.add_argument("--fresh", action="store_true", help="ignore the cache")
    p.add_argument("--only", choices=("matrix", "checks", "all", "figure"), default="all",
                   help="figure: only docs/figures/deviation_initial.png (three simulations)")
    args = p.parse_args(argv)
    cache = Cache(args.cache, args.fresh)
    if args.only == "figure":
        deviation_figure(cache)
        print(f"wrote {(FIG_DIR / 'deviation_initial.png').relative_to(ROOT)}")
        return
    if args.only in ("matrix", "all"):
        rows = interpretation_rows(cache)
    if args.only in ("checks", "all"):
        checks = run_checks(cache)
    if args.only == "all":
        write_doc(rows, checks, cache)


def run_checks(cache):
    """Every verification check with its measured numbers (reference values from tests/)."""
    import test_fem as tf
    import test_modes as tm
    import test_rigid_limit as tr
    import test_energy as te
    import test_spinup as ts
    from om_flexarm.model.dynamics import ArmDynamics
    from om_flexarm.model.invariants import link_invariants
    from om_flexarm.model.integration import SimulationError

    c = {}

    def fe():
        sec = tf.GivenSection(7.0e-4, 1.6e-7, 0.025)
        EI, EA = tf.E * sec.second_moment_m4, tf.E * sec.area_m2
        u, v, psi = tf.tip_response(tf.make_link(2, sec), [4.0e4, 123.0, 0.0])
        return {"v": abs(v / (123.0 * tf.L**3 / (3 * EI)) - 1), "psi": abs(psi / (123.0 * tf.L**2 / (2 * EI)) - 1),
                "u": abs(u / (4.0e4 * tf.L / EA) - 1)}
    c["fe"] = cache.get("check|fe", fe)

    def modes():
        out = {}
        for n_el in (2, 4, 8):
            for mu in (0.0, 0.5, 1.0, 5.0):
                inv = link_invariants(tm.link_with_tip(n_el, mu, n_bending_modes=1, n_axial_modes=1))
                om = inv.modes.omega_rad_s
                eb = tm.bending_omega(tm.bending_root(mu), tm.E * tm.SEC.second_moment_m4, tm.RHO * tm.SEC.area_m2, tm.L)
                ea = tm.axial_omega(tm.axial_root(mu), tm.E * tm.SEC.area_m2, tm.M_BEAM, tm.L)
                out[f"{n_el}|{mu}"] = [tm.bending_root(mu), om[0] / eb - 1, tm.axial_root(mu), om[1] / ea - 1]
        return out
    c["modes"] = cache.get("check|modes", modes)

    def rigid():
        t, th, thd, thdd, tau, dev = tr.stiff_prescribed_run(tr.INITIAL, 1e6)
        ref = tr.rigid_inverse_dynamics(th, thd, thdd, tr.INITIAL)
        nominal = fa.simulate(fa.load_case(CASE, RK4), tr.INITIAL)
        th0, thd0, thdd0 = fa.load_case(CASE, RK4).make_trajectory().joint_motion(nominal.t_s)
        ref0 = tr.rigid_inverse_dynamics(th0, thd0, thdd0, tr.INITIAL)
        case_t = fa.load_case(CASE, RK4 + ['simulation.driving="torque"', "model.gravity_m_s2=[0.0,-9.81]"])
        rt = fa.simulate(case_t, tr.MCC)
        a, b, cc = case_t.make_trajectory().joint_motion(rt.t_s)
        reft = tr.rigid_inverse_dynamics(a, b, cc, tr.MCC, (0.0, -9.81))
        return {"dev_ratio": float(dev.max() / nominal.max_deviation_m), "nominal_dev": nominal.max_deviation_m,
                "torque_err": float(np.abs(tau - ref).max() / np.abs(ref).max()),
                "nominal_torque_diff": float(np.abs(nominal.torques_Nm - ref0).max() / np.abs(ref0).max()),
                "applied_err": float(np.abs(rt.torques_Nm - reft).max() / np.abs(reft).max())}
    c["rigid"] = cache.get("check|rigid", rigid)

    def energy():
        out = {}
        for label, ov in (("no gravity", []), ("gravity -Y", ["model.gravity_m_s2=[0.0,-9.81]"])):
            dyn = ArmDynamics(te.softened_arm(ov))
            x0 = te.initial_state(dyn)
            E = te.energies(dyn, te.integrate(te.kernel_rhs(dyn, [0.0, 0.0]), x0, 1.0))
            out[label] = [float(E[0]), float(np.max(np.abs(E - E[0])) / abs(E[0]))]
        dyn = ArmDynamics(te.softened_arm())
        x0 = te.initial_state(dyn)
        st = te.integrate(te.kernel_rhs(dyn, [3.0, -1.5]), x0, 1.0)
        E = te.energies(dyn, st)
        work = (st[:, :2] - x0[:2]) @ np.array([3.0, -1.5])
        out["work"] = [float(np.abs(work).max()), float(np.max(np.abs(E - E[0] - work)) / abs(E[0]))]
        return out
    c["energy"] = cache.get("check|energy", energy)

    def spin():
        out = {"omega1": float(ArmDynamics(ts.beam_arm(True, n_elements=8)).links[0].modes.omega_rad_s[0])}
        for Om in (4.0, 6.0, 10.0):
            t, v = ts.tip_deflection(Om, True)
            row = {"peak": float(np.abs(v).max()), "late": float(np.abs(v[t > ts.TS + 2]).max()),
                   "qs": float(ts.quasi_static_tip_deflection(Om))}
            try:
                t, v = ts.tip_deflection(Om, False)
                row["free_peak"] = float(np.abs(v).max())
                row["free_at_Ts"] = float(np.abs(v[t <= ts.TS]).max())
            except SimulationError:
                row["free_peak"] = float("inf")
                row["free_at_Ts"] = float("nan")
            out[str(Om)] = row
        return out
    c["spin"] = cache.get("check|spin", spin)

    def convergence():
        def dev(ov):
            r = fa.simulate(fa.load_case(CASE, RK4 + ov), np.asarray(MCC_MM) * 1e-3)
            return [r.max_deviation_m, r.max_abs_stress_Pa, r.time_of_max_deviation_s]
        out = {"elements": {n: dev([f"links.*.n_elements={n}"]) for n in (2, 4, 8, 16)},
               "full": {n: dev([f"links.*.n_elements={n}", f"links.*.bending_modes={2 * n}",
                                f"links.*.axial_modes={n}"]) for n in (2, 4, 8)},
               "modes8": {b: dev(["links.*.n_elements=8", f"links.*.bending_modes={b}", "links.*.axial_modes=1"])
                          for b in (1, 2, 4, 6, 8, 10, 12, 14, 16)}}
        # integrator: the case's fixed-step rk4 against LSODA at tight tolerance (numpy kernel)
        out["lsoda"] = dev(['simulation.integrator="LSODA"', "simulation.rtol=1e-10", "simulation.atol=1e-13"])
        out["rk4_fine"] = dev(["simulation.max_step_s=2.5e-5"])
        return out
    c["conv"] = cache.get("check|convergence", convergence)
    c["fd"] = fd_smoothness(cache)
    return c


def fd_smoothness(cache):
    """Forward and central FD of the max deviation w.r.t. D21 at several relative steps; rk4 step sensitivity."""
    def compute():
        case = fa.load_case(CASE, RK4)
        out = {}
        for name, d_mm in DESIGNS.items():
            d0 = np.asarray(d_mm) * 1e-3
            base = fa.simulate(case, d0).max_deviation_m
            rows = {}
            for rel in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
                up, down = d0.copy(), d0.copy()
                up[2] *= 1 + rel
                down[2] *= 1 - rel
                fu, fd_ = fa.simulate(case, up).max_deviation_m, fa.simulate(case, down).max_deviation_m
                rows[str(rel)] = [(fu - base) / (rel * d0[2]), (fu - fd_) / (2 * rel * d0[2])]
            out[name] = rows
        steps = {}
        for sub in (19, 20, 25, 40):
            r = fa.simulate(fa.load_case(CASE, RK4 + [f"simulation.max_step_s={2.5e-3 / sub}"]), np.asarray(MCC_MM) * 1e-3)
            steps[str(sub)] = [r.max_deviation_m, r.max_abs_stress_Pa]
        out["steps"] = steps
        return out
    return cache.get("check|fd_smoothness", compute)


def fd_section(checks):
    fd = checks["fd"]
    L = ["## 4. Smoothness of the responses for finite differences", "",
         "Derivative of the maximum deviation with respect to D21 (m/m), by forward and central differences",
         "with relative step h, horizontal-plane reading (fixed-step rk4, 1e-4 s):", "",
         "| design | h | forward | central |", "| --- | --- | --- | --- |"]
    for name in DESIGNS:
        for rel, (fwd, cen) in fd[name].items():
            L.append(f"| {name} | {float(rel):.0e} | {fwd:.7e} | {cen:.7e} |")
    for name in DESIGNS:
        r = fd[name]
        L.append("")
        L.append(f"* {name}: from h = 1e-4 to 1e-6 the central difference changes by "
                 f"{abs(r['1e-06'][1] / r['0.0001'][1] - 1):.1e} (relative; the issue asks < 1e-3), the "
                 f"forward one by {abs(r['1e-06'][0] / r['0.0001'][0] - 1):.1e}: that is truncation error "
                 "(first order in h), not noise, as the forward values converging on the central ones show.")
    st = fd["steps"]
    ref = st["40"]
    L += ["", "The rk4 step count per output interval is fixed by the case (25 for 201 points and 1e-4 s), so",
          "the responses are smooth in the design to round-off.  Where a design's highest mode would make that",
          "step unstable the count is raised for that design only; changing it alters the response by:", "",
          "| steps per interval | max deviation (mm) | rel. to 40 steps | max abs stress rel. to 40 steps |",
          "| --- | --- | --- | --- |"]
    for sub, (dev, sig) in st.items():
        L.append(f"| {sub} | {dev * 1e3:.9f} | {abs(dev / ref[0] - 1):.1e} | {abs(sig / ref[1] - 1):.1e} |")
    L += ["", "Defaults of the OpenMDAO simulation component, from this study: forward differences (one",
          "simulation per design variable), relative step 1e-6 ('rel_element'): truncation error ~1e-3",
          "relative, far above the noise.  `fd_form='central'` makes that error second order, at twice the cost.", ""]
    return L


def fmt_mm(x):
    return f"{x * 1e3:.3f}"


def deviation_figure(cache):
    """docs/figures/deviation_initial.png: delta(t) at the initial design in three readings."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    FIG_DIR.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    curves = (("gravity -Y: the default case, cases/two_link_deploy.toml", (G_Y,), "-"),
              ("horizontal plane: cases/two_link_deploy_horizontal.toml", (), "--"),
              ("horizontal plane, full FE basis (4 bending + 2 axial modes)", FULL, ":"))
    for label, ov, ls in curves:
        h = cache.get("hist|" + run_key(INITIAL_MM, ov), lambda ov=ov: run_case(ov, INITIAL_MM, True))
        d = np.asarray(h["deviation_m"]) * 1e3
        ax.plot(h["t_s"], d, ls=ls, lw=1.5, label=f"{label} (peak {d.max():.3f} mm)")
    ax.axhline(1.0, color="k", lw=0.8, ls="-.", label="constraint 1 mm")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("end-effector deviation (mm)")
    ax.set_title("Initial design (all D = 50 mm), 201 output points")
    ax.grid(alpha=0.3)
    fig.legend(fontsize=8, loc="lower center", ncol=1, frameon=False)
    fig.tight_layout(rect=(0, 0.2, 1, 1))
    fig.savefig(FIG_DIR / "deviation_initial.png", dpi=120)
    plt.close(fig)


def write_doc(rows, checks, cache):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    deviation_figure(cache)

    c = checks
    L = ["# Verification of the dynamics core", "",
         f"Generated by `{COMMAND}` (do not edit by hand; the text around the numbers is in the script).",
         "Every check compares with an independent number: a closed form, a frequency equation, a conservation",
         "law, a quasi-static estimate, or another discretisation.  The tests in `tests/` assert the same",
         "checks (default suite: `python -m pytest`; the expensive ones: `python -m pytest -m slow`).", "",
         "## 1. Checks", "",
         "| check | reference | measured | test |", "| --- | --- | --- | --- |"]
    fe = c["fe"]
    L.append(f"| cantilever tip deflection, 2 elements | P L^3/(3EI) | rel. error {fe['v']:.1e} | test_fem |")
    L.append(f"| cantilever tip slope | P L^2/(2EI) | rel. error {fe['psi']:.1e} | test_fem |")
    L.append(f"| axial tip displacement | P L/(EA) | rel. error {fe['u']:.1e} | test_fem |")
    for mu in (0.0, 0.5, 1.0, 5.0):
        beta, eb, z, ea = c["modes"][f"8|{mu}"]
        eb2, ea2 = c["modes"][f"2|{mu}"][1], c["modes"][f"2|{mu}"][3]
        L.append(f"| 1st bending / axial frequency, tip mass ratio mu = {mu:g}, 8 el. (2 el.) | "
                 f"beta L = {beta:.5f}; z = {z:.5f} (z tan z = 1/mu) | {eb:+.2e} ({eb2:+.2e}); {ea:+.2e} ({ea2:+.2e}) | test_modes |")
    r = c["rigid"]
    L.append(f"| rigid limit E x 1e6: max deviation / nominal ({fmt_mm(r['nominal_dev'])} mm) | -> 0 (~1e-6) | "
             f"{r['dev_ratio']:.2e} | test_rigid_limit |")
    L.append(f"| rigid limit E x 1e6: joint torques vs closed-form rigid 2-link inverse dynamics | 1e-6 | "
             f"{r['torque_err']:.1e} (nominal E: {r['nominal_torque_diff']:.1e}) | test_rigid_limit |")
    L.append(f"| applied rigid torques (torque driving, gravity -Y, MCC) vs closed form | round-off | "
             f"{r['applied_err']:.1e} | test_rigid_limit |")
    en = c["energy"]
    for k in ("no gravity", "gravity -Y"):
        L.append(f"| torque-free energy drift over 1 s, {k} (E0 = {en[k][0]:.1f} J) | < 1e-6 | {en[k][1]:.1e} | test_energy |")
    L.append(f"| constant-torque work balance E(t) - E(0) = tau . (theta - theta0) (work up to {en['work'][0]:.1f} J) | "
             f"< 1e-6 of E0 | {en['work'][1]:.1e} | test_energy |")
    sp = c["spin"]
    L.append(f"| KRB beam first bending frequency | 3.797 rad/s | {sp['omega1']:.4f} rad/s | test_spinup |")
    cv = c["conv"]
    L.append(f"| rk4 (case step 1e-4 s) vs LSODA rtol 1e-10, MCC max deviation | - | "
             f"{fmt_mm(c['conv']['elements']['2'][0] if '2' in cv['elements'] else cv['elements'][2][0])} vs "
             f"{fmt_mm(cv['lsoda'][0])} mm; rk4 step 2.5e-5: {fmt_mm(cv['rk4_fine'][0])} mm | - |")
    L += ["", "Energy checks use the paper's arm at the MCC design with E / 100 (so that DOP853 is cheap), joint rates",
          "(2, -3) rad/s and modal coordinates giving centimetres of tip deflection.  The rigid-limit run adds",
          "stiffness-proportional damping that critically damps the lowest mode (see tests/test_rigid_limit.py).", "",
          "### Geometric stiffening: Kane, Ryan and Banerjee's spin-up", "",
          "L = 10 m, EA = 2.8e7 N, EI = 1.4e4 N m^2, rho A = 1.2 kg/m, Ts = 15 s, 5 elements, 2 bending + 1 axial",
          "mode, simulated to 30 s.  Peak transverse tip deflection in the link frame:", "",
          "| Omega (rad/s) | with stiffening | quasi-static estimate | residual after Ts + 2 s | without stiffening |",
          "| --- | --- | --- | --- | --- |"]
    for Om in ("4.0", "6.0", "10.0"):
        row = sp[Om]
        free = "overflow (diverged)" if not np.isfinite(row["free_peak"]) else f"{row['free_peak']:.3g} m (diverges)"
        L.append(f"| {float(Om):g} | {row['peak']:.4f} m | {row['qs']:.4f} m | {row['late'] * 1e3:.2f} mm | {free} |")
    L += ["", "The quasi-static estimate is independent of the model: the angular acceleration loads the beam with",
          "the triangular load rho A alpha x (tip deflection 11 q0 L^4 / (120 EI)), and the rotation raises the first",
          "frequency from omega1^2 to omega1^2 + (S - 1) omega^2 in the rotating frame, S = 1.193 (Southwell).",
          "With stiffening the deflection is bounded, lags the hub (negative), and returns to a residual",
          "oscillation of millimetres once the rate is constant; without it every Omega above omega1 = 3.80 rad/s",
          "diverges.  Note: these peak deflections are decimetres, not centimetres; that is what the quasi-static",
          "estimate gives (0.40 m at Omega = 4 rad/s), and our numbers agree with it to 1 %.", "",
          "### Convergence (MCC design, horizontal-plane reading)", "",
          "| model | max deviation (mm) | max abs stress (MPa) | time of max deviation (s) |", "| --- | --- | --- | --- |"]
    for n, v in cv["elements"].items():
        L.append(f"| {n} elements, 2 bending + 1 axial modes | {fmt_mm(v[0])} | {v[1] / 1e6:.3f} | {v[2]:.3f} |")
    for n, v in cv["full"].items():
        L.append(f"| {n} elements, full order ({2 * int(n)} bending + {n} axial) | {fmt_mm(v[0])} | {v[1] / 1e6:.3f} | {v[2]:.3f} |")
    for b, v in cv["modes8"].items():
        L.append(f"| 8 elements, {b} bending + 1 axial | {fmt_mm(v[0])} | {v[1] / 1e6:.3f} | {v[2]:.3f} |")
    L += ["", "The full-order model is mesh-independent (to 1e-5) from 2 elements on, and the paper's 3-mode model",
          "converges in elements, but to a value about 8 % below the full-order one; adding clamped-free modes",
          "closes the gap slowly and the highest modes of any mesh carry the last per cent.  Cause: link 2 loads",
          "the free end of link 1 with a concentrated moment and force.  The tip-moment flexibility of a",
          "clamped-free beam, sum phi_i'(L)^2 / omega_i^2 = L / (EI), converges like 1/n (the first mode holds",
          "61 %, two modes 80 %; test_convergence.py::test_modal_tip_flexibilities), whereas the tip-force",
          "deflection is 97 % in the first mode.  The paper's 3-mode basis is therefore a modelling choice that",
          "under-predicts the deviation by about 8 % at the MCC design (1 % at the initial design); static",
          "correction modes (or the full FE basis, affordable here) remove that error.", "",
          "## 2. End-effector deviation at the initial design", "",
          "![delta(t) at the initial design](figures/deviation_initial.png)", "",
          f"Command: `{COMMAND}` (the figure is drawn from the same runs as the table below).", "",
          "## 3. Interpretation study", "",
          "Maximum deviation and maximum |stress| (with its point, `L<link>E<element>N<node>-<fibre>`) over the",
          "201 output points; every other setting is that of cases/two_link_deploy_horizontal.toml (all switches off).  `dev(0)` is the deviation at t = 0",
          "(nonzero when the arm starts in static equilibrium under gravity and the deviation is taken from positions).", ""]
    names = list(DESIGNS)
    L.append("| reading | " + " | ".join(f"{n}: max dev (mm) | {n}: max abs stress (MPa), point" for n in names)
             + " | MCC dev(0) (mm) |")
    L.append("| --- " * (1 + 2 * len(names) + 1) + "|")
    for label, ov, res in rows:
        cells = []
        for n in names:
            v = res[n]
            cells += [fmt_mm(v["max_deviation_m"]), f"{v['max_abs_stress_Pa'] / 1e6:.2f}, {v['critical_stress_point']}"]
        L.append(f"| {label} | " + " | ".join(cells) + f" | {fmt_mm(res[names[1]]['deviation_at_0_m'])} |")
    mcc = {label: res[names[1]]["max_deviation_m"] for label, ov, res in rows}
    closest = sorted(mcc.items(), key=lambda kv: abs(kv[1] - 1e-3))[:4]
    L += ["", "Override strings: " + "; ".join(f"`{o}`" for o in
                                               (A05, G_Y, G_X, ATT, *FULL, TORQUE, DISP, UNDEF)) + ".", "",
          "### Which reading reproduces the paper", "",
          "The paper's MCC design meets delta <= 1 mm exactly (the deviation constraint is active) with stresses",
          "far below 75 MPa.  Stresses are far below the allowable under every reading (at most "
          f"{max(res[n]['max_abs_stress_Pa'] for _, _, res in rows for n in names) / 1e6:.1f} MPa), so the stress",
          "constraints are inactive in all of them, as the paper says.  For the deviation, the readings closest to",
          "1.000 mm at the MCC design are: " + "; ".join(f"{k}: {fmt_mm(v)} mm" for k, v in closest) + ".", "",
          "* The default reading (0.6 m, horizontal plane, beam-only modes, the paper's 3 modes, prescribed",
          f"  joints, positions) gives {fmt_mm(mcc[SWITCHES[0][0]])} mm: the constraint would be inactive, and the",
          "  initial design itself (all 50 mm, 22.47 N) would already be feasible, so MCC would not be a",
          "  constrained optimum.  Amplitude 0.5 m lowers it further; the modal options move it by a few per cent",
          "  (attached-mass modes +2 %, full FE basis +9 %); open-loop torque driving makes it tiny.",
          "* Gravity in the plane of motion is the only single switch that raises the deviation to the order of",
          f"  1 mm: along -Y (the natural 'vertical plane, Y up' reading of Fig. 1) it gives {fmt_mm(mcc['gravity -Y, static start'])} mm",
          f"  from static equilibrium and {fmt_mm(mcc['gravity -Y, undeformed start'])} mm from an undeformed start;",
          f"  along -X {fmt_mm(mcc['gravity -X, static start'])} mm.  Taking displacements since t = 0 (the paper's",
          "  wording) removes the initial static sag from the deviation under gravity and gives "
          f"{fmt_mm(mcc['gravity -Y + displacement reading'])} mm (-Y).",
          "* No natural reading or combination studied gives 1.000 mm at the MCC design to better than ~10 %;",
          "  gravity along -Y is the only one that makes the deviation constraint the binding one at a design",
          "  of the paper's size (it makes both the initial design and MCC infeasible, "
          f"{fmt_mm(rows[2][2][names[0]]['max_deviation_m'])} and {fmt_mm(mcc['gravity -Y, static start'])} mm,",
          "  so an optimiser under this reading ends heavier than MCC).  Without gravity the MCC design has",
          "  about 40 % margin.  We did not fit a gravity angle.",
          "* One four-switch combination lands on 1 mm (gravity -Y + undeformed start + amplitude 0.5 m +",
          "  attached-mass modes: "
          f"{fmt_mm(mcc['gravity -Y + undeformed start + amplitude 0.5 m + attached-mass modes'])} mm), but with ~30 distinct values",
          "  spread over 0.5-1.6 mm a hit within 1 % is not unlikely by chance, and optimised under that reading",
          "  the Table 1 KS rows come out 8-17 % light (docs/reproduction.md, readings): a coincidence, not the paper's model.",
          "* Our reading of the evidence: the paper's arm works in a vertical plane (gravity -Y) or its numbers",
          "  come from a model we cannot reconstruct exactly (its Fig. 4 is not available to us); within our",
          "  model the MCC design is consistent with delta <= 1 mm being active only with gravity on.  The",
          "  default case file, cases/two_link_deploy.toml, is therefore the gravity -Y reading (static start,",
          "  0.6 m, beam-only modes, prescribed joints, positions): it reproduces Table 1 best, by the whole",
          "  table (docs/reproduction.md).  cases/two_link_deploy_horizontal.toml keeps the horizontal plane.", "",
          *fd_section(checks)]
    DOC.write_text("\n".join(L) + "\n")
    print(f"wrote {DOC.relative_to(ROOT)} and {(FIG_DIR / 'deviation_initial.png').relative_to(ROOT)}")


if __name__ == "__main__":
    main()
