"""Issue 20, items 6, 7, 9 and 10: refusals of what is not a result, and of inputs that hung or grew.

* 6: ``animate`` (and ``plot`` of a recording) refuses a design outside the small-deformation range as
  ``simulate`` does; a spatial end-effector offset longer than the arm is refused by the case loader;
* 7: ``sweep`` reads its files with the case loader's guards (no FIFO, no device, at most 1 MiB), bounds the
  number of points and of LocalCluster workers, and answers a malformed or foreign ``--scheduler`` in one line
  in bounded time (the foreign peers are servers started here, on 127.0.0.1);
* 9: ``plot`` of a planar and a spatial recording draws each kind's Figs 2-4 apart;
* 10: ``openmdao n2 cases/two_link_deploy.py`` leaves no recording behind and prints no progress lines.
"""
from __future__ import annotations

import json
import os
import re
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.case import CaseError
from om_flexarm.cli import main
from om_flexarm.model.recovery import VALIDITY_LIMIT, ValidityError

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "two_link_deploy.toml"
FAST = ['simulation.integrator="trapezoidal"', "simulation.max_step_s=1.25e-3", "simulation.n_time_points=51"]
SPATIAL_FAST = ["simulation.n_time_points=41", "simulation.max_step_s=5e-4"]


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("om-flexarm: error: "), err
    return lines[0]


# ------------------------------------------------------------------ 6: animate refuses what simulate refuses
def test_animate_refuses_a_design_outside_the_small_deformation_range(tmp_path, capsys):
    """5 mm tubes deform by about 4 link lengths: simulate refuses them, and so does animate, writing nothing."""
    argv = [str(CASE), *[a for o in FAST for a in ("--set", o)], "--diameters-mm", "5,5,5,5"]
    assert main(["simulate", *argv]) == 2
    refused = _one_error_line(capsys.readouterr().err)
    assert "small-deformation range" in refused
    out = tmp_path / "figures"
    assert main(["animate", *argv, "--out-dir", str(out)]) == 2
    captured = capsys.readouterr()
    line = _one_error_line(captured.err)
    assert line == refused                      # the same check, the same words
    assert captured.out == "" and not out.exists()


def test_arm_figures_refuse_an_invalid_response_before_drawing(tmp_path):
    """The figures' own entry (used by animate and by plot of a recording) applies the check."""
    case = fa.load_case(CASE, FAST)
    from om_flexarm.figures.arm_figures import arm_figures
    with pytest.raises(ValidityError, match="small-deformation range"):
        arm_figures(case, np.full(4, 5e-3), tmp_path / "f")
    assert not (tmp_path / "f").exists()
    r = fa.simulate(case)                              # a valid design still draws
    assert r.deformation_ratio < VALIDITY_LIMIT
    names = [p.name for p in arm_figures(case, None, tmp_path / "g", response=r)]
    assert names == ["filmstrip.png", "margin_map.png"]


def test_plot_of_a_recording_whose_design_is_outside_the_range_is_refused(tmp_path, capsys):
    """A recording whose final design is the 5 mm one (recorded as run_problem records a final case): its
    filmstrip and margin map would draw a motion that is not a result; plot refuses in one line naming it, before
    it writes anything (issue 24: Figs 2-4 were written first), also beside a valid recording."""
    path = tmp_path / "thin.sql"
    prob = fa.build_problem(fa.load_case(CASE, FAST), "ks", recorder=path)
    prob.set_val("design.D", np.full(4, 5.0), units="mm")
    prob.run_model()
    prob.record("final")
    prob.cleanup()
    out = tmp_path / "figures"
    assert main(["plot", str(path), "--out-dir", str(out)]) == 2
    captured = capsys.readouterr()
    line = _one_error_line(captured.err)
    assert f"{path}: " in line and "small-deformation range" in line, line
    assert captured.out == "" and not out.exists()          # no figure of it, not even Figs 2-4
    good = tmp_path / "good.sql"                             # the initial 50 mm design, recorded the same way
    prob = fa.build_problem(fa.load_case(CASE, FAST), "ks", recorder=good)
    prob.run_model()
    prob.record("final")
    prob.cleanup()
    assert main(["plot", str(good), str(path), "--out-dir", str(out)]) == 2
    captured = capsys.readouterr()
    assert _one_error_line(captured.err) == line and captured.out == "" and not out.exists()


