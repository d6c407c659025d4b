"""Table 1 of the paper reproduced: KS-10, KS-30, KS-50 and MCC from the 50 mm start.

:func:`run_table1` runs the four optimisations (each recorded to its own .sql file), :func:`table1_markdown`
prints our rows beside the paper's with the differences in %, and :func:`write_reproduction` writes
``docs/reproduction.md`` with the table and Figs 2-4 (made from the recordings by :mod:`om_flexarm.figures`).
"""
from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from . import simulate
from .case import Case
from .figures import plot_runs, run_label
from .problem import OptimizationResult, build_problem, run_problem

FIG3_POINT = "L2E2N1-top"   # the paper's Fig. 3: link 2, element 2, node 1 = the middle of link 2, top fibre

# Table 1 of the paper: weight (N), D11, D12, D21, D22 (mm), number of iterations
PAPER_TABLE1 = {
    "KS-10": (21.374, (62.635, 50.982, 45.107, 30.927), 14),
    "KS-30": (16.800, (55.995, 45.409, 39.266, 27.172), 19),
    "KS-50": (16.286, (55.210, 44.742, 38.524, 26.736), 19),
    "MCC": (15.719, (54.266, 44.150, 37.552, 26.315), 38),
}
TABLE1_RUNS = (("ks", 10.0), ("ks", 30.0), ("ks", 50.0), ("mcc", None), ("critical-points", None))
# our rows beyond the paper's, and the paper row each is compared with
COMPARED_WITH = {"critical-points": "MCC"}


