"""The tangent of the compiled spatial kernel: its equations of motion differentiated along P design directions
at once (forward mode, numba), and the integrators of :mod:`om_flexarm.model.kernel_tangent` compiled on them, as
that module does for the planar kernel.

:func:`eom_tangent` is :func:`om_flexarm.model.spatial.kernel.eom` (eqs. 3-9 in 3-D: the frame recursion of
rotations and translations from the base to each link, the link body's ``Mz`` and forces, the deformed tip frame
and the tip body) with every quantity ``v`` accompanied by its derivatives ``dv[..., p]`` along the design
directions ``p = 0..P-1`` (the lane axis last, so that the lane loops are contiguous): the mass matrix's lanes
``dM`` and the forces' ``df``.  The directions enter through the derivatives of the invariants (``dmodel``: a
:class:`~om_flexarm.model.spatial.kernel.SpatialInvariants` whose float fields carry a trailing lane axis,
:func:`lanes`) and of the modal state.  The joint motion is prescribed, so the joint angles and rates, the joint
axes and offsets, the tip bodies and gravity have no derivative; everything that the modes carry has.

Where the accelerations are solved before the lanes are needed (the rates of rk4's stages and of esdirk4's
explicit stage, the joint torques), :func:`residual_tangent` differentiates the residual ``M(q) y_dot - f(q, v)``
at the solved ``y_dot`` instead: the same pass with each body's share ``T^T (Mz T y_dot - force)`` differentiated
directly, so no lane of the n x n mass matrix is formed (O(n) lane operations per body where dM takes O(n^2)),
and the real equations are :func:`~om_flexarm.model.spatial.kernel.eom`'s.  So does esdirk4's Newton iteration
(:func:`_stage_newton_tangent`): the lanes of its correction read the mass matrix's lanes only as a product with
vectors that the real solve gives first, ``a dM_mj theta_ddot + dM_mm (W - dv) - a df_m``, the residual's lanes
at ``y_dot = [theta_ddot, (W - dv) / a]`` (the derivation there).  The trapezoidal rule's Newton iteration still
takes :func:`eom_tangent` (the mass matrix's lanes, which it contracts apart from the rates' residual).

The lane loops of the integrators visit only the entries of NN, NNe and the modal stiffness and damping where
the invariant or one of its lanes is non-zero (:func:`lane_work`; each mode family moves one direction, so about
a tenth of NN's 1 296 entries per link): the others added exact zeros, so the lanes are the same, bit for bit.
With P of a few lanes the lane loops cost about 5 ns each however short (a store and a load per lane and
entry), so what they cost is their count, not their length (``benchmarks/tangent_micro.py``).

The integrator tangents are the planar ones' code (:func:`_on_spatial_equations`): :func:`rk4_tangent`,
:func:`trapezoidal_tangent` and :func:`dirk_tangent` differentiate rk4, the trapezoidal rule and esdirk4 stage by
stage and Newton iteration by Newton iteration, so their output is the exact derivative of the discrete scheme,
and the joint torques with it.  Every lane shares one evaluation of the real quantities: cheaper than one
complex-step run per direction (:mod:`om_flexarm.model.spatial.sensitivity`, ``method='complex'``, which the
tests hold these to).

Only the columns of the frame Jacobians that can be non-zero are visited (the joints up to the current link and
the modal coordinates of the links up to it), and the mass matrix is accumulated in its upper triangle and
mirrored.  Prescribed joint motion only; torque driving takes the complex-step path.
"""
from __future__ import annotations

import hashlib
import sys
import types
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .. import kernel_tangent as _planar
from . import kernel as _kernel_module
from ..integrators import chol_solve
from ..kernel_tangent import ldl_solve_lanes
from .kernel import SpatialInvariants, _rotation, eom, njit, workspace

# rows of TangentWork.vec / dvec (3-vectors) and of TangentWork.ds (scalar lanes)
_G, _C3, _D3, _E3, _V, _OM, _AV, _AO, _S, _SNQD, _XNQ, _XNQD, _WXW, _JOM, _P, _PD = range(16)
_NV = 16
_M, _SX, _I0, _IPT, _TR, _HX, _TRA, _SR, _ANG, _RATE, _OO = range(11)
_NS = 11


class TangentWork(NamedTuple):
    """Scratch of :func:`eom_tangent`: the real intermediates and their lanes (trailing axis P)."""

    dM: np.ndarray       # (n, n, P)
    df: np.ndarray       # (n, P)
    Fv: np.ndarray       # (3, n + 2): velocity Jacobian columns, velocity, acceleration bias
    Fo: np.ndarray       # (3, n + 2): the same for the angular velocity
    dFv: np.ndarray      # (3, n + 2, P)
    dFo: np.ndarray      # (3, n + 2, P)
    tmp: np.ndarray      # (3, n + 2)
    dtmp: np.ndarray     # (3, n + 2, P)
    Rg: np.ndarray       # (3, 3) the frame's rotation from the base (gravity)
    dRg: np.ndarray      # (3, 3, P)
    R: np.ndarray        # (3, 3)
    Rp: np.ndarray       # (3, 3): d R / d angle
    dR: np.ndarray       # (3, 3, P)
    tmp3: np.ndarray     # (3, 3)
    dtmp3: np.ndarray    # (3, 3, P)
    axes: np.ndarray     # (3, 3): the identity
    U: np.ndarray        # (3, mm, 3)
    dU: np.ndarray       # (3, mm, 3, P)
    Vd: np.ndarray       # (3, mm, 3)
    dVd: np.ndarray      # (3, mm, 3, P)
    P2: np.ndarray       # (3, 3)
    dP2: np.ndarray      # (3, 3, P)
    A: np.ndarray        # (3, 3)
    dA: np.ndarray       # (3, 3, P)
    O2: np.ndarray       # (3, 3)
    dO2: np.ndarray      # (3, 3, P)
    Mz: np.ndarray       # (nz, nz), nz = 6 + mm
    dMz: np.ndarray      # (nz, nz, P)
    G: np.ndarray        # (nz, n)
    dG: np.ndarray       # (nz, n, P)
    h: np.ndarray        # (nz,)
    dh: np.ndarray       # (nz, P)
    force: np.ndarray    # (nz,)
    dforce: np.ndarray   # (nz, P)
    vec: np.ndarray      # (_NV, 3)
    dvec: np.ndarray     # (_NV, 3, P)
    ds: np.ndarray       # (_NS, P)
    act: np.ndarray      # (n + 2,) int: the columns visited
    zero3: np.ndarray    # (3, P) zeros
    zeroP: np.ndarray    # (P,) zeros
    wsL: np.ndarray      # (n * n,) the LDL^T factor of the modal mass matrix
    rhs: np.ndarray      # (n,)
    col: np.ndarray      # (n, P)
    sol: np.ndarray      # (n, P)
    acc: np.ndarray      # (n,): the generalised accelerations y_dot of :func:`residual_tangent`
    dr: np.ndarray       # (n, P): the lanes of the residual M y_dot - f at fixed y_dot
    alpha: np.ndarray    # (nz,): a body's accelerations T y_dot
    dalpha: np.ndarray   # (6, P)
    z: np.ndarray        # (nz,): a body's residual Mz T y_dot - force
    dz: np.ndarray       # (nz, P)
    # the entries whose lanes are visited, per link k, in the dense loops' order (CSR: the row r's columns are
    # col[k, ptr[k, r]:ptr[k, r + 1]]): all of them (tangent_work), or those where the invariant or one of its
    # lanes is non-zero (lane_work); the others add exact zeros
    nn_ptr: np.ndarray   # (N, 9 mm + 1): NN's rows (a, i, b) -> r = (a mm + i) 3 + b, columns j
    nn_col: np.ndarray   # (N, 9 mm mm)
    nne_ptr: np.ndarray  # (N, 3 mm + 1): NNe's rows (j, a) -> r = 3 j + a, columns i
    nne_col: np.ndarray  # (N, 3 mm mm)
    k_ptr: np.ndarray    # (N, mm + 1): the rows i of K, D, KG, columns j
    k_col: np.ndarray    # (N, mm mm)


@njit(cache=True)
def tangent_work(model, n, P):
    """A :class:`TangentWork` for ``n`` generalised speeds and P lanes of ``model``."""
    mm = model.SN.shape[2]
    nz = 6 + mm
    axes = np.zeros((3, 3))
    for i in range(3):
        axes[i, i] = 1.0
    nn_ptr, nn_col, nne_ptr, nne_col, k_ptr, k_col = _patterns(model, np.ones(model.NN.shape, dtype=np.bool_),
                                                               np.ones(model.NNe.shape, dtype=np.bool_),
                                                               np.ones(model.K.shape, dtype=np.bool_))
    return TangentWork(np.zeros((n, n, P)), np.zeros((n, P)), np.zeros((3, n + 2)), np.zeros((3, n + 2)),
                       np.zeros((3, n + 2, P)), np.zeros((3, n + 2, P)), np.zeros((3, n + 2)),
                       np.zeros((3, n + 2, P)), np.zeros((3, 3)), np.zeros((3, 3, P)), np.zeros((3, 3)),
                       np.zeros((3, 3)), np.zeros((3, 3, P)), np.zeros((3, 3)), np.zeros((3, 3, P)), axes,
                       np.zeros((3, mm, 3)), np.zeros((3, mm, 3, P)), np.zeros((3, mm, 3)), np.zeros((3, mm, 3, P)),
                       np.zeros((3, 3)), np.zeros((3, 3, P)), np.zeros((3, 3)), np.zeros((3, 3, P)),
                       np.zeros((3, 3)), np.zeros((3, 3, P)), np.zeros((nz, nz)), np.zeros((nz, nz, P)),
                       np.zeros((nz, n)), np.zeros((nz, n, P)), np.zeros(nz), np.zeros((nz, P)), np.zeros(nz),
                       np.zeros((nz, P)), np.zeros((_NV, 3)), np.zeros((_NV, 3, P)), np.zeros((_NS, P)),
                       np.zeros(n + 2, dtype=np.int64), np.zeros((3, P)), np.zeros(P), np.zeros(n * n),
                       np.zeros(n), np.zeros((n, P)), np.zeros((n, P)), np.zeros(n), np.zeros((n, P)),
                       np.zeros(nz), np.zeros((6, P)), np.zeros(nz), np.zeros((nz, P)), nn_ptr, nn_col, nne_ptr,
                       nne_col, k_ptr, k_col)


