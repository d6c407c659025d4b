"""om_flexarm benchmarks: one command, medians of several runs, results.json + docs/performance.md + plots.

    python benchmarks/run.py            # full set (~10-20 min on a 2-core machine)
    python benchmarks/run.py --quick    # fewer repeats and points (~3-5 min)
    python benchmarks/run.py --only sim,scaling   # a subset: sim, compile, scaling, steps, opt, table1, profile, peer,
                                                  # spatial
    python benchmarks/run.py --only spatial       # the paper case (planar and spatial model) and the spatial
                                                  # examples, one simulation each, and the paper case against the 0.2 code (~30 s)

Benchmarks are not tests: nothing here asserts a time.  Every ratio in the report is measured in the same
run.  Wall times are ``time.perf_counter``; the CPU time of this process (``time.process_time``) is reported
beside them because the benchmark machine may be shared (the wall time then includes waiting for a core).
The numba compile is excluded from the simulation timings (a warm-up call) and measured on its own in a
fresh process with an empty ``NUMBA_CACHE_DIR`` (cold compile) and again with the cache filled.

Optional: ``pip install -e .[bench]`` (pyinstrument for the profiles, exudyn for the peer comparison);
the sections needing them are skipped with a note when they are missing.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PAPER_CASE = ROOT / "cases" / "two_link_deploy.toml"
HORIZONTAL_CASE = ROOT / "cases" / "two_link_deploy_horizontal.toml"   # the reading in which plain MCC converges
FAST = ['simulation.integrator="trapezoidal"', "simulation.max_step_s=2.5e-4"]   # the fast setting of 0.1
# the simulation rows are rk4 studies (its step, its cost per right-hand side): rk4 at 0.1 ms unless overridden;
# the schema's default since 0.2 (esdirk4 at 2.5 ms) is benchmarked on its own row and in
# benchmarks/integrator_study.py
RK4 = ['simulation.integrator="rk4"', "simulation.max_step_s=1e-4"]
DEFAULT = ['simulation.integrator="esdirk4"', "simulation.max_step_s=2.5e-3"]
FIG_DIR = ROOT / "docs" / "figures"
sys.path.insert(0, str(HERE))


# ----------------------------------------------------------------------------------------------- helpers
def machine() -> dict:
    import numba
    import scipy
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import openmdao
        om_version = openmdao.__version__
    except ImportError:
        om_version = None
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return dict(nproc=os.cpu_count(), cpu=cpu, platform=platform.platform(), python=platform.python_version(),
                numpy=np.__version__, scipy=scipy.__version__, numba=numba.__version__, openmdao=om_version,
                load_average_at_start=load, date=time.strftime("%Y-%m-%d %H:%M:%S"))


def timed(fn, repeats: int) -> dict:
    """Median wall and process-CPU seconds of ``repeats`` calls of ``fn`` (after one warm-up call)."""
    out = fn()
    walls, cpus = [], []
    for _ in range(repeats):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return dict(median_s=statistics.median(walls), min_s=min(walls), cpu_median_s=statistics.median(cpus),
                repeats=repeats, result=out)


def sim_bench(overrides, repeats, case_path=PAPER_CASE) -> dict:
    import om_flexarm as of
    case = of.load_case(case_path, RK4 + list(overrides))
    t = timed(lambda: of.simulate(case), repeats)
    r = t.pop("result")
    t.update(rhs_evaluations=r.rhs_evaluations, max_deviation_m=r.max_deviation_m,
             n_modes=int(sum(len(f) for f in r.frequencies_hz)) if r.frequencies_hz else None,
             per_rhs_s=t["median_s"] / r.rhs_evaluations, cpu_per_rhs_s=t["cpu_median_s"] / r.rhs_evaluations)
    return t


def required_step(overrides, case_path=PAPER_CASE, default=1e-4) -> float:
    """Largest max_step_s accepted by the rk4 stability check (the bound its error message states)."""
    import om_flexarm as of
    case = of.load_case(case_path, RK4 + list(overrides) + ["simulation.n_time_points=2"])
    dyn = __import__("om_flexarm.model.dynamics", fromlist=["ArmDynamics"]).ArmDynamics(case.arm())
    omega = max(float(inv.modes.omega_rad_s.max()) for inv in dyn.links if inv.n_modes)
    return min(default, 0.95 * 2.5 / omega)


def fit_exponent(x, y) -> float:
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])


def run_subprocess(code: str, env_extra=None, timeout=1800, cwd=ROOT) -> dict:
    env = dict(os.environ, **(env_extra or {}))
    w0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=cwd,
                          timeout=timeout)
    wall = time.perf_counter() - w0
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    last = [l for l in proc.stdout.splitlines() if l.startswith("{")][-1]
    out = json.loads(last)
    out["process_wall_s"] = wall
    return out


# ----------------------------------------------------------------------------------------------- sections
def bench_sim(args, res):
    reps = 5 if args.quick else 21
    base = sim_bench([], reps)
    fast = sim_bench(FAST, reps)
    default = sim_bench(DEFAULT, reps)
    numpy_path = sim_bench(['simulation.kernel="numpy"'], 1 if args.quick else 3)
    res["sim"] = dict(compiled=base, numpy=numpy_path, speedup=numpy_path["median_s"] / base["median_s"],
                      same_answer=abs(numpy_path["max_deviation_m"] - base["max_deviation_m"]),
                      fast=dict(fast, overrides=FAST, rel_to_rk4=fast["max_deviation_m"] / base["max_deviation_m"] - 1),
                      default=dict(default, overrides=DEFAULT,
                                   rel_to_rk4=default["max_deviation_m"] / base["max_deviation_m"] - 1))
    print(f"[sim] paper case: {base['median_s'] * 1e3:.1f} ms median (cpu {base['cpu_median_s'] * 1e3:.1f} ms), "
          f"numpy path {numpy_path['median_s']:.2f} s", flush=True)


def bench_compile(args, res):
    code = ("import time, json; t0 = time.perf_counter(); import om_flexarm as of; t1 = time.perf_counter(); "
            f"c = of.load_case({str(PAPER_CASE)!r}); t2 = time.perf_counter(); r = of.simulate(c); "
            "t3 = time.perf_counter(); r = of.simulate(c); t4 = time.perf_counter(); "
            "print(json.dumps(dict(import_s=t1 - t0, first_sim_s=t3 - t2, second_sim_s=t4 - t3)))")
    with tempfile.TemporaryDirectory() as cache:
        cold = run_subprocess(code, {"NUMBA_CACHE_DIR": cache})
        warm = run_subprocess(code, {"NUMBA_CACHE_DIR": cache})
    res["compile"] = dict(cold=cold, cached=warm, compile_s=cold["first_sim_s"] - cold["second_sim_s"],
                          cache_load_s=warm["first_sim_s"] - warm["second_sim_s"])
    print(f"[compile] cold {res['compile']['compile_s']:.2f} s, from cache {res['compile']['cache_load_s']:.2f} s",
          flush=True)


def bench_scaling(args, res):
    reps = 3 if args.quick else 7
    sc = res.setdefault("scaling", {})
    # elements per link (3 modes per link: 2 bending + 1 axial)
    rows = []
    for ne in (2, 4, 8, 16, 32):
        r = sim_bench([f"links.*.n_elements={ne}"], reps)
        rows.append(dict(n_elements=ne, **r))
        print(f"[scaling] elements {ne}: {r['median_s'] * 1e3:.1f} ms", flush=True)
    sc["elements"] = rows
    sc["elements_ratio_16_over_2"] = rows[3]["median_s"] / rows[0]["median_s"]
    sc["elements_ratio_16_over_2_cpu"] = rows[3]["cpu_median_s"] / rows[0]["cpu_median_s"]
    # modes per link (8 elements per link; bending = m - 1, axial 1; step lowered to the rk4 bound)
    rows = []
    for m in range(3, 11):
        ov = ["links.*.n_elements=8", f"links.*.bending_modes={m - 1}", "links.*.axial_modes=1"]
        h = required_step(ov)
        r = sim_bench(ov + [f"simulation.max_step_s={h:.6g}"], reps)
        rows.append(dict(modes_per_link=m, max_step_s=h, **r))
        print(f"[scaling] modes {m}: step {h:.3g} s, {r['median_s'] * 1e3:.1f} ms, "
              f"{r['per_rhs_s'] * 1e6:.2f} us/RHS", flush=True)
    sc["modes"] = rows
    ms = [r["modes_per_link"] for r in rows]
    sc["modes_exponent_per_simulation"] = fit_exponent(ms, [r["median_s"] for r in rows])
    sc["modes_exponent_per_rhs"] = fit_exponent(ms, [r["per_rhs_s"] for r in rows])
    sc["modes_exponent_per_rhs_cpu"] = fit_exponent(ms, [r["cpu_per_rhs_s"] for r in rows])
    # number of links (joint-space cycloidal cases, 2 elements and 3 modes per link)
    rows = []
    for n, name in ((2, "two"), (3, "three"), (4, "four")):
        r = sim_bench([], reps, HERE / "cases" / f"{name}_link.toml")
        rows.append(dict(n_links=n, **r))
        print(f"[scaling] links {n}: {r['median_s'] * 1e3:.1f} ms", flush=True)
    sc["links"] = rows
    sc["links_exponent_per_rhs"] = fit_exponent([r["n_links"] for r in rows], [r["per_rhs_s"] for r in rows])
    # output points N_t (the rk4 step is the largest divisor of the output interval <= 1e-4 s)
    rows = []
    for nt in (51, 101, 201, 401, 801, 1601):
        r = sim_bench([f"simulation.n_time_points={nt}"], reps)
        rows.append(dict(n_time_points=nt, **r))
        print(f"[scaling] N_t {nt}: {r['median_s'] * 1e3:.1f} ms ({r['rhs_evaluations']} RHS)", flush=True)
    sc["n_time_points"] = rows


def bench_steps(args, res):
    """The paper case at larger rk4 steps, up to the stability bound (what max_step_s costs and buys)."""
    reps = 3 if args.quick else 7
    rows = []
    bound = required_step([], default=1.0)
    for h in (1e-4, 1.25e-4, 1.5e-4, 0.99 * bound / 0.95):
        r = sim_bench([f"simulation.max_step_s={h:.6g}"], reps)
        rows.append(dict(max_step_s=h, **r))
        print(f"[steps] max_step_s {h:.3g}: {r['median_s'] * 1e3:.1f} ms, dev {r['max_deviation_m'] * 1e3:.5f} mm",
              flush=True)
    res["steps"] = rows


OPT_CODE = """
import json, resource, time, tracemalloc
import om_flexarm as of
from om_flexarm.problem import build_problem, run_problem
case = of.load_case({case!r})
derivatives = {derivatives!r}
of.simulate(case)                       # numba warm-up, excluded
warm = build_problem(case, aggregation={aggregation!r}, recorder=None, derivatives=derivatives, progress=False)
warm.setup()
warm.run_model()
warm.compute_totals()                   # the tangent kernels' warm-up too, excluded
rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
trace = {trace}
if trace:
    tracemalloc.start()
