"""Figures a new user opens (issue 10): Fig 2 over SLSQP iterations, legends and markers, margin-map
deviation peaks, the filmstrip's magnification; every figure drawn without a warning (pyproject's
filterwarnings turns om_flexarm's own warnings into errors)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.figures.filmstrip import filmstrip, magnification
from om_flexarm.figures.margin_map import deviation_peaks, margin_map
from om_flexarm.figures.run_figures import deviation_histories, design_history, iterate_history, stress_histories
from om_flexarm.model.dynamics import ArmDynamics
from om_flexarm.model.shapes import auto_scale

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "two_link_deploy.toml"


def _run(label="KS-30", n=7, final=True):
    d = np.tile(np.linspace(50.0, 40.0, n)[:, None], (1, 4))
    iteration = np.array([False, True, False, True, True, False, True][:n])     # initial run, trials
    d[5] = d[4]                                                               # a restart at the last iterate
    run = {"label": label, "weight_N": 0.009 * d[:, 0] ** 2, "diameters_mm": d, "iteration": iteration,
           "converged": final}
    if final:
        t = np.linspace(0.0, 0.5, 51)
        run.update(t_s=t, deviation_m=1e-3 * np.sin(np.pi * t / 0.5) ** 2, stress_Pa=np.outer(np.sin(t), [1e6, 2e6]))
    return run


def test_fig2_is_over_slsqp_iterations():
    it, w, d = iterate_history(_run())
    # iterates 1, 3, 4 and 6; the restart (5) only re-evaluates iterate 4
    assert list(it) == [0, 1, 2, 3]
    np.testing.assert_allclose(d[:, 0], np.linspace(50.0, 40.0, 7)[[1, 3, 4, 6]])


def test_run_figures_draw_without_warnings(tmp_path):
    runs = [_run("KS-10"), _run("MCC", final=False), _run("critical-points")]
    design_history(runs, tmp_path / "fig2.png")
    stress_histories(runs, tmp_path / "fig3.png", ["a", "b"], "b")
    deviation_histories(runs, tmp_path / "fig4.png", 1e-3)
    deviation_histories([_run(final=False)], tmp_path / "empty.png")       # no curve: no legend, no warning
    assert all((tmp_path / f).stat().st_size > 0 for f in ("fig2.png", "fig3.png", "fig4.png", "empty.png"))


def test_deviation_peaks_finds_tied_peaks():
    t = np.linspace(0.0, 1.0, 201)
    d = np.exp(-((t - 0.3) / 0.05) ** 2) + 0.999 * np.exp(-((t - 0.7) / 0.05) ** 2) + 0.3 * np.exp(-((t - 0.5) / 0.02) ** 2)
    peaks = deviation_peaks(d)
    assert list(t[peaks].round(3)) == [0.3, 0.7]


def test_margin_map_draws_without_warnings(tmp_path):
    t = np.linspace(0.0, 0.5, 51)
    stress = np.outer(np.sin(2 * np.pi * t), [10e6, -20e6])
    out = margin_map(t, stress, 1.2e-3 * np.sin(np.pi * t) ** 2, ["L1E1N0-top", "L1E1N0-bottom"], 75e6, 1e-3,
                     tmp_path / "m.png", title="a title long enough to need the whole width of the figure")
    assert out.stat().st_size > 0


def test_filmstrip_magnification_is_chosen_from_the_deformation(tmp_path):
    case = fa.load_case(CASE)
    d = case.initial_diameters_m
    response = fa.simulate(case, d)
    dyn = ArmDynamics(case.arm(d))
    scale = magnification(dyn, response)
    assert scale > auto_scale(dyn, response.theta_rad, response.eta)      # more than the 5 % of the reach
    assert magnification(dyn, response, 7.0) == 7.0
    assert filmstrip(dyn, response, tmp_path / "f.png", title="x").stat().st_size > 0


@pytest.mark.parametrize("png", sorted((ROOT / "docs" / "figures").rglob("*.png")), ids=lambda p: p.name)
def test_every_doc_figure_is_referenced(png):
    """No stale figure in docs/: each PNG is linked from a document."""
    text = "".join(p.read_text() for p in (ROOT / "docs").glob("*.md"))
    assert png.relative_to(ROOT / "docs").as_posix() in text