@njit(cache=True)
def _patterns(model, nn_keep, nne_keep, k_keep):
    """The CSR patterns of :class:`TangentWork` (nn_ptr, nn_col, nne_ptr, nne_col, k_ptr, k_col): the entries of
    each link's rows up to its mode count that the boolean arrays ``nn_keep`` (NN's shape), ``nne_keep`` (NNe's)
    and ``k_keep`` (K's) keep."""
    N, mm = model.n_modes.shape[0], model.SN.shape[2]
    nn_ptr, nn_col = np.zeros((N, 9 * mm + 1), dtype=np.int64), np.zeros((N, 9 * mm * mm), dtype=np.int64)
    nne_ptr, nne_col = np.zeros((N, 3 * mm + 1), dtype=np.int64), np.zeros((N, 3 * mm * mm), dtype=np.int64)
    k_ptr, k_col = np.zeros((N, mm + 1), dtype=np.int64), np.zeros((N, mm * mm), dtype=np.int64)
    for k in range(N):
        mk = model.n_modes[k]
        c = 0
        for a in range(3):
            for i in range(mm):
                for b in range(3):
                    nn_ptr[k, (a * mm + i) * 3 + b] = c
                    if i < mk:
                        for j in range(mk):
                            if nn_keep[k, a, i, b, j]:
                                nn_col[k, c] = j
                                c += 1
        nn_ptr[k, 9 * mm] = c
        c = 0
        for j in range(mm):
            for a in range(3):
                nne_ptr[k, 3 * j + a] = c
                if j < mk:
                    for i in range(mk):
                        if nne_keep[k, a, i, j]:
                            nne_col[k, c] = i
                            c += 1
        nne_ptr[k, 3 * mm] = c
        c = 0
        for i in range(mm):
            k_ptr[k, i] = c
            if i < mk:
                for j in range(mk):
                    if k_keep[k, i, j]:
                        k_col[k, c] = j
                        c += 1
        k_ptr[k, mm] = c
    return nn_ptr, nn_col, nne_ptr, nne_col, k_ptr, k_col


@njit(cache=True)
def _any(lanes):
    """Whether one of the lanes is non-zero."""
    for p in range(lanes.shape[0]):
        if lanes[p] != 0.0:
            return True
    return False


@njit(cache=True)
def lane_work(model, dmodel, n, P):
    """:func:`tangent_work` whose lane loops visit only the entries of NN, NNe, K, D and KG where the invariant
    or one of the lanes of ``dmodel`` is non-zero (the rest would add exact zeros: the same results, bit for bit;
    about a tenth of NN's entries are non-zero, each mode family moving one direction).  For these ``dmodel``
    only."""
    tw = tangent_work(model, n, P)
    NN, dNN, NNe, dNNe = model.NN, dmodel.NN, model.NNe, dmodel.NNe
    nn_keep = np.zeros(NN.shape, dtype=np.bool_)
    nne_keep = np.zeros(NNe.shape, dtype=np.bool_)
    k_keep = np.zeros(model.K.shape, dtype=np.bool_)
    for k in range(NN.shape[0]):
        for a in range(3):
            for i in range(NN.shape[2]):
                for j in range(NN.shape[4]):
                    nne_keep[k, a, i, j] = NNe[k, a, i, j] != 0.0 or _any(dNNe[k, a, i, j])
                    for b in range(3):
                        nn_keep[k, a, i, b, j] = NN[k, a, i, b, j] != 0.0 or _any(dNN[k, a, i, b, j])
        for i in range(NN.shape[2]):
            for j in range(NN.shape[4]):
                k_keep[k, i, j] = (model.K[k, i, j] != 0.0 or model.D[k, i, j] != 0.0 or model.KG[k, i, j] != 0.0
                                   or _any(dmodel.K[k, i, j]) or _any(dmodel.D[k, i, j])
                                   or _any(dmodel.KG[k, i, j]))
    nn_ptr, nn_col, nne_ptr, nne_col, k_ptr, k_col = _patterns(model, nn_keep, nne_keep, k_keep)
    tw.nn_ptr[:] = nn_ptr
    tw.nn_col[:] = nn_col
    tw.nne_ptr[:] = nne_ptr
    tw.nne_col[:] = nne_col
    tw.k_ptr[:] = k_ptr
    tw.k_col[:] = k_col
    return tw


# ---------------------------------------------------------------- frame operations and their lanes
@njit(cache=True)
def _rotation_rate(u0, u1, u2, angle, R):
    """d R / d angle of :func:`~om_flexarm.model.spatial.kernel._rotation` (R = c I + s [u]x + (1 - c) u u^T)."""
    c, s = np.cos(angle), np.sin(angle)
    R[0, 0] = -s + s * u0 * u0
    R[0, 1] = -c * u2 + s * u0 * u1
    R[0, 2] = c * u1 + s * u0 * u2
    R[1, 0] = c * u2 + s * u1 * u0
    R[1, 1] = -s + s * u1 * u1
    R[1, 2] = -c * u0 + s * u1 * u2
    R[2, 0] = -c * u1 + s * u2 * u0
    R[2, 1] = c * u0 + s * u2 * u1
    R[2, 2] = -s + s * u2 * u2


@njit(cache=True)
def _active(act, n_joints, N, modal_end, n):
    """The columns to visit into ``act``: joints ``0..n_joints-1``, modal columns ``N..modal_end-1``, then
    the velocity and bias columns n, n + 1; returns the count before those two."""
    c = 0
    for j in range(n_joints):
        act[c] = j
        c += 1
    for j in range(N, modal_end):
        act[c] = j
        c += 1
    act[c] = n
    act[c + 1] = n + 1
    return c


@njit(cache=True, inline="always")
def _rotate_cols(F, dF, R, dR, has_d, tmp, dtmp, act, na):
    """F <- R^T F over the columns ``act[:na]``, and its lanes (``dR`` read if ``has_d``)."""
    P = dF.shape[2]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = (R[0, 0], R[0, 1], R[0, 2], R[1, 0], R[1, 1], R[1, 2], R[2, 0],
                                                   R[2, 1], R[2, 2])
    for jj in range(na):
        j = act[jj]
        a0, a1, a2 = F[0, j], F[1, j], F[2, j]
        F[0, j] = r00 * a0 + r10 * a1 + r20 * a2
        F[1, j] = r01 * a0 + r11 * a1 + r21 * a2
        F[2, j] = r02 * a0 + r12 * a1 + r22 * a2
        if has_d:
            for p in range(P):
                b0, b1, b2 = dF[0, j, p], dF[1, j, p], dF[2, j, p]
                dF[0, j, p] = r00 * b0 + r10 * b1 + r20 * b2 + dR[0, 0, p] * a0 + dR[1, 0, p] * a1 + dR[2, 0, p] * a2
                dF[1, j, p] = r01 * b0 + r11 * b1 + r21 * b2 + dR[0, 1, p] * a0 + dR[1, 1, p] * a1 + dR[2, 1, p] * a2
                dF[2, j, p] = r02 * b0 + r12 * b1 + r22 * b2 + dR[0, 2, p] * a0 + dR[1, 2, p] * a1 + dR[2, 2, p] * a2
        else:
            for p in range(P):
                b0, b1, b2 = dF[0, j, p], dF[1, j, p], dF[2, j, p]
                dF[0, j, p] = r00 * b0 + r10 * b1 + r20 * b2
                dF[1, j, p] = r01 * b0 + r11 * b1 + r21 * b2
                dF[2, j, p] = r02 * b0 + r12 * b1 + r22 * b2


@njit(cache=True, inline="always")
def _rate_cols(F, dF, u, rate, drate, has_d, n):
    """F[:, n + 1] -= rate u x F[:, n], and its lanes."""
    P = dF.shape[2]
    x0, x1, x2 = F[0, n], F[1, n], F[2, n]
    c0 = u[1] * x2 - u[2] * x1
    c1 = u[2] * x0 - u[0] * x2
    c2 = u[0] * x1 - u[1] * x0
    F[0, n + 1] -= rate * c0
    F[1, n + 1] -= rate * c1
    F[2, n + 1] -= rate * c2
    for p in range(P):
        dF[0, n + 1, p] -= rate * (u[1] * dF[2, n, p] - u[2] * dF[1, n, p])
        dF[1, n + 1, p] -= rate * (u[2] * dF[0, n, p] - u[0] * dF[2, n, p])
        dF[2, n + 1, p] -= rate * (u[0] * dF[1, n, p] - u[1] * dF[0, n, p])
    if has_d:
        for p in range(P):
            dF[0, n + 1, p] -= drate[p] * c0
            dF[1, n + 1, p] -= drate[p] * c1
            dF[2, n + 1, p] -= drate[p] * c2


