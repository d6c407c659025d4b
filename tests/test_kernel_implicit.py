"""The diagonally implicit Runge-Kutta integrators (om_flexarm.model.kernel_implicit) and the compiled static
equilibrium, and the per-simulation work they save.

Independent numbers here: the Butcher order conditions (exact rationals 1 / gamma(t) of the rooted trees), the
stability function's limits, the existing trapezoidal kernel (a different code path converging to the same
discrete solution), rk4 at a quarter of its default step (itself checked against DOP853 in test_kernel.py), the
numpy static equilibrium, and central differences at two step sizes.
"""
import dataclasses

import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.model import budget, integration, integrators, kernel, kernel_implicit
from om_flexarm.model.dynamics import ArmDynamics
from om_flexarm.model.integration import SimulationOptions, simulate_arm
from om_flexarm.model.trajectory import JointCycloidal
from test_kernel import three_link_arm

ESDIRK = ['simulation.integrator="esdirk4"', "simulation.max_step_s=2.5e-3"]


def rk4_reference(case, step=2.5e-5):
    return fa.simulate(dataclasses.replace(case, simulation=dataclasses.replace(
        case.simulation, integrator="rk4", max_step_s=step)))


def with_sim(case, **kw):
    return dataclasses.replace(case, simulation=dataclasses.replace(case.simulation, **kw))


# ----------------------------------------------------------------------------------------------- tableaux
def _order_conditions(A, b):
    """(value, exact) of the eight order conditions of orders 1-4 (the rooted trees up to four nodes)."""
    c = A.sum(axis=1)
    Ac, Ac2 = A @ c, A @ c**2
    return [(b.sum(), 1), (b @ c, 1 / 2), (b @ c**2, 1 / 3), (b @ Ac, 1 / 6), (b @ c**3, 1 / 4),
            (b @ (c * Ac), 1 / 8), (b @ Ac2, 1 / 12), (b @ (A @ Ac), 1 / 24)]


def _stability(tab, z):
    s = tab.stages
    return 1.0 + z * tab.b @ np.linalg.solve(np.eye(s) - z * tab.A, np.ones(s))


@pytest.mark.parametrize("name", sorted(kernel_implicit.TABLEAUX))
def test_tableaux_have_their_order_and_stability(name):
    tab = kernel_implicit.TABLEAUX[name]
    n_conditions = {1: 1, 2: 2, 3: 4, 4: 8}[tab.order]
    for value, exact in _order_conditions(tab.A, tab.b)[:n_conditions]:
        assert value == pytest.approx(exact, abs=1e-14)
    assert np.allclose(np.triu(tab.A, 1), 0.0) and len(set(np.diag(tab.A)[int(tab.explicit_first):])) == 1
    # A-stable: |R| <= 1 on the imaginary axis (all four); L-stable: R(-inf) = 0 (all but the trapezoidal rule)
    assert all(abs(_stability(tab, 1j * y)) <= 1 + 1e-12 for y in np.logspace(-2, 4, 61))
    limit = abs(_stability(tab, -1e9))
    assert limit == pytest.approx(1.0, abs=1e-6) if name == "trapezoidal" else limit < 1e-6


def test_esdirk4_has_stage_order_two_and_is_stiffly_accurate():
    tab = kernel_implicit.TABLEAUX["esdirk4"]
    assert np.allclose(tab.A @ tab.c, tab.c**2 / 2, atol=1e-15)
    assert np.array_equal(tab.b, tab.A[-1]) and tab.c[-1] == pytest.approx(1.0, abs=1e-15)


# ----------------------------------------------------------------------------------------------- the engine
@pytest.mark.parametrize("driving", ["prescribed", "torque"])
def test_the_dirk_engine_with_the_trapezoidal_tableau_is_the_trapezoidal_kernel(driving, monkeypatch, case_with):
    """Both iterate to the same discrete trapezoidal solution (different predictors, different residual forms):
    with enough iterations they agree to round-off."""
    case = case_with("simulation.n_time_points=41", f'simulation.driving="{driving}"',
                     "simulation.max_step_s=1.25e-3", reading="horizontal")
    monkeypatch.setattr(integration, "TRAPEZOIDAL_ITERATIONS", 12)
    monkeypatch.setitem(integration.DIRK_METHODS, "esdirk4", ("trapezoidal", 12, 12))
    a = fa.simulate(with_sim(case, integrator="trapezoidal"))
    b = fa.simulate(with_sim(case, integrator="esdirk4"))
    assert np.max(np.abs(a.eta - b.eta)) <= 1e-10 * np.max(np.abs(a.eta))
    assert np.max(np.abs(a.theta_rad - b.theta_rad)) <= 1e-12
    assert np.max(np.abs(a.torques_Nm - b.torques_Nm)) <= 1e-9 * np.max(np.abs(a.torques_Nm))


