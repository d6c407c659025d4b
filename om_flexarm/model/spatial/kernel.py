"""Compiled (numba) right-hand side of the spatial equations of motion: the same eqs. 3-9 as
:mod:`om_flexarm.spatial.dynamics` (the numpy reference, which documents every term), on the per-design
invariants (the paper's P and R contracted with the modes) in padded arrays, one slab per link, one named field
per quantity (:class:`SpatialInvariants`, a NamedTuple of plain arrays, so the kernel needs nothing but numba;
without numba the functions run as (slow) Python and :func:`available` is False).

The compiled functions take the invariants and a :class:`Workspace` (the mass matrix, the forces and scratch,
made by :func:`workspace`) first, as the planar kernel's: ``eom(model, work, theta, eta, theta_dot, eta_dot)``,
``prescribed_rates(model, work, x, theta, theta_dot, theta_ddot, out)``, ``torque_rates(model, work, x, tau,
out)``, ``rigid_torque_series(model, work, TH, THD, THDD)`` and ``prescribed_torque_series(model, work, states,
TH, THD, THDD)``.

The integrators (rk4, trapezoidal, esdirk4) are the planar arm's, :mod:`om_flexarm.model.integrators`,
written once for both kinds: they reach these equations through :func:`_stage`, :func:`_stage_forces` and
:func:`_drive_torques`, registered for :class:`SpatialInvariants`.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import compiling, integrators
from ..integrators import Drive  # noqa: F401  (the drive of the shared integrators)

try:
    from numba import njit
    HAVE_NUMBA = True
    compiling.watch()        # the first compilation says so on stderr (om_flexarm.model.compiling)
except ImportError:     # pragma: no cover
    HAVE_NUMBA = False

    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda f: f


def available() -> bool:
    return HAVE_NUMBA


class SpatialInvariants(NamedTuple):
    """The invariants of all N links of one design for the compiled kernel, link index first, modal axes
    zero-padded to the largest modal count ``mm`` of a link (built by :func:`pack`; numba passes it in nopython
    mode).  The names are those of :class:`~om_flexarm.model.spatial.invariants.LinkInvariants` (its module
    defines them), of :class:`~om_flexarm.model.spatial.arm.Joint` and of :class:`~om_flexarm.model.spatial.arm.Arm`;
    the float arrays are complex for a complex step (:mod:`om_flexarm.model.spatial.sensitivity`)."""

    # the layout of the generalised speeds y = [theta_dot, eta_dot]
    n_modes: np.ndarray          # (N,) int64     modal coordinates of each link
    eta_start: np.ndarray        # (N,) int64     index of link k's first modal speed in y
    has_tip_body: np.ndarray     # (N,) bool      a tip body with mass or rotary inertia
    has_offset: np.ndarray       # (N,) bool      joint k has a non-zero offset_m
    has_offset_rotation: np.ndarray  # (N,) bool  joint k has an offset_rotation other than the identity
    tip_rotates: np.ndarray      # (N, 3) bool    some mode rotates the tip node about x, y, z
    moving: np.ndarray           # (N, 3, mm) int64  the modes i (ascending) whose N_ai is not zero: NN's support
    n_moving: np.ndarray         # (N, 3) int64   their count per component a
    coupled: np.ndarray          # (N, mm, mm) int64  per mode i the modes j (ascending) with K, D or KG [i, j] != 0
    n_coupled: np.ndarray        # (N, mm) int64  their count
    # the links
    length_m: np.ndarray         # (N,)           undeformed link length
    m: np.ndarray                # (N,)           beam mass int dm
    sx: np.ndarray               # (N,)           int x dm
    I0: np.ndarray               # (N,)           int x^2 dm
    Ipt: np.ndarray              # (N,)           polar mass inertia of the sections about the link axis
    tip_mass: np.ndarray         # (N,)           tip body mass
    tip_offset: np.ndarray       # (N, 3)         tip body centre of mass in the tip frame
    SN: np.ndarray               # (N, 3, mm)     int N dm
    XN: np.ndarray               # (N, 3, mm)     int x N dm
    NN: np.ndarray               # (N, 3, mm, 3, mm)  int N_ai N_bj dm
    NNe: np.ndarray              # (N, 3, mm, mm) eps_cab NN[a, i, b, j] (SpatialDynamics.NNe)
    Mee: np.ndarray              # (N, mm, mm)    modal mass MNN + TT
    tI: np.ndarray               # (N, mm)        int rho I_p t dx
    N_tip: np.ndarray            # (N, 3, mm)     modal translation of the tip node
    C_tip: np.ndarray            # (N, 3, mm)     modal rotations of the tip node
    Mb: np.ndarray               # (N, 6, 6)      tip body mass matrix in tip-frame axes
    K: np.ndarray                # (N, mm, mm)    modal stiffness
    D: np.ndarray                # (N, mm, mm)    modal Rayleigh damping
    KG: np.ndarray               # (N, mm, mm)    geometric stiffness per squared normal rate
    # the joints
    axis: np.ndarray             # (N, 3)         unit joint axis
    offset_m: np.ndarray         # (N, 3)         joint offset in the previous tip frame
    offset_rotation: np.ndarray  # (N, 3, 3)      fixed rotation of the joint frame
    # the arm
    base_rotation: np.ndarray    # (3, 3)         base frame orientation
    gravity: np.ndarray          # (3,)           gravity in the global frame (m/s^2)
    geometric_stiffening: bool   #                KG scaled by the link's squared normal rate


Packed = SpatialInvariants     # its name until 0.2


class Workspace(NamedTuple):
    """What one evaluation of the right-hand side fills: ``M y_dot = f + [tau, 0]`` and its scratch."""

    M: np.ndarray            # (n, n)  generalised mass matrix
    f: np.ndarray            # (n,)    generalised forces but the joint torques
    scratch: np.ndarray      # (workspace_size(n, mm),)


# the fields pack() copies from each LinkInvariants (padded), the others from the joints, the arm and the dynamics
_LINK_SCALARS = ("length_m", "m", "sx", "I0", "Ipt", "tip_mass")
_LINK_ARRAYS = ("SN", "XN", "NN", "tI", "N_tip", "C_tip", "Mb", "K", "D", "KG")


def _moving_modes(links, mm):
    """The modes that move each link's axis along each component a: ``i`` with ``NN[a, i, b, j] != 0`` for some
    ``b, j`` (ascending; a mode of one family moves the axis in one direction only), and their counts.  Outside
    them NN is zero, so the kernel's contractions of NN skip nothing but zeros."""
    N = len(links)
    moving = np.zeros((N, 3, mm), dtype=np.int64)
    count = np.zeros((N, 3), dtype=np.int64)
    for k, inv in enumerate(links):
        NN = np.asarray(inv.NN)
        if NN.size == 0:
            continue
        support = (NN != 0.0).any(axis=(2, 3))              # (3, m)
        for a in range(3):
            idx = np.flatnonzero(support[a])
            moving[k, a, :idx.size] = idx
            count[k, a] = idx.size
    return moving, count


