"""Deformed shapes, filmstrip, animation and margin map; the plot and animate subcommands."""
from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest
from PIL import Image

import om_flexarm as fa
from om_flexarm.constraints import mcc
from om_flexarm.cli import main
from om_flexarm.model.dynamics import ArmDynamics
from om_flexarm.figures.filmstrip import animation_gif, snapshot_indices
from om_flexarm.figures.margin_map import margins
from om_flexarm.model.shapes import arm_shape, auto_scale

D_MCC = [0.046444, 0.037669, 0.032495, 0.022944]


@pytest.fixture(scope="module")
def case_file(horizontal_case_path):
    return str(horizontal_case_path)


@pytest.fixture(scope="module")
def run(horizontal_case):
    case = horizontal_case
    return case, ArmDynamics(case.arm(D_MCC)), fa.simulate(case, D_MCC)


def test_deformed_shape_ends_at_the_simulated_end_effector(run):
    case, dyn, r = run
    n = int(np.argmax(r.deviation_m))
    shapes = arm_shape(dyn, r.theta_rad[n], r.eta[n], 1.0)
    origins = dyn.frames(r.theta_rad[n], r.eta[n])[0]
    np.testing.assert_allclose(shapes[0][0], [0.0, 0.0], atol=1e-15)        # clamped at the base
    np.testing.assert_allclose(shapes[0][-1], origins[1], atol=1e-12)       # link 2 starts at link 1's tip
    np.testing.assert_allclose(shapes[1][-1], r.end_effector_m[n], atol=1e-12)
    rigid = arm_shape(dyn, r.theta_rad[n], r.eta[n], 0.0)
    np.testing.assert_allclose(rigid[1][-1], r.rigid_end_effector_m[n], atol=1e-12)
    # magnified by 50, the end effector moves away from the rigid one about 50 times as far (small deflections)
    big = arm_shape(dyn, r.theta_rad[n], r.eta[n], 50.0)
    ratio = np.linalg.norm(big[1][-1] - rigid[1][-1]) / r.deviation_m[n]
    assert 45 < ratio < 55
    assert auto_scale(dyn, r.theta_rad, r.eta) == 50.0
    assert int(np.argmax(r.deviation_m)) in snapshot_indices(r)


def test_margin_rows_and_mcc_points(run):
    case, _, r = run
    c = case.constraints
    m, g = margins(r.stress_Pa, r.deviation_m, c.allowable_stress_Pa, c.max_deviation_m)
    assert m.shape == (r.stress_Pa.shape[1] + 1, len(r.t_s))
    np.testing.assert_allclose(m[:-1], 1 - np.abs(r.stress_Pa.T) / c.allowable_stress_Pa)
    np.testing.assert_allclose(m[-1], 1 - r.deviation_m / c.max_deviation_m)
    # g from the definitions (margins() calls constraint_histories(), so comparing the two could not fail):
    # upper stress limits, lower stress limits, deviation
    sigma = r.stress_Pa.T / c.allowable_stress_Pa
    np.testing.assert_allclose(g, np.vstack([1 - sigma, 1 + sigma, 1 - r.deviation_m / c.max_deviation_m]))
    value, index = mcc(g)
    assert np.argmin(value) == g.shape[0] - 1                   # the deviation is the active constraint
    assert r.t_s[index[-1]] == pytest.approx(r.time_of_max_deviation_s)


def test_gif_has_the_frames(run, tmp_path):
    _, dyn, r = run
    path = animation_gif(dyn, r, tmp_path / "arm.gif", frames=5)
    with Image.open(path) as im:
        assert im.n_frames == 5


def test_animate_command(tmp_path, capsys, case_file):
    assert main(["animate", case_file, "--out-dir", str(tmp_path), "--scale", "20"]) == 0
    written = capsys.readouterr().out.split()
    assert [Path(p).name for p in written] == ["filmstrip.png", "margin_map.png"]
    for p in written:
        with Image.open(p) as im:
            assert im.size[0] > 800 and im.size[1] > 400
    assert main(["animate", case_file, "--diameters-mm", "50,50", "--out-dir", str(tmp_path / "none")]) == 2
    assert "expected 4 diameters" in capsys.readouterr().err


def test_plot_of_an_interrupted_recording(tmp_path, capsys, horizontal_case):
    """A recording without its 'final' case (a killed run) still plots its last recorded design."""
    case = horizontal_case
    path = tmp_path / "cut.sql"
    prob = fa.build_problem(case, "ks", rho=10.0, recorder=path, maxiter=2)
    prob.run_driver()
    prob.cleanup()
    assert om.CaseReader(str(path)).list_cases("problem", out_stream=None) == []
    assert main(["plot", str(path), "--out-dir", str(tmp_path / "figs")]) == 0
    names = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert "cut_filmstrip.png" in names and "cut_margin_map.png" in names


def test_pick_and_place_short_filmstrip_keeps_the_arm_in_its_axes():
    """issue 20, item 14: the `short` task of the pick-and-place optimum was magnified x500, its end effector
    outside the axes.  The automatic magnification shows the largest elastic displacement (the end effector's
    from the rigid one included: the simulated deviation) as at most 15 % of the reach, and every drawn line
    stays within its panel."""
    from om_flexarm.figures.filmstrip import filmstrip_figure, magnification
    case = fa.load_case(Path(__file__).resolve().parents[1] / "cases" / "two_link_pick_and_place.toml")
    short = case.for_task("short")
    d = np.array([72.746, 57.748, 44.049, 30.122]) * 1e-3       # the optimum
    r = fa.simulate(short, d)
    dyn = ArmDynamics(short.arm(d))
    scale = magnification(dyn, r)
    reach = sum(link.length_m for link in short.links)
    assert scale * r.max_deviation_m <= 0.15 * reach
    assert scale * r.max_deviation_m >= 0.15 * reach / 2.5       # the round number just below
    fig = filmstrip_figure(dyn, r)
    assert f"magnified x{scale:g};" in fig._suptitle.get_text()
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>" and ax.axison]
    assert len(panels) == 8
    for ax in panels:
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        for line in ax.get_lines():
            xy = line.get_xydata()
            assert np.all((xy[:, 0] >= x0) & (xy[:, 0] <= x1) & (xy[:, 1] >= y0) & (xy[:, 1] <= y1)), ax.get_title()
