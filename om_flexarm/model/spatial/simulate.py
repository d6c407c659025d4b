"""Time integration of the spatial equations of motion (eq. 3) and the recovered response.

Driving, as the planar model:

* ``prescribed`` (default): the joints follow ``motion`` exactly; the state is ``[eta, eta_dot]`` with
  ``M_ff eta_ddot = f_f - M_fr theta_ddot`` and the joint torques ``tau = M_rr theta_ddot + M_rf eta_ddot
  - f_r`` are recovered;
* ``torque``: given joint torques (by default the rigid arm's inverse-dynamics torques along ``motion``,
  open loop); the state is ``[theta, eta, theta_dot, eta_dot]``;
* ``closed-loop``, and flexible joints with any driving (``Arm.joint_drives``): the joint drives of
  :mod:`om_flexarm.model.joints` (Spong's flexible joints, the rotors, the controller), the planar model's
  equations on the spatial ones (:mod:`om_flexarm.model.spatial.kernel_joints`), by the compiled fixed-step
  integrators only (:func:`_simulate_joints`); the response's ``joints`` holds the drives' histories.

Integrators: the fixed-step ones of the planar model, compiled once for both kinds
(:mod:`om_flexarm.model.integrators`), with a fixed number of equal steps per output interval, the fewest with
step <= ``max_step_s``, so that responses are smooth in the design: ``rk4``, classical Runge-Kutta (its step
raised for a design only if its highest coupled frequency would make it unstable, omega h > 2.5);
``esdirk4``, the 4th-order L-stable ESDIRK with a fixed number of simplified Newton iterations per stage;
``trapezoidal``, the implicit trapezoidal rule; or any :func:`scipy.integrate.solve_ivp` method.

``motion`` is any object with ``duration_s`` and ``joint_motion(t) -> (theta, theta_dot, theta_ddot)``
(arrays (n_joints,) for a scalar t, (len(t), n_joints) for an array); after ``duration_s`` the joints hold their final pose.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.linalg import eigh

from .. import compiling, integrators, joints
from ..budget import checked_spatial_dynamics
# one SimulationOptions, one SimulationError and one step-by-step integrate for both kinds (the planar module's)
from ..integration import (DIRK_METHODS, drive_stride, drive_times, driven_calls, driven_histories, driven_states, FIXED_STEP,
                           SCIPY_METHODS, TRAPEZOIDAL_ITERATIONS, SimulationError, SimulationOptions,
                           _stiffness_and_damping, integrate, reference_rates)
from ..trajectory import JointCycloidal, JointFunctions
from . import kernel as _kernel
from . import kernel_joints as _kernel_joints
from .arm import Arm
from .dynamics import SpatialDynamics
from .recovery import SpatialResponse, recover

RK4_STABILITY = 2.5


def highest_frequency(dyn: SpatialDynamics, motion) -> float:
    """Largest circular frequency (rad/s) of K x = omega^2 M_ff(theta) x at the start, middle and end poses
    (with geometric stiffening: at the largest squared normal rate of each rigid link frame)."""
    if dyn.n_modes == 0:
        return 0.0
    nr, zero = dyn.n_links, np.zeros(dyn.n_modes)
    stiffness = dyn.K.copy()
    if dyn.arm.geometric_stiffening:
        ts = np.linspace(0.0, motion.duration_s, 51)
        th, thd, _ = motion.joint_motion(ts)
        rates = np.array([dyn.rigid_link_rates(th[i], thd[i]) for i in range(len(ts))])   # (51, N, 3)
        normal = np.max(rates[..., 1] ** 2 + rates[..., 2] ** 2, axis=0)
        for k, (inv, sl) in enumerate(zip(dyn.links, dyn.eta_slices)):
            e = dyn.modal_slice(sl)
            stiffness[e, e] += normal[k] * inv.KG
    highest = 0.0
    for t in (0.0, 0.5 * motion.duration_s, motion.duration_s):
        theta = np.asarray(motion.joint_motion(t)[0], dtype=float)
        M, _ = dyn.mass_and_forces(theta, zero, np.zeros(nr), zero)
        lam = eigh(stiffness, M[nr:, nr:], eigvals_only=True)
        highest = max(highest, float(np.sqrt(max(lam[-1], 0.0))))
    return highest


def fixed_substeps(t_grid, options: SimulationOptions, dyn=None, motion=None) -> int:
    interval = (t_grid[-1] - t_grid[0]) / (len(t_grid) - 1)
    sub = max(1, math.ceil(interval / options.max_step_s - 1e-9))
    if dyn is not None and options.integrator == "rk4":
        sub = max(sub, math.ceil(interval * highest_frequency(dyn, motion) / RK4_STABILITY))
        if joints.uses_joint_model(dyn.arm, options):      # the joint springs and the controller's gains
            sub = max(sub, math.ceil(interval * joints.highest_joint_frequency(dyn, motion, options)
                                     / RK4_STABILITY))
    return sub


def simulate(arm: Arm | SpatialDynamics, motion, options: SimulationOptions = SimulationOptions(),
             torques=None, initial_eta=None, initial_eta_dot=None) -> SpatialResponse:
    """Simulate ``arm`` (or its prebuilt :class:`SpatialDynamics`) performing ``motion``.

    With ``driving='torque'``, ``torques(t) -> (n_joints,)`` (N m) are applied (default: the rigid arm's
    inverse-dynamics torques along ``motion``); ``motion`` then sets the initial pose and rates and the
    rigid reference path.  ``initial_eta`` / ``initial_eta_dot`` override the initial modal state.
    A run whose estimated work or memory exceeds the budget is refused before it starts
    (:class:`om_flexarm.model.budget.BudgetError`, :func:`om_flexarm.model.budget.checked_spatial_dynamics`).
    """
    clock = compiling.Stopwatch()     # the simulation's time, without a first compilation
    prebuilt = arm if isinstance(arm, SpatialDynamics) else None
    # the work and memory budget (om_flexarm.model.budget), before any array of the run is allocated
    dyn = checked_spatial_dynamics(arm if prebuilt is None else prebuilt.arm, motion, options, SpatialDynamics,
                                   prebuilt, fixed_substeps)
    t_grid = np.linspace(0.0, motion.duration_s + options.settle_time_s, int(options.n_time_points))
    nr, nm = dyn.n_links, dyn.n_modes
    calls = [0]
    theta0, theta_dot0, _ = (np.asarray(a, dtype=float) for a in motion.joint_motion(0.0))
    if initial_eta is not None:
        eta0 = np.asarray(initial_eta, dtype=float)
    else:
        eta0 = dyn.static_deflection(theta0) if options.initial_state == "static" else np.zeros(nm)
    etad0 = np.zeros(nm) if initial_eta_dot is None else np.asarray(initial_eta_dot, dtype=float)
    compiled = options.kernel == "compiled" and _kernel.available()
    if options.integrator in FIXED_STEP[1:] and not compiled:
        raise SimulationError(f"simulation.integrator: {options.integrator!r} needs numba (the compiled kernel)")
    histories = None
    if joints.uses_joint_model(dyn.arm, options):
        if not (compiled and options.integrator in FIXED_STEP):
            raise SimulationError(f"simulation.integrator: flexible joints and closed-loop driving need a compiled "
                                  f"fixed-step integrator ({', '.join(FIXED_STEP)}, kernel 'compiled'), got "
                                  f"{options.integrator!r} with kernel {options.kernel!r}")
        theta, theta_dot, eta, eta_dot, histories, calls[0] = _simulate_joints(
            dyn, motion, t_grid, options, theta0, eta0, etad0, torques)
        tau = histories.drive_torque_Nm
    elif compiled and options.integrator in FIXED_STEP:
        theta, theta_dot, eta, eta_dot, tau, calls[0] = _simulate_compiled(
            dyn, motion, t_grid, options, theta0, theta_dot0, eta0, etad0, torques)
    elif options.driving == "prescribed":
        rates, _, torque_series, _ = _rate_functions(dyn, compiled)

        def rhs(t, x):
            calls[0] += 1
            return rates(*motion.joint_motion(t), x)

        states = integrate(rhs, t_grid, np.concatenate([eta0, etad0]), options, dyn, motion, fixed_substeps)
        theta, theta_dot, theta_ddot = (np.ascontiguousarray(a, dtype=float) for a in motion.joint_motion(t_grid))
        eta, eta_dot = states[:, :nm], states[:, nm:]
        tau = torque_series(np.ascontiguousarray(states), theta, theta_dot, theta_ddot)
    else:
        _, rates, _, rigid = _rate_functions(dyn, compiled)

        def applied(t):
            return np.asarray(torques(t) if torques is not None else rigid(*motion.joint_motion(t)), dtype=float)

        def rhs(t, x):
            calls[0] += 1
            return rates(x, applied(t))

        states = integrate(rhs, t_grid, np.concatenate([theta0, eta0, theta_dot0, etad0]), options, dyn, motion,
                           fixed_substeps)
        theta, eta = states[:, :nr], states[:, nr:nr + nm]
        theta_dot, eta_dot = states[:, nr + nm:2 * nr + nm], states[:, 2 * nr + nm:]
        tau = np.array([applied(t) for t in t_grid])
    if not (np.all(np.isfinite(eta)) and np.all(np.isfinite(theta))):
        raise SimulationError("the integrated response is not finite")
    reference_theta = np.broadcast_to(np.asarray(motion.joint_motion(t_grid)[0], dtype=float), theta.shape)
    rotor = joints.joint_arrays(dyn.arm, nr)[2]
    if histories is None and options.driving == "prescribed" and np.any(rotor > 0):
        tau = tau + rotor * np.asarray(motion.joint_motion(t_grid)[2], dtype=float)   # rigid joints: B theta''
    response = recover(dyn, t_grid, theta, theta_dot, eta, eta_dot, tau, reference_theta, options.deviation,
                       rhs_evaluations=calls[0], wall_s=clock.elapsed())
    response.joints = histories
    return response


def _rate_functions(dyn: SpatialDynamics, compiled: bool):
    """State rates and torques for the step-by-step integrators, compiled or numpy:
    ``prescribed(theta, theta_dot, theta_ddot, x)``, ``torque(x, tau)``,
    ``prescribed_torques(states, TH, THD, THDD)`` and ``rigid_torques(theta, theta_dot, theta_ddot)``."""
    nr, nm = dyn.n_links, dyn.n_modes
    if compiled:
        model = _kernel.pack(dyn)
        work = _kernel.new_workspace(model, dyn.n)

        def prescribed(th, thd, thdd, x):
            out = np.empty_like(x)
            _kernel.prescribed_rates(model, work, x, th, thd, thdd, out)
            return out

        def torque(x, tau):
            out = np.empty_like(x)
            _kernel.torque_rates(model, work, x, tau, out)
            return out

        def prescribed_torques(states, TH, THD, THDD):
            return _kernel.prescribed_torque_series(model, work, states, TH, THD, THDD)

        def rigid_torques(th, thd, thdd):
            th, thd, thdd = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (th, thd, thdd))
            return _kernel.rigid_torque_series(model, work, th, thd, thdd)[0]
    else:
        prescribed, torque = reference_rates(dyn)

        def prescribed_torques(states, TH, THD, THDD):
            return np.array([dyn.accelerations_prescribed(TH[i], THD[i], THDD[i], x[:nm], x[nm:])[1]
                             for i, x in enumerate(states)])

        rigid_torques = dyn.rigid_torques
    return prescribed, torque, prescribed_torques, rigid_torques


def _owned(a) -> np.ndarray:
    """A writable C-contiguous float copy of ``a``."""
    return np.array(a, dtype=float, order="C")


def _simulate_compiled(dyn: SpatialDynamics, motion, t_grid, options, theta0, theta_dot0, eta0, etad0, torques,
                       stepped=None):
    """The fixed-step integrator of ``options`` (rk4, trapezoidal, esdirk4: :mod:`om_flexarm.model.integrators`,
    as the planar model) on the compiled equations; the drive is sampled at every half step (rk4), every step
    (trapezoidal) or the start and stages of every step (esdirk4).  ``stepped``: the model whose invariants
    are integrated, if not ``dyn`` (a complex-step copy, with complex ``eta0``:
    :mod:`om_flexarm.model.spatial.sensitivity`); ``dyn`` sets the steps."""
    sub = fixed_substeps(t_grid, options, dyn, motion)
    dyn = dyn if stepped is None else stepped
    n_out = len(t_grid)
    total = sub * (n_out - 1)
    t0, t1 = float(t_grid[0]), float(t_grid[-1])
    h = (t1 - t0) / total
    method = options.integrator
    if method in DIRK_METHODS:
        name, n_prescribed, n_free = DIRK_METHODS[method]
        tab = integrators.TABLEAUX[name]
    per = drive_stride(method, sub)
    t_drive = drive_times(method, t0, t1, sub, n_out)
    # writable C-contiguous copies: the compiled kernels then see one array type everywhere (a read-only view or
    # a strided slice would be another type, and numba would compile the equations once more for it)
    TH, THD, THDD = (_owned(np.broadcast_to(a, (len(t_drive), dyn.n_links))) for a in motion.joint_motion(t_drive))
    model = _kernel.pack(dyn)
    nr, nm, n = dyn.n_links, dyn.n_modes, dyn.n
    work = _kernel.new_workspace(model, n)
    grid = slice(None, None, per)
    prescribed = options.driving == "prescribed"
    with np.errstate(all="ignore"):
        if prescribed:
            x0 = np.concatenate([eta0, etad0]).astype(model.SN.dtype)
            TAU = np.zeros((1, nr))
        else:
            if torques is None:
                TAU = _kernel.rigid_torque_series(model, work, TH, THD, THDD)
            else:
                TAU = _owned(np.broadcast_to(np.asarray(torques(t_drive), dtype=float), (len(t_drive), nr)))
            x0 = np.concatenate([theta0, eta0, theta_dot0, etad0]).astype(model.SN.dtype)
        drive = integrators.Drive(TH, THD, THDD, TAU)
        # the integrator compiled for the spatial invariants alone (their equations inlined: one compiled level
        # less than the generic integrator's, the cold start's compile time; integrators.specialised)
        integrator = integrators.specialised("dirk" if method in DIRK_METHODS else method, model)
        if method == "rk4":
            states = integrator(model, work, drive, prescribed, x0, h, sub, n_out)
            calls = 4 * total
        elif method == "trapezoidal":
            stiffness, damping = _stiffness_and_damping(dyn, prescribed)
            states = integrator(model, work, drive, prescribed, x0, h, sub, n_out, stiffness, damping,
                                TRAPEZOIDAL_ITERATIONS)
            calls = (TRAPEZOIDAL_ITERATIONS + 1) * total + 1
        else:
            stiffness, damping = _stiffness_and_damping(dyn, prescribed)
            n_iter = n_prescribed if prescribed else n_free
            tau_out = np.zeros((n_out, nr), dtype=model.SN.dtype)
            states = integrator(model, work, drive, prescribed, x0, h, sub, n_out, stiffness, damping, tab.A, tab.b,
                                n_iter, tau_out)
            calls = (tab.implicit_stages * n_iter + int(tab.explicit_first)) * total + (0 if tab.explicit_first else 1)
        if prescribed:
            theta, theta_dot = TH[grid], THD[grid]
            if method in DIRK_METHODS:
                tau = tau_out
            else:
                tau = _kernel.prescribed_torque_series(model, work, states, _owned(TH[grid]), _owned(THD[grid]),
                                                       _owned(THDD[grid]))
            eta, eta_dot = states[:, :nm], states[:, nm:]
        else:
            tau = TAU[grid]
            theta, eta = states[:, :nr], states[:, nr:nr + nm]
            theta_dot, eta_dot = states[:, nr + nm:2 * nr + nm], states[:, 2 * nr + nm:]
    if not np.all(np.isfinite(states)):
        raise SimulationError(f"{method} integration failed: the response is not finite (step too large, or the "
                              "motion diverged)")
    return theta, theta_dot, eta, eta_dot, tau, calls


# ---------------------------------------------------------------- the joint drives (om_flexarm.model.joints)
def driven_arm(dyn: SpatialDynamics, options: SimulationOptions, model=None):
    """The compiled :class:`~om_flexarm.model.spatial.kernel_joints.SpatialDrivenArm` of ``dyn`` under
    ``options`` (``model``: its packed invariants, if already made)."""
    nr = dyn.n_links
    k, c, B = joints.joint_arrays(dyn.arm, nr)
    ctrl = joints.controller_of(options, nr)
    kp, kd = joints.gains(ctrl, nr)
    return _kernel_joints.SpatialDrivenArm(_kernel.pack(dyn) if model is None else model, k, c, B, kp, kd,
                                           ctrl.peaks(nr), bool(np.any(k > 0)), options.driving != "prescribed",
                                           ctrl.feedback == "link", joints.integral_gains(ctrl, nr), ctrl.integral)


JOINT_STATIC_ITERATIONS = 30     # fixed-point steps of the link side at rest on the springs (as the planar model)


def joint_static_state(dyn: SpatialDynamics, model, theta_m, eta0, options: SimulationOptions):
    """The link side (theta, eta) at rest on flexible joints whose motor side is at ``theta_m``: under gravity
    ``theta = theta_m + g(theta, eta) / k`` with the modal equilibrium (the planar model's fixed point,
    :func:`om_flexarm.model.kernel_joints.static_state`, on the spatial equations); without gravity, with
    ``initial_state = "undeformed"`` or rigid joints, ``(theta_m, eta0)``."""
    theta, eta = np.array(theta_m, dtype=float), np.array(eta0, dtype=float)
    k = joints.joint_arrays(dyn.arm, dyn.n_links)[0]
    if not np.any(dyn.gravity != 0.0) or options.initial_state != "static" or not np.all(k > 0):
        return theta, eta
    return _kernel_joints.static_state(model, theta, eta, k, np.ascontiguousarray(dyn.K), JOINT_STATIC_ITERATIONS)


def _simulate_joints(dyn: SpatialDynamics, motion, t_grid, options, theta0, eta0, etad0, torques):
    """The joint-drive model integrated by the compiled rk4, trapezoidal or esdirk4 method on the spatial
    equations, the reference and the feedforward sampled where the integrator needs them (:func:`drive_times`),
    as the planar :func:`om_flexarm.model.integration._simulate_joints`.  The feedforward of ``closed-loop`` is
    the rigid arm's inverse dynamics along the reference plus ``B theta_ref''`` (``control.feedforward =
    "none"``: zero); of ``torque``, ``torques(t)`` or that same feedforward.  Returns ``(theta, theta_dot, eta,
    eta_dot, histories, rhs_calls)``."""
    sub = fixed_substeps(t_grid, options, dyn, motion)
    packed = _kernel.pack(dyn)
    model = driven_arm(dyn, options, packed)
    nr, n = dyn.n_links, dyn.n
    motor_free = model.flexible and model.closed
    n_out = len(t_grid)
    total = sub * (n_out - 1)
    t0, t1 = float(t_grid[0]), float(t_grid[-1])
    h = (t1 - t0) / total
    method = options.integrator
    per = drive_stride(method, sub)
    t_drive = drive_times(method, t0, t1, sub, n_out)
    TH, THD, THDD = (_owned(np.broadcast_to(a, (len(t_drive), nr))) for a in motion.joint_motion(t_drive))
    if not model.closed:
        TAU = np.zeros((1, nr))
    elif torques is not None:
        TAU = _owned(np.broadcast_to(np.asarray(torques(t_drive), dtype=float), (len(t_drive), nr)))
    elif options.driving == "closed-loop" and options.control.feedforward == "none":
        TAU = np.zeros((len(t_drive), nr))
    else:
        TAU = _kernel.rigid_torque_series(packed, _kernel.new_workspace(packed, n), TH, THD, THDD) + model.B * THDD
    stiffness, damping = joints.linear_stiffness(dyn, options)
    theta_l, eta_l = (joint_static_state(dyn, packed, theta0, eta0, options) if model.flexible
                      else (np.asarray(theta0, dtype=float), np.asarray(eta0, dtype=float)))
    motor0 = np.asarray(theta0, dtype=float) if motor_free else np.zeros(0)
    motor_rate0 = THD[0] if motor_free else np.zeros(0)
    integral0 = np.zeros(nr if model.integral else 0)          # the integral coordinates (PID)
    x0 = np.concatenate([theta_l, eta_l, motor0, integral0, THD[0], etad0, motor_rate0, integral0])
    drive = integrators.Drive(TH, THD, THDD, TAU)
    with np.errstate(all="ignore"):
        states = driven_states(_kernel_joints, method, model, drive, x0, h, sub, n_out, stiffness, damping)
    if not np.all(np.isfinite(states)):
        raise SimulationError(f"{method} integration failed: the response is not finite (step too large, or the "
                              "motion diverged)")
    grid = slice(None, None, per)
    ff = TAU[grid] if model.closed else np.zeros((n_out, nr))
    theta, eta, theta_dot, eta_dot, histories = driven_histories(dyn, options, model, states, TH[grid], THD[grid],
                                                                 THDD[grid], ff)
    return theta, theta_dot, eta, eta_dot, histories, driven_calls(method, total)
