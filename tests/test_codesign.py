"""Co-design of structure, controller gains and motion time (issue 24, docs/co-design.md), each against an
independent number:

1. time scaling: the reference of a task scaled to T keeps its angles on the normalised grid t / T, its rates and
   accelerations scale with T0 / T and (T0 / T)^2; the torques of a (near-)rigid arm without gravity scale with
   (T0 / T)^2, as the inverse dynamics of any time-scaled motion do;
2. derivatives: central differences of the deviation and torque histories with respect to a gain and to T,
   simulated here through the case, against the totals OpenMDAO chains from the simulation's FD partials;
   ``assert_check_totals`` with the gains and T as design variables;
3. co-design against design in sequence (structure first with the case's gains, then the gains tuned): the
   simultaneous optimum is no heavier (slow); the shortest time at the minimum weight of T0 is at most T0
   (slow);
4. the keys: a contradictory setting is one line naming the key.
"""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.case import CaseError

CASES = Path(__file__).resolve().parents[1] / "cases"
PAPER = CASES / "two_link_deploy.toml"
CLOSED = CASES / "two_link_deploy_closed_loop.toml"
# the closed-loop example without its settling window: a cycle-time objective cannot carry one (the study's
# constraints, studies/co_design.py); the window's own tests are in test_settling.py
FAST = ["simulation.n_time_points=51", "constraints.settle_time_s=0", "constraints.settle_tolerance_m=0"]
FREE = FAST + ["design.gains='free'"]
CYCLE = FREE + ["design.objective='cycle-time'", "design.max_weight_N=20"]


@pytest.fixture(scope="module")
def cycle_case():
    return fa.load_case(CLOSED, CYCLE)


# ---------------------------------------------------------------- 1. time scaling
WAYPOINTS = {"kind": "joint_waypoints", "initial_joint_angles_deg": [120.0, -150.0],
             "waypoints_deg": [[90.0, -90.0], [60.0, -30.0]], "segment_durations_s": [0.3, 0.2], "dwell_s": [0.1]}


