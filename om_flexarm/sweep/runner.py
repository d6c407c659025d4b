"""Run a sweep's points as Dask tasks; write each finished point at once; resume; assemble the table.

Results folder::

    OUT/sweep.json            the sweep: its file, case, mode and every point (id, overrides)
    OUT/points/<id>.json      one small file per finished point, written (atomically) as it finishes
    OUT/recordings/<id>.sql   each optimisation's recording (om.CaseReader), written beside it
    OUT/results.csv           the table: one row per point of the sweep, re-assembled from points/

A point is finished when its ``points/<id>.json`` exists with status ``ok``, ``failed`` (ran, but did not
converge or ended infeasible) or ``error`` (an exception: an invalid setting, a failed simulation, ...);
re-running the same sweep into the same folder skips those.  A point whose task was lost (its worker
died more often than the scheduler allows) is written with status ``lost`` and is run again next time.

A scheduler address (``--scheduler``) is first asked who it is (Dask's ``identity`` request, at most
:data:`SCHEDULER_TIMEOUT_S` seconds for the whole exchange): a malformed address, a peer that does not
answer or one that is not a Dask scheduler is one :class:`ClusterError` line, before any point is
submitted.  A LocalCluster has at most :data:`MAX_WORKERS_PER_CORE` worker processes per core.

The task (:func:`run_point`) is self-contained: it carries the case file's text and the overrides, and
returns the recording's bytes, so workers need neither the sweep's files nor a shared file system.
"""
from __future__ import annotations

import contextlib
import csv
import io
import json
import logging
import math
import os
import socket
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import om_flexarm as fa
from ..problem.run import response_constraints

from .plan import Point, plan
from .spec import SweepSpec

FINISHED = ("ok", "failed", "error")
FEASIBILITY_TOL = 1e-3          # a design is 'feasible' when its smallest normalised constraint g >= -1e-3
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "NUMBA_NUM_THREADS": "1"}
SCHEDULER_TIMEOUT_S = 10.0      # the whole identity exchange with a --scheduler address
MAX_WORKERS_PER_CORE = 4        # LocalCluster worker processes (single-threaded, CPU-bound) per core at most


class ClusterError(fa.CaseError):
    """The cluster settings: a ``--scheduler`` address that is malformed, does not answer or is not a Dask
    scheduler, or a ``--workers`` count beyond :func:`max_workers` (one line)."""


def max_workers() -> int:
    """The most LocalCluster workers: :data:`MAX_WORKERS_PER_CORE` per core of this machine."""
    return MAX_WORKERS_PER_CORE * (os.cpu_count() or 1)


def check_workers(n_workers) -> None:
    """``n_workers`` (None: one per core), or a one-line error: an integer from 1 to :func:`max_workers`."""
    if n_workers is None:
        return
    if isinstance(n_workers, bool) or not isinstance(n_workers, int) or not 1 <= n_workers <= max_workers():
        raise ClusterError(f"--workers: expected an integer from 1 to {max_workers()} ({MAX_WORKERS_PER_CORE} "
                             f"single-threaded worker processes per core of this machine), got {n_workers!r}")


# ------------------------------------------------------------------------------------------ the task
def _worker_name() -> str:
    try:
        from distributed import get_worker
        w = get_worker()
        return w.address if str(w.name) == w.address else f"{w.name}@{w.address}"
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def run_point(task: dict) -> dict:
    """One point: load the case with the point's overrides, optimise (or simulate), never raise.

    ``task``: id, case_name, case_text, overrides, simulate_only, optimization (build_problem settings).
    Returns the point's result row (JSON-able) and, under ``"_recording"``, the recording's bytes.
    """
    started = time.time()
    t0, c0 = time.perf_counter(), time.process_time()
    row = {"id": task["id"], "status": "error", "error": "", "worker": _worker_name(), "pid": os.getpid(),
           "started_unix_s": started}
    recording = None
    with tempfile.TemporaryDirectory(prefix="om-flexarm-point-") as tmp, \
            warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        case_file = Path(tmp) / task["case_name"]
        case_file.write_text(task["case_text"])
        try:
            case = fa.load_case(case_file, task["overrides"])
            row["design_labels"] = list(case.design_labels)
            if task["simulate_only"]:
                summary, g = _simulated_margin(case)
                row.update(weight_N=summary["weight_N"], diameters_mm=[d * 1e3 for d in case.initial_diameters_m],
                           max_deviation_m=summary["max_deviation_m"],
                           max_abs_stress_Pa=summary["max_abs_stress_Pa"],
                           critical_stress_point=summary["critical_stress_point"], constraint_min=g,
                           success=True, feasible=g >= -FEASIBILITY_TOL, status="ok")
            else:
                opt = task["optimization"]
                record = Path(tmp) / "run.sql"
                prob = fa.build_problem(case, recorder=record, overwrite=True, **opt)   # the sweep's options
                with contextlib.redirect_stdout(io.StringIO()):     # OpenMDAO's 'Optimization FAILED' banner
                    result = fa.run_problem(prob)
                out = result.to_dict()
                out.pop("recorder", None)
                feasible = out["constraint_min"] >= -FEASIBILITY_TOL
                row.update(out, feasible=feasible)
                if not result.success:
                    row.update(status="failed", error=f"not converged: {result.message}")
                elif not feasible:
                    row.update(status="failed", error=f"infeasible optimum: smallest constraint g = "
                                                      f"{out['constraint_min']:.4g}")
                else:
                    row["status"] = "ok"
                recording = record.read_bytes()
        except Exception as exc:            # noqa: BLE001 -- a failing point never stops the sweep
            msg = " ".join(str(exc).split()) or type(exc).__name__
            msg = msg.replace(str(case_file), task["case_source"])
            row.update(status="error", error=f"{type(exc).__name__}: {msg}")
        messages = sorted({f"{w.category.__name__}: {' '.join(str(w.message).split())}" for w in caught})
        row["warnings"] = len(caught)
        if messages:
            row["first_warning"] = messages[0][:300]
    row["task_wall_s"] = time.perf_counter() - t0
    row["task_cpu_s"] = time.process_time() - c0
    row["finished_unix_s"] = time.time()
    if recording is not None:
        row["_recording"] = recording
    return row


