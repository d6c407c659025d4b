"""Every result number the docs quote, from the commands that print it: docs/numbers.json.

    python studies/doc_numbers.py                      # run every source, write docs/numbers.json (minutes)
    python studies/doc_numbers.py --only main,recorded # only these sources (or keys: main.weight_N), merged in
    python studies/doc_numbers.py --update-docs        # also rewrite every tagged number in the docs
    python studies/doc_numbers.py --update-docs --no-run   # rewrite the docs from docs/numbers.json as it is
    python studies/doc_numbers.py --no-slow            # all but the spatial optimisations (minutes each)
    python studies/doc_numbers.py --list               # the sources, their commands and keys

A source is one command (an `om-flexarm` run, as a user types it) whose output gives one or more numbers;
each entry of docs/numbers.json holds its value, its unit and the exact command that produced it, and the
file's header lists every command.  In the docs a quoted number carries a tag right after it,

    weight 16.87<!-- n:main.weight_N:.2f --> N

(an HTML comment: invisible in rendered markdown), naming its key and its format.  Where a comment cannot
go (inline code, the command line's help texts in om_flexarm/cli.py) a pattern in PATTERNS below names the
number instead.  `--update-docs` rewrites both from docs/numbers.json; tests/test_doc_numbers.py checks that
every tag and pattern resolves and agrees, recomputes the cheap sources, and lints the result docs for
numbers of the kinds that drift (weights, iterations, times, diameters) left untagged.

Times: `*_cpu_s` is the CPU time (user + system) of the command's process, which is what it takes on an
idle machine (every command here is single-threaded); `*_wall_s` the wall time on the machine that ran the
generator, shared or not (the header records its load average).
"""
from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import re
import resource
import shlex
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
NUMBERS = ROOT / "docs" / "numbers.json"
GENERATOR = "python studies/doc_numbers.py"

# A tag: the number right before it, then <!-- n:KEY:FORMAT -->.  The number is the longest run of
# characters that may belong to a formatted value (sign, digits, point, exponent; letters, '-' and '_'
# for a name such as L1E2N1-a135).
INLINE_CODE = r"`[^`\n]*(?:\n[^`\n]*)?`"      # markdown inline code (it may wrap once)
TAG = re.compile(r"(?P<text>[+-]?[\w.+-]*?[\w.])<!-- n:(?P<key>[A-Za-z0-9_.]+):(?P<fmt>[^ >]*) -->")


@dataclass
class Source:
    """One command and the numbers it gives: run() -> {key: value}."""
    name: str
    command: str                                  # as documented; 'python' is this interpreter when run
    keys: dict[str, tuple[str, str]]              # key -> (unit, what it is)
    run: Callable[["Source"], dict]
    slow: bool = False                            # minutes (the spatial optimisations)
    needs: tuple[str, ...] = ()                   # sources whose numbers it uses (run first)
    resolved: str = ""                            # the command as run, when it depends on other numbers


@dataclass
class Pattern:
    """A number where a tag cannot go: the one group of `regex` in `path` is `key` formatted by `fmt`."""
    path: str
    regex: str
    key: str
    fmt: str
    count: int = 1                                # how many times it must match


def fmt_value(value, fmt: str) -> str:
    if fmt == "s" or isinstance(value, str):
        return str(value)
    if fmt == "d":
        return str(int(value))
    return format(value, fmt)


