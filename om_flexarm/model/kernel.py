"""Compiled equations of motion of the planar arm (the paper's eqs. 3-5 and 8-9), for the shared integrators.

The fast path of :mod:`om_flexarm.model.integration`.  :func:`eom` assembles exactly the generalised mass
matrix ``M`` (eqs. 4, 8) and the generalised forces ``f`` (the Coriolis and centrifugal forces ``Q`` of
eqs. 5, 9, the elastic forces ``F_s`` of eq. 6, damping and gravity) of Kane's equations
``M y_dot = f + [tau, 0]`` (eq. 3), as :meth:`om_flexarm.model.dynamics.ArmDynamics.mass_and_forces` (the
pure numpy reference; the tests check that both give the same numbers), written as scalar loops over the
small per-design invariants so that numba compiles them to allocation-light machine code.  The
prescribed joint motion does not depend on the state, so it is evaluated for every Runge-Kutta stage time
up front, vectorised, and the whole integration then runs inside one compiled call.

The integrators are those of :mod:`om_flexarm.model.integrators`, written once for both model kinds: they reach
these equations through :func:`_stage` (the state rates), :func:`_stage_forces` (the forces the implicit
methods' Newton iteration needs) and :func:`_drive_torques` (the joint torques), registered for
:class:`ArmInvariants`, and take this kind's workspace (:func:`integrator_workspace`) after the invariants.

The compiled functions take three structures (``typing.NamedTuple``, which numba passes in nopython
mode):

* :class:`ArmInvariants` -- the per-design invariants of every link (the fields of
  :class:`~om_flexarm.model.invariants.LinkInvariants` under the same names, link index first), the
  layout of the modal coordinates and gravity; built once per design by :func:`pack`;
* :class:`Workspace` -- the mass matrix, the force vector and scratch space the right-hand side fills
  (no allocation per call); :func:`workspace` makes one;
* :class:`Drive` -- the joint motion (and joint torques) sampled at the integrator's sample times.

Without numba the same functions run as plain Python (slow but identical); ``OM_FLEXARM_NO_NUMBA=1``
forces that, which is how the tests compare the two.
"""
from __future__ import annotations

import os
from typing import NamedTuple

import numpy as np

from . import compiling, integrators
from .integrators import Drive, chol_solve  # noqa: F401  (named here as before)

try:
    if os.environ.get("OM_FLEXARM_NO_NUMBA"):
        raise ImportError
    from numba import njit
    HAVE_NUMBA = True
    compiling.watch()        # the first compilation says so on stderr (om_flexarm.model.compiling)
except ImportError:  # pragma: no cover - exercised with OM_FLEXARM_NO_NUMBA=1
    HAVE_NUMBA = False

    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda f: f


class ArmInvariants(NamedTuple):
    """The invariants of all N links of one design, link index first, modal axes zero-padded to the largest
    modal count ``mm``; the names are those of :class:`~om_flexarm.model.invariants.LinkInvariants` (see
    its module for the definitions) and :class:`~om_flexarm.model.dynamics.ArmDynamics`."""

    length_m: np.ndarray     # (N,)          undeformed link length
    m: np.ndarray            # (N,)          mass, tip body included
    sx: np.ndarray           # (N,)          first moment int x dm
    I0: np.ndarray           # (N,)          second moment int x^2 dm
    J_rot: np.ndarray        # (N,)          rotary inertia of the tip body
    SN: np.ndarray           # (N, 2, mm)    int N dm
    g1: np.ndarray           # (N, mm)       int x N_x dm
    gJ: np.ndarray           # (N, mm)       int x N_y dm
    MNN: np.ndarray          # (N, mm, mm)   int N^T N dm
    Y: np.ndarray            # (N, mm, mm)   gyroscopic coupling
    r_psi: np.ndarray        # (N, mm)       tip body rotary inertia times c_tip
    R_psi: np.ndarray        # (N, mm, mm)   tip body rotary inertia times c_tip c_tip^T
    N_tip: np.ndarray        # (N, 2, mm)    modal displacement of the tip
    c_tip: np.ndarray        # (N, mm)       modal slope of the tip
    K: np.ndarray            # (N, mm, mm)   modal stiffness (eq. 6)
    KG: np.ndarray           # (N, mm, mm)   centrifugal geometric stiffness per squared rate
    D: np.ndarray            # (N, mm, mm)   modal Rayleigh damping
    n_modes: np.ndarray      # (N,) int64    modal coordinates of each link
    eta_start: np.ndarray    # (N,) int64    index of link k's first modal speed in y = [theta_dot, eta_dot]
    gravity: np.ndarray      # (2,)          gravity vector in the base frame (m/s^2)