def _coupled_modes(links, mm):
    """Per link and mode i the modes j (ascending) that the modal stiffness, damping or geometric stiffness
    couple to it (``K, D, KG [i, j] != 0``; block-diagonal by mode family), and their counts."""
    N = len(links)
    coupled = np.zeros((N, mm, mm), dtype=np.int64)
    count = np.zeros((N, mm), dtype=np.int64)
    for k, inv in enumerate(links):
        support = (np.asarray(inv.K) != 0.0) | (np.asarray(inv.D) != 0.0) | (np.asarray(inv.KG) != 0.0)
        for i in range(support.shape[0]):
            idx = np.flatnonzero(support[i])
            coupled[k, i, :idx.size] = idx
            count[k, i] = idx.size
    return coupled, count


def pack(dyn) -> SpatialInvariants:
    """Stack the invariants of a :class:`~om_flexarm.model.spatial.dynamics.SpatialDynamics` for the kernel
    (its public attributes only: ``links``, ``joints``, ``eta_slices``, ``NNe``, ``has_tip_body``, ``arm``,
    ``gravity``)."""
    links = dyn.links
    N = len(links)
    mm = max([1] + [inv.n_modes for inv in links])
    # complex invariants carry a complex step (om_flexarm.model.spatial.sensitivity): the arrays are then complex
    dt = np.result_type(*(np.asarray(getattr(inv, name)) for inv in links
                          for name in ("m", "SN", "NN", "K", "D", "KG", "Mb", "N_tip", "C_tip")), np.float64)

    def padded(arrays, shape):
        out = np.zeros((N,) + shape, dtype=dt)
        for k, a in enumerate(arrays):
            a = np.asarray(a, dtype=dt)
            out[(k,) + tuple(slice(0, s) for s in a.shape)] = a
        return out

    def of_links(name):
        return [getattr(inv, name) for inv in links]

    shapes = {"SN": (3, mm), "XN": (3, mm), "NN": (3, mm, 3, mm), "tI": (mm,), "N_tip": (3, mm),
              "C_tip": (3, mm), "Mb": (6, 6), "K": (mm, mm), "D": (mm, mm), "KG": (mm, mm)}
    joints = dyn.joints
    moving, n_moving = _moving_modes(links, mm)
    coupled, n_coupled = _coupled_modes(links, mm)
    return SpatialInvariants(
        n_modes=np.array([inv.n_modes for inv in links], dtype=np.int64),
        eta_start=np.array([sl.start for sl in dyn.eta_slices], dtype=np.int64),
        has_tip_body=np.array([bool(b) for b in dyn.has_tip_body], dtype=np.bool_),
        has_offset=np.array([bool(np.any(jt.offset_m != 0.0)) for jt in joints], dtype=np.bool_),
        has_offset_rotation=np.array([bool(np.any(jt.offset_rotation != np.eye(3))) for jt in joints],
                                     dtype=np.bool_),
        tip_rotates=np.array([[bool(np.asarray(inv.C_tip[i]).real.any()) for i in range(3)] for inv in links],
                             dtype=np.bool_).reshape(N, 3),
        moving=moving, n_moving=n_moving, coupled=coupled, n_coupled=n_coupled,
        **{name: np.array(of_links(name), dtype=dt).reshape(N) for name in _LINK_SCALARS},
        tip_offset=padded(of_links("tip_offset"), (3,)),
        **{name: padded(of_links(name), shapes[name]) for name in _LINK_ARRAYS},
        NNe=padded(dyn.NNe, (3, mm, mm)),
        Mee=padded([inv.MNN + inv.TT for inv in links], (mm, mm)),
        axis=padded([jt.axis for jt in joints], (3,)),
        offset_m=padded([jt.offset_m for jt in joints], (3,)),
        offset_rotation=padded([jt.offset_rotation for jt in joints], (3, 3)),
        base_rotation=np.ascontiguousarray(dyn.arm.base_rotation, dtype=dt),
        gravity=np.ascontiguousarray(dyn.gravity, dtype=dt),
        geometric_stiffening=bool(dyn.arm.geometric_stiffening))


