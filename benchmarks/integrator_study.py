"""The integrator study: error against time per simulation of the paper's case, one curve per scheme.

    python benchmarks/integrator_study.py            # the whole study (~3-5 min on a shared 2-core machine)
    python benchmarks/integrator_study.py --quick    # fewer repeats and steps
    python benchmarks/integrator_study.py --report-only   # redraw the figure and the section from the JSON

The paper's case (``cases/two_link_deploy.toml``: planar, prescribed joint motion, N_t = 201) simulated by

* ``rk4`` at its stable steps (the default 0.1 ms down to the largest the stability check accepts);
* ``trapezoidal`` at several steps and 1, 2 or 3 simplified Newton iterations per step;
* the diagonally implicit Runge-Kutta methods of ``om_flexarm.model.kernel_implicit.TABLEAUX`` (``esdirk4``,
  ``sdirk4``, ``sdirk3``) at several steps and 1 or 2 iterations per stage, run under the registered name
  ``esdirk4`` with its (tableau, iterations) entry of ``integration.DIRK_METHODS`` replaced for the run;

each against a converged reference (rk4 at 25 us; its own error is rk4 at 25 us against 12.5 us).  Errors:
of the maximum deviation and of the maximum |stress| (signed, relative), and the largest error over the whole
histories (relative to the maximum).  Time: one ``om_flexarm.simulate`` call (the per-design modal analysis,
the integration, the torques and the recovery), median of several calls, wall and process CPU.

Also: why the trapezoidal rule's error of the maximum deviation is not monotone in the step (the phase drift of
the second coupled mode, from the coupled eigenfrequencies along the task), torque-driven joints, the
horizontal reading, and the other planar shipped case at the chosen default.

Writes ``benchmarks/integrator_study.json``, ``docs/figures/integrator_study.png`` and
``benchmarks/integrator_section.md``, and puts that section into ``docs/performance.md`` between the
integrator-study markers (``benchmarks/report.py`` keeps it on a re-render).  Benchmarks are not tests: nothing
here asserts a time.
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

import om_flexarm as fa                                          # noqa: E402
from om_flexarm.model import integration                        # noqa: E402
from om_flexarm.model.dynamics import ArmDynamics               # noqa: E402

PAPER_CASE = ROOT / "cases" / "two_link_deploy.toml"
HORIZONTAL_CASE = ROOT / "cases" / "two_link_deploy_horizontal.toml"
PICK_CASE = ROOT / "cases" / "two_link_pick_and_place.toml"
OUT_JSON = HERE / "integrator_study.json"
SECTION = HERE / "integrator_section.md"
FIGURE = ROOT / "docs" / "figures" / "integrator_study.png"
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- integrator-study:begin -->", "<!-- integrator-study:end -->"
REFERENCE_SUB = 100          # rk4 steps per output interval of the reference (25 us for N_t = 201)
CHOSEN = ("esdirk4", "esdirk4", 1)   # (integrator, tableau, iterations) proposed as the default
CHOSEN_STEP = 2.5e-3


# ----------------------------------------------------------------------------------------------- running
def with_sim(case, **kw):
    return dataclasses.replace(case, simulation=dataclasses.replace(case.simulation, **kw))


class Scheme:
    """One configuration: integrator name, tableau (DIRK only), iterations, steps per output interval."""

    def __init__(self, family, integrator, iterations=None, tableau=None):
        self.family, self.integrator, self.iterations, self.tableau = family, integrator, iterations, tableau

    @property
    def label(self):
        if self.family == "rk4":
            return "rk4"
        return f"{self.family}, {self.iterations} it."

    def __enter__(self):
        self._saved = (integration.TRAPEZOIDAL_ITERATIONS, dict(integration.DIRK_METHODS))
        if self.family == "trapezoidal":
            integration.TRAPEZOIDAL_ITERATIONS = self.iterations
        elif self.integrator == "esdirk4":
            integration.DIRK_METHODS["esdirk4"] = (self.tableau, self.iterations, self.iterations)
        return self

    def __exit__(self, *exc):
        integration.TRAPEZOIDAL_ITERATIONS, methods = self._saved
        integration.DIRK_METHODS.clear()
        integration.DIRK_METHODS.update(methods)


def errors(r, ref) -> dict:
    dev, sig, tau = ref.deviation_m, ref.stress_Pa, ref.torques_Nm
    return dict(
        max_deviation_rel=r.max_deviation_m / ref.max_deviation_m - 1.0,
        max_stress_rel=r.max_abs_stress_Pa / ref.max_abs_stress_Pa - 1.0,
        deviation_history_rel=float(np.max(np.abs(r.deviation_m - dev)) / np.max(dev)),
        stress_history_rel=float(np.max(np.abs(r.stress_Pa - sig)) / np.max(np.abs(sig))),
        torque_history_rel=float(np.max(np.abs(r.torques_Nm - tau)) / np.max(np.abs(tau))))


def timed(fn, repeats):
    fn()
    fn()
    walls, cpus = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return dict(median_s=statistics.median(walls), min_s=min(walls), cpu_median_s=statistics.median(cpus),
                repeats=repeats)


def run(case, scheme, sub, ref, repeats) -> dict:
    interval = case.duration_s / (case.simulation.n_time_points - 1)
    c = with_sim(case, integrator=scheme.integrator, max_step_s=interval / sub)
    with scheme:
        r = fa.simulate(c)
        t = timed(lambda: fa.simulate(c), repeats) if repeats else {}
    row = dict(scheme=scheme.label, family=scheme.family, integrator=scheme.integrator, tableau=scheme.tableau,
               iterations=scheme.iterations, sub=sub, step_s=interval / sub,
               rhs_evaluations=r.rhs_evaluations, max_deviation_m=r.max_deviation_m,
               max_abs_stress_Pa=r.max_abs_stress_Pa, **errors(r, ref), **t)
    if scheme.family == "rk4":     # the stability check may raise the count: report the step taken
        row["step_s"] = interval / (r.rhs_evaluations / 4 / (case.simulation.n_time_points - 1))
    return row


def schemes(quick):
    out = [(Scheme("rk4", "rk4"), (25, 20, 16, 12) if not quick else (25, 12))]
    trap_subs = (1, 2, 4, 5, 8, 10) if not quick else (1, 2, 5)
    for it in (1, 2, 3):
        out.append((Scheme("trapezoidal", "trapezoidal", it), trap_subs if it == 2 or not quick else (1, 2)))
    for name, subs in (("esdirk4", (1, 2, 3, 4)), ("sdirk4", (1, 2, 3)), ("sdirk3", (1, 2, 4))):
        for it in (1, 2):
            out.append((Scheme(name, "esdirk4", it, tableau=name), subs if not quick else subs[:2]))
    return out


# ----------------------------------------------------------------------------------------------- analysis
def coupled_frequencies(case, n=26):
    """Circular frequencies (rad/s) of the coupled linearised elastic motion at n poses along the task."""
    from scipy.linalg import eigh
    dyn = ArmDynamics(case.arm())
    tr = case.make_trajectory()
    nr, zero = dyn.n_links, np.zeros(dyn.n_modes)
    t = np.linspace(0.0, tr.duration_s, n)
    omegas = []
    for ti in t:
        theta, _, _ = tr.joint_motion(ti)
        M, _ = dyn.mass_and_forces(np.asarray(theta, dtype=float), zero, np.zeros(nr), zero)
        omegas.append(np.sqrt(np.maximum(eigh(dyn.K, M[nr:, nr:], eigvals_only=True), 0.0)))
    return t, np.array(omegas)


def trapezoidal_phase_drift(t_nodes, omega, h, t_end):
    """Phase lag (rad) accumulated by the trapezoidal rule on an oscillator of frequency omega(t) up to t_end: its
    discrete frequency is 2 atan(omega h / 2) / h."""
    t = np.linspace(0.0, t_end, 2001)
    w = np.interp(t, t_nodes, omega)
    lag = w - 2.0 * np.arctan(w * h / 2.0) / h
    return float(np.sum(0.5 * (lag[1:] + lag[:-1]) * np.diff(t)))


def ripple_amplitude(t, deviation, around, half_width=0.03):
    """Amplitude of the fast ripple of the deviation near time ``around``: the history minus its smoothed self
    (Savitzky-Golay, 21 samples = 50 ms, cubic)."""
    from scipy.signal import savgol_filter
    smooth = savgol_filter(deviation, 21, 3)
    near = np.abs(t - around) <= half_width
    return float(np.max(np.abs(deviation - smooth)[near]))


def non_monotone(case, ref, quick) -> dict:
    """Why the trapezoidal rule's max-deviation error is not monotone in the step."""
    t_nodes, omegas = coupled_frequencies(case)
    t_peak = ref.time_of_max_deviation_s
    interval = case.duration_s / (case.simulation.n_time_points - 1)
    from scipy.signal import savgol_filter
    peak = int(np.argmax(ref.deviation_m))
    rows = []
    for sub in ((1, 2, 3, 4, 5, 6, 8, 10) if not quick else (1, 2, 4)):
        h = interval / sub
        with Scheme("trapezoidal", "trapezoidal", 2):
            r = fa.simulate(with_sim(case, integrator="trapezoidal", max_step_s=h))
        e = errors(r, ref)
        # the error history split like the deviation: its smooth part and its ripple, at the reference's peak
        diff = (r.deviation_m - ref.deviation_m) / ref.max_deviation_m
        smooth = savgol_filter(diff, 21, 3)
        rows.append(dict(sub=sub, step_s=h, max_deviation_rel=e["max_deviation_rel"],
                         deviation_history_rel=e["deviation_history_rel"],
                         smooth_error_at_peak=float(smooth[peak]), ripple_error_at_peak=float(diff[peak] - smooth[peak]),
                         peak_moved=bool(int(np.argmax(r.deviation_m)) != peak),
                         phase_drift_rad=[trapezoidal_phase_drift(t_nodes, omegas[:, k], h, t_peak) for k in range(3)]))
    ripple = ripple_amplitude(ref.t_s, ref.deviation_m, t_peak)
    static = ArmDynamics(case.arm())
    tr = case.make_trajectory()
    eta0 = static.static_deflection(tr.joint_motion(0.0)[0])
    prescribed, _ = integration.reference_rates(static)
    rates0 = prescribed(*tr.joint_motion(0.0), np.concatenate([eta0, np.zeros_like(eta0)]))
    return dict(rows=rows, t_peak_s=t_peak, ripple_near_peak_m=ripple, ripple_rel=ripple / ref.max_deviation_m,
                frequencies_hz_at=dict(t_s=t_nodes.tolist(), f_hz=(omegas / (2 * np.pi)).tolist()),
                initial_modal_acceleration_max=float(np.max(np.abs(rates0[len(eta0):]))),
                initial_static_residual_iterations_8_vs_30=float(np.max(np.abs(
                    static.static_deflection(tr.joint_motion(0.0)[0], 8)
                    - static.static_deflection(tr.joint_motion(0.0)[0], 30)))))


