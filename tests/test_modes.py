"""Clamped-free modes against the frequency equations of continuous beams and bars.

Bending, Euler-Bernoulli cantilever with a tip mass M_t (mu = M_t / m_beam), beta = b L:

    1 + cos(beta) cosh(beta) + mu beta (cos(beta) sinh(beta) - sin(beta) cosh(beta)) = 0,
    omega = beta^2 sqrt(E I / (rho A L^4)).

Axial bar with a tip mass: u = sin(k x), E A u'(L) = M_t omega^2 u(L) with k = omega / c, c^2 = E A / (rho A),
so E A k cos(kL) = M_t c^2 k^2 sin(kL), i.e. z tan z = rho A L / M_t = 1 / mu with z = k L, and
omega = z c / L = z sqrt(E A / (m_beam L)).  mu = 0 gives z = pi / 2 (and (2j - 1) pi / 2 for mode j).

Consistent-mass finite elements are Rayleigh-Ritz approximations, so their frequencies are upper bounds.
"""
import numpy as np
import pytest
from scipy.optimize import brentq

from om_flexarm.model.arm import Link
from om_flexarm.model.invariants import link_invariants, link_matrices
from om_flexarm.model.modes import clamped_free_modes
from om_flexarm.model.sections import GivenSection

E, RHO, L = 72e9, 2700.0, 0.6
SEC = GivenSection(7.0e-4, 1.6e-7, 0.025)
M_BEAM = RHO * SEC.area_m2 * L
CANTILEVER_ROOTS = (1.8751040687, 4.6940911330, 7.8547574382)


def bending_root(mu: float) -> float:
    """First root beta = b L of the tip-mass cantilever frequency equation."""
    def f(b):
        return 1 + np.cos(b) * np.cosh(b) + mu * b * (np.cos(b) * np.sinh(b) - np.sin(b) * np.cosh(b))
    return brentq(f, 1e-3, CANTILEVER_ROOTS[0] + 1e-9, xtol=1e-14)


def axial_root(mu: float) -> float:
    """First root z of z tan z = 1 / mu (pi / 2 for mu = 0)."""
    if mu == 0.0:
        return np.pi / 2
    return brentq(lambda z: mu * z * np.sin(z) - np.cos(z), 1e-12, np.pi / 2, xtol=1e-15)


def bending_omega(beta, EI, rhoA, length):
    return beta**2 * np.sqrt(EI / (rhoA * length**4))


def axial_omega(z, EA, m_beam, length):
    return z * np.sqrt(EA / (m_beam * length))


def link_with_tip(n_el, mu, **kw):
    return Link(L, n_el, E, RHO, SEC.properties(n_el), tip_mass_kg=mu * M_BEAM, modes_include_attached=True,
                **kw)


def test_frequency_equations_limits():
    # independent sanity of the reference roots: mu = 0 is the bare cantilever; for large mu the
    # massless-spring limit omega^2 = 3 E I / (M_t L^3) i.e. beta^4 = 3 / mu, and z^2 = 1 / mu
    assert bending_root(0.0) == pytest.approx(CANTILEVER_ROOTS[0], rel=1e-9)
    assert bending_root(1e4) ** 4 == pytest.approx(3 / 1e4, rel=1e-3)
    assert axial_root(1e4) ** 2 == pytest.approx(1e-4, rel=1e-3)


@pytest.mark.parametrize("mu", [0.0, 0.5, 1.0, 5.0])
@pytest.mark.parametrize("n_el", [8, 12])
def test_first_bending_frequency_with_tip_mass(mu, n_el):
    inv = link_invariants(link_with_tip(n_el, mu, n_bending_modes=1, n_axial_modes=1))
    omega_fe = inv.modes.omega_rad_s[inv.modes.kinds.index("bending")]
    exact = bending_omega(bending_root(mu), E * SEC.second_moment_m4, RHO * SEC.area_m2, L)
    assert omega_fe == pytest.approx(exact, rel=5e-3)
    assert omega_fe >= exact * (1 - 1e-10)          # Rayleigh-Ritz upper bound