w0, c0 = time.perf_counter(), time.process_time()
prob = build_problem(case, aggregation={aggregation!r}, recorder=None, derivatives=derivatives)
r = run_problem(prob)
wall, cpu = time.perf_counter() - w0, time.process_time() - c0
peak_py = tracemalloc.get_traced_memory()[1] if trace else None
print(json.dumps(dict(wall_s=wall, cpu_s=cpu, driver_wall_s=r.wall_s, weight_N=r.weight_N,
                      diameters_mm=r.diameters_mm, iterations=r.iterations, simulations=r.simulations,
                      success=r.success, maxrss_before_kB=rss0,
                      maxrss_kB=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, tracemalloc_peak_B=peak_py)))
"""


def bench_opt(args, res):
    try:
        from om_flexarm.problem import build_problem, run_problem  # noqa: F401
    except ImportError as exc:
        res["opt"] = dict(skipped=f"optimisation not available: {exc}")
        print("[opt] skipped", flush=True)
        return
    reps = 1 if args.quick else 3

    def optimise(case, aggregation, trace=False, derivatives="fd-partials"):
        return run_subprocess(OPT_CODE.format(case=str(case), aggregation=aggregation, trace=trace,
                                              derivatives=derivatives))

    def summary(runs):
        first = runs[0]
        return dict(runs=runs, median_s=statistics.median(r["wall_s"] for r in runs),
                    cpu_median_s=statistics.median(r["cpu_s"] for r in runs), simulations=first["simulations"],
                    weight_N=first["weight_N"], diameters_mm=first["diameters_mm"], iterations=first["iterations"],
                    success=first["success"])

    runs = [optimise(HORIZONTAL_CASE, "mcc") for _ in range(reps)]
    mem = optimise(HORIZONTAL_CASE, "mcc", trace=True)
    res["opt_cp"] = summary([optimise(PAPER_CASE, "critical-points") for _ in range(reps)])
    res["opt"] = dict(summary(runs), maxrss_MB=max(r["maxrss_kB"] for r in runs) / 1024,
                      maxrss_before_opt_MB=max(r["maxrss_before_kB"] for r in runs) / 1024,
                      tracemalloc_peak_MB=mem["tracemalloc_peak_B"] / 2**20, tracemalloc_wall_s=mem["wall_s"])
    # issue 14's target: one optimisation of the paper's case from 50 mm, FD partials against exact, in turns
    paper = {}
    for aggregation in ("ks-adaptive", "critical-points"):
        for derivatives in ("fd-partials", "exact"):
            paper[f"{aggregation} {derivatives}"] = []
        for _ in range(reps):
            for derivatives in ("fd-partials", "exact"):
                paper[f"{aggregation} {derivatives}"].append(optimise(PAPER_CASE, aggregation,
                                                                       derivatives=derivatives))
    res["opt_paper"] = {k: summary(v) for k, v in paper.items()}
    for k, v in res["opt_paper"].items():
        print(f"[opt] paper case, {k}: {v['median_s']:.2f} s median ({v['cpu_median_s']:.2f} s CPU), "
              f"{v['iterations']} iterations, {v['weight_N']:.5f} N", flush=True)
    o = res["opt"]
    print(f"[opt] MCC from 50 mm: {o['median_s']:.2f} s median, {o['simulations']} simulations, "
          f"maxrss {o['maxrss_MB']:.0f} MB, python peak {o['tracemalloc_peak_MB']:.1f} MB", flush=True)


def bench_table1(args, res):
    import shutil
    exe = shutil.which("om-flexarm")
    help_text = subprocess.run([exe, "--help"], capture_output=True, text=True).stdout if exe else ""
    if "table1" not in help_text:
        res["table1"] = dict(skipped="om-flexarm table1 not available")
        return
    reps = 1 if args.quick else 3
    walls = {"fd-partials": [], "exact": []}
    for _ in range(reps):
        for derivatives in walls:                    # in turns: the ratio from the same minutes
            with tempfile.TemporaryDirectory() as tmp:   # never overwrite docs/reproduction.md
                w0 = time.perf_counter()
                proc = subprocess.run([exe, "table1", "--quiet", "--json", "--derivatives", derivatives,
                                       "--doc", f"{tmp}/reproduction.md", "--figures-dir", f"{tmp}/figures"],
                                      capture_output=True, text=True, cwd=ROOT)
                walls[derivatives].append(time.perf_counter() - w0)
                if proc.returncode != 0:
                    res["table1"] = dict(error=proc.stderr[-2000:], wall_s=walls)
                    print("[table1] failed", flush=True)
                    return
    fd = walls["fd-partials"]
    res["table1"] = dict(median_s=statistics.median(fd), walls_s=fd,
                         exact_median_s=statistics.median(walls["exact"]), exact_walls_s=walls["exact"])
    print(f"[table1] the whole command (5 optimisations, report, figures): FD partials "
          f"{res['table1']['median_s']:.1f} s, exact {res['table1']['exact_median_s']:.1f} s (medians)", flush=True)


def bench_profile(args, res):
    try:
        import profile_sim
        res["profile"] = profile_sim.main(["--quick"] if args.quick else [])
    except ImportError as exc:
        res["profile"] = dict(skipped=f"pyinstrument not installed ({exc}); pip install -e .[bench]")


# the paper case's one-simulation time before the spatial model (issue 12's reference: "the paper case must not
# become slower than 1.2x today's time"): benchmarks/results.json of commit b70031e (2026-12-13, quiet machine),
# sim.compiled.median_s of 21 runs (compile.cold.second_sim_s of that run: 0.0337 s)
PLANAR_BASELINE = dict(median_s=0.033875344000080077, cpu_median_s=0.033880219000000045, repeats=21,
                       source="benchmarks/results.json at b70031e (2026-12-13): sim.compiled")
BASELINE_COMMIT = "b70031e"
AB_CODE = """
import json, statistics, sys, time
import om_flexarm as of
case = of.load_case({case!r})
of.simulate(case)
walls, cpus = [], []
for _ in range({reps}):
    w0, c0 = time.perf_counter(), time.process_time()
    r = of.simulate(case)
    walls.append(time.perf_counter() - w0)
    cpus.append(time.process_time() - c0)