def side_cases(repeats) -> dict:
    """The chosen default elsewhere: torque-driven joints, the horizontal reading, the pick-and-place case."""
    out = {}
    paper = fa.load_case(PAPER_CASE)
    setups = {
        "torque-driven joints (paper case)": with_sim(paper, driving="torque"),
        "horizontal reading": fa.load_case(HORIZONTAL_CASE),
    }
    pick = fa.load_case(PICK_CASE)
    for k in range(len(pick.task_list)):
        sub_case = pick.for_task(k)
        setups[f"pick-and-place, task {sub_case.task_list[0].name}"] = sub_case
    for name, case in setups.items():
        ref = fa.simulate(with_sim(case, integrator="rk4", max_step_s=case.duration_s
                                   / (case.simulation.n_time_points - 1) / REFERENCE_SUB))
        rows = []
        configs = [(Scheme("rk4", "rk4"), 25), (Scheme("trapezoidal", "trapezoidal", 2), 2),
                   (Scheme("esdirk4", "esdirk4", 1, "esdirk4"), 1), (Scheme("esdirk4", "esdirk4", 2, "esdirk4"), 1),
                   (Scheme("esdirk4", "esdirk4", 1, "esdirk4"), 2), (Scheme("esdirk4", "esdirk4", 2, "esdirk4"), 2)]
        for scheme, sub in configs:
            interval = case.duration_s / (case.simulation.n_time_points - 1)
            if interval / sub > 2.5e-3 * (1 + 1e-9):
                sub = int(np.ceil(interval / 2.5e-3 - 1e-9)) * sub
            rows.append(run(case, scheme, sub, ref, repeats))
        out[name] = dict(rows=rows, reference_max_deviation_m=ref.max_deviation_m,
                         reference_max_abs_stress_Pa=ref.max_abs_stress_Pa)
    return out


