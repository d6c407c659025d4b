"""The tangent of the compiled kernel: its equations of motion and fixed-step integrators differentiated
along P design directions at once (forward mode, numba).

:func:`eom_tangent` is :func:`om_flexarm.model.kernel.eom` with every quantity ``v`` accompanied by its
derivatives ``dv[..., p]`` along the design directions ``p = 0..P-1`` (the lane axis is last, so that the lane
loops are contiguous).  The directions enter through the derivatives of the invariants (``darm``: an
:class:`~om_flexarm.model.kernel.ArmInvariants` whose float fields carry a trailing lane axis) and of the
state.  :func:`rk4_tangent` and :func:`trapezoidal_tangent` differentiate the integrators step by step,
stage by stage and Newton iteration by Newton iteration, so their output is the exact derivative of what
:func:`~om_flexarm.model.integrators.rk4` and :func:`~om_flexarm.model.integrators.trapezoidal` compute.  Every lane
shares one evaluation of the real quantities, which is what makes this cheaper than one complex-step run
per direction (:mod:`om_flexarm.model.sensitivity` checks the two against each other).

Prescribed joint motion only (the joint angles do not depend on the design); torque driving takes the
complex-step path.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .kernel import ArmInvariants, _n_speeds, chol_solve, njit, workspace


class TangentWorkspace(NamedTuple):
    """The lanes' counterparts of :class:`~om_flexarm.model.kernel.Workspace` and of eom's scratch."""

    dM: np.ndarray       # (n, n, P)
    df: np.ndarray       # (n, P)
    dTw: np.ndarray      # (2, n, P)
    dTom: np.ndarray     # (n, P)
    dTs: np.ndarray      # (2, n, P)
    dV: np.ndarray       # (3, n, P)
    dMz: np.ndarray      # (3 + mm, 3 + mm, P)
    dforce: np.ndarray   # (3 + mm, P)
    dq: np.ndarray       # (mm, P)
    dqd: np.ndarray      # (mm, P)
    dMq: np.ndarray      # (mm, P)
    s: np.ndarray        # (32, P) scalar tangents
    rhs: np.ndarray      # (n, P)


@njit(cache=True)
def tangent_workspace(arm, n, P):
    mm = arm.SN.shape[2]
    return TangentWorkspace(np.zeros((n, n, P)), np.zeros((n, P)), np.zeros((2, n, P)), np.zeros((n, P)),
                            np.zeros((2, n, P)), np.zeros((3, n, P)), np.zeros((3 + mm, 3 + mm, P)),
                            np.zeros((3 + mm, P)), np.zeros((mm, P)), np.zeros((mm, P)), np.zeros((mm, P)),
                            np.zeros((32, P)), np.zeros((n, P)))


@njit(cache=True, inline='always')
def _lane_workspace(arm, darm, n, P):
    """The integrators' :func:`tangent_workspace` for the lanes ``darm`` (the spatial kind binds its own, which
    reads the lanes' sparsity)."""
    return tangent_workspace(arm, n, P)


# slots of TangentWorkspace.s
_W0, _W1, _AW0, _AW1, _OM, _PHI, _F0, _F1, _IOM, _SQ0, _SQ1, _H0, _H1, _H2, _P0, _P1, _V0, _V1, _CQ, _CQD, \
    _S0, _S1, _U0, _U1, _GB0, _GB1, _R, _HI, _EL, _T = range(30)