def test_esdirk4_is_fourth_order(case_with, mcc_design, monkeypatch):
    """With converged stages (3 iterations) halving the step divides the error by ~13 (16 asymptotically; a
    second-order method: 4).  The shipped single iteration adds an error of second order (the predictor's
    error times h times the non-stiff Jacobian), below the scheme's own at the default 2.5 ms step (next test)."""
    d = mcc_design.diameters_m
    ref = fa.simulate(case_with("simulation.max_step_s=1.25e-5", 'simulation.integrator="rk4"'), d)
    monkeypatch.setitem(integration.DIRK_METHODS, "esdirk4", ("esdirk4", 3, 3))
    errors = []
    for h in (2.5e-3, 1.25e-3, 6.25e-4, 3.125e-4):
        r = fa.simulate(case_with('simulation.integrator="esdirk4"', f"simulation.max_step_s={h}"), d)
        errors.append(np.max(np.abs(r.deviation_m - ref.deviation_m)) / ref.max_deviation_m)
    ratios = np.array(errors[:-1]) / np.array(errors[1:])          # measured 15.8, 8.5, 13.9
    assert np.all(ratios > 7.0) and np.exp(np.mean(np.log(ratios))) > 10.0


@pytest.mark.parametrize("reading", ["vertical", "horizontal"])
def test_esdirk4_at_its_default_step_is_within_target(reading, case_with, mcc_design):
    """The default setting against a converged reference: the maximum deviation within 1e-3 (measured 2.6e-4
    and 4.2e-4 at 50 mm), the maximum |stress| within 3e-3 (1.5e-3, 2.1e-3), at 50 mm and at Table 1's MCC."""
    case = case_with(*ESDIRK, reading=reading)
    for d in (None, mcc_design.diameters_m):
        r, ref = fa.simulate(case, d), fa.simulate(with_sim(case, integrator="rk4", max_step_s=2.5e-5), d)
        assert abs(r.max_deviation_m / ref.max_deviation_m - 1.0) < 1e-3
        assert abs(r.max_abs_stress_Pa / ref.max_abs_stress_Pa - 1.0) < 3e-3
        assert np.max(np.abs(r.deviation_m - ref.deviation_m)) < 3e-3 * ref.max_deviation_m
        assert r.rhs_evaluations == 6 * 200


def test_one_newton_iteration_is_converged_with_prescribed_joints(case_with, monkeypatch):
    case = case_with(*ESDIRK)
    ref = rk4_reference(case)
    one = fa.simulate(case)
    monkeypatch.setitem(integration.DIRK_METHODS, "esdirk4", ("esdirk4", 4, 4))
    four = fa.simulate(case)
    scheme_error = np.max(np.abs(four.deviation_m - ref.deviation_m))
    assert np.max(np.abs(one.deviation_m - four.deviation_m)) < 0.2 * scheme_error


def test_torque_driven_joints(case_with):
    """Free joints (two Newton iterations per stage): the deviation history within 2e-3 of its maximum, the joint
    angles within 1e-5 rad of rk4's."""
    case = case_with(*ESDIRK, 'simulation.driving="torque"')
    r, ref = fa.simulate(case), rk4_reference(case)
    assert np.max(np.abs(r.deviation_m - ref.deviation_m)) < 2e-3 * ref.max_deviation_m
    assert np.max(np.abs(r.theta_rad - ref.theta_rad)) < 1e-5
    assert r.rhs_evaluations == (1 + 5 * 2) * 200


def test_fd_derivative_of_max_deviation_is_smooth(case_with):
    """As test_kernel's rk4 check: central differences in D21 at relative steps 1e-4 and 1e-6 agree to 1e-3."""
    case = case_with(*ESDIRK, reading="horizontal")
    d0 = case.initial_diameters_m

    def derivative(rel):
        up, down = d0.copy(), d0.copy()
        up[2] *= 1 + rel
        down[2] *= 1 - rel
        return (fa.simulate(case, up).max_deviation_m - fa.simulate(case, down).max_deviation_m) / (2 * rel * d0[2])

    assert abs(derivative(1e-6) / derivative(1e-4) - 1.0) < 1e-3


def test_a_non_finite_integration_is_a_simulation_error(monkeypatch, case_with):
    # chol_solve returns NaN where the Newton matrix is not positive definite; the NaN reaches the states
    case = case_with(*ESDIRK, "simulation.n_time_points=11")
    monkeypatch.setattr(integrators, "specialised", lambda name, model: lambda *a: np.full((11, 12), np.nan))
    with pytest.raises(fa.SimulationError, match="not finite"):
        fa.simulate(case)


