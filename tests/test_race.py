"""Two runs racing for one recording file: exactly one claims it, the other is refused, the file is readable.

Pairs of runs (two forked processes) started 0-5 ms apart on one file each time: build_problem claims the
file by an exclusive create (om_flexarm.problem.recording.create_recording); the winner runs the model and
records its final case, the loser gets RecorderExistsError before anything is written.  The default suite
races 12 pairs of whole runs and 50 pairs of claims; ``-m slow`` races 50 pairs of whole runs (~1-2 min)."""
import multiprocessing as mp
import time

import openmdao.api as om
import pytest

CASE = "cases/two_link_deploy_horizontal.toml"


def _worker(conn):
    import om_flexarm as fa
    from om_flexarm.problem.recording import RecorderExistsError
    case = fa.load_case(CASE, ["simulation.n_time_points=21"])
    conn.send("ready")
    while True:
        job = conn.recv()
        if job is None:
            return
        path, start = job
        while time.monotonic() < start:
            pass
        try:
            prob = fa.build_problem(case, "mcc", recorder=path, maxiter=1)
        except RecorderExistsError:
            conn.send("refused")
            continue
        except Exception as exc:      # anything else is a failure of the promise
            conn.send(f"error {type(exc).__name__}: {exc}")
            continue
        prob.run_model()
        prob.record("final")
        prob.cleanup()
        conn.send("recorded")


@pytest.fixture(scope="module")
def workers():
    ctx = mp.get_context("fork")
    pipes, procs = [], []
    for _ in range(2):
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_worker, args=(child,), daemon=True)
        proc.start()
        pipes.append(parent)
        procs.append(proc)
    for pipe in pipes:
        assert pipe.poll(120) and pipe.recv() == "ready"
    yield pipes
    for pipe, proc in zip(pipes, procs):
        pipe.send(None)
        proc.join(10)


def _race(tmp_path, workers, pairs):
    for i in range(pairs):
        path = str(tmp_path / f"race{i}.sql")
        offset = (i % 6) * 1e-3                      # 0..5 ms apart, either one first
        start = time.monotonic() + 0.05
        first, second = (workers[0], workers[1]) if i % 2 else (workers[1], workers[0])
        first.send((path, start))
        second.send((path, start + offset))
        outcomes = sorted(pipe.recv() for pipe in workers)
        assert outcomes == ["recorded", "refused"], (i, outcomes)
        reader = om.CaseReader(path)
        assert reader.list_cases("problem", out_stream=None) == ["final"]


def test_racing_runs_one_refused_file_always_readable(tmp_path, workers):
    _race(tmp_path, workers, 12)


@pytest.mark.slow
def test_fifty_racing_runs_one_refused_file_always_readable(tmp_path, workers):
    _race(tmp_path, workers, 50)


def _claimer(path, start, queue):
    from om_flexarm.problem.recording import RecorderExistsError, create_recording
    while time.monotonic() < start:
        pass
    try:
        create_recording(path)
        queue.put("claimed")
    except RecorderExistsError:
        queue.put("refused")


def test_fifty_racing_claims_exactly_one_wins(tmp_path):
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    for i in range(50):
        path = tmp_path / f"claim{i}.sql"
        start = time.monotonic() + 0.02
        procs = [ctx.Process(target=_claimer, args=(path, start + d, queue)) for d in (0.0, (i % 6) * 1e-3)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(30)
        assert sorted(queue.get(timeout=10) for _ in procs) == ["claimed", "refused"], i
        assert path.is_file()
