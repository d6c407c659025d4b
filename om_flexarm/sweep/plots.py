"""Figures of sweep results (results.csv): a Pareto front of minimum weight against one varied key, and
a multistart's final weights and designs.  matplotlib's Agg backend is selected when a figure is drawn."""
from __future__ import annotations

import csv
import json
from pathlib import Path

from ..figures.style import new_figure


def read_table(path) -> list[dict]:
    """results.csv as a list of dicts with numbers parsed (empty cells: None)."""
    rows = []
    with open(path, newline="") as f:
        for raw in csv.DictReader(f):
            row = {}
            for k, v in raw.items():
                if v == "":
                    row[k] = None
                elif v in ("True", "False"):
                    row[k] = v == "True"
                else:
                    try:
                        row[k] = json.loads(v) if v[:1] in "[{" else float(v)
                    except ValueError:
                        row[k] = v
            rows.append(row)
    return rows


def design_labels(rows) -> list[str]:
    return [k[:-3] for k in rows[0] if k.endswith("_mm") and not k.startswith("initial_")] if rows else []


def plot_front(table, key: str, out_png, *, xlabel: str, xscale: float = 1.0, title: str = "") -> Path:
    """Minimum weight (top) and optimal diameters (bottom) against the varied ``key``."""
    rows = read_table(table)
    labels = design_labels(rows)
    ok = [r for r in rows if r["status"] == "ok"]
    bad = [r for r in rows if r["status"] in ("failed", "lost") and r.get("weight_N") is not None]
    fig = new_figure((6.4, 6.4))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    x = [r[key] * xscale for r in ok]
    ax1.plot(x, [r["weight_N"] for r in ok], "o-", color="C0", label="minimum weight (converged)")
    if bad:
        ax1.plot([r[key] * xscale for r in bad], [r["weight_N"] for r in bad], "x", color="C3", ms=9,
                 label="not converged / infeasible")
    ax1.set_ylabel("minimum weight W* [N]")
    ax1.grid(True, alpha=0.3)
    ax1.legend()
    for i, label in enumerate(labels):
        ax2.plot(x, [r[f"{label}_mm"] for r in ok], "o-", color=f"C{i}", label=label)
    ax2.set_ylabel("optimal outer diameter [mm]")
    ax2.set_xlabel(xlabel)
    ax2.grid(True, alpha=0.3)
    ax2.legend(ncol=len(labels))
    if title:
        ax1.set_title(title)
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    return out_png


def plot_multistart(table, out_png, *, title: str = "") -> Path:
    """Each start's final weight against its initial weight (left) and its initial -> final diameters."""
    rows = read_table(table)
    labels = design_labels(rows)
    fig = new_figure((11, 4.4))
    ax1, ax2 = fig.subplots(1, 2)
    ok = [r for r in rows if r.get("weight_N") is not None]
    best = min(r["weight_N"] for r in ok if r["status"] == "ok") if any(r["status"] == "ok" for r in ok) else None
    for r in ok:
        ax1.plot(r["start"], r["weight_N"], "o" if r["status"] == "ok" else "x",
                 color="C0" if r["status"] == "ok" else "C3", ms=8)
    if best is not None:
        ax1.axhline(best, color="0.5", lw=0.8, ls="--", label=f"best {best:.3f} N")
        ax1.legend()
    ax1.ticklabel_format(axis="y", useOffset=False)
    ax1.set_xlabel("start (Latin hypercube index)")
    ax1.set_ylabel("final weight [N]  (o converged, x not)")
    ax1.grid(True, alpha=0.3)
    xs = range(len(labels))
    for r in rows:
        init = [r.get(f"initial_{l}_mm") for l in labels]
        if None not in init:
            ax2.plot(xs, init, "-", color="0.75", lw=0.8)
    for r in ok:
        ax2.plot(xs, [r[f"{l}_mm"] for l in labels], "o-", color="C0" if r["status"] == "ok" else "C3", lw=1.2)
    ax2.set_xticks(list(xs), labels)
    ax2.set_ylabel("outer diameter [mm]  (grey: initial, colour: final)")
    ax2.grid(True, alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out_png = Path(out_png)
    out_png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    return out_png
