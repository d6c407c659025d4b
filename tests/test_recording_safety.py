"""Recorder files: an existing one is refused unless overwrite; a killed run keeps every finished case."""
import os
import re
import signal
import subprocess
import sys
import time
import openmdao.api as om
import pytest

import om_flexarm as fa
from om_flexarm.cli import main
from om_flexarm.problem.recording import RecorderExistsError



@pytest.fixture(scope="module")
def case_file(horizontal_case_path):
    return str(horizontal_case_path)


def test_build_problem_refuses_an_existing_file(tmp_path, horizontal_case):
    path = tmp_path / "run.sql"
    path.write_bytes(b"precious")
    case = horizontal_case
    with pytest.raises(RecorderExistsError, match="run.sql: the recording file exists"):
        fa.build_problem(case, recorder=path)
    assert path.read_bytes() == b"precious"
    prob = fa.build_problem(case, recorder=path, overwrite=True)
    prob.run_model()
    prob.cleanup()
    assert om.CaseReader(str(path)).list_cases("driver", out_stream=None) == []


def test_command_line_refuses_with_one_line_and_overwrites_when_asked(tmp_path, capsys, case_file):
    path = tmp_path / "run.sql"
    path.write_bytes(b"precious")
    argv = ["optimize", case_file, "--record", str(path), "--maxiter", "1", "--quiet"]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "run.sql: the recording file exists" in err and "--overwrite" in err and "\n" not in err
    assert path.read_bytes() == b"precious"
    main(argv + ["--overwrite"])
    assert om.CaseReader(str(path)).list_cases("driver", recurse=False, out_stream=None)


def test_killed_run_keeps_every_finished_iteration(tmp_path, case_file):
    """SIGKILL a real `om-flexarm optimize` after a few iterations; the file reads back with every case."""
    path = tmp_path / "killed.sql"
    # TMPDIR: the killed process cannot remove its temporary folder; it is left in tmp_path, not in /tmp
    proc = subprocess.Popen([sys.executable, "-m", "om_flexarm.cli", "optimize", case_file, "--record", str(path)],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, cwd=tmp_path,
                            env=dict(os.environ, TMPDIR=str(tmp_path)))
    evals, deadline = 0, time.monotonic() + 120
    try:
        for line in proc.stdout:
            m = re.match(r"\s+iter\s+(\d+)\s+evals\s+(\d+)", line)
            if m:
                evals = int(m.group(2))
                if int(m.group(1)) >= 4:
                    break
            assert time.monotonic() < deadline
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
    assert proc.returncode == -signal.SIGKILL
    assert evals >= 5
    reader = om.CaseReader(str(path))
    cases = reader.get_cases("driver", recurse=False)
    assert len(cases) >= evals                       # every evaluation reported before the kill
    assert reader.list_cases("problem", out_stream=None) == []      # the run never finished
    last = cases[evals - 1]
    assert last.get_val("geometry.weight", units="N")[0] > 0
    assert last.get_val("design.D", units="mm").shape == (4,)