def _simulated_margin(case) -> tuple[dict, float]:
    """The start design of ``case`` simulated in every task: the critical task's summary and the smallest
    normalised constraint over every task's samples, with every constraint the case sets (stress, deviation,
    torque limits, local buckling, drive limits: :func:`om_flexarm.problem.run.response_constraints`)."""
    worst = None
    for name in [t.name for t in case.task_list]:
        task = case.for_task(name) if case.tasks else case
        response = fa.simulate(task)
        g = float(np.min(response_constraints(task, response, task.initial_diameters_m)[0]))
        if worst is None or g < worst[1]:
            worst = (response.summary(), g)
    return worst


def point_task(spec: SweepSpec, point: Point, simulate_only: bool) -> dict:
    return {"id": point.id, "case_name": spec.case_path.name, "case_source": str(spec.case_path),
            "case_text": spec.case_text, "overrides": list(point.overrides), "simulate_only": simulate_only,
            "optimization": dict(spec.optimization)}


# ------------------------------------------------------------------------------------------ files
def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def read_point(out_dir: Path, point_id: str) -> dict | None:
    path = Path(out_dir) / "points" / f"{point_id}.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def save_point(out_dir: Path, point: Point, row: dict) -> None:
    out_dir = Path(out_dir)
    recording = row.pop("_recording", None)
    if recording is not None:
        rec = out_dir / "recordings" / f"{point.id}.sql"
        _write_atomic(rec, recording)
        row["recording"] = str(Path("recordings") / rec.name)
    row = {"index": point.index, **point.to_dict(), **row}
    _write_atomic(out_dir / "points" / f"{point.id}.json", json.dumps(row, indent=1, default=str).encode())


