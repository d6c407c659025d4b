"""Time integration of the coupled rigid-elastic motion (Kane's equations, the paper's eq. 3) and the
recovered response.

Two ways of driving the arm:

* ``prescribed`` (default): the joints follow the trajectory exactly and the modal coordinates respond;
  the state is ``[eta, eta_dot]`` and the joint torques needed are recovered afterwards.
* ``torque``: the rigid arm's inverse-dynamics torques along the trajectory are applied open loop and
  joints and modes are both free; the state is ``[theta, eta, theta_dot, eta_dot]``.
* ``closed-loop``: each joint's drive follows the reference through a controller (PD on the motor or link
  angle, the rigid model's inverse-dynamics feedforward, the torque clipped at the drive's peak).

An arm with joint drives (``Arm.joints``: flexible joints in Spong's model, rotor inertia) and closed-loop
driving run through :func:`_simulate_joints` (:mod:`om_flexarm.model.joints`, compiled in
:mod:`om_flexarm.model.kernel_joints`; the compiled fixed-step integrators only); without them the paths
above run as before, to the bit.

Fixed-step integrators, whose step, the largest that divides the output interval and is no longer than
``max_step_s``, does not change with the design, and whose work per step is fixed: responses are then smooth
functions of the design variables to round-off, which is what finite-difference sensitivities need.
``esdirk4`` (the schema's default since 0.2): a 4th-order L-stable ESDIRK with one simplified Newton
iteration per stage (:mod:`om_flexarm.model.kernel_implicit`); ``rk4`` (the reference, and the default of a
hand-built :class:`SimulationOptions`): classical Runge-Kutta, its step refined where the design would make it
unstable; ``trapezoidal``: the implicit trapezoidal rule.  All three are the compiled integrators shared by
both model kinds (:mod:`om_flexarm.model.integrators`), called here with the planar equations' invariants and
workspace (:mod:`om_flexarm.model.kernel`); rk4 also through the numpy reference.
SciPy's ``solve_ivp`` methods are available too (``LSODA`` is of the paper's variable-step,
variable-order predictor-corrector family; ``BDF``, ``Radau``, ``DOP853``, ``RK45``); their adaptive steps
make responses jitter with the design at the level of the tolerances.
"""
from __future__ import annotations

import dataclasses
import math
import weakref
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import eigh

from . import compiling, integrators, joints, kernel, kernel_implicit, kernel_joints
from .arm import Arm
from .budget import DRIVE_CHUNK_SAMPLES, checked_dynamics
from .dynamics import ArmDynamics
from .recovery import Response, recover

SCIPY_METHODS = ("LSODA", "BDF", "Radau", "DOP853", "RK45", "RK23")
# the compiled diagonally implicit Runge-Kutta integrators: name -> (tableau of kernel_implicit.TABLEAUX, simplified
# Newton iterations per implicit stage with prescribed joints, with free joints); fixed, so that responses are
# smooth in the design.  One iteration is converged to the scheme's own error with prescribed joints; free joints
# need two (the Newton matrix holds the stiff linear part only; docs/performance.md, "Integrators").
DIRK_METHODS = {"esdirk4": ("esdirk4", 1, 2)}
FIXED_STEP = ("rk4", "trapezoidal") + tuple(DIRK_METHODS)
COMPILED_ONLY = ("trapezoidal",) + tuple(DIRK_METHODS)    # no numpy-kernel version
INTEGRATORS = FIXED_STEP + SCIPY_METHODS
RK4_STABILITY = 2.5   # largest omega * h accepted for rk4 (its stability limit on the imaginary axis is 2.83)


class SimulationError(RuntimeError):
    """The time integration failed or produced a non-finite response."""


@dataclass(frozen=True)
class SimulationOptions:
    """How to integrate and sample the response (SI units).

    The one set of simulation options of both model kinds (planar and spatial, :mod:`om_flexarm.case.kind`).
    A case's values are validated by the case schema (``[simulation]`` in :mod:`om_flexarm.case.schema`, one
    wording for every error); a hand-built SimulationOptions is checked here, each value in one line."""

    n_time_points: int = 201
    settle_time_s: float = 0.0
    driving: str = "prescribed"            # "prescribed" | "torque" | "closed-loop"
    integrator: str = "rk4"
    rtol: float = 1e-10                    # SciPy integrators only
    atol: float = 1e-12                    # SciPy integrators only
    max_step_s: float = 1e-4               # rk4 only: upper bound of the fixed step
    kernel: str = "compiled"               # "compiled" (numba) | "numpy" (reference, slow)
    initial_state: str = "static"          # "static" (gravity equilibrium) | "undeformed"
    deviation: str = "position"            # "position" | "displacement" (since t = 0)
    control: joints.Controller | None = None   # the joint controller of driving = "closed-loop"

    def __post_init__(self):
        if self.kernel not in ("compiled", "numpy"):
            raise ValueError(f"simulation.kernel: expected 'compiled' or 'numpy', got {self.kernel!r}")
        if self.driving not in ("prescribed", "torque", "closed-loop"):
            raise ValueError(f"simulation.driving: expected 'prescribed', 'torque' or 'closed-loop', "
                             f"got {self.driving!r}")
        if self.driving == "closed-loop" and self.control is None:
            raise ValueError("simulation.driving: 'closed-loop' needs a controller (the case's [control] table)")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"simulation.integrator: expected one of {INTEGRATORS}, got {self.integrator!r}")
        if self.kernel == "numpy" and self.integrator in COMPILED_ONLY:
            raise ValueError(f"simulation.integrator: {self.integrator!r} runs in the compiled kernel only "
                             f"(simulation.kernel = 'compiled'), got kernel 'numpy'")
        if self.initial_state not in ("static", "undeformed"):
            raise ValueError(f"simulation.initial_state: expected 'static' or 'undeformed', got {self.initial_state!r}")
        if self.deviation not in ("position", "displacement"):
            raise ValueError(f"simulation.deviation: expected 'position' or 'displacement', got {self.deviation!r}")
        if not self.max_step_s > 0.0:
            raise ValueError(f"simulation.max_step_s: expected > 0, got {self.max_step_s!r}")
        if int(self.n_time_points) != self.n_time_points or self.n_time_points < 2:
            raise ValueError(f"simulation.n_time_points: expected an integer >= 2, got {self.n_time_points!r}")


