"""A simulation that fails during an optimisation, and KS far from zero.

Decision (docs/failures.md): ``on_failure='penalty'`` (default) turns a failed simulation into constraint
values ten times past every allowable, so that SLSQP's line search backs off and the run goes on;
``on_failure='raise'`` raises om.AnalysisError naming the design and the reason, which ScipyOptimizeDriver
cannot recover from: the run stops (every finished iteration stays in the recorder).
"""
import dataclasses
import warnings

import numpy as np
import openmdao.api as om
import pytest

import om_flexarm as fa
from om_flexarm.components import ResponseRecovery, arm_simulation

# all diameters at the 5 mm lower bound, with gravity: the arm sags and the explicit rk4 at 0.1 ms diverges,
# the response is not finite (esdirk4, the cases' integrator, stays finite there: the validity check refuses it)
FAILING = ["links.*.outer_diameters_m=[0.005,0.005]", "model.gravity_m_s2=[0.0,-9.81]",
           'simulation.integrator="rk4"', "simulation.max_step_s=1e-4"]


def test_the_failing_design_really_fails(case_with):
    case = case_with(*FAILING, reading="horizontal")
    with pytest.raises(fa.SimulationError, match="not finite"):
        fa.simulate(case)


def test_penalty_values_violate_every_stress_point_and_the_deviation(tmp_path, case_with):
    case = case_with(*FAILING, reading="horizontal")
    prob = fa.build_problem(case, "mcc", recorder=tmp_path / "fail.sql")
    with pytest.warns(RuntimeWarning, match=r"simulation failed at D = \[5\. 5\. 5\. 5\.\] mm"):
        prob.run_model()
    g = prob.get_val("aggregate.g_min")
    assert prob.get_val("simulation.failed")[0] == 1.0
    n_s = (g.size - 1) // 2
    assert np.all(np.isfinite(g))
    # stress +10 allowables at every point (upper limits 1 - 10) and deviation 10 allowables
    assert np.allclose(g[:n_s], -9.0) and g[-1] == pytest.approx(-9.0) and np.allclose(g[n_s:-1], 11.0)


def test_penalty_run_ends_with_a_message_not_an_exception(tmp_path, case_with):
    """Started inside the failing region the penalty is flat: SLSQP stops, unsuccessful, and says so."""
    case = case_with(*FAILING, reading="horizontal")
    prob = fa.build_problem(case, "mcc", recorder=tmp_path / "fail.sql", maxiter=5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        result = fa.run_problem(prob)
    assert not result.success and result.simulation_failures >= 1 and result.constraint_min < 0
    cases = om.CaseReader(str(tmp_path / "fail.sql")).get_cases("driver", recurse=False)
    assert cases and all(c.get_val("simulation.failed")[0] == 1.0 for c in cases)


def test_raise_mode_stops_the_driver_with_the_design_and_the_reason(case_with):
    case = case_with(*FAILING, reading="horizontal")
    prob = fa.build_problem(case, "mcc", recorder=None, on_failure="raise")
    with pytest.raises(om.AnalysisError, match=r"D = \[5\.0, 5\.0, 5\.0, 5\.0\] mm: .*not finite"):
        prob.run_driver()


@pytest.mark.parametrize("rho", [1.0, 50.0, 1e4])
@pytest.mark.parametrize("scale", [1e3, -1e3])
def test_ks_finite_for_large_rho_and_values_far_from_zero(rho, scale, monkeypatch, horizontal_case):
    """om.KSComp in our model: constraint values near -1e3 or 1e3 (stress of 1000 allowables, or g ~ 1e3)
    with rho up to 1e4 give a finite KS, within ln(N_t)/rho of the worst value, and finite derivatives."""
    case = horizontal_case
    real = fa.simulate(case)
    n_t, n_s = real.stress_Pa.shape
    ramp = np.linspace(0.5, 1.0, n_t)[:, None] * np.ones(n_s)
    sa, dm = case.constraints.allowable_stress_Pa, case.constraints.max_deviation_m
    if scale > 0:     # g = 1 -/+ sigma/sigma_allow ~ -1e3 ... +1e3, deviation g ~ 1 - 1e3
        stress, deviation = scale * sa * ramp, scale * dm * ramp[:, 0]
    else:             # every g far on the feasible side: stress 0, deviation g ~ +1e3
        stress, deviation = 0.0 * ramp, scale * dm * ramp[:, 0]
    def fake_recovery(self, inputs, outputs):     # the recovery step returns the far-from-zero histories
        outputs["stress"], outputs["deviation"] = stress, deviation
        outputs["max_deviation"], outputs["max_abs_stress"] = np.max(deviation), np.max(np.abs(stress))
    monkeypatch.setattr(ResponseRecovery, "compute", fake_recovery)
    prob = fa.build_problem(case, "ks", rho=rho, recorder=None)
    prob.run_model()
    ks = prob.get_val("aggregate.KS").ravel()
    g = prob.get_val("histories.g")
    assert np.all(np.isfinite(ks))
    assert np.abs(g).max() >= 999.0 * 0.5
    bias = ks + g.min(axis=1)        # KS = -g_bar >= -min g, by at most ln(N_t)/rho
    assert np.all(bias >= -1e-9 * np.abs(g).max())
    assert np.all(bias <= np.log(n_t) / rho * (1 + 1e-9) + 1e-9 * np.abs(g).max())
    totals = prob.compute_totals(of=["aggregate.KS"], wrt=["design.D"])
    assert np.all(np.isfinite(totals["aggregate.KS", "design.D"]))
