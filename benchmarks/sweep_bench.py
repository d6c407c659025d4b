"""Sweep benchmark: parallel efficiency of a 12-point sweep on 2 Dask workers against 1, per-task overhead,
and a scaling model for 1000 points on N workers.

    python benchmarks/sweep_bench.py              # 3 runs of each (~3 min on 2 idle cores)
    python benchmarks/sweep_bench.py --repeats 1  # one run of each

Writes benchmarks/sweep_results.json and benchmarks/sweep_section.md, and puts that section into
docs/performance.md (between the sweep-benchmark markers; benchmarks/report.py keeps it on a re-render).
Benchmarks are not tests: nothing asserts a time.

The 12 points: the paper's case with the fast integrator setting (implicit trapezoidal rule at 1.25 ms,
N_t = 51), one ks-adaptive optimisation per point, the deviation limit varied from 0.9 to 1.1 mm (similar
but not identical runs, as in a real sweep).  Each run starts a fresh LocalCluster (its start-up timed
apart) with cold workers: the sweep's wall time includes each worker's first import of om_flexarm.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))

PAPER_CASE = ROOT / "cases" / "two_link_deploy.toml"
FAST = ['simulation.integrator="trapezoidal"', "simulation.max_step_s=1.25e-3", "simulation.n_time_points=51"]
DOC = ROOT / "docs" / "performance.md"
BEGIN, END = "<!-- sweep-benchmark:begin -->", "<!-- sweep-benchmark:end -->"


def sweep_file(folder: Path) -> Path:
    path = folder / "bench12.toml"
    path.write_text(f'name = "bench12"\ncase = {json.dumps(str(PAPER_CASE))}\nset = {json.dumps(FAST)}\n'
                    '[vary.keys]\n"constraints.max_deviation_m" = { start = 0.9e-3, stop = 1.1e-3, num = 12 }\n'
                    '[optimization]\naggregation = "ks-adaptive"\n')
    return path


def one_run(spec, n_workers: int) -> dict:
    from distributed import Client, LocalCluster
    from om_flexarm.sweep.runner import THREAD_ENV, read_point, run_sweep
    from om_flexarm.sweep.plan import plan
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, env=dict(THREAD_ENV),
                           dashboard_address=":0")
    client = Client(cluster)
    startup = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as out:
        c0, u0 = time.process_time(), time.time()
        report = run_sweep(spec, out, client=client, quiet=True)
        client_cpu = time.process_time() - c0
        rows = [read_point(Path(out), p.id) for p in plan(spec)]
    # a trivial task's round trip (submit, run, result) on the warm cluster: the scheduler's own overhead
    futs = [client.submit(int, i, pure=False) for i in range(200)]
    t1 = time.perf_counter()
    client.gather(futs)
    noop = (time.perf_counter() - t1) / len(futs)
    t2 = time.perf_counter()
    for i in range(50):
        client.submit(int, i, pure=False).result()
    noop_serial = (time.perf_counter() - t2) / 50
    client.close()
    cluster.close()
    tasks = [r["task_wall_s"] for r in rows]
    gaps, first = [], []        # per worker: idle time between one task's end and the next one's start
    for w in {r["worker"] for r in rows}:
        mine = sorted((r for r in rows if r["worker"] == w), key=lambda r: r["started_unix_s"])
        first.append(mine[0]["started_unix_s"] - u0)
        gaps += [b["started_unix_s"] - a["finished_unix_s"] for a, b in zip(mine, mine[1:])]
    return dict(n_workers=n_workers, wall_s=report.wall_s, startup_s=startup, ok=report.ok, tasks_s=tasks,
                tasks_cpu_s=[r["task_cpu_s"] for r in rows],
                sum_tasks_s=sum(tasks), client_cpu_s=client_cpu, noop_task_s=noop, noop_roundtrip_s=noop_serial,
                workers=sorted({r["worker"] for r in rows}), load_at_start=load, gaps_s=gaps,
                first_task_start_s=first)


def measure_paper_task() -> float:
    """(wall, CPU) s of one ks-adaptive optimisation at the paper case's own settings (rk4 0.1 ms, N_t = 201)."""
    import contextlib
    import io
    import om_flexarm as fa
    case = fa.load_case(PAPER_CASE)
    prob = fa.build_problem(case, "ks-adaptive", recorder=None)
    t, c = time.perf_counter(), time.process_time()
    with contextlib.redirect_stdout(io.StringIO()):
        fa.run_problem(prob)
    return time.perf_counter() - t, time.process_time() - c