@pytest.mark.parametrize("offset", ["[1e4, 1e4, 1e4]", "[0.0, 0.0, 5.0]"])
def test_an_end_effector_offset_longer_than_the_arm_is_refused(offset):
    """A 17 km rigid lever turned a 3.4 mrad tip rotation into a 58 m 'deviation'; the offset is now bounded by
    the arm's length (the sum of its link lengths)."""
    path = ROOT / "cases" / "scara_pick.toml"
    reach = sum(link.length_m for link in fa.load_case(path).links)
    with pytest.raises(CaseError) as err:
        fa.load_case(path, [f"model.end_effector_offset_m={offset}"])
    msg = str(err.value)
    assert "model.end_effector_offset_m" in msg and f"<= {reach:g} m" in msg and "\n" not in msg
    ok = fa.load_case(path, [f"model.end_effector_offset_m=[0.0, 0.0, {0.9 * reach}]"])   # a long tool is fine
    assert ok.model.end_effector_offset_m[2] == pytest.approx(0.9 * reach)


# ------------------------------------------------------------------ 7: sweep files, sizes, workers, scheduler
def _sweep(path: Path, body: str = "", case=CASE) -> Path:
    path.write_text(f'name = "{path.stem}"\ncase = {json.dumps(str(case))}\nset = {json.dumps(FAST)}\n' + body)
    return path


def _unblock(fifo: Path, stop: threading.Event):
    """Opens ``fifo`` for writing whenever a reader waits on it (and closes it at once): a reader that blocks
    (the unguarded code) then reads an empty file and fails on its content instead of hanging the suite."""
    while not stop.is_set():
        try:
            os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:
            pass
        time.sleep(0.2)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="FIFOs are POSIX")
def test_sweep_refuses_a_fifo_or_a_device_as_its_file_or_its_case(tmp_path, capsys):
    """Each was read without the case loader's guards: a FIFO blocked for ever, /dev/zero read 6.8 GB."""
    from om_flexarm.sweep.spec import SweepError, load_sweep
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    regular = "not a regular file"
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * (1024 * 1024) + "\n")
    cases = [(fifo, f"{fifo}: not a sweep file ({regular})"),
             (Path("/dev/zero"), f"/dev/zero: not a sweep file ({regular})"),
             (_sweep(tmp_path / "fifo_case.toml", case=fifo), f"case: {fifo}: not a case file ({regular})"),
             (_sweep(tmp_path / "zero_case.toml", case="/dev/zero"), f"case: /dev/zero: not a case file ({regular})"),
             (big, f"{big}: not a sweep file ({big.stat().st_size} bytes, the limit is 1048576)")]
    stop = threading.Event()
    threading.Thread(target=_unblock, args=(fifo, stop), daemon=True).start()
    try:
        for path, words in cases:
            with pytest.raises(SweepError) as err:
                load_sweep(path)
            assert words in str(err.value) and "\n" not in str(err.value), str(err.value)
        assert main(["sweep", str(fifo), "--dry-run"]) == 2          # the command: one line, exit status 2
        assert f"{fifo}: not a sweep file ({regular})" in _one_error_line(capsys.readouterr().err)
    finally:
        stop.set()