@dataclass
class _Counter:
    calls: int = 0


def rk4_fixed(fun, t_grid, x0, steps_per_interval):
    """Classical RK4 with ``steps_per_interval`` equal steps between consecutive output times."""
    out = np.empty((len(t_grid), len(x0)))
    out[0] = x = np.asarray(x0, dtype=float)
    for i in range(1, len(t_grid)):
        t0 = t_grid[i - 1]
        h = (t_grid[i] - t0) / steps_per_interval
        for j in range(steps_per_interval):
            t = t0 + j * h
            k1 = fun(t, x)
            k2 = fun(t + 0.5 * h, x + 0.5 * h * k1)
            k3 = fun(t + 0.5 * h, x + 0.5 * h * k2)
            k4 = fun(t + h, x + h * k3)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        out[i] = x
    return out


def highest_frequency(dyn: ArmDynamics, trajectory) -> float:
    """Largest circular frequency (rad/s) of the arm's linearised elastic motion along the task.

    The generalised eigenproblem K x = omega^2 M_ff(theta) x of the coupled modes, at the start, middle and
    end poses.  The coupled frequencies can exceed every link's own modal frequency: a motion of link 1's
    modes that moves link 2 rigidly, cancelled by link 2's own modes, carries less kinetic energy than the
    modal masses say (seen: 3.95 kHz coupled against 3.25 kHz modal at D = 200 mm).
    """
    if dyn.n_modes == 0:
        return 0.0
    nr, zero = dyn.n_links, np.zeros(dyn.n_modes)
    stiffness = dyn.K.copy()
    if dyn.arm.geometric_stiffening:   # at the largest rate of each link's frame (the tip slopes neglected)
        rates = np.cumsum(trajectory.joint_motion(np.linspace(0.0, trajectory.duration_s, 51))[1], axis=-1)
        for k, (inv, sl) in enumerate(zip(dyn.links, dyn.eta_slices)):
            e = slice(sl.start - nr, sl.stop - nr)
            stiffness[e, e] += float(np.max(rates[:, k] ** 2)) * inv.KG
    highest = 0.0
    for t in (0.0, 0.5 * trajectory.duration_s, trajectory.duration_s):
        theta, _, _ = trajectory.joint_motion(t)
        M, _ = dyn.mass_and_forces(np.asarray(theta, dtype=float), zero, np.zeros(nr), zero)
        lam = eigh(stiffness, M[nr:, nr:], eigvals_only=True)
        highest = max(highest, float(np.sqrt(max(lam[-1], 0.0))))
    return highest


def fixed_substeps(t_grid, options: SimulationOptions, dyn: ArmDynamics | None = None, trajectory=None) -> int:
    """Fixed steps per output interval (rk4 or trapezoidal).

    The case's ``max_step_s`` fixes the count for every design, so that responses are smooth in the
    design variables.  Only where a design's highest frequency (:func:`highest_frequency`) would make that step unstable
    (omega h > RK4_STABILITY) is the count raised to the stable one for that design: the simulation then
    still succeeds, and its response differs from a finer-step one by ~1e-8 relative (docs/verification.md).
    """
    interval = (t_grid[-1] - t_grid[0]) / (len(t_grid) - 1)
    sub = max(1, math.ceil(interval / options.max_step_s - 1e-9))
    if dyn is not None and options.integrator == "rk4":
        sub = max(sub, math.ceil(interval * highest_frequency(dyn, trajectory) / RK4_STABILITY))
        if joints.uses_joint_model(dyn.arm, options):
            sub = max(sub, math.ceil(interval * joints.highest_joint_frequency(dyn, trajectory, options)
                                     / RK4_STABILITY))
    return sub


