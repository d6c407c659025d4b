"""The first compilation of the kernels says so once on stderr, and a simulation's reported time leaves it out
(om_flexarm.model.compiling)."""
import io
import json
import os
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np
import pytest

from om_flexarm.model import compiling, kernel

ROOT = Path(__file__).resolve().parents[1]
needs_numba = pytest.mark.skipif(not kernel.HAVE_NUMBA, reason="numba not installed")


class PlanarInvariants:       # stands for a NamedTuple class of the planar kernel
    __module__ = "om_flexarm.model.kernel"


class SpatialInvariants:
    __module__ = "om_flexarm.model.spatial.kernel"


def test_the_kind_of_a_kernel_is_that_of_its_module_or_of_its_invariants():
    assert compiling.kind_of("om_flexarm.model.kernel") == "planar"
    assert compiling.kind_of("om_flexarm.model.kernel_tangent") == "planar"
    assert compiling.kind_of("om_flexarm.model.spatial.kernel") == "spatial"
    assert compiling.kind_of("numpy.linalg") is None
    assert compiling.kind_of("om_flexarm.model.integrators", (PlanarInvariants,)) == "planar"
    assert compiling.kind_of("om_flexarm.model.integrators", (PlanarInvariants, SpatialInvariants)) == "spatial"


def test_one_line_per_kind_and_only_the_outermost_compilation_is_timed(monkeypatch):
    monkeypatch.setattr(compiling, "_announced", set())
    monkeypatch.setattr(compiling, "_depth", [0])
    stream = io.StringIO()
    before = compiling.seconds()
    clock = compiling.Stopwatch()
    t0 = time.perf_counter()
    compiling.compile_started("om_flexarm.model.integrators", (SpatialInvariants,), stream)
    compiling.compile_started("om_flexarm.model.spatial.kernel", (), stream)     # nested: a callee
    time.sleep(0.05)
    compiling.compile_ended()
    compiling.compile_started("om_flexarm.model.kernel", (), stream)             # nested, another kind
    compiling.compile_ended()
    compiling.compile_ended()
    inner = time.perf_counter() - t0
    compiling.compile_started("om_flexarm.model.spatial.kernel", (), stream)     # a second outermost one
    compiling.compile_ended()
    compiling.compile_started("numba.np.arraymath", (), stream)                  # not ours: no line
    compiling.compile_ended()
    assert stream.getvalue().splitlines() == [compiling.notice("spatial")]
    assert "spatial kernels once for this installation (about" in compiling.notice("spatial")
    spent = compiling.seconds() - before
    assert 0.05 <= spent <= inner + 0.05
    assert clock.elapsed() <= time.perf_counter() - t0 - 0.05 + 1e-3


@needs_numba
def test_a_real_first_compilation_is_announced_and_left_out_of_the_time(monkeypatch, capsys):
    """A kernel-like function of a planar module, compiled here (no cache): one line, and its compilation in
    :func:`compiling.seconds`."""
    from numba import njit
    monkeypatch.setattr(compiling, "_announced", set())
    code = compile("def probe(x):\n    s = 0.0\n    for v in x:\n        s += v * v\n    return s\n",
                   "om_flexarm/model/kernel.py", "exec")
    namespace = {"__name__": "om_flexarm.model.kernel"}
    exec(code, namespace)
    probe = njit(namespace["probe"])
    clock = compiling.Stopwatch()
    t0 = time.perf_counter()
    assert probe(np.arange(4.0)) == 14.0
    raw = time.perf_counter() - t0
    assert probe(np.arange(3.0)) == 5.0                 # compiled: no line, no compile time
    err = capsys.readouterr().err.splitlines()
    assert err == [compiling.notice("planar")]
    assert 0.0 < raw - clock.elapsed() <= raw


def _run(code, cache):
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT,
                          timeout=600)


@needs_numba
def test_a_fresh_cache_compiles_once_and_says_so_once(tmp_path):
    code = ("import numpy as np\nfrom om_flexarm.model import kernel\n"
            "A = np.array([[4.0, 1.0], [1.0, 3.0]]); x = np.zeros(2)\n"
            "kernel.chol_solve(A, np.array([1.0, 2.0]), 0, 2, np.zeros(4), x)\n"
            "assert np.allclose(A @ x, [1.0, 2.0])\n")
    first, second = _run(code, tmp_path), _run(code, tmp_path)
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert [line for line in first.stderr.splitlines() if "compiling" in line] == [compiling.notice("planar")]
    assert "compiling" not in second.stderr


