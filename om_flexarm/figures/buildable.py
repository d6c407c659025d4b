"""The drive sizes and the link walls along the arm, paper-style against buildable (docs/buildable.md, issue 23).

    python -m om_flexarm.figures.buildable              # from benchmarks/buildable_results.json
    python -m om_flexarm.figures.buildable --results FILE.json --out FIGURE.png

The results file is the one `python benchmarks/buildable_bench.py` writes: for every run its command and its
`optimize --json` output.  The case of each run is loaded again from its command (the case file and its
`--set` overrides) for what the JSON does not hold: the link lengths, the segments, the wall ratio of a
fixed-ratio design and the tip mass the paper-style arm carries in place of an elbow drive.

Four panels: the outer diameter D, the wall thickness t and the slenderness D/t of every segment along the
arm (a step per segment, from the base), and each joint's drive (its rated torque and its mass; the
paper-style arm has no base drive and a fixed elbow mass without a rating).
"""
from __future__ import annotations

import argparse
import json
import shlex
from pathlib import Path

import numpy as np

from ..case import load_case
from .style import new_figure, save

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "benchmarks" / "buildable_results.json"
FIGURE = ROOT / "docs" / "figures" / "buildable" / "drives_and_walls.png"
# the runs of the benchmark, in the order drawn, with their legend labels
LABELS = {"pick_fd": "paper-style (scara_pick: wall ratio 0.1, 2 kg elbow mass)",
          "buildable_fd": "buildable (scara_buildable: 6061-T6, catalog drives, free walls, buckling, fatigue)",
          "buildable_exact": "buildable, fixed wall ratio 0.1 (exact derivatives)"}


def case_of_command(command: str):
    """The case an `om_flexarm optimize` command optimises: its case file with its `--set` overrides."""
    argv = shlex.split(command)
    path = next(a for a in argv if a.endswith(".toml"))
    overrides = [argv[i + 1] for i, a in enumerate(argv) if a == "--set"]
    return load_case(ROOT / path if not Path(path).is_absolute() else path, overrides)


def segment_walls(case, result: dict) -> dict:
    """Along the arm, from the base: the segment edges ``x_m`` (n + 1), and per segment its link (1-based),
    ``D_mm``, ``t_mm`` and ``D_over_t``.  A free-wall design's thicknesses are its ``t..`` variables; a
    fixed-ratio design's are ``wall_ratio D``."""
    values = dict(zip(result["design_labels"], result["diameters_mm"]))
    edges, link_of, D, t = [0.0], [], [], []
    for k, link in enumerate(case.links, start=1):
        n = len(link.outer_diameters_m)
        for s in range(1, n + 1):
            edges.append(edges[-1] + link.length_m / n)
            link_of.append(k)
            d = values[f"D{k}{s}"]
            D.append(d)
            t.append(values.get(f"t{k}{s}", link.wall_ratio * d))
    D, t = np.array(D), np.array(t)
    return {"x_m": np.array(edges), "link": np.array(link_of), "D_mm": D, "t_mm": t, "D_over_t": D / t}


def joint_drives(case, result: dict) -> list[dict]:
    """One entry per joint: ``name``, ``rated_torque_Nm`` (None: no rating) and ``mass_kg`` (None: no drive
    modelled).  Without [drives] the joints carry what the case gives: no base drive, and the mass at the tip
    of the previous link (the paper's elbow actuator) without a rating."""
    if result.get("drives"):
        return [{"name": d["name"], "rated_torque_Nm": d["rated_torque_Nm"], "mass_kg": d["mass_kg"]}
                for d in result["drives"]]
    out = [{"name": "none", "rated_torque_Nm": None, "mass_kg": None}]
    for link in case.links[:-1]:
        out.append({"name": f"fixed {link.tip_mass_kg:g} kg", "rated_torque_Nm": None,
                    "mass_kg": float(link.tip_mass_kg)})
    return out


def drives_and_walls_figure(designs, out_path) -> Path:
    """``designs``: (label, case, result) triples; the figure of their walls and drives at ``out_path``."""
    fig = new_figure((11.0, 7.5))
    axes = fig.subplots(2, 2)
    (ax_D, ax_t), (ax_r, ax_drv) = axes
    ax_m = ax_drv.twinx()                       # the drives' masses, beside their rated torques
    width = 0.8 / max(len(designs), 1)
    for i, (label, case, result) in enumerate(designs):
        w = segment_walls(case, result)
        color = f"C{i}"
        for ax, key in ((ax_D, "D_mm"), (ax_t, "t_mm"), (ax_r, "D_over_t")):
            ax.stairs(w[key], w["x_m"], color=color, lw=2, label=label, baseline=None)
        drives = joint_drives(case, result)
        joints = np.arange(1, len(drives) + 1)
        rated = [d["rated_torque_Nm"] if d["rated_torque_Nm"] is not None else 0.0 for d in drives]
        mass = [d["mass_kg"] if d["mass_kg"] is not None else 0.0 for d in drives]
        x = joints + (i - (len(designs) - 1) / 2) * width
        ax_drv.bar(x - width / 4, rated, width / 2, color=color, label=f"{label}: rated torque")
        ax_m.bar(x + width / 4, mass, width / 2, color=color, alpha=0.4, hatch="//", edgecolor=color)
        for xi, d in zip(x, drives):
            ax_drv.annotate(d["name"], (xi, 0), xytext=(0, 2), textcoords="offset points", rotation=90,
                            ha="center", va="bottom", fontsize=7)
    for ax, ylabel in ((ax_D, "outer diameter D (mm)"), (ax_t, "wall thickness t (mm)"),
                       (ax_r, "slenderness D/t")):
        ax.set_xlabel("position along the arm from the base (m)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    ax_r.set_yscale("log")
    ax_r.legend(fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 0.1))   # between D/t 10 and 40: clear
    ax_drv.set_xticks(np.arange(1, 1 + max(len(joint_drives(c, r)) for _, c, r in designs)))
    ax_drv.set_xticklabels([f"joint {j}" for j in ax_drv.get_xticks()])
    ax_drv.set_ylabel("rated torque (N m): solid bars")
    ax_m.set_ylabel("drive mass (kg): hatched bars")
    ax_drv.set_title("drives (paper-style: no base drive, a fixed elbow mass)", fontsize=9)
    fig.suptitle("Walls and drives along the arm: paper-style against buildable", fontsize=11)
    Path(out_path).parent.mkdir(parents=True, exist_ok=True)
    return save(fig, out_path)


def designs_of_results(results: dict) -> list:
    """The (label, case, result) triples of a benchmark results file's finished runs, in :data:`LABELS` order."""
    runs = results.get("runs", {})
    return [(label, case_of_command(runs[name]["command"]), runs[name]["result"])
            for name, label in LABELS.items() if name in runs and runs[name].get("result")]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--results", default=str(RESULTS), help="benchmarks/buildable_bench.py's results file")
    p.add_argument("--out", default=str(FIGURE), help="the figure (PNG)")
    args = p.parse_args(argv)
    path = Path(args.results)
    if not path.exists():
        p.error(f"--results: expected the file benchmarks/buildable_bench.py writes, got {path} (no such file)")
    designs = designs_of_results(json.loads(path.read_text()))
    if not designs:
        p.error(f"--results: expected finished runs of {', '.join(LABELS)} in {path}, got none")
    print(drives_and_walls_figure(designs, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