@njit(cache=True, inline="always")
def _rotate_t(tw, R, dR, u, rate, drate, has_d, act, na):
    """:func:`~om_flexarm.model.spatial.kernel._rotate` on the frame of ``tw`` and its lanes: ``dR`` (3, 3, P)
    and ``drate`` (P,) are the lanes of the rotation and of its rate when ``has_d`` (a rotation by a modal
    angle), else both are constant (a joint)."""
    Fv, Fo, dFv, dFo = tw.Fv, tw.Fo, tw.dFv, tw.dFo
    Rg, dRg, tmp3, dtmp3 = tw.Rg, tw.dRg, tw.tmp3, tw.dtmp3
    P = dRg.shape[2]
    n = Fv.shape[1] - 2
    _rotate_cols(Fv, dFv, R, dR, has_d, tw.tmp, tw.dtmp, act, na + 2)
    _rotate_cols(Fo, dFo, R, dR, has_d, tw.tmp, tw.dtmp, act, na + 2)
    for i in range(3):
        for j in range(3):
            tmp3[i, j] = Rg[i, 0] * R[0, j] + Rg[i, 1] * R[1, j] + Rg[i, 2] * R[2, j]
            r0, r1, r2 = R[0, j], R[1, j], R[2, j]
            for p in range(P):
                dtmp3[i, j, p] = dRg[i, 0, p] * r0 + dRg[i, 1, p] * r1 + dRg[i, 2, p] * r2
            if has_d:
                g0, g1, g2 = Rg[i, 0], Rg[i, 1], Rg[i, 2]
                for p in range(P):
                    dtmp3[i, j, p] += g0 * dR[0, j, p] + g1 * dR[1, j, p] + g2 * dR[2, j, p]
    for i in range(3):
        for j in range(3):
            Rg[i, j] = tmp3[i, j]
            for p in range(P):
                dRg[i, j, p] = dtmp3[i, j, p]
    if rate != 0.0 or has_d:
        _rate_cols(Fv, dFv, u, rate, drate, has_d, n)
        _rate_cols(Fo, dFo, u, rate, drate, has_d, n)
        for i in range(3):
            Fo[i, n] += rate * u[i]
        if has_d:
            for i in range(3):
                for p in range(P):
                    dFo[i, n, p] += drate[p] * u[i]


@njit(cache=True, inline="always")
def _translate_t(tw, r, dr, has_d, act, na):
    """Fv <- Fv - r~ Fo over the columns ``act[:na + 2]``, and its lanes (``dr`` (3, P) if ``has_d``)."""
    Fv, Fo, dFv, dFo = tw.Fv, tw.Fo, tw.dFv, tw.dFo
    P = dFv.shape[2]
    r0, r1, r2 = r[0], r[1], r[2]
    for jj in range(na + 2):
        j = act[jj]
        o0, o1, o2 = Fo[0, j], Fo[1, j], Fo[2, j]
        Fv[0, j] += o1 * r2 - o2 * r1
        Fv[1, j] += o2 * r0 - o0 * r2
        Fv[2, j] += o0 * r1 - o1 * r0
        for p in range(P):
            dFv[0, j, p] += dFo[1, j, p] * r2 - dFo[2, j, p] * r1
            dFv[1, j, p] += dFo[2, j, p] * r0 - dFo[0, j, p] * r2
            dFv[2, j, p] += dFo[0, j, p] * r1 - dFo[1, j, p] * r0
        if has_d:
            for p in range(P):
                dFv[0, j, p] += o1 * dr[2, p] - o2 * dr[1, p]
                dFv[1, j, p] += o2 * dr[0, p] - o0 * dr[2, p]
                dFv[2, j, p] += o0 * dr[1, p] - o1 * dr[0, p]


@njit(cache=True, inline="always")
def _cross_t(vec, dvec, ia, ib, io):
    """vec[io] = vec[ia] x vec[ib] and its lanes (rows of :class:`TangentWork`'s vec, dvec)."""
    P = dvec.shape[2]
    a0, a1, a2 = vec[ia, 0], vec[ia, 1], vec[ia, 2]
    b0, b1, b2 = vec[ib, 0], vec[ib, 1], vec[ib, 2]
    for p in range(P):
        da0, da1, da2 = dvec[ia, 0, p], dvec[ia, 1, p], dvec[ia, 2, p]
        db0, db1, db2 = dvec[ib, 0, p], dvec[ib, 1, p], dvec[ib, 2, p]
        dvec[io, 0, p] = da1 * b2 - da2 * b1 + a1 * db2 - a2 * db1
        dvec[io, 1, p] = da2 * b0 - da0 * b2 + a2 * db0 - a0 * db2
        dvec[io, 2, p] = da0 * b1 - da1 * b0 + a0 * db1 - a1 * db0
    vec[io, 0] = a1 * b2 - a2 * b1
    vec[io, 1] = a2 * b0 - a0 * b2
    vec[io, 2] = a0 * b1 - a1 * b0


@njit(cache=True, inline="always")
def _gravity_t(tw, gravity):
    """g = Rg^T gravity in the frame, and its lanes (row _G)."""
    vec, dvec, Rg, dRg = tw.vec, tw.dvec, tw.Rg, tw.dRg
    P = dvec.shape[2]
    for i in range(3):
        vec[_G, i] = Rg[0, i] * gravity[0] + Rg[1, i] * gravity[1] + Rg[2, i] * gravity[2]
        for p in range(P):
            dvec[_G, i, p] = dRg[0, i, p] * gravity[0] + dRg[1, i, p] * gravity[1] + dRg[2, i, p] * gravity[2]


@njit(cache=True, inline="always")
def _accumulate_t(M, f, dM, df, Fv, Fo, dFv, dFo, Mz, dMz, force, dforce, nz, off, mk, G, dG, act, na, has_dz):
    """M += T^T Mz T and f += T^T force (upper triangle of M) for ``T = [Fv; Fo; E]`` over the columns
    ``act[:na]``, E the identity rows of the modal columns ``off..off + mk - 1`` (rows 6.. of Mz), and the lanes;
    ``dMz`` is read if ``has_dz`` (the link body; a tip body's Mb has no lanes).  One lane loop per entry."""
    P = dM.shape[2]
    # G = Mz T (nz, columns) and dG = dMz T + Mz dT
    for a in range(nz):
        z0, z1, z2, z3, z4, z5 = Mz[a, 0], Mz[a, 1], Mz[a, 2], Mz[a, 3], Mz[a, 4], Mz[a, 5]
        for jj in range(na):
            j = act[jj]
            v0, v1, v2, o0, o1, o2 = Fv[0, j], Fv[1, j], Fv[2, j], Fo[0, j], Fo[1, j], Fo[2, j]
            s = z0 * v0 + z1 * v1 + z2 * v2 + z3 * o0 + z4 * o1 + z5 * o2
            own = off <= j < off + mk
            if own:
                s += Mz[a, 6 + j - off]
            G[a, j] = s
            if has_dz:
                for p in range(P):
                    dG[a, j, p] = (z0 * dFv[0, j, p] + z1 * dFv[1, j, p] + z2 * dFv[2, j, p] + z3 * dFo[0, j, p]
                                   + z4 * dFo[1, j, p] + z5 * dFo[2, j, p]
                                   + dMz[a, 0, p] * v0 + dMz[a, 1, p] * v1 + dMz[a, 2, p] * v2
                                   + dMz[a, 3, p] * o0 + dMz[a, 4, p] * o1 + dMz[a, 5, p] * o2)
                if own:
                    c = 6 + j - off
                    for p in range(P):
                        dG[a, j, p] += dMz[a, c, p]
            else:
                for p in range(P):
                    dG[a, j, p] = (z0 * dFv[0, j, p] + z1 * dFv[1, j, p] + z2 * dFv[2, j, p] + z3 * dFo[0, j, p]
                                   + z4 * dFo[1, j, p] + z5 * dFo[2, j, p])
    e0, e1, e2, e3, e4, e5 = force[0], force[1], force[2], force[3], force[4], force[5]
    for ii in range(na):
        i = act[ii]
        own = off <= i < off + mk
        r = 6 + i - off
        t0, t1, t2, t3, t4, t5 = Fv[0, i], Fv[1, i], Fv[2, i], Fo[0, i], Fo[1, i], Fo[2, i]
        s = t0 * e0 + t1 * e1 + t2 * e2 + t3 * e3 + t4 * e4 + t5 * e5
        if own:
            s += force[r]
        f[i] += s
        for p in range(P):
            df[i, p] += (dFv[0, i, p] * e0 + dFv[1, i, p] * e1 + dFv[2, i, p] * e2 + dFo[0, i, p] * e3
                         + dFo[1, i, p] * e4 + dFo[2, i, p] * e5
                         + t0 * dforce[0, p] + t1 * dforce[1, p] + t2 * dforce[2, p] + t3 * dforce[3, p]
                         + t4 * dforce[4, p] + t5 * dforce[5, p])
        if own:
            for p in range(P):
                df[i, p] += dforce[r, p]
        for jj in range(ii, na):
            j = act[jj]
            g0, g1, g2, g3, g4, g5 = G[0, j], G[1, j], G[2, j], G[3, j], G[4, j], G[5, j]
            s = t0 * g0 + t1 * g1 + t2 * g2 + t3 * g3 + t4 * g4 + t5 * g5
            if own:
                s += G[r, j]
            M[i, j] += s
            for p in range(P):
                dM[i, j, p] += (dFv[0, i, p] * g0 + dFv[1, i, p] * g1 + dFv[2, i, p] * g2 + dFo[0, i, p] * g3
                                + dFo[1, i, p] * g4 + dFo[2, i, p] * g5
                                + t0 * dG[0, j, p] + t1 * dG[1, j, p] + t2 * dG[2, j, p] + t3 * dG[3, j, p]
                                + t4 * dG[4, j, p] + t5 * dG[5, j, p])
            if own:
                for p in range(P):
                    dM[i, j, p] += dG[r, j, p]