def model_time(n: int, workers: int, task_s: float, overhead_s: float, startup_s: float, warm_s: float) -> float:
    """T(n, N) = start-up + first import + ceil(n / N) rounds of (task + overhead)."""
    return startup_s + warm_s + math.ceil(n / workers) * (task_s + overhead_s)


def section(res: dict) -> str:
    r1, r2 = res["runs"]["1"], res["runs"]["2"]
    w1 = statistics.median(r["wall_s"] for r in r1)
    w2 = statistics.median(r["wall_s"] for r in r2)
    eff = w1 / (2 * w2)
    task = statistics.median(t for r in r1 for t in r["tasks_s"])
    over = statistics.median((r["wall_s"] - r["sum_tasks_s"]) / len(r["tasks_s"]) for r in r1)
    start = statistics.median(r["startup_s"] for r in r1 + r2)
    noop = statistics.median(r["noop_roundtrip_s"] for r in r1 + r2)
    per_task_sched = statistics.median(r["noop_task_s"] for r in r1 + r2)
    imbalance = statistics.median(max(r["sum_tasks_s"] / 2, max(r["tasks_s"])) for r in r2)
    util2 = statistics.median(r["sum_tasks_s"] / (2 * r["wall_s"]) for r in r2)
    util1 = statistics.median(r["sum_tasks_s"] / r["wall_s"] for r in r1)
    first = gap = None
    if "gaps_s" in r1[0]:
        first = statistics.median(f for r in r1 + r2 for f in r["first_task_start_s"])
        gap = statistics.median(g for r in r1 + r2 for g in r["gaps_s"])
    over_model = gap if gap is not None else over
    slow = (statistics.median(r["sum_tasks_s"] for r in r2) / statistics.median(r["sum_tasks_s"] for r in r1))
    cpu_task = statistics.median(t for r in r1 for t in r["tasks_cpu_s"])
    paper_wall = res["paper_task_s"]
    paper = res.get("paper_task_cpu_s", paper_wall)     # on an idle core, wall ~ CPU
    L = [BEGIN, "## Sweeps on Dask (`python benchmarks/sweep_bench.py`)", "",
         f"Run {res['date']}, {res['repeats']} runs of each; load average at the start of the runs "
         f"{min(r['load_at_start'] for r in r1 + r2):.1f}-{max(r['load_at_start'] for r in r1 + r2):.1f} on "
         f"{res['nproc']} cores (the machine is shared: wall times include waiting for a core).  A 12-point sweep "
         "(the paper's case, fast integrator setting `simulation.integrator=\"trapezoidal\" simulation.max_step_s="
         "1.25e-3 simulation.n_time_points=51`, one ks-adaptive optimisation per point, the deviation limit "
         "0.9-1.1 mm) on a fresh LocalCluster of single-threaded worker processes; the sweep's wall time "
         "counts from the first submission to the last point written (cold workers: it includes each worker's "
         "first import of om_flexarm), not the cluster start-up.", "",
         "| measure | median | runs |", "| --- | --- | --- |",
         f"| sweep wall, 1 worker | {w1:.2f} s | " + ", ".join(f"{r['wall_s']:.2f}" for r in r1) + " |",
         f"| sweep wall, 2 workers | {w2:.2f} s | " + ", ".join(f"{r['wall_s']:.2f}" for r in r2) + " |",
         f"| **parallel efficiency** T1 / (2 T2) (target >= 80 %) | **{eff * 100:.0f} %** "
         f"({'met' if eff >= 0.8 else 'missed'}) | " + ", ".join(
             f"{a['wall_s'] / (2 * b['wall_s']) * 100:.0f} %" for a, b in zip(r1, r2)) + " |",
         f"| worker utilisation: sum of task times / (N x sweep wall), N = 1; N = 2 | {util1 * 100:.0f} %; "
         f"{util2 * 100:.0f} % | less sensitive to other jobs on the machine |",
         f"| efficiency without the tasks' own slowdown: utilisation(N = 2) / utilisation(N = 1) | "
         f"{util2 / util1 * 100:.0f} % | = T1 / (2 T2) x (mean task wall on 2 workers / on 1 worker) |",
         f"| mean task wall on 1 worker; on 2 workers | {statistics.median(r['sum_tasks_s'] / 12 for r in r1):.2f} s; "
         f"{statistics.median(r['sum_tasks_s'] / 12 for r in r2):.2f} s | the same tasks: a rise means fewer free "
         "cores, not Dask overhead |",
         f"| one task (one optimisation, inside the worker), wall; CPU | {task:.2f} s; {cpu_task:.2f} s | "
         f"12 x {len(r1)} tasks on 1 worker |",
         f"| per-task overhead on 1 worker: (sweep wall - sum of task times) / 12 | {over * 1e3:.0f} ms | "
         + ", ".join(f"{(r['wall_s'] - r['sum_tasks_s']) / 12 * 1e3:.0f}" for r in r1) + " ms |"]
    L += ([f"| gap between consecutive tasks on one worker (scheduling, transfer), median | "
             f"{statistics.median(g for r in r1 + r2 for g in r['gaps_s']) * 1e3:.1f} ms | |",
             f"| first task's start after the submission (each worker's import of om_flexarm), median | "
             f"{statistics.median(f for r in r1 + r2 for f in r['first_task_start_s']):.2f} s | |"]
            if "gaps_s" in r1[0] else [])
    if first is not None:
        cpu2 = statistics.median(t for r in r2 for t in r["tasks_cpu_s"])
        t2_pred = first + statistics.median(r["sum_tasks_s"] for r in r1) / 2 + 6 * gap
        L += [f"| task CPU on 2 workers against its wall there | {cpu2:.2f} s of {statistics.median(t for r in r2 for t in r['tasks_s']):.2f} s "
              "| CPU well below wall: the worker waited for a core |",
              f"| predicted efficiency on two free cores: T1 / (2 (first import + sum of the 1-worker task times / 2 "
              f"+ 6 gaps)) | {w1 / (2 * t2_pred) * 100:.0f} % | a model from the measured parts, not a measurement |"]
    L += [
         f"| trivial task round trip (submit, run, result) on a warm cluster; 200 at once, per task | "
         f"{noop * 1e3:.1f} ms; {per_task_sched * 1e3:.2f} ms | |",
         f"| LocalCluster start-up | {start:.2f} s | |",
         f"| best possible 2-worker wall from the task times (max(sum / 2, longest task)) | {imbalance:.2f} s | |",
         f"| one optimisation at the paper case's own settings (rk4 0.1 ms, N_t = 201), in-process, wall; CPU | "
         f"{paper_wall:.1f} s; {paper:.1f} s | 1 |", "",
         "The per-task overhead is mostly each cold worker's first import of om_flexarm (OpenMDAO, numba's "
         "cached kernels), spread over the tasks"
         + (f": the first task starts {first:.1f} s after the submission, while a worker waits only "
            f"{gap * 1e3:.0f} ms between two tasks (the next task is already queued on it; the case text and the "
            "0.2-0.3 MB recording travel through the scheduler, the client writes the point's JSON and .sql)"
            if first is not None else "") + ".  "
         "What keeps two workers from 100 % on idle cores is the import on each cold worker and the last "
         "round, in which one worker may wait for the other's longer task."
         + (f"  In these runs the same tasks took {slow:.2f}x longer on 2 workers than on 1: the machine's other "
            "jobs left fewer than two free cores, so T1 / (2 T2) measures the machine; the utilisation, the "
            "fraction of each worker's time spent inside a task, measures the sweep's own overhead."
            if slow > 1.15 else ""), "",
         "### Scaling model: 1000 points on N workers", "",
         "T(n, N) = start-up + first import + ceil(n / N) x (t_task + t_overhead), for workers with a core "
         "each, so t_task is the task's CPU time (its wall time on an idle core), with the measured "
         f"start-up {start:.1f} s, first import {first if first is not None else 1.5:.1f} s once, the per-task overhead {over_model * 1e3:.0f} ms "
         + ("(the measured gap between two tasks on a worker)" if gap is not None else
            "(conservative: it spreads one import over the 12 tasks)") + ", and t_task as said.  It assumes equal tasks "
         "and workers that do not share cores; the scheduler's own cost "
         f"({per_task_sched * 1e3:.2f} ms a task when 200 trivial tasks are submitted at once, serial in the "
         f"scheduler) limits the useful N to about t_task / that = {cpu_task / per_task_sched:.0f} workers for "
         f"the fast tasks and {paper / per_task_sched:.0f} for the paper's, beyond which the "
         "model is optimistic.  On a real cluster the start-up is the batch queue's (dask-jobqueue), not "
         "modelled.", "",
         f"| N workers | fast setting (t_task = {cpu_task:.2f} s) | paper's settings (t_task = {paper:.1f} s) |",
         "| --- | --- | --- |"]
    for n in (1, 2, 8, 32, 128, 1000):
        a = model_time(1000, n, cpu_task, over_model, start, first if first is not None else 1.5)
        b = model_time(1000, n, paper, over_model, start, first if first is not None else 1.5)
        L.append(f"| {n} | {fmt_time(a)} | {fmt_time(b)} |")
    L += ["", END]
    return "\n".join(L)