class Workspace(NamedTuple):
    """What one evaluation of the right-hand side fills: ``M y_dot = f + [tau, 0]`` and its scratch."""

    M: np.ndarray            # (n, n)  generalised mass matrix
    f: np.ndarray            # (n,)    generalised forces but the joint torques
    scratch: np.ndarray      # (workspace_size(n, mm),)


def pack(dyn) -> ArmInvariants:
    """Stack the invariants of an :class:`~om_flexarm.model.dynamics.ArmDynamics` for the kernel."""
    links = dyn.links
    N = len(links)
    mm = max(1, max(inv.n_modes for inv in links))
    # complex invariants carry a complex step (om_flexarm.model.sensitivity): every array is then complex
    dt = np.result_type(*(np.asarray(getattr(inv, name)) for inv in links for name in ArmInvariants._fields
                          if hasattr(inv, name)), np.float64)

    def scalars(name):
        return np.array([getattr(inv, name) for inv in links], dtype=dt)

    def padded(name, shape):
        out = np.zeros((N,) + shape, dtype=dt)
        for k, inv in enumerate(links):
            a = np.asarray(getattr(inv, name), dtype=dt)
            out[(k,) + tuple(slice(0, s) for s in a.shape)] = a
        return out

    vectors = {name: padded(name, (mm,)) for name in ("g1", "gJ", "r_psi", "c_tip")}
    matrices = {name: padded(name, (mm, mm)) for name in ("MNN", "Y", "R_psi", "K", "KG", "D")}
    return ArmInvariants(
        **{name: scalars(name) for name in ("length_m", "m", "sx", "I0", "J_rot")},
        SN=padded("SN", (2, mm)), N_tip=padded("N_tip", (2, mm)), **vectors, **matrices,
        n_modes=np.array([inv.n_modes for inv in links], dtype=np.int64),
        eta_start=np.array([sl.start for sl in dyn.eta_slices], dtype=np.int64),
        gravity=np.asarray(dyn.gravity, dtype=dt))


@njit(cache=True)
def workspace_size(n, mm):
    """Scratch floats needed by :func:`eom`, :func:`chol_solve` and the rate functions."""
    return max(8 * n + (3 + mm) ** 2 + 4 * mm + 3, n * n) + n


@njit(cache=True)
def workspace(arm, n):
    """A :class:`Workspace` for ``n`` generalised speeds of ``arm`` (an :class:`ArmInvariants`)."""
    dt = arm.m.dtype     # float64, or complex128 for a complex-step (om_flexarm.model.sensitivity)
    return Workspace(np.zeros((n, n), dtype=dt), np.zeros(n, dtype=dt),
                     np.zeros(workspace_size(n, arm.SN.shape[2]), dtype=dt))