# ---------------------------------------------------------------------------------------------- running
def run_command(command: str, cwd: Path | None = None, env: dict | None = None,
                any_status: bool = False) -> tuple[str, float, float]:
    """Run a documented command; stdout, wall time and CPU time (user + system) of its processes.  A non-zero
    exit status is an error unless any_status (optimize's documented statuses for a result that did not
    converge or is infeasible: its JSON still says what it found)."""
    argv = shlex.split(command)
    if argv and argv[0] == "python":
        argv[0] = sys.executable
    full_env = dict(os.environ)
    full_env["PYTHONPATH"] = str(ROOT) + (os.pathsep + full_env["PYTHONPATH"] if full_env.get("PYTHONPATH") else "")
    full_env.update(env or {})
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    run = subprocess.run(argv, cwd=cwd or ROOT, env=full_env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if run.returncode and not (any_status and run.stdout.strip()):
        raise RuntimeError(f"{command}: exit status {run.returncode}\n{run.stderr[-2000:]}")
    return run.stdout, wall, cpu


def optimize_json(command: str, **kw) -> tuple[dict, float, float]:
    out, wall, cpu = run_command(command, any_status=True, **kw)
    return json.loads(out), wall, cpu


def _design(prefix: str, labels, values) -> dict:
    return {f"{prefix}.{label}_mm": float(v) for label, v in zip(labels, values)}


def optimum_numbers(prefix: str, out: dict, wall: float, cpu: float) -> dict:
    """The numbers of an `optimize --json` result, under prefix."""
    vals = {f"{prefix}.weight_N": out["weight_N"], f"{prefix}.iterations": out["iterations"],
            f"{prefix}.model_evaluations": out["model_evaluations"], f"{prefix}.simulations": out["simulations"],
            f"{prefix}.max_deviation_mm": out["max_deviation_m"] * 1e3,
            f"{prefix}.fine_n_time_points": out["fine_n_time_points"],
            f"{prefix}.fine_max_deviation_mm": out["fine_max_deviation_m"] * 1e3,
            f"{prefix}.fine_constraint_min": out["fine_constraint_min"],
            f"{prefix}.max_stress_MPa": out["max_abs_stress_Pa"] * 1e-6,
            f"{prefix}.critical_stress_point": out["critical_stress_point"],
            f"{prefix}.rho_final": out["rho_history"][-1] if out.get("rho_history") else None,
            f"{prefix}.wall_s": wall, f"{prefix}.cpu_s": cpu, f"{prefix}.success": bool(out["success"])}
    vals.update(_design(prefix, out["design_labels"], out["diameters_mm"]))
    return vals


OPT_KEYS = {"weight_N": ("N", "optimum weight"), "iterations": ("", "SLSQP iterations"),
            "model_evaluations": ("", "model evaluations"), "simulations": ("", "simulations"),
            "max_deviation_mm": ("mm", "max deviation on the case's grid"),
            "fine_n_time_points": ("", "points of the fine-grid check"),
            "fine_max_deviation_mm": ("mm", "max deviation of the fine-grid check"),
            "fine_constraint_min": ("", "smallest constraint of the fine-grid check"),
            "max_stress_MPa": ("MPa", "max |stress| (von Mises for a spatial case)"),
            "critical_stress_point": ("", "the most stressed point"),
            "rho_final": ("", "the final KS factor (ks-adaptive)"),
            "wall_s": ("s", "wall time of the command"), "cpu_s": ("s", "CPU time of the command (an idle machine)"),
            "success": ("", "converged and feasible")}


def opt_keys(prefix: str, labels=("D11", "D12", "D21", "D22")) -> dict:
    keys = {f"{prefix}.{k}": v for k, v in OPT_KEYS.items()}
    keys.update({f"{prefix}.{label}_mm": ("mm", f"optimum {label}") for label in labels})
    return keys


def optimize_source(name: str, command: str, labels=("D11", "D12", "D21", "D22"), slow=False,
                    extra: Callable[[dict], dict] | None = None, extra_keys: dict | None = None) -> Source:
    def run(src: Source) -> dict:
        out, wall, cpu = optimize_json(src.command)
        vals = optimum_numbers(src.name, out, wall, cpu)
        if extra:
            vals.update(extra(out))
        return vals
    keys = opt_keys(name, labels)
    keys.update(extra_keys or {})
    return Source(name, command, keys, run, slow=slow)


# ---- sources with more than one command
def _compile(src: Source) -> dict:
    command = src.command[src.command.index("python "):]   # the NUMBA_CACHE_DIR=... prefix is set below
    with tempfile.TemporaryDirectory() as cache:
        _, cold_wall, cold_cpu = run_command(command, env={"NUMBA_CACHE_DIR": cache})
        _, warm_wall, warm_cpu = run_command(command, env={"NUMBA_CACHE_DIR": cache})
    return {"compile.cold_cpu_s": cold_cpu, "compile.cold_wall_s": cold_wall, "compile.warm_cpu_s": warm_cpu,
            "compile.extra_cpu_s": cold_cpu - warm_cpu}


def _table1(src: Source) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        command = src.command.replace("$TMP", tmp)
        out, wall, cpu = run_command(command)
    return {"table1.wall_s": wall, "table1.cpu_s": cpu}


RECORDED_PRINT = re.compile(r"(?P<n>\d+) evaluations; weight (?P<w0>[\d.]+) N -> (?P<w1>[\d.]+) N")


def _recorded(src: Source) -> dict:
    """The recorded-cases example: the recording, then the doc's own Python block run on it."""
    record_cmd, _ = src.command.split(" && ", 1)
    block = re.findall(r"```python\n(.*?)```", (ROOT / "docs" / "recorded-cases.md").read_text(), flags=re.S)[0]
    with tempfile.TemporaryDirectory() as tmp:
        (Path(tmp) / "cases").mkdir()
        case = ROOT / "cases" / "two_link_deploy.toml"
        (Path(tmp) / "cases" / case.name).write_text(case.read_text())
        _, wall, cpu = run_command(record_cmd, cwd=Path(tmp))
        run = subprocess.run([sys.executable, "-c", block], cwd=tmp, capture_output=True, text=True,
                             env={**os.environ, "PYTHONPATH": str(ROOT)})
        if run.returncode:
            raise RuntimeError(f"docs/recorded-cases.md's example: {run.stderr[-2000:]}")
    text = run.stdout
    m = RECORDED_PRINT.search(text)
    d = re.search(r"diameters \(mm\): \[([^\]]*)\]", text)
    dev = re.search(r"max deviation ([\d.]+) mm", text)
    if not (m and d and dev):
        raise RuntimeError(f"docs/recorded-cases.md's example printed something else:\n{text}")
    vals = {"recorded.evaluations": int(m["n"]), "recorded.first_weight_N": float(m["w0"]),
            "recorded.last_weight_N": float(m["w1"]), "recorded.max_deviation_mm": float(dev[1]),
            "recorded.wall_s": wall, "recorded.cpu_s": cpu}
    vals.update(_design("recorded", ("D11", "D12", "D21", "D22"), [float(x) for x in d[1].split()]))
    return vals


def _initial(case_file: str, prefix: str) -> Callable[[Source], dict]:
    def run(src: Source) -> dict:
        out, _, _ = optimize_json(src.command)
        return {f"{prefix}.weight_N": out["weight_N"], f"{prefix}.max_deviation_mm": out["max_deviation_m"] * 1e3}
    return run


def _at_optimum(case_file: str, prefix: str, of: str, variants: dict) -> Callable[[Source], dict]:
    """The optimum of source `of` re-simulated (its full-precision diameters): where its peaks are; the same
    design rounded to 0.01 mm (the figures' design); the same design in model variants (overrides)."""
    def run(src: Source) -> dict:
        import numpy as np
        import om_flexarm as fa
        numbers = load_numbers()["numbers"]
        case = fa.load_case(ROOT / case_file)
        D = np.array([numbers[f"{of}.{label}_mm"]["value"] for label in case.design_labels]) * 1e-3
        r = fa.simulate(case, D)
        k = int(np.argmax(r.deviation_m))
        vec = (r.end_effector_m[k] - r.rigid_end_effector_m[k]) * 1e3
        limit = case.constraints.max_deviation_m
        vals = {f"{prefix}.weight_N": float(r.weight_N), f"{prefix}.max_deviation_mm": float(r.deviation_m[k] * 1e3),
                f"{prefix}.t_max_deviation_s": float(r.t_s[k]), f"{prefix}.sag_mm": float(r.deviation_m[0] * 1e3),
                f"{prefix}.in_plane_mm": float(np.hypot(vec[0], vec[1])), f"{prefix}.below_mm": float(-vec[2]),
                f"{prefix}.max_stress_MPa": float(np.abs(r.stress_Pa).max() * 1e-6)}
        for axis, v in zip("xyz", vec):
            vals[f"{prefix}.deviation_{axis}_mm"] = float(v)
        rounded = fa.simulate(case, np.round(D * 1e3, 2) * 1e-3)
        k = int(np.argmax(rounded.deviation_m))
        i, j = np.unravel_index(int(np.argmax(np.abs(rounded.stress_Pa))), rounded.stress_Pa.shape)
        s_max = float(np.abs(rounded.stress_Pa[i, j]))
        vals.update({f"{prefix}.rounded_deviation_g": float(1 - rounded.deviation_m[k] / limit),
                     f"{prefix}.rounded_t_max_deviation_s": float(rounded.t_s[k]),
                     f"{prefix}.rounded_stress_g": 1 - s_max / case.constraints.allowable_stress_Pa,
                     f"{prefix}.rounded_max_stress_MPa": s_max * 1e-6,
                     f"{prefix}.rounded_t_max_stress_s": float(rounded.t_s[i]),
                     f"{prefix}.rounded_critical_stress_point": case.stress_labels[j]})
        for name, overrides in variants.items():
            variant = fa.load_case(ROOT / case_file, overrides)
            vals[f"{prefix}.{name}_max_deviation_mm"] = float(fa.simulate(variant, D).deviation_m.max() * 1e3)
        return vals
    return run


def _animate(src: Source) -> dict:
    """animate of the SCARA optimum (its diameters rounded as the docs print them), with and without --gif."""
    numbers = load_numbers()["numbers"]
    diameters = ",".join(fmt_value(numbers[f"scara.{label}_mm"]["value"], ".2f") for label in SPATIAL_D)
    vals = {}
    with tempfile.TemporaryDirectory() as tmp:
        for suffix, extra in (("gif", " --gif"), ("plain", "")):
            command = src.command.replace("$D", diameters).replace("$TMP", f"{tmp}/{suffix}").replace(" --gif", extra)
            command = command.split("  ")[0]
            _, wall, cpu = run_command(command)
            vals[f"scara_animate.{suffix}_wall_s"], vals[f"scara_animate.{suffix}_cpu_s"] = wall, cpu
            if suffix == "gif":
                src.resolved = command.replace(tmp, "$TMP")
                gifs = list(Path(tmp, suffix).glob("*.gif"))
                vals["scara_animate.gif_MB"] = gifs[0].stat().st_size / 1e6 if gifs else None
    return vals


AT_OPT_KEYS = {"weight_N": ("N", "weight of the optimum's diameters"),
               "max_deviation_mm": ("mm", "max deviation, simulated at the optimum"),
               "t_max_deviation_s": ("s", "instant of the max deviation"),
               "sag_mm": ("mm", "deviation at t = 0 (the static sag)"),
               "max_stress_MPa": ("MPa", "max von Mises stress"),
               "deviation_x_mm": ("mm", "deviation vector at the peak, x"),
               "deviation_y_mm": ("mm", "deviation vector at the peak, y"),
               "deviation_z_mm": ("mm", "deviation vector at the peak, z"),
               "in_plane_mm": ("mm", "the deviation vector's x-y part at the peak"),
               "below_mm": ("mm", "how far the end effector is below the rigid one at the peak (-z)"),
               "rounded_deviation_g": ("", "deviation margin 1 - delta/delta_max, the design rounded to 0.01 mm"),
               "rounded_t_max_deviation_s": ("s", "instant of the max deviation, rounded design"),
               "rounded_stress_g": ("", "smallest stress margin 1 - s/s_allow, rounded design"),
               "rounded_max_stress_MPa": ("MPa", "max von Mises stress, rounded design"),
               "rounded_t_max_stress_s": ("s", "instant of the max stress, rounded design"),
               "rounded_critical_stress_point": ("", "the most stressed point, rounded design")}
SCARA_VARIANTS = {"no_gravity": ["model.gravity_m_s2=[0.0,0.0,0.0]"], "no_torsion": ["links.*.torsion_modes=0"]}
ART_VARIANTS = {"no_torsion": ["links.*.torsion_modes=0"],
                "no_torsion_no_y": ["links.*.torsion_modes=0", "links.*.bending_y_modes=0"]}


def _variant_keys(prefix: str, variants: dict) -> dict:
    return {f"{prefix}.{name}_max_deviation_mm": ("mm", "max deviation of the optimum with " + " ".join(o))
            for name, o in variants.items()}

PAPER = "cases/two_link_deploy.toml"
SCARA_GIVEN = ("python -m om_flexarm optimize cases/scara_pick.toml --set 'links.2.section=\"given\"' "
               "--set 'links.2.outer_diameters_m=[]' --set links.2.area_m2=0.0004523893421169303 "
               "--set links.2.Iy_m4=7.419185210717655e-08 --set links.2.Iz_m4=7.419185210717655e-08 "
               "--set links.2.J_m4=1.483837042143531e-07 --set links.2.torsion_shear_radius_m=0.02 "
               "--set 'links.2.stress_points_m=[[0.02,0.0],[0.0,0.02],[-0.02,0.0],[0.0,-0.02]]' --json --quiet")
SPATIAL_D = ("D11", "D12", "D21", "D22")
ART_D = ("D11", "D12", "D21", "D22", "D31", "D32")


BUILDABLE_RESULTS = "benchmarks/buildable_results.json"
BUILDABLE_RUNS = ("pick_fd", "pick_exact", "buildable_fd", "buildable_exact")
BUILDABLE_DESIGN = ("D11", "D12", "D21", "D22", "t11", "t12", "t21", "t22")


def _buildable_design_numbers(prefix: str, r: dict) -> dict:
    """One design of the buildable benchmark: weights, iterations, walls, margins, the drives."""
    vals = {f"{prefix}.weight_N": r["weight_N"], f"{prefix}.objective_N": r.get("objective_N", r["weight_N"]),
            f"{prefix}.iterations": r["iterations"], f"{prefix}.fine_constraint_min": r["fine_constraint_min"],
            f"{prefix}.buckling_margin_min": r.get("buckling_margin_min"),
            f"{prefix}.fatigue_life_h": r.get("fatigue_life_h")}
    vals.update(_design(prefix, r["design_labels"], r["diameters_mm"]))
    for d in r.get("drives") or ():
        j = f"{prefix}.drive{d['joint']}"
        vals.update({f"{j}_name": d["name"], f"{j}_rated_Nm": d["rated_torque_Nm"], f"{j}_mass_kg": d["mass_kg"],
                     f"{j}_peak_Nm": d["peak_torque_Nm"], f"{j}_speed_rad_s": d["max_speed_rad_s"],
                     f"{j}_peak_used_Nm": d["peak_torque_used"], f"{j}_rms_used_Nm": d["rms_torque_used"],
                     f"{j}_speed_used_rad_s": d["peak_speed_used_rad_s"],
                     f"{j}_line_used": d.get("torque_speed_used")})
    return vals


BUILDABLE_DESIGN_KEYS = {"weight_N": ("N", "links' weight"), "objective_N": ("N", "objective (moving mass: links "
                                                                              "and drives)"),
                         "iterations": ("", "SLSQP iterations"), "fine_constraint_min": ("", "fine-grid margin"),
                         "buckling_margin_min": ("", "local buckling margin (fine grid)"),
                         "fatigue_life_h": ("h", "fatigue life over the duty")}
BUILDABLE_DRIVE_KEYS = {"name": ("", "unit"), "rated_Nm": ("N m", "rated torque"), "mass_kg": ("kg", "mass"),
                        "peak_Nm": ("N m", "peak torque"), "speed_rad_s": ("rad/s", "no-load speed"),
                        "peak_used_Nm": ("N m", "largest |tau_drive|"), "rms_used_Nm": ("N m", "RMS torque"),
                        "speed_used_rad_s": ("rad/s", "largest speed"),
                        "line_used": ("", "largest |tau|/peak + |speed|/no-load speed")}


def _buildable_keys() -> dict:
    keys = {}
    for run in BUILDABLE_RUNS:
        keys[f"buildable.{run}.cpu_s"] = ("s", f"{run}: CPU time")
        keys[f"buildable.{run}.wall_s"] = ("s", f"{run}: wall time (a shared machine)")
        for prefix, what in ((f"buildable.{run}", f"{run}"), (f"buildable.{run}.law", f"{run}, continuous drives")):
            keys.update({f"{prefix}.{k}": (u, f"{what}: {w}") for k, (u, w) in BUILDABLE_DESIGN_KEYS.items()})
            keys.update({f"{prefix}.{label}_mm": ("mm", f"{what}: {label}") for label in BUILDABLE_DESIGN})
            keys.update({f"{prefix}.drive{j}_{k}": (u, f"{what}: joint {j} drive's {w}") for j in (1, 2)
                         for k, (u, w) in BUILDABLE_DRIVE_KEYS.items()})
    return keys


def _buildable(src: Source) -> dict:
    """The numbers of benchmarks/buildable_results.json (written by benchmarks/buildable_bench.py, one run of
    its four optimisations; this reads it, it does not run them)."""
    data = json.loads((ROOT / BUILDABLE_RESULTS).read_text())
    vals = {}
    for name in (n for n in BUILDABLE_RUNS if n in data["runs"]):
        entry = data["runs"][name]
        prefix = f"buildable.{name}"
        vals.update({f"{prefix}.cpu_s": entry["cpu_s"], f"{prefix}.wall_s": entry["wall_s"]})
        vals.update(_buildable_design_numbers(prefix, entry["result"]))
        if entry["result"].get("continuous_design"):
            vals.update(_buildable_design_numbers(f"{prefix}.law", entry["result"]["continuous_design"]))
    return {k: v for k, v in vals.items() if v is not None}


def _mcc_extra(out: dict) -> dict:
    return {"mcc.fine_excess_um": (out["fine_max_deviation_m"] - 1e-3) * 1e6}


SOURCES: list[Source] = [
    optimize_source("main", f"python -m om_flexarm optimize {PAPER} --json"),
    Source("compile", f"NUMBA_CACHE_DIR=$(mktemp -d) python -m om_flexarm optimize {PAPER} --json",
           {"compile.cold_cpu_s": ("s", "CPU time with an empty numba cache (compile included)"),
            "compile.cold_wall_s": ("s", "wall time with an empty numba cache"),
            "compile.warm_cpu_s": ("s", "CPU time of the same command again (cache warm)"),
            "compile.extra_cpu_s": ("s", "the compile: cold minus warm CPU time")}, _compile),
    optimize_source("exact", f"python -m om_flexarm optimize {PAPER} --derivatives exact --json"),
    optimize_source("mcc", f"python -m om_flexarm optimize {PAPER} --aggregation mcc --json", extra=_mcc_extra,
                    extra_keys={"mcc.fine_excess_um": ("um", "fine-grid max deviation above the 1 mm limit")}),
    optimize_source("mcc_plain", f"python -m om_flexarm optimize {PAPER} --aggregation mcc --move-limit off --json"),
    optimize_source("critical", f"python -m om_flexarm optimize {PAPER} --aggregation critical-points --json"),
    optimize_source("horizontal_mcc",
                    "python -m om_flexarm optimize cases/two_link_deploy_horizontal.toml --aggregation mcc --json"),
    optimize_source("pick", "python -m om_flexarm optimize cases/two_link_pick_and_place.toml --json --quiet"),
    Source("table1", "python -m om_flexarm table1 --json --quiet --doc $TMP/reproduction.md "
                     "--figures-dir $TMP/figures --record-dir $TMP/recordings",
           {"table1.wall_s": ("s", "wall time of table1 (report and figures to a temporary folder)"),
            "table1.cpu_s": ("s", "CPU time of table1")}, _table1),
    Source("recorded", f"python -m om_flexarm optimize {PAPER} --aggregation ks-adaptive --record design.sql "
                       "--overwrite && python -c \"$(the Python block of docs/recorded-cases.md)\"",
           {"recorded.evaluations": ("", "driver cases of the recording"),
            "recorded.first_weight_N": ("N", "weight of the first driver case"),
            "recorded.last_weight_N": ("N", "weight of the last driver case"),
            "recorded.max_deviation_mm": ("mm", "max deviation of the final case"),
            "recorded.wall_s": ("s", "wall time of the recorded optimisation"),
            "recorded.cpu_s": ("s", "CPU time of the recorded optimisation"),
            **{f"recorded.{label}_mm": ("mm", f"{label} of the last driver case") for label in SPATIAL_D}},
           _recorded),
    optimize_source("scara", "python -m om_flexarm optimize cases/scara_pick.toml --json --quiet", SPATIAL_D, slow=True),
    Source("scara_initial", "python -m om_flexarm simulate cases/scara_pick.toml --json",
           {"scara_initial.weight_N": ("N", "weight of the initial design"),
            "scara_initial.max_deviation_mm": ("mm", "max deviation of the initial design")},
           _initial("cases/scara_pick.toml", "scara_initial")),
    Source("scara_at_optimum", f"{GENERATOR} --only scara_at_optimum  (om_flexarm.simulate at scara.D*_mm)",
           {**{f"scara_at_optimum.{k}": v for k, v in AT_OPT_KEYS.items()},
            **_variant_keys("scara_at_optimum", SCARA_VARIANTS)},
           _at_optimum("cases/scara_pick.toml", "scara_at_optimum", "scara", SCARA_VARIANTS), needs=("scara",)),
    optimize_source("articulated", "python -m om_flexarm optimize cases/articulated_3dof.toml --json --quiet", ART_D,
                    slow=True),
    Source("articulated_initial", "python -m om_flexarm simulate cases/articulated_3dof.toml --json",
           {"articulated_initial.weight_N": ("N", "weight of the initial design"),
            "articulated_initial.max_deviation_mm": ("mm", "max deviation of the initial design")},
           _initial("cases/articulated_3dof.toml", "articulated_initial")),
    Source("articulated_at_optimum", f"{GENERATOR} --only articulated_at_optimum  (om_flexarm.simulate at "
                                     "articulated.D*_mm)",
           {**{f"articulated_at_optimum.{k}": v for k, v in AT_OPT_KEYS.items()},
            **_variant_keys("articulated_at_optimum", ART_VARIANTS)},
           _at_optimum("cases/articulated_3dof.toml", "articulated_at_optimum", "articulated", ART_VARIANTS),
           needs=("articulated",)),
    Source("scara_animate", "python -m om_flexarm animate cases/scara_pick.toml --diameters-mm $D --gif "
                            "--out-dir $TMP",              # and without --gif; $D: scara.D*_mm as printed
           {"scara_animate.gif_wall_s": ("s", "wall time of animate --gif"),
            "scara_animate.gif_cpu_s": ("s", "CPU time of animate --gif"),
            "scara_animate.plain_wall_s": ("s", "wall time of animate without --gif"),
            "scara_animate.plain_cpu_s": ("s", "CPU time of animate without --gif"),
            "scara_animate.gif_MB": ("MB", "size of the GIF")}, _animate, slow=True, needs=("scara",)),
    optimize_source("scara_given", SCARA_GIVEN, ("D11", "D12"), slow=True),
    optimize_source("scara_free", "python -m om_flexarm optimize cases/scara_pick.toml --set 'design.wall=\"free\"' "
                                  "--set 'links.*.basis=\"clamped-free\"' "
                                  "--json --quiet", SPATIAL_D + ("t11", "t12", "t21", "t22"), slow=True),
    Source("buildable", f"python benchmarks/buildable_bench.py  (read from {BUILDABLE_RESULTS})",
           _buildable_keys(), _buildable),
    optimize_source("scara_exact", "python -m om_flexarm optimize cases/scara_pick.toml --derivatives exact "
                                   "--set 'links.*.basis=\"clamped-free\"' --json "
                                   "--quiet", SPATIAL_D, slow=True),
]
BY_NAME = {s.name: s for s in SOURCES}

# Numbers where a tag cannot go.  The one group of each regex is the number.
CLI = "om_flexarm/cli.py"
PATTERNS: list[Pattern] = [
    Pattern(CLI, r"ks-adaptive \(default\): optimum (\d+\.\d+) N", "main.weight_N", ".2f"),
    Pattern(CLI, r"ks-adaptive \(default\): optimum \d+\.\d+ N, ~(\d+) s", "main.cpu_s", ".0f"),
    Pattern(CLI, r"exact gradients: the same (\d+\.\d+) N", "exact.weight_N", ".2f"),
    Pattern(CLI, r"it reaches (\d+\.\d+) N in about \d+ iterations", "mcc.weight_N", ".2f"),
    Pattern(CLI, r"it reaches \d+\.\d+ N in about (\d+) iterations", "mcc.iterations", "d"),
    Pattern(CLI, r"stops at a kink at (\d+\.\d+) N", "mcc_plain.weight_N", ".2f"),
    Pattern(CLI, r"horizontal-plane case it converges in about (\d+)", "horizontal_mcc.iterations", "d"),
    Pattern(CLI, r"ks-adaptive and critical-points reach (\d+\.\d+) and", "main.weight_N", ".2f"),
    Pattern(CLI, r"ks-adaptive and critical-points reach \d+\.\d+ and (\d+\.\d+) N", "critical.weight_N", ".2f"),
    Pattern(CLI, r"docs/figures/reproduction/ \(~(\d+) s\)", "table1.cpu_s", ".0f"),
    Pattern(CLI, r"minimum weight, ks-adaptive \(~(\d+) s\)", "main.cpu_s", ".0f"),
    Pattern(CLI, r"the paper's Table 1 \(~(\d+) s\)", "table1.cpu_s", ".0f"),
    Pattern("README.md", r"e\.g\. `fig3_stress_([\w-]+)\.png`", "main.critical_stress_point", "s"),
    *[Pattern("docs/spatial.md", r"animate cases/scara_pick\.toml --diameters-mm "
              + ",".join(r"(\d+\.\d+)" if j == i else r"\d+\.\d+" for j in range(4)), f"scara.{label}_mm", ".2f")
      for i, label in enumerate(SPATIAL_D)],
    *[Pattern("docs/spatial.md", r"animate cases/articulated_3dof\.toml --diameters-mm "
              + ",".join(r"(\d+\.\d+)" if j == i else r"\d+\.\d+" for j in range(6)), f"articulated.{label}_mm",
              ".2f") for i, label in enumerate(ART_D)],
    Pattern("docs/recorded-cases.md", r"It prints `(\d+) evaluations;", "recorded.evaluations", "d"),
    Pattern("docs/recorded-cases.md", r"evaluations; weight (\d+\.\d+) N ->", "recorded.first_weight_N", ".3f"),
    Pattern("docs/recorded-cases.md", r"evaluations; weight \d+\.\d+ N -> (\d+\.\d+) N`", "recorded.last_weight_N",
            ".3f"),
    Pattern("docs/recorded-cases.md", r"`max deviation (\d+\.\d+) mm`", "recorded.max_deviation_mm", ".4f"),
]


# ---------------------------------------------------------------------------------------------- the file
def load_numbers(path: Path = NUMBERS) -> dict:
    if path.exists():
        return json.loads(path.read_text())
    return {"header": {}, "numbers": {}}


def _load() -> str:
    try:
        return "load average " + ", ".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:
        return "load average unknown"


def write_numbers(data: dict, path: Path = NUMBERS) -> None:
    data["header"] = {
        "written_by": GENERATOR + " (--only SOURCE,... to refresh some; --update-docs to rewrite the docs' tags)",
        "what": "every result number the docs quote; value, unit and the command that printed it. "
                "*_cpu_s: CPU time of the command's processes (its time on an idle machine); *_wall_s: wall "
                "time on the machine below. Docs tag each number: VALUE<!-- n:KEY:FORMAT -->",
        "machine": data.get("header", {}).get("machine", {}),
        "commands": {s.name: s.command for s in SOURCES},
    }
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=False, allow_nan=False) + "\n")   # standard JSON
    tmp.replace(path)


