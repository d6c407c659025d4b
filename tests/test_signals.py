"""Ctrl-C (SIGINT) and SIGTERM during `om-flexarm optimize --record`: one line saying the run was
interrupted and what the recording holds, exit status 130 / 143, no traceback, the recording readable."""
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import openmdao.api as om
import pytest

ROOT = Path(__file__).resolve().parents[1]
CASE = str(ROOT / "cases" / "two_link_deploy_horizontal.toml")


def _default_sigint():
    """In the child: SIGINT back to its default.  A shell starts background jobs with SIGINT ignored, and
    Python then installs no KeyboardInterrupt handler: the suite run as `pytest &` would see the signal lost."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _driver_cases(path) -> int:
    try:
        with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=1) as db:
            return db.execute("SELECT COUNT(*) FROM driver_iterations").fetchone()[0]
    except sqlite3.Error:
        return 0


@pytest.mark.parametrize("sig, code, name", [(signal.SIGINT, 130, "SIGINT"), (signal.SIGTERM, 143, "SIGTERM")])
def test_interrupted_run_says_so_in_one_line(tmp_path, sig, code, name):
    path = tmp_path / "run.sql"
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, "-m", "om_flexarm", "optimize", CASE, "--record", str(path), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=env,
                            preexec_fn=_default_sigint)
    deadline = time.monotonic() + 120
    try:
        while _driver_cases(path) < 2:
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    lines = [line for line in err.strip().splitlines() if "warning:" not in line]
    assert proc.returncode == code, err
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"om-flexarm: interrupted ({name}); the recording {path} holds ")
    assert "driver case" in lines[0] and "(no final case)" in lines[0]
    cases = om.CaseReader(str(path)).get_cases("driver", recurse=False)
    assert len(cases) >= 2