def _cell(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    return value


def write_table(spec: SweepSpec, points: list[Point], out_dir: Path) -> Path:
    """results.csv: one row per point (finished or not), varied inputs first."""
    out_dir = Path(out_dir)
    rows = [(p, read_point(out_dir, p.id) or {}) for p in points]
    labels = []
    for _, r in rows:
        for label in r.get("design_labels", []):
            if label not in labels:
                labels.append(label)
    keys = [k.key for k in spec.keys]
    head = ["index", "id", "status"] + keys + (["start"] + [f"initial_{l}_mm" for l in labels]
                                               if spec.multistart else [])
    head += ["weight_N"] + [f"{l}_mm" for l in labels]
    head += ["success", "feasible", "constraint_min", "max_deviation_m", "max_abs_stress_Pa", "critical_stress_point",
             "fine_constraint_min", "fine_max_deviation_m", "fine_max_abs_stress_Pa", "fine_worst_constraint",
             "iterations", "model_evaluations", "simulations", "simulation_failures", "ks_rho", "wall_s",
             "task_wall_s", "task_cpu_s", "worker", "warnings", "error", "recording"]
    path = out_dir / "results.csv"
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(head)
    for p, r in rows:
        line = {"index": p.index, "id": p.id, "status": r.get("status", "pending"), "start": p.start,
                **{k: p.inputs.get(k) for k in keys}}
        for i, l in enumerate(labels):
            if p.initial_diameters_m is not None and i < len(p.initial_diameters_m):
                line[f"initial_{l}_mm"] = round(p.initial_diameters_m[i] * 1e3, 6)
            d = r.get("diameters_mm") or []
            if i < len(d):
                line[f"{l}_mm"] = d[i]
        for k in head:
            if k not in line and k in r:
                line[k] = r[k]
        w.writerow([_cell(line.get(k)) for k in head])
    _write_atomic(path, buf.getvalue().encode())
    return path


# ------------------------------------------------------------------------------------------ progress
class Progress:
    """One status line on ``stream``: points done, failed, skipped, elapsed and estimated time left."""

    def __init__(self, name: str, total: int, skipped: int, stream=None, quiet: bool = False):
        self.name, self.total, self.skipped = name, total, skipped
        self.stream = sys.stderr if stream is None else stream
        self.quiet = quiet
        self.done = self.failed = 0
        self.t0 = time.perf_counter()
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    @staticmethod
    def _hms(s: float) -> str:
        s = int(round(s))
        return f"{s // 3600:d}:{s // 60 % 60:02d}:{s % 60:02d}"

    def line(self) -> str:
        elapsed = time.perf_counter() - self.t0
        ran = self.done
        left = self.total - self.skipped - ran
        eta = "?" if ran == 0 else self._hms(elapsed / ran * left)
        finished = self.skipped + ran
        width = 20
        filled = int(width * finished / self.total) if self.total else width
        return (f"sweep {self.name}: [{'#' * filled}{'.' * (width - filled)}] {finished}/{self.total} points "
                f"({self.failed} failed, {self.skipped} already done), elapsed {self._hms(elapsed)}, left {eta}")

    def update(self, failed: bool, note: str = "") -> None:
        self.done += 1
        self.failed += bool(failed)
        self.show(note)

    def show(self, note: str = "") -> None:
        if self.quiet:
            return
        text = self.line()
        if self.tty:
            self.stream.write("\r\033[K" + text)
        else:
            self.stream.write(text + (f"  {note}" if note else "") + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and not self.quiet:
            self.stream.write("\n")
            self.stream.flush()


# ------------------------------------------------------------------------------------------ the sweep
@dataclass
class SweepReport:
    name: str
    out_dir: Path
    table: Path
    total: int
    skipped: int                    # finished in an earlier run
    ran: int                        # finished in this run
    ok: int                         # over the whole sweep
    failed: int                     # failed or error, over the whole sweep
    lost: int
    wall_s: float
    ran_ids: list = field(default_factory=list)


class _NoConnection(Exception):
    pass


async def _identity(address: str, timeout: float):
    from distributed.comm import connect
    try:
        comm = await connect(address, timeout=timeout)
    except OSError as exc:
        raise _NoConnection(" ".join(str(exc).split())[:120]) from None
    try:
        await comm.write({"op": "identity", "reply": True})
        return await comm.read()
    finally:
        comm.abort()


def check_scheduler(address: str, timeout: float = SCHEDULER_TIMEOUT_S) -> dict:
    """The identity of the Dask scheduler at ``address``, or a one-line :class:`ClusterError` within about
    ``timeout`` seconds: a malformed address, no connection, no answer, or a peer that is not a Dask scheduler
    (e.g. a length prefix of exabytes, which Dask's reader would try to allocate)."""
    import asyncio
    what = f"--scheduler {' '.join(str(address).split())[:80]}"
    if not isinstance(address, str) or not address.strip():
        raise ClusterError(f"{what}: expected a Dask scheduler address such as tcp://127.0.0.1:8786")
    try:
        reply = asyncio.run(asyncio.wait_for(_identity(address, timeout), timeout))
    except ValueError as exc:
        raise ClusterError(f"{what}: expected a Dask scheduler address such as tcp://127.0.0.1:8786 "
                             f"({' '.join(str(exc).split())[:120]})") from None
    except _NoConnection as exc:
        raise ClusterError(f"{what}: cannot connect ({exc})") from None
    except (asyncio.TimeoutError, TimeoutError):
        raise ClusterError(f"{what}: no Dask scheduler answered within {timeout:g} s") from None
    except Exception as exc:    # noqa: BLE001 -- MemoryError, CommClosedError, decoding errors of a foreign peer
        raise ClusterError(f"{what}: not a Dask scheduler (its answer is not Dask's protocol: "
                             f"{type(exc).__name__})") from None
    if not isinstance(reply, dict) or reply.get("type") != "Scheduler":
        kind = reply.get("type") if isinstance(reply, dict) else type(reply).__name__
        raise ClusterError(f"{what}: not a Dask scheduler (it says it is {str(kind)[:40]!r})")
    return reply


def _start_client(scheduler, n_workers):
    from distributed import Client, LocalCluster
    if scheduler:
        check_scheduler(scheduler)
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT_S), None
    n = n_workers or os.cpu_count() or 1
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, env=dict(THREAD_ENV),
                           dashboard_address=":0", silence_logs=logging.ERROR)
    return Client(cluster), cluster