@njit(cache=True)
def eom(arm, theta, eta, theta_dot, eta_dot, work):
    """Fill ``work.M`` (n, n) and ``work.f`` (n) so that M y_dot = f + [tau, 0] (eq. 3).

    ``arm`` is an :class:`ArmInvariants`; ``eta``, ``eta_dot`` are the stacked modal vectors of all links.
    """
    M = work.M
    f = work.f
    ws = work.scratch
    N = arm.length_m.shape[0]
    n = M.shape[0]
    mm = arm.SN.shape[2]
    gravity = arm.gravity
    for i in range(n):
        f[i] = 0.0
        for j in range(n):
            M[i, j] = 0.0
    p = 0
    Tw = ws[p:p + 2 * n].reshape((2, n))
    p += 2 * n
    Tom = ws[p:p + n]
    p += n
    Ts = ws[p:p + 2 * n].reshape((2, n))
    p += 2 * n
    V = ws[p:p + 3 * n].reshape((3, n))
    p += 3 * n
    Mz = ws[p:p + (3 + mm) ** 2].reshape((3 + mm, 3 + mm))
    p += (3 + mm) ** 2
    force = ws[p:p + 3 + mm]
    p += 3 + mm
    q = ws[p:p + mm]
    p += mm
    qd = ws[p:p + mm]
    p += mm
    Mq = ws[p:p + mm]
    for i in range(n):
        Tw[0, i] = 0.0
        Tw[1, i] = 0.0
        Tom[i] = 0.0
    w0 = 0.0
    w1 = 0.0
    aw0 = 0.0
    aw1 = 0.0
    om = 0.0
    phi = 0.0
    has_g = gravity[0] != 0.0 or gravity[1] != 0.0
    for k in range(N):
        mk = arm.n_modes[k]
        off = arm.eta_start[k]
        e0 = off - N
        SN = arm.SN[k]
        g1 = arm.g1[k]
        MNN = arm.MNN[k]
        Y = arm.Y[k]
        K = arm.K[k]
        KG = arm.KG[k]
        D = arm.D[k]
        mass = arm.m[k]
        for i in range(mk):
            q[i] = eta[e0 + i]
            qd[i] = eta_dot[e0 + i]
        Tom[k] += 1.0
        om += theta_dot[k]
        phi += theta[k]
        # polynomials in q
        f0 = arm.sx[k]
        f1 = 0.0
        Iom = arm.I0[k] + arm.J_rot[k]
        for i in range(mk):
            f0 += SN[0, i] * q[i]
            f1 += SN[1, i] * q[i]
            s = 0.0
            for j in range(mk):
                s += MNN[i, j] * q[j]
            Mq[i] = s
            Iom += 2.0 * g1[i] * q[i] + q[i] * s
        # Mz
        Mz[0, 0] = mass
        Mz[0, 1] = 0.0
        Mz[1, 0] = 0.0
        Mz[1, 1] = mass
        Mz[0, 2] = -f1
        Mz[2, 0] = -f1
        Mz[1, 2] = f0
        Mz[2, 1] = f0
        Mz[2, 2] = Iom
        for i in range(mk):
            Mz[0, 3 + i] = SN[0, i]
            Mz[3 + i, 0] = SN[0, i]
            Mz[1, 3 + i] = SN[1, i]
            Mz[3 + i, 1] = SN[1, i]
            r = arm.gJ[k, i] + arm.r_psi[k, i]
            for j in range(mk):
                r += Y[i, j] * q[j]
                Mz[3 + i, 3 + j] = MNN[i, j] + arm.R_psi[k, i, j]
            Mz[2, 3 + i] = r
            Mz[3 + i, 2] = r
        # M += T^T Mz T with T = [U; E]: U = [Tw; Tom] is dense only in the columns of earlier joints and
        # modes ("active"), E selects this link's modal rates.
        for a in range(3):
            for c in range(n):
                if c <= k or (c >= N and c < off):
                    V[a, c] = Mz[a, 0] * Tw[0, c] + Mz[a, 1] * Tw[1, c] + Mz[a, 2] * Tom[c]
        for r_ in range(n):
            if not (r_ <= k or (r_ >= N and r_ < off)):
                continue
            u0 = Tw[0, r_]
            u1 = Tw[1, r_]
            u2 = Tom[r_]
            for c in range(r_, n):
                if c <= k or (c >= N and c < off):
                    M[r_, c] += u0 * V[0, c] + u1 * V[1, c] + u2 * V[2, c]
            for j in range(mk):
                M[r_, off + j] += u0 * Mz[0, 3 + j] + u1 * Mz[1, 3 + j] + u2 * Mz[2, 3 + j]
        for i in range(mk):
            for j in range(i, mk):
                M[off + i, off + j] += Mz[3 + i, 3 + j]
        # generalised forces in link variables
        Jw0 = -w1
        Jw1 = w0
        sq0 = 0.0
        sq1 = 0.0
        for i in range(mk):
            sq0 += SN[0, i] * qd[i]
            sq1 += SN[1, i] * qd[i]
        h0 = om * mass * Jw0 - om * om * f0 - 2.0 * om * sq1
        h1 = om * mass * Jw1 - om * om * f1 + 2.0 * om * sq0
        h2 = om * (w0 * f0 + w1 * f1)
        for i in range(mk):
            h2 += 2.0 * om * (g1[i] + Mq[i]) * qd[i]
        force[0] = -(Mz[0, 0] * aw0 + Mz[0, 1] * aw1 + h0)
        force[1] = -(Mz[1, 0] * aw0 + Mz[1, 1] * aw1 + h1)
        force[2] = -(Mz[2, 0] * aw0 + Mz[2, 1] * aw1 + h2)
        for i in range(mk):
            hi = om * (SN[0, i] * Jw0 + SN[1, i] * Jw1) - om * om * (g1[i] + Mq[i])
            el = 0.0
            for j in range(mk):
                hi += 2.0 * om * Y[i, j] * qd[j]
                el += (K[i, j] + om * om * KG[i, j]) * q[j] + D[i, j] * qd[j]
            force[3 + i] = -(SN[0, i] * aw0 + SN[1, i] * aw1 + hi) - el
        if has_g:
            c = np.cos(phi)
            s = np.sin(phi)
            gb0 = c * gravity[0] + s * gravity[1]
            gb1 = -s * gravity[0] + c * gravity[1]
            force[0] += mass * gb0
            force[1] += mass * gb1
            force[2] += f0 * gb1 - f1 * gb0
            for i in range(mk):
                force[3 + i] += SN[0, i] * gb0 + SN[1, i] * gb1
        for c in range(n):
            if c <= k or (c >= N and c < off):
                f[c] += Tw[0, c] * force[0] + Tw[1, c] * force[1] + Tom[c] * force[2]
        for i in range(mk):
            f[off + i] += force[3 + i]
        if k + 1 == N:
            break
        # carry the frame to the deformed tip of link k
        N_tip = arm.N_tip[k]
        c_tip = arm.c_tip[k]
        p0 = arm.length_m[k]
        p1 = 0.0
        v0 = 0.0
        v1 = 0.0
        cq = 0.0
        cqd = 0.0
        for i in range(mk):
            p0 += N_tip[0, i] * q[i]
            p1 += N_tip[1, i] * q[i]
            v0 += N_tip[0, i] * qd[i]
            v1 += N_tip[1, i] * qd[i]
            cq += c_tip[i] * q[i]
            cqd += c_tip[i] * qd[i]
        Jp0 = -p1
        Jp1 = p0
        s0 = w0 + om * Jp0 + v0
        s1 = w1 + om * Jp1 + v1
        for c in range(n):
            Ts[0, c] = Tw[0, c] + Jp0 * Tom[c]
            Ts[1, c] = Tw[1, c] + Jp1 * Tom[c]
        for i in range(mk):
            Ts[0, off + i] += N_tip[0, i]
            Ts[1, off + i] += N_tip[1, i]
        alpha = cq + theta[k + 1]
        alpha_dot = cqd + theta_dot[k + 1]
        ca = np.cos(alpha)
        sa = np.sin(alpha)
        # R(-alpha) = [[ca, sa], [-sa, ca]]
        u0 = aw0 - om * v1 + alpha_dot * s1
        u1 = aw1 + om * v0 - alpha_dot * s0
        aw0 = ca * u0 + sa * u1
        aw1 = -sa * u0 + ca * u1
        w0n = ca * s0 + sa * s1
        w1n = -sa * s0 + ca * s1
        w0 = w0n
        w1 = w1n
        for c in range(n):
            t0 = Ts[0, c]
            t1 = Ts[1, c]
            Tw[0, c] = ca * t0 + sa * t1
            Tw[1, c] = -sa * t0 + ca * t1
        for i in range(mk):
            Tom[off + i] += c_tip[i]
        om += cqd
        phi += cq
    for r_ in range(n):
        for c in range(r_):
            M[r_, c] = M[c, r_]