# ----------------------------------------------------------------------------------------------- output
FAMILY_STYLE = {"rk4": ("k", "o"), "trapezoidal": ("tab:blue", "s"), "esdirk4": ("tab:red", "D"),
                "sdirk4": ("tab:orange", "^"), "sdirk3": ("tab:green", "v")}


def figure(res):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig, axs = plt.subplots(1, 3, figsize=(15, 4.8))
    rows = res["rows"]
    curves = {}
    for r in rows:
        curves.setdefault(r["scheme"], []).append(r)
    for label, rs in curves.items():
        rs = sorted(rs, key=lambda r: r["cpu_median_s"])
        colour, marker = FAMILY_STYLE[rs[0]["family"]]
        style = "-" if rs[0]["iterations"] in (None, 1) else ("--" if rs[0]["iterations"] == 2 else ":")
        x = [r["cpu_median_s"] * 1e3 for r in rs]
        for ax, key in zip(axs[:2], ("max_deviation_rel", "max_stress_rel")):
            ax.loglog(x, [max(abs(r[key]), 1e-9) for r in rs], style, color=colour, marker=marker, label=label,
                      ms=5)
    import matplotlib.ticker
    for ax, what in zip(axs[:2], ("max deviation", "max |stress|")):
        ax.xaxis.set_major_locator(matplotlib.ticker.FixedLocator([3, 5, 10, 20, 40]))
        ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.axvline(5.0, color="0.6", lw=0.8)
        ax.axhline(1e-3, color="0.6", lw=0.8)
        ax.set_xlabel("time per simulation, median process CPU [ms]")
        ax.set_ylabel(f"|relative error of the {what}|")
        ax.grid(True, which="both", alpha=0.3)
        ax.set_title(f"{what} (targets: 5 ms, 1e-3)")
    axs[0].legend(fontsize=7, ncol=2)
    nm = res["non_monotone"]
    h = [r["step_s"] * 1e3 for r in nm["rows"]]
    axs[2].semilogy(h, [abs(r["max_deviation_rel"]) for r in nm["rows"]], "s-", color="tab:blue",
                    label="trapezoidal (2 it.): |error of the max deviation|")
    axs[2].semilogy(h, [r["deviation_history_rel"] for r in nm["rows"]], "s:", color="tab:blue",
                    label="trapezoidal: largest error over the history")
    es = sorted([r for r in rows if r["scheme"] == "esdirk4, 1 it."], key=lambda r: r["step_s"])
    axs[2].semilogy([r["step_s"] * 1e3 for r in es], [max(abs(r["max_deviation_rel"]), 1e-9) for r in es], "D-",
                    color="tab:red", label="esdirk4 (1 it.): |error of the max deviation|")
    axs[2].axhline(nm["ripple_rel"], color="0.5", lw=0.8, ls="--", label="ripple of the deviation near its peak")
    ax2 = axs[2].twinx()
    ax2.plot(h, [r["phase_drift_rad"][1] for r in nm["rows"]], "x--", color="tab:purple",
             label="phase lag of coupled mode 2 at the peak [rad]")
    ax2.set_ylabel("trapezoidal phase lag of coupled mode 2 at the peak [rad]", color="tab:purple")
    axs[2].set_xlabel("step [ms]")
    axs[2].set_ylabel("relative error")
    axs[2].set_title("error against step")
    lines = axs[2].get_legend_handles_labels()
    lines2 = ax2.get_legend_handles_labels()
    axs[2].legend(lines[0] + lines2[0], lines[1] + lines2[1], fontsize=7, loc="lower right")
    fig.suptitle("Integrators on the paper's case (N_t = 201, prescribed joints), against rk4 at 25 us")
    fig.tight_layout()
    fig.savefig(FIGURE, dpi=110)
    plt.close(fig)