@njit(cache=True, inline='always')
def eom_tangent(arm, darm, theta, eta, deta, theta_dot, eta_dot, deta_dot, work, tw):
    """:func:`~om_flexarm.model.kernel.eom` (into ``work``) and its derivatives along the lanes (into ``tw.dM``,
    ``tw.df``); ``deta``, ``deta_dot``: (n_modes, P); the joint motion is prescribed (no derivative)."""
    M = work.M
    f = work.f
    ws = work.scratch
    N = arm.length_m.shape[0]
    n = M.shape[0]
    mm = arm.SN.shape[2]
    P = tw.s.shape[1]
    gravity = arm.gravity
    dM, df, dTw, dTom, dTs, dV, dMz, dforce = tw.dM, tw.df, tw.dTw, tw.dTom, tw.dTs, tw.dV, tw.dMz, tw.dforce
    dq, dqd, dMq, s_ = tw.dq, tw.dqd, tw.dMq, tw.s
    for i in range(n):
        f[i] = 0.0
        for p in range(P):
            df[i, p] = 0.0
        for j in range(n):
            M[i, j] = 0.0
            for p in range(P):
                dM[i, j, p] = 0.0
    pp = 0
    Tw = ws[pp:pp + 2 * n].reshape((2, n))
    pp += 2 * n
    Tom = ws[pp:pp + n]
    pp += n
    Ts = ws[pp:pp + 2 * n].reshape((2, n))
    pp += 2 * n
    V = ws[pp:pp + 3 * n].reshape((3, n))
    pp += 3 * n
    Mz = ws[pp:pp + (3 + mm) ** 2].reshape((3 + mm, 3 + mm))
    pp += (3 + mm) ** 2
    force = ws[pp:pp + 3 + mm]
    pp += 3 + mm
    q = ws[pp:pp + mm]
    pp += mm
    qd = ws[pp:pp + mm]
    pp += mm
    Mq = ws[pp:pp + mm]
    for i in range(n):
        Tw[0, i] = 0.0
        Tw[1, i] = 0.0
        Tom[i] = 0.0
        for p in range(P):
            dTw[0, i, p] = 0.0
            dTw[1, i, p] = 0.0
            dTom[i, p] = 0.0
    for slot in (_W0, _W1, _AW0, _AW1, _OM, _PHI):
        for p in range(P):
            s_[slot, p] = 0.0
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
        dSN = darm.SN[k]
        g1 = arm.g1[k]
        dg1 = darm.g1[k]
        MNN = arm.MNN[k]
        dMNN = darm.MNN[k]
        Y = arm.Y[k]
        dY = darm.Y[k]
        K = arm.K[k]
        dK = darm.K[k]
        KG = arm.KG[k]
        dKG = darm.KG[k]
        D = arm.D[k]
        dD = darm.D[k]
        mass = arm.m[k]
        dmass = darm.m[k]
        for i in range(mk):
            q[i] = eta[e0 + i]
            qd[i] = eta_dot[e0 + i]
            for p in range(P):
                dq[i, p] = deta[e0 + i, p]
                dqd[i, p] = deta_dot[e0 + i, p]
        Tom[k] += 1.0
        om += theta_dot[k]
        phi += theta[k]
        f0 = arm.sx[k]
        f1 = 0.0
        Iom = arm.I0[k] + arm.J_rot[k]
        for p in range(P):
            s_[_F0, p] = darm.sx[k, p]
            s_[_F1, p] = 0.0
            s_[_IOM, p] = darm.I0[k, p] + darm.J_rot[k, p]
        for i in range(mk):
            f0 += SN[0, i] * q[i]
            f1 += SN[1, i] * q[i]
            s = 0.0
            for j in range(mk):
                s += MNN[i, j] * q[j]
            Mq[i] = s
            Iom += 2.0 * g1[i] * q[i] + q[i] * s
            # the real values of the lane loops in scalars: the loops' stores cannot alias them
            qi = q[i]
            sn0 = SN[0, i]
            sn1 = SN[1, i]
            g1i = g1[i]
            for p in range(P):
                s_[_F0, p] += dSN[0, i, p] * qi + sn0 * dq[i, p]
                s_[_F1, p] += dSN[1, i, p] * qi + sn1 * dq[i, p]
                ds = 0.0
                for j in range(mk):
                    ds += dMNN[i, j, p] * q[j] + MNN[i, j] * dq[j, p]
                dMq[i, p] = ds
                s_[_IOM, p] += 2.0 * (dg1[i, p] * qi + g1i * dq[i, p]) + dq[i, p] * s + qi * ds
        # Mz and its lanes
        Mz[0, 0] = mass
        Mz[0, 1] = 0.0
        Mz[1, 0] = 0.0
        Mz[1, 1] = mass
        Mz[0, 2] = -f1
        Mz[2, 0] = -f1
        Mz[1, 2] = f0
        Mz[2, 1] = f0
        Mz[2, 2] = Iom
        for p in range(P):
            dMz[0, 0, p] = dmass[p]
            dMz[0, 1, p] = 0.0
            dMz[1, 0, p] = 0.0
            dMz[1, 1, p] = dmass[p]
            dMz[0, 2, p] = -s_[_F1, p]
            dMz[2, 0, p] = -s_[_F1, p]
            dMz[1, 2, p] = s_[_F0, p]
            dMz[2, 1, p] = s_[_F0, p]
            dMz[2, 2, p] = s_[_IOM, p]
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
            for p in range(P):
                dMz[0, 3 + i, p] = dSN[0, i, p]
                dMz[3 + i, 0, p] = dSN[0, i, p]
                dMz[1, 3 + i, p] = dSN[1, i, p]
                dMz[3 + i, 1, p] = dSN[1, i, p]
                dr = darm.gJ[k, i, p] + darm.r_psi[k, i, p]
                for j in range(mk):
                    dr += dY[i, j, p] * q[j] + Y[i, j] * dq[j, p]
                    dMz[3 + i, 3 + j, p] = dMNN[i, j, p] + darm.R_psi[k, i, j, p]
                dMz[2, 3 + i, p] = dr
                dMz[3 + i, 2, p] = dr
        # M += T^T Mz T over the active columns
        for a in range(3):
            for c in range(n):
                if c <= k or (c >= N and c < off):
                    t0 = Tw[0, c]
                    t1 = Tw[1, c]
                    t2 = Tom[c]
                    z0 = Mz[a, 0]
                    z1 = Mz[a, 1]
                    z2 = Mz[a, 2]
                    V[a, c] = z0 * t0 + z1 * t1 + z2 * t2
                    for p in range(P):
                        dV[a, c, p] = (dMz[a, 0, p] * t0 + z0 * dTw[0, c, p]
                                       + dMz[a, 1, p] * t1 + z1 * dTw[1, c, p]
                                       + dMz[a, 2, p] * t2 + z2 * dTom[c, p])
        for r_ in range(n):
            if not (r_ <= k or (r_ >= N and r_ < off)):
                continue
            u0 = Tw[0, r_]
            u1 = Tw[1, r_]
            u2 = Tom[r_]
            for c in range(r_, n):
                if c <= k or (c >= N and c < off):
                    v0 = V[0, c]
                    v1 = V[1, c]
                    v2 = V[2, c]
                    M[r_, c] += u0 * v0 + u1 * v1 + u2 * v2
                    for p in range(P):
                        dM[r_, c, p] += (dTw[0, r_, p] * v0 + u0 * dV[0, c, p]
                                         + dTw[1, r_, p] * v1 + u1 * dV[1, c, p]
                                         + dTom[r_, p] * v2 + u2 * dV[2, c, p])
            for j in range(mk):
                z0 = Mz[0, 3 + j]
                z1 = Mz[1, 3 + j]
                z2 = Mz[2, 3 + j]
                M[r_, off + j] += u0 * z0 + u1 * z1 + u2 * z2
                for p in range(P):
                    dM[r_, off + j, p] += (dTw[0, r_, p] * z0 + u0 * dMz[0, 3 + j, p]
                                           + dTw[1, r_, p] * z1 + u1 * dMz[1, 3 + j, p]
                                           + dTom[r_, p] * z2 + u2 * dMz[2, 3 + j, p])
        for i in range(mk):
            for j in range(i, mk):
                M[off + i, off + j] += Mz[3 + i, 3 + j]
                for p in range(P):
                    dM[off + i, off + j, p] += dMz[3 + i, 3 + j, p]
        # generalised forces in link variables
        Jw0 = -w1
        Jw1 = w0
        sq0 = 0.0
        sq1 = 0.0
        for p in range(P):
            s_[_SQ0, p] = 0.0
            s_[_SQ1, p] = 0.0
        for i in range(mk):
            sq0 += SN[0, i] * qd[i]
            sq1 += SN[1, i] * qd[i]
            for p in range(P):
                s_[_SQ0, p] += dSN[0, i, p] * qd[i] + SN[0, i] * dqd[i, p]
                s_[_SQ1, p] += dSN[1, i, p] * qd[i] + SN[1, i] * dqd[i, p]
        h0 = om * mass * Jw0 - om * om * f0 - 2.0 * om * sq1
        h1 = om * mass * Jw1 - om * om * f1 + 2.0 * om * sq0
        h2 = om * (w0 * f0 + w1 * f1)
        for p in range(P):
            dom = s_[_OM, p]
            dw0 = s_[_W0, p]
            dw1 = s_[_W1, p]
            dJw0 = -dw1
            dJw1 = dw0
            s_[_H0, p] = (dom * mass * Jw0 + om * dmass[p] * Jw0 + om * mass * dJw0 - 2.0 * om * dom * f0
                          - om * om * s_[_F0, p] - 2.0 * (dom * sq1 + om * s_[_SQ1, p]))
            s_[_H1, p] = (dom * mass * Jw1 + om * dmass[p] * Jw1 + om * mass * dJw1 - 2.0 * om * dom * f1
                          - om * om * s_[_F1, p] + 2.0 * (dom * sq0 + om * s_[_SQ0, p]))
            s_[_H2, p] = (dom * (w0 * f0 + w1 * f1)
                          + om * (dw0 * f0 + w0 * s_[_F0, p] + dw1 * f1 + w1 * s_[_F1, p]))
        for i in range(mk):
            h2 += 2.0 * om * (g1[i] + Mq[i]) * qd[i]
            for p in range(P):
                s_[_H2, p] += 2.0 * (s_[_OM, p] * (g1[i] + Mq[i]) * qd[i]
                                     + om * (dg1[i, p] + dMq[i, p]) * qd[i] + om * (g1[i] + Mq[i]) * dqd[i, p])
        force[0] = -(Mz[0, 0] * aw0 + Mz[0, 1] * aw1 + h0)
        force[1] = -(Mz[1, 0] * aw0 + Mz[1, 1] * aw1 + h1)
        force[2] = -(Mz[2, 0] * aw0 + Mz[2, 1] * aw1 + h2)
        for p in range(P):
            daw0 = s_[_AW0, p]
            daw1 = s_[_AW1, p]
            dforce[0, p] = -(dMz[0, 0, p] * aw0 + Mz[0, 0] * daw0 + dMz[0, 1, p] * aw1 + Mz[0, 1] * daw1
                             + s_[_H0, p])
            dforce[1, p] = -(dMz[1, 0, p] * aw0 + Mz[1, 0] * daw0 + dMz[1, 1, p] * aw1 + Mz[1, 1] * daw1
                             + s_[_H1, p])
            dforce[2, p] = -(dMz[2, 0, p] * aw0 + Mz[2, 0] * daw0 + dMz[2, 1, p] * aw1 + Mz[2, 1] * daw1
                             + s_[_H2, p])
        for i in range(mk):
            hi = om * (SN[0, i] * Jw0 + SN[1, i] * Jw1) - om * om * (g1[i] + Mq[i])
            el = 0.0
            for j in range(mk):
                hi += 2.0 * om * Y[i, j] * qd[j]
                el += (K[i, j] + om * om * KG[i, j]) * q[j] + D[i, j] * qd[j]
            force[3 + i] = -(SN[0, i] * aw0 + SN[1, i] * aw1 + hi) - el
            for p in range(P):
                dom = s_[_OM, p]
                dJw0 = -s_[_W1, p]
                dJw1 = s_[_W0, p]
                dhi = (dom * (SN[0, i] * Jw0 + SN[1, i] * Jw1)
                       + om * (dSN[0, i, p] * Jw0 + SN[0, i] * dJw0 + dSN[1, i, p] * Jw1 + SN[1, i] * dJw1)
                       - 2.0 * om * dom * (g1[i] + Mq[i]) - om * om * (dg1[i, p] + dMq[i, p]))
                dl = 0.0
                for j in range(mk):
                    dhi += 2.0 * (dom * Y[i, j] * qd[j] + om * dY[i, j, p] * qd[j] + om * Y[i, j] * dqd[j, p])
                    dl += ((dK[i, j, p] + 2.0 * om * dom * KG[i, j] + om * om * dKG[i, j, p]) * q[j]
                           + (K[i, j] + om * om * KG[i, j]) * dq[j, p] + dD[i, j, p] * qd[j] + D[i, j] * dqd[j, p])
                dforce[3 + i, p] = -(dSN[0, i, p] * aw0 + SN[0, i] * s_[_AW0, p] + dSN[1, i, p] * aw1
                                     + SN[1, i] * s_[_AW1, p] + dhi) - dl
        if has_g:
            c = np.cos(phi)
            s = np.sin(phi)
            gb0 = c * gravity[0] + s * gravity[1]
            gb1 = -s * gravity[0] + c * gravity[1]
            force[0] += mass * gb0
            force[1] += mass * gb1
            force[2] += f0 * gb1 - f1 * gb0
            for p in range(P):
                dc = -s * s_[_PHI, p]
                ds = c * s_[_PHI, p]
                dgb0 = dc * gravity[0] + ds * gravity[1]
                dgb1 = -ds * gravity[0] + dc * gravity[1]
                s_[_GB0, p] = dgb0
                s_[_GB1, p] = dgb1
                dforce[0, p] += dmass[p] * gb0 + mass * dgb0
                dforce[1, p] += dmass[p] * gb1 + mass * dgb1
                dforce[2, p] += s_[_F0, p] * gb1 + f0 * dgb1 - s_[_F1, p] * gb0 - f1 * dgb0
            for i in range(mk):
                force[3 + i] += SN[0, i] * gb0 + SN[1, i] * gb1
                for p in range(P):
                    dforce[3 + i, p] += (dSN[0, i, p] * gb0 + SN[0, i] * s_[_GB0, p]
                                         + dSN[1, i, p] * gb1 + SN[1, i] * s_[_GB1, p])
        for c in range(n):
            if c <= k or (c >= N and c < off):
                t0 = Tw[0, c]
                t1 = Tw[1, c]
                t2 = Tom[c]
                fo0 = force[0]
                fo1 = force[1]
                fo2 = force[2]
                f[c] += t0 * fo0 + t1 * fo1 + t2 * fo2
                for p in range(P):
                    df[c, p] += (dTw[0, c, p] * fo0 + t0 * dforce[0, p]
                                 + dTw[1, c, p] * fo1 + t1 * dforce[1, p]
                                 + dTom[c, p] * fo2 + t2 * dforce[2, p])
        for i in range(mk):
            f[off + i] += force[3 + i]
            for p in range(P):
                df[off + i, p] += dforce[3 + i, p]
        if k + 1 == N:
            break
        # carry the frame to the deformed tip of link k
        N_tip = arm.N_tip[k]
        dN_tip = darm.N_tip[k]
        c_tip = arm.c_tip[k]
        dc_tip = darm.c_tip[k]
        p0 = arm.length_m[k]
        p1 = 0.0
        v0 = 0.0
        v1 = 0.0
        cq = 0.0
        cqd = 0.0
        for slot in (_P0, _P1, _V0, _V1, _CQ, _CQD):
            for p in range(P):
                s_[slot, p] = 0.0
        for i in range(mk):
            p0 += N_tip[0, i] * q[i]
            p1 += N_tip[1, i] * q[i]
            v0 += N_tip[0, i] * qd[i]
            v1 += N_tip[1, i] * qd[i]
            cq += c_tip[i] * q[i]
            cqd += c_tip[i] * qd[i]
            for p in range(P):
                s_[_P0, p] += dN_tip[0, i, p] * q[i] + N_tip[0, i] * dq[i, p]
                s_[_P1, p] += dN_tip[1, i, p] * q[i] + N_tip[1, i] * dq[i, p]
                s_[_V0, p] += dN_tip[0, i, p] * qd[i] + N_tip[0, i] * dqd[i, p]
                s_[_V1, p] += dN_tip[1, i, p] * qd[i] + N_tip[1, i] * dqd[i, p]
                s_[_CQ, p] += dc_tip[i, p] * q[i] + c_tip[i] * dq[i, p]
                s_[_CQD, p] += dc_tip[i, p] * qd[i] + c_tip[i] * dqd[i, p]
        Jp0 = -p1
        Jp1 = p0
        s0 = w0 + om * Jp0 + v0
        s1 = w1 + om * Jp1 + v1
        for p in range(P):
            dJp0 = -s_[_P1, p]
            dJp1 = s_[_P0, p]
            s_[_S0, p] = s_[_W0, p] + s_[_OM, p] * Jp0 + om * dJp0 + s_[_V0, p]
            s_[_S1, p] = s_[_W1, p] + s_[_OM, p] * Jp1 + om * dJp1 + s_[_V1, p]
            for c in range(n):
                dTs[0, c, p] = dTw[0, c, p] + dJp0 * Tom[c] + Jp0 * dTom[c, p]
                dTs[1, c, p] = dTw[1, c, p] + dJp1 * Tom[c] + Jp1 * dTom[c, p]
        for c in range(n):
            Ts[0, c] = Tw[0, c] + Jp0 * Tom[c]
            Ts[1, c] = Tw[1, c] + Jp1 * Tom[c]
        for i in range(mk):
            Ts[0, off + i] += N_tip[0, i]
            Ts[1, off + i] += N_tip[1, i]
            for p in range(P):
                dTs[0, off + i, p] += dN_tip[0, i, p]
                dTs[1, off + i, p] += dN_tip[1, i, p]
        alpha = cq + theta[k + 1]
        alpha_dot = cqd + theta_dot[k + 1]
        ca = np.cos(alpha)
        sa = np.sin(alpha)
        u0 = aw0 - om * v1 + alpha_dot * s1
        u1 = aw1 + om * v0 - alpha_dot * s0
        for p in range(P):
            dalpha = s_[_CQ, p]
            dalpha_dot = s_[_CQD, p]
            dca = -sa * dalpha
            dsa = ca * dalpha
            du0 = (s_[_AW0, p] - s_[_OM, p] * v1 - om * s_[_V1, p] + dalpha_dot * s1 + alpha_dot * s_[_S1, p])
            du1 = (s_[_AW1, p] + s_[_OM, p] * v0 + om * s_[_V0, p] - dalpha_dot * s0 - alpha_dot * s_[_S0, p])
            s_[_AW0, p] = dca * u0 + ca * du0 + dsa * u1 + sa * du1
            s_[_AW1, p] = -dsa * u0 - sa * du0 + dca * u1 + ca * du1
            dw0n = dca * s0 + ca * s_[_S0, p] + dsa * s1 + sa * s_[_S1, p]
            dw1n = -dsa * s0 - sa * s_[_S0, p] + dca * s1 + ca * s_[_S1, p]
            s_[_W0, p] = dw0n
            s_[_W1, p] = dw1n
            for c in range(n):
                t0 = Ts[0, c]
                t1 = Ts[1, c]
                dt0 = dTs[0, c, p]
                dt1 = dTs[1, c, p]
                dTw[0, c, p] = dca * t0 + ca * dt0 + dsa * t1 + sa * dt1
                dTw[1, c, p] = -dsa * t0 - sa * dt0 + dca * t1 + ca * dt1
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
            for p in range(P):
                dTom[off + i, p] += dc_tip[i, p]
        om += cqd
        phi += cq
        for p in range(P):
            s_[_OM, p] += s_[_CQD, p]
            s_[_PHI, p] += s_[_CQ, p]
    for r_ in range(n):
        for c in range(r_):
            M[r_, c] = M[c, r_]
            for p in range(P):
                dM[r_, c, p] = dM[c, r_, p]


