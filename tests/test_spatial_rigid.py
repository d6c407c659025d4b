"""Rigid inverse dynamics of one link on a tilted revolute axis against the fixed-axis closed form
tau = I_u theta_ddot - u . sum(r x m g), with I_u = int |u x p|^2 dm + (u . e_x)^2 rho I_p L + u^T J_c u
(the gyroscopic terms have no component on a fixed axis); the rigid part of the spatial equations."""
import numpy as np

from om_flexarm.model.spatial import arm as sa
from om_flexarm.model.spatial import sections as ss
from om_flexarm.model.spatial.dynamics import SpatialDynamics, axis_rotation


def test_tilted_axis_rigid_torque():
    L, rho = 0.8, 2700.0
    s = ss.CircularTube(0.05).section()
    Jc = np.array([[2e-3, 1e-4, -2e-4], [1e-4, 3e-3, 5e-4], [-2e-4, 5e-4, 1e-3]])
    c = np.array([0.03, -0.02, 0.05])
    mt = 1.5
    u = np.array([0.3, 0.4, 1.0]) / np.linalg.norm([0.3, 0.4, 1.0])
    base = axis_rotation(np.array([1.0, -1.0, 0.5]) / 1.5, 0.4)
    g = np.array([0.0, 0.0, -9.81])
    link = sa.Link(L, (ss.CircularTube(0.05),) * 3, 70e9, 26e9, rho, sa.TipBody(mt, Jc, c), 2, 2, 1, 1)
    dyn = SpatialDynamics(sa.Arm((link,), (sa.Joint(u),), base_rotation=base, gravity_m_s2=g))
    mu = rho * s.area_m2
    # about the axis (link frame = joint frame rotated about u, so u has the same components in it)
    beam = mu * L**3 / 3 * (1 - u[0] ** 2)               # int |u x (x e_x)|^2 dm
    tip = mt * np.sum(np.cross(u, L * np.array([1, 0, 0]) + c) ** 2) + u @ Jc @ u
    Iu = beam + u[0] ** 2 * rho * s.polar_moment_m4 * L + tip
    for theta, thd, thdd in ((0.3, 2.0, 5.0), (-1.2, -3.0, 0.7), (2.5, 0.0, -4.0)):
        R = base @ axis_rotation(u, theta)                # link axes -> global
        first = mu * L**2 / 2 * np.array([1.0, 0, 0]) + mt * (L * np.array([1.0, 0, 0]) + c)
        grav = (base @ u) @ np.cross(R @ first, g)
        want = Iu * thdd - grav
        got = dyn.rigid_torques(np.array([theta]), np.array([thd]), np.array([thdd]))[0]
        assert abs(got - want) <= 1e-12 * (abs(Iu * thdd) + abs(grav)), (got, want)