def fmt_time(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


def splice(doc: Path, text: str) -> None:
    old = doc.read_text()
    if BEGIN in old and END in old:
        new = old[:old.index(BEGIN)] + text + old[old.index(END) + len(END):]
    elif "\n## Commands" in old:
        i = old.index("\n## Commands")
        new = old[:i + 1] + text + "\n\n" + old[i + 1:]
    else:
        new = old.rstrip() + "\n\n" + text + "\n"
    doc.write_text(new)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--report-only", action="store_true", help="re-render the section from sweep_results.json")
    args = p.parse_args(argv)
    out = HERE / "sweep_results.json"
    if not args.report_only:
        from om_flexarm.sweep.spec import load_sweep
        with tempfile.TemporaryDirectory() as tmp:
            spec = load_sweep(sweep_file(Path(tmp)))
            runs = {"1": [], "2": []}
            for i in range(args.repeats):          # interleaved, so that a change of load hits both alike
                for n in (1, 2):
                    r = one_run(spec, n)
                    runs[str(n)].append(r)
                    print(f"[sweep] run {i + 1}, {n} worker(s): {r['wall_s']:.2f} s (sum of tasks "
                          f"{r['sum_tasks_s']:.2f} s, start-up {r['startup_s']:.2f} s, load {r['load_at_start']:.1f})",
                          flush=True)
        res = dict(date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), nproc=os.cpu_count(),
                   repeats=args.repeats, runs=runs)
        res["paper_task_s"], res["paper_task_cpu_s"] = measure_paper_task()
        out.write_text(json.dumps(res, indent=1))
    res = json.loads(out.read_text())
    text = section(res)
    (HERE / "sweep_section.md").write_text(text + "\n")
    splice(DOC, text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