@njit(cache=True)
def ldl_solve_lanes(ws, m, B, X):
    """:func:`~om_flexarm.model.integrators.ldl_solve` of every lane of ``B`` (m, P) into ``X`` (m, P), the lanes innermost (the same
    operations per lane, in the same order)."""
    P = B.shape[1]
    for i in range(m):
        for p in range(P):
            X[i, p] = B[i, p]
        for q in range(i):
            lv = ws[i * m + q]
            for p in range(P):
                X[i, p] -= lv * X[q, p]
    for i in range(m - 1, -1, -1):
        dv = ws[i * m + i]
        for p in range(P):
            X[i, p] = X[i, p] / dv
        for q in range(i + 1, m):
            lv = ws[q * m + i]
            for p in range(P):
                X[i, p] -= lv * X[q, p]


def _rates_tangent(arm, darm, work, tw, x, dx, theta, theta_dot, theta_ddot, out, dout, col, sol):
    """:func:`~om_flexarm.model.kernel.prescribed_rates` into ``out`` and its lanes into ``dout`` (ns, P);
    ``col``, ``sol``: scratch of (n_modes, P) floats."""
    N = arm.length_m.shape[0]
    nm = x.shape[0] // 2
    P = dx.shape[1]
    eom_tangent(arm, darm, theta, x[:nm], dx[:nm], theta_dot, x[nm:], dx[nm:], work, tw)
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
    acc = out[nm:]
    dM = tw.dM
    df = tw.df
    for i in range(nm):
        for p in range(P):
            col[i, p] = df[N + i, p]
        for j in range(N):
            t = theta_ddot[j]
            for p in range(P):
                col[i, p] -= dM[N + i, j, p] * t
        for j in range(nm):
            t = acc[j]
            for p in range(P):
                col[i, p] -= dM[N + i, N + j, p] * t
    ldl_solve_lanes(ws, nm, col, sol)
    for i in range(nm):
        for p in range(P):
            dout[i, p] = dx[nm + i, p]
            dout[nm + i, p] = sol[i, p]