@njit(cache=True, inline="always")
def _residual_t(tw, Fv, Fo, dFv, dFo, Mz, dMz, force, dforce, nz, off, mk, act, na, has_dz):
    """dr += d(T^T (Mz T y_dot - force)) at fixed ``y_dot = tw.acc`` for ``T = [Fv; Fo; E]`` over the columns
    ``act[:na]`` (E as in :func:`_accumulate_t`): the body's share of the residual's lanes without its mass
    matrix, ``dT^T z + T^T (dMz T y_dot + Mz dT y_dot - dforce)``, ``z = Mz T y_dot - force``; ``dMz`` is read
    if ``has_dz``."""
    acc, dr, alpha, dalpha, z, dz = tw.acc, tw.dr, tw.alpha, tw.dalpha, tw.z, tw.dz
    P = dr.shape[1]
    for a in range(6):
        alpha[a] = 0.0
        for p in range(P):
            dalpha[a, p] = 0.0
    for jj in range(na):
        j = act[jj]
        c = acc[j]
        for a in range(3):
            alpha[a] += Fv[a, j] * c
            alpha[3 + a] += Fo[a, j] * c
            for p in range(P):
                dalpha[a, p] += dFv[a, j, p] * c
                dalpha[3 + a, p] += dFo[a, j, p] * c
    for i in range(mk):
        alpha[6 + i] = acc[off + i]
    for a in range(nz):
        s = -force[a]
        for b in range(nz):
            s += Mz[a, b] * alpha[b]
        z[a] = s
        z0, z1, z2, z3, z4, z5 = Mz[a, 0], Mz[a, 1], Mz[a, 2], Mz[a, 3], Mz[a, 4], Mz[a, 5]
        for p in range(P):
            dz[a, p] = (z0 * dalpha[0, p] + z1 * dalpha[1, p] + z2 * dalpha[2, p] + z3 * dalpha[3, p]
                        + z4 * dalpha[4, p] + z5 * dalpha[5, p] - dforce[a, p])
        if has_dz:
            for b in range(nz):
                al = alpha[b]
                for p in range(P):
                    dz[a, p] += dMz[a, b, p] * al
    e0, e1, e2, e3, e4, e5 = z[0], z[1], z[2], z[3], z[4], z[5]
    for ii in range(na):
        i = act[ii]
        t0, t1, t2, t3, t4, t5 = Fv[0, i], Fv[1, i], Fv[2, i], Fo[0, i], Fo[1, i], Fo[2, i]
        for p in range(P):
            dr[i, p] += (dFv[0, i, p] * e0 + dFv[1, i, p] * e1 + dFv[2, i, p] * e2 + dFo[0, i, p] * e3
                         + dFo[1, i, p] * e4 + dFo[2, i, p] * e5
                         + t0 * dz[0, p] + t1 * dz[1, p] + t2 * dz[2, p] + t3 * dz[3, p] + t4 * dz[4, p]
                         + t5 * dz[5, p])
        if off <= i < off + mk:
            r = 6 + i - off
            for p in range(P):
                dr[i, p] += dz[r, p]