def as_complex(model: SpatialInvariants) -> SpatialInvariants:
    """``model`` with its float arrays complex (a complex step of zero: the complex kernel's real model)."""
    return model._replace(**{name: value.astype(complex) for name, value in model._asdict().items()
                             if isinstance(value, np.ndarray) and value.dtype.kind == "f"})


@njit(cache=True)
def _rotation(u0, u1, u2, angle, R):
    c, s = np.cos(angle), np.sin(angle)
    C = 1.0 - c
    R[0, 0] = c + C * u0 * u0
    R[0, 1] = -s * u2 + C * u0 * u1
    R[0, 2] = s * u1 + C * u0 * u2
    R[1, 0] = s * u2 + C * u1 * u0
    R[1, 1] = c + C * u1 * u1
    R[1, 2] = -s * u0 + C * u1 * u2
    R[2, 0] = -s * u1 + C * u2 * u0
    R[2, 1] = s * u0 + C * u2 * u1
    R[2, 2] = c + C * u2 * u2


@njit(cache=True)
def _rotate_cols(F, R, j0, j1):
    """F[:, j0:j1] <- R^T F[:, j0:j1] (column by column, in place)."""
    for j in range(j0, j1):
        a0, a1, a2 = F[0, j], F[1, j], F[2, j]
        F[0, j] = R[0, 0] * a0 + R[1, 0] * a1 + R[2, 0] * a2
        F[1, j] = R[0, 1] * a0 + R[1, 1] * a1 + R[2, 1] * a2
        F[2, j] = R[0, 2] * a0 + R[1, 2] * a1 + R[2, 2] * a2


@njit(cache=True)
def _rotate(Fv, Fo, Rg, R, u, rate, nj, m0, m1, tmp3):
    """Frame step: Fv <- R^T Fv, Fo <- R^T Fo, Rg <- Rg R, velocity products of the relative rate.

    Only the columns that can be non-zero are visited: the joints ``0..nj-1``, the modal columns ``m0..m1-1``
    and the velocity and velocity-product columns n, n + 1 (the others are zero, and stay so)."""
    n = Fv.shape[1] - 2
    for F in (Fv, Fo):
        _rotate_cols(F, R, 0, nj)
        _rotate_cols(F, R, m0, m1)
        _rotate_cols(F, R, n, n + 2)
    for i in range(3):
        for j in range(3):
            tmp3[i, j] = Rg[i, 0] * R[0, j] + Rg[i, 1] * R[1, j] + Rg[i, 2] * R[2, j]
    for i in range(3):
        for j in range(3):
            Rg[i, j] = tmp3[i, j]
    if rate != 0.0:
        for F in (Fv, Fo):
            x0, x1, x2 = F[0, n], F[1, n], F[2, n]
            F[0, n + 1] -= rate * (u[1] * x2 - u[2] * x1)
            F[1, n + 1] -= rate * (u[2] * x0 - u[0] * x2)
            F[2, n + 1] -= rate * (u[0] * x1 - u[1] * x0)
        for i in range(3):
            Fo[i, n] += rate * u[i]


@njit(cache=True)
def _translate_cols(Fv, Fo, r, j0, j1):
    for j in range(j0, j1):
        o0, o1, o2 = Fo[0, j], Fo[1, j], Fo[2, j]
        Fv[0, j] += o1 * r[2] - o2 * r[1]
        Fv[1, j] += o2 * r[0] - o0 * r[2]
        Fv[2, j] += o0 * r[1] - o1 * r[0]


@njit(cache=True)
def _translate(Fv, Fo, r, nj, m0, m1):
    """Fv <- Fv - r~ Fo (column-wise Fo x r) on the columns of :func:`_rotate`."""
    n = Fv.shape[1] - 2
    _translate_cols(Fv, Fo, r, 0, nj)
    _translate_cols(Fv, Fo, r, m0, m1)
    _translate_cols(Fv, Fo, r, n, n + 2)


@njit(cache=True)
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _accumulate(Fv, Fo, Z, force, nj, m0, m1, M, f, Tc, Gt):
    """M += T^T Z T (its upper triangle) and f += T^T force[:6] for the six frame rows ``T = [Fv; Fo]`` on the
    columns that can be non-zero (the joints ``0..nj-1`` and the modal columns ``m0..m1-1``; the others are
    zero), ``Z`` the leading symmetric 6 x 6 block of a body's mass matrix.  ``Tc`` and ``Gt`` (>= (n, 6)) are
    scratch: the compact columns of T and of Z T, one row per column.  Returns the count of those columns."""
    na = nj + m1 - m0
    shift = m0 - nj                   # compact column c >= nj is the modal column c + shift
    for c in range(na):
        j = c if c < nj else c + shift
        Tc[c, 0], Tc[c, 1], Tc[c, 2] = Fv[0, j], Fv[1, j], Fv[2, j]
        Tc[c, 3], Tc[c, 4], Tc[c, 5] = Fo[0, j], Fo[1, j], Fo[2, j]
    e0, e1, e2, e3, e4, e5 = force[0], force[1], force[2], force[3], force[4], force[5]
    for c in range(na):
        t0, t1, t2, t3, t4, t5 = Tc[c, 0], Tc[c, 1], Tc[c, 2], Tc[c, 3], Tc[c, 4], Tc[c, 5]
        for a in range(6):
            Gt[c, a] = (Z[a, 0] * t0 + Z[a, 1] * t1 + Z[a, 2] * t2 + Z[a, 3] * t3 + Z[a, 4] * t4
                        + Z[a, 5] * t5)
        j = c if c < nj else c + shift
        f[j] += t0 * e0 + t1 * e1 + t2 * e2 + t3 * e3 + t4 * e4 + t5 * e5
    for c in range(na):
        i = c if c < nj else c + shift
        t0, t1, t2, t3, t4, t5 = Tc[c, 0], Tc[c, 1], Tc[c, 2], Tc[c, 3], Tc[c, 4], Tc[c, 5]
        for d in range(c, na):
            j = d if d < nj else d + shift
            M[i, j] += (t0 * Gt[d, 0] + t1 * Gt[d, 1] + t2 * Gt[d, 2] + t3 * Gt[d, 3] + t4 * Gt[d, 4]
                        + t5 * Gt[d, 5])
    return na


