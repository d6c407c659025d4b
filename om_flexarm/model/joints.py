"""Flexible joints (Spong's model) and the joint controller, in SI units: the drive between the reference motion
and the arm.

A joint of stiffness ``k`` (N m/rad) and damping ``c`` (N m s/rad) joins two coordinates: the link side
``theta`` (the arm's joint angle of :mod:`om_flexarm.model.dynamics`) and the motor side ``theta_m`` (the rotor
angle divided by the gear ratio ``N``, i.e. measured at the gear's output).  Spong's simplified model
(M. W. Spong, "Modeling and control of elastic joint robots", J. Dyn. Sys. Meas. Control 109, 1987) keeps the
rotor's kinetic energy to its own spin, ``1/2 B theta_m_dot^2`` with the reflected inertia ``B = N^2 J_rotor``,
and drops the gyroscopic coupling between the rotor and the links: the rotor stays out of the arm's mass
matrix, and the equations are

    M(q) q_ddot = f(q, q_dot) + [tau_s, 0],        tau_s = k (theta_m - theta) + c (theta_m_dot - theta_dot),
    B theta_m_ddot = u - tau_s,

``q = [theta, eta]`` the arm's coordinates, ``u`` the drive torque at the gear's output (N m).  The rotor's and
the gear's mass is the tip mass of the link that carries them (``[[links]] tip_mass_kg``), as before.

Driving modes (``SimulationOptions.driving``):

* ``prescribed``: the motor side follows the reference exactly (an ideal servo behind the compliant gear);
  the link side is free on the spring; ``u = B theta_ref_ddot + tau_s`` is the torque that takes.
* ``torque``: ``u`` is the open-loop feedforward (below), both sides free.
* ``closed-loop``: ``u = sat(u_ff + kp e + ki z + kd (theta_ref_dot - theta_m_dot))``, ``e = theta_ref - y``,
  ``y`` the motor angle (``feedback = "motor"``, the encoder on the motor) or the link angle (``"link"``, a
  sensor after the gear; the rate stays the motor's: PD on the link side alone is unstable on a lightly damped
  joint, as the roots of its characteristic polynomial show, and the motor's rate is collocated damping),
  ``z`` the integral of ``e``
  (PID; it stops integrating while the clip holds and ``e`` would wind it further: conditional-integration
  anti-windup), ``sat`` the clip at the drive's peak torque.  ``z`` is integrated as the rate of one more
  coordinate per joint (its ``acceleration`` is ``e``, unit mass), so that the state keeps the integrators'
  ``[positions, rates]`` layout.

``u_ff`` is the rigid model's inverse dynamics along the reference (the arm rigid, every modal coordinate
held at zero, joints rigid) plus the rotor's own ``B theta_ref_ddot``.  With rigid joints (no stiffness)
there is no motor coordinate: ``u`` acts on the joint directly and ``B`` adds to the joint's diagonal of the
mass matrix (closed-loop), or ``B theta_ref_ddot`` to the prescribed motion's joint torque.

The compiled equations are in :mod:`om_flexarm.model.kernel_joints`; their integration in
:func:`om_flexarm.model.integration.simulate_arm`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Joint:
    """The drive train of one joint.  ``stiffness_Nm_rad = 0``: a rigid joint."""

    stiffness_Nm_rad: float = 0.0
    damping_Nms_rad: float = 0.0
    rotor_inertia_kg_m2: float = 0.0
    gear_ratio: float = 1.0

    @property
    def flexible(self) -> bool:
        return self.stiffness_Nm_rad > 0.0

    @property
    def reflected_inertia_kg_m2(self) -> float:
        """``B = N^2 J_rotor``, the rotor's inertia seen at the gear's output."""
        return self.gear_ratio ** 2 * self.rotor_inertia_kg_m2


@dataclass(frozen=True)
class Controller:
    """The joint controller of ``driving = "closed-loop"``: PD on the motor (or link) angle, feedforward, clip.

    Gains per joint from the base, at the gear's output (N m/rad, N m s/rad); ``peak_torque_Nm`` per joint
    (0 or empty: no saturation)."""

    kp_Nm_rad: tuple[float, ...]
    kd_Nms_rad: tuple[float, ...]
    feedback: str = "motor"                    # "motor" | "link"
    feedforward: str = "inverse-dynamics"      # "inverse-dynamics" | "none"
    peak_torque_Nm: tuple[float, ...] = ()
    ki_Nm_rad_s: tuple[float, ...] = ()        # integral gains (empty or zeros: PD)

    @property
    def integral(self) -> bool:
        return any(v > 0 for v in self.ki_Nm_rad_s)

    def peaks(self, n: int) -> np.ndarray:
        """The clip of every joint (inf where none)."""
        peak = np.full(n, np.inf)
        for j, v in enumerate(self.peak_torque_Nm):
            if v > 0:
                peak[j] = v
        return peak


FREE = Controller((), ())     # no feedback: the torque-driven drive (open loop)


def drive_trains(arm) -> tuple:
    """The joints' drive trains (:class:`Joint`, from the base) of an arm of either kind: the planar
    ``Arm.joints``, the spatial ``Arm.joint_drives`` (its ``joints`` are the joints' geometry); () for rigid
    joints without rotors."""
    if hasattr(arm, "joint_drives"):
        return tuple(arm.joint_drives)
    return tuple(getattr(arm, "joints", ()))


def uses_joint_model(arm, options) -> bool:
    """Whether ``arm`` under ``options`` needs the joint-drive integration (flexible joints, closed-loop control,
    or torque driving with a rotor inertia); otherwise today's prescribed and torque paths run unchanged."""
    if options.driving == "closed-loop":
        return True
    joints = drive_trains(arm)
    if any(j.flexible for j in joints):
        return True
    return options.driving == "torque" and any(j.reflected_inertia_kg_m2 > 0 for j in joints)


def joint_arrays(arm, n_links: int):
    """(stiffness, damping, reflected inertia) per joint; zeros for an arm without joint data."""
    joints = drive_trains(arm) or (Joint(),) * n_links
    return (np.array([j.stiffness_Nm_rad for j in joints], dtype=float),
            np.array([j.damping_Nms_rad for j in joints], dtype=float),
            np.array([j.reflected_inertia_kg_m2 for j in joints], dtype=float))


def controller_of(options, n_links: int) -> Controller:
    """The controller in force: the options' (closed-loop), none for prescribed and torque driving."""
    if options.driving == "closed-loop":
        if options.control is None:
            raise ValueError("simulation.driving: 'closed-loop' needs a controller (SimulationOptions.control)")
        return options.control
    return FREE


def gains(controller: Controller, n: int):
    """(kp, kd) per joint."""
    kp = np.zeros(n)
    kd = np.zeros(n)
    kp[:len(controller.kp_Nm_rad)] = controller.kp_Nm_rad
    kd[:len(controller.kd_Nms_rad)] = controller.kd_Nms_rad
    return kp, kd


def integral_gains(controller: Controller, n: int):
    ki = np.zeros(n)
    ki[:len(controller.ki_Nm_rad_s)] = controller.ki_Nm_rad_s
    return ki


def linear_stiffness(dyn, options):
    """Stiffness and damping (m, m) of the integrated coordinates of the joint-drive model, for the implicit
    integrators' Newton matrix: the modal K, D of the links, the joint springs (between link and motor, or to the
    prescribed motor) and the controller's gains where they are symmetric (motor feedback, or rigid joints)."""
    nr, nm = dyn.n_links, dyn.n_modes
    n = nr + nm
    k, c, B = joint_arrays(dyn.arm, nr)
    flexible = bool(np.any(k > 0))
    ctrl = controller_of(options, nr)
    kp, kd = gains(ctrl, nr)
    closed = options.driving != "prescribed"
    m = n + (nr if flexible and closed else 0) + (nr if ctrl.integral else 0)
    S = np.zeros((m, m))
    D = np.zeros((m, m))
    S[nr:n, nr:n] = dyn.K
    D[nr:n, nr:n] = dyn.D
    j = np.arange(nr)
    if flexible and closed:
        for mat, v in ((S, k), (D, c)):
            mat[j, j] += v
            mat[n + j, n + j] += v
            mat[j, n + j] -= v
            mat[n + j, j] -= v
        D[n + j, n + j] += kd             # the rate is the motor's, with either feedback
        if ctrl.feedback == "motor":
            S[n + j, n + j] += kp
    elif flexible:
        S[j, j] += k
        D[j, j] += c
    else:
        S[j, j] += kp
        D[j, j] += kd
    return S, D


def highest_joint_frequency(dyn, trajectory, options) -> float:
    """Largest |eigenvalue| (1/s) of the linearised joint-drive model (links, joint springs, controller gains
    and damping) at the start, middle and end poses: what rk4's stable step needs.  The first-order system
    ``[q, v]' = [[0, I], [-M^-1 S, -M^-1 D]] [q, v]``, so that a stiff damping (the controller's kd on a light
    joint, whose inertia with free modes is the mass matrix's Schur complement) counts as well as a spring."""
    nr, nm = dyn.n_links, dyn.n_modes
    n = nr + nm
    S, D = linear_stiffness(dyn, options)
    k, _, B = joint_arrays(dyn.arm, nr)
    m = S.shape[0]
    zero = np.zeros(nm)
    highest = 0.0
    for t in (0.0, 0.5 * trajectory.duration_s, trajectory.duration_s):
        theta, _, _ = trajectory.joint_motion(t)
        Ma, _ = dyn.mass_and_forces(np.asarray(theta, dtype=float), zero, np.zeros(nr), zero)
        M = np.eye(m)            # unit mass on the integral coordinates
        M[:n, :n] = Ma
        if np.any(k > 0) and options.driving != "prescribed":
            M[n:n + nr, n:n + nr] = np.diag(B)
        elif not np.any(k > 0):     # rigid joints: the rotors on the joints' diagonal
            M[np.arange(nr), np.arange(nr)] += B
        A = np.zeros((2 * m, 2 * m))
        A[:m, m:] = np.eye(m)
        A[m:, :m] = -np.linalg.solve(M, S)
        A[m:, m:] = -np.linalg.solve(M, D)
        highest = max(highest, float(np.max(np.abs(np.linalg.eigvals(A)))))
    return highest


@dataclass
class JointHistories:
    """The drive's histories on the output grid (n_t, N), SI units: beside the arm's ``Response``."""

    motor_theta_rad: np.ndarray          # motor side at the gear's output (rigid joints: the joint angle)
    motor_theta_dot_rad_s: np.ndarray
    spring_torque_Nm: np.ndarray         # k (theta_m - theta) + c (theta_m_dot - theta_dot); rigid: the drive torque
    drive_torque_Nm: np.ndarray          # u, the drive's torque at the gear's output (after the clip)
    tracking_error_rad: np.ndarray       # theta_ref - theta (link side)
    motor_tracking_error_rad: np.ndarray  # theta_ref - theta_m
    saturated: np.ndarray                # (n_t, N) bool: the drive at its peak torque

    def summary(self) -> dict:
        return {"max_abs_tracking_error_rad": [float(v) for v in np.max(np.abs(self.tracking_error_rad), axis=0)],
                "max_abs_spring_torque_Nm": [float(v) for v in np.max(np.abs(self.spring_torque_Nm), axis=0)],
                "saturated_fraction": [float(v) for v in np.mean(self.saturated, axis=0)]}


def drive_histories(dyn, options, theta, theta_dot, motor, motor_dot, ref, ref_dot, ref_ddot, feedforward,
                    integral=0.0):
    """:class:`JointHistories` from the integrated link and motor sides and the reference (vectorised in time).
    ``motor``: the motor side (prescribed: the reference; rigid joints: the joint angle); ``integral``: the
    controller's integral of the error (PID)."""
    nr = dyn.n_links
    k, c, B = joint_arrays(dyn.arm, nr)
    ctrl = controller_of(options, nr)
    kp, kd = gains(ctrl, nr)
    peak = ctrl.peaks(nr)
    flexible = bool(np.any(k > 0))
    spring = k * (motor - theta) + c * (motor_dot - theta_dot)
    if flexible and options.driving == "prescribed":
        u = B * ref_ddot + spring
        saturated = np.zeros(u.shape, dtype=bool)
    else:
        y = theta if ctrl.feedback == "link" or not flexible else motor
        raw = feedforward + kp * (ref - y) + kd * (ref_dot - motor_dot) + integral_gains(ctrl, nr) * integral
        u = np.clip(raw, -peak, peak)
        saturated = np.abs(raw) >= peak
        if not flexible:
            spring = u
    return JointHistories(motor, motor_dot, spring, u, ref - theta, ref - motor, saturated)
