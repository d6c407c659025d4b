"""Gyroscopic dynamics: a disc at the end of a (nearly massless) cantilever shaft spinning about the shaft
axis, the shaft being the link and the spin its joint (axis along the link).  Independent number: the
stationary-frame whirl equation of the overhung disc (e.g. Genta, Dynamics of Rotating Systems, ch. 4),

    (k11 - m w^2) (k22 - J_d w^2 + J_p Omega w) - k12^2 = 0,
    [k11 k12; k12 k22] = E I / L^3 [12, -6 L; -6 L, 4 L^2]  (tip force / moment stiffness),

with forward (w > 0) and backward (w < 0) whirl roots.  The spatial model's link frame spins with the shaft,
so its linearised free-vibration frequencies (finite differences of the equations of motion about the
spinning straight state) are |w - Omega| for the four roots."""
import numpy as np
from scipy.linalg import eig

from om_flexarm.model.spatial import arm as sa
from om_flexarm.model.spatial import sections as ss
from om_flexarm.model.spatial.dynamics import SpatialDynamics

E, L, D = 70e9, 0.5, 0.02
M_DISC, JP, JD = 2.0, 0.02, 0.011
OMEGA = 400.0


def whirl_roots(omega):
    I = ss.CircularTube(D).section().iy_m4
    k11, k12, k22 = 12 * E * I / L**3, -6 * E * I / L**2, 4 * E * I / L
    # (k11 - m w^2)(k22 - Jd w^2 + Jp W w) - k12^2 as a polynomial in w
    a = np.polymul([-M_DISC, 0.0, k11], [-JD, JP * omega, k22])
    a[-1] -= k12**2
    roots = np.roots(a)
    assert np.allclose(roots.imag, 0.0)
    return np.sort(roots.real)


def linearised_frequencies(omega):
    """Free-vibration frequencies (rad/s) of the spinning arm, from finite differences of its equations of
    motion about the straight state (a complete bending basis: 2 Hermite elements are exact for a massless
    shaft)."""
    tip = sa.TipBody(M_DISC, np.diag([JP, JD, JD]))
    link = sa.Link(L, (ss.CircularTube(D),) * 2, E, E / 2.6, 1e-4, tip, n_bending_z=4, n_bending_y=4, n_axial=0,
                   n_torsion=0, modes_include_attached=True)
    dyn = SpatialDynamics(sa.Arm((link,), (sa.Joint([1.0, 0.0, 0.0]),)))
    nm, th, thd = dyn.n_modes, np.array([0.3]), np.array([omega])
    zero = np.zeros(nm)
    M = dyn.mass_and_forces(th, zero, thd, zero)[0][1:, 1:]

    def f(q, qd):
        return dyn.mass_and_forces(th, q, thd, qd)[1][1:]

    assert np.max(np.abs(f(zero, zero))) < 1e-9                      # spinning straight: an equilibrium
    h = 1e-7
    eye = np.eye(nm)
    Kq = -np.array([(f(h * e, zero) - f(-h * e, zero)) / (2 * h) for e in eye]).T
    Cq = -np.array([(f(zero, h * e) - f(zero, -h * e)) / (2 * h) for e in eye]).T
    A = np.block([[np.zeros((nm, nm)), np.eye(nm)], [-np.linalg.solve(M, Kq), -np.linalg.solve(M, Cq)]])
    lam = eig(A, right=False)
    assert np.max(np.abs(lam.real)) < 1e-6 * np.max(np.abs(lam.imag))   # undamped: purely imaginary
    return np.sort(np.abs(lam.imag))[::2][:4]                           # the four disc-dominated ones


def test_overhung_disc_whirl_frequencies():
    for omega in (0.0, OMEGA, 2.5 * OMEGA):
        expected = np.sort(np.abs(whirl_roots(omega) - omega))
        got = linearised_frequencies(omega)
        assert np.allclose(got, expected, rtol=1e-8), (omega, got / expected - 1)   # achieved 2.4e-9
