"""om-flexarm sweep: Dask results equal serial runs, resume after a kill, failing points, sweep-file errors.

Cheap settings throughout: the implicit trapezoidal rule at 1.25 ms and N_t = 51 (one ks-adaptive
optimisation of the paper's case then takes ~1 s of CPU).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from om_flexarm.sweep.plan import latin_hypercube, plan  # noqa: E402
from om_flexarm.sweep.runner import THREAD_ENV, read_point, run_sweep  # noqa: E402
from om_flexarm.sweep.spec import SweepError, load_sweep  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "two_link_deploy.toml"
FAST = ['simulation.integrator="trapezoidal"', "simulation.max_step_s=1.25e-3", "simulation.n_time_points=51"]


def write_sweep(path: Path, body: str, fixed=FAST) -> Path:
    path.write_text(f'name = "{path.stem}"\ncase = {json.dumps(str(CASE))}\nset = {json.dumps(list(fixed))}\n'
                    + body)
    return path


DURATIONS = """
[vary]
method = "list"
[vary.keys]
"trajectory.duration_s" = [0.45, 0.5, 0.55, 0.6]
[optimization]
aggregation = "ks-adaptive"
"""


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


def test_four_points_on_two_processes_equal_the_runs_one_by_one(tmp_path, client):
    spec = load_sweep(write_sweep(tmp_path / "four.toml", DURATIONS))
    report = run_sweep(spec, tmp_path / "out", client=client, quiet=True)
    assert (report.total, report.ran, report.ok, report.failed) == (4, 4, 4, 0)
    # the reference: the same points one by one, in a fresh process with single-threaded BLAS like the
    # workers (multi-threaded BLAS changes the optimum in the 11th digit)
    env = dict(os.environ, PYTHONPATH=str(ROOT), **THREAD_ENV)
    code = ("import json, sys; from om_flexarm.sweep.spec import load_sweep; from om_flexarm.sweep.runner import "
            "run_serial; print(json.dumps(run_serial(load_sweep(sys.argv[1]))))")
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "four.toml")], capture_output=True, text=True,
                          env=env, check=True)
    serial = json.loads(proc.stdout.splitlines()[-1])
    assert len({s["pid"] for s in serial}) == 1
    rows = [read_point(tmp_path / "out", p.id) for p in plan(spec)]
    assert len({r["pid"] for r in rows}) == 2                     # both worker processes took points
    assert all(r["pid"] != os.getpid() for r in rows)
    for r, s in zip(rows, serial):
        assert r["status"] == s["status"] == "ok"
        assert r["weight_N"] == s["weight_N"]                     # bitwise: fixed-step, deterministic
        assert r["diameters_mm"] == s["diameters_mm"]
        assert r["iterations"] == s["iterations"]
        assert (tmp_path / "out" / r["recording"]).stat().st_size > 0
    weights = [r["weight_N"] for r in rows]
    assert weights == sorted(weights, reverse=True)               # a slower motion needs a lighter arm
    import csv
    table = list(csv.DictReader((tmp_path / "out" / "results.csv").open()))
    assert [float(t["trajectory.duration_s"]) for t in table] == [0.45, 0.5, 0.55, 0.6]
    assert [float(t["weight_N"]) for t in table] == weights


def test_a_killed_sweep_resumes_without_redoing_finished_points(tmp_path, client):
    body = DURATIONS.replace("0.45, 0.5, 0.55, 0.6", "0.5, 0.55, 0.6, 0.65, 0.7, 0.75") + "tol = 1e-3\n"
    sweep = write_sweep(tmp_path / "killed.toml", body)
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.Popen([sys.executable, "-m", "om_flexarm", "sweep", str(sweep), "--workers", "1",
                             "--out", str(out), "--quiet"], cwd=tmp_path, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 90
        while len(list((out / "points").glob("*.json"))) < 2:
            assert proc.poll() is None, "the sweep ended before it could be killed"
            assert time.monotonic() < deadline, "no point finished in 90 s"
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)            # the sweep and its LocalCluster worker, mid-task
        proc.wait()
    before = {p.name: (p.stat().st_mtime_ns, p.read_bytes()) for p in (out / "points").glob("*.json")}
    assert 2 <= len(before) < 6
    spec = load_sweep(sweep)
    report = run_sweep(spec, out, client=client, quiet=True)
    assert report.skipped == len(before)
    assert report.ran == 6 - len(before)
    assert not set(report.ran_ids) & {n[:-5] for n in before}     # no finished point redone
    assert (report.ok, report.failed) == (6, 0)
    for name, (mtime, data) in before.items():
        p = out / "points" / name
        assert (p.stat().st_mtime_ns, p.read_bytes()) == (mtime, data)
    again = run_sweep(spec, out, client=client, quiet=True)      # everything finished: nothing runs
    assert (again.skipped, again.ran) == (6, 0)


def test_a_failing_point_is_recorded_with_its_reason_and_the_others_complete(tmp_path, client):
    body = DURATIONS.replace("0.45, 0.5, 0.55, 0.6", "0.5, -1.0, 0.6") + "tol = 1e-3\n"
    spec = load_sweep(write_sweep(tmp_path / "fails.toml", body))
    report = run_sweep(spec, tmp_path / "out", client=client, quiet=True)
    rows = [read_point(tmp_path / "out", p.id) for p in plan(spec)]
    assert [r["status"] for r in rows] == ["ok", "error", "ok"]
    assert rows[1]["error"].startswith("CaseError: ")
    assert "trajectory.duration_s" in rows[1]["error"] and "-1.0" in rows[1]["error"]
    assert str(CASE) in rows[1]["error"]                          # the case file, not the worker's temporary copy
    assert (report.ok, report.failed) == (2, 1)


def test_simulate_only_records_a_failed_simulation(tmp_path, client):
    body = """
