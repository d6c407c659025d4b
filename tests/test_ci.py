"""The CI script .ci/run fails when pytest does, exit 5 (no test collected) included."""
import os
import stat
import subprocess
from pathlib import Path

import pytest

SHIM = """#!/bin/sh
# stands in for python: records its arguments; `-m pytest` exits with $PYTEST_EXIT, anything else with 0
echo "$*" >> "{log}"
if [ "$1" = "-m" ] && [ "$2" = "pytest" ]; then exit "$PYTEST_EXIT"; fi
exit 0
"""


@pytest.mark.parametrize("pytest_exit", [0, 1, 5])
def test_ci_run_returns_the_exit_code_of_pytest(pytest_exit, repo_root, tmp_path):
    bin_dir, log = tmp_path / "bin", tmp_path / "calls.log"
    bin_dir.mkdir()
    shim = bin_dir / "python"
    shim.write_text(SHIM.format(log=log))
    shim.chmod(shim.stat().st_mode | stat.S_IXUSR)
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}", PYTEST_EXIT=str(pytest_exit))
    run = subprocess.run(["bash", str(repo_root / ".ci" / "run")], cwd=tmp_path, env=env, capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == pytest_exit, run.stderr
    calls = log.read_text().splitlines()
    assert calls[-1] == "-m pytest -q -n 2 --dist loadscope"   # the README's test command ran last, nothing after it


def test_the_suite_leaves_no_openmdao_output_folders_in_the_repository(repo_root, paper_case):
    """OpenMDAO writes a '<problem>_out' folder for every Problem into its work directory; conftest points that
    at the session's temporary folder, so that running the suite does not litter the checkout."""
    import openmdao.api as om
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("c", om.ExecComp("y = 2 * x"))
    prob.setup()
    prob.run_model()
    out = Path(prob.get_outputs_dir()).resolve()
    assert Path(os.environ["OPENMDAO_WORKDIR"]).resolve() in out.parents
    assert repo_root not in out.parents
