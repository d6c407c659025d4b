"""The motion time as a design variable in the spatial kind (the objectives ``cycle-time`` and
``weight-and-time`` of docs/co-design.md, so far tested on the planar arm in test_codesign.py), each against an
independent number:

1. time scaling: without gravity every term of a rigid arm's inverse dynamics is quadratic in the joint rates,
   so the SCARA run in 2 T needs a quarter of the torque at the same normalised instant; the links' elasticity
   adds what does not scale so, and it falls with E, between 1 / E (the quasi-static deflection) and
   1 / sqrt(E) (the vibration that the cycloid's jerk steps excite: amplitude ~ jerk / omega^3, so a reaction
   torque ~ omega^2 amplitude ~ 1 / omega);
2. the totals of a cycle-time problem (diameters and T as design variables) against OpenMDAO's central
   differences of the whole model (``assert_check_totals``);
3. the weighted sum ``W + w T``: its value and its derivative with respect to T, which is w.
"""
from pathlib import Path

import numpy as np
import pytest

import om_flexarm as fa

SCARA = Path(__file__).resolve().parents[1] / "cases" / "scara_pick.toml"
# the spatial default integrator at its validated step (test_spatial_integrators.py), a coarse output grid
FAST = ["simulation.integrator=esdirk4", "simulation.max_step_s=5e-4", "simulation.n_time_points=41"]


def test_the_torques_of_a_stiff_spatial_arm_scale_with_the_inverse_square_of_T():
    errors = []
    for E in (1e12, 1e13):
        case = fa.load_case(SCARA, FAST + ["model.gravity_m_s2=[0, 0, 0]", "simulation.initial_state='undeformed'",
                                           f"links.*.youngs_modulus_Pa={E}"])
        r0, r1 = case.simulate(), case.with_duration(2.0 * case.duration_s).simulate()
        np.testing.assert_allclose(r1.t_s, 2.0 * r0.t_s, rtol=1e-12)
        peak = np.max(np.abs(r0.torques_Nm))
        assert peak > 1.0                                   # the motion does need torque
        errors.append(np.max(np.abs(4.0 * r1.torques_Nm - r0.torques_Nm)) / peak)
    # measured: 1.2e-2 at E = 1e12 Pa, 3.0e-3 at 1e13 (a ratio of 3.9 per decade; the same at a 0.1 ms step)
    assert errors[1] < 5e-3
    assert np.sqrt(10.0) * 0.8 < errors[0] / errors[1] < 10.0 * 1.25     # the rigid limit: the rest is elasticity


@pytest.fixture(scope="module")
def cycle_case():
    return fa.load_case(SCARA, FAST + ["design.objective='cycle-time'", "design.max_weight_N=20"])


def test_a_spatial_cycle_time_problem_has_T_as_objective_and_its_totals_check(cycle_case):
    from openmdao.utils.assert_utils import assert_check_totals
    prob = fa.build_problem(cycle_case, "ks", fd_form="central")
    prob.final_setup()
    assert set(prob.model.get_design_vars()) == {"design.D", "design.T"}
    assert set(prob.model.get_objectives()) == {"design.T"}
    assert "geometry.weight" in prob.model.get_constraints()
    prob.run_model()
    assert prob.get_val("design.T", units="s")[0] == pytest.approx(cycle_case.duration_s)
    data = prob.check_totals(method="fd", form="central", step=1e-5, step_calc="rel_element", out_stream=None)
    assert_check_totals(data, atol=1e-6, rtol=2e-3)


def test_the_spatial_weighted_sum_objective():
    case = fa.load_case(SCARA, FAST + ["design.objective='weight-and-time'", "design.time_weight_N_s=20"])
    prob = fa.build_problem(case, "ks")
    prob.run_model()
    W = prob.get_val("geometry.weight", units="N")[0]
    assert W > 0
    assert prob.get_val("objective.weight_and_time", units="N")[0] == pytest.approx(W + 20.0 * case.duration_s)
    totals = prob.compute_totals(of=["objective.weight_and_time"], wrt=["design.T"])
    assert totals["objective.weight_and_time", "design.T"][0, 0] == pytest.approx(20.0, rel=1e-9)
