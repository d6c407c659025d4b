"""Time-dependent constraints beyond the paper (issue 6): critical points, IE, lower-bound and adaptive KS,
the violation integral, and the fine-grid check of every optimum."""
import numpy as np
import openmdao.api as om
import pytest
from openmdao.utils.assert_utils import assert_check_partials

import om_flexarm as fa
from om_flexarm import constraints as aggregates
from om_flexarm import constraints as aggregation
from om_flexarm.components import CriticalPoints, InducedExponential, ViolationIntegral
from om_flexarm.constraints.critical_points import critical_points, interpolate, local_minima
from om_flexarm.problem import fine_grid_check

# rk4 at 0.1 ms: the integrator of the paper's case files until they moved to esdirk4, with which issue 6's
# claims and the designs below were measured
RK4 = ('simulation.integrator="rk4"', "simulation.max_step_s=1e-4")


def random_histories(rng, n_c=7, n_t=60):
    """Smooth random histories: a few sinusoids of random frequency, amplitude and phase."""
    t = np.linspace(0.0, 1.0, n_t)
    g = np.zeros((n_c, n_t))
    for _ in range(4):
        f = rng.uniform(0.5, 6.0, size=(n_c, 1))
        g += rng.uniform(0.05, 0.5, size=(n_c, 1)) * np.sin(2 * np.pi * f * t + rng.uniform(0, 6.3, (n_c, 1)))
    return g + rng.uniform(-0.2, 0.5, size=(n_c, 1))


@pytest.mark.parametrize("seed", range(20))
@pytest.mark.parametrize("rho", [5.0, 50.0, 500.0])
def test_ie_is_a_lower_and_ks_an_upper_bound_of_the_max(seed, rho):
    """For the violation f = -g: KS >= max f >= IE, and lower-bound KS <= max f, on random histories."""
    rng = np.random.default_rng(seed)
    g = rng.normal(size=(5, 200)) * rng.uniform(0.01, 2.0) if seed % 2 else random_histories(rng)
    f_max = (-g).max(axis=1)
    ks_f = -aggregation.ks(g, rho)
    ie_f = -aggregates.induced_exponential(g, rho)
    shift = aggregation.ks_bias_bound(g.shape[1], rho)
    assert np.all(ks_f >= f_max - 1e-12)
    assert np.all(ie_f <= f_max + 1e-12)
    assert np.all(ks_f - shift <= f_max + 1e-12)
    # IE is the weighted mean of the values it weighs, so it never falls below the mean either
    assert np.all(ie_f >= (-g).mean(axis=1) - 1e-12)


def test_ie_converges_to_the_max_faster_than_ks():
    g = random_histories(np.random.default_rng(3), n_t=201)
    for rho in (20.0, 100.0):
        err_ie = aggregates.induced_exponential(g, rho) - g.min(axis=1)
        err_ks = g.min(axis=1) - aggregation.ks(g, rho)
        assert np.all(err_ie < err_ks)


def test_ks_lower_option_constrains_ks_at_the_shift(horizontal_case):
    case = horizontal_case
    prob = fa.build_problem(case, "ks-lower", rho=30.0, recorder=None)
    prob.run_model()
    cons = prob.model.get_constraints()
    assert cons["aggregate.KS"]["upper"] == pytest.approx(np.log(case.simulation.n_time_points) / 30.0)


def test_violation_integral_is_zero_when_feasible_and_grows_quadratically():
    g = np.array([[0.5, 0.2, 0.1, 0.3], [0.1, -0.1, -0.2, 0.4]])
    psi = aggregates.violation_integral(g)
    assert psi[0] == 0.0
    w = aggregates.trapezoid_weights(4)
    assert psi[1] == pytest.approx(w[1] * 0.01 + w[2] * 0.04)
    assert aggregates.violation_integral(2 * g)[1] == pytest.approx(4 * psi[1])


def two_peaks(n_t, a):
    """g(t) = 1 minus two Gaussian peaks of heights 1 and 1 + a, at t = 0.3 and 0.7 (tied at a = 0)."""
    t = np.linspace(0.0, 1.0, n_t)
    return 1.0 - np.exp(-((t - 0.31) / 0.06) ** 2) - (1 + a) * np.exp(-((t - 0.7) / 0.06) ** 2)