prescribed_rates_tangent = njit(cache=True)(_rates_tangent)
# the same, inlined at rk4_tangent's one call site per stage (a call passing the invariants' tuples costs
# about a tenth of an evaluation; inlined into dirk_tangent's explicit stage it saved nothing measurable)
_rates_tangent_inline = njit(cache=True, inline="always")(_rates_tangent)


@njit(cache=True)
def _record_torques(arm, work, tw, theta_ddot, rates, drates, tau, dtau):
    """The joint torques ``M_joint,: [theta_ddot, eta_ddot] - f_joint`` and their lanes into ``tau`` (N) and
    ``dtau`` (N, P), from the evaluation that :func:`prescribed_rates_tangent` just left in ``work`` and ``tw``
    and its ``rates``, ``drates``."""
    N = arm.length_m.shape[0]
    nm = rates.shape[0] // 2
    P = drates.shape[1]
    M = work.M
    f = work.f
    for j in range(N):
        s = -f[j]
        for c in range(N):
            s += M[j, c] * theta_ddot[c]
        for i in range(nm):
            s += M[j, N + i] * rates[nm + i]
        tau[j] = s
        for p in range(P):
            ds = -tw.df[j, p]
            for c in range(N):
                ds += tw.dM[j, c, p] * theta_ddot[c]
            for i in range(nm):
                ds += tw.dM[j, N + i, p] * rates[nm + i] + M[j, N + i] * drates[nm + i, p]
            dtau[j, p] = ds


