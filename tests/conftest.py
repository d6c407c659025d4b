"""Fixtures shared by the tests: the paper's case in both readings, the paper's designs, cases with overrides.

Everything is found from this file's location, never from the working directory, so that
``python -m pytest /path/to/repo/tests`` gives the same results from any folder.  A test that needs a working
directory (a command writing files, a script run as written) sets it explicitly with ``tmp_path`` and
``monkeypatch.chdir`` or ``subprocess.run(..., cwd=tmp_path)``.

The package under test is the one in this repository: its root is put first on ``sys.path`` and on the
``PYTHONPATH`` of subprocesses, so that an installed copy elsewhere (an editable install of another checkout,
say) is not what the tests exercise.  ``test_case_loading.py`` checks this.
"""
from __future__ import annotations

import os
import shutil
import sys
import tempfile
import tomllib
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
from hypothesis.configuration import set_hypothesis_home_dir

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "cases"

sys.path.insert(0, str(ROOT))
os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p])

import om_flexarm as fa                                   # noqa: E402  (after the path above)
from om_flexarm.reproduction import PAPER_TABLE1          # noqa: E402

READINGS = {
    "vertical": CASES / "two_link_deploy.toml",           # the default reading of the paper's example
    "horizontal": CASES / "two_link_deploy_horizontal.toml",
}
_HYPOTHESIS_HOME = pytest.StashKey[Path]()
INITIAL_DIAMETER_MM = 50.0     # "The initial design is 50 mm for all design variables" (the paper, section 4)


class PaperDesign(NamedTuple):
    """A design of the paper: the 50 mm start or a row of Table 1 (weight and iterations as published)."""

    label: str
    diameters_mm: np.ndarray         # D11, D12, D21, D22 as published, read-only
    weight_N: float | None           # None for the start (the paper gives no weight for it)
    iterations: int | None

    @property
    def diameters_m(self) -> np.ndarray:
        """The diameters in m (read-only), as the case and the model take them."""
        return _read_only(self.diameters_mm * 1e-3)

    @property
    def diameters_mm_arg(self) -> str:
        """The diameters as the command line's ``--diameters-mm`` takes them, as published: ``54.266,...``."""
        return ",".join(f"{d:.3f}" for d in self.diameters_mm)


def _read_only(values) -> np.ndarray:
    a = np.array(values, dtype=float)
    a.setflags(write=False)
    return a


def _paper_designs() -> dict[str, PaperDesign]:
    designs = {"initial": PaperDesign("initial", _read_only(np.full(4, INITIAL_DIAMETER_MM)), None, None)}
    for label, (weight, diameters_mm, iterations) in PAPER_TABLE1.items():
        designs[label] = PaperDesign(label, _read_only(diameters_mm), weight, iterations)
    return designs


@pytest.hookimpl(trylast=True)
def pytest_configure(config):
    """Hypothesis keeps its example database and caches in ``./.hypothesis``, the working directory (the
    repository when the suite runs from its root); give it a temporary folder of the session instead
    (it writes there while the test modules are collected, before any fixture runs)."""
    config.stash[_HYPOTHESIS_HOME] = home = Path(tempfile.mkdtemp(prefix="om_flexarm-hypothesis-"))
    set_hypothesis_home_dir(home)
    # OpenMDAO writes a '{problem name}_out' folder per Problem into OPENMDAO_WORKDIR, by default the working
    # directory: the suite's go to the session's temporary folder too (subprocesses inherit it)
    os.environ["OPENMDAO_WORKDIR"] = str(home / "openmdao")


def pytest_unconfigure(config):
    home = config.stash.get(_HYPOTHESIS_HOME, None)
    if home is not None:
        set_hypothesis_home_dir(None)
        shutil.rmtree(home, ignore_errors=True)


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository's root folder (absolute)."""
    return ROOT


@pytest.fixture(scope="session")
def paper_case_path() -> Path:
    """Absolute path of the paper's case file, default (vertical-plane) reading."""
    return READINGS["vertical"]


@pytest.fixture(scope="session")
def horizontal_case_path() -> Path:
    """Absolute path of the paper's case in the horizontal-plane reading."""
    return READINGS["horizontal"]


@pytest.fixture(scope="session")
def paper_case(paper_case_path):
    """The paper's case, default reading (a frozen Case: safe to share)."""
    return fa.load_case(paper_case_path)


@pytest.fixture(scope="session")
def horizontal_case(horizontal_case_path):
    """The paper's case, horizontal-plane reading."""
    return fa.load_case(horizontal_case_path)


@pytest.fixture(scope="session")
def paper_case_data(paper_case_path) -> dict:
    """The paper's case file as parsed TOML (shared: copy before changing it)."""
    with open(paper_case_path, "rb") as fh:
        return tomllib.load(fh)


@pytest.fixture(scope="session")
def case_with():
    """``case_with(*overrides, reading="vertical")``: the paper's case with ``--set``-style overrides;
    ``reading`` is "vertical" (the default case file) or "horizontal"."""
    def load(*overrides: str, reading: str = "vertical"):
        return fa.load_case(READINGS[reading], list(overrides))
    return load


@pytest.fixture(scope="session")
def paper_designs() -> dict[str, PaperDesign]:
    """The paper's designs by label: "initial" (50 mm) and Table 1's "KS-10", "KS-30", "KS-50", "MCC"
    (from ``om_flexarm.reproduction.PAPER_TABLE1``)."""
    return _paper_designs()


@pytest.fixture(scope="session")
def initial_design(paper_designs) -> PaperDesign:
    """The paper's 50 mm start."""
    return paper_designs["initial"]


@pytest.fixture(scope="session")
def mcc_design(paper_designs) -> PaperDesign:
    """Table 1's MCC optimum, the paper's lightest design."""
    return paper_designs["MCC"]