def select(only: str | None, slow: bool) -> list[Source]:
    if not only:
        return [s for s in SOURCES if slow or not (s.slow or any(BY_NAME[n].slow for n in s.needs))]
    names = []
    for item in only.split(","):
        item = item.strip()
        name = item if item in BY_NAME else item.split(".", 1)[0]
        if name not in BY_NAME:
            raise SystemExit(f"--only: {item!r} is neither a source nor a key; sources: {', '.join(BY_NAME)}")
        names.append(name)
    return [s for s in SOURCES if s.name in names]


def run_sources(sources: list[Source]) -> dict:
    for i, src in enumerate(sources, 1):
        print(f"[{i}/{len(sources)}] {src.name}: {src.command}", flush=True)
        t0 = time.perf_counter()
        values = src.run(src)
        data = load_numbers()                     # again: another run may have written meanwhile
        numbers = data.setdefault("numbers", {})
        machine = data.setdefault("header", {}).setdefault("machine", {})
        for key in [k for k in numbers if k.startswith(src.name + ".") and k not in values]:
            del numbers[key]                      # a number the source no longer gives
        for key, value in values.items():
            unit, what = src.keys.get(key, ("", ""))
            numbers[key] = {"value": value, "unit": unit, "what": what, "command": src.resolved or src.command}
        machine[src.name] = (f"{_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M} UTC, {os.cpu_count()} cores, "
                             f"{_load()}")
        print(f"    {len(values)} numbers in {time.perf_counter() - t0:.0f} s: "
              + ", ".join(f"{k.split('.', 1)[1]}={_short(v)}" for k, v in list(values.items())[:8]), flush=True)
        data["numbers"] = dict(sorted(numbers.items()))
        write_numbers(data)                       # after every source: an interrupted run keeps what it has
    return load_numbers()