# ---------------------------------------------------------------- the equations of motion and their lanes
@njit(cache=True)
def _equations_t(model, dmodel, work, tw, theta, eta, deta, thd, etad, detad, residual):
    """:func:`eom_tangent`, or with ``residual`` :func:`residual_tangent` (``work`` untouched then)."""
    n_modes, eta_start, has_tip_body = model.n_modes, model.eta_start, model.has_tip_body
    has_offset, has_offset_rotation, tip_rotates = model.has_offset, model.has_offset_rotation, model.tip_rotates
    length_m, mass, Ipt_, tip_mass, tip_offset = model.length_m, model.m, model.Ipt, model.tip_mass, model.tip_offset
    SN, XN, NN, NNe, Mee, tI = model.SN, model.XN, model.NN, model.NNe, model.Mee, model.tI
    Ntip, Ctip, Mb, K, D, KG = model.N_tip, model.C_tip, model.Mb, model.K, model.D, model.KG
    axis, offset_m, offset_rotation = model.axis, model.offset_m, model.offset_rotation
    base, gravity, stiffening = model.base_rotation, model.gravity, model.geometric_stiffening
    dmass, dsx, dI0, dIpt = dmodel.m, dmodel.sx, dmodel.I0, dmodel.Ipt
    dSN, dXN, dNN, dNNe, dMee, dtI = dmodel.SN, dmodel.XN, dmodel.NN, dmodel.NNe, dmodel.Mee, dmodel.tI
    dNtip, dCtip, dK, dD, dKG = dmodel.N_tip, dmodel.C_tip, dmodel.K, dmodel.D, dmodel.KG
    M, f, dM, df = work.M, work.f, tw.dM, tw.df
    Fv, Fo, dFv, dFo = tw.Fv, tw.Fo, tw.dFv, tw.dFo
    U, dU, Vd, dVd = tw.U, tw.dU, tw.Vd, tw.dVd
    P2, dP2, A, dA, O2, dO2 = tw.P2, tw.dP2, tw.A, tw.dA, tw.O2, tw.dO2
    Mz, dMz, h, dh, force, dforce = tw.Mz, tw.dMz, tw.h, tw.dh, tw.force, tw.dforce
    vec, dvec, ds, act = tw.vec, tw.dvec, tw.ds, tw.act
    R, Rp, dR, axes = tw.R, tw.Rp, tw.dR, tw.axes
    N = n_modes.shape[0]
    mm = SN.shape[2]
    n = M.shape[0]
    P = df.shape[1]
    if residual:
        for i in range(n):
            for p in range(P):
                tw.dr[i, p] = 0.0
    else:
        for i in range(n):
            f[i] = 0.0
            for p in range(P):
                df[i, p] = 0.0
            for j in range(n):
                M[i, j] = 0.0
                for p in range(P):
                    dM[i, j, p] = 0.0
    for a in range(3):
        for j in range(n + 2):
            Fv[a, j] = 0.0
            Fo[a, j] = 0.0
            for p in range(P):
                dFv[a, j, p] = 0.0
                dFo[a, j, p] = 0.0
        for b in range(3):
            tw.Rg[a, b] = base[a, b]
            for p in range(P):
                tw.dRg[a, b, p] = 0.0
    for k in range(N):
        mk, off = n_modes[k], eta_start[k]
        eo = off - N
        # ---------------- joint: offset, fixed rotation, revolute rotation (no lanes of their own)
        na = _active(act, k, N, off, n)
        if has_offset[k]:
            _translate_t(tw, offset_m[k], tw.zero3, False, act, na)
        if has_offset_rotation[k]:
            _rotate_t(tw, offset_rotation[k], dR, axes[0], 0.0, tw.zeroP, False, act, na)
        u = axis[k]
        _rotation(u[0], u[1], u[2], theta[k], R)
        _rotate_t(tw, R, dR, u, thd[k], tw.zeroP, False, act, na)
        for i in range(3):
            Fo[i, k] += u[i]
        na = _active(act, k + 1, N, off + mk, n)
        _gravity_t(tw, gravity)
        # ---------------- link body
        m, sx, I0, Ipt = mass[k], model.sx[k], model.I0[k], Ipt_[k]
        for a in range(3):
            vec[_V, a], vec[_OM, a], vec[_AV, a], vec[_AO, a] = Fv[a, n], Fo[a, n], Fv[a, n + 1], Fo[a, n + 1]
            for p in range(P):
                dvec[_V, a, p] = dFv[a, n, p]
                dvec[_OM, a, p] = dFo[a, n, p]
                dvec[_AV, a, p] = dFv[a, n + 1, p]
                dvec[_AO, a, p] = dFo[a, n + 1, p]
        for a in range(3):
            s_ = 0.0
            sd_ = 0.0
            x_ = 0.0
            xd_ = 0.0
            for p in range(P):
                dvec[_S, a, p] = 0.0
                dvec[_SNQD, a, p] = 0.0
                dvec[_XNQ, a, p] = 0.0
                dvec[_XNQD, a, p] = 0.0
            for i in range(mk):
                qi = eta[eo + i]
                qdi = etad[eo + i]
                sn = SN[k, a, i]
                xn = XN[k, a, i]
                s_ += sn * qi
                sd_ += sn * qdi
                x_ += xn * qi
                xd_ += xn * qdi
                for p in range(P):
                    dsn = dSN[k, a, i, p]
                    dxn = dXN[k, a, i, p]
                    dqi = deta[eo + i, p]
                    dqdi = detad[eo + i, p]
                    dvec[_S, a, p] += dsn * qi + sn * dqi
                    dvec[_SNQD, a, p] += dsn * qdi + sn * dqdi
                    dvec[_XNQ, a, p] += dxn * qi + xn * dqi
                    dvec[_XNQD, a, p] += dxn * qdi + xn * dqdi
            vec[_S, a], vec[_SNQD, a], vec[_XNQ, a], vec[_XNQD, a] = s_, sd_, x_, xd_
        vec[_S, 0] += sx
        for p in range(P):
            dvec[_S, 0, p] += dsx[k, p]
        # U[a,i,b] = sum_j NN[a,i,b,j] q_j, Vd the same with eta_dot; the lanes over the pattern's columns
        nn_ptr, nn_col = tw.nn_ptr, tw.nn_col
        for a in range(3):
            for i in range(mk):
                for b in range(3):
                    su = 0.0
                    sv = 0.0
                    for j in range(mk):
                        w = NN[k, a, i, b, j]
                        su += w * eta[eo + j]
                        sv += w * etad[eo + j]
                    U[a, i, b] = su
                    Vd[a, i, b] = sv
                    for p in range(P):
                        dU[a, i, b, p] = 0.0
                        dVd[a, i, b, p] = 0.0
                    r = (a * mm + i) * 3 + b
                    for c in range(nn_ptr[k, r], nn_ptr[k, r + 1]):
                        j = nn_col[k, c]
                        w = NN[k, a, i, b, j]
                        qj = eta[eo + j]
                        qdj = etad[eo + j]
                        for p in range(P):
                            dw = dNN[k, a, i, b, j, p]
                            dU[a, i, b, p] += dw * qj + w * deta[eo + j, p]
                            dVd[a, i, b, p] += dw * qdj + w * detad[eo + j, p]
        for a in range(3):
            for b in range(3):
                sp = 0.0
                sa = 0.0
                for p in range(P):
                    dP2[a, b, p] = 0.0
                    dA[a, b, p] = 0.0
                for i in range(mk):
                    qi = eta[eo + i]
                    u_ = U[a, i, b]
                    v_ = Vd[a, i, b]
                    sp += qi * u_
                    sa += qi * v_
                    for p in range(P):
                        dqi = deta[eo + i, p]
                        dP2[a, b, p] += dqi * u_ + qi * dU[a, i, b, p]
                        dA[a, b, p] += dqi * v_ + qi * dVd[a, i, b, p]
                P2[a, b] = sp
                A[a, b] = sa
        P2[0, 0] += I0
        for p in range(P):
            dP2[0, 0, p] += dI0[k, p]
        for a in range(3):
            P2[0, a] += vec[_XNQ, a]
            P2[a, 0] += vec[_XNQ, a]
            A[0, a] += vec[_XNQD, a]
            for p in range(P):
                dP2[0, a, p] += dvec[_XNQ, a, p]
                dP2[a, 0, p] += dvec[_XNQ, a, p]
                dA[0, a, p] += dvec[_XNQD, a, p]
        tr = P2[0, 0] + P2[1, 1] + P2[2, 2]
        for p in range(P):
            ds[_TR, p] = dP2[0, 0, p] + dP2[1, 1, p] + dP2[2, 2, p]
        nz = 6 + mk
        for a in range(nz):
            for b in range(nz):
                Mz[a, b] = 0.0
                for p in range(P):
                    dMz[a, b, p] = 0.0
        for a in range(3):
            Mz[a, a] = m
            for p in range(P):
                dMz[a, a, p] = dmass[k, p]
            for b in range(3):
                Mz[3 + a, 3 + b] = -P2[a, b]
                for p in range(P):
                    dMz[3 + a, 3 + b, p] = -dP2[a, b, p]
            Mz[3 + a, 3 + a] += tr
            for p in range(P):
                dMz[3 + a, 3 + a, p] += ds[_TR, p]
        Mz[3, 3] += Ipt
        for p in range(P):
            dMz[3, 3, p] += dIpt[k, p]
        # -S~ and S~
        S0, S1, S2 = vec[_S, 0], vec[_S, 1], vec[_S, 2]
        Mz[0, 4], Mz[0, 5], Mz[1, 3], Mz[1, 5], Mz[2, 3], Mz[2, 4] = S2, -S1, -S2, S0, S1, -S0
        Mz[4, 0], Mz[5, 0], Mz[3, 1], Mz[5, 1], Mz[3, 2], Mz[4, 2] = S2, -S1, -S2, S0, S1, -S0
        for p in range(P):
            d0, d1, d2 = dvec[_S, 0, p], dvec[_S, 1, p], dvec[_S, 2, p]
            dMz[0, 4, p], dMz[0, 5, p], dMz[1, 3, p], dMz[1, 5, p], dMz[2, 3, p], dMz[2, 4, p] = d2, -d1, -d2, d0, d1, -d0
            dMz[4, 0, p], dMz[5, 0, p], dMz[3, 1, p], dMz[5, 1, p], dMz[3, 2, p], dMz[4, 2, p] = d2, -d1, -d2, d0, d1, -d0
        for j in range(mk):
            for a in range(3):
                Mz[a, 6 + j] = SN[k, a, j]
                Mz[6 + j, a] = SN[k, a, j]
                for p in range(P):
                    dMz[a, 6 + j, p] = dSN[k, a, j, p]
                    dMz[6 + j, a, p] = dSN[k, a, j, p]
                s_ = 0.0
                for p in range(P):
                    dMz[3 + a, 6 + j, p] = 0.0
                for i in range(mk):
                    s_ += eta[eo + i] * NNe[k, a, i, j]
                r = 3 * j + a
                for c in range(tw.nne_ptr[k, r], tw.nne_ptr[k, r + 1]):
                    i = tw.nne_col[k, c]
                    qi = eta[eo + i]
                    w = NNe[k, a, i, j]
                    for p in range(P):
                        dMz[3 + a, 6 + j, p] += deta[eo + i, p] * w + qi * dNNe[k, a, i, j, p]
                if a == 0:
                    s_ += tI[k, j]
                    for p in range(P):
                        dMz[3, 6 + j, p] += dtI[k, j, p]
                elif a == 1:
                    s_ -= XN[k, 2, j]
                    for p in range(P):
                        dMz[4, 6 + j, p] -= dXN[k, 2, j, p]
                else:
                    s_ += XN[k, 1, j]
                    for p in range(P):
                        dMz[5, 6 + j, p] += dXN[k, 1, j, p]
                Mz[3 + a, 6 + j] = s_
                Mz[6 + j, 3 + a] = s_
                for p in range(P):
                    dMz[6 + j, 3 + a, p] = dMz[3 + a, 6 + j, p]
            for i in range(mk):
                Mz[6 + i, 6 + j] = Mee[k, i, j]
                for p in range(P):
                    dMz[6 + i, 6 + j, p] = dMee[k, i, j, p]
        # velocity products
        _cross_t(vec, dvec, _OM, _V, _WXW)
        om0, om1, om2 = vec[_OM, 0], vec[_OM, 1], vec[_OM, 2]
        for a in range(3):
            vec[_JOM, a] = Mz[3 + a, 3] * om0 + Mz[3 + a, 4] * om1 + Mz[3 + a, 5] * om2
            for p in range(P):
                dvec[_JOM, a, p] = (dMz[3 + a, 3, p] * om0 + Mz[3 + a, 3] * dvec[_OM, 0, p]
                                    + dMz[3 + a, 4, p] * om1 + Mz[3 + a, 4] * dvec[_OM, 1, p]
                                    + dMz[3 + a, 5, p] * om2 + Mz[3 + a, 5] * dvec[_OM, 2, p])
        vec[_JOM, 0] -= Ipt * om0                                  # the beam's own inertia about the origin
        Hx = Ipt * om0
        for p in range(P):
            dvec[_JOM, 0, p] -= dIpt[k, p] * om0 + Ipt * dvec[_OM, 0, p]
            ds[_HX, p] = dIpt[k, p] * om0 + Ipt * dvec[_OM, 0, p]
        for i in range(mk):
            t_ = tI[k, i]
            qdi = etad[eo + i]
            Hx += t_ * qdi
            for p in range(P):
                ds[_HX, p] += dtI[k, i, p] * qdi + t_ * detad[eo + i, p]
        _cross_t(vec, dvec, _OM, _S, _C3)
        _cross_t(vec, dvec, _OM, _C3, _D3)
        _cross_t(vec, dvec, _OM, _SNQD, _E3)
        for a in range(3):
            h[a] = m * vec[_WXW, a] + vec[_D3, a] + 2.0 * vec[_E3, a]
            for p in range(P):
                dh[a, p] = (dmass[k, p] * vec[_WXW, a] + m * dvec[_WXW, a, p] + dvec[_D3, a, p]
                            + 2.0 * dvec[_E3, a, p])
        _cross_t(vec, dvec, _S, _WXW, _C3)
        _cross_t(vec, dvec, _OM, _JOM, _D3)
        trA = A[0, 0] + A[1, 1] + A[2, 2]
        for p in range(P):
            ds[_TRA, p] = dA[0, 0, p] + dA[1, 1, p] + dA[2, 2, p]
        for a in range(3):
            oma = vec[_OM, a]
            ATom = A[0, a] * om0 + A[1, a] * om1 + A[2, a] * om2
            h[3 + a] = vec[_C3, a] + vec[_D3, a] + 2.0 * (oma * trA - ATom)
            for p in range(P):
                dATom = (dA[0, a, p] * om0 + A[0, a] * dvec[_OM, 0, p] + dA[1, a, p] * om1
                         + A[1, a] * dvec[_OM, 1, p] + dA[2, a, p] * om2 + A[2, a] * dvec[_OM, 2, p])
                dh[3 + a, p] = (dvec[_C3, a, p] + dvec[_D3, a, p]
                                + 2.0 * (dvec[_OM, a, p] * trA + oma * ds[_TRA, p] - dATom))
        h[4] += Hx * om2
        h[5] -= Hx * om1
        for p in range(P):
            dh[4, p] += ds[_HX, p] * om2 + Hx * dvec[_OM, 2, p]
            dh[5, p] -= ds[_HX, p] * om1 + Hx * dvec[_OM, 1, p]
        oo = om0 * om0 + om1 * om1 + om2 * om2
        for p in range(P):
            ds[_OO, p] = 2.0 * (om0 * dvec[_OM, 0, p] + om1 * dvec[_OM, 1, p] + om2 * dvec[_OM, 2, p])
        for a in range(3):
            for b in range(3):
                O2[a, b] = vec[_OM, a] * vec[_OM, b]
                for p in range(P):
                    dO2[a, b, p] = dvec[_OM, a, p] * vec[_OM, b] + vec[_OM, a] * dvec[_OM, b, p]
            O2[a, a] -= oo
            for p in range(P):
                dO2[a, a, p] -= ds[_OO, p]
        # W = om~ (skew): W[0,1] = -om2, W[0,2] = om1, W[1,0] = om2, W[1,2] = -om0, W[2,0] = -om1, W[2,1] = om0
        for i in range(mk):
            s_ = 0.0
            for p in range(P):
                dh[6 + i, p] = 0.0
            for a in range(3):
                sn = SN[k, a, i]
                xn = XN[k, a, i]
                wa = vec[_WXW, a]
                o2a = O2[a, 0]
                s_ += sn * wa + o2a * xn
                for p in range(P):
                    dh[6 + i, p] += (dSN[k, a, i, p] * wa + sn * dvec[_WXW, a, p] + dO2[a, 0, p] * xn
                                     + o2a * dXN[k, a, i, p])
                for b in range(3):
                    o2 = O2[a, b]
                    u_ = U[a, i, b]
                    s_ += o2 * u_
                    for p in range(P):
                        dh[6 + i, p] += dO2[a, b, p] * u_ + o2 * dU[a, i, b, p]
            # 2 W[a, b] Vd[a, i, b] over the six non-zero entries of W
            s_ += 2.0 * (-om2 * Vd[0, i, 1] + om1 * Vd[0, i, 2] + om2 * Vd[1, i, 0] - om0 * Vd[1, i, 2]
                         - om1 * Vd[2, i, 0] + om0 * Vd[2, i, 1])
            for p in range(P):
                do0, do1, do2 = dvec[_OM, 0, p], dvec[_OM, 1, p], dvec[_OM, 2, p]
                dh[6 + i, p] += 2.0 * (-do2 * Vd[0, i, 1] - om2 * dVd[0, i, 1, p] + do1 * Vd[0, i, 2]
                                       + om1 * dVd[0, i, 2, p] + do2 * Vd[1, i, 0] + om2 * dVd[1, i, 0, p]
                                       - do0 * Vd[1, i, 2] - om0 * dVd[1, i, 2, p] - do1 * Vd[2, i, 0]
                                       - om1 * dVd[2, i, 0, p] + do0 * Vd[2, i, 1] + om0 * dVd[2, i, 1, p])
            h[6 + i] = s_
        for a in range(nz):
            s_ = -h[a]
            for p in range(P):
                dforce[a, p] = -dh[a, p]
            for b in range(3):
                z0 = Mz[a, b]
                z1 = Mz[a, 3 + b]
                av = vec[_AV, b]
                ao = vec[_AO, b]
                s_ -= z0 * av + z1 * ao
                for p in range(P):
                    dforce[a, p] -= (dMz[a, b, p] * av + z0 * dvec[_AV, b, p] + dMz[a, 3 + b, p] * ao
                                     + z1 * dvec[_AO, b, p])
            force[a] = s_
        _cross_t(vec, dvec, _S, _G, _C3)
        for a in range(3):
            ga = vec[_G, a]
            force[a] += m * ga
            force[3 + a] += vec[_C3, a]
            for p in range(P):
                dforce[a, p] += dmass[k, p] * ga + m * dvec[_G, a, p]
                dforce[3 + a, p] += dvec[_C3, a, p]
        stiff_rate = (om1 * om1 + om2 * om2) if stiffening else 0.0
        for p in range(P):
            ds[_SR, p] = 2.0 * (om1 * dvec[_OM, 1, p] + om2 * dvec[_OM, 2, p]) if stiffening else 0.0
        for i in range(mk):
            s_ = 0.0
            for a in range(3):
                sn = SN[k, a, i]
                ga = vec[_G, a]
                s_ += sn * ga
                for p in range(P):
                    dforce[6 + i, p] += dSN[k, a, i, p] * ga + sn * dvec[_G, a, p]
            for j in range(mk):
                s_ -= (K[k, i, j] + stiff_rate * KG[k, i, j]) * eta[eo + j] + D[k, i, j] * etad[eo + j]
            for c in range(tw.k_ptr[k, i], tw.k_ptr[k, i + 1]):
                j = tw.k_col[k, c]
                kij = K[k, i, j] + stiff_rate * KG[k, i, j]
                qj = eta[eo + j]
                qdj = etad[eo + j]
                dij = D[k, i, j]
                gij = KG[k, i, j]
                for p in range(P):
                    dforce[6 + i, p] -= ((dK[k, i, j, p] + ds[_SR, p] * gij + stiff_rate * dKG[k, i, j, p]) * qj
                                         + kij * deta[eo + j, p] + dD[k, i, j, p] * qdj + dij * detad[eo + j, p])
            force[6 + i] += s_
        if residual:
            _residual_t(tw, Fv, Fo, dFv, dFo, Mz, dMz, force, dforce, nz, off, mk, act, na, True)
        else:
            _accumulate_t(M, f, dM, df, Fv, Fo, dFv, dFo, Mz, dMz, force, dforce, nz, off, mk, tw.G, tw.dG, act,
                          na, True)
        # ---------------- tip frame: deformed tip node position and rotations z, y, x
        for a in range(3):
            s_ = 0.0
            sd_ = 0.0
            for p in range(P):
                dvec[_P, a, p] = 0.0
                dvec[_PD, a, p] = 0.0
            for i in range(mk):
                nt = Ntip[k, a, i]
                qi = eta[eo + i]
                qdi = etad[eo + i]
                s_ += nt * qi
                sd_ += nt * qdi
                for p in range(P):
                    dnt = dNtip[k, a, i, p]
                    dvec[_P, a, p] += dnt * qi + nt * deta[eo + i, p]
                    dvec[_PD, a, p] += dnt * qdi + nt * detad[eo + i, p]
            vec[_P, a], vec[_PD, a] = s_, sd_
        vec[_P, 0] += length_m[k]
        _translate_t(tw, vec[_P], dvec[_P], True, act, na)
        for a in range(3):
            vec[_OM, a] = Fo[a, n]
            for p in range(P):
                dvec[_OM, a, p] = dFo[a, n, p]
        _cross_t(vec, dvec, _OM, _PD, _C3)
        for a in range(3):
            Fv[a, n] += vec[_PD, a]
            Fv[a, n + 1] += vec[_C3, a]
            for p in range(P):
                dFv[a, n, p] += dvec[_PD, a, p]
                dFv[a, n + 1, p] += dvec[_C3, a, p]
            for i in range(mk):
                Fv[a, off + i] += Ntip[k, a, i]
                for p in range(P):
                    dFv[a, off + i, p] += dNtip[k, a, i, p]
        for ax in (2, 1, 0):
            if tip_rotates[k, ax]:
                ang = 0.0
                rate = 0.0
                for p in range(P):
                    ds[_ANG, p] = 0.0
                    ds[_RATE, p] = 0.0
                for i in range(mk):
                    c_ = Ctip[k, ax, i]
                    qi = eta[eo + i]
                    qdi = etad[eo + i]
                    ang += c_ * qi
                    rate += c_ * qdi
                    for p in range(P):
                        dc = dCtip[k, ax, i, p]
                        ds[_ANG, p] += dc * qi + c_ * deta[eo + i, p]
                        ds[_RATE, p] += dc * qdi + c_ * detad[eo + i, p]
                u = axes[ax]
                _rotation(u[0], u[1], u[2], ang, R)
                _rotation_rate(u[0], u[1], u[2], ang, Rp)
                for i in range(3):
                    for j in range(3):
                        rp = Rp[i, j]
                        for p in range(P):
                            dR[i, j, p] = rp * ds[_ANG, p]
                _rotate_t(tw, R, dR, u, rate, ds[_RATE], True, act, na)
                for i in range(mk):
                    Fo[ax, off + i] += Ctip[k, ax, i]
                    for p in range(P):
                        dFo[ax, off + i, p] += dCtip[k, ax, i, p]
        # ---------------- tip body (its mass, offset and inertia have no lanes)
        if has_tip_body[k]:
            mt = tip_mass[k]
            Mbk = Mb[k]
            _gravity_t(tw, gravity)
            for a in range(3):
                vec[_V, a], vec[_OM, a], vec[_P, a] = Fv[a, n], Fo[a, n], tip_offset[k, a]
                for p in range(P):
                    dvec[_V, a, p] = dFv[a, n, p]
                    dvec[_OM, a, p] = dFo[a, n, p]
                    dvec[_P, a, p] = 0.0
            _cross_t(vec, dvec, _OM, _V, _WXW)
            _cross_t(vec, dvec, _OM, _P, _C3)
            _cross_t(vec, dvec, _OM, _C3, _D3)
            for a in range(3):
                h[a] = mt * (vec[_WXW, a] + vec[_D3, a])
                for p in range(P):
                    dh[a, p] = mt * (dvec[_WXW, a, p] + dvec[_D3, a, p])
            _cross_t(vec, dvec, _P, _WXW, _C3)
            om0, om1, om2 = vec[_OM, 0], vec[_OM, 1], vec[_OM, 2]
            for a in range(3):
                b0, b1, b2 = Mbk[3 + a, 3], Mbk[3 + a, 4], Mbk[3 + a, 5]
                vec[_JOM, a] = b0 * om0 + b1 * om1 + b2 * om2
                for p in range(P):
                    dvec[_JOM, a, p] = b0 * dvec[_OM, 0, p] + b1 * dvec[_OM, 1, p] + b2 * dvec[_OM, 2, p]
            _cross_t(vec, dvec, _OM, _JOM, _D3)
            _cross_t(vec, dvec, _P, _G, _E3)
            for a in range(3):
                h[3 + a] = mt * vec[_C3, a] + vec[_D3, a]
                for p in range(P):
                    dh[3 + a, p] = mt * dvec[_C3, a, p] + dvec[_D3, a, p]
            for a in range(6):
                s_ = -h[a]
                for p in range(P):
                    dforce[a, p] = -dh[a, p]
                for b in range(3):
                    z0 = Mbk[a, b]
                    z1 = Mbk[a, 3 + b]
                    s_ -= z0 * Fv[b, n + 1] + z1 * Fo[b, n + 1]
                    for p in range(P):
                        dforce[a, p] -= z0 * dFv[b, n + 1, p] + z1 * dFo[b, n + 1, p]
                force[a] = s_
            for a in range(3):
                force[a] += mt * vec[_G, a]
                force[3 + a] += mt * vec[_E3, a]
                for p in range(P):
                    dforce[a, p] += mt * dvec[_G, a, p]
                    dforce[3 + a, p] += mt * dvec[_E3, a, p]
            if residual:
                _residual_t(tw, Fv, Fo, dFv, dFo, Mbk, dMz, force, dforce, 6, off, 0, act, na, False)
            else:
                _accumulate_t(M, f, dM, df, Fv, Fo, dFv, dFo, Mbk, dMz, force, dforce, 6, off, 0, tw.G, tw.dG, act,
                              na, False)
    if not residual:
        for i in range(n):
            for j in range(i):
                M[i, j] = M[j, i]
                for p in range(P):
                    dM[i, j, p] = dM[j, i, p]