LIMITS = [
    ('[multistart]\nn = 1000000000\n', "multistart.n"),
    ('[vary]\nmethod = "lhs"\nn = 100000000\n[vary.keys]\n"trajectory.duration_s" = {lower = 0.25, upper = 1.0}\n',
     "vary.n"),
    ('[vary.keys]\n"trajectory.duration_s" = {start = 0.25, stop = 1.0, num = 1000000000}\n',
     'vary.keys."trajectory.duration_s"'),
    ('[vary.keys]\n"trajectory.duration_s" = {start = 0.25, stop = 1.0, num = 200}\n'
     '"links.2.tip_mass_kg" = {start = 0.5, stop = 2.0, num = 200}\n', "vary.keys"),
    ('[vary.keys]\n"trajectory.duration_s" = {start = 0.25, stop = 1.0, num = 200}\n[multistart]\nn = 100\n',
     "multistart.n"),
]


@pytest.mark.parametrize("body, where", LIMITS)
def test_sweep_sizes_above_the_documented_limit_are_refused(tmp_path, body, where):
    from om_flexarm.sweep.spec import MAX_POINTS, SweepError, load_sweep
    path = _sweep(tmp_path / "big.toml", body)
    t0 = time.perf_counter()
    with pytest.raises(SweepError) as err:
        load_sweep(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: {where}: ") and str(MAX_POINTS) in msg and "\n" not in msg, msg
    assert time.perf_counter() - t0 < 30


def test_sweep_at_the_limit_is_accepted(tmp_path):
    from om_flexarm.sweep.spec import MAX_POINTS, load_sweep
    spec = load_sweep(_sweep(tmp_path / "edge.toml", '[vary]\nmethod = "lhs"\nn = %d\n[vary.keys]\n'
                             '"trajectory.duration_s" = {lower = 0.25, upper = 1.0}\n' % MAX_POINTS))
    assert spec.n == MAX_POINTS


def test_sweep_workers_above_the_limit_are_refused(tmp_path, capsys):
    from om_flexarm.sweep.runner import MAX_WORKERS_PER_CORE, check_workers, max_workers
    assert max_workers() == MAX_WORKERS_PER_CORE * (os.cpu_count() or 1)
    path = _sweep(tmp_path / "w.toml")
    for n in ("100000", str(max_workers() + 1), "0"):
        assert main(["sweep", str(path), "--workers", n, "--dry-run"]) == 2
        line = _one_error_line(capsys.readouterr().err)
        assert f"--workers: expected an integer from 1 to {max_workers()}" in line and f"got {n}" in line
    check_workers(max_workers())        # the limit itself is allowed


class _Peer:
    """A TCP server on 127.0.0.1 that is not a Dask scheduler: it sends ``reply`` on connect and then keeps
    the connection open without a word (``reply=b''``: silent)."""

    def __init__(self, reply: bytes):
        self.reply = reply
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.conns = []
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self):
        while True:
            try:
                c, _ = self.sock.accept()
            except OSError:
                return
            self.conns.append(c)
            if self.reply:
                c.sendall(self.reply)

    def close(self):
        for c in self.conns:
            c.close()
        self.sock.close()


