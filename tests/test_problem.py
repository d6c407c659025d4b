"""The assembled design problem: totals, the Table 1 optimisations, recording and plots.

The Table 1 runs (KS-10, KS-30, KS-50, MCC and critical points from 50 mm, in the horizontal-plane reading,
where plain MCC converges) are made once per session and shared by the tests below.  The default case (vertical
plane) is checked against the paper in tests/test_reproduction.py.
"""
import numpy as np
import openmdao.api as om
import pytest
from openmdao.utils.assert_utils import assert_check_totals

import om_flexarm as fa
from om_flexarm import constraints as agg
from om_flexarm.case import kind   # the planar kind simulates through its simulate_arm
from om_flexarm.figures import plot_runs
from om_flexarm.reproduction import run_table1, table1_markdown
from om_flexarm.model.integration import SimulationError

# MCC optimum of the horizontal-plane reading (prescribed driving, no gravity, deviation from positions,
# 0.6 m move, N_t = 201, rk4 at 1e-4 s): a regression value, cross-checked by the critical-point optimum,
# which reaches it by another route (docs/reproduction-horizontal.md: 11.589 N both); esdirk4 at 2.5 ms gives
# 11.5895 N (46.455, 37.659, 32.496, 22.941 mm) with plain SLSQP; with the move limit (the default, the
# cases' esdirk4) the same weight at (46.37, 37.63, 32.60, 23.04) mm: MCC's kink leaves the diameters 0.4 %
# apart along a valley of nearly constant weight, so they are held to 5e-3 and the weight to 2e-4
MCC_WEIGHT_N = 11.5894
MCC_DIAMETERS_MM = [46.45, 37.66, 32.50, 22.94]
MCC_DIAMETERS_RTOL = 5e-3


@pytest.fixture(scope="session")
def table1(tmp_path_factory, horizontal_case):
    case = horizontal_case
    out = tmp_path_factory.mktemp("table1")
    return case, run_table1(case, out)


@pytest.mark.parametrize("aggregation", ["mcc", "ks"])
def test_fd_partials_chain_matches_fd_totals(aggregation, horizontal_case):
    """Totals of the FD-partials chain against overall finite differences, at the initial design."""
    case = horizontal_case
    prob = fa.build_problem(case, aggregation, rho=30.0, recorder=None)
    prob.run_model()
    data = prob.check_totals(method="fd", form="central", step=1e-5, step_calc="rel_element", out_stream=None)
    assert_check_totals(data, atol=1e-5, rtol=1e-4)


def test_ks_bias_of_the_model_within_bound(horizontal_case):
    case = horizontal_case
    prob = fa.build_problem(case, "ks", rho=30.0, recorder=None)
    prob.run_model()
    g = prob.get_val("histories.g")
    bias = g.min(axis=1) + prob.get_val("aggregate.KS").ravel()
    assert np.all(bias >= -1e-14)
    assert np.all(bias <= agg.ks_bias_bound(case.simulation.n_time_points, 30.0))


def test_mcc_optimum(table1):
    case, results = table1
    r = results["MCC"]
    assert r.success
    assert r.weight_N == pytest.approx(MCC_WEIGHT_N, rel=2e-4)
    np.testing.assert_allclose(r.diameters_mm, MCC_DIAMETERS_MM, rtol=MCC_DIAMETERS_RTOL)
    # the deviation constraint is active at the optimum, the stress constraints are far from it
    assert r.max_deviation_m == pytest.approx(case.constraints.max_deviation_m, rel=1e-5)
    assert r.max_abs_stress_Pa < 0.2 * case.constraints.allowable_stress_Pa
    assert r.critical_stress_point.startswith("L2E2N1")      # the middle of link 2, as in the paper


def test_ks_optima_ordered_as_in_the_paper(table1):
    _, results = table1
    w = [results[k].weight_N for k in ("KS-10", "KS-30", "KS-50", "MCC")]
    assert all(r.success for r in results.values())
    assert w[0] > w[1] > w[2] > w[3]
    for k in ("KS-10", "KS-30", "KS-50"):     # KS designs are conservative: deviation below the allowable
        assert results[k].max_deviation_m < 1e-3


def test_recording_reads_back_and_plots(table1, tmp_path, mcc_design):
    case, results = table1
    r = results["KS-30"]
    reader = om.CaseReader(r.recorder)
    driver_cases = reader.list_cases("driver", recurse=False, out_stream=None)
    assert len(driver_cases) == r.model_evaluations            # one driver case per model evaluation
    last = reader.get_case(driver_cases[-1])
    for name in ("design.D", "geometry.weight", "aggregate.KS", "recovery.max_deviation",
                 "recovery.max_abs_stress"):
        assert name in last.outputs
    final = reader.get_case("final")
    assert final.get_val("recovery.stress").shape == (case.simulation.n_time_points, 16)
    assert final.get_val("geometry.weight")[0] == pytest.approx(r.weight_N)
    files = plot_runs([x.recorder for x in results.values()], tmp_path, labels=list(results), stress_point="L2E2N1-top")
    assert [f.name for f in files] == ["fig2_design_history.png", "fig3_stress_L2E2N1-top.png", "fig4_deviation.png"]
    assert all(f.stat().st_size > 10_000 for f in files)
    text = table1_markdown(results)
    assert f"| | paper | {mcc_design.weight_N:.3f} | {mcc_design.diameters_mm[0]:.3f} |" in text


def test_failing_simulations_do_not_abort_the_driver(monkeypatch, horizontal_case):
    """ScipyOptimizeDriver cannot recover from exceptions: failures become penalty values instead."""
    def failing(*args, **kwargs):
        raise SimulationError("integration diverged (test)")

    monkeypatch.setattr(kind, "simulate_arm", failing)
    case = horizontal_case
    prob = fa.build_problem(case, "mcc", recorder=None, maxiter=3)
    with pytest.warns(RuntimeWarning):
        result = fa.run_problem(prob)
    assert result.simulation_failures >= 1
    assert not result.success or result.constraint_min < 0
