"""The figures' one reader of recordings: a file it cannot use is one line (RecordingError) naming it, at the
command line exit status 2; a killed run's partial file plots what it holds."""
import contextlib
import os
import shutil
import sqlite3
import warnings
from pathlib import Path

import openmdao.api as om
import pytest

import om_flexarm as fa
from om_flexarm.cli import main
from om_flexarm.figures.recordings import RecordingError, read_run, recorded_design

ROOT = Path(__file__).resolve().parents[1]
CASE = str(ROOT / "cases" / "two_link_deploy_horizontal.toml")


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "full.sql"
    prob = fa.build_problem(fa.load_case(CASE, ["simulation.n_time_points=41"]), "mcc", recorder=path, maxiter=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fa.run_problem(prob)
    return path


def _copy_without(src, dst, tables):
    shutil.copy(src, dst)
    with contextlib.closing(sqlite3.connect(dst)) as db:
        for table in tables:
            db.execute(f"DELETE FROM {table}")
        db.commit()
    return dst


def _unusable(kind, d, full):
    data = full.read_bytes()
    path = d / f"{kind}.sql"
    if kind == "text":
        path.write_text("not a recording\n")
    elif kind == "empty":          # also what a run killed right after claiming its file leaves
        path.write_bytes(b"")
    elif kind == "random":
        path.write_bytes(os.urandom(4096))
    elif kind == "half":
        path.write_bytes(data[:len(data) // 2])
    elif kind == "100_bytes":
        path.write_bytes(data[:100])
    elif kind == "unrelated":
        prob = om.Problem(reports=False)
        prob.model.add_subsystem("c", om.ExecComp("y = 2 * x"))
        prob.driver.add_recorder(om.SqliteRecorder(str(path)))
        prob.setup()
        prob.run_driver()
        prob.cleanup()
    elif kind == "killed_before_first_case":
        _copy_without(full, path, ["driver_iterations", "problem_cases"])
    return path


@pytest.mark.parametrize("kind", ["text", "empty", "random", "half", "100_bytes", "unrelated",
                                  "killed_before_first_case"])
def test_unusable_recording_is_one_line(kind, tmp_path, recording, capsys):
    path = _unusable(kind, tmp_path, recording)
    with pytest.raises(RecordingError) as err:
        recorded_design(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)
    if kind != "killed_before_first_case":
        with pytest.raises(RecordingError):
            read_run(path)
    capsys.readouterr()
    assert main(["plot", str(path), "--out-dir", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    # the error is one line (a figure drawn before it may add a matplotlib warning line: issue 10's noise)
    assert err[-1].startswith("om-flexarm: error: ") and str(path) in err[-1], err
    assert all(line.startswith("om-flexarm: ") for line in err) and "Traceback" not in "\n".join(err)


def test_killed_runs_partial_file_plots_what_it_holds(tmp_path, recording, capsys):
    path = _copy_without(recording, tmp_path / "partial.sql", ["problem_cases"])
    run = read_run(path)
    assert len(run["weight_N"]) >= 1 and "t_s" not in run
    assert recorded_design(path)[2].startswith("last recorded design")
    capsys.readouterr()
    assert main(["plot", str(path), "--out-dir", str(tmp_path / "out")]) == 0
    written = capsys.readouterr().out.split()
    assert written and all(Path(p).is_file() for p in written)
