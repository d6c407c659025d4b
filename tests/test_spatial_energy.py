"""Energy: a torque-free 3-D motion under gravity conserves kinetic + elastic + gravitational energy.

Every mode family, joint axes that are not parallel, a joint offset with a fixed rotation, a tilted base,
tip bodies with full inertia tensors and offsets: a missing or inconsistent velocity-product term in any
of them breaks the balance (independent number: the energy at t = 0)."""
import numpy as np
from scipy.integrate import solve_ivp

from om_flexarm.spatial import arm as sa
from om_flexarm.spatial import sections as ss
from om_flexarm.spatial.dynamics import SpatialDynamics, axis_rotation


def _unit(v):
    return np.asarray(v, float) / np.linalg.norm(v)


def test_torque_free_motion_with_gravity_conserves_energy():
    E, G = 1.0e9, 0.4e9
    tip1 = sa.TipBody(0.4, np.diag([1e-3, 2e-3, 1.5e-3]), [0.01, -0.02, 0.015])
    tip2 = sa.TipBody(0.3, [[2e-3, 1e-4, 0.0], [1e-4, 1e-3, 2e-4], [0.0, 2e-4, 1.5e-3]], [0.02, 0.01, -0.01])
    l1 = sa.Link(0.5, (ss.CircularTube(0.03),) * 2, E, G, 2700.0, tip1, 1, 1, 1, 1)
    l2 = sa.Link(0.4, (ss.RectangularTube(0.02, 0.03, 0.002),) * 2, E, G, 2700.0, tip2, 1, 1, 1, 1)
    joints = (sa.Joint([0, 0, 1]), sa.Joint(_unit([0, 1, 0.3]), [0.01, 0.0, 0.02], axis_rotation(_unit([1, 1, 0]), 0.3)))
    arm = sa.Arm((l1, l2), joints, base_rotation=axis_rotation(_unit([0.2, 0.5, 1.0]), 0.7),
                 gravity_m_s2=[0.0, 0.0, -9.81])
    dyn = SpatialDynamics(arm)
    nr, nm = dyn.n_links, dyn.n_modes

    def split(x):
        return x[:nr], x[nr:nr + nm], x[nr + nm:2 * nr + nm], x[2 * nr + nm:]

    def rhs(t, x):
        th, q, thd, qd = split(x)
        thdd, qdd = dyn.accelerations_torque(th, thd, q, qd, np.zeros(nr))
        return np.concatenate([thd, qd, thdd, qdd])

    rng = np.random.default_rng(3)
    x0 = np.concatenate([[0.3, 0.8], 2e-3 * rng.normal(size=nm), [3.0, -4.0], 0.1 * rng.normal(size=nm)])
    sol = solve_ivp(rhs, (0.0, 0.1), x0, method="DOP853", rtol=1e-11, atol=1e-13, t_eval=np.linspace(0, 0.1, 11))
    assert sol.success
    energy = np.array([dyn.energy(*split(x)) for x in sol.y.T])
    kinetic0 = 0.5 * x0[nr + nm:] @ dyn.mass_and_forces(*split(x0))[0] @ x0[nr + nm:]
    assert kinetic0 > 0.5 and np.ptp(sol.y[:nr], axis=1).min() > 0.2      # a large 3-D motion
    assert np.max(np.abs(energy - energy[0])) / abs(energy[0]) < 1e-6