def run_table1(case: Case, out_dir, derivatives: str = "fd-partials", progress: bool = False,
               runs=TABLE1_RUNS, **options) -> dict[str, OptimizationResult]:
    """Run the Table 1 optimisations; recordings go to ``out_dir/<label>.sql``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    results = {}
    width = max(len(run_label(a, r)) for a, r in runs)
    for k, (aggregation, rho) in enumerate(runs):
        label = run_label(aggregation, rho)
        prob = build_problem(case, aggregation, rho=rho or 50.0, derivatives=derivatives,
                             recorder=out_dir / f"{label}.sql", progress=False,
                             **options)
        results[label] = r = run_problem(prob)
        if progress:       # one line per run
            print(f"  run {k + 1}/{len(runs)}  {label:{width}s}  {r.weight_N:8.3f} N  "
                  f"{'converged' if r.success else 'NOT converged'} after {r.iterations} SLSQP iterations "
                  f"({r.model_evaluations} evaluations)  {r.wall_s:6.1f} s", flush=True)
    return results


def _pct(ours: float, paper: float) -> str:
    return f"{100.0 * (ours - paper) / paper:+.1f}%"


def table1_markdown(results: dict[str, OptimizationResult]) -> str:
    """Our rows beside the paper's, with differences in %."""
    lines = ["| run | | weight (N) | D11 (mm) | D12 (mm) | D21 (mm) | D22 (mm) | iterations | max delta (mm) "
             "| max abs stress (MPa) | converged |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for label, r in results.items():
        paper = PAPER_TABLE1.get(COMPARED_WITH.get(label, label))
        d = " | ".join(f"{v:.3f}" for v in r.diameters_mm)
        lines.append(f"| {label} | ours | {r.weight_N:.3f} | {d} | {r.iterations} ({r.model_evaluations} evals) "
                     f"| {r.max_deviation_m * 1e3:.4f} | {r.max_abs_stress_Pa / 1e6:.2f} | {r.success} |")
        if paper:
            w, dp, it = paper
            lines.append(f"| | paper | {w:.3f} | " + " | ".join(f"{v:.3f}" for v in dp) + f" | {it} | | | |")
            lines.append(f"| | diff | {_pct(r.weight_N, w)} | "
                         + " | ".join(_pct(a, b) for a, b in zip(r.diameters_mm, dp)) + " | | | | |")
    return "\n".join(lines)


def table1_text(results: dict[str, OptimizationResult]) -> str:
    """A compact plain-text table for the terminal."""
    n = max([len("run")] + [len(label) for label in results])
    labels = next(iter(results.values())).design_labels if results else []
    labels = labels or ["D11", "D12", "D21", "D22"]
    rows = [f"{'run':{n}s} {'':5s} {'W (N)':>8s} " + " ".join(f"{l:>8s}" for l in labels)
            + f" {'iter':>5s}  {'max dev (mm)':>12s} {'max |stress| (MPa)':>18s}  converged"]
    for label, r in results.items():
        paper_label = COMPARED_WITH.get(label, label)
        rows.append(f"{label:{n}s} {'ours':5s} {r.weight_N:8.3f} " + " ".join(f"{v:8.3f}" for v in r.diameters_mm)
                    + f" {r.iterations:5d}  {r.max_deviation_m * 1e3:12.4f} {r.max_abs_stress_Pa / 1e6:18.2f}  "
                    f"{'yes' if r.success else 'NO'}")
        if paper_label in PAPER_TABLE1:
            w, dp, it = PAPER_TABLE1[paper_label]
            rows.append(f"{'':{n}s} {'paper':5s} {w:8.3f} " + " ".join(f"{v:8.3f}" for v in dp) + f" {it:5d}"
                        + (f"  (the paper's {paper_label} row)" if paper_label != label else ""))
            rows.append(f"{'':{n}s} {'diff':5s} {_pct(r.weight_N, w):>8s} "
                        + " ".join(f"{_pct(a, b):>8s}" for a, b in zip(r.diameters_mm, dp)))
    return "\n".join(rows)


def verdict_lines(results: dict[str, OptimizationResult], case: Case) -> list[str]:
    """The reproduction targets, checked, and the diagnostic that explains the gap."""
    lines = ["## Targets", ""]
    for label, r in results.items():
        paper_label = COMPARED_WITH.get(label, label)
        if paper_label not in PAPER_TABLE1:
            continue
        w, dp, it = PAPER_TABLE1[paper_label]
        w_tol = 3.0 if paper_label == "MCC" else 5.0
        dw = 100.0 * (r.weight_N - w) / w
        dd = max(abs(100.0 * (a - b) / b) for a, b in zip(r.diameters_mm, dp))
        ok = abs(dw) <= w_tol and dd <= 5.0
        converged = "" if r.success else " (the run did not converge: read it as a failure, not an optimum)"
        lines.append(f"- {label}{' against the paper MCC row' if paper_label != label else ''}: weight {dw:+.1f}% "
                     f"(target within {w_tol:g}%), largest diameter difference {dd:.1f}% (target 5%): "
                     f"**{'met' if ok else 'not met'}**; {r.iterations} SLSQP iterations against the paper's "
                     f"{it}{converged}.")
    best = next((results[k] for k in ("critical-points", "MCC") if k in results and results[k].success), None)
    if best is not None:
        paper_d = np.array(PAPER_TABLE1["MCC"][1]) * 1e-3
        resp = simulate(case, paper_d)
        ours = np.array(best.diameters_mm)
        ratio = ours / np.array(PAPER_TABLE1["MCC"][1])
        lines += ["", "Diagnostic: simulated at the paper's MCC diameters, this reading gives a maximum "
                  f"deviation of {resp.max_deviation_m * 1e3:.3f} mm (the paper's design meets 1 mm exactly) "
                  f"and max |stress| {resp.max_abs_stress_Pa / 1e6:.2f} MPa at {resp.critical_stress_point}. "
                  f"Our MCC diameters are the paper's scaled by {ratio.min():.3f}-{ratio.max():.3f}: the shape "
                  "of the optimum agrees; if the deviation at the paper's design is not 1 mm, the gap in weight "
                  "comes from the model reading (amplitude, gravity, driving, deviation definition), not from "
                  "the optimiser.", ""]
    return lines


def deviation_peaks(case: Case, diameters_mm, count: int = 3):
    """The ``count`` highest local maxima of delta(t) at a design: [(t_s, delta_m), ...]."""
    r = simulate(case, np.asarray(diameters_mm) * 1e-3)
    d = r.deviation_m
    peaks = [i for i in range(1, len(d) - 1) if d[i] >= d[i - 1] and d[i] >= d[i + 1]]
    return [(float(r.t_s[i]), float(d[i])) for i in sorted(peaks, key=lambda i: -d[i])[:count]]


def gap_lines(results: dict[str, OptimizationResult], case: Case) -> list[str]:
    """Why the MCC row is what it is: the tie of deviation peaks at the optimum, and where to look next."""
    lines = ["## The remaining gap and its causes", "",
             "* The reading of the paper's model decides most of it: docs/readings.md optimises five readings and "
             "ranks them by the whole table; the horizontal plane makes every optimum about 27 % lighter, gravity "
             "along -Y (this case's default) comes closest.  No reading meets every target.",
             "* Modal truncation: the paper's three clamped-free modes per link under-predict the deviation by "
             "about 8 % against the full FE basis at the MCC design (docs/verification.md, convergence), so "
             "the model matters at the level of the gap; the paper used the same truncation, so we keep it.",
             "* The paper's figures are not available to us, only their captions; Figs 2-4 below are checked "
             "against the text (stresses far below 75 MPa, largest at the middle of link 2; deviation meeting "
             "1 mm at the optimum)."]
    best = results.get("critical-points")
    mcc = results.get("MCC")
    if best is not None and best.success:
        peaks = deviation_peaks(case, best.diameters_mm)
        listed = ", ".join(f"{d * 1e3:.5f} mm at t = {t:.4f} s" for t, d in peaks)
        lines.append(f"* At the optimum the deviation history has tied peaks ({listed}): the most critical "
                     "constraint is not differentiable there, because its gradient jumps from one peak to the other.")
        if mcc is not None and mcc.success and mcc.weight_N > best.weight_N * 1.001:
            lines.append(f"  Plain MCC (the paper's eq. 11, with FD partials) stops at that kink: SLSQP reports "
                         f"convergence after {mcc.iterations} iterations at {mcc.weight_N:.3f} N (max deviation "
                         f"{mcc.max_deviation_m * 1e3:.4f} mm), {100 * (mcc.weight_N / best.weight_N - 1):.1f} % "
                         f"heavier than the critical-point constraints (docs/aggregation.md), which see every peak "
                         f"as its own smooth constraint and reach {best.weight_N:.3f} N in {best.iterations} "
                         "iterations.")
        if mcc is not None and not mcc.success:
            lines.append(f"  Plain MCC (the paper's eq. 11, with FD partials) zigzags between the peaks and stops at "
                         f"the iteration limit ({mcc.iterations} iterations, {mcc.weight_N:.3f} N, max deviation "
                         f"{mcc.max_deviation_m * 1e3:.4f} mm); the critical-point constraints (docs/aggregation.md) "
                         f"see every peak as its own smooth constraint and converge in {best.iterations} iterations.")
    return lines + [""]


def write_reproduction(results: dict[str, OptimizationResult], case: Case, doc_path, figures_dir,
                       overrides=(), command: str = "om-flexarm table1") -> Path:
    """Write the reproduction report (Markdown) with the table and Figs 2-4."""
    doc_path = Path(doc_path)
    figures_dir = Path(figures_dir)
    paths = [r.recorder for r in results.values()]
    figures = plot_runs(paths, figures_dir, case, labels=list(results), stress_point=FIG3_POINT,
                        iterations=[r.iterations for r in results.values()])
    rel = [Path(f).resolve().relative_to(doc_path.parent.resolve()) if Path(f).resolve().is_relative_to(
        doc_path.parent.resolve()) else Path(f).resolve() for f in figures]
    s = case.simulation
    lines = [
        "# Reproduction of Table 1 and Figs 2-4",
        "",
        f"Generated by `{command}` on {time.strftime('%Y-%m-%d %H:%M')}; do not edit by hand.",
        "",
        f"Case: `{case.source}` ({case.name}), overrides: "
        + (", ".join(f"`{o}`" for o in overrides) if overrides else "none") + ".",
        f"Simulation: {s.integrator}, N_t = {s.n_time_points}, driving {s.driving}, deviation from "
        f"{s.deviation}, gravity {list(case.model.gravity_m_s2)} m/s^2, trajectory displacement "
        f"{list(case.trajectory.displacement_m)} m.",
        f"Optimiser: {next(iter(results.values())).optimizer} (scipy, via om.ScipyOptimizeDriver; "
        "docs/convergence.md), derivatives "
        f"{next(iter(results.values())).derivatives}; 'iterations' are SLSQP major iterations (the paper's "
        "NLPQL count; with confirming restarts, those of every SLSQP run), 'evals' the driver model evaluations "
        "(one recorded driver case each).",
        "",
        table1_markdown(results),
        "",
        *verdict_lines(results, case),
        *gap_lines(results, case),
        "## Figures",
        "",
        f"![Fig. 2: design history]({rel[0]})",
        "",
        f"![Fig. 3: stress at the top of the middle of link 2]({rel[1]})",
        "",
        f"![Fig. 4: end-effector deviation]({rel[2]})",
        "",
        "## Raw results",
        "",
        "```json",
        json.dumps({k: {kk: vv for kk, vv in r.to_dict().items() if kk != "recorder"}
                    for k, r in results.items()}, indent=1),
        "```",
        "",
    ]
    doc_path.parent.mkdir(parents=True, exist_ok=True)
    doc_path.write_text("\n".join(lines))
    return doc_path
