"""A beam spinning about a vertical axis under gravity: the steady out-of-plane sag against a quasi-static
estimate with centrifugal stiffening, computed here independently: 120 planar Hermite elements in the
vertical plane of the beam, each with the standard geometric stiffness of a constant axial force (its
mid-element value of P(x) = Omega^2 (int_x^L rho A s ds + m_tip L)), under the beam's weight and the tip
weight."""
import numpy as np

from om_flexarm.model.spatial import arm as sa
from om_flexarm.model.spatial import sections as ss
from om_flexarm.model.spatial.simulate import JointFunctions, SimulationOptions, simulate

E, RHO, G0 = 70e9, 2700.0, 9.81
L, D, M_TIP, OMEGA, T_UP = 1.0, 0.02, 0.05, 60.0, 0.4


def quasi_static_sag(omega, n_el=120):
    sec = ss.CircularTube(D).section()
    EI, mu = E * sec.iy_m4, RHO * sec.area_m2
    l = L / n_el
    K = np.zeros((2 * n_el + 2,) * 2)
    f = np.zeros(2 * n_el + 2)
    kb = EI / l**3 * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l**2, -6 * l, 2 * l**2],
                               [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l**2, -6 * l, 4 * l**2]])
    kg = 1 / (30 * l) * np.array([[36, 3 * l, -36, 3 * l], [3 * l, 4 * l**2, -3 * l, -l**2],
                                  [-36, -3 * l, 36, -3 * l], [3 * l, -l**2, -3 * l, 4 * l**2]])
    for e in range(n_el):
        xm = (e + 0.5) * l
        P = omega**2 * (mu * (L**2 - xm**2) / 2 + M_TIP * L)
        d = slice(2 * e, 2 * e + 4)
        K[d, d] += kb + P * kg
        f[d] += -mu * G0 * np.array([l / 2, l**2 / 12, l / 2, -(l**2) / 12])   # consistent weight load
    f[-2] -= M_TIP * G0
    return np.linalg.solve(K[2:, 2:], f[2:])[-2]        # tip displacement along +z (up)


def test_spinning_beam_steady_out_of_plane_sag():
    link = sa.Link(L, (ss.CircularTube(D),) * 6, E, E / 2.6, RHO, sa.TipBody(M_TIP), n_bending_z=0, n_bending_y=3,
                   n_axial=0, n_torsion=0)
    arm = sa.Arm((link,), (sa.Joint([0, 0, 1]),), gravity_m_s2=[0, 0, -G0], geometric_stiffening=True,
                 rayleigh_alpha_1_s=60.0)

    def rate(t):   # smooth spin-up to OMEGA in T_UP, then constant
        s = np.clip(np.asarray(t, float) / T_UP, 0, 1)
        return OMEGA * (s - np.sin(2 * np.pi * s) / (2 * np.pi))

    def angle(t):
        t = np.asarray(t, float)
        s = np.clip(t / T_UP, 0, 1)
        up = OMEGA * T_UP * (s**2 / 2 + (np.cos(2 * np.pi * s) - 1) / (4 * np.pi**2))
        return up + OMEGA * np.maximum(t - T_UP, 0.0)

    def accel(t):
        t = np.asarray(t, float)
        s = np.clip(t / T_UP, 0, 1)
        return np.where(t <= T_UP, OMEGA / T_UP * (1 - np.cos(2 * np.pi * s)), 0.0)

    motion = JointFunctions(lambda t: angle(t)[..., None], lambda t: rate(t)[..., None],
                            lambda t: accel(t)[..., None], 1.5)
    r = simulate(arm, motion, SimulationOptions(n_time_points=31, max_step_s=2e-4))
    assert abs(r.theta_dot_rad_s[-1, 0] - OMEGA) < 1e-12
    sag = r.nodal_displacements[0][:, -1, 2]                     # tip w (link z = global up)
    assert np.ptp(sag[-4:]) < 1e-4 * abs(sag[-1])               # steady
    at_rest, spinning = quasi_static_sag(0.0), quasi_static_sag(OMEGA)
    assert spinning / at_rest < 0.85                              # stiffening matters here
    assert abs(sag[0] / at_rest - 1) < 1e-3                       # static start (3 modes: 3e-4)
    assert abs(sag[-1] / spinning - 1) < 5e-4, (sag[-1], spinning, at_rest)   # achieved 5e-5