def run_sweep(spec: SweepSpec, out_dir, *, simulate_only: bool = False, scheduler: str | None = None,
              n_workers: int | None = None, client=None, retries: int = 2, retry_failed: bool = False,
              quiet: bool = False, stream=None, limit: int | None = None) -> SweepReport:
    """Run every unfinished point of ``spec`` as a Dask task; results in ``out_dir`` (see the module doc).

    ``client``: an existing ``distributed.Client`` (else one on ``scheduler``, else a LocalCluster of
    ``n_workers`` single-threaded processes, default one per core).  ``retries``: resubmissions of a task
    that raised inside Dask (the point's own errors are caught and recorded; a task whose worker died is
    rescheduled by the scheduler, up to its ``allowed-failures``).  ``retry_failed``: also re-run points
    recorded as failed or error.  ``limit``: run at most this many of the unfinished points.
    """
    from distributed import as_completed
    if client is None and not scheduler:
        check_workers(n_workers)
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    for sub in ("points", "recordings"):
        (out_dir / sub).mkdir(parents=True, exist_ok=True)
    points = plan(spec, simulate_only)
    manifest = {"name": spec.name, "description": spec.description, "sweep_file": spec.source,
                "case": str(spec.case_path), "mode": "simulate" if simulate_only else "optimize",
                "optimization": None if simulate_only else spec.optimization,
                "points": [p.to_dict() for p in points]}
    _write_atomic(out_dir / "sweep.json", json.dumps(manifest, indent=1).encode())

    done_status = ("ok",) if retry_failed else FINISHED
    todo = [p for p in points if (read_point(out_dir, p.id) or {}).get("status") not in done_status]
    skipped = len(points) - len(todo)
    if limit is not None:
        todo = todo[:limit]
    progress = Progress(spec.name, len(points), skipped, stream=stream, quiet=quiet)
    ran_ids, lost = [], 0
    own = None
    last_table = 0.0
    try:
        if todo:
            if client is None:
                client, cluster = _start_client(scheduler, n_workers)
                own = (client, cluster)
            progress.t0 = time.perf_counter()       # the estimate counts from the submission, not the start-up
            link = getattr(client, "dashboard_link", None) if own is not None else None
            progress.show(f"(started; {len(todo)} tasks" + (f", dashboard {link})" if link else ")"))
            futures = {}
            for p in todo:
                fut = client.submit(run_point, point_task(spec, p, simulate_only), key=f"om-flexarm-{p.id}",
                                    retries=retries, pure=False)
                futures[fut.key] = (fut, p)
            for fut in as_completed([f for f, _ in futures.values()]):
                _, p = futures.pop(fut.key)
                try:
                    row = fut.result()
                except Exception as exc:        # noqa: BLE001 -- e.g. KilledWorker: lost, run again next time
                    row = {"id": p.id, "status": "lost",
                           "error": f"{type(exc).__name__}: {' '.join(str(exc).split())[:500]}"}
                    lost += 1
                fut.release()
                save_point(out_dir, p, row)
                ran_ids.append(p.id)
                progress.update(row["status"] != "ok", f"{p.id} {row['status']}"
                                + (f": {row['error'][:120]}" if row.get("error") else ""))
                if time.perf_counter() - last_table > 2.0:
                    write_table(spec, points, out_dir)
                    last_table = time.perf_counter()
    finally:
        progress.close()
        table = write_table(spec, points, out_dir)
        if own is not None:
            client, cluster = own
            with contextlib.suppress(Exception):
                client.close()
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close()
    statuses = [(read_point(out_dir, p.id) or {}).get("status") for p in points]
    return SweepReport(name=spec.name, out_dir=out_dir, table=table, total=len(points), skipped=skipped,
                       ran=len(ran_ids), ok=statuses.count("ok"),
                       failed=statuses.count("failed") + statuses.count("error"), lost=lost,
                       wall_s=time.perf_counter() - t0, ran_ids=ran_ids)


def run_serial(spec: SweepSpec, simulate_only: bool = False) -> list[dict]:
    """The sweep's points one by one in this process, without Dask (the reference for the tests)."""
    rows = []
    for p in plan(spec, simulate_only):
        row = run_point(point_task(spec, p, simulate_only))
        row.pop("_recording", None)
        rows.append({"index": p.index, **p.to_dict(), **row})
    return rows