print(json.dumps(dict(median_s=statistics.median(walls), cpu_median_s=statistics.median(cpus),
                      max_deviation_m=r.max_deviation_m, package=of.__file__)))
"""
SPATIAL_CASES = (("paper_planar", PAPER_CASE, "planar model"),
                 ("paper_spatial", ROOT / "cases" / "two_link_deploy_spatial.toml", "spatial model"),
                 ("scara", ROOT / "cases" / "scara_pick.toml", "spatial model"),
                 ("articulated", ROOT / "cases" / "articulated_3dof.toml", "spatial model"))


def baseline_ab(reps: int, rounds: int = 5) -> dict:
    """The paper case (planar model) with this checkout and with the 0.2 code (``BASELINE_COMMIT``, extracted by
    ``git archive`` into the temporary folder, its numba cache kept there), in fresh processes taking turns:
    the ratio of the two depends little on how loaded the machine is (the median over the rounds of each
    process's median; the least disturbed round of each beside it).  The first run compiles the old kernel."""
    import io
    import tarfile
    dest = Path(tempfile.gettempdir()) / f"om_flexarm_baseline_{BASELINE_COMMIT}"
    if not (dest / "om_flexarm").is_dir():
        proc = subprocess.run(["git", "-C", str(ROOT), "archive", BASELINE_COMMIT, "om_flexarm", "cases"],
                              capture_output=True)
        if proc.returncode != 0:
            return dict(skipped=f"git archive {BASELINE_COMMIT} failed: {proc.stderr.decode()[-300:]}")
        with tarfile.open(fileobj=io.BytesIO(proc.stdout)) as tar:
            tar.extractall(dest, filter="data")
    runs = {"baseline": [], "current": []}
    for _ in range(rounds):
        for key, root in (("baseline", dest), ("current", ROOT)):
            env = {"PYTHONPATH": str(root)}
            if key == "baseline":
                env["NUMBA_CACHE_DIR"] = str(dest / ".numba_cache")
            runs[key].append(run_subprocess(AB_CODE.format(case=str(root / "cases" / "two_link_deploy.toml"),
                                                           reps=reps), env, cwd=root))
            if not runs[key][-1]["package"].startswith(str(root)):
                raise RuntimeError(f"the {key} run imported {runs[key][-1]['package']}, not the package in {root}")
            # recorded relative to its tree: a machine's absolute paths mean nothing elsewhere
            runs[key][-1]["package"] = str(Path(runs[key][-1]["package"]).relative_to(root))
    out = {key: dict(median_s=statistics.median(r["median_s"] for r in rs),
                     cpu_median_s=statistics.median(r["cpu_median_s"] for r in rs),
                     cpu_min_s=min(r["cpu_median_s"] for r in rs),
                     max_deviation_m=rs[0]["max_deviation_m"], runs=rs) for key, rs in runs.items()}
    out.update(commit=BASELINE_COMMIT, rounds=rounds, repeats=reps,
               ratio=out["current"]["median_s"] / out["baseline"]["median_s"],
               ratio_cpu=out["current"]["cpu_median_s"] / out["baseline"]["cpu_median_s"],
               ratio_cpu_least_disturbed=out["current"]["cpu_min_s"] / out["baseline"]["cpu_min_s"])
    return out


def bench_spatial(args, res):
    """One simulation of the paper case (planar model and spatial model) and of each spatial example: medians of
    ``reps`` runs after a warm-up (compile), the cases interleaved run by run so that a change of the machine's
    load falls on all of them alike."""
    import om_flexarm as of
    reps = 5 if args.quick else 11
    load_start = os.getloadavg() if hasattr(os, "getloadavg") else None
    cases = [(key, of.load_case(path), model) for key, path, model in SPATIAL_CASES]
    first = {key: of.simulate(case) for key, case, _ in cases}          # compile / warm (cache load)
    walls = {key: [] for key, _, _ in cases}
    cpus = {key: [] for key, _, _ in cases}
    for _ in range(reps):
        for key, case, _ in cases:
            w0, c0 = time.perf_counter(), time.process_time()
            of.simulate(case)
            walls[key].append(time.perf_counter() - w0)
            cpus[key].append(time.process_time() - c0)
    rows = {}
    for key, case, model in cases:
        r = first[key]
        med = statistics.median(walls[key])
        rows[key] = dict(case=str(Path(case.source).relative_to(ROOT)), model=model, n_links=len(case.links),
                         n_elements=[link.n_elements for link in case.links],
                         n_modes=int(sum(len(f) for f in r.frequencies_hz)), n_time_points=len(r.t_s),
                         rhs_evaluations=r.rhs_evaluations, median_s=med, min_s=min(walls[key]),
                         cpu_median_s=statistics.median(cpus[key]), per_rhs_s=med / r.rhs_evaluations,
                         max_deviation_m=r.max_deviation_m, repeats=reps)
        print(f"[spatial] {key}: {med * 1e3:.1f} ms median (cpu {rows[key]['cpu_median_s'] * 1e3:.1f} ms), "
              f"{r.rhs_evaluations} RHS, {rows[key]['per_rhs_s'] * 1e6:.2f} us/RHS", flush=True)
    ab = baseline_ab(reps)
    if "ratio" in ab:
        print(f"[spatial] paper case, this code / {BASELINE_COMMIT} in turns: {ab['ratio']:.2f} (cpu "
              f"{ab['ratio_cpu']:.2f}); {ab['current']['median_s'] * 1e3:.1f} vs "
              f"{ab['baseline']['median_s'] * 1e3:.1f} ms", flush=True)
    planar, spatial = rows["paper_planar"], rows["paper_spatial"]
    res["spatial"] = dict(
        cases=rows, baseline=PLANAR_BASELINE,
        ratio_spatial_over_planar=spatial["median_s"] / planar["median_s"],
        ratio_spatial_over_planar_cpu=spatial["cpu_median_s"] / planar["cpu_median_s"],
        same_deviation_rel=abs(spatial["max_deviation_m"] / planar["max_deviation_m"] - 1),
        baseline_ab=ab,
        planar_over_baseline=planar["median_s"] / PLANAR_BASELINE["median_s"],
        planar_over_baseline_cpu=planar["cpu_median_s"] / PLANAR_BASELINE["cpu_median_s"],
        load_average_start=load_start, load_average_end=os.getloadavg() if hasattr(os, "getloadavg") else None,
        date=time.strftime("%Y-%m-%d %H:%M:%S"))
    sp = res["spatial"]
    print(f"[spatial] paper case spatial/planar {sp['ratio_spatial_over_planar']:.2f} (cpu "
          f"{sp['ratio_spatial_over_planar_cpu']:.2f}); planar vs the 0.2 figure {sp['planar_over_baseline']:.2f}x "
          f"(cpu {sp['planar_over_baseline_cpu']:.2f}x); load {load_start} -> {sp['load_average_end']}", flush=True)


def bench_peer(args, res):
    try:
        import exudyn  # noqa: F401
    except ImportError as exc:
        res["peer"] = dict(skipped=f"exudyn not installed ({exc}); pip install -e .[bench]")
        print("[peer] skipped", flush=True)
        return
    import peer_exudyn
    res["peer"] = peer_exudyn.main(["--quick"] if args.quick else [])


SECTIONS = dict(compile=bench_compile, sim=bench_sim, scaling=bench_scaling, steps=bench_steps, opt=bench_opt,
                table1=bench_table1, profile=bench_profile, peer=bench_peer, spatial=bench_spatial)


def main(argv=None):
    ap = argparse.ArgumentParser(description="om_flexarm benchmarks (see the module docstring)")
    ap.add_argument("--quick", action="store_true", help="fewer repeats and points")
    ap.add_argument("--only", default=",".join(SECTIONS), help="comma-separated sections")
    ap.add_argument("--out", default=str(HERE / "results.json"))
    ap.add_argument("--no-report", action="store_true", help="do not rewrite docs/performance.md and figures")
    args = ap.parse_args(argv)
    out = Path(args.out)
    res = json.loads(out.read_text()) if out.exists() else {}   # sections not re-run keep their last values
    names = [name.strip() for name in args.only.split(",")]
    here = machine()
    if set(names) >= set(SECTIONS) or "machine" not in res:
        res["machine"] = here             # the page's header: the machine of the last full run
    res["quick"] = args.quick
    for name in names:
        res.setdefault("section_machine", {})[name] = here
        w0 = time.perf_counter()
        SECTIONS[name](args, res)
        res.setdefault("section_wall_s", {})[name] = time.perf_counter() - w0
        out.write_text(json.dumps(res, indent=2, default=float))
    if not args.no_report:
        import report
        report.write(res)
    return res


if __name__ == "__main__":
    main()