@pytest.mark.parametrize("trajectory", [None, WAYPOINTS], ids=["cartesian-line", "waypoints"])
def test_a_scaled_task_keeps_its_path_on_the_normalised_grid(trajectory):
    import tomllib
    from om_flexarm.case.document import case_from_dict
    data = tomllib.loads(PAPER.read_text())
    data["simulation"]["n_time_points"] = 51
    if trajectory is not None:
        data["trajectory"] = trajectory
    case = case_from_dict(data, str(PAPER))
    T0 = case.duration_s
    scaled = case.with_duration(1.7 * T0)
    assert scaled.duration_s == pytest.approx(1.7 * T0, rel=1e-12)
    s = np.linspace(0.0, 1.0, 37)
    q0, qd0, qdd0 = case.make_trajectory().joint_motion(s * T0)
    q1, qd1, qdd1 = scaled.make_trajectory().joint_motion(s * 1.7 * T0)
    np.testing.assert_allclose(q1, q0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(qd1, qd0 / 1.7, rtol=0, atol=1e-9 * np.max(np.abs(qd0)))
    np.testing.assert_allclose(qdd1, qdd0 / 1.7**2, rtol=0, atol=1e-7 * np.max(np.abs(qdd0)))
    # the integrator's step scales with T, so that the steps per sample (and the response's smoothness) are kept
    assert scaled.simulation.max_step_s == pytest.approx(1.7 * case.simulation.max_step_s, rel=1e-12)


def test_the_torques_of_a_rigid_arm_scale_with_the_inverse_square_of_T():
    """Without gravity every term of a rigid arm's inverse dynamics (inertial, centripetal, Coriolis) is
    quadratic in the rates: a motion run in 2 T needs a quarter of the torque at the same normalised instant.
    The links' elasticity adds what does not scale so; it falls as 1 / E (measured: 4.5e-3 of the peak torque at
    E = 1e12 Pa, 4.5e-4 at 1e13)."""
    errors = []
    for E in (1e12, 1e13):
        case = fa.load_case(PAPER, FAST + ["model.gravity_m_s2=[0, 0]", f"links.*.youngs_modulus_Pa={E}"])
        r0, r1 = case.simulate(), case.with_duration(2.0 * case.duration_s).simulate()
        np.testing.assert_allclose(r1.t_s, 2.0 * r0.t_s, rtol=1e-12)
        errors.append(np.max(np.abs(4.0 * r1.torques_Nm - r0.torques_Nm)) / np.max(np.abs(r0.torques_Nm)))
    assert errors[1] < 1e-3
    assert 5.0 < errors[0] / errors[1] < 20.0          # the rigid limit: the difference is the links' elasticity


def test_the_response_is_smooth_in_T(cycle_case):
    """Forward and central differences of the max deviation with respect to T agree: the step count does not jump
    with T (the step scales with it), as the optimiser's FD partials need."""
    T = cycle_case.duration_s
    h = 1e-6 * T
    f0, fp, fm = (cycle_case.with_duration(x).simulate().max_deviation_m for x in (T, T + h, T - h))
    forward, central = (fp - f0) / h, (fp - fm) / (2 * h)
    assert abs(central) * T > 1e-4                # a shorter motion deviates more
    assert central < 0
    assert forward == pytest.approx(central, rel=1e-3)


# ---------------------------------------------------------------- 2. derivatives
def _histories(case):
    r = case.simulate()
    return r.deviation_m, r.torques_Nm


def test_histories_against_central_differences_wrt_a_gain_and_T(cycle_case):
    """d(deviation, torque)/d(kp1) and d/dT: OpenMDAO's totals (the simulation's FD partials chained through the
    recovery's analytic ones) against central differences of the histories simulated here."""
    prob = fa.build_problem(cycle_case, "ks", fd_form="central")
    prob.run_model()
    of = ["recovery.deviation", "simulation.torque"]
    totals = prob.compute_totals(of=of, wrt=["design.kp", "design.T"])
    kp = np.array(cycle_case.simulation.control.kp_Nm_rad)
    kd = np.array(cycle_case.simulation.control.kd_Nms_rad)
    T = cycle_case.duration_s
    h_kp, h_T = 1e-4 * kp[0], 1e-5 * T
    up, down = kp.copy(), kp.copy()
    up[0] += h_kp
    down[0] -= h_kp
    by_gain = [(a - b) / (2 * h_kp) for a, b in zip(_histories(cycle_case.with_gains(up, kd)),
                                                    _histories(cycle_case.with_gains(down, kd)))]
    by_T = [(a - b) / (2 * h_T) for a, b in zip(_histories(cycle_case.with_duration(T + h_T)),
                                                _histories(cycle_case.with_duration(T - h_T)))]
    for name, fd_gain, fd_T in zip(of, by_gain, by_T):
        om_gain = totals[name, "design.kp"][:, 0]
        om_T = totals[name, "design.T"][:, 0]
        for om_value, fd in ((om_gain, fd_gain.ravel()), (om_T, fd_T.ravel())):
            assert np.linalg.norm(fd) > 0
            assert np.linalg.norm(om_value - fd) <= 1e-3 * np.linalg.norm(fd), name


def test_check_totals_with_the_gains_and_T_as_design_variables(cycle_case):
    from openmdao.utils.assert_utils import assert_check_totals
    prob = fa.build_problem(cycle_case, "ks", fd_form="central")
    prob.final_setup()
    wrt = set(prob.model.get_design_vars())
    assert {"design.D", "design.kp", "design.kd", "design.T"} <= wrt
    assert set(prob.model.get_objectives()) == {"design.T"}
    assert "geometry.weight" in prob.model.get_constraints()
    prob.run_model()
    data = prob.check_totals(method="fd", form="central", step=1e-5, step_calc="rel_element", out_stream=None)
    assert_check_totals(data, atol=1e-6, rtol=2e-3)


def test_the_weighted_sum_objective(cycle_case):
    case = fa.load_case(CLOSED, FREE + ["design.objective='weight-and-time'", "design.time_weight_N_s=20"])
    prob = fa.build_problem(case, "ks")
    prob.run_model()
    W = prob.get_val("geometry.weight", units="N")[0]
    assert prob.get_val("objective.weight_and_time", units="N")[0] == pytest.approx(W + 20.0 * case.duration_s)
    totals = prob.compute_totals(of=["objective.weight_and_time"], wrt=["design.T"])
    assert totals["objective.weight_and_time", "design.T"][0, 0] == pytest.approx(20.0, rel=1e-9)


def test_the_example_case_designs_its_gains():
    case = fa.load_case(CLOSED, FAST)
    assert case.design.gains_free and case.gain_labels == ("kp1", "kp2", "kd1", "kd2")
    prob = fa.build_problem(case, "ks")
    prob.final_setup()
    dv = prob.model.get_design_vars()
    kp0 = np.array(case.simulation.control.kp_Nm_rad)
    np.testing.assert_allclose(dv["design.kp"]["ref"], kp0)        # x = 1 at the start
    np.testing.assert_allclose(dv["design.kp"]["lower"], kp0 / case.design.gain_range)
    np.testing.assert_allclose(dv["design.kp"]["upper"], kp0 * case.design.gain_range)


def test_the_figures_of_a_recording_simulate_the_recorded_gains_and_T(cycle_case):
    """The figures re-simulate a recorded optimum: at its gains and T, not the case file's."""
    from om_flexarm.figures.recordings import _codesigned

    class Recorded:
        values = {"design.kp": np.array([3e4, 6e3]), "design.kd": np.array([500.0, 90.0]), "design.T": np.array([0.4])}

        def get_val(self, name, units=None):
            return self.values[name]

    case = _codesigned(cycle_case, Recorded())
    assert case.simulation.control.kp_Nm_rad == (3e4, 6e3) and case.simulation.control.kd_Nms_rad == (500.0, 90.0)
    assert case.duration_s == pytest.approx(0.4, rel=1e-12)


# ---------------------------------------------------------------- 3. co-design against sequence
@pytest.mark.slow      # three optimisations, about a minute
def test_the_codesigned_optimum_is_no_heavier_than_the_sequential_one():
    """Structure first with the case's gains, then the gains tuned with that structure (the smallest max
    deviation): the weight is the structure's.  Designed together, the optimum is no heavier (the sequential
    design is one point of the simultaneous problem), and here it is lighter."""
    from scipy.optimize import minimize
    fixed = fa.load_case(CLOSED, FAST + ["design.gains='fixed'"])
    seq = fa.run_problem(fa.build_problem(fixed))
    assert seq.success          # (feasible on the model's 51 samples; the fine grid is not the point here)
    d = np.array(seq.diameters_mm) * 1e-3
    ctrl = fixed.simulation.control
    g0 = np.log(np.array(ctrl.kp_Nm_rad + ctrl.kd_Nms_rad))

    def deviation(x):
        g = np.exp(x)
        return fixed.with_gains(g[:2], g[2:]).simulate(d).max_deviation_m

    tuned = minimize(deviation, g0, method="Nelder-Mead", bounds=[(v - np.log(10), v + np.log(10)) for v in g0],
                     options={"maxfev": 150, "xatol": 1e-3, "fatol": 1e-9})
    assert tuned.fun <= deviation(g0)
    co = fa.run_problem(fa.build_problem(fa.load_case(CLOSED, FREE)))
    assert co.success
    assert co.weight_N <= seq.weight_N * (1 + 1e-4)
    assert co.sampled_constraint_min >= -1e-4
    assert set(co.gains) == {"kp1", "kp2", "kd1", "kd2"}


@pytest.mark.slow      # two optimisations, about a minute
def test_the_shortest_time_at_the_minimum_weight_is_no_longer_than_the_given_time():
    """The two directions of one Pareto front: the minimum weight W* at the case's T0 (links and gains), then the
    shortest motion time with the weight held to W*: at most T0, since the first optimum is a point of the second
    problem.  (It is shorter, 0.48 s against 0.5 s: the minimum weight at T0 is a local optimum of SLSQP, and a
    lighter design at T0 exists within the same gain bounds; docs/co-design.md.)"""
    weight = fa.run_problem(fa.build_problem(fa.load_case(CLOSED, FREE)))
    assert weight.success
    case = fa.load_case(CLOSED, FREE + ["design.objective='cycle-time'", f"design.max_weight_N={weight.weight_N!r}"])
    fastest = fa.run_problem(fa.build_problem(case))
    assert fastest.success and fastest.objective_N is None
    assert fastest.weight_N <= weight.weight_N * (1 + 1e-5)
    assert fastest.duration_s <= case.duration_s * (1 + 1e-3)


# ---------------------------------------------------------------- 4. the keys
@pytest.mark.parametrize("overrides, message", [
    (["design.gains='free'"], "design.gains: expected 'fixed' without simulation.driving = 'closed-loop'"),
    (["design.objective='cycle-time'"], "design.max_weight_N: expected a weight limit > 0 N"),
    (["design.max_weight_N=10"], "design.max_weight_N: expected 0 (none) with design.objective 'link-weight'"),
    (["design.objective='weight-and-time'"], "design.time_weight_N_s: expected a weight per second > 0"),
    (["design.time_weight_N_s=3"], "design.time_weight_N_s: expected 0 (none)"),
    (["design.objective='cycle-time'", "design.max_weight_N=10", "simulation.settle_time_s=0.1"],
     "simulation.settle_time_s: expected 0 with design.objective 'cycle-time'"),
    (["design.objective='cycle-time'", "design.max_weight_N=10", "design.min_duration_s=0.6",
      "design.max_duration_s=0.55"], "design.min_duration_s: expected <= design.max_duration_s"),
    (["design.objective='cycle-time'", "design.max_weight_N=10", "design.min_duration_s=0.6",
      "design.max_duration_s=1"], "trajectory.duration_s: expected a motion time within"),
    (["design.gain_range=1"], "design.gain_range"),
])
def test_contradictory_settings_are_one_line(overrides, message):
    with pytest.raises(CaseError, match=message.replace("(", r"\(").replace(")", r"\)")) as err:
        fa.load_case(PAPER, FAST + overrides)
    assert "\n" not in str(err.value)


def test_free_gains_need_positive_gains_and_exact_derivatives_are_refused_with_T():
    with pytest.raises(CaseError, match="control.kd_Nms_rad: expected gains > 0 with design.gains = 'free'"):
        fa.load_case(CLOSED, FAST + ["control.kd_Nms_rad=[440, 0]"])
    from om_flexarm.components.arm_simulation import exact_derivatives_refusal
    case = fa.load_case(PAPER, FAST + ["design.objective='cycle-time'", "design.max_weight_N=10"])
    assert "design.objective" in exact_derivatives_refusal(case)
    with pytest.raises(ValueError, match="design.objective: derivatives 'exact'"):
        fa.build_problem(case, derivatives="exact")
