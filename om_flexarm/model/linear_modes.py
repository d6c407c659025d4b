"""The arm's coupled modes linearised at rest in one pose: links, joint springs and the joint controller together.

At rest in the pose ``theta`` (every rate zero) the equations of motion of :mod:`om_flexarm.model.dynamics` (or of
the spatial core, :class:`~om_flexarm.model.spatial.dynamics.SpatialDynamics`: the same interface) and
:mod:`om_flexarm.model.joints`, linearised in the coordinates ``x`` the driving leaves free, read

    M x'' + D x' + S x = 0

with ``M`` the mass matrix at the pose (the arm's, plus the rotors' ``B = N^2 J_rotor``), and ``S``, ``D`` the
modal stiffness and Rayleigh damping of the links, the joint springs ``k``, ``c`` and the controller's gains:

* ``prescribed`` joints, rigid: ``x = eta`` (the joints held), ``S = K``, ``D = D_modal``;
* ``prescribed``, flexible: ``x = [theta, eta]`` (the motor side held), the springs to ground;
* ``torque`` or ``closed-loop``: the joints free, ``x = [theta, eta]`` and, with flexible joints, the motor sides
  ``theta_m`` (spring and damper between them); closed loop: ``u = -kp y - kd theta_m' + ki z`` (the reference
  held; ``y`` the fed-back angle, ``theta_m = theta`` on rigid joints) and, with integral action, one coordinate
  ``p`` per joint whose rate is the integral ``z`` (``p'' = -y``), as the integration has it.

Coriolis and centrifugal terms vanish at rest; the gravity's stiffness (its torque's derivative in the pose) is
left out (for the paper's arm it is below 1e-3 of the drives' stiffness), as are the clip and the anti-windup.
The modes are the eigenvalues ``lambda`` of ``[[0, I], [-M^-1 S, -M^-1 D]]`` with a positive imaginary part:
natural frequency ``|lambda|`` and damping ratio ``-Re(lambda) / |lambda|``, lowest first.  A rigid-body motion
(free joints without a restoring torque) and overdamped poles are not modes here.
"""
from __future__ import annotations

import numpy as np

from . import joints


def linear_matrices(dyn, options, theta):
    """(M, D, S) of the linearised model at rest in the pose ``theta`` (rad), in the coordinates the driving leaves
    free (see the module docstring)."""
    nr, nm = dyn.n_links, dyn.n_modes
    n = nr + nm
    theta = np.asarray(theta, dtype=float)
    Ma, _ = dyn.mass_and_forces(theta, np.zeros(nm), np.zeros(nr), np.zeros(nm))
    k, c, B = joints.joint_arrays(dyn.arm, nr)
    flexible = bool(np.any(k > 0))
    prescribed = options.driving == "prescribed"
    if prescribed and not flexible:
        return Ma[nr:, nr:], np.array(dyn.D, dtype=float), np.array(dyn.K, dtype=float)
    ctrl = joints.controller_of(options, nr)
    kp, kd = joints.gains(ctrl, nr)
    ki = joints.integral_gains(ctrl, nr)
    motor = flexible and not prescribed
    integral = options.driving == "closed-loop" and ctrl.integral
    m = n + (nr if motor else 0) + (nr if integral else 0)
    M, D, S = np.zeros((m, m)), np.zeros((m, m)), np.zeros((m, m))
    M[:n, :n] = Ma
    S[nr:n, nr:n], D[nr:n, nr:n] = dyn.K, dyn.D
    j = np.arange(nr)
    im = n + j                                      # the motor sides (flexible joints, free)
    iz = n + (nr if motor else 0) + j               # the integral coordinates
    if flexible:
        S[j, j] += k
        D[j, j] += c
    if motor:
        M[im, im] = B
        for mat, v in ((S, k), (D, c)):
            mat[im, im] += v
            mat[j, im] -= v
            mat[im, j] -= v
    elif not flexible:
        M[j, j] += B                                # rigid joints: the rotors on the joints' diagonal
    if options.driving == "closed-loop":
        drive = im if motor else j                   # where u acts
        y = j if (ctrl.feedback == "link" or not flexible) else im
        S[drive, y] += kp
        D[drive, drive] += kd
        if integral:
            M[iz, iz] = 1.0
            D[drive, iz] -= ki
            S[iz, y] += 1.0
    return M, D, S


def linear_modes(dyn, options, theta):
    """The oscillatory modes of the linearised model at the pose ``theta``: (natural circular frequencies in rad/s,
    damping ratios), lowest frequency first."""
    M, D, S = linear_matrices(dyn, options, theta)
    m = M.shape[0]
    A = np.zeros((2 * m, 2 * m))
    A[:m, m:] = np.eye(m)
    A[m:, :m] = -np.linalg.solve(M, S)
    A[m:, m:] = -np.linalg.solve(M, D)
    lam = np.linalg.eigvals(A)
    size = np.abs(lam)
    oscillatory = lam.imag > 1e-9 * np.maximum(size, 1e-300)
    lam, size = lam[oscillatory], size[oscillatory]
    order = np.argsort(size)
    return size[order], -lam.real[order] / size[order]


def first_mode(dyn, options, theta) -> tuple[float, float]:
    """(natural circular frequency in rad/s, damping ratio) of the lowest oscillatory mode at the pose ``theta``;
    a ValueError in one line when there is none."""
    omega, zeta = linear_modes(dyn, options, theta)
    if omega.size == 0:
        raise ValueError("trajectory.shaping: the linearised arm has no oscillatory mode at the final pose")
    if zeta[0] < -1e-9:
        raise ValueError(f"trajectory.shaping: the linearised arm is unstable at the final pose (its first mode's "
                         f"damping ratio is {zeta[0]:.3g})")
    return float(omega[0]), max(float(zeta[0]), 0.0)      # undamped: round-off of either sign