def test_sweep_scheduler_bogus_is_one_line(tmp_path, capsys):
    pytest.importorskip("distributed")
    path = _sweep(tmp_path / "s.toml")
    assert main(["sweep", str(path), "--scheduler", "bogus", "--out", str(tmp_path / "out"), "--quiet"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert line.startswith("om-flexarm: error: --scheduler bogus: expected a Dask scheduler address such as "
                           "tcp://"), line


def test_sweep_scheduler_that_is_not_dask_is_one_line_in_bounded_time(tmp_path, capsys):
    """Garbage whose first 8 bytes read as an exabyte frame length ("Unable to allocate 3.07 EiB" before), and a
    peer that never answers (Dask's Client waited for ever on it)."""
    pytest.importorskip("distributed")
    from om_flexarm.sweep.runner import ClusterError, check_scheduler
    path = _sweep(tmp_path / "s.toml")
    garbage = _Peer(b"HTTP/1.0 200 OK garbage garbage garbage\r\n" * 4)
    silent = _Peer(b"")
    try:
        t0 = time.perf_counter()
        assert main(["sweep", str(path), "--scheduler", garbage.address, "--out", str(tmp_path / "o"),
                     "--quiet"]) == 2
        line = _one_error_line(capsys.readouterr().err)
        assert f"--scheduler {garbage.address}: not a Dask scheduler" in line, line
        assert time.perf_counter() - t0 < 60
        t0 = time.perf_counter()
        with pytest.raises(ClusterError, match=r"no Dask scheduler answered within 2 s"):
            check_scheduler(silent.address, timeout=2.0)
        assert time.perf_counter() - t0 < 10
        with pytest.raises(ClusterError, match="not a Dask scheduler"):
            check_scheduler(_Peer(struct.pack("<Q", 3) + b"\xff" * 64).address, timeout=2.0)
    finally:
        garbage.close()
        silent.close()


def test_a_real_scheduler_passes_the_check():
    pytest.importorskip("distributed")
    from distributed import LocalCluster
    from om_flexarm.sweep.runner import check_scheduler
    with LocalCluster(n_workers=0, processes=False, dashboard_address=":0",
                      scheduler_kwargs={"host": "127.0.0.1", "protocol": "tcp"}) as cluster:
        assert check_scheduler(cluster.scheduler_address)["type"] == "Scheduler"


# ------------------------------------------------------------------ 9: plot of a planar and a spatial recording
@pytest.fixture(scope="module")
def two_kinds(tmp_path_factory):
    """A planar and a spatial recording (one SLSQP iteration each, cheap settings)."""
    folder = tmp_path_factory.mktemp("kinds")
    paths = []
    for name, case_file, fast in (("planar", CASE, FAST), ("spatial", ROOT / "cases" / "scara_pick.toml",
                                                           SPATIAL_FAST)):
        path = folder / f"{name}.sql"
        prob = fa.build_problem(fa.load_case(case_file, fast), "ks", rho=50.0, recorder=path, maxiter=1)
        prob.run_driver()
        prob.record("final")            # the final histories, which Figs 3 and 4 draw
        prob.cleanup()
        paths.append(path)
    return paths


def test_plot_of_a_planar_and_a_spatial_recording_draws_each_kind_apart(two_kinds, tmp_path):
    from om_flexarm.figures.recordings import read_run, recorded_case
    from om_flexarm.figures.run_figures import plot_runs
    planar, spatial = two_kinds
    files = [Path(p) for p in plot_runs([planar, spatial], tmp_path)]
    names = [p.name for p in files]
    assert all(p.is_file() and p.stat().st_size > 10_000 for p in files)
    assert names[0] == "planar_fig2_design_history.png" and names[2] == "planar_fig4_deviation.png"
    assert names[3] == "spatial_fig2_design_history.png" and names[5] == "spatial_fig4_deviation.png"
    for path, name in zip(two_kinds, (names[1], names[4])):      # each Fig. 3: the file's own most stressed point
        labels = recorded_case(path)[0].stress_labels
        run = read_run(path)
        peak = np.max(np.abs(run["stress_Pa"]), axis=0)
        assert name == f"{path.stem}_fig3_stress_{labels[int(np.argmax(peak))]}.png"
    assert len(recorded_case(planar)[0].stress_labels) != len(recorded_case(spatial)[0].stress_labels)
    assert [p.name for p in map(Path, plot_runs([planar], tmp_path / "one"))][0] == "fig2_design_history.png"


# ------------------------------------------------------------------ 10: openmdao n2 of the run script
def test_n2_of_the_run_script_twice_leaves_no_recording_and_no_progress(tmp_path):
    script = ROOT / "cases" / "two_link_deploy.py"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    for _ in range(2):
        run = subprocess.run([sys.executable, "-m", "openmdao", "n2", "--no_browser", str(script)], cwd=tmp_path,
                             capture_output=True, text=True, timeout=300, env=env)
        assert run.returncode == 0, run.stderr[-2000:]
        assert "SLSQP" not in run.stdout and "Traceback" not in run.stderr, run.stdout + run.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["n2.html"]