def integrate(fun, t_grid, x0, options: SimulationOptions, dyn: ArmDynamics | None = None, trajectory=None,
              substeps=None):
    """States on ``t_grid`` (len(t_grid), len(x0)) of the step-by-step integrators (the numpy rk4, SciPy's
    methods), for both model kinds; every failure is one :class:`SimulationError` in one line.  ``substeps``:
    the kind's step count (default :func:`fixed_substeps`, the planar model's;
    :func:`om_flexarm.model.spatial.simulate.fixed_substeps`)."""
    if options.integrator == "rk4":
        with np.errstate(over="raise", invalid="raise"):
            try:
                states = rk4_fixed(fun, t_grid, x0, (substeps or fixed_substeps)(t_grid, options, dyn, trajectory))
            except (FloatingPointError, np.linalg.LinAlgError) as exc:
                raise SimulationError(f"rk4 integration failed: {_one_line(exc)}") from exc
    else:
        try:
            sol = solve_ivp(fun, (t_grid[0], t_grid[-1]), x0, method=options.integrator, t_eval=t_grid,
                            rtol=options.rtol, atol=options.atol)
        except (FloatingPointError, np.linalg.LinAlgError) as exc:
            raise SimulationError(f"{options.integrator} integration failed: {_one_line(exc)}") from exc
        if not sol.success:
            raise SimulationError(f"{options.integrator} integration failed at t = {sol.t[-1]:.6g} s: "
                                  f"{sol.message}")
        states = sol.y.T
    if not np.all(np.isfinite(states)):
        raise SimulationError("the integrated response is not finite")
    return states


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (its lines joined)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def simulate_arm(arm: Arm, trajectory, options: SimulationOptions = SimulationOptions(),
                 dynamics: ArmDynamics | None = None, torques=None) -> Response:
    """Simulate ``arm`` performing ``trajectory``; returns the recovered :class:`Response`.

    With ``driving='torque'``, ``torques(t) -> (..., n_joints)`` (N m) gives the applied joint torques;
    by default they are the rigid arm's inverse-dynamics torques along the trajectory (open loop).  The
    trajectory then only sets the initial pose and the rigid reference path of the deviation.
    """
    clock = compiling.Stopwatch()     # the simulation's time, without a first compilation
    substeps = _once(fixed_substeps)       # the step count (and its eigensolves) once: for the budget and the run
    dyn = checked_dynamics(arm, trajectory, options, dynamics, substeps)   # budget.py: work, memory
    t_end = trajectory.duration_s + options.settle_time_s
    t_grid = np.linspace(0.0, t_end, options.n_time_points)
    nr, nm = dyn.n_links, dyn.n_modes
    counter = _Counter()
    theta0, _, _ = joint_motion(trajectory, 0.0)
    compiled = options.integrator in FIXED_STEP and options.kernel == "compiled"
    packed = kernel.pack(dyn) if compiled else None
    if options.initial_state != "static":
        eta0 = np.zeros(nm)
    elif compiled:     # the same fixed-point iteration as ArmDynamics.static_deflection, compiled
        eta0 = kernel_implicit.static_deflection(packed, np.asarray(theta0, dtype=float), dyn.K,
                                                 STATIC_ITERATIONS)
    else:
        eta0 = dyn.static_deflection(theta0, STATIC_ITERATIONS)
    histories = None
    if joints.uses_joint_model(arm, options):
        if not compiled:
            raise SimulationError(f"simulation.integrator: flexible joints and closed-loop driving need a compiled "
                                  f"fixed-step integrator ({', '.join(FIXED_STEP)}, kernel 'compiled'), got "
                                  f"{options.integrator!r} with kernel {options.kernel!r}")
        theta, eta, theta_dot, eta_dot, histories, counter.calls = _simulate_joints(
            dyn, trajectory, t_grid, theta0, eta0, options, torques, sub=substeps(t_grid, options, dyn, trajectory),
            arm=packed)
        torques = histories.drive_torque_Nm
    elif options.integrator in DIRK_METHODS:
        theta, eta, theta_dot, eta_dot, torques, counter.calls = _simulate_dirk(
            dyn, trajectory, t_grid, theta0, eta0, options, torques, sub=substeps(t_grid, options, dyn, trajectory),
            arm=packed)
    elif compiled:
        theta, eta, theta_dot, eta_dot, torques, counter.calls = _simulate_compiled(
            dyn, trajectory, t_grid, theta0, eta0, options, torques, sub=substeps(t_grid, options, dyn, trajectory),
            arm=packed)
    elif options.driving == "prescribed":
        prescribed_rates, _ = _rate_functions(dyn, options)

        def rhs(t, x):
            counter.calls += 1
            return prescribed_rates(*trajectory.joint_motion(t), x)

        x0 = np.concatenate([eta0, np.zeros(nm)])
        states = integrate(rhs, t_grid, x0, options, dyn, trajectory)
        theta, theta_dot, theta_ddot = trajectory.joint_motion(t_grid)
        eta, eta_dot = states[:, :nm], states[:, nm:]
        torques = np.array([dyn.accelerations_prescribed(theta[i], theta_dot[i], theta_ddot[i], eta[i],
                                                         eta_dot[i])[1] for i in range(len(t_grid))])
    else:
        _, torque_rates = _rate_functions(dyn, options)

        def applied(t):
            if torques is not None:
                return np.asarray(torques(t), dtype=float)
            return dyn.rigid_torques(*trajectory.joint_motion(t))

        def rhs(t, x):
            counter.calls += 1
            return torque_rates(x, applied(t))

        x0 = np.concatenate([theta0, eta0, np.zeros(nr + nm)])
        states = integrate(rhs, t_grid, x0, options, dyn, trajectory)
        theta, eta = states[:, :nr], states[:, nr:nr + nm]
        theta_dot, eta_dot = states[:, nr + nm:2 * nr + nm], states[:, 2 * nr + nm:]
        torques = np.array([applied(t) for t in t_grid])
    if not (np.all(np.isfinite(eta)) and np.all(np.isfinite(theta))):
        raise SimulationError("the integrated response is not finite (the mass matrix may have lost "
                              "positive definiteness, or the motion diverged)")
    reference_theta = joint_motion(trajectory, t_grid)[0]
    rotor = joints.joint_arrays(arm, nr)[2] if getattr(arm, "joints", ()) else None
    if histories is None and options.driving == "prescribed" and rotor is not None and np.any(rotor > 0):
        torques = torques + rotor * joint_motion(trajectory, t_grid)[2]     # rigid joints: the rotors' B theta''
    response = recover(dyn, t_grid, theta, eta, theta_dot, eta_dot, torques, reference_theta, options.deviation,
                       rhs_evaluations=counter.calls, wall_s=clock.elapsed())
    response.joints = histories
    return response