def test_critical_points_are_smooth_where_mcc_ties():
    """Through a tie of two peaks MCC's min has a kink; the two critical-point constraints stay smooth."""
    a = np.linspace(-0.06, 0.02, 81)       # MCC's grid values tie near a = -0.027, the true peaks at a = 0
    cp = np.array([critical_points(two_peaks(51, x)[None, :], max_points=2)[0][0] for x in a])
    mcc = np.array([aggregation.mcc(two_peaks(51, x)[None, :])[0][0] for x in a])
    # the two smallest minima as a set: their sum and product are smooth (the labels swap at the tie)
    second_diff = lambda y: np.abs(np.diff(y, 2)).max()
    assert second_diff(mcc) > 100 * second_diff(cp.sum(axis=1))
    assert second_diff(cp.prod(axis=1)) < 1e-4
    # the first slot is the more critical peak, the second the other one, both between grid points
    assert np.all(cp[:, 0] <= cp[:, 1])
    true_low = np.array([two_peaks(100001, x).min() for x in a])
    assert np.abs(cp[:, 0] - true_low).max() < 0.2 * np.abs(mcc - true_low).max()


@pytest.mark.parametrize("n_t", [41, 101, 401])
def test_critical_points_depend_little_on_the_grid(n_t):
    true = two_peaks(200001, 0.01).min()
    value = critical_points(two_peaks(n_t, 0.01)[None, :])[0][0, 0]
    grid = two_peaks(n_t, 0.01).min()
    assert abs(value - true) <= abs(grid - true) + 1e-12
    assert abs(value - true) < 2e-2 * (40 / n_t) ** 3 + 1e-6


def test_critical_points_padding_threshold_and_end_points():
    t = np.linspace(0, 1, 101)
    g = np.vstack([np.full(101, 0.7),                      # flat (a failed simulation): its grid minimum
                   1.0 - 0.5 * t,                          # monotone: the end is the minimum
                   0.9 + 0.05 * np.cos(2 * np.pi * 3 * t)])  # minima above the threshold: inactive slots
    values, tau = critical_points(g, max_points=3, threshold=0.8)
    np.testing.assert_allclose(values[0], [0.7, 0.8, 0.8])
    np.testing.assert_allclose(values[1], [0.5, 0.8, 0.8])
    assert tau[1, 0] == 100.0
    np.testing.assert_allclose(values[2], 0.8)
    # the interpolant passes through the samples
    y = random_histories(np.random.default_rng(1))
    np.testing.assert_allclose(interpolate(y, np.arange(y.shape[1])), y, atol=1e-14)
    tau, v = local_minima(y[0])
    assert np.all(np.diff(tau) > 0)


def check_component(comp, g):
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("c", comp)
    prob.setup(force_alloc_complex=True)
    prob.set_val("c.g", g)
    prob.run_model()
    return prob.check_partials(method="fd", form="central", step=1e-7, out_stream=None)


def test_partials_of_the_new_components():
    rng = np.random.default_rng(0)
    g = random_histories(rng, n_c=5, n_t=40)
    n_c, n_t = g.shape
    data = check_component(InducedExponential(n_constraints=n_c, n_time_points=n_t, rho=20.0), g)
    assert_check_partials(data, atol=1e-6, rtol=1e-5)
    data = check_component(ViolationIntegral(n_constraints=n_c, n_time_points=n_t), g)
    assert_check_partials(data, atol=1e-6, rtol=1e-5)
    data = check_component(CriticalPoints(n_constraints=n_c, n_time_points=n_t, max_points=3, threshold=0.9), g)
    data["c"].pop(("critical_index", "g"))    # a diagnostic output, no partials declared
    assert_check_partials(data, atol=1e-5, rtol=1e-4)


@pytest.mark.parametrize("aggregation", ["ks-lower", "ks-adaptive", "ie", "integral", "critical-points"])
def test_totals_of_the_new_options_at_the_initial_design(aggregation, horizontal_case):
    case = horizontal_case
    prob = fa.build_problem(case, aggregation, rho=30.0, recorder=None)
    prob.run_model()
    of = [n for n in prob.model.get_constraints()]
    data = prob.check_totals(of=of, method="fd", form="central", step=1e-5, step_calc="rel_element",
                             out_stream=None)
    for key, d in data.items():
        J, F = d["J_fwd"], d["J_fd"]
        # critical points: FD across a slot relabelling of the inactive stress wiggles is meaningless;
        # compare the slots whose value is below 0.5 (the deviation's most critical peaks)
        if aggregation == "critical-points":
            keep = prob.get_val("aggregate.g_cp").ravel() < 0.5
            assert keep.any()             # else the comparison below would be empty and could not fail
            J, F = J[keep], F[keep]
        np.testing.assert_allclose(J, F, atol=1e-5, rtol=1e-3)


def test_fine_grid_check(case_with):
    case = case_with("simulation.n_time_points=51", reading="horizontal")
    d = case.initial_diameters_m
    fine = fine_grid_check(case, d)
    assert fine["fine_n_time_points"] == 501
    r = fa.simulate(case, d)
    coarse = aggregation.constraint_histories(r.stress_Pa, r.deviation_m, 75e6, 1e-3).min()
    assert fine["fine_constraint_min"] <= coarse + 1e-12          # the fine grid contains the coarse one
    assert fine["fine_worst_constraint"] == "deviation"
    assert fine["fine_max_deviation_m"] >= r.deviation_m.max() - 1e-15


