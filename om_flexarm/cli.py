"""The ``om-flexarm`` command line."""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import signal
import sqlite3
import sys
import tempfile
import threading
import warnings
from pathlib import Path

import numpy as np

from . import simulate
from .case import CaseError, case_reference_markdown, load_case
from .case.basis_check import basis_check
from .case.schema import short_repr
from .components.aggregations import aggregation_help
from .components.options import (NUMBER, OPTIONS, TABLE1_OPTIONS, OptionError, add_arguments, check_together,
                                 flag_typed)
from .figures import RecordingError, arm_figures, arm_figures_of_recording, plot_runs
from .figures.arm_figures import recorded_arm_designs
from .model import SimulationError
from .model.budget import ModelLimitError
from .model.buckling import buckling_check
from .model.fatigue import fatigue_check
from .components.arm_simulation import exact_derivatives_refusal
from .problem import DenseGridError, RecorderExistsError, RecordingPathError, build_problem, run_problem
from .components.options import DEFAULT_POSTURES
from .problem.drives import optimize_with_catalog
from .problem.run import response_constraints, settling_report
from .reproduction import run_table1, table1_text, write_reproduction
from .sweep.cli import add_parser as add_sweep_parser
from .sweep.cli import run as run_sweep

# the vertical-plane case's optimum (`om-flexarm optimize cases/two_link_deploy.toml --json`, ks-adaptive)
OPTIMUM_MM = "57.41,46.17,37.42,26.08"

# Every example below is run by tests/test_new_user.py (test_help_examples): keep each one true to its comment.
EXAMPLES = {
    "simulate": """examples:
  om-flexarm simulate cases/two_link_deploy.toml                                  # the initial 50 mm design
  om-flexarm simulate cases/two_link_deploy.toml --diameters-mm 54.266,44.150,37.552,26.315 --json  # paper's MCC
  om-flexarm simulate cases/two_link_deploy.toml --set trajectory.displacement_m=[0.5,0.5]  # a shorter line
  om-flexarm simulate cases/two_link_deploy.toml --set links.*.n_elements=8 --set links.*.bending_modes=4
  om-flexarm simulate cases/two_link_pick_and_place.toml           # every task of a duty cycle, the critical marked
  om-flexarm simulate cases/two_link_pick_and_place.toml --task short --json        # one task only
  om-flexarm simulate cases/two_link_pick_and_place.toml --task short --basis-check  # are the mode counts enough?""",
    "optimize": """examples:
  om-flexarm optimize cases/two_link_deploy.toml            # ks-adaptive (default): optimum 16.87 N, ~4 s
  om-flexarm optimize cases/two_link_deploy.toml --aggregation ks --rho 30 --record ks30.sql  # KS-30, recorded
  om-flexarm optimize cases/two_link_deploy_horizontal.toml --aggregation mcc --record mcc.sql  # paper's MCC
  om-flexarm optimize cases/two_link_deploy.toml --derivatives fd-totals --json --quiet   # one JSON object only
  om-flexarm optimize cases/two_link_deploy.toml --derivatives exact     # exact gradients: the same 16.87 N

The paper's MCC (--aggregation mcc) has a kink at the default (vertical) case's optimum, where two
deviation peaks tie: it reaches 16.86 N in about 94 iterations, but as a minimum over the samples it can
exceed the limit between them (plain SLSQP, --move-limit off, stops at a kink at 21.46 N); in the
horizontal-plane case it converges in about 66.  ks-adaptive and critical-points reach 16.87 and 16.86 N
without a kink.  SLSQP runs with a move limit and confirming restarts (docs/convergence.md).""",
    "table1": """examples:
  om-flexarm table1                # writes docs/reproduction.md and docs/figures/reproduction/ (~23 s)
  om-flexarm table1 cases/two_link_deploy_horizontal.toml --doc docs/reproduction-horizontal.md
  om-flexarm table1 --json --quiet --doc table1_out/table1.md   # one JSON object only; report in table1_out/""",
    "plot": """examples:
  om-flexarm plot ks30.sql mcc.sql --out-dir figures        # Figs 2-4, and per file its filmstrip and margin map
  om-flexarm plot mcc.sql --gif --scale 100                 # also mcc_animation.gif, deformation x100

A recording of a spatial case gets the 3-D filmstrip (and GIF) and the margin map over the ring points
(see animate --help); its Fig. 3 is the von Mises stress at the most stressed ring point.""",
    "animate": f"""examples:
  om-flexarm animate cases/two_link_deploy.toml                                  # the initial 50 mm design
  om-flexarm animate cases/two_link_deploy.toml --diameters-mm {OPTIMUM_MM} --gif --out-dir optimum
                                                           # the optimum of this case (optimize's default)
  om-flexarm animate cases/scara_pick.toml --out-dir scara     # a spatial arm: 3-D filmstrip, ring margin map

For a spatial case (docs/spatial.md) the filmstrip and the GIF are 3-D (with views from above, the front
and the side) and the margin map shows the von Mises margin per node, worst over the section's ring
points, and around the ring of the most critical nodes.""",
    "case-reference": """examples:
  om-flexarm case-reference > docs/case-reference.md""",
}