@njit(cache=True)
def rk4_tangent(arm, darm, drive, x0, dx0, h, sub, n_out):
    """:func:`~om_flexarm.model.integrators.rk4` (prescribed joints) and its lanes: (states (n_out, ns),
    derivatives (n_out, ns, P), joint torques (n_out, N), their derivatives (n_out, N, P)); the torques come
    from the first stage of each output interval, which is evaluated at the output state."""
    ns = x0.shape[0]
    P = dx0.shape[1]
    nm = ns // 2
    work = workspace(arm, _n_speeds(arm, True, ns))
    tw = _lane_workspace(arm, darm, work.M.shape[0], P)
    out = np.zeros((n_out, ns))
    dout = np.zeros((n_out, ns, P))
    x = x0.copy()
    dx = dx0.copy()
    out[0] = x
    dout[0] = dx
    k = np.zeros((4, ns))
    dk = np.zeros((4, ns, P))
    xs = np.zeros(ns)
    dxs = np.zeros((ns, P))
    col = np.zeros((nm, P))
    sol = np.zeros((nm, P))
    N = arm.length_m.shape[0]
    tau = np.zeros((n_out, N))
    dtau = np.zeros((n_out, N, P))
    step = 0
    for i in range(1, n_out):
        for j in range(sub):
            a = 2 * step
            for st in range(4):      # one call site of the (inlined) rates: stage 0 at x itself
                if st == 0:
                    for c in range(ns):
                        xs[c] = x[c]
                        for p in range(P):
                            dxs[c, p] = dx[c, p]
                    b = a
                else:
                    frac = 0.5 if st < 3 else 1.0
                    for c in range(ns):
                        xs[c] = x[c] + frac * h * k[st - 1, c]
                        for p in range(P):
                            dxs[c, p] = dx[c, p] + frac * h * dk[st - 1, c, p]
                    b = a + 1 if st < 3 else a + 2
                _rates_tangent_inline(arm, darm, work, tw, xs, dxs, drive.theta[b], drive.theta_dot[b],
                                      drive.theta_ddot[b], k[st], dk[st], col, sol)
                if st == 0 and j == 0:
                    _record_torques(arm, work, tw, drive.theta_ddot[a], k[0], dk[0], tau[i - 1], dtau[i - 1])
            for c in range(ns):
                x[c] += h / 6.0 * (k[0, c] + 2.0 * k[1, c] + 2.0 * k[2, c] + k[3, c])
                for p in range(P):
                    dx[c, p] += h / 6.0 * (dk[0, c, p] + 2.0 * dk[1, c, p] + 2.0 * dk[2, c, p] + dk[3, c, p])
            step += 1
        out[i] = x
        dout[i] = dx
    a = 2 * step
    prescribed_rates_tangent(arm, darm, work, tw, x, dx, drive.theta[a], drive.theta_dot[a], drive.theta_ddot[a],
                             k[0], dk[0], col, sol)
    _record_torques(arm, work, tw, drive.theta_ddot[a], k[0], dk[0], tau[n_out - 1], dtau[n_out - 1])
    return out, dout, tau, dtau


