"""The OpenMDAO chain as the paper's steps: totals of the whole chain against finite differences of the
whole model, and run_problem on a Problem built by hand around an ArmDesignGroup."""
from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest
from openmdao.utils.assert_utils import assert_check_totals

import om_flexarm as fa
from om_flexarm.components import ArmDesignGroup
from om_flexarm.problem.move_limit import MoveLimitedSLSQP

CASES = Path(__file__).resolve().parent.parent / "cases"


def _case(**extra):
    overrides = ["simulation.n_time_points=51"] + [f"{k}={v}" for k, v in extra.items()]
    return fa.load_case(CASES / "two_link_deploy.toml", overrides)


@pytest.mark.parametrize("aggregation", ["mcc", "ks", "critical-points"])
def test_totals_of_the_chain_match_finite_differences_of_the_model(aggregation):
    """d(weight, equivalent constraints)/dD from the chain (FD partials of the simulation only, analytic
    recovery, histories and aggregation) against central FD of the whole model (an independent path: no
    partial of any component is used)."""
    prob = fa.build_problem(_case(), aggregation, rho=30.0, fd_form="central", fd_step=1e-5)
    prob.set_val("design.D", [52.0, 46.0, 40.0, 30.0], units="mm")   # off the initial grid of ties
    prob.run_model()
    # critical points: on the dense grid two local minima of the first history (slots 4 and 5, g = 0.932,
    # far from critical) lie 0.64 samples apart, nearly merging; a 1e-5 step of the whole model blurs their
    # derivatives by 1e-3, a 1e-6 step agrees with the chain's to 1e-6 (central FD, the minima kept apart)
    step = 1e-6 if aggregation == "critical-points" else 1e-5
    data = prob.check_totals(method="fd", form="central", step=step, step_calc="rel_element", out_stream=None)
    assert_check_totals(data, atol=1e-6, rtol=2e-4)


def test_run_problem_on_a_hand_built_problem_with_a_prefixed_group():
    case = _case()
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("arm", ArmDesignGroup(case=case, aggregation="ks", rho=30.0))
    prob.driver = om.ScipyOptimizeDriver(optimizer=MoveLimitedSLSQP(), tol=1e-6, maxiter=60, disp=False)
    prob.setup()
    by_hand = fa.run_problem(prob)
    reference = fa.run_problem(fa.build_problem(case, "ks", rho=30.0))     # the same optimiser by default
    assert by_hand.success and reference.success
    assert by_hand.aggregation == "ks" and by_hand.ks_rho == 30.0 and by_hand.derivatives == "fd-partials"
    assert by_hand.weight_N == pytest.approx(reference.weight_N, rel=1e-9)
    np.testing.assert_allclose(by_hand.diameters_mm, reference.diameters_mm, rtol=1e-9)
    assert by_hand.constraint_min >= -1e-6
    assert by_hand.fine_n_time_points == 501
    assert by_hand.recorder is None


def test_run_problem_refuses_a_model_without_a_design_group():
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("x", om.IndepVarComp("a", 1.0))
    prob.setup()
    with pytest.raises(ValueError, match="one ArmDesignGroup"):
        fa.run_problem(prob)


def test_every_registered_aggregation_builds_and_reads_back_a_margin():
    """Each registry entry adds its component, declares its constraint and reads it back as a margin."""
    case = _case()
    for name, entry in fa.AGGREGATIONS.items():
        prob = fa.build_problem(case, name)
        prob.run_model()
        cons = prob.model.get_constraints()
        assert list(cons) == [entry.output], name
        margins = entry.margins(prob.get_val(entry.output), case.simulation.n_time_points, prob.model.settings)
        assert np.all(np.isfinite(margins)) and margins.size >= 1, name
        worst = prob.get_val("histories.g").min()
        if name in ("mcc", "all"):
            assert margins.min() == pytest.approx(worst, abs=1e-12), name