@pytest.mark.parametrize("mu", [0.0, 0.5, 1.0, 5.0])
def test_first_axial_frequency_with_tip_mass(mu):
    inv = link_invariants(link_with_tip(8, mu, n_bending_modes=1, n_axial_modes=1))
    omega_fe = inv.modes.omega_rad_s[inv.modes.kinds.index("axial")]
    exact = axial_omega(axial_root(mu), E * SEC.area_m2, M_BEAM, L)
    assert omega_fe == pytest.approx(exact, rel=5e-3)
    assert omega_fe >= exact * (1 - 1e-10)


def test_tip_mass_ignored_without_attached_option():
    # modes_include_attached=False: the eigenproblem is the bare beam's, whatever the tip mass
    link = Link(L, 8, E, RHO, SEC.properties(8), tip_mass_kg=3.0, n_bending_modes=1, n_axial_modes=1)
    omega = link_invariants(link).modes.omega_rad_s
    bare = bending_omega(CANTILEVER_ROOTS[0], E * SEC.second_moment_m4, RHO * SEC.area_m2, L)
    assert omega[0] == pytest.approx(bare, rel=1e-3)


def test_cantilever_frequency_ratios_and_axial_harmonics():
    n_el = 10
    link = Link(L, n_el, E, RHO, SEC.properties(n_el), n_bending_modes=3, n_axial_modes=3)
    modes = link_invariants(link).modes
    bend = modes.omega_rad_s[[k == "bending" for k in modes.kinds]]
    axial = modes.omega_rad_s[[k == "axial" for k in modes.kinds]]
    rhoA = RHO * SEC.area_m2
    exact_b = [bending_omega(b, E * SEC.second_moment_m4, rhoA, L) for b in CANTILEVER_ROOTS]
    assert bend == pytest.approx(exact_b, rel=2e-3)
    assert bend[1] / bend[0] == pytest.approx((CANTILEVER_ROOTS[1] / CANTILEVER_ROOTS[0]) ** 2, rel=2e-3)
    assert bend[2] / bend[0] == pytest.approx((CANTILEVER_ROOTS[2] / CANTILEVER_ROOTS[0]) ** 2, rel=3e-3)
    c = np.sqrt(E / RHO)
    exact_a = [(2 * j - 1) * np.pi / 2 * c / L for j in (1, 2, 3)]
    # linear elements with consistent mass: relative error ~ (k h)^2 / 24 (2.6 % for the third mode here)
    kh = np.array([(2 * j - 1) * np.pi / 2 / n_el for j in (1, 2, 3)])
    assert axial / exact_a - 1 == pytest.approx(kh**2 / 24, rel=0.1)


@pytest.mark.parametrize("attached", [False, True])
def test_modes_are_mass_normalised(attached):
    n_el = 6
    link = Link(L, n_el, E, RHO, SEC.properties(n_el), tip_mass_kg=2.0, tip_rotary_inertia_kg_m2=0.01,
                n_bending_modes=4, n_axial_modes=2, modes_include_attached=attached)
    _, K, M, _ = link_matrices(link)
    if attached:
        M = M.copy()
        M[-3, -3] += 2.0
        M[-2, -2] += 2.0
        M[-1, -1] += 0.01
    modes = clamped_free_modes(K, link_matrices(link)[2], 4, 2, 2.0, 0.01, attached)
    phi = modes.phi
    assert phi.T @ M @ phi == pytest.approx(np.eye(6), abs=1e-10)
    kk = phi.T @ K @ phi
    assert kk == pytest.approx(np.diag(modes.omega_rad_s**2), abs=1e-12 * np.abs(kk).max())
    # bending modes have no axial DOF and axial modes no transverse DOF
    for j, kind in enumerate(modes.kinds):
        axial_part = np.abs(phi[0::3, j]).max()
        bend_part = max(np.abs(phi[1::3, j]).max(), np.abs(phi[2::3, j]).max())
        assert (axial_part if kind == "bending" else bend_part) == 0.0


def test_mode_convergence_is_monotone():
    rhoA = RHO * SEC.area_m2
    exact = bending_omega(bending_root(1.0), E * SEC.second_moment_m4, rhoA, L)
    errors = []
    for n_el in (1, 2, 4, 8):
        om = link_invariants(link_with_tip(n_el, 1.0, n_bending_modes=1, n_axial_modes=0)).modes.omega_rad_s[0]
        errors.append(om / exact - 1)
    assert all(e >= -1e-12 for e in errors)
    assert all(a > b for a, b in zip(errors, errors[1:]))