[vary]
method = "list"
[vary.keys]
"links.*.outer_diameters_m" = [[0.05, 0.05], [0.005, 0.005]]
"""
    spec = load_sweep(write_sweep(tmp_path / "sim.toml", body, fixed=['model.gravity_m_s2=[0.0, -9.81]']))
    report = run_sweep(spec, tmp_path / "out", client=client, quiet=True, simulate_only=True)
    rows = [read_point(tmp_path / "out", p.id) for p in plan(spec, simulate_only=True)]
    assert rows[0]["status"] == "ok" and rows[0]["max_deviation_m"] > 1e-3      # 50 mm: 1.5 mm, infeasible
    assert rows[0]["feasible"] is False
    # 5 mm: esdirk4 integrates it, and the model refuses the result (rk4 at 0.1 ms diverged: SimulationError)
    assert rows[1]["status"] == "error" and rows[1]["error"].startswith("ValidityError: ")
    assert "small-deformation range" in rows[1]["error"]
    assert (report.ok, report.failed) == (1, 1)
    # simulate-only and optimise are different runs: different ids
    assert {p.id for p in plan(spec)}.isdisjoint(p.id for p in plan(spec, simulate_only=True))


def test_points_are_deterministic_and_the_latin_hypercube_is_stratified(tmp_path):
    body = """