def _short(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


# ---------------------------------------------------------------------------------------------- the docs
def tracked_docs() -> list[Path]:
    """Every markdown file of the repository (git's list when there is one)."""
    try:
        out = subprocess.run(["git", "ls-files", "*.md"], cwd=ROOT, capture_output=True, text=True, check=True)
        files = [ROOT / p for p in out.stdout.split()]
    except (OSError, subprocess.CalledProcessError):
        files = sorted(ROOT.glob("*.md")) + sorted((ROOT / "docs").glob("*.md"))
    return [p for p in files if p.exists()]


def tags_of(text: str):
    """(match, key, fmt) for every tag of a text (not in inline code, where a comment would show)."""
    return [(m, m["key"], m["fmt"]) for m in TAG.finditer(_blank(text, INLINE_CODE))]


def check_text(text: str, numbers: dict, where: str) -> list[str]:
    """Disagreements between a text's tags and numbers.json, one line each."""
    problems = []
    tags = tags_of(text)
    starts = {m.start("key") - len("<!-- n:") for m, _, _ in tags}
    for m in re.finditer(r"<!-- n:", _blank(text, INLINE_CODE)):
        if m.start() not in starts:
            line = text.count("\n", 0, m.start()) + 1
            problems.append(f"{where}:{line}: a malformed tag (VALUE<!-- n:KEY:FORMAT --> right after the number)")
    for m, key, fmt in tags:
        line = text.count("\n", 0, m.start()) + 1
        if key not in numbers:
            problems.append(f"{where}:{line}: tag {key!r} is not in docs/numbers.json")
            continue
        want = fmt_value(numbers[key]["value"], fmt)
        got = value_tail(m["text"], fmt)
        if got != want:
            problems.append(f"{where}:{line}: {got!r} tagged {key} but docs/numbers.json gives {want!r}")
    return problems


def check_patterns(numbers: dict) -> list[str]:
    problems = []
    for p in PATTERNS:
        text = (ROOT / p.path).read_text()
        found = re.findall(p.regex, text)
        if len(found) != p.count:
            problems.append(f"{p.path}: pattern {p.regex!r} ({p.key}) matches {len(found)} times, not {p.count}")
            continue
        if p.key not in numbers:
            problems.append(f"{p.path}: pattern key {p.key!r} is not in docs/numbers.json")
            continue
        want = fmt_value(numbers[p.key]["value"], p.fmt)
        for got in found:
            if got != want:
                problems.append(f"{p.path}: {got!r} ({p.key}) but docs/numbers.json gives {want!r}")
    return problems


NUMERIC_TAIL = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?$")


def value_tail(text: str, fmt: str) -> str:
    """The value in a tag's text: all of it for a name (format s), else its trailing number ('x100': '100')."""
    if fmt == "s":
        return text
    m = NUMERIC_TAIL.search(text)
    return m.group(0) if m else ""


def _retag(text: str, numbers: dict) -> str:
    def sub(m):
        key, fmt = m["key"], m["fmt"]
        if key not in numbers:
            return m.group(0)
        tail = value_tail(m["text"], fmt)
        head = m["text"][:len(m["text"]) - len(tail)]
        return f"{head}{fmt_value(numbers[key]['value'], fmt)}<!-- n:{key}:{fmt} -->"
    return TAG.sub(sub, text)


def update_docs(numbers: dict) -> list[Path]:
    changed = []
    for path in tracked_docs():
        text = path.read_text()
        new = _retag(text, numbers)
        if new != text:
            path.write_text(new)
            changed.append(path)
    by_path: dict[str, list[Pattern]] = {}
    for p in PATTERNS:
        by_path.setdefault(p.path, []).append(p)
    for rel, patterns in by_path.items():
        path = ROOT / rel
        text = path.read_text()
        new = text
        for p in patterns:
            if p.key not in numbers:
                continue
            want = fmt_value(numbers[p.key]["value"], p.fmt)
            new = re.sub(p.regex, lambda m: m.group(0)[:m.start(1) - m.start()] + want + m.group(0)[m.end(1) - m.start():],
                         new)
        if new != text:
            path.write_text(new)
            changed.append(path)
    return changed


# ---------------------------------------------------------------------------------------------- the lint
# The docs that quote results: a number of a kind that drifts must carry a tag there, unless it is an input or
# a fact (ALLOWED), or it stands in a region <!-- untagged: REASON --> ... <!-- /untagged --> whose reason names
# the command (or the history) its numbers come from, or in code.
RESULT_DOCS = ("README.md", "docs/recorded-cases.md", "docs/spatial.md", "docs/sensitivities.md", "docs/studies.md")
DRIFTING = re.compile(
    r"(?<![\w.<>=-])(?:[+-]?\d+(?:\.\d+)?(?:-\d+(?:\.\d+)?)? (?:N|mm|s|min)(?![\w/])"          # weights, diameters, times
    r"|\d+ (?:SLSQP )?(?:iterations|evaluations|model evaluations|simulations)\b"     # counts
    r"|in about \d+\b)")
UNTAGGED = re.compile(r"<!-- untagged: (?P<reason>[^>]*?) -->(?P<body>.*?)<!-- /untagged -->", re.S)
# inputs and facts, as they appear (case inputs, bounds, the paper's values, physical constants)
ALLOWED = {
    "README.md": ["its 1 mm limit", "the 1 mm deviation limit"],
    "docs/recorded-cases.md": ["the 50 mm start"],
    "docs/spatial.md": ["(0.4 m, 0.3 m)", "cycloidal in 0.4 s", "cycloidal in\n0.6 s", "50/50/40/40 mm",
                        "60/50/50/40/40/30 mm", "the forearm 3.59 N", "is 0.5 mm)", "(default 0.5 mm",
                        "(default 50 mm)", "1 mm on 0.3-0.5 m", "allowable deviation 1 mm", "design rounded to 0.01 mm",
                        "design\nrounded to 0.01 mm"],
    "docs/sensitivities.md": ["at 50 mm", "from 50 mm"],
    "docs/studies.md": [],
}


def _blank(text: str, pattern: str, flags=0) -> str:
    """text with every match of pattern replaced by spaces (newlines kept, so line numbers stay)."""
    return re.sub(pattern, lambda m: re.sub(r"[^\n]", " ", m.group(0)), text, flags=flags)


def lint_text(text: str, where: str, allowed=()) -> list[str]:
    """Untagged numbers of the drifting kinds in a result doc, one line each."""
    problems = []
    for m in UNTAGGED.finditer(text):
        if not re.search(r"python |om-flexarm |history|input", m["reason"]):
            line = text.count("\n", 0, m.start()) + 1
            problems.append(f"{where}:{line}: untagged region without a command or 'history': {m['reason']!r}")
    body = _blank(text, TAG.pattern)                   # tagged numbers
    body = _blank(body, UNTAGGED.pattern, re.S)
    body = _blank(body, r"```.*?```", re.S)            # code blocks: commands and their inputs
    body = _blank(body, INLINE_CODE)                  # inline code
    body = _blank(body, r"<!--.*?-->", re.S)            # tags and comments
    body = _blank(body, r"\(?\]?\([^)\s]*\.(?:png|gif|md)[^)]*\)")   # links
    for phrase in allowed:
        phrase = phrase.replace("\\n", "\n")
        start = 0
        while (i := text.find(phrase, start)) >= 0:
            body = body[:i] + re.sub(r"[^\n]", " ", phrase) + body[i + len(phrase):]
            start = i + len(phrase)
    for m in DRIFTING.finditer(body):
        line = body.count("\n", 0, m.start()) + 1
        problems.append(f"{where}:{line}: untagged result number {m.group(0)!r} (tag it: docs/numbers.json)")
    return problems


def lint_docs() -> list[str]:
    return [p for rel in RESULT_DOCS for p in lint_text((ROOT / rel).read_text(), rel, ALLOWED.get(rel, ()))]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", help="comma-separated sources (or keys, for their source) to run; the rest kept")
    ap.add_argument("--no-slow", action="store_true", help="skip the spatial optimisations (minutes each)")
    ap.add_argument("--no-run", action="store_true", help="run nothing (with --update-docs: rewrite the docs only)")
    ap.add_argument("--update-docs", action="store_true", help="rewrite every tagged number from docs/numbers.json")
    ap.add_argument("--list", action="store_true", help="the sources, their commands and their keys")
    args = ap.parse_args(argv)
    if args.list:
        for s in SOURCES:
            print(f"{s.name}{' (slow)' if s.slow else ''}: {s.command}\n    " + ", ".join(s.keys))
        return 0
    if not args.no_run:
        sources = select(args.only, slow=not args.no_slow)
        # a source that uses another's numbers runs after it
        names = {s.name for s in sources}
        for s in list(sources):
            for need in s.needs:
                if need not in names and need not in load_numbers()["numbers"] and not any(
                        k.startswith(need + ".") for k in load_numbers()["numbers"]):
                    raise SystemExit(f"{s.name} needs {need}'s numbers: run --only {need},{s.name}")
        data = run_sources(sources)
    else:
        data = load_numbers()
    numbers = data["numbers"]
    if args.update_docs:
        for path in update_docs(numbers):
            print(f"rewrote {path.relative_to(ROOT)}")
    problems = [p for path in tracked_docs() for p in check_text(path.read_text(), numbers, str(path.relative_to(ROOT)))]
    problems += check_patterns(numbers)
    problems += lint_docs()
    for p in problems:
        print(p)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