# ----------------------------------------------------------------------------------------------- set-up work
@pytest.mark.parametrize("gravity", [(0.5, -9.81), (0.0, 0.0)])
def test_compiled_static_deflection_is_the_numpy_equilibrium(gravity):
    dyn = ArmDynamics(three_link_arm(gravity_m_s2=gravity))
    arm = kernel.pack(dyn)
    rng = np.random.default_rng(3)
    for _ in range(4):
        theta = rng.normal(size=3)
        want = dyn.static_deflection(theta)
        got = kernel_implicit.static_deflection(arm, theta, dyn.K, 8)
        assert np.max(np.abs(got - want)) <= 1e-13 * max(np.max(np.abs(want)), 1e-300)
        if gravity == (0.0, 0.0):
            assert np.all(got == 0.0)
    # and it is an equilibrium: the modal forces at rest vanish
    if gravity != (0.0, 0.0):
        _, f = dyn.mass_and_forces(theta, got, np.zeros(3), np.zeros(dyn.n_modes))
        assert np.max(np.abs(f[3:])) <= 1e-10 * np.max(np.abs(dyn.K @ got))


def test_the_joint_motion_is_sampled_once_per_trajectory(monkeypatch):
    traj = JointCycloidal((0.3, 0.8, -0.5), (1.0, -0.2, 0.4), 0.05)
    t = np.linspace(0.0, 0.05, 7)
    first = integration.joint_motion(traj, t)
    calls = []
    monkeypatch.setattr(JointCycloidal, "joint_motion", lambda self, t: calls.append(1) or (t, t, t))
    again = integration.joint_motion(traj, t)
    assert not calls and all(a is b for a, b in zip(first, again))
    integration.joint_motion(traj, t[:-1])                   # another sampling: computed
    assert calls == [1]

    class Mutable:                                           # not a frozen dataclass: never remembered
        duration_s = 1.0

        def joint_motion(self, t):
            calls.append(2)
            return np.zeros((len(t), 1)), np.zeros((len(t), 1)), np.zeros((len(t), 1))
    m = Mutable()
    integration.joint_motion(m, t)
    integration.joint_motion(m, t)
    assert calls.count(2) == 2


def test_rk4_solves_the_coupled_eigenproblem_once_per_simulation(monkeypatch):
    count = []
    real = integration.highest_frequency
    monkeypatch.setattr(integration, "highest_frequency", lambda *a: count.append(1) or real(*a))
    arm = three_link_arm(gravity_m_s2=(0.0, -9.81))
    simulate_arm(arm, JointCycloidal((0.3, 0.8, -0.5), (1.0, -0.2, 0.4), 0.05),
                 SimulationOptions(n_time_points=6, max_step_s=2.5e-4))
    assert count == [1]


def test_every_fixed_step_integrator_has_a_cost_estimate():
    assert set(budget.RHS_PER_STEP) == set(integration.FIXED_STEP)
    assert set(integration.COMPILED_ONLY) <= set(integration.FIXED_STEP)


def test_esdirk4_needs_the_compiled_kernel_one_line(paper_case_path):
    with pytest.raises(fa.CaseError, match=r"simulation.kernel: expected 'compiled' with integrator 'esdirk4'"):
        fa.load_case(paper_case_path, ['simulation.integrator="esdirk4"', 'simulation.kernel="numpy"'])


def test_a_spatial_case_without_an_integrator_gets_esdirk4_at_its_validated_step(repo_root, tmp_path):
    """Issue 21: the spatial default is esdirk4 at 0.5 ms, the step at which both spatial examples stay within
    3e-4 of rk4 at 25 us (tests/test_spatial_integrators.py); the planar default is untouched."""
    text = (repo_root / "cases" / "scara_pick.toml").read_text()
    lines = [l for l in text.splitlines() if not l.startswith(("integrator", "max_step_s"))]
    path = tmp_path / "scara.toml"
    path.write_text("\n".join(lines) + "\n")
    sim = fa.load_case(path).simulation
    assert (sim.integrator, sim.max_step_s) == ("esdirk4", 5e-4)
    assert fa.load_case(path, ["simulation.max_step_s=2e-4"]).simulation.max_step_s == 2e-4
    assert fa.load_case(path, ['simulation.integrator="rk4"']).simulation.max_step_s == 1e-4
    planar = fa.load_case(repo_root / "cases" / "two_link_pick_and_place.toml").simulation   # no such keys
    assert (planar.integrator, planar.max_step_s) == ("esdirk4", 2.5e-3)


def test_single_threaded_blas_limits_every_blas_library_with_a_kept_controller():
    threadpoolctl = pytest.importorskip("threadpoolctl")
    from om_flexarm.model import threads
    for _ in range(2):                                     # made once, then reused
        with threads.single_threaded_blas():
            blas = [lib for lib in threadpoolctl.threadpool_info() if lib["user_api"] == "blas"]
            assert blas and all(lib["num_threads"] == 1 for lib in blas)
    assert threads._controller is not None