[vary]
method = "lhs"
n = 8
seed = 3
[vary.keys]
"trajectory.duration_s" = { lower = 0.25, upper = 1.0 }
"links.2.tip_mass_kg" = { lower = 0.5, upper = 3.0 }
[multistart]
n = 3
seed = 7
lower_m = 0.03
upper_m = 0.08
"""
    a = plan(load_sweep(write_sweep(tmp_path / "a.toml", body)))
    b = plan(load_sweep(write_sweep(tmp_path / "b.toml", body)))
    assert len(a) == 24
    assert [p.to_dict() for p in a] == [p.to_dict() for p in b]
    c = plan(load_sweep(write_sweep(tmp_path / "c.toml", body.replace("seed = 3", "seed = 4"))))
    assert [p.id for p in a] != [p.id for p in c]
    for d in range(3):
        col = [row[d] for row in latin_hypercube(10, 3, seed=11)]
        assert sorted(int(u * 10) for u in col) == list(range(10))          # one point per stratum
    starts = {p.initial_diameters_m for p in a}
    assert len(starts) == 3 and all(0.03 <= d <= 0.08 for s in starts for d in s)
    # the same start for every varied point (common random numbers), the varied values inside their bounds
    assert all(p.initial_diameters_m == a[p.start].initial_diameters_m for p in a)
    assert all(0.25 <= p.inputs["trajectory.duration_s"] <= 1.0 for p in a)


GOOD = {"vary": {"method": "grid", "keys": {"trajectory.duration_s": [0.5]}}}


@pytest.mark.parametrize("body, where", [
    ('[vary]\nmethod = "random"\n[vary.keys]\n"trajectory.duration_s" = [0.5]\n', "vary.method"),
    ('[vary.keys]\n"trajectory.duraton_s" = [0.5]\n', 'vary.keys."trajectory.duraton_s"'),
    ('[vary.keys]\n"links.3.tip_mass_kg" = [0.5]\n', 'vary.keys."links.3.tip_mass_kg"'),
    ('[vary.keys]\n"trajectory.duration_s" = []\n', 'vary.keys."trajectory.duration_s"'),
    ('[vary.keys]\n"trajectory.duration_s" = {start = 0.25, stop = 1.0}\n', 'vary.keys."trajectory.duration_s"'),
    ('[vary]\nmethod = "list"\n[vary.keys]\n"trajectory.duration_s" = [0.5, 0.6]\n'
     '"links.2.tip_mass_kg" = [1.0]\n', 'vary.keys."links.2.tip_mass_kg"'),
    ('[vary]\nmethod = "lhs"\n[vary.keys]\n"trajectory.duration_s" = {lower = 0.25, upper = 1.0}\n', "vary.n"),
    ('[vary]\nmethod = "lhs"\nn = 4\n[vary.keys]\n"trajectory.duration_s" = {lower = 1.0, upper = 0.25}\n',
     'vary.keys."trajectory.duration_s"'),
    ('[multistart]\nn = 0\n', "multistart.n"),
    ('[multistart]\nn = 4\nupper_m = 0.5\n', "multistart.upper_m"),
    ('[multistart]\nn = 4\nkey = "links.1.tip_mass_kg"\n', "multistart.key"),
    ('[optimization]\naggregation = "kss"\n', "optimization.aggregation"),
    ('[optimization]\nmaxiter = 0\n', "optimization.maxiter"),
    ('[optimization]\nmax_iter = 10\n', "optimization.max_iter"),
    ('colour = "red"\n', "colour"),
])
def test_sweep_file_errors_are_one_line_naming_the_key(tmp_path, body, where):
    path = write_sweep(tmp_path / "bad.toml", body)
    with pytest.raises(SweepError) as err:
        load_sweep(path)
    msg = str(err.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: {where}: ") or msg.startswith(f"{path}: {where}"), msg


def test_sweep_file_errors_of_the_case_and_the_command_line(tmp_path):
    bad_set = write_sweep(tmp_path / "bad_set.toml", "", fixed=["simulation.n_time_point=51"])
    no_case = tmp_path / "no_case.toml"
    no_case.write_text('name = "x"\ncase = "missing.toml"\n')
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for path, words in ((bad_set, ["set:", "n_time_point", "unknown key"]), (no_case, ["case:", "missing.toml"])):
        proc = subprocess.run([sys.executable, "-m", "om_flexarm", "sweep", str(path), "--dry-run"],
                              capture_output=True, text=True, env=env, cwd=tmp_path)
        assert proc.returncode == 2
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"om-flexarm: error: {path}: "), proc.stderr
        assert all(w in lines[0] for w in words), lines[0]


@pytest.mark.slow
def test_an_infeasible_setting_fails_that_point_only(tmp_path, client):
    body = DURATIONS.replace('"trajectory.duration_s" = [0.45, 0.5, 0.55, 0.6]',
                             '"constraints.max_deviation_m" = [1e-3, 2e-5]') + "maxiter = 50\n"
    spec = load_sweep(write_sweep(tmp_path / "infeasible.toml", body))
    run_sweep(spec, tmp_path / "out", client=client, quiet=True)
    rows = [read_point(tmp_path / "out", p.id) for p in plan(spec)]
    assert rows[0]["status"] == "ok"
    assert rows[1]["status"] == "failed" and rows[1]["error"].startswith("not converged")


@pytest.mark.slow
def test_a_worker_killed_mid_task_has_its_task_retried(tmp_path, client):
    body = DURATIONS.replace("0.45, 0.5, 0.55, 0.6", "0.5, 0.6")
    # rk4 at 0.1 ms: ~8 s per point, so that a worker is still busy when it is killed (esdirk4 takes ~1 s)
    spec = load_sweep(write_sweep(tmp_path / "retry.toml", body,
                                  fixed=['simulation.integrator="rk4"', "simulation.max_step_s=1e-4"]))
    pids = client.run(os.getpid)
    import threading
    killed = []

    def kill_one():
        time.sleep(3.0)
        busy = [w for w, keys in client.processing().items() if keys]
        killed.append(pids[busy[0]])
        os.kill(pids[busy[0]], signal.SIGKILL)

    t = threading.Thread(target=kill_one)
    t.start()
    report = run_sweep(spec, tmp_path / "out", client=client, quiet=True)
    t.join()
    rows = [read_point(tmp_path / "out", p.id) for p in plan(spec)]
    assert (report.ok, report.lost) == (2, 0)
    assert all(r["status"] == "ok" for r in rows)
    assert killed and killed[0] not in {r["pid"] for r in rows}


def test_grid_values_keep_integer_keys_integer(tmp_path):
    body = ('[vary.keys]\n"simulation.n_time_points" = { start = 51, stop = 201, num = 4 }\n'
            '"links.2.tip_mass_kg" = { start = 0.5, stop = 1.5, num = 3 }\n')
    points = plan(load_sweep(write_sweep(tmp_path / "ints.toml", body)))
    assert [p.inputs["simulation.n_time_points"] for p in points[::3]] == [51, 101, 151, 201]
    assert [p.inputs["links.2.tip_mass_kg"] for p in points[:3]] == [0.5, 1.0, 1.5]
    assert points[0].overrides[-2:] == ("simulation.n_time_points=51", "links.2.tip_mass_kg=0.5")


def test_a_simulate_only_point_is_judged_on_every_task_and_every_constraint(tmp_path, capsys):
    """A multi-task case: the point's smallest constraint is the worst over all its tasks, as the simulate
    command reports each task's (every constraint of the case, torque limits and buckling included)."""
    from om_flexarm.cli import main
    from om_flexarm.sweep.runner import run_point
    case = ROOT / "cases" / "two_link_pick_and_place.toml"
    row = run_point({"id": "p", "case_name": case.name, "case_source": str(case), "case_text": case.read_text(),
                     "overrides": FAST, "simulate_only": True, "optimization": None})
    assert row["status"] == "ok", row["error"]
    assert main(["simulate", str(case), "--json", *sum((["--set", o] for o in FAST), [])]) == 0
    tasks = json.loads(capsys.readouterr().out)["tasks"]
    margins = {n: t["sampled_constraint_min"] for n, t in tasks.items()}
    assert len(margins) == 3 and max(margins.values()) - min(margins.values()) > 1e-3   # the tasks differ
    assert row["constraint_min"] == pytest.approx(min(margins.values()), rel=1e-12)
    critical = min(margins, key=margins.get)
    assert row["max_deviation_m"] == pytest.approx(tasks[critical]["max_deviation_m"], rel=1e-12)