@njit(cache=True, inline="always")     # compiled inside its callers: one level less (compile time)
def prescribed_rates(arm, work, x, theta, theta_dot, theta_ddot, out):
    """d/dt [eta, eta_dot] for prescribed joints, into ``out`` (the modal accelerations are its second half)."""
    N = arm.length_m.shape[0]
    nm = x.shape[0] // 2
    eom(arm, theta, x[:nm], theta_dot, x[nm:], work)
    M = work.M
    f = work.f
    ws = work.scratch
    rhs = ws[ws.shape[0] - nm:]
    for i in range(nm):
        s = f[N + i]
        for j in range(N):
            s -= M[N + i, j] * theta_ddot[j]
        rhs[i] = s
    for i in range(nm):
        out[i] = x[nm + i]
    chol_solve(M, rhs, N, N + nm, ws, out[nm:])


@njit(cache=True, inline="always")     # compiled inside its callers: one level less (compile time)
def prescribed_joint_torques(arm, work, x, theta, theta_dot, theta_ddot, out):
    """Joint torques that enforce the prescribed motion at state x (``out`` receives the state rates)."""
    N = arm.length_m.shape[0]
    nm = x.shape[0] // 2
    prescribed_rates(arm, work, x, theta, theta_dot, theta_ddot, out)
    M = work.M
    f = work.f
    eta_ddot = out[nm:]
    tau = np.empty(N, dtype=f.dtype)
    for j in range(N):
        s = -f[j]
        for c in range(N):
            s += M[j, c] * theta_ddot[c]
        for i in range(nm):
            s += M[j, N + i] * eta_ddot[i]
        tau[j] = s
    return tau


