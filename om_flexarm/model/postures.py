"""The conventional design basis the paper argues against: the arm at a few static postures.

The paper's introduction: "the conventional approach is to consider multiple static postures rather than
considering the time-dependency of the constraints.  This approach is not appropriate for high-speed
systems, since a few postures cannot represent the overall system motion, and furthermore the
displacements and stresses computed are inaccurate due to omitting the coupling between rigid and
elastic motions."  To measure that claim, :func:`posture_response` gives the elastic state of the arm at
``N`` postures along the task, in two variants:

* ``'static-postures'``: gravity (payload included) only, the arm at rest in each posture:
  ``K eta = f_g(theta, eta)``;
* ``'quasi-static-postures'``: in addition, the inertial (d'Alembert) loads of the rigid motion at that
  instant, the elastic rates and accelerations neglected: ``K eta = f(theta, theta_dot, eta, 0) -
  M_fr(theta, eta) theta_ddot``.

Each is solved by the fixed-point iteration of :meth:`ArmDynamics.static_deflection` (the coupling of eta
into the loads is weak); the result is a :class:`~om_flexarm.model.recovery.Response` whose "time" axis is
the postures' instants, recovered exactly like a simulation's, so the same constraints apply to it.
"""
from __future__ import annotations

import time

import numpy as np

from .arm import Arm
from .dynamics import ArmDynamics
from .recovery import Response, recover

POSTURE_METHODS = ("static-postures", "quasi-static-postures")


def posture_eta(dyn: ArmDynamics, theta, theta_dot, theta_ddot, iterations: int = 12):
    """Modal coordinates of the (quasi-)static equilibrium at one posture; zero rates give gravity only."""
    nr = dyn.n_links
    eta = np.zeros(dyn.n_modes)
    zero = np.zeros(dyn.n_modes)
    for _ in range(iterations):
        M, f = dyn.mass_and_forces(theta, eta, theta_dot, zero)
        load = f[nr:] + dyn.K @ eta - M[nr:, :nr] @ theta_ddot
        eta = np.linalg.solve(dyn.K, load)
    M, f = dyn.mass_and_forces(theta, eta, theta_dot, zero)
    tau = M[:nr, :nr] @ theta_ddot - f[:nr]
    return eta, tau


def posture_response(arm: Arm, trajectory, n_postures: int, method: str = "static-postures",
                     deviation_mode: str = "position") -> Response:
    """The arm's (quasi-)static response at ``n_postures`` instants spread uniformly over the task."""
    if method not in POSTURE_METHODS:
        raise ValueError(f"method: expected one of {', '.join(POSTURE_METHODS)}, got {method!r}")
    start = time.perf_counter()
    dyn = ArmDynamics(arm)
    t = np.linspace(0.0, trajectory.duration_s, n_postures)
    theta, theta_dot, theta_ddot = trajectory.joint_motion(t)
    if method == "static-postures":
        theta_dot, theta_ddot = np.zeros_like(theta_dot), np.zeros_like(theta_ddot)
    states = [posture_eta(dyn, theta[i], theta_dot[i], theta_ddot[i]) for i in range(n_postures)]
    eta = np.array([s[0] for s in states]).reshape(n_postures, dyn.n_modes)
    torques = np.array([s[1] for s in states])
    return recover(dyn, t, theta, eta, theta_dot, np.zeros_like(eta), torques, theta, deviation_mode,
                   wall_s=time.perf_counter() - start)