@njit(cache=True)
def eom_tangent(model, dmodel, work, tw, theta, eta, deta, thd, etad, detad):
    """:func:`~om_flexarm.model.spatial.kernel.eom` of ``model`` into ``work`` (M, f) and its derivatives along
    the lanes into ``tw.dM`` (n, n, P), ``tw.df`` (n, P): ``dmodel`` the invariants' lanes (:func:`lanes`),
    ``deta``, ``detad`` (n_modes, P) the modal state's; the joint motion is prescribed (no lanes)."""
    _equations_t(model, dmodel, work, tw, theta, eta, deta, thd, etad, detad, False)


@njit(cache=True)
def residual_tangent(model, dmodel, work, tw, theta, eta, deta, thd, etad, detad):
    """The lanes of the residual ``r = M(q) y_dot - f(q, v)`` of the equations of motion at fixed generalised
    accelerations ``y_dot = tw.acc`` into ``tw.dr`` (n, P): ``dM y_dot - df`` without forming dM, each body's
    share ``T^T (Mz T y_dot - force)`` differentiated directly (one pass, about n times fewer lane operations
    than :func:`eom_tangent`'s dM); arguments as :func:`eom_tangent`'s (``work`` is not written)."""
    _equations_t(model, dmodel, work, tw, theta, eta, deta, thd, etad, detad, True)