@njit(cache=True, inline='always')
def _newton_correction(M, dM, lo, m, P, a, stiffness, dstiffness, damping, ddamping, w, dw, G, dG,
                       S, rhs, col, wsS, dv, sol, y, dy):
    """One simplified Newton correction of an implicit stage ``y = (q, v)`` (the trapezoidal rule and the DIRK
    stages) and its lanes: ``S dv = rhs + M w - a K G`` with ``S = M + a D + a^2 K``, then ``v -= dv``,
    ``q -= G + a dv``; the lanes solve ``S d(dv) = d(rhs) + d(M w - a K G) - dS dv`` against the same factor,
    the lanes innermost.  ``rhs`` and ``col`` come in holding the stage's own terms (zero, or ``-a F`` and its
    lanes) and are accumulated into; ``G``, ``w`` and their lanes ``dG``, ``dw`` are read for ``c < m``."""
    for r in range(m):
        acc = rhs[r]
        for c in range(m):
            S[r, c] = M[lo + r, lo + c] + a * damping[r, c] + a * a * stiffness[r, c]
            acc += M[lo + r, lo + c] * w[c] - a * stiffness[r, c] * G[c]
        rhs[r] = acc
    chol_solve(S, rhs, 0, m, wsS, dv)
    for r in range(m):
        for c in range(m):
            Mrc = M[lo + r, lo + c]
            Krc = stiffness[r, c]
            wc = w[c]
            g = G[c]
            v = dv[c]
            for p in range(P):
                dMrc = dM[lo + r, lo + c, p]
                dS = dMrc + a * ddamping[r, c, p] + a * a * dstiffness[r, c, p]
                col[r, p] += (dMrc * wc + Mrc * dw[c, p]
                              - a * (dstiffness[r, c, p] * g + Krc * dG[c, p]) - dS * v)
    ldl_solve_lanes(wsS, m, col, sol)
    for c in range(m):
        for p in range(P):
            dy[m + c, p] -= sol[c, p]
            dy[c, p] -= dG[c, p] + a * sol[c, p]
    for c in range(m):
        y[m + c] -= dv[c]
        y[c] -= G[c] + a * dv[c]


@njit(cache=True)
def trapezoidal_tangent(arm, darm, drive, x0, dx0, h, sub, n_out, stiffness, dstiffness, damping, ddamping, n_iter):
    """:func:`~om_flexarm.model.integrators.trapezoidal` (prescribed joints) and its lanes, Newton iteration by
    Newton iteration (the iteration matrix S = M + a D + a^2 K is differentiated too); ``dstiffness``,
    ``ddamping``: (m, m, P).  Returns as :func:`rk4_tangent` (the torques from the rates at each output state,
    which the next step starts from)."""
    ns = x0.shape[0]
    P = dx0.shape[1]
    m = ns // 2
    lo = arm.length_m.shape[0]
    work = workspace(arm, _n_speeds(arm, True, ns))
    tw = _lane_workspace(arm, darm, work.M.shape[0], P)
    M = work.M
    dM = tw.dM
    S = np.zeros((m, m))
    wsS = np.zeros(m * m)
    out = np.zeros((n_out, ns))
    dout = np.zeros((n_out, ns, P))
    x = x0.copy()
    dx = dx0.copy()
    out[0] = x
    dout[0] = dx
    f0 = np.zeros(ns)
    f1 = np.zeros(ns)
    df0 = np.zeros((ns, P))
    df1 = np.zeros((ns, P))
    x1 = np.zeros(ns)
    dx1 = np.zeros((ns, P))
    G = np.zeros(ns)
    dG = np.zeros((ns, P))
    b = np.zeros(m)
    dv = np.zeros(m)
    col = np.zeros((m, P))
    sol = np.zeros((m, P))
    a = 0.5 * h
    step = 0
    tau = np.zeros((n_out, lo))
    dtau = np.zeros((n_out, lo, P))
    prescribed_rates_tangent(arm, darm, work, tw, x, dx, drive.theta[0], drive.theta_dot[0], drive.theta_ddot[0],
                             f0, df0, col, sol)
    _record_torques(arm, work, tw, drive.theta_ddot[0], f0, df0, tau[0], dtau[0])
    for i in range(1, n_out):
        for j in range(sub):
            for c in range(ns):
                x1[c] = x[c] + h * f0[c]
                for p in range(P):
                    dx1[c, p] = dx[c, p] + h * df0[c, p]
            for it in range(n_iter):
                prescribed_rates_tangent(arm, darm, work, tw, x1, dx1, drive.theta[step + 1],
                                         drive.theta_dot[step + 1], drive.theta_ddot[step + 1], f1, df1, col, sol)
                for c in range(ns):
                    G[c] = x1[c] - x[c] - a * (f0[c] + f1[c])
                    for p in range(P):
                        dG[c, p] = dx1[c, p] - dx[c, p] - a * (df0[c, p] + df1[c, p])
                for r in range(m):
                    b[r] = 0.0
                    for p in range(P):
                        col[r, p] = 0.0
                _newton_correction(M, dM, lo, m, P, a, stiffness, dstiffness, damping, ddamping, G[m:], dG[m:], G, dG,
                                   S, b, col, wsS, dv, sol, x1, dx1)
            for c in range(ns):
                x[c] = x1[c]
                for p in range(P):
                    dx[c, p] = dx1[c, p]
            prescribed_rates_tangent(arm, darm, work, tw, x, dx, drive.theta[step + 1], drive.theta_dot[step + 1],
                                     drive.theta_ddot[step + 1], f0, df0, col, sol)
            step += 1
        _record_torques(arm, work, tw, drive.theta_ddot[step], f0, df0, tau[i], dtau[i])
        out[i] = x
        dout[i] = dx
    return out, dout, tau, dtau


