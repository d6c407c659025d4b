"""Energy: a torque-free 3-D motion under gravity conserves kinetic + elastic + gravitational energy.

Every mode family, joint axes that are not parallel, a joint offset with a fixed rotation, a tilted base,
tip bodies with full inertia tensors and offsets: a missing or inconsistent velocity-product term in any
of them breaks the balance (independent number: the energy at t = 0)."""
import numpy as np

from om_flexarm.model.spatial import arm as sa
from om_flexarm.model.spatial import sections as ss
from om_flexarm.model.spatial.dynamics import SpatialDynamics, axis_rotation
from om_flexarm.model.spatial.simulate import JointFunctions, SimulationOptions, simulate


def _unit(v):
    return np.asarray(v, float) / np.linalg.norm(v)


def test_torque_free_motion_with_gravity_conserves_energy():
    E, G = 1.0e9, 0.4e9
    tip1 = sa.TipBody(0.4, np.diag([1e-3, 2e-3, 1.5e-3]), [0.01, -0.02, 0.015])
    tip2 = sa.TipBody(0.3, [[2e-3, 1e-4, 0.0], [1e-4, 1e-3, 2e-4], [0.0, 2e-4, 1.5e-3]], [0.02, 0.01, -0.01])
    l1 = sa.Link(0.5, (ss.CircularTube(0.03),) * 2, E, G, 2700.0, tip1, 1, 1, 1, 1)
    l2 = sa.Link(0.4, (ss.RectangularTube(0.02, 0.03, 0.002),) * 2, E, G, 2700.0, tip2, 1, 1, 1, 1)
    joints = (sa.Joint([0, 0, 1]), sa.Joint(_unit([0, 1, 0.3]), [0.01, 0.0, 0.02],
                                               axis_rotation(_unit([1, 1, 0]), 0.3)))
    arm = sa.Arm((l1, l2), joints, base_rotation=axis_rotation(_unit([0.2, 0.5, 1.0]), 0.7),
                 gravity_m_s2=[0.0, 0.0, -9.81])
    dyn = SpatialDynamics(arm)
    nr, nm = dyn.n_links, dyn.n_modes
    rng = np.random.default_rng(3)
    th0, thd0 = np.array([0.3, 0.8]), np.array([3.0, -4.0])
    q0, qd0 = 2e-3 * rng.normal(size=nm), 0.1 * rng.normal(size=nm)
    start = JointFunctions(lambda t: th0, lambda t: thd0, lambda t: 0 * th0, 0.1)   # initial pose and rates
    opts = SimulationOptions(n_time_points=11, driving="torque", integrator="DOP853", rtol=1e-11, atol=1e-13)
    r = simulate(dyn, start, opts, torques=lambda t: np.zeros(nr), initial_eta=q0, initial_eta_dot=qd0)
    energy = np.array([dyn.energy(r.theta_rad[i], r.eta[i], r.theta_dot_rad_s[i], r.eta_dot[i])
                       for i in range(len(r.t_s))])
    kinetic0 = 0.5 * np.r_[thd0, qd0] @ dyn.mass_and_forces(th0, q0, thd0, qd0)[0] @ np.r_[thd0, qd0]
    assert kinetic0 > 0.5 and np.ptp(r.theta_rad, axis=0).min() > 0.2      # a large 3-D motion
    assert np.max(np.abs(r.eta[:, :nm])) > 1e-3                              # and a large elastic one
    # relative to the total energy (1.5e-11 achieved) and, independent of the potential's zero, to the
    # initial kinetic energy (3e-10 achieved)
    assert np.max(np.abs(energy - energy[0])) / abs(energy[0]) < 1e-6
    assert np.max(np.abs(energy - energy[0])) / kinetic0 < 1e-6