@njit(cache=True)
def _take(ws, offset, size):
    return ws[offset:offset + size], offset + size


@njit(cache=True)
def _eom_size(n, mm):
    nz = 6 + mm
    return 6 * (n + 2) + 6 * nz + 2 * 6 * n + 3 * 9 * 8 + 2 * 3 * mm + mm + 2 * nz + 16 * 3 + 12 + 64


@njit(cache=True)
def workspace_size(n, mm):
    """Length of the scratch array of the kernel's right-hand sides for n generalised speeds and at most mm
    modes per link (the equations of motion, then the Cholesky solve)."""
    return _eom_size(n, mm) + n * n + 3 * n


@njit(cache=True)
def eom(model, work, theta, eta, theta_dot, eta_dot):
    """Mass matrix ``work.M`` (n, n) and forces ``work.f`` (n,) of ``M y_dot = f + [tau; 0]`` of ``model`` (a
    :class:`SpatialInvariants`) at the joint angles ``theta``, modal coordinates ``eta`` and their rates
    (in place; ``work.scratch`` of length :func:`workspace_size`; no allocation here).

    The frame quantities of link k are non-zero only in the columns of the joints up to k and of the modes of
    the links before it (and its own, after its tip): the frame steps and the accumulation visit those columns
    only, the upper triangle of M, mirrored at the end; the link's own modal rows of its velocity transform are
    unit rows, added as blocks; the contractions of NN run over its support (:func:`_moving_modes`)."""
    M, f, ws = work.M, work.f, work.scratch
    thd, etad = theta_dot, eta_dot
    n_modes, eta_start, has_tip_body = model.n_modes, model.eta_start, model.has_tip_body
    has_offset, has_offset_rotation, tip_rotates = model.has_offset, model.has_offset_rotation, model.tip_rotates
    moving, n_moving, coupled, n_coupled = model.moving, model.n_moving, model.coupled, model.n_coupled
    length_m, mass, sx_, I0_, Ipt_, tip_mass = model.length_m, model.m, model.sx, model.I0, model.Ipt, model.tip_mass
    tip_offset, SN, XN, NN = model.tip_offset, model.SN, model.XN, model.NN
    Mee, tI = model.Mee, model.tI
    N_tip, C_tip, Mb, K, D, KG = model.N_tip, model.C_tip, model.Mb, model.K, model.D, model.KG
    axis, offset_m, offset_rotation = model.axis, model.offset_m, model.offset_rotation
    base, gravity, stiffening = model.base_rotation, model.gravity, model.geometric_stiffening
    N = n_modes.shape[0]
    n = M.shape[0]
    mm = SN.shape[2]
    nzm = 6 + mm
    for i in range(n):
        for j in range(i, n):
            M[i, j] = 0.0
        f[i] = 0.0
    o = 0
    a_, o = _take(ws, o, 3 * (n + 2))
    Fv = a_.reshape((3, n + 2))
    a_, o = _take(ws, o, 3 * (n + 2))
    Fo = a_.reshape((3, n + 2))
    a_, o = _take(ws, o, 6 * nzm)
    Mz = a_.reshape((6, nzm))             # the body's mass matrix, its six frame rows (it is symmetric)
    a_, o = _take(ws, o, 6 * n)
    Tc = a_.reshape((n, 6))
    a_, o = _take(ws, o, 6 * n)
    Gt = a_.reshape((n, 6))
    a_, o = _take(ws, o, 9)
    Rg = a_.reshape((3, 3))
    a_, o = _take(ws, o, 9)
    R = a_.reshape((3, 3))
    a_, o = _take(ws, o, 9)
    tmp3 = a_.reshape((3, 3))
    a_, o = _take(ws, o, 9)
    axes = a_.reshape((3, 3))
    a_, o = _take(ws, o, 9)
    P2 = a_.reshape((3, 3))
    a_, o = _take(ws, o, 9)
    A = a_.reshape((3, 3))
    a_, o = _take(ws, o, 9)
    O2 = a_.reshape((3, 3))
    a_, o = _take(ws, o, 9)
    W = a_.reshape((3, 3))
    a_, o = _take(ws, o, 3 * mm)
    qg = a_.reshape((3, mm))               # q on the support of NN, per component
    a_, o = _take(ws, o, 3 * mm)
    qdg = a_.reshape((3, mm))
    hm, o = _take(ws, o, mm)               # the NN part of the modal velocity products
    h, o = _take(ws, o, nzm)
    force, o = _take(ws, o, nzm)
    g, o = _take(ws, o, 3)
    c3, o = _take(ws, o, 3)
    d3, o = _take(ws, o, 3)
    e3, o = _take(ws, o, 3)
    v, o = _take(ws, o, 3)
    om, o = _take(ws, o, 3)
    av, o = _take(ws, o, 3)
    ao, o = _take(ws, o, 3)
    S, o = _take(ws, o, 3)
    SNqd, o = _take(ws, o, 3)
    XNq, o = _take(ws, o, 3)
    XNqd, o = _take(ws, o, 3)
    wxw, o = _take(ws, o, 3)
    Jom, o = _take(ws, o, 3)
    p, o = _take(ws, o, 3)
    pd, o = _take(ws, o, 3)
    hb, o = _take(ws, o, 6)
    fb, o = _take(ws, o, 6)
    Fv[:, :] = 0.0
    Fo[:, :] = 0.0
    for i in range(3):
        for j in range(3):
            Rg[i, j] = base[i, j]
            axes[i, j] = 1.0 if i == j else 0.0
    for k in range(N):
        mk, off = n_modes[k], eta_start[k]
        eo = off - N
        # joint: offset, fixed rotation, revolute rotation (the columns so far: joints 0..k-1, modes N..off-1)
        if has_offset[k]:
            _translate(Fv, Fo, offset_m[k], k, N, off)
        if has_offset_rotation[k]:
            _rotate(Fv, Fo, Rg, offset_rotation[k], axes[0], 0.0, k, N, off, tmp3)
        u = axis[k]
        _rotation(u[0], u[1], u[2], theta[k], R)
        _rotate(Fv, Fo, Rg, R, u, thd[k], k, N, off, tmp3)
        for i in range(3):
            Fo[i, k] += u[i]
        q = eta[eo:eo + mk]
        qd = etad[eo:eo + mk]
        for i in range(3):
            g[i] = Rg[0, i] * gravity[0] + Rg[1, i] * gravity[1] + Rg[2, i] * gravity[2]
        # ---------------- link body
        m, sx, I0, Ipt = mass[k], sx_[k], I0_[k], Ipt_[k]
        # (a rigid link has no beam: no modes and no beam mass, its body is the tip body; nothing to add here)
        if mk > 0 or m != 0.0 or sx != 0.0 or I0 != 0.0 or Ipt != 0.0:
            for a in range(3):
                v[a], om[a], av[a], ao[a] = Fv[a, n], Fo[a, n], Fv[a, n + 1], Fo[a, n + 1]
            for a in range(3):
                s_ = 0.0
                sd_ = 0.0
                x_ = 0.0
                xd_ = 0.0
                for i in range(mk):
                    s_ += SN[k, a, i] * q[i]
                    sd_ += SN[k, a, i] * qd[i]
                    x_ += XN[k, a, i] * q[i]
                    xd_ += XN[k, a, i] * qd[i]
                S[a], SNqd[a], XNq[a], XNqd[a] = s_, sd_, x_, xd_
            S[0] += sx
            oo = om[0] * om[0] + om[1] * om[1] + om[2] * om[2]
            for a in range(3):
                for b in range(3):
                    O2[a, b] = om[a] * om[b]
                    W[a, b] = 0.0
                    P2[a, b] = 0.0
                    A[a, b] = 0.0
                O2[a, a] -= oo
            W[0, 1], W[0, 2], W[1, 0], W[1, 2], W[2, 0], W[2, 1] = -om[2], om[1], om[2], -om[0], -om[1], om[0]
            # the modal rows of the body's mass matrix: its top rows are Mz[:, 6:] (symmetric), zero their angular
            # part (the NN contraction adds int p~ N dm into it)
            for a in range(6):
                for b in range(6 + mk):
                    Mz[a, b] = 0.0
            for i in range(mk):
                hm[i] = 0.0
            # the modes (below mk: a rigid copy of the model may carry no modes) on NN's support, per component
            c0 = 0
            while c0 < n_moving[k, 0] and moving[k, 0, c0] < mk:
                c0 += 1
            c1 = 0
            while c1 < n_moving[k, 1] and moving[k, 1, c1] < mk:
                c1 += 1
            c2 = 0
            while c2 < n_moving[k, 2] and moving[k, 2, c2] < mk:
                c2 += 1
            for b in range(3):
                cb = c0 if b == 0 else (c1 if b == 1 else c2)
                for jj in range(cb):
                    j = moving[k, b, jj]
                    qg[b, jj] = q[j]
                    qdg[b, jj] = qd[j]
            # U[a,i,b] = sum_j NN[a,i,b,j] q_j and Vd (with eta_dot), on the support only; contracted at once into
            # P2 = int p p^T dm, A = int p (N qd)^T dm, the modal velocity products and int p~ N dm
            # (sum_ab eps_cab U[b, j, a], NN being symmetric in (a, i) <-> (b, j))
            for a in range(3):
                ca = c0 if a == 0 else (c1 if a == 1 else c2)
                for ii in range(ca):
                    i = moving[k, a, ii]
                    qi = q[i]
                    for b in range(3):
                        cb = c0 if b == 0 else (c1 if b == 1 else c2)
                        su = 0.0
                        sv = 0.0
                        for jj in range(cb):
                            w = NN[k, a, i, b, moving[k, b, jj]]
                            su += w * qg[b, jj]
                            sv += w * qdg[b, jj]
                        P2[a, b] += qi * su
                        A[a, b] += qi * sv
                        hm[i] += O2[a, b] * su + 2.0 * W[a, b] * sv
                        if a != b:
                            c = 3 - a - b
                            if (a - b + 3) % 3 == 1:
                                Mz[3 + c, 6 + i] += su
                            else:
                                Mz[3 + c, 6 + i] -= su
            P2[0, 0] += I0
            for a in range(3):
                P2[0, a] += XNq[a]
                P2[a, 0] += XNq[a]
                A[0, a] += XNqd[a]
            tr = P2[0, 0] + P2[1, 1] + P2[2, 2]
            nz = 6 + mk
            for a in range(3):
                Mz[a, a] = m
                for b in range(3):
                    Mz[3 + a, 3 + b] = -P2[a, b]
                Mz[3 + a, 3 + a] += tr
            Mz[3, 3] += Ipt
            # -S~ and S~
            Mz[0, 4], Mz[0, 5], Mz[1, 3], Mz[1, 5], Mz[2, 3], Mz[2, 4] = S[2], -S[1], -S[2], S[0], S[1], -S[0]
            Mz[4, 0], Mz[5, 0], Mz[3, 1], Mz[5, 1], Mz[3, 2], Mz[4, 2] = S[2], -S[1], -S[2], S[0], S[1], -S[0]
            for j in range(mk):
                for a in range(3):
                    Mz[a, 6 + j] = SN[k, a, j]
                Mz[3, 6 + j] += tI[k, j]
                Mz[4, 6 + j] -= XN[k, 2, j]
                Mz[5, 6 + j] += XN[k, 1, j]
            # velocity products
            _cross(om, v, wxw)
            for a in range(3):
                Jom[a] = Mz[3 + a, 3] * om[0] + Mz[3 + a, 4] * om[1] + Mz[3 + a, 5] * om[2]
            Jom[0] -= Ipt * om[0]                                   # the beam's own inertia about the origin
            Hx = Ipt * om[0]
            for i in range(mk):
                Hx += tI[k, i] * qd[i]
            _cross(om, S, c3)
            _cross(om, c3, d3)
            _cross(om, SNqd, e3)
            for a in range(3):
                h[a] = m * wxw[a] + d3[a] + 2.0 * e3[a]
            _cross(S, wxw, c3)
            _cross(om, Jom, d3)
            trA = A[0, 0] + A[1, 1] + A[2, 2]
            for a in range(3):
                ATom = A[0, a] * om[0] + A[1, a] * om[1] + A[2, a] * om[2]
                h[3 + a] = c3[a] + d3[a] + 2.0 * (om[a] * trA - ATom)
            h[4] += Hx * om[2]
            h[5] -= Hx * om[1]
            for i in range(mk):
                s_ = 0.0
                for a in range(3):
                    s_ += SN[k, a, i] * wxw[a] + O2[a, 0] * XN[k, a, i]
                h[6 + i] = s_ + hm[i]
            for a in range(6):
                s_ = -h[a]
                for b in range(3):
                    s_ -= Mz[a, b] * av[b] + Mz[a, 3 + b] * ao[b]
                force[a] = s_
            for i in range(mk):
                s_ = -h[6 + i]
                for b in range(3):
                    s_ -= Mz[b, 6 + i] * av[b] + Mz[3 + b, 6 + i] * ao[b]
                force[6 + i] = s_
            _cross(S, g, c3)
            for a in range(3):
                force[a] += m * g[a]
                force[3 + a] += c3[a]
            stiff_rate = (om[1] * om[1] + om[2] * om[2]) if stiffening else 0.0
            for i in range(mk):
                s_ = 0.0
                for a in range(3):
                    s_ += SN[k, a, i] * g[a]
                for jj in range(n_coupled[k, i]):          # K, D, KG on their support (the others are zero)
                    j = coupled[k, i, jj]
                    if j < mk:
                        s_ -= (K[k, i, j] + stiff_rate * KG[k, i, j]) * q[j] + D[k, i, j] * qd[j]
                force[6 + i] += s_
            # M += T^T Mz T for T = [Fv; Fo; E] (E: the unit rows of the link's own modal columns off..off+mk-1):
            # the frame block on the joints 0..k and the modes before the link, its coupling to the own modes, Mee
            na = _accumulate(Fv, Fo, Mz, force, k + 1, N, off, M, f, Tc, Gt)
            shift = N - (k + 1)
            for c in range(na):
                j = c if c <= k else c + shift
                t0, t1, t2, t3, t4, t5 = Tc[c, 0], Tc[c, 1], Tc[c, 2], Tc[c, 3], Tc[c, 4], Tc[c, 5]
                for i in range(mk):
                    M[j, off + i] += (Mz[0, 6 + i] * t0 + Mz[1, 6 + i] * t1 + Mz[2, 6 + i] * t2
                                      + Mz[3, 6 + i] * t3 + Mz[4, 6 + i] * t4 + Mz[5, 6 + i] * t5)
            for i in range(mk):
                f[off + i] += force[6 + i]
                for j in range(i, mk):
                    M[off + i, off + j] += Mee[k, i, j]
        # ---------------- tip frame: deformed tip node position and rotations z, y, x
        for a in range(3):
            s_ = 0.0
            sd_ = 0.0
            for i in range(mk):
                s_ += N_tip[k, a, i] * q[i]
                sd_ += N_tip[k, a, i] * qd[i]
            p[a], pd[a] = s_, sd_
        p[0] += length_m[k]
        _translate(Fv, Fo, p, k + 1, N, off)
        _cross(Fo[:, n], pd, c3)
        for a in range(3):
            Fv[a, n] += pd[a]
            Fv[a, n + 1] += c3[a]
            for i in range(mk):
                Fv[a, off + i] += N_tip[k, a, i]
        for ax in (2, 1, 0):
            if tip_rotates[k, ax]:
                ang = 0.0
                rate = 0.0
                for i in range(mk):
                    ang += C_tip[k, ax, i] * q[i]
                    rate += C_tip[k, ax, i] * qd[i]
                u = axes[ax]
                _rotation(u[0], u[1], u[2], ang, R)
                _rotate(Fv, Fo, Rg, R, u, rate, k + 1, N, off + mk, tmp3)
                for i in range(mk):
                    Fo[ax, off + i] += C_tip[k, ax, i]
        # ---------------- tip body
        if has_tip_body[k]:
            mt = tip_mass[k]
            ctip = tip_offset[k]
            for i in range(3):
                g[i] = Rg[0, i] * gravity[0] + Rg[1, i] * gravity[1] + Rg[2, i] * gravity[2]
            for a in range(3):
                v[a], om[a] = Fv[a, n], Fo[a, n]
            _cross(om, v, wxw)
            _cross(om, ctip, c3)
            _cross(om, c3, d3)
            for a in range(3):
                hb[a] = mt * (wxw[a] + d3[a])
            _cross(ctip, wxw, c3)
            for a in range(3):
                Jom[a] = Mb[k, 3 + a, 3] * om[0] + Mb[k, 3 + a, 4] * om[1] + Mb[k, 3 + a, 5] * om[2]
            _cross(om, Jom, d3)
            _cross(ctip, g, e3)
            for a in range(3):
                hb[3 + a] = mt * c3[a] + d3[a]
            for a in range(6):
                s_ = -hb[a]
                for b in range(3):
                    s_ -= Mb[k, a, b] * Fv[b, n + 1] + Mb[k, a, 3 + b] * Fo[b, n + 1]
                fb[a] = s_
            for a in range(3):
                fb[a] += mt * g[a]
                fb[3 + a] += mt * e3[a]
            _accumulate(Fv, Fo, Mb[k], fb, k + 1, N, off + mk, M, f, Tc, Gt)
    for i in range(n):
        for j in range(i):
            M[i, j] = M[j, i]


