"""Equivalent constraints in plain numpy: MCC, refined MCC, KS and its bias bound."""
import numpy as np
import openmdao.api as om
import pytest

from om_flexarm import constraints as agg


def _random_g(seed=0, n_c=5, n_t=41):
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, n_t)
    return np.array([1.0 + rng.uniform(-0.5, 0.5) * np.sin(2 * np.pi * (rng.uniform(0.5, 2) * t + rng.uniform()))
                     for _ in range(n_c)])


def test_constraint_histories_normalisation():
    stress = np.array([[75e6, -75e6], [0.0, 37.5e6]])
    deviation = np.array([0.0, 2e-3])
    g = agg.constraint_histories(stress, deviation, 75e6, 1e-3)
    assert g.shape == (5, 2)
    np.testing.assert_allclose(g[:2], [[0.0, 1.0], [2.0, 0.5]])    # 1 - sigma/sigma_allow
    np.testing.assert_allclose(g[2:4], [[2.0, 1.0], [0.0, 1.5]])   # 1 + sigma/sigma_allow
    np.testing.assert_allclose(g[4], [1.0, -1.0])                  # 1 - delta/delta_max
    assert len(agg.constraint_labels(["a", "b"])) == 5


def test_mcc_is_the_minimum_over_time():
    g = _random_g()
    value, index = agg.mcc(g)
    np.testing.assert_array_equal(value, g.min(axis=1))
    np.testing.assert_array_equal(index, g.argmin(axis=1))


def test_refined_mcc_is_exact_for_a_parabola_and_grid_independent():
    for n_t in (11, 17, 40):
        t = np.linspace(0.0, 1.0, n_t)
        g = (t - 0.3721) ** 2 - 0.5
        value, index = agg.mcc_refined(g)
        assert value[0] == pytest.approx(-0.5, abs=1e-12)
        assert index[0] * (t[1] - t[0]) == pytest.approx(0.3721, abs=1e-12)
    # a smooth non-parabolic history: refined error far below the grid minimum's
    t = np.linspace(0.0, 1.0, 21)
    g = 1.0 - np.sin(2.0 * np.pi * (t - 0.013)) ** 2
    assert abs(agg.mcc_refined(g)[0][0]) < 0.1 * abs(agg.mcc(g)[0][0])


@pytest.mark.parametrize("fun, jac", [(lambda g: agg.mcc(g)[0], agg.mcc_jacobian),
                                      (lambda g: agg.mcc_refined(g)[0], agg.mcc_refined_jacobian)])
def test_mcc_jacobians_against_finite_differences(fun, jac):
    g = _random_g(3)
    j = jac(g)
    h = 1e-7
    fd = np.zeros_like(j)
    for r in range(g.shape[0]):
        for n in range(g.shape[1]):
            e = np.zeros_like(g)
            e[r, n] = h
            fd[:, r, n] = (fun(g + e) - fun(g - e)) / (2 * h)
    np.testing.assert_allclose(j, fd, atol=1e-6)


@pytest.mark.parametrize("rho", [10.0, 30.0, 50.0])
def test_ks_bias_within_bound(rho):
    g = _random_g(1, n_t=201)
    bias = g.min(axis=1) - agg.ks(g, rho)
    assert np.all(bias >= 0.0)
    assert np.all(bias <= agg.ks_bias_bound(201, rho) + 1e-12)
    # the bound is reached when all values are equal
    assert agg.ks(np.zeros((1, 201)), rho)[0] == pytest.approx(-agg.ks_bias_bound(201, rho))


def test_ks_matches_openmdao_kscomp_with_lower_flag():
    """om.KSComp(lower_flag=True) returns -g_bar of the paper's eq. 10; the constraint is KS <= 0."""
    g = _random_g(2, n_t=31)
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("ks", om.KSComp(width=31, vec_size=g.shape[0], rho=30.0, lower_flag=True))
    prob.setup()
    prob.set_val("ks.g", g)
    prob.run_model()
    np.testing.assert_allclose(-prob.get_val("ks.KS").ravel(), agg.ks(g, 30.0), rtol=1e-12)


def test_all_points_flattens_row_by_row():
    g = np.arange(6.0).reshape(2, 3)
    np.testing.assert_array_equal(agg.all_points(g), [0, 1, 2, 3, 4, 5])