@njit(cache=True, inline="always")     # compiled inside its callers: one level less (compile time)
def torque_rates(arm, work, x, tau, out):
    """d/dt [theta, eta, theta_dot, eta_dot] for given joint torques."""
    N = arm.length_m.shape[0]
    n = work.M.shape[0]
    eom(arm, x[:N], x[N:n], x[n:n + N], x[n + N:], work)
    f = work.f
    for j in range(N):
        f[j] += tau[j]
    for i in range(n):
        out[i] = x[n + i]
    chol_solve(work.M, f, 0, n, work.scratch, out[n:])


@njit(cache=True)
def _stage(arm, work, drive, prescribed, x, a, out):
    """State rates at drive sample ``a``: prescribed joint motion, or given joint torques."""
    if prescribed:
        prescribed_rates(arm, work, x, drive.theta[a], drive.theta_dot[a], drive.theta_ddot[a], out)
    else:
        torque_rates(arm, work, x, drive.tau[a], out)


@njit(cache=True)
def _n_speeds(arm, prescribed, n_states):
    """Generalised speeds n = N + n_modes of a state of ``n_states`` entries."""
    return arm.length_m.shape[0] + n_states // 2 if prescribed else n_states // 2


@njit(cache=True)
def _stage_forces(arm, work, drive, prescribed, x, a, out):
    """The generalised forces on the integrated coordinates at drive sample ``a``, into ``out[:m]``, and their
    mass matrix in ``work.M`` (rows and columns ``lo:lo + m``): ``M y_dot = out`` is what :func:`_stage`
    solves (prescribed joints: ``f_modal - M_modal,joint theta_ddot``; free joints: ``f + [tau, 0]``)."""
    N = arm.length_m.shape[0]
    M = work.M
    f = work.f
    if prescribed:
        nm = x.shape[0] // 2
        eom(arm, drive.theta[a], x[:nm], drive.theta_dot[a], x[nm:], work)
        thdd = drive.theta_ddot[a]
        for i in range(nm):
            acc = f[N + i]
            for j in range(N):
                acc -= M[N + i, j] * thdd[j]
            out[i] = acc
    else:
        n = M.shape[0]
        eom(arm, x[:N], x[N:n], x[n:n + N], x[n + N:], work)
        tau = drive.tau[a]
        for i in range(n):
            out[i] = f[i] + (tau[i] if i < N else 0.0)