@njit(cache=True)
def _solve_spd(M, lo, b, L, y, x):
    """Solve A x = b for the symmetric positive definite block A = M[lo:, lo:] (Cholesky into L, no
    pivoting, no allocation); x is written in place."""
    n = b.size
    for j in range(n):
        s = M[lo + j, lo + j]
        for p in range(j):
            s -= L[j, p] * L[j, p]
        L[j, j] = np.sqrt(s)
        for i in range(j + 1, n):
            s = M[lo + i, lo + j]
            for p in range(j):
                s -= L[i, p] * L[j, p]
            L[i, j] = s / L[j, j]
    for i in range(n):
        s = b[i]
        for p in range(i):
            s -= L[i, p] * y[p]
        y[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for p in range(i + 1, n):
            s -= L[p, i] * x[p]
        x[i] = s / L[i, i]


@njit(cache=True)
def _solver_scratch(ws, n, mm, m):
    """Views of the scratch array after the part eom uses: L (m, m), y, x, rhs (m)."""
    o = _eom_size(n, mm)
    L = ws[o:o + m * m].reshape((m, m))
    o += n * n
    return L, ws[o:o + m], ws[o + n:o + n + m], ws[o + 2 * n:o + 2 * n + m]


@njit(cache=True)
def _prescribed_tail(model, work, x, theta_ddot, out):
    """What :func:`prescribed_rates` computes after the equations of motion (``work`` filled by :func:`eom` at
    state ``x``): the modal accelerations, the state rates into ``out``; returns the joint torques.  A compiled
    function of its own that does not link :func:`eom`, so that :func:`prescribed_torque_series` reaches the
    compiled code of a run's integrator without compiling the equations once more."""
    N = model.n_modes.shape[0]
    M, f = work.M, work.f
    nm = x.size // 2
    thdd = theta_ddot
    L, y, qdd, rhs = _solver_scratch(work.scratch, M.shape[0], model.SN.shape[2], nm)
    for i in range(nm):
        s = f[N + i]
        for j in range(N):
            s -= M[N + i, j] * thdd[j]
        rhs[i] = s
    _solve_spd(M, N, rhs, L, y, qdd)
    for i in range(nm):
        out[i] = x[nm + i]
        out[nm + i] = qdd[i]
    tau = np.zeros(N, dtype=f.dtype)
    for i in range(N):
        s = -f[i]
        for j in range(N):
            s += M[i, j] * thdd[j]
        for j in range(nm):
            s += M[i, N + j] * qdd[j]
        tau[i] = s
    return tau


@njit(cache=True, inline="always")     # compiled inside its callers: one level less (compile time)
def prescribed_rates(model, work, x, theta, theta_dot, theta_ddot, out):
    """d/dt [eta, eta_dot] of ``model`` for prescribed joint motion (into ``out``); returns the joint torques."""
    nm = x.size // 2
    eom(model, work, theta, x[:nm], theta_dot, x[nm:])
    return _prescribed_tail(model, work, x, theta_ddot, out)


@njit(cache=True, inline="always")     # compiled inside its callers: one level less (compile time)
def torque_rates(model, work, x, tau, out):
    """d/dt [theta, eta, theta_dot, eta_dot] of ``model`` for applied joint torques ``tau`` (into ``out``)."""
    N = model.n_modes.shape[0]
    M, f = work.M, work.f
    n = M.shape[0]
    eom(model, work, x[:N], x[N:n], x[n:n + N], x[n + N:])
    L, y, ydot, rhs = _solver_scratch(work.scratch, n, model.SN.shape[2], n)
    for i in range(n):
        rhs[i] = f[i] + (tau[i] if i < N else 0.0)
    _solve_spd(M, np.int64(0), rhs, L, y, ydot)     # int64, not the literal 0: prescribed_rates' compiled solve
    for i in range(n):
        out[i] = x[n + i]
        out[n + i] = ydot[i]


@njit(cache=True)
def workspace(model, n):
    """A :class:`Workspace` for ``n`` generalised speeds of ``model`` (a :class:`SpatialInvariants`)."""
    dt = model.SN.dtype     # float64, or complex128 for a complex step (om_flexarm.model.spatial.sensitivity)
    return Workspace(np.zeros((n, n), dtype=dt), np.zeros(n, dtype=dt),
                     np.zeros(workspace_size(n, model.SN.shape[2]), dtype=dt))


def new_workspace(model, n) -> Workspace:
    """:func:`workspace` made in Python (the same arrays): a run that only integrates compiles no function for
    it."""
    dt = model.SN.dtype
    size = getattr(workspace_size, "py_func", workspace_size)(n, model.SN.shape[2])
    return Workspace(np.zeros((n, n), dtype=dt), np.zeros(n, dtype=dt), np.zeros(size, dtype=dt))


# ---------------------------------------------------------------- the equations for the shared integrators
@njit(cache=True)
def _stage(model, work, drive, prescribed, x, a, out):
    """State rates at drive sample ``a`` (:mod:`om_flexarm.model.integrators`): prescribed joint motion, or
    given joint torques."""
    if prescribed:
        prescribed_rates(model, work, x, drive.theta[a], drive.theta_dot[a], drive.theta_ddot[a], out)
    else:
        torque_rates(model, work, x, drive.tau[a], out)


@njit(cache=True)
def _stage_forces(model, work, drive, prescribed, x, a, out):
    """The generalised forces on the integrated coordinates at drive sample ``a``, into ``out[:m]``, and their
    mass matrix in ``work.M``: ``M y_dot = out`` is what :func:`_stage` solves (prescribed joints:
    ``f_modal - M_modal,joint theta_ddot``; free joints: ``f + [tau, 0]``)."""
    N = model.n_modes.shape[0]
    M = work.M
    f = work.f
    if prescribed:
        nm = x.shape[0] // 2
        eom(model, work, drive.theta[a], x[:nm], drive.theta_dot[a], x[nm:])
        thdd = drive.theta_ddot[a]
        for i in range(nm):
            acc = f[N + i]
            for j in range(N):
                acc -= M[N + i, j] * thdd[j]
            out[i] = acc
    else:
        n = M.shape[0]
        eom(model, work, x[:N], x[N:n], x[n:n + N], x[n + N:])
        tau = drive.tau[a]
        for i in range(n):
            out[i] = f[i] + (tau[i] if i < N else 0.0)


@njit(cache=True)
def _drive_torques(model, work, drive, x, a, out):
    """The joint torques enforcing the prescribed motion at drive sample ``a`` (the state rates into ``out``)."""
    return prescribed_rates(model, work, x, drive.theta[a], drive.theta_dot[a], drive.theta_ddot[a], out)


integrators.register(SpatialInvariants, _stage, _stage_forces, _drive_torques)


@njit(cache=True)
def rigid_torque_series(model, work, TH, THD, THDD):
    """Inverse dynamics of the rigid arm (eta = 0) at every sample: ``M_rr theta_ddot - f_r`` (``work`` for
    all n generalised speeds)."""
    N = model.n_modes.shape[0]
    M, f = work.M, work.f
    dt = f.dtype
    out = np.zeros((TH.shape[0], N), dtype=dt)
    zero = np.zeros(M.shape[0] - N, dtype=dt)
    for s in range(TH.shape[0]):
        eom(model, work, TH[s], zero, THD[s], zero)
        for i in range(N):
            acc = -f[i]
            for j in range(N):
                acc += M[i, j] * THDD[s, j]
            out[s, i] = acc
    return out


def prescribed_torque_series(model, work, states, TH, THD, THDD):
    """The joint torques along a prescribed-motion solution ``states`` (one drive row per state).

    A Python loop over the compiled :func:`eom` and :func:`_prescribed_tail` (what :func:`prescribed_rates`
    does, through their entry points, without numba's type dispatch): after a compiled integration both are
    compiled for these types already, whereas a compiled loop around them, or :func:`prescribed_rates`
    compiled on its own, would compile (link, re-optimise and re-emit) the equations of motion once more,
    about 5 s of a first run, for a loop of one call per output point."""
    N = model.n_modes.shape[0]
    dt = work.f.dtype
    states = np.ascontiguousarray(states, dtype=dt)
    TH, THD, THDD = (np.ascontiguousarray(a, dtype=float) for a in (TH, THD, THDD))
    out = np.zeros((states.shape[0], N), dtype=dt)
    rate = np.zeros(states.shape[1], dtype=dt)
    if states.shape[0] == 0:
        return out
    nm = states.shape[1] // 2
    x = states[0]
    equations = compiling.entry(eom, model, work, TH[0], x[:nm], THD[0], x[nm:])
    tail = compiling.entry(_prescribed_tail, model, work, x, THDD[0], rate)
    for s in range(states.shape[0]):
        x = states[s]
        equations(model, work, TH[s], x[:nm], THD[s], x[nm:])
        out[s] = tail(model, work, x, THDD[s], rate)
    return out