STATIC_ITERATIONS = 8     # fixed-point iterations of the initial static equilibrium (ArmDynamics.static_deflection)


def _once(substeps):
    """``substeps`` (:func:`fixed_substeps`) remembering its answer for one output grid and one set of options:
    the budget check and the integration then share one count, and rk4's eigensolves run once."""
    memo = {}

    def remembered(t_grid, options, dyn=None, trajectory=None):
        key = (len(t_grid), float(t_grid[0]), float(t_grid[-1]), options, id(dyn), id(trajectory))
        if key not in memo:
            memo[key] = substeps(t_grid, options, dyn, trajectory)
        return memo[key]
    return remembered


def _rate_functions(dyn: ArmDynamics, options: SimulationOptions):
    """State-rate functions for the step-by-step integrators: (prescribed(th, thd, thdd, x), torque(x, tau))."""
    nr, nm = dyn.n_links, dyn.n_modes
    if options.kernel == "compiled":
        arm = kernel.pack(dyn)
        work = kernel.workspace(arm, dyn.n)

        n2, nx = 2 * dyn.n, 2 * nm
        prescribed_rates = compiling.entry(kernel.prescribed_rates, arm, work, np.zeros(nx), np.zeros(nr),
                                           np.zeros(nr), np.zeros(nr), np.zeros(nx))
        torque_rates = compiling.entry(kernel.torque_rates, arm, work, np.zeros(n2), np.zeros(nr), np.zeros(n2))

        # the entry points take exactly the types they were compiled for (contiguous float arrays), unchecked
        def prescribed(th, thd, thdd, x):
            x = np.ascontiguousarray(x, dtype=float)
            out = np.empty_like(x)
            prescribed_rates(arm, work, x, *(np.ascontiguousarray(a, dtype=float) for a in (th, thd, thdd)), out)
            return out

        def torque(x, tau):
            x = np.ascontiguousarray(x, dtype=float)
            out = np.empty_like(x)
            torque_rates(arm, work, x, np.ascontiguousarray(tau, dtype=float), out)
            return out
    else:
        prescribed, torque = reference_rates(dyn)
    return prescribed, torque


def reference_rates(dyn):
    """State-rate functions ``(prescribed(th, thd, thdd, x), torque(x, tau))`` of the numpy reference, for any
    model with :class:`~om_flexarm.model.dynamics.KaneSolutions` (planar or spatial); states
    ``[eta, eta_dot]`` (prescribed) and ``[theta, eta, theta_dot, eta_dot]`` (torque-driven)."""
    nr, nm = dyn.n_links, dyn.n_modes

    def prescribed(th, thd, thdd, x):
        eta_ddot, _ = dyn.accelerations_prescribed(th, thd, thdd, x[:nm], x[nm:])
        return np.concatenate([x[nm:], eta_ddot])

    def torque(x, tau):
        th, q, thd, qd = x[:nr], x[nr:nr + nm], x[nr + nm:2 * nr + nm], x[2 * nr + nm:]
        thdd, qdd = dyn.accelerations_torque(th, thd, q, qd, tau)
        return np.concatenate([thd, qd, thdd, qdd])
    return prescribed, torque


def _sample_times(t0: float, t1: float, n: int, start: int, stop: int):
    """Samples ``start:stop`` of ``np.linspace(t0, t1, n)``, to the bit, without building the whole grid."""
    step = (t1 - t0) / (n - 1)
    t = np.arange(start, stop) * step + t0
    if stop == n:
        t[-1] = t1
    return t


def drive_times(method: str, t0: float, t1: float, sub: int, n_out: int, i0: int = 0, i1: int | None = None):
    """The times at which the fixed-step integrator ``method`` samples the drive over the output intervals
    ``i0:i1`` (default: all) of a grid of ``n_out`` points from ``t0`` to ``t1``, ``sub`` steps per interval:
    every half step (rk4), every step (trapezoidal), or the start and the stages of every step and the last
    interval's end (:data:`DIRK_METHODS`).  One definition for both kinds and every chunk of a simulation."""
    i1 = n_out - 1 if i1 is None else i1
    total = sub * (n_out - 1)
    if method in DIRK_METHODS:
        h = (t1 - t0) / total
        nodes = kernel_implicit.drive_nodes(kernel_implicit.TABLEAUX[DIRK_METHODS[method][0]])
        steps = np.arange(sub * i0, sub * i1, dtype=float)
        return np.append(t0 + ((steps[:, None] + nodes[None, :]) * h).ravel(),
                         t1 if i1 == n_out - 1 else t0 + sub * i1 * h)
    stride = 2 if method == "trapezoidal" else 1
    return _sample_times(t0, t1, 2 * total + 1, 2 * sub * i0, 2 * sub * i1 + 1)[::stride]


def drive_stride(method: str, sub: int) -> int:
    """How many of :func:`drive_times`' samples one output interval of ``sub`` steps of ``method`` takes (the
    stride from one output time's sample to the next)."""
    if method in DIRK_METHODS:
        return sub * len(kernel_implicit.drive_nodes(kernel_implicit.TABLEAUX[DIRK_METHODS[method][0]]))
    return 2 * sub // (2 if method == "trapezoidal" else 1)


