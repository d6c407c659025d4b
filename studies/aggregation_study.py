"""Head-to-head study of the time-dependent constraint options (issue 6): writes docs/aggregation.md.

    python studies/aggregation_study.py                 # every case, method and N_t (about 20-30 min)
    python studies/aggregation_study.py --report-only   # rebuild the report from the saved results
    python studies/aggregation_study.py --jobs 2        # cases in parallel processes
    python studies/aggregation_study.py --rerun ks-adaptive   # re-run these methods' recorded N_t = 201 rows
                                   # (about 3 min; their saved wall times are kept), then rebuild the report

For each case (the paper's, and the faster T = 0.3 s motion) every aggregation option is run from the
50 mm start with N_t = 101, 201 and 501; each optimum is re-simulated on a 10x finer grid.  Results go to
studies/aggregation_results.json, figures to docs/figures/aggregation/, the report to docs/aggregation.md.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "two_link_deploy.toml"
CASES = {"paper": [], "fast (T = 0.3 s)": ["trajectory.duration_s=0.3"]}
METHODS = ["mcc", "mcc-refined", "critical-points", "ks", "ks-lower", "ks-adaptive", "ie", "integral", "all"]
LABELS = {"mcc": "MCC", "mcc-refined": "MCC refined", "critical-points": "critical points", "ks": "KS-50",
          "ks-lower": "KS-50 lower bound", "ks-adaptive": "KS adaptive rho", "ie": "IE-50",
          "integral": "violation integral", "all": "all points"}
N_TS = [101, 201, 501]
RHO = 50.0
FEASIBLE_TOL = 1e-4          # fine-grid worst constraint >= -1e-4 (0.1 um of deviation) counts as feasible
RESULTS = ROOT / "studies" / "aggregation_results.json"
DOC = ROOT / "docs" / "aggregation.md"
FIGURES = ROOT / "docs" / "figures" / "aggregation"


def run_one(case_label: str, method: str, n_t: int, record: str | None) -> dict:
    import warnings
    import openmdao.api as om
    import om_flexarm as fa
    warnings.filterwarnings("ignore")
    case = fa.load_case(CASE, CASES[case_label] + [f"simulation.n_time_points={n_t}"])
    prob = fa.build_problem(case, method, rho=RHO, recorder=record)
    chain_n_t = int(prob.model.simulation.options["case"].simulation.n_time_points)   # critical points: dense
    r = fa.run_problem(prob).to_dict()
    r.update(case=case_label, n_time_points=n_t, chain_n_t=chain_n_t)
    if record:
        cr = om.CaseReader(record)
        cases = [cr.get_case(c) for c in cr.list_cases("driver", recurse=False, out_stream=None)]
        r["history_D_mm"] = [list(map(float, c.get_val("design.D", units="mm"))) for c in cases]
        r["history_weight_N"] = [float(c.get_val("geometry.weight", units="N")[0]) for c in cases]
    r.pop("recorder", None)
    return r


def run_case(case_label: str) -> list[dict]:
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for method in METHODS:
            for n_t in N_TS:
                record = str(Path(tmp) / f"{method}_{n_t}.sql") if n_t == 201 else None
                t0 = time.perf_counter()
                try:
                    r = run_one(case_label, method, n_t, record)
                except Exception as exc:                     # a study keeps going; the row says why
                    r = {"case": case_label, "aggregation": method, "n_time_points": n_t, "error": repr(exc)}
                print(f"[{case_label}] {method:16s} N_t = {n_t}: "
                      + (f"{r['weight_N']:.4f} N, {r['iterations']} it, fine g {r['fine_constraint_min']:+.2e}"
                         if "error" not in r else r["error"]) + f" ({time.perf_counter() - t0:.1f} s)", flush=True)
                out.append(r)
    return out


def _fmt_d(d):
    return ", ".join(f"{x:.2f}" for x in d)


def plot_histories(results: list[dict]) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    FIGURES.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, case_label in enumerate(CASES):
        rows = [r for r in results if r["case"] == case_label and r["n_time_points"] == 201 and "history_D_mm" in r]
        if not rows:
            continue
        n = len(rows)
        cols = 3
        fig, axes = plt.subplots((n + cols - 1) // cols, cols, figsize=(12, 3.0 * ((n + cols - 1) // cols)),
                                 sharey=True, squeeze=False)
        for ax, r in zip(axes.flat, rows):
            h = np.array(r["history_D_mm"])
            for i, lab in enumerate(r.get("design_labels") or [f"D{i}" for i in range(h.shape[1])]):
                ax.plot(np.arange(h.shape[0]), h[:, i], label=lab, lw=1.2)
            ax.set_title(f"{LABELS[r['aggregation']]}: {r['weight_N']:.3f} N, {r['iterations']} it", fontsize=9)
            ax.grid(alpha=0.3)
        top = max(float(np.nanmax(np.array(r["history_D_mm"]))) for r in rows)
        axes.flat[0].set_ylim(0, 1.05 * top)
        for ax in axes.flat[n:]:
            ax.axis("off")
        handles, names = axes.flat[0].get_legend_handles_labels()
        fig.legend(handles, names, loc="lower center", ncol=len(names), fontsize=8, bbox_to_anchor=(0.5, 0.0))
        for ax in axes[-1]:
            ax.set_xlabel("driver evaluation")
        for ax in axes[:, 0]:
            ax.set_ylabel("D (mm)")
        fig.suptitle(f"Design histories from 50 mm, {case_label}, N_t = 201")
        fig.tight_layout(rect=(0, 0.05, 1, 1))
        paths.append(save(fig, f"design_histories_{k}.png", tight=False))
        fig, ax = plt.subplots(figsize=(9, 5.2))
        styles = ["-", "--", "-.", ":"]
        for i, r in enumerate(rows):
            w = np.asarray(r["history_weight_N"])
            ax.plot(w, label=LABELS[r["aggregation"]], lw=1.3, color=f"C{i}", ls=styles[i % len(styles)],
                    marker="os^Dv<>Px"[i % 9], ms=3, markevery=max(1, len(w) // 12))
        ax.set_xlabel("driver evaluation (line-search trials included)")
        ax.set_ylabel("weight (N)")
        every = np.concatenate([np.asarray(r["history_weight_N"]) for r in rows])
        span = float(every.max() - every.min())
        ax.set_ylim(float(every.min()) - 0.05 * span, float(every.max()) + 0.05 * span)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
        ax.set_title(f"Weight histories from 50 mm, {case_label}, N_t = 201")
        paths.append(save(fig, f"weight_histories_{k}.png"))
    return paths


def save(fig, name: str, tight: bool = True) -> Path:
    import matplotlib.pyplot as plt
    if tight:
        fig.tight_layout()
    path = FIGURES / name
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _optimizers(results: list[dict]) -> str:
    """The optimiser of the runs in words (rows saved before the move limit carry none: plain SLSQP)."""
    names = sorted({r.get("optimizer", "SLSQP") for r in results})
    text = " / ".join(names)
    if "SLSQP" in names:
        text += (" (plain SLSQP: the optimiser before the move limit became the default; docs/convergence.md "
                 "measures both)")
    return text


def report(results: list[dict], figures: list[Path]) -> str:
    ok = [r for r in results if "error" not in r]
    lines = ["# Time-dependent constraints: a head-to-head study", "",
             f"Generated by `python studies/aggregation_study.py` on {time.strftime('%Y-%m-%d %H:%M')}; "
             "do not edit by hand (raw numbers in `studies/aggregation_results.json`).", "",
             f"Case `cases/two_link_deploy.toml` (the case file's default reading), {_optimizers(ok)} with FD "
             f"partials of the simulation, every run from the 50 mm start; rho = {RHO:g} for KS, lower-bound KS and IE, and the "
             "first rho of adaptive KS.  'fine g' is the worst normalised constraint (feasible when >= 0; "
             "1e-3 = 1 um of deviation) of the optimum re-simulated on a 10x finer time grid; a design is "
             f"counted feasible when fine g >= -{FEASIBLE_TOL:g}.  The options are described in "
             "`om_flexarm/components/aggregations.py`.  Critical points locate every local minimum of a history "
             "on the C1 interpolant of its samples; since the dense grid (docs/convergence.md, \"Critical points "
             "between the samples\") those samples are the response every 1 ms at most, whatever N_t"
             + (", where the rows below, measured before it, used the N_t samples only (hence the fine g of "
                "-5.7e-4 of the faster motion at N_t = 101)."
                if any(r["aggregation"] == "critical-points" and "chain_n_t" not in r for r in ok) else "."), ""]
    for case_label in CASES:
        rows = [r for r in ok if r["case"] == case_label]
        if not rows:
            continue
        lines += [f"## {case_label}", "", "### At N_t = 201", "",
                  "| method | weight (N) | diameters (mm) | iterations | simulations | wall (s) | converged | "
                  "fine g | max delta fine (mm) |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for m in METHODS:
            r = next((r for r in rows if r["aggregation"] == m and r["n_time_points"] == 201), None)
            if r is None:
                continue
            lines.append(f"| {LABELS[m]} | {r['weight_N']:.4f} | {_fmt_d(r['diameters_mm'])} | {r['iterations']} | "
                         f"{r['simulations']} | {r['wall_s']:.1f} | {'yes' if r['success'] else 'NO'} | "
                         f"{r['fine_constraint_min']:+.2e} | {r['fine_max_deviation_m'] * 1e3:.4f} |")
        lines += ["", "### Sensitivity to N_t", "",
                  "| method | weight N_t=101 | N_t=201 | N_t=501 | spread (%) | fine g 101 / 201 / 501 | "
                  "iterations 101 / 201 / 501 | converged |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for m in METHODS:
            rs = [next((r for r in rows if r["aggregation"] == m and r["n_time_points"] == n), None) for n in N_TS]
            if any(r is None for r in rs):
                continue
            w = [r["weight_N"] for r in rs]
            spread = (max(w) - min(w)) / min(w) * 100
            lines.append(f"| {LABELS[m]} | {w[0]:.4f} | {w[1]:.4f} | {w[2]:.4f} | {spread:.2f} | "
                         + " / ".join(f"{r['fine_constraint_min']:+.1e}" for r in rs) + " | "
                         + " / ".join(str(r["iterations"]) for r in rs) + " | "
                         + " / ".join("yes" if r["success"] else "NO" for r in rs) + " |")
        lines += [""] + verdict(rows) + [""]
    errors = [r for r in results if "error" in r]
    if errors:
        lines += ["## Runs that raised", ""] + [f"- {r['case']}, {r['aggregation']}, N_t = {r['n_time_points']}: "
                                                  f"`{r['error']}`" for r in errors] + [""]
    lines += ["## Figures", ""] + [f"![{p.stem}](figures/aggregation/{p.name})" for p in figures] + [""]
    return "\n".join(lines)


def verdict(rows: list[dict]) -> list[str]:
    """Which method wins on what, from the numbers (N_t = 201 unless stated)."""
    at = {r["aggregation"]: r for r in rows if r["n_time_points"] == 201}
    good = {m: r for m, r in at.items() if r["success"] and r["fine_constraint_min"] >= -FEASIBLE_TOL}
    out = ["### Verdict", ""]
    if good:
        m = min(good, key=lambda k: good[k]["weight_N"])
        out.append(f"- Lightest design that converged and is feasible on the fine grid: **{LABELS[m]}**, "
                   f"{good[m]['weight_N']:.4f} N (fine g {good[m]['fine_constraint_min']:+.1e}).")
        m = min(good, key=lambda k: good[k]["simulations"])
        out.append(f"- Cheapest among those: **{LABELS[m]}**, {good[m]['simulations']} simulations, "
                   f"{good[m]['iterations']} iterations, {good[m]['wall_s']:.1f} s.")
    bad = [m for m, r in at.items() if not (r["success"] and r["fine_constraint_min"] >= -FEASIBLE_TOL)]
    if bad:
        out.append("- Not converged or infeasible on the fine grid: " + "; ".join(
            f"{LABELS[m]} ({'converged' if at[m]['success'] else 'not converged'}, fine g "
            f"{at[m]['fine_constraint_min']:+.1e}, {at[m]['weight_N']:.4f} N)" for m in bad) + ".")
    spreads = {}
    for m in METHODS:
        rs = [r for r in rows if r["aggregation"] == m]
        if len(rs) == len(N_TS) and all(r["success"] for r in rs):
            w = [r["weight_N"] for r in rs]
            spreads[m] = (max(w) - min(w)) / min(w) * 100
    if spreads:
        m = min(spreads, key=spreads.get)
        out.append(f"- Least sensitive to N_t (101 to 501, all converged): **{LABELS[m]}**, weight spread "
                   f"{spreads[m]:.3f}%; most sensitive: {LABELS[max(spreads, key=spreads.get)]}, "
                   f"{max(spreads.values()):.3f}%.")
    if "mcc" in at and "critical-points" in at:
        a, b = at["mcc"], at["critical-points"]
        out.append(f"- Critical points against MCC: {b['weight_N']:.4f} N vs {a['weight_N']:.4f} N "
                   f"({(b['weight_N'] / a['weight_N'] - 1) * 100:+.3f}%), {b['iterations']} vs {a['iterations']} "
                   f"iterations, fine g {b['fine_constraint_min']:+.1e} vs {a['fine_constraint_min']:+.1e}.")
    if "ks" in at and "mcc" in at:
        out.append(f"- KS-50 is {(at['ks']['weight_N'] / at['mcc']['weight_N'] - 1) * 100:+.2f}% heavier than MCC "
                   "(its conservatism ln(N_t)/rho); the optimistic aggregates (lower-bound KS, IE, violation "
                   "integral) are lighter only by violating the constraint: their fine g is "
                   + ", ".join(f"{LABELS[m]} {at[m]['fine_constraint_min']:+.1e}" for m in ("ks-lower", "ie", "integral")
                               if m in at) + ".")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--report-only", action="store_true", help="rebuild the report from the saved results")
    p.add_argument("--jobs", type=int, default=2, help="cases run in parallel processes (default 2)")
    p.add_argument("--rerun", default=None, metavar="METHOD,...",
                   help="re-run only these methods' rows with a recorded history (N_t = 201), every case, "
                        "and keep the other saved results")
    args = p.parse_args(argv)
    if args.rerun:
        methods = args.rerun.split(",")
        unknown = sorted(set(methods) - set(METHODS))
        if unknown:
            p.error(f"--rerun: unknown method(s) {', '.join(unknown)}; choose from {', '.join(METHODS)}")
        results = json.loads(RESULTS.read_text())
        with tempfile.TemporaryDirectory() as tmp:
            for i, r in enumerate(results):
                if r["aggregation"] in methods and r["n_time_points"] == 201:
                    t0 = time.perf_counter()
                    results[i] = run_one(r["case"], r["aggregation"], 201, str(Path(tmp) / f"rerun_{i}.sql"))
                    # the report compares wall times of one full run: keep the saved one, note the re-run's
                    results[i]["rerun_wall_s"] = results[i]["wall_s"]
                    results[i]["wall_s"] = r["wall_s"]
                    print(f"[{r['case']}] {r['aggregation']} N_t = 201 re-run: {results[i]['weight_N']:.4f} N "
                          f"(saved {r['weight_N']:.4f} N), {time.perf_counter() - t0:.1f} s", flush=True)
        RESULTS.write_text(json.dumps(results, indent=1))
    elif args.report_only:
        results = json.loads(RESULTS.read_text())
    else:
        with ProcessPoolExecutor(max_workers=args.jobs) as pool:
            results = [r for rows in pool.map(run_case, list(CASES)) for r in rows]
        RESULTS.write_text(json.dumps(results, indent=1))
    figures = plot_histories(results)
    DOC.write_text(report(results, figures))
    print(f"wrote {DOC}, {len(figures)} figures in {FIGURES}, results in {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