@njit(cache=True, inline='always')
def prescribed_forces_tangent(arm, darm, work, tw, x, dx, theta, theta_dot, theta_ddot, out, dout):
    """The forces ``f_modal - M_modal,joint theta_ddot`` of :func:`om_flexarm.model.kernel._stage_forces`
    (prescribed joints) into ``out`` and their lanes into ``dout`` (nm, P); ``work.M``, ``tw.dM`` hold the mass
    matrix and its lanes."""
    N = arm.length_m.shape[0]
    nm = x.shape[0] // 2
    P = dx.shape[1]
    eom_tangent(arm, darm, theta, x[:nm], dx[:nm], theta_dot, x[nm:], dx[nm:], work, tw)
    M = work.M
    f = work.f
    for i in range(nm):
        acc = f[N + i]
        for j in range(N):
            acc -= M[N + i, j] * theta_ddot[j]
        out[i] = acc
        for p in range(P):
            dout[i, p] = tw.df[N + i, p]
        for j in range(N):
            t = theta_ddot[j]
            for p in range(P):
                dout[i, p] -= tw.dM[N + i, j, p] * t


@njit(cache=True, inline='always')
def _stage_newton_tangent(arm, darm, work, tw, a, X, dX, Y, dY, theta, theta_dot, theta_ddot, stiffness,
                          dstiffness, damping, ddamping, Fy, dFy, G, dG, W, dW, S, rhs, col, wsS, dv, sol):
    """One simplified Newton iteration of an implicit DIRK stage ``Y`` (explicit part ``X``, diagonal ``a``) and
    its lanes, in place on ``Y``, ``dY``: the stage's forces and the mass matrix's lanes
    (:func:`prescribed_forces_tangent`), then :func:`_newton_correction` with ``G = Y_q - X_q - a Y_v``,
    ``W = Y_v - X_v``; the other arguments are :func:`dirk_tangent`'s scratch.  The spatial kind binds its own
    (the lanes from the residual's, without the mass matrix's)."""
    lo = arm.length_m.shape[0]
    m = Y.shape[0] // 2
    P = dY.shape[1]
    prescribed_forces_tangent(arm, darm, work, tw, Y, dY, theta, theta_dot, theta_ddot, Fy, dFy)
    for c in range(m):
        G[c] = Y[c] - X[c] - a * Y[m + c]
        for p in range(P):
            dG[c, p] = dY[c, p] - dX[c, p] - a * dY[m + c, p]
    for c in range(m):
        W[c] = Y[m + c] - X[m + c]
        rhs[c] = -a * Fy[c]
        for p in range(P):
            dW[c, p] = dY[m + c, p] - dX[m + c, p]
            col[c, p] = -a * dFy[c, p]
    _newton_correction(work.M, tw.dM, lo, m, P, a, stiffness, dstiffness, damping, ddamping, W, dW, G, dG, S, rhs,
                       col, wsS, dv, sol, Y, dY)


@njit(cache=True)
def dirk_tangent(arm, darm, drive, x0, dx0, h, sub, n_out, stiffness, dstiffness, damping, ddamping, A, b, n_iter):
    """:func:`~om_flexarm.model.integrators.dirk` (prescribed joints, an explicit first stage) and its lanes,
    stage by stage and Newton iteration by Newton iteration; returns as :func:`rk4_tangent` (the torques from the
    explicit first stage of each output interval, at the output state)."""
    ns = x0.shape[0]
    P = dx0.shape[1]
    m = ns // 2
    s = A.shape[0]
    lo = arm.length_m.shape[0]
    work = workspace(arm, _n_speeds(arm, True, ns))
    tw = _lane_workspace(arm, darm, work.M.shape[0], P)
    S = np.zeros((m, m))
    wsS = np.zeros(m * m)
    out = np.zeros((n_out, ns))
    dout = np.zeros((n_out, ns, P))
    Ks = np.zeros((s, ns))
    dKs = np.zeros((s, ns, P))
    x = x0.copy()
    dx = dx0.copy()
    X = np.zeros(ns)
    dX = np.zeros((ns, P))
    Y = np.zeros(ns)
    dY = np.zeros((ns, P))
    Fy = np.zeros(m)
    dFy = np.zeros((m, P))
    G = np.zeros(m)
    dG = np.zeros((m, P))
    W = np.zeros(m)
    dW = np.zeros((m, P))
    rhs = np.zeros(m)
    dv = np.zeros(m)
    col = np.zeros((m, P))
    sol = np.zeros((m, P))
    out[0] = x
    dout[0] = dx
    tau = np.zeros((n_out, lo))
    dtau = np.zeros((n_out, lo, P))
    step = 0
    for i in range(1, n_out):
        for j in range(sub):
            row = step * s
            prescribed_rates_tangent(arm, darm, work, tw, x, dx, drive.theta[row], drive.theta_dot[row],
                                     drive.theta_ddot[row], Ks[0], dKs[0], col, sol)
            if j == 0:
                _record_torques(arm, work, tw, drive.theta_ddot[row], Ks[0], dKs[0], tau[i - 1], dtau[i - 1])
            for st in range(1, s):
                a = h * A[st, st]
                guess = st - 1
                for c in range(ns):
                    acc = x[c]
                    for q in range(st):
                        acc += h * A[st, q] * Ks[q, c]
                    X[c] = acc
                    Y[c] = acc + a * Ks[guess, c]
                    for p in range(P):
                        dX[c, p] = dx[c, p]
                    for q in range(st):
                        hq = h * A[st, q]
                        for p in range(P):
                            dX[c, p] += hq * dKs[q, c, p]
                    for p in range(P):
                        dY[c, p] = dX[c, p] + a * dKs[guess, c, p]
                r_ = row + st
                for it in range(n_iter):
                    _stage_newton_tangent(arm, darm, work, tw, a, X, dX, Y, dY, drive.theta[r_],
                                          drive.theta_dot[r_], drive.theta_ddot[r_], stiffness, dstiffness, damping,
                                          ddamping, Fy, dFy, G, dG, W, dW, S, rhs, col, wsS, dv, sol)
                for c in range(ns):
                    Ks[st, c] = (Y[c] - X[c]) / a
                    for p in range(P):
                        dKs[st, c, p] = (dY[c, p] - dX[c, p]) / a
            for c in range(ns):
                acc = x[c]
                for q in range(s):
                    acc += h * b[q] * Ks[q, c]
                x[c] = acc
                for q in range(s):
                    hq = h * b[q]
                    for p in range(P):
                        dx[c, p] += hq * dKs[q, c, p]
            step += 1
        out[i] = x
        dout[i] = dx
    row = step * s
    prescribed_rates_tangent(arm, darm, work, tw, x, dx, drive.theta[row], drive.theta_dot[row],
                             drive.theta_ddot[row], Ks[0], dKs[0], col, sol)
    _record_torques(arm, work, tw, drive.theta_ddot[row], Ks[0], dKs[0], tau[n_out - 1], dtau[n_out - 1])
    return out, dout, tau, dtau