# ---------------------------------------------------------------- prescribed joint motion: rates and torques
@njit(cache=True, inline="always")
def _modal_solve(model, work, tw, x, theta_ddot, out):
    """The real rates ``[eta_dot, eta_ddot]`` into ``out`` from ``M_ff eta_ddot = f_f - M_fr theta_ddot`` (work's
    M, f) by LDL^T (the factor left in ``tw.wsL`` for the lanes), and ``tw.acc = [theta_ddot, eta_ddot]``."""
    N = model.n_modes.shape[0]
    nm = x.shape[0] // 2
    M, f, rhs, acc = work.M, work.f, tw.rhs, tw.acc
    for i in range(nm):
        s = f[N + i]
        for j in range(N):
            s -= M[N + i, j] * theta_ddot[j]
        rhs[i] = s
        out[i] = x[nm + i]
    chol_solve(M, rhs, N, N + nm, tw.wsL, out[nm:])
    for j in range(N):
        acc[j] = theta_ddot[j]
    for i in range(nm):
        acc[N + i] = out[nm + i]


@njit(cache=True, inline="always")
def _modal_lanes(model, tw, dx, dout):
    """``d eta_ddot = -M_ff^-1 dr_f`` (the lanes of the residual in ``tw.dr``, the factor in ``tw.wsL``) and
    ``d eta_dot`` into ``dout`` (ns, P)."""
    N = model.n_modes.shape[0]
    nm = dx.shape[0] // 2
    P = dx.shape[1]
    col, sol, dr = tw.col, tw.sol, tw.dr
    for i in range(nm):
        for p in range(P):
            col[i, p] = -dr[N + i, p]
    ldl_solve_lanes(tw.wsL, nm, col, sol)
    for i in range(nm):
        for p in range(P):
            dout[i, p] = dx[nm + i, p]
            dout[nm + i, p] = sol[i, p]


@njit(cache=True)
def prescribed_rates_tangent(model, dmodel, work, tw, x, dx, theta, theta_dot, theta_ddot, out, dout):
    """:func:`~om_flexarm.model.spatial.kernel.prescribed_rates` (the state rates ``[eta_dot, eta_ddot]`` into
    ``out``) and its lanes into ``dout`` (ns, P).  The real equations are :func:`~om_flexarm.model.spatial.kernel.
    eom`'s; the lanes differentiate the residual ``M y_dot - f`` at the solved accelerations
    (:func:`residual_tangent`), ``M_ff d eta_ddot = -dr_f``, every lane a right-hand side of the one LDL^T factor.
    ``work`` holds M and f, ``tw.dr`` the residual's lanes after the call (no dM: see
    :func:`prescribed_rates_tangent_full`)."""
    nm = x.shape[0] // 2
    eom(model, work, theta, x[:nm], theta_dot, x[nm:])
    _modal_solve(model, work, tw, x, theta_ddot, out)
    residual_tangent(model, dmodel, work, tw, theta, x[:nm], dx[:nm], theta_dot, x[nm:], dx[nm:])
    _modal_lanes(model, tw, dx, dout)


@njit(cache=True)
def prescribed_rates_tangent_full(model, dmodel, work, tw, x, dx, theta, theta_dot, theta_ddot, out, dout):
    """:func:`prescribed_rates_tangent` through :func:`eom_tangent`: the mass matrix's lanes ``tw.dM`` are left
    too (the trapezoidal rule's Newton iteration reads them), the residual's lanes formed from them
    (``dr = dM y_dot - df``)."""
    N = model.n_modes.shape[0]
    nm = x.shape[0] // 2
    P = dx.shape[1]
    n = N + nm
    eom_tangent(model, dmodel, work, tw, theta, x[:nm], dx[:nm], theta_dot, x[nm:], dx[nm:])
    _modal_solve(model, work, tw, x, theta_ddot, out)
    dM, df, dr, acc = tw.dM, tw.df, tw.dr, tw.acc
    for i in range(n):
        for p in range(P):
            dr[i, p] = -df[i, p]
        for j in range(n):
            t = acc[j]
            for p in range(P):
                dr[i, p] += dM[i, j, p] * t
    _modal_lanes(model, tw, dx, dout)


@njit(cache=True)
def _record_torques(model, work, tw, theta_ddot, rates, drates, tau, dtau):
    """The joint torques ``M_joint,: [theta_ddot, eta_ddot] - f_joint`` and their lanes ``dr_joint + M_joint,f
    d eta_ddot`` into ``tau`` (N), ``dtau`` (N, P), from the evaluation :func:`prescribed_rates_tangent` (or
    ``_full``) just left in ``work`` and ``tw``."""
    N = model.n_modes.shape[0]
    nm = rates.shape[0] // 2
    P = drates.shape[1]
    M, f, dr = work.M, work.f, tw.dr
    for j in range(N):
        s = -f[j]
        for c in range(N):
            s += M[j, c] * theta_ddot[c]
        for i in range(nm):
            s += M[j, N + i] * rates[nm + i]
        tau[j] = s
        for p in range(P):
            dtau[j, p] = dr[j, p]
        for i in range(nm):
            mi = M[j, N + i]
            for p in range(P):
                dtau[j, p] += mi * drates[nm + i, p]


