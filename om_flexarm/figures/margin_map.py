"""Map of the constraint margin over time and stress point, with the critical points MCC picks.

One row per stress point, margin ``g = 1 - |sigma| / sigma_allow`` (the smaller of its two stress
constraints), and a last row for the deviation, ``g = 1 - delta / delta_max``; time along the horizontal
axis.  The colour is the utilisation ``1 - g`` on a log scale from 1 % (green) to 100 % (red, the limit),
violations (g < 0) in magenta: stresses of a few percent of the allowable and a deviation at its limit
are then both readable.  Markers show, for every constraint history
(:func:`om_flexarm.aggregation.constraint_histories`, 2 n_s + 1 rows), the instant that the most critical
constraint (eq. 11, :func:`om_flexarm.aggregation.mcc`) picks: ``^`` for the tension limit
``sigma <= +allow``, ``v`` for the compression limit, ``o`` for the deviation; the star marks the most
critical of them all (the active constraint), labelled with its value.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib
import numpy as np

from .style import new_figure
from ..constraints.histories import constraint_histories
from ..constraints.most_critical import mcc


def margins(stress_Pa, deviation_m, allowable_stress_Pa, max_deviation_m):
    """(margin map (n_s + 1, N_t), constraint histories g (2 n_s + 1, N_t))."""
    g = constraint_histories(stress_Pa, deviation_m, allowable_stress_Pa, max_deviation_m)
    n_s = (g.shape[0] - 1) // 2
    return np.vstack([np.minimum(g[:n_s], g[n_s:2 * n_s]), g[-1:]]), g


def margin_map(t_s, stress_Pa, deviation_m, stress_labels, allowable_stress_Pa, max_deviation_m, out_path,
               title: str = "") -> Path:
    """PNG of the margin map (see the module docstring)."""
    t = np.asarray(t_s, dtype=float)
    m, g = margins(stress_Pa, deviation_m, allowable_stress_Pa, max_deviation_m)
    n_s = len(stress_labels)
    value, index = mcc(g)
    from matplotlib.colors import LogNorm
    cmap = matplotlib.colormaps["RdYlGn_r"].copy()
    cmap.set_over("magenta")
    cmap.set_under(cmap(0.0))
    fig = new_figure((9.5, 0.28 * (n_s + 1) + 2.2))
    ax = fig.subplots()
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    utilisation = np.maximum(1.0 - m, 1e-300)
    im = ax.imshow(utilisation, aspect="auto", cmap=cmap, norm=LogNorm(vmin=0.01, vmax=1.0), interpolation="nearest",
                   extent=(t[0] - dt / 2, t[-1] + dt / 2, n_s + 0.5, -0.5))
    rows = np.concatenate([np.arange(n_s), np.arange(n_s), [n_s]])
    kinds = ["^"] * n_s + ["v"] * n_s + ["o"]
    for j in range(g.shape[0]):
        ax.plot(t[index[j]], rows[j], kinds[j], ms=5, mfc="none" if j < 2 * n_s else "k", mec="k", mew=0.9)
    j = int(np.argmin(value))
    ax.plot(t[index[j]], rows[j], "*", ms=16, mfc="yellow", mec="k", zorder=5)
    late = t[index[j]] > 0.6 * t[-1]
    ax.annotate(f"most critical: {'deviation' if j == 2 * n_s else stress_labels[rows[j]]}, "
                f"g = {value[j]:+.4f} at t = {t[index[j]]:.4f} s", (t[index[j]], rows[j]),
                xytext=(-12 if late else 12, 12 if rows[j] > 0 else -14), textcoords="offset points", fontsize=8,
                ha="right" if late else "left", va="bottom" if rows[j] > 0 else "top",
                bbox=dict(boxstyle="round,pad=0.2", fc="white", alpha=0.85))
    ax.set_yticks(np.arange(n_s + 1))
    ax.set_yticklabels(list(stress_labels) + ["deviation"], fontsize=7)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("stress point (link, element, node, fibre)")
    bar = fig.colorbar(im, ax=ax, extend="both", pad=0.01)
    bar.set_label("utilisation 1 - g: |stress|/allowable, deviation/allowable", fontsize=8)
    ax.set_title((title + ": " if title else "") + "utilisation 1 - g over time; MCC critical points: "
                 "^ tension, v compression, o deviation, * active", fontsize=9)
    fig.tight_layout()
    fig.savefig(out_path, dpi=120)
    return Path(out_path)


def margin_map_of_response(case, response, out_path, title: str = "") -> Path:
    """The margin map of a :class:`~om_flexarm.recovery.Response` of ``case``."""
    c = case.constraints
    return margin_map(response.t_s, response.stress_Pa, response.deviation_m, response.stress_labels,
                      c.allowable_stress_Pa, c.max_deviation_m, out_path, title)