def fmt_ms(s):
    return f"{s * 1e3:.2f}"


def section(res) -> str:
    m = res["machine"]
    ref = res["reference"]
    L = [BEGIN, "## Integrators (`python benchmarks/integrator_study.py`)", ""]
    w = L.append
    w(f"Run {m['date']}, load average at the start {m['load']}, {m['repeats']} timed calls of each configuration "
      "(medians; the machine is shared: the wall time includes waiting for a core, the process CPU time is the "
      "steadier measure and the figure's axis). The paper's case "
      "(`cases/two_link_deploy.toml`: prescribed joints, N_t = 201, 2 x 3 modes; coupled frequencies "
      f"{res['frequency_range_hz']}) against rk4 at 25 us (whose own error, against 12.5 us, is "
      f"{ref['self_error']['max_deviation_rel']:+.1e} in the max deviation and "
      f"{ref['self_error']['max_stress_rel']:+.1e} in the max |stress|). Errors are relative: of the maximum "
      "deviation and of the maximum |stress| (signed), and the largest error over the histories divided by the "
      "maximum. One simulation is one `om_flexarm.simulate` call: modal analysis, integration, torques, recovery.")
    w("")
    w("![integrators](figures/integrator_study.png)")
    w("")
    w("| scheme | step [ms] | RHS | wall [ms] | CPU [ms] | max deviation | max stress | deviation history "
      "| stress history | torque history |")
    w("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for r in sorted(res["rows"], key=lambda r: (list(FAMILY_STYLE).index(r["family"]), r["iterations"] or 0,
                                                  -r["step_s"])):
        chosen = (r["integrator"], r["tableau"] or r["integrator"], r["iterations"]) == CHOSEN and \
            abs(r["step_s"] - CHOSEN_STEP) < 1e-12
        name = f"**{r['scheme']}** (default)" if chosen else r["scheme"]
        w(f"| {name} | {r['step_s'] * 1e3:.4g} | {r['rhs_evaluations']} | {fmt_ms(r['median_s'])} | "
          f"{fmt_ms(r['cpu_median_s'])} | {r['max_deviation_rel']:+.1e} | {r['max_stress_rel']:+.1e} | "
          f"{r['deviation_history_rel']:.1e} | {r['stress_history_rel']:.1e} | {r['torque_history_rel']:.1e} |")
    w("")
    nm = res["non_monotone"]
    w("**Why the trapezoidal rule's error of the maximum deviation is not monotone in the step.** Not the "
      "initial state: the static equilibrium is converged (8 against 30 fixed-point iterations: "
      f"{nm['initial_static_residual_iterations_8_vs_30']:.1e}) and consistent (the modal accelerations at t = 0 are "
      f"{nm['initial_modal_acceleration_max']:.1e}; the cycloid starts with zero acceleration, its jerk jumps). Not "
      "the output sampling: every run is sampled on the same grid as the reference. It is the phase of the "
      "vibration riding on the quasi-static deflection: the jerk steps at the start excite the coupled modes, "
      f"whose ripple near the peak of the deviation (t = {nm['t_peak_s']:.4g} s) is {nm['ripple_near_peak_m'] * 1e6:.2f} "
      f"um, {nm['ripple_rel'] * 100:.2f} % of the maximum. The trapezoidal rule keeps every amplitude but lags "
      "each phase (its discrete frequency is 2 atan(omega h / 2) / h). The error of the maximum is the error "
      "history at the peak, the sum of a smooth part (the slow response's error, of one sign, falling with the "
      "step) and a ripple part whose sign and size follow the accumulated phase lags (the history minus its "
      "smoothed self, as above):")
    w("")
    w("| step [ms] | max deviation error | smooth part at the peak | ripple part at the peak | history error | "
      "phase lag by the peak, coupled modes 1, 2, 3 [rad] |")
    w("| --- | --- | --- | --- | --- | --- |")
    for r in nm["rows"]:
        w(f"| {r['step_s'] * 1e3:.4g} | {r['max_deviation_rel']:+.1e} | {r['smooth_error_at_peak']:+.1e} | "
          f"{r['ripple_error_at_peak']:+.1e} | {r['deviation_history_rel']:.1e} | "
          + ", ".join(f"{p:.3g}" for p in r["phase_drift_rad"]) + " |")
    w("")
    w("The error of the maximum is nearly all ripple (the smooth part is below 1.2e-4 at every step up to "
      "1.25 ms): while the second mode lags by radians (steps above ~0.5 ms) the lagged ripple lands anywhere "
      "against the reference's at the peak sample, so the error there is any fraction of the ripple's "
      "amplitude, small at 1.25 ms (5.05 rad behind: the dip), large at 0.83 ms (2.3 rad behind; the maximum "
      "moves to another sample); once the lag is below a radian the error falls steadily (about as h^2). The largest error over "
      "the history, which no phase can hide, falls monotonically throughout. The 4th-order, L-stable esdirk4 lags the slow modes by ~(omega h)^4 / 180 "
      "of their phase and damps the stiff ones (above ~400 Hz at 2.5 ms) within a step: its errors fall by ~11 "
      "from 2.5 to 1.25 ms; below ~1 ms the single Newton iteration's own error (second order, ~1e-6 of the "
      "maximum deviation) shows, which more iterations remove.")
    w("")
    w("**The other settings at the default candidate** (each against rk4 at a hundredth of its output interval):")
    w("")
    w("| setting | scheme | step [ms] | RHS | wall [ms] | max deviation | max stress | deviation history | "
      "stress history | torque history |")
    w("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, sc in res["side"].items():
        for r in sc["rows"]:
            w(f"| {name} | {r['scheme']} | {r['step_s'] * 1e3:.4g} | {r['rhs_evaluations']} | "
              f"{fmt_ms(r.get('median_s', float('nan')))} | {r['max_deviation_rel']:+.1e} | "
              f"{r['max_stress_rel']:+.1e} | {r['deviation_history_rel']:.1e} | {r['stress_history_rel']:.1e} | "
              f"{r['torque_history_rel']:.1e} |")
    w("")
    w(res.get("conclusion", ""))
    w("")
    w(END)
    return "\n".join(L)


def splice(text: str):
    old = DOC.read_text()
    if BEGIN in old and END in old:
        new = old[:old.index(BEGIN)] + text + old[old.index(END) + len(END):]
    else:
        anchor = "## Commands"
        new = old.replace(anchor, text + "\n\n" + anchor) if anchor in old else old.rstrip() + "\n\n" + text + "\n"
    DOC.write_text(new)


CONCLUSION = """**Choice.** `esdirk4` (Kennedy and Carpenter's ESDIRK4(3)6L[2]SA, 4th order, L-stable, stiffly
accurate, stage order 2) with one simplified Newton iteration per implicit stage (two with free joints) at a
2.5 ms step: six right-hand sides a step, the explicit first stage giving the joint torques at the output points
for free. With prescribed joints one iteration is as good as converged at this step (the rows with 2 iterations
differ by ~1e-5); it adds an error of second order in h that shows only at steps below ~1 ms
(tests/test_kernel_implicit.py). The trapezoidal rule at about the same cost (1.25 ms: 1201 right-hand sides,
4.7 ms against 4.0 ms) is 3x less accurate in the maximum deviation and 8x over the history, and its error is
not monotone in the step (above); sdirk4 (no
explicit stage, stage order 1) needs two iterations to match esdirk4's one; sdirk3 is an order of magnitude
less accurate. rk4 stays the reference (~1e-8) at 5-10x the time (its largest stable step to its default).
With free joints one iteration is not
enough (the Newton matrix holds the stiff linear part only, not the joints' nonlinear coupling): two, at 11
right-hand sides a step.

**The default.** esdirk4 at 2.5 ms is the schema's default (`[simulation] integrator`, `max_step_s`), so new
planar cases and `cases/two_link_pick_and_place.toml` take it (that case's optimum: 25.7796 N against rk4's
25.7794 N, in 9.9 s against 35.1 s here). The paper's case files keep rk4 at 0.1 ms: the README's command
(`om-flexarm optimize cases/two_link_deploy.toml --aggregation ks-adaptive`) gives 16.8665 N with either
(esdirk4: D = 57.398, 46.178, 37.417, 26.082 mm in 33 iterations), and so do Table 1's three KS rows (21.644,
17.628, 17.180 N, both readings to the digits shown), but in the vertical reading plain MCC stops at another
kink (21.462 N against 17.238 N) and the critical-point constraints send SLSQP in one step to the 5 mm bounds
(as rk4 does at N_t = 101 and 151), so `om-flexarm table1` would no longer reproduce those two rows. The
horizontal reading's five rows agree to 0.001 N. Switching the paper's files is one line each once the
optimiser no longer depends on such small differences (issue 14's convergence item):
`om-flexarm table1 --set simulation.integrator=\"esdirk4\" --set simulation.max_step_s=2.5e-3` shows the rows."""


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-doc", action="store_true", help="do not touch docs/performance.md")
    ap.add_argument("--report-only", action="store_true", help="redraw the figure and the section from the JSON")
    args = ap.parse_args(argv)
    if args.report_only:
        res = json.loads(OUT_JSON.read_text())
        res["conclusion"] = CONCLUSION
        figure(res)
        text = section(res)
        SECTION.write_text(text + "\n")
        if not args.no_doc:
            splice(text)
        return res
    repeats = 5 if args.quick else 21
    case = fa.load_case(PAPER_CASE)
    interval = case.duration_s / (case.simulation.n_time_points - 1)
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    ref = fa.simulate(with_sim(case, integrator="rk4", max_step_s=interval / REFERENCE_SUB))
    finer = fa.simulate(with_sim(case, integrator="rk4", max_step_s=interval / (2 * REFERENCE_SUB)))
    res = dict(machine=dict(date=time.strftime("%Y-%m-%d %H:%M"), load=load, repeats=repeats,
                            nproc=os.cpu_count()),
               reference=dict(step_s=interval / REFERENCE_SUB, max_deviation_m=ref.max_deviation_m,
                              max_abs_stress_Pa=ref.max_abs_stress_Pa, self_error=errors(ref, finer)),
               rows=[])
    for scheme, subs in schemes(args.quick):
        for sub in subs:
            row = run(case, scheme, sub, ref, repeats)
            res["rows"].append(row)
            print(f"{row['scheme']:<22} h = {row['step_s'] * 1e3:7.4f} ms  {row['median_s'] * 1e3:7.2f} ms "
                  f"(cpu {row['cpu_median_s'] * 1e3:6.2f})  dev {row['max_deviation_rel']:+.2e}  "
                  f"stress {row['max_stress_rel']:+.2e}  hist {row['deviation_history_rel']:.1e} "
                  f"{row['stress_history_rel']:.1e}", flush=True)
    t_nodes, omegas = coupled_frequencies(case)
    f = omegas / (2 * np.pi)
    res["frequency_range_hz"] = ", ".join(f"{lo:.0f}-{hi:.0f}" for lo, hi in zip(f.min(axis=0), f.max(axis=0))) + " Hz"
    res["non_monotone"] = non_monotone(case, ref, args.quick)
    res["side"] = side_cases(0 if args.quick else 5)
    res["conclusion"] = CONCLUSION
    OUT_JSON.write_text(json.dumps(res, indent=1, default=float))
    figure(res)
    text = section(res)
    SECTION.write_text(text + "\n")
    if not args.no_doc:
        splice(text)
    print(f"wrote {OUT_JSON.relative_to(ROOT)}, {FIGURE.relative_to(ROOT)}, {SECTION.relative_to(ROOT)}")
    return res


if __name__ == "__main__":
    main()