@njit(cache=True)
def _drive_torques(arm, work, drive, x, a, out):
    """:func:`prescribed_joint_torques` at drive sample ``a``."""
    return prescribed_joint_torques(arm, work, x, drive.theta[a], drive.theta_dot[a], drive.theta_ddot[a], out)


# the shared integrators (om_flexarm.model.integrators) take ArmInvariants with these equations
integrators.register(ArmInvariants, _stage, _stage_forces, _drive_torques)


def new_workspace(arm, n) -> Workspace:
    """:func:`workspace` made in Python (the same arrays): a run that only integrates compiles no function for
    it."""
    dt = arm.m.dtype     # float64, or complex128 for a complex step (om_flexarm.model.sensitivity)
    size = getattr(workspace_size, "py_func", workspace_size)(n, arm.SN.shape[2])
    return Workspace(np.zeros((n, n), dtype=dt), np.zeros(n, dtype=dt), np.zeros(size, dtype=dt))


def integrator_workspace(arm, prescribed: bool, n_states: int) -> Workspace:
    """The :class:`Workspace` of the shared integrators (:mod:`om_flexarm.model.integrators`: ``rk4``,
    ``trapezoidal``, ``dirk``, which take the model and its workspace first) for states of ``n_states`` entries:
    prescribed joints (state [eta, eta_dot]) or free ones (state [theta, eta, theta_dot, eta_dot]).  Made in
    Python (:func:`new_workspace`): nothing is compiled for it."""
    n_speeds = getattr(_n_speeds, "py_func", _n_speeds)      # plain arithmetic on the shapes
    return new_workspace(arm, int(n_speeds(arm, bool(prescribed), int(n_states))))


@njit(cache=True)
def prescribed_torques(arm, drive, states):
    """Joint torques along a prescribed-motion solution; ``drive`` holds one row per row of ``states``."""
    N = arm.length_m.shape[0]
    work = workspace(arm, _n_speeds(arm, True, states.shape[1]))
    out = np.zeros(states.shape[1], dtype=states.dtype)
    tau = np.zeros((states.shape[0], N), dtype=states.dtype)
    for i in range(states.shape[0]):
        tau[i] = prescribed_joint_torques(arm, work, states[i], drive.theta[i], drive.theta_dot[i],
                                          drive.theta_ddot[i], out)
    return tau


@njit(cache=True)
def rigid_torque_series(arm, drive):
    """Rigid-arm inverse-dynamics torques (modal coordinates held at zero) at each sample of ``drive``."""
    N = arm.length_m.shape[0]
    n_modes = 0
    for k in range(N):
        n_modes += arm.n_modes[k]
    work = workspace(arm, N + n_modes)
    M = work.M
    f = work.f
    zero = np.zeros(n_modes, dtype=arm.m.dtype)
    theta_ddot = drive.theta_ddot
    tau = np.zeros((theta_ddot.shape[0], N), dtype=arm.m.dtype)
    for i in range(theta_ddot.shape[0]):
        eom(arm, drive.theta[i], zero, drive.theta_dot[i], zero, work)
        for j in range(N):
            s = -f[j]
            for c in range(N):
                s += M[j, c] * theta_ddot[i, c]
            tau[i, j] = s
    return tau
