"""Compiled right-hand side and fixed-step integrator (numba), the fast path of :mod:`om_flexarm.simulate`.

The equations are exactly those of :meth:`om_flexarm.dynamics.ArmDynamics.mass_and_forces` (the pure
numpy reference; the tests check that both give the same numbers), written as scalar loops over the
small per-design invariants so that numba compiles them to allocation-light machine code.  The
prescribed joint motion does not depend on the state, so it is evaluated for every Runge-Kutta stage time
up front, vectorised, and the whole integration then runs inside one compiled call.

Without numba the same functions run as plain Python (slow but identical); ``OM_FLEXARM_NO_NUMBA=1``
forces that, which is how the tests compare the two.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

try:
    if os.environ.get("OM_FLEXARM_NO_NUMBA"):
        raise ImportError
    from numba import njit
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover - exercised with OM_FLEXARM_NO_NUMBA=1
    HAVE_NUMBA = False

    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda f: f


@dataclass(frozen=True)
class PackedArm:
    """Invariants of all links in padded arrays (link index first), as the kernel wants them."""

    L: np.ndarray
    mass: np.ndarray
    sx: np.ndarray
    I0J: np.ndarray
    SN: np.ndarray
    g1: np.ndarray
    gJr: np.ndarray
    Mee: np.ndarray
    MNN: np.ndarray
    Y: np.ndarray
    Ntip: np.ndarray
    ctip: np.ndarray
    K: np.ndarray
    D: np.ndarray
    KG: np.ndarray
    msize: np.ndarray
    offset: np.ndarray
    gravity: np.ndarray

    def arrays(self):
        return (self.L, self.mass, self.sx, self.I0J, self.SN, self.g1, self.gJr, self.Mee, self.MNN, self.Y,
                self.Ntip, self.ctip, self.K, self.D, self.KG, self.msize, self.offset, self.gravity)


def pack(dyn) -> PackedArm:
    """Pack the invariants of an :class:`~om_flexarm.dynamics.ArmDynamics`."""
    links = dyn.links
    N = len(links)
    mm = max(1, max(inv.n_modes for inv in links))

    def pad(get, shape):
        out = np.zeros((N,) + shape)
        for k, inv in enumerate(links):
            a = np.asarray(get(inv), dtype=float)
            out[(k,) + tuple(slice(0, s) for s in a.shape)] = a
        return out

    return PackedArm(
        L=np.array([inv.length_m for inv in links]), mass=np.array([inv.m for inv in links]),
        sx=np.array([inv.sx for inv in links]), I0J=np.array([inv.I0 + inv.J_rot for inv in links]),
        SN=pad(lambda i: i.SN, (2, mm)), g1=pad(lambda i: i.g1, (mm,)), gJr=pad(lambda i: i.gJ + i.r_psi, (mm,)),
        Mee=pad(lambda i: i.MNN + i.R_psi, (mm, mm)), MNN=pad(lambda i: i.MNN, (mm, mm)),
        Y=pad(lambda i: i.Y, (mm, mm)), Ntip=pad(lambda i: i.N_tip, (2, mm)), ctip=pad(lambda i: i.c_tip, (mm,)),
        K=pad(lambda i: i.K, (mm, mm)), D=pad(lambda i: i.D, (mm, mm)), KG=pad(lambda i: i.KG, (mm, mm)),
        msize=np.array([inv.n_modes for inv in links], dtype=np.int64),
        offset=np.array([sl.start for sl in dyn.eta_slices], dtype=np.int64),
        gravity=np.asarray(dyn.gravity, dtype=float))


@njit(cache=True)
def workspace_size(n, mm):
    """Scratch floats needed by :func:`eom`, :func:`chol_solve` and the rate functions."""
    return max(8 * n + (3 + mm) ** 2 + 4 * mm + 3, n * n) + n


@njit(cache=True)
def eom(theta, eta, thd, etad, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG, msize, offset,
        gravity, M, f, ws):
    """Fill M (n, n) and f (n) so that M y_dot = f + [tau, 0]; eta/etad are the stacked modal vectors.

    ``ws`` is scratch space of at least :func:`workspace_size` floats (no allocation per call).
    """
    N = L.shape[0]
    n = M.shape[0]
    mm = SN.shape[2]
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
        mk = msize[k]
        off = offset[k]
        e0 = off - N
        for i in range(mk):
            q[i] = eta[e0 + i]
            qd[i] = etad[e0 + i]
        Tom[k] += 1.0
        om += thd[k]
        phi += theta[k]
        # polynomials in q
        f0 = sx[k]
        f1 = 0.0
        Iom = I0J[k]
        for i in range(mk):
            f0 += SN[k, 0, i] * q[i]
            f1 += SN[k, 1, i] * q[i]
            s = 0.0
            for j in range(mk):
                s += MNN[k, i, j] * q[j]
            Mq[i] = s
            Iom += 2.0 * g1[k, i] * q[i] + q[i] * s
        # Mz
        Mz[0, 0] = mass[k]
        Mz[0, 1] = 0.0
        Mz[1, 0] = 0.0
        Mz[1, 1] = mass[k]
        Mz[0, 2] = -f1
        Mz[2, 0] = -f1
        Mz[1, 2] = f0
        Mz[2, 1] = f0
        Mz[2, 2] = Iom
        for i in range(mk):
            Mz[0, 3 + i] = SN[k, 0, i]
            Mz[3 + i, 0] = SN[k, 0, i]
            Mz[1, 3 + i] = SN[k, 1, i]
            Mz[3 + i, 1] = SN[k, 1, i]
            r = gJr[k, i]
            for j in range(mk):
                r += Y[k, i, j] * q[j]
                Mz[3 + i, 3 + j] = Mee[k, i, j]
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
            sq0 += SN[k, 0, i] * qd[i]
            sq1 += SN[k, 1, i] * qd[i]
        h0 = om * mass[k] * Jw0 - om * om * f0 - 2.0 * om * sq1
        h1 = om * mass[k] * Jw1 - om * om * f1 + 2.0 * om * sq0
        h2 = om * (w0 * f0 + w1 * f1)
        for i in range(mk):
            h2 += 2.0 * om * (g1[k, i] + Mq[i]) * qd[i]
        force[0] = -(Mz[0, 0] * aw0 + Mz[0, 1] * aw1 + h0)
        force[1] = -(Mz[1, 0] * aw0 + Mz[1, 1] * aw1 + h1)
        force[2] = -(Mz[2, 0] * aw0 + Mz[2, 1] * aw1 + h2)
        for i in range(mk):
            hi = om * (SN[k, 0, i] * Jw0 + SN[k, 1, i] * Jw1) - om * om * (g1[k, i] + Mq[i])
            el = 0.0
            for j in range(mk):
                hi += 2.0 * om * Y[k, i, j] * qd[j]
                el += (K[k, i, j] + om * om * KG[k, i, j]) * q[j] + D[k, i, j] * qd[j]
            force[3 + i] = -(SN[k, 0, i] * aw0 + SN[k, 1, i] * aw1 + hi) - el
        if has_g:
            c = np.cos(phi)
            s = np.sin(phi)
            gb0 = c * gravity[0] + s * gravity[1]
            gb1 = -s * gravity[0] + c * gravity[1]
            force[0] += mass[k] * gb0
            force[1] += mass[k] * gb1
            force[2] += f0 * gb1 - f1 * gb0
            for i in range(mk):
                force[3 + i] += SN[k, 0, i] * gb0 + SN[k, 1, i] * gb1
        for c in range(n):
            if c <= k or (c >= N and c < off):
                f[c] += Tw[0, c] * force[0] + Tw[1, c] * force[1] + Tom[c] * force[2]
        for i in range(mk):
            f[off + i] += force[3 + i]
        if k + 1 == N:
            break
        # carry the frame to the deformed tip of link k
        p0 = L[k]
        p1 = 0.0
        v0 = 0.0
        v1 = 0.0
        cq = 0.0
        cqd = 0.0
        for i in range(mk):
            p0 += Ntip[k, 0, i] * q[i]
            p1 += Ntip[k, 1, i] * q[i]
            v0 += Ntip[k, 0, i] * qd[i]
            v1 += Ntip[k, 1, i] * qd[i]
            cq += ctip[k, i] * q[i]
            cqd += ctip[k, i] * qd[i]
        Jp0 = -p1
        Jp1 = p0
        s0 = w0 + om * Jp0 + v0
        s1 = w1 + om * Jp1 + v1
        for c in range(n):
            Ts[0, c] = Tw[0, c] + Jp0 * Tom[c]
            Ts[1, c] = Tw[1, c] + Jp1 * Tom[c]
        for i in range(mk):
            Ts[0, off + i] += Ntip[k, 0, i]
            Ts[1, off + i] += Ntip[k, 1, i]
        alpha = cq + theta[k + 1]
        alpha_dot = cqd + thd[k + 1]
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
            Tom[off + i] += ctip[k, i]
        om += cqd
        phi += cq
    for r_ in range(n):
        for c in range(r_):
            M[r_, c] = M[c, r_]


@njit(cache=True)
def chol_solve(A, b, lo, hi, ws, x):
    """Solve A[lo:hi, lo:hi] x = b into ``x`` for symmetric positive definite A (small, dense), by LDL^T.

    ``ws`` holds at least (hi - lo)^2 floats; x is NaN where A is not positive definite.
    """
    m = hi - lo
    # ws[i * m + j] (j < i) holds L[i, j]; ws[i * m + i] holds D[i]
    for i in range(m):
        for j in range(i):
            s = A[lo + i, lo + j]
            for p in range(j):
                s -= ws[i * m + p] * ws[j * m + p] * ws[p * m + p]
            ws[i * m + j] = s / ws[j * m + j]
        d = A[lo + i, lo + i]
        for p in range(i):
            d -= ws[i * m + p] * ws[i * m + p] * ws[p * m + p]
        if not d > 0.0:
            for r in range(m):
                x[r] = np.nan
            return
        ws[i * m + i] = d
    for i in range(m):
        s = b[i]
        for p in range(i):
            s -= ws[i * m + p] * x[p]
        x[i] = s
    for i in range(m - 1, -1, -1):
        s = x[i] / ws[i * m + i]
        for p in range(i + 1, m):
            s -= ws[p * m + i] * x[p]
        x[i] = s


@njit(cache=True)
def prescribed_rates(x, th, thd, thdd, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG, msize,
                     offset, gravity, M, f, ws, out):
    """d/dt [eta, eta_dot] for prescribed joints, into ``out`` (the modal accelerations are its second half)."""
    N = L.shape[0]
    nm = x.shape[0] // 2
    eom(th, x[:nm], thd, x[nm:], L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG, msize, offset,
        gravity, M, f, ws)
    rhs = ws[ws.shape[0] - nm:]
    for i in range(nm):
        s = f[N + i]
        for j in range(N):
            s -= M[N + i, j] * thdd[j]
        rhs[i] = s
    for i in range(nm):
        out[i] = x[nm + i]
    chol_solve(M, rhs, N, N + nm, ws, out[nm:])


@njit(cache=True)
def prescribed_joint_torques(x, th, thd, thdd, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG,
                             msize, offset, gravity, M, f, ws, out):
    """Joint torques that enforce the prescribed motion at state x."""
    N = L.shape[0]
    nm = x.shape[0] // 2
    prescribed_rates(x, th, thd, thdd, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG,
                     msize, offset, gravity, M, f, ws, out)
    acc = out[nm:]
    tau = np.empty(N)
    for j in range(N):
        s = -f[j]
        for c in range(N):
            s += M[j, c] * thdd[c]
        for i in range(nm):
            s += M[j, N + i] * acc[i]
        tau[j] = s
    return tau


@njit(cache=True)
def torque_rates(x, tau, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG, msize, offset,
                 gravity, M, f, ws, out):
    """d/dt [theta, eta, theta_dot, eta_dot] for given joint torques."""
    N = L.shape[0]
    n = M.shape[0]
    eom(x[:N], x[N:n], x[n:n + N], x[n + N:], L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG,
        msize, offset, gravity, M, f, ws)
    for j in range(N):
        f[j] += tau[j]
    for i in range(n):
        out[i] = x[n + i]
    chol_solve(M, f, 0, n, ws, out[n:])


@njit(cache=True)
def _stage(prescribed, x, a, TH, THD, THDD, TAU, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG,
           msize, offset, gravity, M, f, ws, out):
    """State rates at half-step sample ``a``: prescribed joint motion, or given joint torques."""
    if prescribed:
        prescribed_rates(x, TH[a], THD[a], THDD[a], L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D,
                         KG, msize, offset, gravity, M, f, ws, out)
    else:
        torque_rates(x, TAU[a], L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG, msize, offset,
                     gravity, M, f, ws, out)


@njit(cache=True)
def rk4(prescribed, x0, h, sub, n_out, TH, THD, THDD, TAU, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip,
        K, D, KG, msize, offset, gravity):
    """Classical RK4, ``sub`` steps of size h per output interval.

    The drive is sampled at every half step: joint motion TH, THD, THDD (prescribed, state [eta, eta_dot])
    or joint torques TAU (state [theta, eta, theta_dot, eta_dot]).
    """
    N = L.shape[0]
    ns = x0.shape[0]
    n = N + ns // 2 if prescribed else ns // 2
    M = np.zeros((n, n))
    f = np.zeros(n)
    ws = np.zeros(workspace_size(n, SN.shape[2]))
    out = np.zeros((n_out, ns))
    x = x0.copy()
    out[0] = x
    k1 = np.zeros(ns)
    k2 = np.zeros(ns)
    k3 = np.zeros(ns)
    k4 = np.zeros(ns)
    xs = np.zeros(ns)
    step = 0
    for i in range(1, n_out):
        for j in range(sub):
            a = 2 * step
            _stage(prescribed, x, a, TH, THD, THDD, TAU, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K,
                   D, KG, msize, offset, gravity, M, f, ws, k1)
            for c in range(ns):
                xs[c] = x[c] + 0.5 * h * k1[c]
            _stage(prescribed, xs, a + 1, TH, THD, THDD, TAU, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip,
                   K, D, KG, msize, offset, gravity, M, f, ws, k2)
            for c in range(ns):
                xs[c] = x[c] + 0.5 * h * k2[c]
            _stage(prescribed, xs, a + 1, TH, THD, THDD, TAU, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip,
                   K, D, KG, msize, offset, gravity, M, f, ws, k3)
            for c in range(ns):
                xs[c] = x[c] + h * k3[c]
            _stage(prescribed, xs, a + 2, TH, THD, THDD, TAU, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip,
                   K, D, KG, msize, offset, gravity, M, f, ws, k4)
            for c in range(ns):
                x[c] += h / 6.0 * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c])
            step += 1
        out[i] = x
    return out


@njit(cache=True)
def trapezoidal(prescribed, x0, h, sub, n_out, TH, THD, THDD, TAU, Ksys, Dsys, n_iter, L, mass, sx, I0J, SN, g1,
                gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG, msize, offset, gravity):
    """Implicit trapezoidal rule, ``sub`` steps of size h per output interval, drive sampled at every step.

    Each step solves x1 = x0 + h/2 (f(x0) + f(x1)), x = [q, q_dot], by ``n_iter`` Newton iterations whose
    matrix keeps the stiff linear part exactly: with a = h/2, the correction of the rates solves
    (M + a D + a^2 K) dv = M G_v - a K G_q, M the current mass matrix of the free coordinates (from the
    last evaluation of f) and Ksys, Dsys their stiffness and damping; dq = G_q + a dv.  A fixed amount of
    work per step (no convergence test) keeps the response smooth in the design; A-stable and without
    numerical damping, so the stiff axial modes stay bounded at any step.
    """
    N = L.shape[0]
    ns = x0.shape[0]
    m = ns // 2
    n = N + m if prescribed else m
    lo = N if prescribed else 0
    M = np.zeros((n, n))
    f = np.zeros(n)
    ws = np.zeros(workspace_size(n, SN.shape[2]))
    S = np.zeros((m, m))
    wsS = np.zeros(m * m)
    out = np.zeros((n_out, ns))
    x = x0.copy()
    out[0] = x
    f0 = np.zeros(ns)
    f1 = np.zeros(ns)
    x1 = np.zeros(ns)
    G = np.zeros(ns)
    b = np.zeros(m)
    dv = np.zeros(m)
    a = 0.5 * h
    step = 0
    _stage(prescribed, x, 0, TH, THD, THDD, TAU, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG,
           msize, offset, gravity, M, f, ws, f0)
    for i in range(1, n_out):
        for j in range(sub):
            for c in range(ns):
                x1[c] = x[c] + h * f0[c]
            for it in range(n_iter):
                _stage(prescribed, x1, step + 1, TH, THD, THDD, TAU, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip,
                       ctip, K, D, KG, msize, offset, gravity, M, f, ws, f1)
                for c in range(ns):
                    G[c] = x1[c] - x[c] - a * (f0[c] + f1[c])
                for r in range(m):
                    s = 0.0
                    for c in range(m):
                        S[r, c] = M[lo + r, lo + c] + a * Dsys[r, c] + a * a * Ksys[r, c]
                        s += M[lo + r, lo + c] * G[m + c] - a * Ksys[r, c] * G[c]
                    b[r] = s
                chol_solve(S, b, 0, m, wsS, dv)
                for c in range(m):
                    x1[m + c] -= dv[c]
                    x1[c] -= G[c] + a * dv[c]
            for c in range(ns):
                x[c] = x1[c]
            _stage(prescribed, x, step + 1, TH, THD, THDD, TAU, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip,
                   ctip, K, D, KG, msize, offset, gravity, M, f, ws, f0)
            step += 1
        out[i] = x
    return out


@njit(cache=True)
def prescribed_torques(states, TH, THD, THDD, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG,
                       msize, offset, gravity):
    """Joint torques along a prescribed-motion solution (one row per output time)."""
    N = L.shape[0]
    n = N + states.shape[1] // 2
    M = np.zeros((n, n))
    f = np.zeros(n)
    ws = np.zeros(workspace_size(n, SN.shape[2]))
    out = np.zeros(states.shape[1])
    tau = np.zeros((states.shape[0], N))
    for i in range(states.shape[0]):
        tau[i] = prescribed_joint_torques(states[i], TH[i], THD[i], THDD[i], L, mass, sx, I0J, SN, g1, gJr, Mee,
                                          MNN, Y, Ntip, ctip, K, D, KG, msize, offset, gravity, M, f, ws, out)
    return tau


@njit(cache=True)
def rigid_torque_series(TH, THD, THDD, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG, msize,
                        offset, gravity, n_modes):
    """Rigid-arm inverse-dynamics torques (modal coordinates held at zero) at each row of TH."""
    N = L.shape[0]
    n = N + n_modes
    M = np.zeros((n, n))
    f = np.zeros(n)
    ws = np.zeros(workspace_size(n, SN.shape[2]))
    zero = np.zeros(n_modes)
    tau = np.zeros((TH.shape[0], N))
    for i in range(TH.shape[0]):
        eom(TH[i], zero, THD[i], zero, L, mass, sx, I0J, SN, g1, gJr, Mee, MNN, Y, Ntip, ctip, K, D, KG, msize,
            offset, gravity, M, f, ws)
        for j in range(N):
            s = -f[j]
            for c in range(N):
                s += M[j, c] * THDD[i, c]
            tau[i, j] = s
    return tau