@pytest.mark.slow
@needs_numba
@pytest.mark.parametrize("case, kind", [("two_link_deploy.toml", "planar"), ("scara_pick.toml", "spatial")])
def test_the_first_simulation_says_so_and_reports_its_time_without_the_compilation(tmp_path, case, kind):
    code = ("import json, sys, time\nt0 = time.perf_counter()\n"
            "from om_flexarm import load_case, simulate\n"
            f"r = simulate(load_case('cases/{case}'))\n"
            "print(json.dumps({'wall_s': r.wall_s, 'total_s': time.perf_counter() - t0}))\n")
    first, second = _run(code, tmp_path), _run(code, tmp_path)
    assert first.returncode == 0 and second.returncode == 0, first.stderr + second.stderr
    assert [line for line in first.stderr.splitlines() if "compiling" in line] == [compiling.notice(kind)]
    assert "compiling" not in second.stderr
    cold, warm = json.loads(first.stdout), json.loads(second.stdout)
    assert cold["total_s"] > 10.0 * cold["wall_s"]          # the compilation is in the process, not in the time
    assert cold["wall_s"] < 3.0 * warm["wall_s"] + 1.0


@needs_numba
def test_an_entry_point_is_the_kernels_compiled_code_without_its_dispatch(paper_case, mcc_design):
    """compiling.entry: the same state rates as a call through numba's dispatcher, at a generic state, for the
    invariants NamedTuple of the paper's arm; a pure-Python function comes back as it is."""
    from om_flexarm.model.dynamics import ArmDynamics
    dyn = ArmDynamics(paper_case.arm(mcc_design.diameters_m))
    arm = kernel.pack(dyn)
    work, n = kernel.workspace(arm, dyn.n), dyn.n
    x = np.random.default_rng(3).uniform(-1.0, 1.0, 2 * n) * 1e-3
    tau = np.array([2.0, -1.0])
    through_dispatch, direct = np.zeros(2 * n), np.zeros(2 * n)
    kernel.torque_rates(arm, work, x, tau, through_dispatch)
    compiling.entry(kernel.torque_rates, arm, work, x, tau, direct)(arm, work, x, tau, direct)
    assert np.any(through_dispatch[n:] != 0.0)
    assert np.array_equal(direct, through_dispatch)

    def plain(a):
        return a
    assert compiling.entry(plain, 1.0) is plain


def test_a_compilation_under_the_compiler_lock_is_timed_until_the_lock_is_released(monkeypatch):
    """numba writes its cache after the compile event, still holding its compiler lock: that time is the
    compilation's, not the simulation's."""
    monkeypatch.setattr(compiling, "_announced", {"planar", "spatial"})
    monkeypatch.setattr(compiling, "_depth", [0])
    before = compiling.seconds()
    t0 = time.perf_counter()
    compiling.lock_acquired()
    compiling.compile_started("om_flexarm.model.spatial.kernel", (), io.StringIO())
    compiling.compile_ended()
    time.sleep(0.05)                    # numba saving the machine code to its cache
    assert compiling.seconds() == before
    compiling.lock_released()
    spent = compiling.seconds() - before
    assert 0.05 <= spent <= time.perf_counter() - t0
    compiling.lock_acquired()           # a cache load (no compilation under the lock): no time
    compiling.lock_released()
    assert compiling.seconds() == before + spent


def test_without_numba_the_package_imports_and_the_numpy_kernel_simulates():
    """``OM_FLEXARM_NO_NUMBA=1`` (the development switch that leaves numba out): every module imports, the planar
    and spatial kernels included (the spatial ones rebind the planar functions' code, which is then plain
    Python), and the numpy reference kernel simulates the paper's case."""
    code = ("import om_flexarm as fa, om_flexarm.model.spatial.kernel_tangent, om_flexarm.model.spatial.kernel_joints\n"
            "c = fa.load_case('cases/two_link_deploy.toml', ['simulation.n_time_points=5',\n"
            "    \"simulation.kernel='numpy'\", \"simulation.integrator='rk4'\"])\n"
            "print(c.simulate().max_deviation_m)")
    env = dict(os.environ, OM_FLEXARM_NO_NUMBA="1")
    out = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[1], env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr.strip().splitlines()[-1:]
    assert 0.0 < float(out.stdout.strip().splitlines()[-1]) < 0.01
