"""The chained floating frames in 3-D: an L-shaped two-link arm (joint 2 turned by 90 deg about z at the
tip of link 1) under gravity normal to its plane.  Links nearly massless (rho = 1e-9 kg/m^3), a tip mass m
at the end of link 2, every mode of every family kept (a complete basis per link): the static equilibrium of the dynamics
model must give the closed-form tip deflection P a^3 / (3 E I1) + P b^3 / (3 E I2) + P a b^2 / (G J1),
P = m g: link 2 rides on the deformed tip of link 1, including its twist (torsion) and slope."""
import numpy as np

from om_flexarm.model.spatial import arm as sa
from om_flexarm.model.spatial import sections as ss
from om_flexarm.model.spatial.dynamics import SpatialDynamics, axis_rotation

E, G = 70e9, 26e9


def full_modes_link(length, section, n_el, tip):
    return sa.Link(length, (section,) * n_el, E, G, 1e-9, tip, n_bending_z=2 * n_el, n_bending_y=2 * n_el,
                   n_axial=n_el, n_torsion=n_el)


def test_l_shaped_arm_static_tip_deflection():
    a, b, m, g = 0.7, 0.5, 1e-3, 9.81      # small load: the model's finite-rotation terms are O(delta / L)
    s1, s2 = ss.CircularTube(0.05).section(), ss.CircularTube(0.032, 0.15).section()
    arm = sa.Arm((full_modes_link(a, s1, 3, sa.TipBody()), full_modes_link(b, s2, 2, sa.TipBody(m))),
                 (sa.Joint([0, 0, 1]), sa.Joint([0, 0, 1], offset_rotation=axis_rotation([0, 0, 1], np.pi / 2))),
                 gravity_m_s2=[0.0, 0.0, -g])
    dyn = SpatialDynamics(arm)
    theta = np.zeros(2)
    eta = dyn.static_deflection(theta)
    d = dyn.end_effector(theta, eta) - dyn.end_effector(theta, np.zeros_like(eta))
    P = m * g
    want = P * a**3 / (3 * E * s1.iy_m4) + P * b**3 / (3 * E * s2.iy_m4) + P * a * b**2 / (G * s1.torsion_constant_m4)
    assert abs(-d[2] / want - 1) < 1e-9, (-d[2] / want - 1)          # achieved 1.5e-10
    assert abs(d[0]) < 1e-5 * want and abs(d[1]) < 1e-5 * want        # second order in the rotations
