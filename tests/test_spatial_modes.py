"""Clamped-free spatial modes against frequency equations solved with scipy.optimize.brentq."""
import numpy as np
import pytest
from scipy.optimize import brentq

from om_flexarm.model.spatial import fem, modes
from om_flexarm.model.spatial import sections as sx

E, NU, RHO = 72e9, 0.33, 2700.0
G = E / (2 * (1 + NU))


def _roots(f, hi, n, samples=4000):
    grid = np.linspace(1e-6, hi, samples)
    vals = np.array([f(g) for g in grid])
    out = []
    for i in np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]:
        r = brentq(f, grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15)
        if abs(f(r)) < 1e-6 * max(1.0, abs(vals[i]), abs(vals[i + 1])):   # a root, not a pole of tan
            out.append(r)
    return np.array(out[:n])


def _link(n_el, section, L):
    sec = sx.stack([section] * n_el)
    mesh = fem.LinkMesh(L, n_el)
    K, M = fem.link_matrices(mesh, E, G, RHO, sec)
    return sec, K, M


def test_torsion_with_tip_disc():
    """Shaft with a tip disc J_d: z tan z = rho I_p L / J_d, omega = (z / L) sqrt(G J / (rho I_p))."""
    L, J_d = 0.6, 2.0e-4
    s = sx.CircularTube(0.05).section()
    mu = RHO * s.polar_moment_m4 * L / J_d
    z = _roots(lambda z: z * np.sin(z) - mu * np.cos(z), 8.0, 2)
    exact = z / L * np.sqrt(G * s.torsion_constant_m4 / (RHO * s.polar_moment_m4))
    errors = []
    for n_el in (40, 80):
        _, K, M = _link(n_el, s, L)
        m = modes.clamped_free_modes(K, M, {"torsion": 2}, tip_inertia_kg_m2=np.diag([J_d, 0.0, 0.0]),
                                     include_attached=True)
        assert m.kinds == ("torsion", "torsion")
        errors.append(m.omega_rad_s / exact - 1)
    errors = np.array(errors)
    assert np.all(np.abs(errors[1]) < 1e-4), errors
    # linear elements: the error falls as h^2 towards the frequency-equation root
    assert np.allclose(errors[0] / errors[1], 4.0, rtol=0.02)


def _tip_mass_bending_det(lam, mu, j):
    """Frequency determinant of the clamped-free Euler beam with tip mass (mu = M / rho A L) and rotary
    inertia (j = J / rho A L^3); W = a (cos - cosh) + b (sin - sinh) with EI W'' = w^2 J W', EI W''' = -w^2 M W."""
    c, s, ch, sh = np.cos(lam), np.sin(lam), np.cosh(lam), np.sinh(lam)
    r1 = (-(c + ch) + lam**3 * j * (s + sh), -(s + sh) - lam**3 * j * (c - ch))
    r2 = ((s - sh) + lam * mu * (c - ch), -(c + ch) + lam * mu * (s - sh))
    return (r1[0] * r2[1] - r1[1] * r2[0]) / ch**2


def test_determinant_reduces_to_the_classical_equation():
    """Without tip body the determinant is 1 + cos cosh = 0 (lambda_1 = 1.8751...)."""
    lam = _roots(lambda x: _tip_mass_bending_det(x, 0.0, 0.0), 8.0, 2)
    assert np.allclose(lam, [1.8751040687119611, 4.6940911329741745], rtol=1e-12)


@pytest.mark.parametrize("family, inertia_index", [("bending_y", 1), ("bending_z", 2)])
def test_bending_with_tip_mass_and_rotary_inertia(family, inertia_index):
    L, M_tip, J_tip = 0.6, 2.0, 3.0e-3
    s = sx.RectangularTube(0.04, 0.06, 0.003).section()
    I = s.iy_m4 if family == "bending_y" else s.iz_m4
    mu, j = M_tip / (RHO * s.area_m2 * L), J_tip / (RHO * s.area_m2 * L**3)
    lam = _roots(lambda x: _tip_mass_bending_det(x, mu, j), 12.0, 3)
    exact = lam**2 * np.sqrt(E * I / (RHO * s.area_m2 * L**4))
    inertia = np.diag([1e-3, 5e-3, 7e-3])
    inertia[inertia_index, inertia_index] = J_tip
    errors = []
    for n_el in (8, 16):
        _, K, M = _link(n_el, s, L)
        m = modes.clamped_free_modes(K, M, {family: 3, "axial": 1}, M_tip, inertia, include_attached=True)
        assert m.kinds == (family,) * 3 + ("axial",)
        errors.append(m.omega_rad_s[:3] / exact - 1)
    errors = np.array(errors)
    # 16 elements: mode 1 at round-off (~1e-8: the eigenproblem's conditioning), modes 2, 3 at 1e-6, 6e-6
    assert np.all(np.abs(errors[1]) < np.array([1e-7, 3e-6, 1e-5])), errors
    # cubic Hermite elements: the error falls as h^4 towards the frequency-equation roots
    assert np.allclose(errors[0, 1:] / errors[1, 1:], 16.0, rtol=0.03), errors
    # mass-normalised on the eigenproblem's mass matrix
    Mt = M.copy()
    Mt[-6:, -6:] += modes.rigid_body_mass(M_tip, inertia, np.zeros(3))
    assert np.allclose(m.phi.T @ Mt @ m.phi, np.eye(4), atol=1e-12)


def test_too_many_modes_is_a_clear_error():
    _, K, M = _link(2, sx.CircularTube(0.05).section(), 0.6)
    with pytest.raises(ValueError, match="torsion"):
        modes.clamped_free_modes(K, M, {"torsion": 3})


def test_dynamics_mass_matrix_at_rest_matches_the_eigenproblems():
    """With ``modes_include_attached`` and a centred tip body of diagonal inertia, the elastic block of the
    equations of motion at rest is the identity and the modal stiffness is diag(omega^2): the dynamics carries
    the tip body (through the tip frame's translation and three rotations) exactly as the eigenproblems do."""
    from om_flexarm.model.spatial import arm as sa
    from om_flexarm.model.spatial.dynamics import SpatialDynamics
    tip = sa.TipBody(1.3, np.diag([2e-3, 4e-3, 5e-3]))
    link = sa.Link(0.7, (sx.RectangularTube(0.04, 0.06, 0.003),) * 4, E, G, RHO, tip, 2, 2, 2, 2,
                   modes_include_attached=True)
    dyn = SpatialDynamics(sa.Arm((link,), (sa.Joint([0.0, 1.0, 0.0]),)))
    M, _ = dyn.mass_and_forces(np.array([0.4]), np.zeros(8), np.zeros(1), np.zeros(8))
    assert np.allclose(M[1:, 1:], np.eye(8), rtol=0, atol=1e-12)
    omega = dyn.links[0].modes.omega_rad_s
    assert np.allclose(dyn.K, np.diag(omega**2), rtol=1e-12, atol=1e-9 * omega.max() ** 2)
