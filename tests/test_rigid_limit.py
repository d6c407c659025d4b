"""Rigid limit: the flexible model against the closed-form inverse dynamics of a rigid two-link arm.

Closed form (independent of the code): link k is a chain of uniform tube segments (mass m_i = rho A_i l_i
with A = pi/4 (D^2 - (0.8 D)^2)) plus a tip point mass; about its joint it has mass m_k, first moment s_k
and second moment I_k.  With c2 = cos theta2, h = L1 s2 sin theta2,

    M11 = I1 + I2 + m2 L1^2 + 2 L1 s2 c2,   M12 = I2 + L1 s2 c2,   M22 = I2,
    tau1 = M11 th1'' + M12 th2'' - h (2 th1' th2' + th2'^2) + G1,   tau2 = M12 th1'' + M22 th2'' + h th1'^2 + G2,

with the gravity terms G1 = (s1 + m2 L1)(gx sin phi1 - gy cos phi1) + s2 (gx sin phi12 - gy cos phi12),
G2 = s2 (gx sin phi12 - gy cos phi12).

1. The rigid torques the torque-driven simulation applies (public ``simulate``) equal the closed form.
2. With E multiplied by 1e6 the flexible model's deviation goes to zero (1e-6 of the nominal one) and the
   joint torques of the prescribed motion equal the closed form to 1e-6 relative.  The stiffened system is
   integrated with Radau (an exact-linearisation Jacobian by forward differences) after adding
   stiffness-proportional damping that critically damps the lowest mode: the modes are then overdamped,
   which lets an implicit integrator step over them, and the quasi-static deflection it changes by a
   relative O(beta / T) ~ 1e-4 is itself 1e-6 of the nominal one.  (Undamped, the 160 kHz oscillations
   that the motion's initial jerk excites force step sizes of 1e-6 s on every integrator.)
"""
import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import om_flexarm as fa
from om_flexarm.model.dynamics import ArmDynamics
from om_flexarm.model.trajectory import forward_kinematics

L1 = L2 = 0.6
RHO = 2700.0
TIP = (2.0, 1.0)


def link_moments(diameters, length, tip_mass):
    """Mass, first and second moment about the joint of a link of equal tube segments plus a tip mass."""
    d = np.asarray(diameters, dtype=float)
    area = np.pi / 4 * (d**2 - (0.8 * d) ** 2)
    edges = np.linspace(0.0, length, len(d) + 1)
    a, b = edges[:-1], edges[1:]
    m = RHO * area * (b - a)
    mass = m.sum() + tip_mass
    first = np.sum(m * (a + b) / 2) + tip_mass * length
    second = np.sum(m * (b**3 - a**3) / (3 * (b - a))) + tip_mass * length**2
    return mass, first, second


def rigid_inverse_dynamics(theta, thd, thdd, diameters, gravity=(0.0, 0.0)):
    d = np.asarray(diameters)
    _, s1, I1 = link_moments(d[:2], L1, TIP[0])
    m2, s2, I2 = link_moments(d[2:], L2, TIP[1])
    th1, th2 = theta[..., 0], theta[..., 1]
    c2, sn2 = np.cos(th2), np.sin(th2)
    M11 = I1 + I2 + m2 * L1**2 + 2 * L1 * s2 * c2
    M12 = I2 + L1 * s2 * c2
    h = L1 * s2 * sn2
    gx, gy = gravity
    p1, p12 = th1, th1 + th2
    G2 = s2 * (gx * np.sin(p12) - gy * np.cos(p12))
    G1 = (s1 + m2 * L1) * (gx * np.sin(p1) - gy * np.cos(p1)) + G2
    t1 = M11 * thdd[..., 0] + M12 * thdd[..., 1] - h * (2 * thd[..., 0] * thd[..., 1] + thd[..., 1] ** 2) + G1
    t2 = M12 * thdd[..., 0] + I2 * thdd[..., 1] + h * thd[..., 0] ** 2 + G2
    return np.stack([t1, t2], axis=-1)


@pytest.mark.parametrize("design", ["initial", "MCC"])
@pytest.mark.parametrize("gravity", [(0.0, 0.0), (0.0, -9.81), (-6.0, 7.0)])
def test_applied_rigid_torques_equal_closed_form(design, gravity, case_with, paper_designs):
    diameters = paper_designs[design].diameters_m
    case = case_with('simulation.driving="torque"', f"model.gravity_m_s2=[{gravity[0]},{gravity[1]}]",
                     "simulation.n_time_points=26", reading="horizontal")
    r = fa.simulate(case, diameters)
    th, thd, thdd = case.make_trajectory().joint_motion(r.t_s)
    ref = rigid_inverse_dynamics(th, thd, thdd, diameters, gravity)
    assert np.abs(ref).max() > 10.0
    assert np.abs(r.torques_Nm - ref).max() <= 1e-9 * np.abs(ref).max()


def stiff_prescribed_run(case, diameters, factor, n_out=21):
    """Prescribed motion of the case's arm with E * factor (see the module docstring for the damping)."""
    arm = case.arm(diameters)
    links = tuple(dataclasses.replace(link, youngs_modulus_Pa=link.youngs_modulus_Pa * factor) for link in arm.links)
    omega_min = min(ArmDynamics(dataclasses.replace(arm, links=links)).links[k].modes.omega_rad_s.min()
                    for k in range(2))
    arm = dataclasses.replace(arm, links=links, rayleigh_beta_s=2.0 / omega_min)
    dyn = ArmDynamics(arm)
    tr = case.make_trajectory()
    nm = dyn.n_modes

    def rhs(t, x):
        th, thd, thdd = tr.joint_motion(t)
        acc, _ = dyn.accelerations_prescribed(th, thd, thdd, x[:nm], x[nm:])
        return np.concatenate([x[nm:], acc])

    def jac(t, x):
        f0, step = rhs(t, x), 1e-7
        J = np.empty((x.size, x.size))
        for i in range(x.size):
            xp = x.copy()
            xp[i] += step
            J[:, i] = (rhs(t, xp) - f0) / step
        return J

    t = np.linspace(0.0, tr.duration_s, n_out)
    sol = solve_ivp(rhs, (0.0, tr.duration_s), np.zeros(2 * nm), method="Radau", t_eval=t, rtol=1e-6,
                    atol=1e-20, jac=jac)
    assert sol.success, sol.message
    eta, eta_dot = sol.y[:nm].T, sol.y[nm:].T
    th, thd, thdd = tr.joint_motion(t)
    tau = np.array([dyn.accelerations_prescribed(th[i], thd[i], thdd[i], eta[i], eta_dot[i])[1]
                    for i in range(n_out)])
    deviation = np.linalg.norm(dyn.end_effector(th, eta) - forward_kinematics([L1, L2], th)[:, -1], axis=-1)
    return t, th, thd, thdd, tau, deviation


def test_rigid_limit_E_times_1e6(horizontal_case, initial_design):
    initial = initial_design.diameters_m
    nominal = fa.simulate(horizontal_case, initial).max_deviation_m
    t, th, thd, thdd, tau, deviation = stiff_prescribed_run(horizontal_case, initial, 1e6)
    assert nominal > 1e-4
    assert deviation.max() <= 1e-5 * nominal          # deviation ~ 1 / E: about 1e-6 of nominal
    ref = rigid_inverse_dynamics(th, thd, thdd, initial)
    assert np.abs(tau - ref).max() <= 1e-6 * np.abs(ref).max()