MAIN_EPILOG = """examples:
  om-flexarm simulate cases/two_link_deploy.toml                       # one design's response
  om-flexarm optimize cases/two_link_deploy.toml --record ks.sql       # minimum weight, ks-adaptive (~4 s)
  om-flexarm plot ks.sql --out-dir figures                             # Figs 2-4, filmstrip, margin map
  om-flexarm table1                                                    # the paper's Table 1 (~23 s)
  om-flexarm SUBCOMMAND --help                                         # options and examples of each

The default aggregation is ks-adaptive everywhere; the paper's MCC (--aggregation mcc) has a kink at
this case's optimum where two deviation peaks tie (optimize --help says more) and finds the optimum of
cases/two_link_deploy_horizontal.toml.  SLSQP has a move limit by default (--move-limit off: plain).
Constraints are normalised: g >= 0 is feasible.  Recordings (.sql) read back with
openmdao.api.CaseReader; see docs/recorded-cases.md."""




def _number(text: str) -> float:
    """A decimal number in ASCII (float() also takes '1_0', full-width digits, 'nan', 'inf')."""
    text = text.strip()
    if not NUMBER.fullmatch(text):
        raise ValueError(text)
    return float(text)


def _diameters_mm(text: str):
    try:
        values = [_number(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated diameters in mm, got {short_repr(text)}") from None
    if not all(math.isfinite(v) and v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected positive finite diameters in mm, got {short_repr(text)}")
    return np.asarray(values) * 1e-3


def _positive_float(text: str) -> float:
    try:
        value = _number(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {short_repr(text)}")
    return value


class UsageError(ValueError):
    """A command-line option that cannot work; one line, found before any work is done."""


def _json(obj) -> str:
    """One JSON document: non-finite numbers become null (NaN and Infinity are not JSON)."""
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v
    return json.dumps(clean(obj), allow_nan=False)


def _nearest_existing(path: Path) -> Path:
    path = path.absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def _check_writable_dir(option: str, folder) -> None:
    """``folder`` is, or can be created as, a writable folder."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"{option} {folder}: expected a folder, it is a file")
    base = _nearest_existing(folder)
    try:         # a real probe: permission bits do not tell (root, read-only mounts, /proc)
        if not base.is_dir():
            raise NotADirectoryError(20, "not a folder")
        tempfile.TemporaryFile(dir=base).close()
    except OSError as exc:
        raise UsageError(f"{option} {folder}: cannot write there ({base}: {exc.strerror or exc})") from None


def _check_writable_file(option: str, path) -> None:
    path = Path(path)
    if path.is_dir():
        raise UsageError(f"{option} {path}: expected a file, it is a folder")
    if path.exists() and not os.access(path, os.W_OK):
        raise UsageError(f"{option} {path}: the file is not writable")
    _check_writable_dir(option, path.parent)


def _note_outside_bounds(case, diameters) -> None:
    lo, hi = case.design_bounds_m
    if np.ndim(lo) == 0:
        outside = [f"{label} = {d * 1e3:g} mm" for label, d in zip(case.design_labels, diameters) if not lo <= d <= hi]
        if outside:
            print(f"om-flexarm: note: {', '.join(outside)} outside the design bounds [{lo * 1e3:g}, {hi * 1e3:g}] mm",
                  file=sys.stderr)
        return
    outside = [f"{label} = {d * 1e3:g} mm (bounds [{l * 1e3:g}, {h * 1e3:g}] mm)"
               for label, d, l, h in zip(case.design_labels, diameters, lo, hi) if not l <= d <= h]
    if outside:
        print(f"om-flexarm: note: {', '.join(outside)} outside the design bounds", file=sys.stderr)


def _add_case_arguments(p):
    p.add_argument("case", help="case file (TOML)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case value, e.g. simulation.n_time_points=401 or links.2.tip_mass_kg=1.5 "
                        "(repeatable; links are numbered from 1 at the base, * for all)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text, and nothing else on stdout")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="om-flexarm", description="Minimum-weight design of flexible "
                                     "robot arms under time-dependent stress and deflection constraints.",
                                     epilog=MAIN_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("simulate", help="simulate a case's task (every task of a multi-task case) for one design",
                       epilog=EXAMPLES["simulate"], formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_case_arguments(p)
    p.add_argument("--diameters-mm", type=_diameters_mm, default=None, metavar="D11,D12,...",
                   help="outer diameters in mm (default: the case's initial design)")
    p.add_argument("--task", default=None, metavar="NAME",
                   help="a multi-task case: simulate this task only (default: every task, the critical one marked)")
    p.add_argument("--basis-check", action="store_true",
                   help="the mode-count advisor: per link, the static tip deflection and rotation of its reduced basis "
                        "against its full FE solution under its own and its tip body's weight, and the max deviation "
                        "and stress with one more mode per family (also in --json, key basis_check)")
    sub.add_parser("case-reference", help="print the case-file reference (Markdown)",
                   epilog=EXAMPLES["case-reference"], formatter_class=argparse.RawDescriptionHelpFormatter)

    p = sub.add_parser("optimize", help="minimum-weight design of a case (SLSQP)",
                       epilog=EXAMPLES["optimize"] + "\n\naggregations (--aggregation):\n" + aggregation_help()
                       + "\n\n" + MARGINS_HELP + "\n\n" + EXIT_STATUS_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_case_arguments(p)
    _add_optimizer_arguments(p)
    # the rest of the design problem's options (om_flexarm.components.options: one declaration, the same names
    # as build_problem's keywords and a sweep file's [optimization] keys)
    add_arguments(p, [n for n in OPTIONS if n not in TABLE1_OPTIONS])
    p.add_argument("--record", default=None, metavar="FILE.sql",
                   help="record the run to this SQLite file (an existing file is refused, see --overwrite)")
    p.add_argument("--overwrite", action="store_true", help="replace an existing --record file")
    p.add_argument("--drives", choices=("catalog", "continuous"), default=None,
                   help="a case with [drives]: 'continuous' sizes each drive on the catalog's fitted law; 'catalog' "
                        "then snaps each to the smallest catalog unit that meets its limits and re-optimises the "
                        "diameters with the drives fixed, reporting both designs (default: the case's "
                        "drives.mode)")

    p = sub.add_parser("table1", help="reproduce the paper's Table 1 and Figs 2-4",
                       epilog=EXAMPLES["table1"], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case", nargs="?", default="cases/two_link_deploy.toml", help="case file (TOML)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case value (repeatable), as for simulate")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of text, and nothing else on stdout")
    _add_optimizer_arguments(p)
    p.add_argument("--doc", default="docs/reproduction.md", help="report to write (default docs/reproduction.md)")
    p.add_argument("--figures-dir", default=None, help="figures folder (default: figures/ beside the report)")
    p.add_argument("--record-dir", default=None,
                   help="keep the runs' .sql files in this folder (default: a temporary folder)")

    p = sub.add_parser("plot", help="Figs 2-4 (design history, stress, deviation), filmstrips and margin maps "
                       "from recorded runs (3-D and over the section's ring points for a spatial case)",
                       epilog=EXAMPLES["plot"], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files", nargs="+", help="recording files (.sql) written by optimize --record or table1")
    p.add_argument("--out-dir", default=".", help="folder for the PNG files (default: current)")
    p.add_argument("--labels", default=None, help="comma-separated legend labels (default: from the runs)")
    _add_arm_figure_arguments(p)

    p = sub.add_parser("animate", help="filmstrip (and GIF) of the arm with magnified deformation, and the "
                       "constraint-margin map, for one design of a case (planar or spatial)",
                       epilog=EXAMPLES["animate"], formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("case", help="case file (TOML)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case value (repeatable), as for simulate")
    p.add_argument("--diameters-mm", type=_diameters_mm, default=None, metavar="D11,D12,...",
                   help="outer diameters in mm (default: the case's initial design)")
    p.add_argument("--out-dir", default=".", help="folder for the files (default: current)")
    _add_arm_figure_arguments(p)
    add_sweep_parser(sub)
    return parser


def _add_arm_figure_arguments(p):
    p.add_argument("--gif", action="store_true", help="also write an animation (GIF)")
    p.add_argument("--scale", type=_positive_float, default=None,
                   help="magnification of the elastic deformation (default: a round number showing the largest "
                        "deflection as 15%% of the reach)")


def _add_optimizer_arguments(p):
    add_arguments(p, TABLE1_OPTIONS)          # om_flexarm.components.options: declared once
    p.add_argument("--quiet", action="store_true",
                   help="print nothing but the result (no progress lines, no third-party messages or warnings)")


@contextlib.contextmanager
def _only_the_result(args):
    """With --quiet or --json, nothing but the result is printed: third-party output and warnings from the
    run are swallowed (our own summary says whether it converged)."""
    if not (args.quiet or args.json):
        yield
        return
    with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


EXIT_NOT_CONVERGED = 3     # optimize: SLSQP did not converge (or the final design could not be checked)
EXIT_INFEASIBLE = 4        # optimize: converged, but the final design violates a constraint on the fine grid

EXIT_STATUS_HELP = f"""exit status:
  0  converged, and the final design is feasible on the fine-grid check
  {EXIT_NOT_CONVERGED}  not converged (SLSQP failed or stopped at --maxiter, a restart refuted its success, the simulation
     failed at the final design, or the final design could not be checked)
  {EXIT_INFEASIBLE}  converged, but the final design violates a constraint on the fine-grid check (the message names it)
  2  an error (one line on stderr, before any work where possible); 130 / 143: interrupted (SIGINT / SIGTERM)"""

MARGINS_HELP = """margins (g >= 0 is feasible), three kinds, each the smallest over every constraint and task:
  aggregated  the optimiser's equivalent constraint g_bar (constraint_min in --json): what SLSQP holds >= 0
  sampled     the constraint histories' minimum over the model's time samples (sampled_constraint_min)
  fine grid   the minimum on a 10x finer time grid, re-simulated at the final design (fine_constraint_min):
              the truest of the three, and the one feasibility (exit status 4) is judged by
  A multi-task case reports the sampled and the fine-grid minimum of each task (task_sampled_constraint_min,
  task_fine_constraint_min; task_constraint_min is each task's aggregated one); the critical task is the
  one with the smallest fine-grid minimum."""


def optimize_exit_status(result) -> int:
    """0, :data:`EXIT_NOT_CONVERGED` or :data:`EXIT_INFEASIBLE` of an optimisation result."""
    if not result.success:
        return EXIT_NOT_CONVERGED
    return EXIT_INFEASIBLE if result.feasible is False else 0


def _mm(value) -> str:
    return "not checked" if value is None or not math.isfinite(value) else f"{value * 1e3:.4f} mm"


def _mpa(value) -> str:
    return "not checked" if value is None or not math.isfinite(value) else f"{value / 1e6:.3f} MPa"


def _g(value) -> str:
    return "not checked" if value is None or not math.isfinite(value) else f"{value:+.2e}"


def _check_ignored_options(args) -> None:
    """A one-line UsageError for an option the other options would make ignored (issue 20, item 5: a setting is
    refused rather than accepted and dropped)."""
    try:        # the one wording of om_flexarm.components.options, with the flags typed
        check_together({n: getattr(args, n) for n in OPTIONS if hasattr(args, n)}, lambda n: flag_typed(args, n),
                       off="off")
    except OptionError as exc:
        raise UsageError(str(exc)) from None


def cmd_optimize(args) -> int:
    case = load_case(args.case, args.overrides)
    _check_derivatives(args, case)
    _check_ignored_options(args)
    drives = _drives_mode(case, args.drives)
    with tempfile.TemporaryDirectory() as tmp:
        record = args.record if args.record is not None else str(Path(tmp) / "run.sql")
        build = dict({n: getattr(args, n) for n in OPTIONS}, recorder=record,
                     progress=not (args.quiet or args.json), overwrite=args.overwrite)
        try:
            catalog = drives == "catalog"        # snaps to the catalog and re-optimises: builds its own problems
            prob = None if catalog else build_problem(case, **build)
            with _only_the_result(args):
                result = optimize_with_catalog(case, **build) if catalog else run_problem(prob)
        except DenseGridError as exc:
            raise UsageError(f"{flag_typed(args, 'dense_spacing_s')} {args.dense_spacing_s:g}: {exc.detail}") from None
    out = result.to_dict()
    if not args.record:
        out["recorder"] = None
    status = optimize_exit_status(result)
    if args.json:
        print(_json({"case": case.name, **out}))
        return status
    c = case.constraints
    postures = DEFAULT_POSTURES if args.n_postures is None else args.n_postures
    method = args.method if args.method == "dynamic" else f"{args.method} ({postures} postures)"
    print(f"case {case.name}: {args.aggregation}" + (f" (rho = {result.ks_rho:g})" if args.aggregation == "ks" else "")
          + f", method {method}, derivatives {args.derivatives}, {result.optimizer}")
    if status == EXIT_NOT_CONVERGED:
        print(f"  NOT converged: {result.message} (exit status {status})")
    elif status == EXIT_INFEASIBLE:
        print(f"  converged, but INFEASIBLE at the final design: {result.message} (exit status {status})")
    else:
        print(f"  converged: {result.message}")
    print("  diameters     " + ", ".join(f"{l} = {d:.3f} mm" for l, d in
                                         zip(case.design_labels, result.diameters_mm)))
    print(f"  weight        {result.weight_N:.4f} N")
    if result.gains:          # [design] gains = "free" (docs/co-design.md)
        print("  gains         " + ", ".join(f"{k} = {v:.4g}" for k, v in result.gains.items())
              + "  (kp N m/rad, kd N m s/rad, ki N m/(rad s))")
    if case.design.duration_free:
        print(f"  motion time   T = {result.duration_s:.4f} s" + (f" (objective {case.design.objective})"))
    fine = f"the fine-grid check ({result.fine_n_time_points} samples)"
    if args.method == "dynamic":
        print(f"  max deviation {_mm(result.max_deviation_m)} on the model's samples, {_mm(result.fine_max_deviation_m)} "
              f"on {fine} (allowable {c.max_deviation_m * 1e3:g} mm)")
        print(f"  max |stress|  {_mpa(result.max_abs_stress_Pa)} at {result.critical_stress_point or '-'}; "
              f"{_mpa(result.fine_max_abs_stress_Pa)} on the fine grid (allowable {c.allowable_stress_Pa / 1e6:g} MPa)")
    else:        # the design basis is the posture model; the dynamic check says what the design does
        print(f"  max deviation {_mm(result.posture_max_deviation_m)} in the posture model (the design basis); "
              f"{_mm(result.max_deviation_m)} dynamic, on {fine} (allowable {c.max_deviation_m * 1e3:g} mm)")
        print(f"  max |stress|  {_mpa(result.posture_max_abs_stress_Pa)} in the posture model; "
              f"{_mpa(result.max_abs_stress_Pa)} dynamic at {result.critical_stress_point or '-'} "
              f"(allowable {c.allowable_stress_Pa / 1e6:g} MPa)")
    if "post_motion_window_s" in out:          # the window after the motion, on the fine grid (docs/settling.md)
        print(_settling_text(out, c) + ("" if not result.task_settling else
                                        "\n                (the worst of the tasks)"))
    print(f"  margins       aggregated constraint {_g(result.constraint_min)} (what SLSQP holds >= 0), sampled "
          f"minimum {_g(result.sampled_constraint_min)}, fine-grid minimum {_g(result.fine_constraint_min)}"
          + (f" ({result.fine_worst_constraint})" if result.fine_worst_constraint else "") + "  (g >= 0 feasible)")
    if result.critical_task:
        print("  tasks         margins sampled / fine grid: " + ", ".join(
            f"{k} {_g(v)} / {_g(result.task_fine_constraint_min.get(k))}"
            + (" (critical)" if k == result.critical_task else "")
            for k, v in result.task_sampled_constraint_min.items()))
    if result.buckling_margin_min is not None:
        print(f"  buckling      margin {result.buckling_margin_min:+.4f} at {result.buckling_critical_point} "
              f"(1 - compression / local buckling stress, fine grid)")
    print("  fatigue       " + (f"life {result.fatigue_life_h:.4g} h at {result.fatigue_critical_point} "
                                f"({result.fatigue_checks.get('fatigue_cycles_per_hour', 0):g} cycles/h)"
                                if result.fatigue_life_h is not None else
                                result.fatigue_checks.get("fatigue_note", "no damage")))
    print(f"  {result.iterations} SLSQP iterations, {result.model_evaluations} model evaluations, "
          f"{result.simulations} simulations, {result.wall_s:.1f} s"
          + (f"; recorded to {result.recorder}" if args.record else ""))
    if result.drives:
        _print_drives(result)
    return status


def _check_derivatives(args, case) -> None:
    """--derivatives exact where the case or --method has none: one line naming both, before any work."""
    if args.derivatives == "exact":
        why = exact_derivatives_refusal(case, getattr(args, "method", "dynamic"))
        if why:
            raise UsageError(f"--derivatives exact: {why}")


def _drives_mode(case, option):
    """--drives against the case: 'catalog', 'continuous' or None (no [drives]); one-line errors."""
    if option is not None and case.drives is None:
        raise CaseError(f"{case.source}: --drives: expected a case with a [drives] table, got none")
    if case.drives is None:
        return None
    mode = option or case.drives.mode
    if mode == "catalog" and not case.drives.sized_joints:
        raise CaseError(f"{case.source}: --drives: 'catalog' needs sized drives (drives.units '' for a joint), "
                        f"got every joint fixed")
    return mode


def _print_drives(result) -> None:
    """The drives of a design (and, after the catalog snap, of the continuous optimum) in words."""
    designs = ([("continuous optimum", result.continuous_design)] if result.continuous_design else []) + [
        ("catalog drives" if result.continuous_design else "drives", result.to_dict())]
    for title, r in designs:
        print(f"  {title}: objective {r['objective']} = {r['objective_N']:.4f} N (links {r['weight_N']:.4f} N, "
              f"drives {r['drive_mass_kg']:.3f} kg){'' if r['success'] else ' NOT converged'}")
        if r is not designs[-1][1]:
            print("    diameters " + ", ".join(f"{d:.3f}" for d in r["diameters_mm"]) + " mm")
        for d in r["drives"]:
            used = ("" if d["peak_torque_used"] is None else
                    f"; uses peak {d['peak_torque_used']:.2f}, rms {d['rms_torque_used']:.2f} N m, "
                    f"{d['peak_speed_used_rad_s']:.2f} rad/s, {100 * d['torque_speed_used']:.0f} % of its torque-speed "
                    f"line")
            print(f"    joint {d['joint']} ({d['carried_by']}): {d['name']}, rated {d['rated_torque_Nm']:.2f} N m, "
                  f"peak {d['peak_torque_Nm']:.2f} N m, {d['max_speed_rad_s']:.1f} rad/s, {d['mass_kg']:.3f} kg"
                  + used)


def cmd_table1(args) -> int:
    case = load_case(args.case, args.overrides)
    _check_derivatives(args, case)
    _check_ignored_options(args)
    doc = Path(args.doc)
    figures = Path(args.figures_dir) if args.figures_dir else doc.parent / "figures" / doc.stem
    _check_writable_file("--doc", doc)
    _check_writable_dir("--figures-dir", figures)
    if args.record_dir:
        _check_writable_dir("--record-dir", args.record_dir)
    command = "om-flexarm table1 " + " ".join([args.case] + [f"--set {o}" for o in args.overrides])
    with tempfile.TemporaryDirectory() as tmp:
        runs = Path(args.record_dir) if args.record_dir else Path(tmp)
        with _only_the_result(args):
            results = run_table1(case, runs, derivatives=args.derivatives, progress=not (args.quiet or args.json),
                                 tol=args.tol, maxiter=args.maxiter, move_limit=args.move_limit,
                                 confirm_restarts=args.confirm_restarts)
            write_reproduction(results, case, doc, figures, args.overrides, command=command.strip())
        if not args.record_dir:
            for r in results.values():
                r.recorder = None
    if args.json:
        print(_json({label: r.to_dict() for label, r in results.items()}))
    else:
        print(table1_text(results))
        print(f"wrote {doc} (figures in {figures}" + (f", recordings in {runs})" if args.record_dir else ")"))
    return 0 if any(r.success for r in results.values()) else 1     # every run failed: not a reproduction


def cmd_plot(args) -> int:
    labels = args.labels.split(",") if args.labels else None
    if labels is not None and len(labels) != len(args.files):
        raise CaseError(f"--labels: expected {len(args.files)} labels, got {len(labels)}")
    for f in args.files:
        if not Path(f).is_file():
            raise CaseError(f"{f}: no such recording file")
    _check_writable_dir("--out-dir", args.out_dir)
    # every recorded design simulated and checked first: one outside the model's range is refused in one line
    # before any figure of any file is written
    designs = [recorded_arm_designs(f, label) for f, label in zip(args.files, labels or [None] * len(args.files))]
    for path in plot_runs(args.files, args.out_dir, labels=labels):
        print(path)
    for f, checked in zip(args.files, designs):
        for path in arm_figures_of_recording(f, args.out_dir, gif=args.gif, scale=args.scale, designs=checked):
            print(path)
    return 0


def cmd_animate(args) -> int:
    case = load_case(args.case, args.overrides)
    d = case.initial_diameters_m if args.diameters_mm is None else args.diameters_mm
    if len(d) != len(case.initial_diameters_m):
        raise CaseError(f"--diameters-mm: expected {len(case.initial_diameters_m)} diameters "
                        f"({', '.join(case.design_labels)}), got {len(d)}")
    _check_writable_dir("--out-dir", args.out_dir)
    title = f"{case.name}, D = " + ", ".join(f"{x * 1e3:.2f}" for x in d) + " mm"
    for path in arm_figures(case, d, args.out_dir, gif=args.gif, scale=args.scale, title=title):
        print(path)
    return 0


def _use(value: float, allowable: float) -> str:
    """'66 % of' or 'OVER, 151 % of' (a value against its allowable)."""
    pct = 100.0 * value / allowable
    return f"{pct:.0f} % of" if pct <= 100.0 else f"OVER: {pct:.0f} % of"


def _stress_point_words(label: str) -> str:
    """'L1E1N0-bottom' in words: link 1, element 1, node 0 (node 0 is at the link's joint), bottom fibre."""
    try:
        point, fibre = label.split("-")
        link, rest = point[1:].split("E")
        element, node = rest.split("N")
        int(link), int(element), int(node)
    except ValueError:
        return ""
    return (f"{label}: link {link}, element {element}, node {node} (counted from 0 at the link's joint), "
            f"{fibre} fibre")


def _sampled_margin(case, response, design_m) -> float:
    """The smallest normalised constraint (g >= 0 feasible) of a response of the design ``design_m`` (m) over its
    samples (the local buckling rows need the design)."""
    return float(np.min(response_constraints(case, response, design_m)[0]))


def cmd_simulate(args) -> int:
    case = load_case(args.case, args.overrides)
    if args.diameters_mm is not None:
        case.split_diameters(args.diameters_mm)          # the count and the schema's bounds, before the note
        _note_outside_bounds(case, args.diameters_mm)
    names = [t.name for t in case.task_list]
    if args.task is not None and args.task not in names:
        raise UsageError(f"--task {short_repr(args.task)}: expected one of the case's tasks ({', '.join(names)})")
    chosen = [args.task] if args.task is not None else names
    diam = case.initial_diameters_m if args.diameters_mm is None else args.diameters_mm
    summaries, runs = {}, {}
    for name in chosen:
        task = case.for_task(name) if case.tasks else case
        if args.diameters_mm is not None and task.trajectory.shaping != "none":
            task = task.at_design(args.diameters_mm)          # the shaper tuned to the design simulated
        response = simulate(task, args.diameters_mm)
        runs[name] = (task, response)
        summaries[name] = {**response.summary(), "sampled_constraint_min": _sampled_margin(task, response, diam),
                           # issue 23: every design's local buckling margin (reported also where it is no constraint)
                           **buckling_check(task, diam, response.stress_Pa),
                           **settling_report(task, response)}
    critical = min(summaries, key=lambda n: summaries[n]["sampled_constraint_min"])
    head = {"case": case.name, "diameters_mm": [float(d) * 1e3 for d in diam]}
    if not case.tasks:          # one task: the response's summary, as before
        out = {**head, **summaries[critical]}
    elif args.task is not None:
        out = {**head, "task": args.task, **summaries[critical]}
    else:                       # every task, and which one is critical (the smallest sampled margin)
        out = {**head, "weight_N": summaries[critical]["weight_N"], "critical_task": critical,
               "tasks": {n: {**s, "critical": n == critical} for n, s in summaries.items()}}
    if args.task is None:       # fatigue over one duty cycle: every task, in order
        fatigue = fatigue_check(case, [runs[n][1].stress_Pa for n in names])
        out.update({k: fatigue[k] for k in ("fatigue_life_h", "fatigue_critical_point", "fatigue_note")
                    if k in fatigue})
    if args.basis_check:        # of the critical task's arm and response
        task, response = runs[critical]
        out["basis_check"] = basis_check(task, None if args.diameters_mm is None else diam, response)
    if args.json:
        print(_json(out))
        return 0
    c = case.constraints
    print(f"case {case.name}: {case.description}")
    print("  diameters     " + ", ".join(f"{l} = {d:.3f} mm" for l, d in zip(case.design_labels, head["diameters_mm"])))
    print(f"  weight        {summaries[critical]['weight_N']:.4f} N")
    if case.tasks and args.task is None:
        print(f"  {len(names)} tasks, each simulated; critical task {critical} (the smallest margin g over the "
              f"samples: " + ", ".join(f"{n} {s['sampled_constraint_min']:+.4f}" for n, s in summaries.items()) + ")")
    for name, summary in summaries.items():
        if case.tasks:
            print(f"  task {name}" + (" (critical)" if name == critical and len(summaries) > 1 else "")
                  + f": payload {case.for_task(name).tasks[0].payload_kg:g} kg")
        _print_response(summary, c)
    if "fatigue_note" in out and out.get("fatigue_life_h") is None and not out.get("fatigue_critical_point"):
        print(f"  fatigue       {out['fatigue_note']}")
    elif "fatigue_critical_point" in out:
        life = out["fatigue_life_h"]
        print(f"  fatigue       life {'unlimited' if life is None else f'{life:.4g} h'} at "
              f"{out['fatigue_critical_point']} over one duty cycle of every task")
    if args.basis_check:
        print(_basis_check_text(out["basis_check"]))
    return 0


def _print_response(summary, c) -> None:
    print(f"  max deviation {summary['max_deviation_m'] * 1e3:.4f} mm at t = "
          f"{summary['time_of_max_deviation_s']:.4f} s  ({_use(summary['max_deviation_m'], c.max_deviation_m)} "
          f"the allowable {c.max_deviation_m * 1e3:g} mm)")
    if "residual_amplitude_m" in summary:
        print(_settling_text(summary, c))
    if "shaping" in summary:
        sh = summary["shaping"]
        print(f"  shaping       {sh['kind'].upper()} for the first mode at the final pose, {sh['frequency_hz']:.3f} Hz, "
              f"damping ratio {sh['damping_ratio']:.4f}: {len(sh['impulse_times_s'])} impulses, the motion "
              f"{sh['cycle_time_penalty_s'] * 1e3:.2f} ms longer (its cycle-time penalty)")
    print(f"  max |stress|  {summary['max_abs_stress_Pa'] / 1e6:.3f} MPa at {summary['critical_stress_point']}  "
          f"({_use(summary['max_abs_stress_Pa'], c.allowable_stress_Pa)} the allowable "
          f"{c.allowable_stress_Pa / 1e6:g} MPa)")
    print(f"                {_stress_point_words(summary['critical_stress_point'])}")
    if "buckling_margin_min" in summary:
        print(f"  buckling      margin {summary['buckling_margin_min']:+.4f} at {summary['buckling_critical_point']}"
              f" (1 - compressive stress / local buckling stress; >= 0 holds)")
    print("  max |torque|  " + ", ".join(f"joint {k + 1}: {tau:.2f} N m"
                                         for k, tau in enumerate(summary["max_abs_torque_Nm"])))
    print("  frequencies   " + "; ".join(
        f"link {k + 1}: " + ", ".join(f"{f:.1f}" for f in fr) + " Hz"
        for k, fr in enumerate(summary["frequencies_hz"]) if len(fr))      # a rigid link has none
          + "  (clamped-free modes, then static shapes' Ritz values)")
    print("  coordinates   " + ", ".join(f"link {k + 1}: {n}" for k, n in enumerate(summary["coordinates_per_link"]))
          + "  (normal modes plus static shapes, links.*.basis)")
    print(f"  simulated in {summary['wall_s']:.2f} s: the equations of motion were evaluated "
          f"{summary['rhs_evaluations']} times for {summary['n_time_points']} output time points")


def _settling_text(summary, c) -> str:
    """The post-motion window in words: the peak during the motion, the residual amplitude, the settling time."""
    window = f"after T + {c.settle_time_s:g} s" if c.settle_time_s > 0 else "after the motion"
    residual = summary["residual_amplitude_m"]
    text = (f"  settling      peak {summary['max_deviation_in_motion_m'] * 1e3:.4f} mm during the motion; residual "
            + ("(no sample)" if residual is None else f"{residual * 1e3:.4f} mm") + f" {window} (simulated "
            f"{summary['post_motion_window_s']:.4g} s after T)")
    if "settling_time_s" in summary:
        ts = summary["settling_time_s"]
        tol = summary["settle_tolerance_m"] * 1e3
        text += ("\n                " + (f"settles within {tol:g} mm {ts:.4f} s after T" if ts is not None else
                                         f"not settled within {tol:g} mm in the simulated window"))
        if c.settling:
            text += f" (required: {c.settle_time_s:g} s)"
    return text


def _basis_check_text(check: dict) -> str:
    """The advisor's report (om_flexarm.case.basis_check) in words."""
    lines = ["basis check (root clamped, own and tip body's weight across the link; reduced basis vs full FE):"]
    for r in check["static"]:
        lines.append(f"  link {r['link']} ({r['coordinates']} coordinates), {r['load']}: tip deflection "
                     f"{r['basis_tip_deflection_m'] * 1e3:.5f} mm vs {r['fe_tip_deflection_m'] * 1e3:.5f} mm "
                     f"({100 * r['deflection_error']:.3f} % off), tip rotation {r['basis_tip_rotation_rad']:.4e} vs "
                     f"{r['fe_tip_rotation_rad']:.4e} rad ({100 * r['rotation_error']:.3f} % off)")
    lines.append(f"  one more mode per family: max deviation {check['one_more_mode_max_deviation_m'] * 1e3:.4f} mm "
                 f"({100 * check['deviation_change']:.3f} % change), max stress "
                 f"{check['one_more_mode_max_stress_Pa'] / 1e6:.3f} MPa ({100 * check['stress_change']:.3f} % change)")
    return "\n".join(lines)


ERRORS = (CaseError, SimulationError, ModelLimitError, RecorderExistsError, RecordingPathError, RecordingError,
          UsageError, OSError)
MAX_MESSAGE = 400      # characters of an error line (a huge repr is cut)


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C (exit status 143 instead of 130)."""


def _on_sigterm(signum, frame):
    raise Terminated()


def one_line(message) -> str:
    text = " ".join(str(message).split())
    return text if len(text) <= MAX_MESSAGE else text[:MAX_MESSAGE - 3] + "..."


def _recording_state(path) -> str:
    """What a recording file holds, read without the recorder (it may be mid-run)."""
    path = Path(path)
    if not path.is_file():
        return f"{path} was not created"
    try:
        with contextlib.closing(sqlite3.connect(path.resolve().as_uri() + "?mode=ro", uri=True, timeout=2)) as db:
            n = db.execute("SELECT COUNT(*) FROM driver_iterations").fetchone()[0]
            final = db.execute("SELECT COUNT(*) FROM problem_cases").fetchone()[0]
    except sqlite3.Error:
        return f"{path} holds no recorded case"
    return f"{path} holds {n} driver case{'s' if n != 1 else ''}" + ("" if final else " (no final case)")


def _interrupted(args, exc) -> str:
    what = "SIGTERM" if isinstance(exc, Terminated) else "SIGINT"
    line = f"om-flexarm: interrupted ({what})"
    if getattr(args, "record", None):
        line += f"; the recording {_recording_state(args.record)}"
    elif getattr(args, "record_dir", None):
        line += f"; the finished runs' recordings are in {args.record_dir}"
    elif args.command in ("optimize", "table1"):
        line += "; nothing was recorded (no --record)" if args.command == "optimize" else \
            "; nothing was kept (no --record-dir)"
    return line


def _show_warning(message, category, filename, lineno, file=None, line=None):
    print(f"om-flexarm: warning: {one_line(message)}", file=sys.stderr)


def main(argv=None) -> int:
    """The command line.  Every failure is one line on stderr and exit status 2; Ctrl-C (SIGINT) and SIGTERM
    are one line saying what the recording holds, and exit status 130 and 143."""
    args = build_parser().parse_args(argv)
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main_thread else None
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            return _dispatch(args)
    except ERRORS as exc:
        print(f"om-flexarm: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(_interrupted(args, exc), file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


def _dispatch(args) -> int:
    if args.command == "simulate":
        return cmd_simulate(args)
    if args.command == "case-reference":
        print(case_reference_markdown())
        return 0
    if args.command == "optimize":
        return cmd_optimize(args)
    if args.command == "table1":
        return cmd_table1(args)
    if args.command == "plot":
        return cmd_plot(args)
    if args.command == "animate":
        return cmd_animate(args)
    if args.command == "sweep":
        return run_sweep(args)
    return 1


if __name__ == "__main__":
    sys.exit(main())