@njit(cache=True)
def prescribed_torques_tangent(arm, darm, drive, states, dstates):
    """Joint torques along a prescribed-motion solution and their lanes (n_t, N, P)."""
    N = arm.length_m.shape[0]
    ns = states.shape[1]
    nm = ns // 2
    P = dstates.shape[2]
    work = workspace(arm, _n_speeds(arm, True, ns))
    tw = _lane_workspace(arm, darm, work.M.shape[0], P)
    out = np.zeros(ns)
    dout = np.zeros((ns, P))
    col = np.zeros((nm, P))
    sol = np.zeros((nm, P))
    tau = np.zeros((states.shape[0], N))
    dtau = np.zeros((states.shape[0], N, P))
    for t in range(states.shape[0]):
        prescribed_rates_tangent(arm, darm, work, tw, states[t], dstates[t], drive.theta[t], drive.theta_dot[t],
                                 drive.theta_ddot[t], out, dout, col, sol)
        _record_torques(arm, work, tw, drive.theta_ddot[t], out, dout, tau[t], dtau[t])
    return tau, dtau


def lanes(tangents) -> ArmInvariants:
    """The derivatives of the invariants along P directions as one ArmInvariants with a trailing lane axis,
    from P :class:`~om_flexarm.model.kernel.ArmInvariants` of derivatives (integer fields taken from the first)."""
    first = tangents[0]
    fields = {}
    for name in ArmInvariants._fields:
        value = getattr(first, name)
        if value.dtype.kind == "i":
            fields[name] = value
        else:
            fields[name] = np.ascontiguousarray(np.stack([getattr(t, name) for t in tangents], axis=-1))
    return ArmInvariants(**fields)


class LaneRun:
    """The design directions of one integration (:func:`om_flexarm.model.integration._simulate_compiled`'s
    ``lanes``): the derivatives of the invariants ``darm`` (:func:`lanes`), of the initial state ``dx0``
    (ns, P) and of the modal stiffness and damping (m, m, P); collects the derivatives of the states
    ``dstates`` (n_t, ns, P) and torques ``dtorques`` (n_t, N, P), chunk after chunk."""

    def __init__(self, darm, dx0, dstiffness, ddamping, stiffness, damping, n_iter):
        self.darm, self.dx, self.dstiffness, self.ddamping = darm, np.ascontiguousarray(dx0), dstiffness, ddamping
        self.stiffness, self.damping, self.n_iter = stiffness, damping, n_iter
        self._states, self._torques = [], []

    def integrate_dirk(self, arm, drive, x0, h, sub, n_out, A, b, n_iter):
        """One chunk of output intervals: (states, their derivatives, joint torques, their derivatives)."""
        states, dstates, tau, dtau = dirk_tangent(arm, self.darm, drive, x0, self.dx, h, sub, n_out, self.stiffness,
                                                  self.dstiffness, self.damping, self.ddamping, A, b, n_iter)
        self.dx = np.ascontiguousarray(dstates[-1])
        return states, dstates, tau, dtau

    def integrate(self, arm, drive, x0, h, sub, n_out, integrator):
        """As :meth:`integrate_dirk`, with rk4 or the trapezoidal rule."""
        if integrator == "rk4":
            result = rk4_tangent(arm, self.darm, drive, x0, self.dx, h, sub, n_out)
        else:
            result = trapezoidal_tangent(arm, self.darm, drive, x0, self.dx, h, sub, n_out, self.stiffness,
                                         self.dstiffness, self.damping, self.ddamping, self.n_iter)
        self.dx = np.ascontiguousarray(result[1][-1])
        return result

    def append(self, dstates, dtorques):
        first = not self._states
        self._states.append(dstates if first else dstates[1:])
        self._torques.append(dtorques if first else dtorques[1:])

    @property
    def dstates(self):
        return np.concatenate(self._states)

    @property
    def dtorques(self):
        return np.concatenate(self._torques)
