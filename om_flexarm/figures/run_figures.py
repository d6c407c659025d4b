"""Figures of recorded runs (read by :mod:`om_flexarm.figures.recordings`): the paper's Figs 2-4 for any case.

* :func:`design_history` (Fig. 2): weight and diameters over the driver cases of each run;
* :func:`stress_histories` (Fig. 3): the stress at one stress point over time, each optimum (the Table 1
  report passes the paper's point, the top of the middle of link 2; by default the most stressed point);
* :func:`deviation_histories` (Fig. 4): end-effector deviation over time, each optimum.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .recordings import read_run, recorded_case
from .style import new_figure, save


def design_history(runs, out_path, design_labels=("D11", "D12", "D21", "D22")):
    fig = new_figure((11, 4.2))
    axes = fig.subplots(1, 2)
    for run in runs:
        it = np.arange(len(run["weight_N"]))
        axes[0].plot(it, run["weight_N"], marker=".", label=run["label"])
    axes[0].set_xlabel("driver evaluation")
    axes[0].set_ylabel("weight (N)")
    axes[0].set_title("Design history: weight")
    axes[0].grid(True, alpha=0.3)
    axes[0].legend()
    styles = ["-", "--", ":", "-."]
    for k, run in enumerate(runs):
        d = run["diameters_mm"]
        for j in range(d.shape[1]):
            axes[1].plot(np.arange(len(d)), d[:, j], styles[j % 4], color=f"C{k}",
                         label=f"{run['label']} {design_labels[j] if j < len(design_labels) else j}")
    axes[1].set_xlabel("driver evaluation")
    axes[1].set_ylabel("outer diameter (mm)")
    axes[1].set_title("Design history: diameters")
    axes[1].grid(True, alpha=0.3)
    axes[1].legend(fontsize=6, ncol=2)
    return save(fig, out_path)


def stress_histories(runs, out_path, labels, point: str):
    j = list(labels).index(point)
    fig = new_figure((6.5, 4.2))
    ax = fig.subplots()
    for run in runs:
        if "t_s" in run:
            ax.plot(run["t_s"], run["stress_Pa"][:, j] / 1e6, label=run["label"])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("stress (MPa)")
    return _time_axes_done(fig, ax, f"Stress at {point}", out_path)


def _time_axes_done(fig, ax, title, out_path):
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    return save(fig, out_path)


def deviation_histories(runs, out_path, max_deviation_m=None):
    fig = new_figure((6.5, 4.2))
    ax = fig.subplots()
    for run in runs:
        if "t_s" in run:
            ax.plot(run["t_s"], run["deviation_m"] * 1e3, label=run["label"])
    if max_deviation_m is not None:
        ax.axhline(max_deviation_m * 1e3, color="k", lw=0.8, ls="--", label="allowable")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("end-effector deviation (mm)")
    return _time_axes_done(fig, ax, "End-effector deviation", out_path)


def most_stressed_point(runs, labels) -> str:
    """The stress point with the largest |stress| over the final histories of ``runs``."""
    peaks = [np.max(np.abs(run["stress_Pa"]), axis=0) for run in runs if "stress_Pa" in run]
    if not peaks:
        return labels[0]
    return labels[int(np.argmax(np.max(peaks, axis=0)))]


def plot_runs(paths, out_dir, case=None, labels=None, prefix="", stress_point: str | None = None) -> list[Path]:
    """Figs 2-4 (PNG) for the recording files ``paths``; returns the files written.

    ``case``: the case of the runs (default: the one recorded in the first file); ``stress_point``: the
    label of Fig. 3's point (default: the most stressed point of the optima)."""
    if case is None:
        case = recorded_case(paths[0])[0]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    labels = labels or [None] * len(paths)
    runs = [read_run(p, lab) for p, lab in zip(paths, labels)]
    point = stress_point or most_stressed_point(runs, case.stress_labels)
    return [design_history(runs, out_dir / f"{prefix}fig2_design_history.png", case.design_labels),
            stress_histories(runs, out_dir / f"{prefix}fig3_stress_{point}.png", case.stress_labels, point),
            deviation_histories(runs, out_dir / f"{prefix}fig4_deviation.png", case.constraints.max_deviation_m)]