def _simulate_compiled(dyn: ArmDynamics, trajectory, t_grid, theta0, eta0, options: SimulationOptions,
                       torques=None, sub: int | None = None, arm: kernel.ArmInvariants | None = None,
                       stepped=None, lanes=None):
    """The rk4 or trapezoidal integration inside the compiled kernel; the drive is sampled at every half step
    (rk4) or every step (trapezoidal), for at most :data:`DRIVE_CHUNK_SAMPLES` samples at a time: a long run
    is integrated chunk after chunk of output intervals (the same steps and numbers), so that memory grows
    with the output grid only.

    ``stepped``: the model whose invariants are integrated, if not ``dyn`` (a complex-step copy of it, with
    complex ``eta0``: :mod:`om_flexarm.model.sensitivity`); ``dyn`` still sets the steps.  ``lanes``: a
    :class:`~om_flexarm.model.kernel_tangent.LaneRun` (prescribed joints): the derivatives of the states and
    torques along its design directions are integrated beside them, into ``lanes.dstates`` and
    ``lanes.dtorques``."""
    sub = fixed_substeps(t_grid, options, dyn, trajectory) if sub is None else sub
    model = dyn if stepped is None else stepped
    n_out = len(t_grid)
    total = sub * (n_out - 1)
    h = (t_grid[-1] - t_grid[0]) / total
    per = drive_stride(options.integrator, sub)                       # drive samples per output interval
    chunk = max(1, DRIVE_CHUNK_SAMPLES // per)                        # output intervals per chunk
    arm = kernel.pack(model) if arm is None else arm
    nr, nm = dyn.n_links, dyn.n_modes
    prescribed = options.driving == "prescribed"
    x = (np.concatenate([eta0, np.zeros(nm)]) if prescribed else np.concatenate([theta0, eta0, np.zeros(nr + nm)]))
    x = x.astype(arm.m.dtype)
    pieces = []
    with np.errstate(all="ignore"):
        for i0 in range(0, n_out - 1, chunk):
            i1 = min(i0 + chunk, n_out - 1)
            t_drive = drive_times(options.integrator, t_grid[0], t_grid[-1], sub, n_out, i0, i1)
            TH, THD, THDD = joint_motion(trajectory, t_drive)
            if prescribed and lanes is not None:
                drive = kernel.Drive(TH, THD, THDD, tau=np.zeros((1, nr)))
                states, dstates, tau, dtau = lanes.integrate(arm, drive, x, h, sub, i1 - i0 + 1, options.integrator)
                out = slice(None, None, per)
                lanes.append(dstates, dtau)
                piece = (TH[out], THD[out], states, tau)
            elif prescribed:
                drive = kernel.Drive(TH, THD, THDD, tau=np.zeros((1, nr)))
                states = _fixed_step(model, arm, drive, True, x, h, sub, i1 - i0 + 1, options)
                out = slice(None, None, per)
                tau = kernel.prescribed_torques(arm, kernel.Drive(TH[out], THD[out], THDD[out], drive.tau), states)
                piece = (TH[out], THD[out], states, tau)
            else:
                if torques is None:
                    TAU = kernel.rigid_torque_series(arm, kernel.Drive(TH, THD, THDD, tau=np.zeros((1, nr))))
                else:
                    TAU = np.ascontiguousarray(np.broadcast_to(torques(t_drive), (len(t_drive), nr)), dtype=float)
                states = _fixed_step(model, arm, kernel.Drive(TH, THD, THDD, TAU), False, x, h, sub, i1 - i0 + 1,
                                     options)
                piece = (None, None, states, TAU[::per])
            pieces.append(piece if not pieces else tuple(None if v is None else v[1:] for v in piece))
            x = np.ascontiguousarray(states[-1])
    theta, eta, theta_dot, eta_dot, torques = _joined(pieces, prescribed, nr, nm)
    calls = 4 * total if options.integrator == "rk4" else (TRAPEZOIDAL_ITERATIONS + 1) * total + 1
    return theta, eta, theta_dot, eta_dot, torques, calls


def _joined(pieces, prescribed: bool, nr: int, nm: int):
    """The chunks ``(theta, theta_dot, states, torques)`` of a compiled integration joined into
    ``(theta, eta, theta_dot, eta_dot, torques)`` histories."""
    states = np.concatenate([p[2] for p in pieces])
    torques = np.concatenate([p[3] for p in pieces])
    if prescribed:
        theta, theta_dot = np.concatenate([p[0] for p in pieces]), np.concatenate([p[1] for p in pieces])
        eta, eta_dot = states[:, :nm], states[:, nm:]
    else:
        theta, eta = states[:, :nr], states[:, nr:nr + nm]
        theta_dot, eta_dot = states[:, nr + nm:2 * nr + nm], states[:, 2 * nr + nm:]
    return theta, eta, theta_dot, eta_dot, torques


TRAPEZOIDAL_ITERATIONS = 2   # simplified Newton iterations per trapezoidal step (fixed: smooth in the design)


def _fixed_step(dyn: ArmDynamics, arm: kernel.ArmInvariants, drive: kernel.Drive, prescribed: bool, x0, h, sub,
                n_out, options: SimulationOptions):
    """States at the output times from the compiled rk4 or trapezoidal integrator (the shared
    :mod:`om_flexarm.model.integrators`, on the planar equations and their workspace)."""
    work = kernel.integrator_workspace(arm, prescribed, x0.shape[0])
    if options.integrator == "rk4":
        return integrators.specialised("rk4", arm)(arm, work, drive, prescribed, x0, h, sub, n_out)
    # stiffness and damping of the integrated coordinates (joint angles, if free, carry none)
    m = x0.size // 2
    stiffness, damping = np.zeros((m, m), dtype=dyn.K.dtype), np.zeros((m, m), dtype=dyn.K.dtype)
    modes = slice(0 if prescribed else dyn.n_links, m)
    stiffness[modes, modes] = dyn.K
    damping[modes, modes] = dyn.D
    return integrators.specialised("trapezoidal", arm)(arm, work, drive, prescribed, x0, h, sub, n_out, stiffness,
                                                       damping, TRAPEZOIDAL_ITERATIONS)


def _stiffness_and_damping(dyn: ArmDynamics, prescribed: bool):
    """The modal stiffness and damping embedded in the integrated coordinates (joint angles, if free, carry none)."""
    m = dyn.n_modes + (0 if prescribed else dyn.n_links)
    stiffness, damping = np.zeros((m, m), dtype=dyn.K.dtype), np.zeros((m, m), dtype=dyn.K.dtype)
    modes = slice(0 if prescribed else dyn.n_links, m)
    stiffness[modes, modes] = dyn.K
    damping[modes, modes] = dyn.D
    return stiffness, damping


def _simulate_dirk(dyn: ArmDynamics, trajectory, t_grid, theta0, eta0, options: SimulationOptions, torques=None,
                   sub: int | None = None, arm: kernel.ArmInvariants | None = None, stepped=None, lanes=None):
    """The integrator's diagonally implicit Runge-Kutta method (:data:`DIRK_METHODS`) inside the compiled kernel
    (:func:`om_flexarm.model.integrators.dirk`).  The drive is sampled at the start and the stages of every step,
    one chunk of output intervals at a time (at most about :data:`DRIVE_CHUNK_SAMPLES` samples).  ``stepped``: as for
    :func:`_simulate_compiled` (a complex-step copy of ``dyn`` whose invariants are integrated); ``lanes``: as
    for :func:`_simulate_compiled` (prescribed joints, a tableau with an explicit first stage)."""
    prescribed = options.driving == "prescribed"
    name, n_prescribed, n_free = DIRK_METHODS[options.integrator]
    n_iter = n_prescribed if prescribed else n_free
    tab = kernel_implicit.TABLEAUX[name]
    sub = fixed_substeps(t_grid, options, dyn, trajectory) if sub is None else sub
    n_out = len(t_grid)
    total = sub * (n_out - 1)
    t0, t1 = float(t_grid[0]), float(t_grid[-1])
    h = (t1 - t0) / total
    per = drive_stride(options.integrator, sub)                       # drive samples per output interval
    chunk = max(1, DRIVE_CHUNK_SAMPLES // per)                        # output intervals per chunk
    model = dyn if stepped is None else stepped
    arm = kernel.pack(model) if arm is None else arm
    nr, nm = dyn.n_links, dyn.n_modes
    stiffness, damping = _stiffness_and_damping(model, prescribed)
    x = (np.concatenate([eta0, np.zeros(nm)]) if prescribed else np.concatenate([theta0, eta0, np.zeros(nr + nm)]))
    x = x.astype(arm.m.dtype)
    pieces = []
    with np.errstate(all="ignore"):
        for i0 in range(0, n_out - 1, chunk):
            i1 = min(i0 + chunk, n_out - 1)
            t_drive = drive_times(options.integrator, t0, t1, sub, n_out, i0, i1)
            TH, THD, THDD = joint_motion(trajectory, t_drive)
            tau_out = np.zeros((i1 - i0 + 1, nr), dtype=arm.m.dtype)   # the joint torques (prescribed joints)
            if prescribed:
                drive = kernel.Drive(TH, THD, THDD, tau=np.zeros((1, nr)))
            else:
                if torques is None:
                    TAU = kernel.rigid_torque_series(arm, kernel.Drive(TH, THD, THDD, tau=np.zeros((1, nr))))
                else:
                    TAU = np.ascontiguousarray(np.broadcast_to(torques(t_drive), (len(t_drive), nr)), dtype=float)
                drive = kernel.Drive(TH, THD, THDD, TAU)
            if lanes is not None:
                states, dstates, tau_out, dtau = lanes.integrate_dirk(arm, drive, x, h, sub, i1 - i0 + 1, tab.A,
                                                                      tab.b, n_iter)
                lanes.append(dstates, dtau)
            else:
                work = kernel.integrator_workspace(arm, prescribed, x.shape[0])
                integrate = integrators.specialised("dirk", arm)   # the planar equations inlined (compile time)
                states = integrate(arm, work, drive, prescribed, x, h, sub, i1 - i0 + 1, stiffness, damping, tab.A,
                                   tab.b, n_iter, tau_out)
            if not prescribed:
                tau_out = TAU[::per]
            piece = (TH[::per], THD[::per], states, tau_out)
            pieces.append(piece if not pieces else tuple(v[1:] for v in piece))
            x = np.ascontiguousarray(states[-1])
    theta, eta, theta_dot, eta_dot, torques = _joined(pieces, prescribed, nr, nm)
    per_step = tab.implicit_stages * n_iter + int(tab.explicit_first)
    calls = per_step * total + (0 if tab.explicit_first else 1)
    return theta, eta, theta_dot, eta_dot, torques, calls


# simplified Newton iterations per implicit stage of the joint-drive model: one.  Its Newton matrix holds the joint
# springs and the controller's gains as well as the modes' (om_flexarm.model.joints.linear_stiffness), and one
# iteration stays within 1.2e-4 of rk4 at 20 us in the paper case's max deviation, rigid or flexible joints,
# prescribed or closed-loop (two: 1e-5), below esdirk4's own 2.6e-4 with today's prescribed joints
# (benchmarks/joints_bench.py, docs/joints.md).
JOINT_DIRK_ITERATIONS = 1


def driven_arm(dyn: ArmDynamics, options: SimulationOptions, arm: kernel.ArmInvariants | None = None):
    """The compiled :class:`~om_flexarm.model.kernel_joints.DrivenArm` of ``dyn`` under ``options``."""
    nr = dyn.n_links
    k, c, B = joints.joint_arrays(dyn.arm, nr)
    ctrl = joints.controller_of(options, nr)
    kp, kd = joints.gains(ctrl, nr)
    return kernel_joints.DrivenArm(kernel.pack(dyn) if arm is None else arm, k, c, B, kp, kd, ctrl.peaks(nr),
                                   bool(np.any(k > 0)), options.driving != "prescribed", ctrl.feedback == "link",
                                   joints.integral_gains(ctrl, nr), ctrl.integral)


def joint_static_state(dyn: ArmDynamics, theta_m, eta0, options: SimulationOptions, arm=None, iterations: int = 30):
    """The link side (theta, eta) at rest on flexible joints whose motor side is at ``theta_m``: under gravity the
    springs wind up by the static joint torque, ``theta = theta_m + g(theta, eta) / k`` (a fixed-point iteration
    with the modal equilibrium, compiled: :func:`kernel_joints.static_state`); without gravity or with
    ``initial_state = "undeformed"``, ``(theta_m, eta0)``."""
    theta = np.array(theta_m, dtype=float)
    eta = np.array(eta0, dtype=float)
    k = joints.joint_arrays(dyn.arm, dyn.n_links)[0]
    if not dyn.has_gravity or options.initial_state != "static" or not np.all(k > 0):
        return theta, eta
    return kernel_joints.static_state(kernel.pack(dyn) if arm is None else arm, theta, eta, k,
                                      np.ascontiguousarray(dyn.K), iterations)


def _simulate_joints(dyn: ArmDynamics, trajectory, t_grid, theta0, eta0, options: SimulationOptions, torques=None,
                     sub: int | None = None, arm: kernel.ArmInvariants | None = None):
    """The joint-drive model (:mod:`om_flexarm.model.joints`) integrated by the compiled rk4, trapezoidal or DIRK
    method (:mod:`om_flexarm.model.kernel_joints`), the reference and the feedforward sampled as the integrator
    needs them, one chunk of output intervals at a time (as :func:`_simulate_compiled`).  Returns ``(theta, eta,
    theta_dot, eta_dot, histories, rhs_calls)``, ``histories`` a :class:`~om_flexarm.model.joints.JointHistories`."""
    sub = fixed_substeps(t_grid, options, dyn, trajectory) if sub is None else sub
    model = driven_arm(dyn, options, arm)
    nr, nm = dyn.n_links, dyn.n_modes
    n = nr + nm
    B = model.B
    motor_free = model.flexible and model.closed
    n_out = len(t_grid)
    total = sub * (n_out - 1)
    t0, t1 = float(t_grid[0]), float(t_grid[-1])
    h = (t1 - t0) / total
    name = options.integrator
    per = drive_stride(name, sub)
    chunk = max(1, DRIVE_CHUNK_SAMPLES // per)
    stiffness, damping = joints.linear_stiffness(dyn, options)
    theta_l, eta_l = (joint_static_state(dyn, theta0, eta0, options, model.arm) if model.flexible
                      else (theta0, eta0))
    extra = (nr if motor_free else 0) + (nr if model.integral else 0)     # motor sides, integral coordinates
    parts = [theta_l, eta_l, np.asarray(theta0, dtype=float)[:nr if motor_free else 0], np.zeros(extra - (
        nr if motor_free else 0))]
    x = np.concatenate(parts + [np.zeros(n + extra)])
    ff_needed = model.closed
    # the rigid model's inverse dynamics (the feedforward) from the invariants without their modal coordinates: the
    # joint block of M and f at eta = 0 is the same, at a fraction of the work
    rigid = model.arm._replace(n_modes=np.zeros(nr, dtype=np.int64), eta_start=np.full(nr, nr, dtype=np.int64))
    pieces = []
    with np.errstate(all="ignore"):
        for i0 in range(0, n_out - 1, chunk):
            i1 = min(i0 + chunk, n_out - 1)
            t_drive = drive_times(name, t0, t1, sub, n_out, i0, i1)
            TH, THD, THDD = joint_motion(trajectory, t_drive)
            if not ff_needed:
                TAU = np.zeros((1, nr))
            elif torques is not None:
                TAU = np.ascontiguousarray(np.broadcast_to(torques(t_drive), (len(t_drive), nr)), dtype=float)
            elif options.driving == "closed-loop" and options.control.feedforward == "none":
                TAU = np.zeros((len(t_drive), nr))
            else:
                TAU = kernel.rigid_torque_series(rigid, kernel.Drive(TH, THD, THDD, tau=np.zeros((1, nr)))) + B * THDD
            drive = kernel.Drive(TH, THD, THDD, TAU)
            states = driven_states(kernel_joints, name, model, drive, x, h, sub, i1 - i0 + 1, stiffness, damping)
            out = slice(None, None, per)
            piece = (states, TH[out], THD[out], THDD[out], TAU[out] if ff_needed else np.zeros((i1 - i0 + 1, nr)))
            pieces.append(piece if not pieces else tuple(v[1:] for v in piece))
            x = np.ascontiguousarray(states[-1])
    states, ref, ref_dot, ref_ddot, ff = (np.concatenate([p[i] for p in pieces]) for i in range(5))
    theta, eta, theta_dot, eta_dot, histories = driven_histories(dyn, options, model, states, ref, ref_dot,
                                                                 ref_ddot, ff)
    return theta, eta, theta_dot, eta_dot, histories, driven_calls(name, total)


def driven_states(kernels, name: str, model, drive, x0, h: float, sub: int, n_out: int, stiffness, damping):
    """The states of a joint-drive model (either kind's: ``kernels`` is its compiled module,
    :mod:`om_flexarm.model.kernel_joints` or :mod:`om_flexarm.model.spatial.kernel_joints`) at ``n_out`` samples
    from ``x0``, ``sub`` steps ``h`` apart between samples, by the fixed-step method ``name``."""
    if name == "rk4":
        return kernels.rk4(model, drive, x0, h, sub, n_out)
    if name == "trapezoidal":
        return kernels.trapezoidal(model, drive, x0, h, sub, n_out, stiffness, damping, TRAPEZOIDAL_ITERATIONS)
    tab = kernel_implicit.TABLEAUX[DIRK_METHODS[name][0]]
    return kernels.dirk(model, drive, x0, h, sub, n_out, stiffness, damping, tab.A, tab.b, JOINT_DIRK_ITERATIONS)


def driven_calls(name: str, total: int) -> int:
    """The right-hand sides :func:`driven_states` evaluates over ``total`` steps of the method ``name``."""
    if name == "rk4":
        return 4 * total
    if name == "trapezoidal":
        return (TRAPEZOIDAL_ITERATIONS + 1) * total + 1
    tab = kernel_implicit.TABLEAUX[DIRK_METHODS[name][0]]
    return (tab.implicit_stages * JOINT_DIRK_ITERATIONS + int(tab.explicit_first)) * total


def driven_histories(dyn, options: SimulationOptions, model, states, ref, ref_dot, ref_ddot, ff):
    """``(theta, eta, theta_dot, eta_dot, histories)`` of a joint-drive model's ``states`` (either kind's,
    :func:`driven_states`; the layout of :mod:`om_flexarm.model.kernel_joints`) with the reference and the
    feedforward at the same samples; ``histories`` a :class:`~om_flexarm.model.joints.JointHistories`."""
    nr = dyn.n_links
    n = nr + dyn.n_modes
    motor_free = model.flexible and model.closed
    m = states.shape[1] // 2
    theta, eta, theta_dot, eta_dot = states[:, :nr], states[:, nr:n], states[:, m:m + nr], states[:, m + nr:m + n]
    if motor_free:
        motor, motor_dot = states[:, n:n + nr], states[:, m + n:m + n + nr]
    elif model.flexible:
        motor, motor_dot = ref, ref_dot
    else:
        motor, motor_dot = theta, theta_dot
    iz = n + (nr if motor_free else 0)
    integral = states[:, m + iz:m + iz + nr] if model.integral else 0.0
    histories = joints.drive_histories(dyn, options, theta, theta_dot, motor, motor_dot, ref, ref_dot, ref_ddot, ff,
                                       integral)
    return theta, eta, theta_dot, eta_dot, histories


_MOTION_CACHE: "OrderedDict[tuple, tuple]" = OrderedDict()
MOTION_CACHE_ENTRIES = 32           # joint-motion samplings kept (of immutable trajectories)
MOTION_CACHE_SAMPLES = 65536        # the largest sampling kept


def joint_motion(trajectory, t):
    """``trajectory.joint_motion(t)`` as three C-contiguous float arrays, remembered for the last few samplings
    of immutable trajectories (frozen dataclasses; the trajectory of a case is one object for every design):
    the joint motion does not depend on the design, so an optimisation samples it once.  The arrays are
    shared: read them, do not write them."""
    t = np.asarray(t, dtype=float)
    cacheable = (t.size <= MOTION_CACHE_SAMPLES and dataclasses.is_dataclass(trajectory)
                 and type(trajectory).__dataclass_params__.frozen)
    if not cacheable:
        return tuple(np.ascontiguousarray(v, dtype=float) for v in trajectory.joint_motion(t))
    key = (id(trajectory), t.shape, t.tobytes())
    hit = _MOTION_CACHE.get(key)
    if hit is not None and hit[0]() is trajectory:
        _MOTION_CACHE.move_to_end(key)
        return hit[1]
    motion = tuple(np.ascontiguousarray(v, dtype=float) for v in trajectory.joint_motion(t))
    try:
        ref = weakref.ref(trajectory)
    except TypeError:
        return motion
    _MOTION_CACHE[key] = (ref, motion)
    while len(_MOTION_CACHE) > MOTION_CACHE_ENTRIES:
        _MOTION_CACHE.popitem(last=False)
    return motion