@pytest.mark.slow          # two rk4 optimisations, about 15 s: issue 6's claim, kept as it was measured
def test_critical_points_optimum_against_mcc(case_with):
    """From 50 mm on the paper's case: converges without wandering, feasible between the samples, and
    no heavier than MCC's optimum (computed here) by more than 0.5%.  Issue 6's claim, made with plain
    SLSQP (move_limit=None), which takes 22 iterations here; the default optimiser's path is longer in this
    reading (48 + 8 + 1 iterations over its three SLSQP runs, docs/convergence.md) and is held to its own
    bounds in tests/test_convergence_matrix.py.  With rk4 at 0.1 ms, the integrator of the claim (on the
    cases' esdirk4 both optima are feasible between the samples, MCC by 2e-5 and critical points by 1e-7)."""
    case = case_with(*RK4, reading="horizontal")
    mcc = fa.run_problem(fa.build_problem(case, "mcc", recorder=None, move_limit=None))
    cp = fa.run_problem(fa.build_problem(case, "critical-points", recorder=None, move_limit=None))
    assert cp.success and mcc.success
    assert cp.iterations <= 35
    assert cp.simulation_failures == 0
    assert cp.fine_n_time_points == 10 * (case.simulation.n_time_points - 1) + 1
    assert cp.fine_constraint_min >= -1e-4                    # 0.1 um of the 1 mm deviation allowance
    assert cp.fine_constraint_min >= mcc.fine_constraint_min  # at least as feasible as MCC between samples
    assert cp.weight_N <= 1.005 * mcc.weight_N
    assert cp.weight_N >= 0.995 * mcc.weight_N                # and not lighter by violating the constraint


# the critical-point optimum of the paper's case found at N_t = 101 on the N_t samples alone (before the dense
# grid; benchmarks/convergence_results.json): its deviation peaks between the samples, 0.6 um above the limit
CP_101_OPTIMUM_MM = [57.519008, 45.947752, 37.451311, 26.140300]


def test_critical_points_locate_the_peak_between_the_samples(case_with):
    """At N_t = 101 (5 ms) the chain of critical points runs on the dense grid (1 ms, 501 samples): its most
    critical value is the minimum of g of an independent 2001-point simulation (0.25 ms samples, a different rk4
    step: 0.083 against 0.1 ms) to 1e-5 (measured 1.9e-6), where the N_t samples alone miss it by 6e-4."""
    case = case_with("simulation.n_time_points=101", *RK4)          # the integrator the design was found with
    fine = fine_grid_check(case, np.array(CP_101_OPTIMUM_MM) * 1e-3, factor=20)     # N_t = 2001
    assert fine["fine_n_time_points"] == 2001
    values, shapes = {}, {}
    for label, options in (("dense", {}), ("plain", {"dense_spacing_s": 1.0})):
        prob = fa.build_problem(case, "critical-points", aggregation_options=options)
        prob.set_val("design.D", CP_101_OPTIMUM_MM, units="mm")
        prob.run_model()
        values[label] = float(prob.get_val("aggregate.g_cp").min())
        shapes[label] = prob.get_val("aggregate.g_cp").shape
        n_chain = prob.get_val("simulation.t").size
        assert n_chain == {"dense": 501, "plain": 101}[label]
    assert shapes["dense"] == shapes["plain"]                      # the constraints do not grow with the grid
    assert fine["fine_constraint_min"] < -5e-4                     # the design violates the limit between samples
    assert abs(values["dense"] - fine["fine_constraint_min"]) < 1e-5
    assert values["plain"] - fine["fine_constraint_min"] > 5e-4    # the N_t samples alone: 6.0e-4 too optimistic


def test_dense_grid_factor_and_setting():
    from om_flexarm.components.aggregations import aggregation as entry, aggregation_settings, dense_factor
    assert dense_factor(5e-3, 1e-3) == 5                           # exactly 5 spacings: not 6
    assert dense_factor(2.5e-3, 1e-3) == 3 and dense_factor(1e-3, 1e-3) == 1 and dense_factor(1e-3, 1.0) == 1
    with pytest.raises(ValueError, match=r"aggregation_options.dense_spacing_s: expected a positive number"):
        aggregation_settings({"dense_spacing_s": 0.0})
    with pytest.raises(ValueError, match=r"aggregation_options.dense_spacing_s: expected a number"):
        aggregation_settings({"dense_spacing_s": "1 ms"})
    assert not entry("ks-adaptive").dense and entry("critical-points").dense