@njit(cache=True)
def prescribed_forces_tangent(model, dmodel, work, tw, x, dx, theta, theta_dot, theta_ddot, out, dout):
    """The forces ``f_modal - M_modal,joint theta_ddot`` of the implicit stages
    (:func:`~om_flexarm.model.spatial.kernel._stage_forces`, prescribed joints) into ``out`` and their lanes
    into ``dout`` (nm, P); ``work.M``, ``tw.dM`` hold the mass matrix and its lanes."""
    N = model.n_modes.shape[0]
    nm = x.shape[0] // 2
    P = dx.shape[1]
    eom_tangent(model, dmodel, work, tw, theta, x[:nm], dx[:nm], theta_dot, x[nm:], dx[nm:])
    M, f, dM, df = work.M, work.f, tw.dM, tw.df
    for i in range(nm):
        acc = f[N + i]
        for j in range(N):
            acc -= M[N + i, j] * theta_ddot[j]
        out[i] = acc
        for p in range(P):
            dout[i, p] = df[N + i, p]
        for j in range(N):
            t = theta_ddot[j]
            for p in range(P):
                dout[i, p] -= dM[N + i, j, p] * t


@njit(cache=True, inline="always")
def _stage_newton_tangent(model, dmodel, work, tw, a, X, dX, Y, dY, theta, theta_dot, theta_ddot,
                          stiffness, dstiffness, damping, ddamping, Fy, dFy, G, dG, W, dW, S, rhs, col, wsS, dv, sol):
    """One simplified Newton iteration of an implicit DIRK stage and its lanes, the planar
    :func:`~om_flexarm.model.kernel_tangent._stage_newton_tangent`'s iteration with the lanes taken from the
    residual's instead of the mass matrix's.  The real iteration: ``S dv = -a F + M_mm W - a K G``,
    ``S = M_mm + a D + a^2 K``, ``F = f_m - M_mj theta_ddot`` (:func:`~om_flexarm.model.spatial.kernel.eom` at
    ``Y``), ``G = Y_q - X_q - a Y_v``, ``W = Y_v - X_v``.  Its lanes, ``S d(dv) = -a dF + dM_mm W + M_mm dW
    - a (dK G + K dG) - dS dv`` with ``dF = df_m - dM_mj theta_ddot`` and ``dS = dM_mm + a dD + a^2 dK``, read the
    mass matrix's lanes only as ``a dM_mj theta_ddot + dM_mm (W - dv) - a df_m = a dr_m(y)``: the residual's
    lanes ``dr = dM y - df`` (:func:`residual_tangent`) at ``y = [theta_ddot, (W - dv) / a]``, which the real
    solve gives before the lanes are needed.  So ``S d(dv) = a dr_m + M_mm dW - a (dK G + K dG) - (a dD
    + a^2 dK) dv``, every lane a right-hand side of the one factor of S; no n x n x P lanes are formed."""
    lo = model.n_modes.shape[0]
    m = Y.shape[0] // 2
    P = dY.shape[1]
    N = model.n_modes.shape[0]
    eom(model, work, theta, Y[:m], theta_dot, Y[m:])
    M, f, acc, dr = work.M, work.f, tw.acc, tw.dr
    for c in range(m):
        G[c] = Y[c] - X[c] - a * Y[m + c]
        W[c] = Y[m + c] - X[m + c]
        for p in range(P):
            dG[c, p] = dY[c, p] - dX[c, p] - a * dY[m + c, p]
            dW[c, p] = dY[m + c, p] - dX[m + c, p]
    for r in range(m):
        fy = f[N + r]
        for j in range(N):
            fy -= M[N + r, j] * theta_ddot[j]
        Fy[r] = fy
        s = -a * fy
        for c in range(m):
            S[r, c] = M[lo + r, lo + c] + a * damping[r, c] + a * a * stiffness[r, c]
            s += M[lo + r, lo + c] * W[c] - a * stiffness[r, c] * G[c]
        rhs[r] = s
    chol_solve(S, rhs, 0, m, wsS, dv)
    for j in range(N):
        acc[j] = theta_ddot[j]
    for c in range(m):
        acc[N + c] = (W[c] - dv[c]) / a
    residual_tangent(model, dmodel, work, tw, theta, Y[:m], dY[:m], theta_dot, Y[m:], dY[m:])
    aa = a * a
    for r in range(m):
        for p in range(P):
            col[r, p] = a * dr[N + r, p]
        for c in range(m):
            Mrc = M[lo + r, lo + c]
            Krc = stiffness[r, c]
            g = G[c]
            v = dv[c]
            for p in range(P):
                col[r, p] += (Mrc * dW[c, p] - a * (dstiffness[r, c, p] * g + Krc * dG[c, p])
                              - (a * ddamping[r, c, p] + aa * dstiffness[r, c, p]) * v)
    ldl_solve_lanes(wsS, m, col, sol)
    for c in range(m):
        for p in range(P):
            dY[m + c, p] -= sol[c, p]
            dY[c, p] -= dG[c, p] + a * sol[c, p]
    for c in range(m):
        Y[m + c] -= dv[c]
        Y[c] -= G[c] + a * dv[c]


@njit(cache=True)
def _rates_tangent(model, dmodel, work, tw, x, dx, theta, theta_dot, theta_ddot, out, dout, col, sol):
    """:func:`prescribed_rates_tangent` with the planar signature (``col``, ``sol``: the caller's scratch,
    unused here)."""
    prescribed_rates_tangent(model, dmodel, work, tw, x, dx, theta, theta_dot, theta_ddot, out, dout)


@njit(cache=True)
def _rates_tangent_full(model, dmodel, work, tw, x, dx, theta, theta_dot, theta_ddot, out, dout, col, sol):
    """:func:`prescribed_rates_tangent_full` with the planar signature."""
    prescribed_rates_tangent_full(model, dmodel, work, tw, x, dx, theta, theta_dot, theta_ddot, out, dout)


@njit(cache=True)
def _n_speeds(model, prescribed, ns):
    """The generalised speeds n of a state of ``ns`` entries."""
    return model.n_modes.shape[0] + ns // 2 if prescribed else ns // 2


# numba caches the rebound integrators under the planar module's file, whose stamp does not see a change of the
# spatial equations: their cache names carry a digest of the spatial sources (a stale entry would be loaded with
# another TangentWork layout)
_SOURCES = hashlib.sha1(b"".join(Path(m.__file__).read_bytes() for m in (_kernel_module, sys.modules[__name__]))
                        ).hexdigest()[:10]


def _on_spatial_equations(planar, name, rates=_rates_tangent):
    """The planar tangent integrator ``planar`` (:mod:`om_flexarm.model.kernel_tangent`, written against the
    functions below by name) compiled on the spatial equations: the same Python code, its global names of the
    kind's functions bound to this module's, so that the integrator tangent is written once for both kinds.
    ``name``: the compiled function's own name (its numba cache entry); ``rates``: the rates tangent it calls
    (:func:`_rates_tangent_full` where the integrator reads the mass matrix's lanes after it)."""
    fn = getattr(planar, "py_func", planar)     # without numba: the plain function
    names = dict(fn.__globals__)
    names.update(workspace=workspace, tangent_workspace=tangent_work, _lane_workspace=lane_work, _n_speeds=_n_speeds,
                 prescribed_rates_tangent=rates, _rates_tangent_inline=rates, _record_torques=_record_torques,
                 prescribed_forces_tangent=prescribed_forces_tangent, _stage_newton_tangent=_stage_newton_tangent)
    rebound = types.FunctionType(fn.__code__, names, fn.__name__, fn.__defaults__, fn.__closure__)
    rebound.__qualname__ = f"{name}_{_SOURCES}"
    rebound.__doc__ = fn.__doc__
    return njit(cache=True)(rebound)


rk4_tangent = _on_spatial_equations(_planar.rk4_tangent, "spatial_rk4_tangent")
# the trapezoidal rule's Newton iteration reads the mass matrix's lanes that its rates evaluation leaves
trapezoidal_tangent = _on_spatial_equations(_planar.trapezoidal_tangent, "spatial_trapezoidal_tangent",
                                            _rates_tangent_full)
dirk_tangent = _on_spatial_equations(_planar.dirk_tangent, "spatial_dirk_tangent")


def lanes(real: SpatialInvariants, tangents) -> SpatialInvariants:
    """The derivatives of the invariants along P directions as one SpatialInvariants with a trailing lane axis,
    from P SpatialInvariants of derivatives (their float fields; the integer and boolean fields, the layout and
    the switches, are taken from ``real``)."""
    fields = {}
    for name in SpatialInvariants._fields:
        value = getattr(real, name)
        if not isinstance(value, np.ndarray) or value.dtype.kind in "ib":
            fields[name] = value
        else:
            fields[name] = np.ascontiguousarray(np.stack([np.asarray(getattr(t, name), dtype=float)
                                                          for t in tangents], axis=-1))
    return SpatialInvariants(**fields)
