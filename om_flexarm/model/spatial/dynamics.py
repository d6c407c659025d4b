"""Equations of motion of a spatial arm of flexible links (the paper's eqs. 2-9 in 3-D), Kane's method.

Generalised coordinates: joint angles ``theta`` (revolute, arbitrary axes) and modal coordinates ``eta``
of every link; generalised speeds ``y = [theta_dot, eta_dot]``.

Kinematics (eq. 2).  Every frame F of the chain carries its origin velocity ``v`` and angular velocity
``om`` in its own axes, linear in the speeds, ``[v; om] = [Tv; To] y``, and the velocity-product parts
``av``, ``ao`` of their component derivatives (``d/dt [v; om] = [Tv; To] y_dot + [av; ao]``).  Two steps
carry them along the chain:

* translation to a point ``r`` of F (``r_dot`` its rate in F): ``v <- v + om x r + r_dot``,
  ``av <- av + ao x r + om x r_dot``;
* rotation by ``R`` about a unit axis ``u`` through an angle ``alpha`` with rate ``alpha_dot = c . y``:
  ``v <- R^T v``, ``om <- R^T om + u alpha_dot``, ``av <- R^T av - alpha_dot u x (R^T v)``,
  ``ao <- R^T ao - alpha_dot u x (R^T om)``.

Link k's floating frame: the previous tip frame (the base for k = 1), translated by the joint offset,
turned by the fixed offset rotation and by ``theta_k`` about the joint axis.  The tip frame of link k:
translated to the deformed tip node ``(L, 0, 0) + N_tip eta_k`` and turned by the tip node's rotations
``psi = C_tip eta_k`` as three successive elementary rotations, about z by psi_z, then y by psi_y, then x by
psi_x.  For small rotations this is the tip's small rotation to first order, it is exact kinematics (so
energy is conserved), and in a plane (psi_x = psi_y = 0) it is the planar model's tip-slope rotation.

Kane's equations (eqs. 3-9).  A point of link k at ``p = p0 + N eta_k`` moves with ``B z_k``,
``B = [I, -p~, N]``, ``z_k = [v; om; eta_dot_k]``; its acceleration is ``B (z_dot) + c`` with
``c = om x v + om x (om x p) + 2 om x N eta_dot``.  Summing ``T_k^T int B^T (accel) dm`` over the links:

    M = sum_k T_k^T Mz_k T_k                (eqs. 4, 8: Mz_k = int B^T B dm, polynomial in eta_k),
    Q = -sum_k T_k^T (Mz_k a_k + h_k)       (eqs. 5, 9: h_k = int B^T c dm),
    F^s = -[0; K eta]                       (eq. 6),

with ``Mz_k``, ``h_k`` contracted from the invariants of :mod:`om_flexarm.spatial.invariants` (the
paper's P, R).  The sections' polar mass inertia about the link axis (rho I_p, spinning with
``om_x + t(x) . eta_dot``) and the tip bodies (rigid, in their tip frames, full inertia tensor and offset)
are added the same way.  No coupling term is dropped.  ``F`` holds the joint torques, gravity (a global
3-vector), Rayleigh damping and, optionally, the centrifugal geometric stiffness
``-(om_y^2 + om_z^2) K_G eta_k`` (om in link-k axes; the planar model's ``om^2 K_G`` in a plane).
Loops run over links and frames only; every array in the right-hand side is small and dense.
"""
from __future__ import annotations

import numpy as np

from .arm import Arm
from .invariants import LinkInvariants, link_invariants
from ..dynamics import KaneSolutions

EX = np.array([1.0, 0.0, 0.0])
EYE3 = np.eye(3)


def skew(c) -> np.ndarray:
    """Cross-product matrix: skew(c) @ b = c x b."""
    c0, c1, c2 = c
    return np.array([[0.0, -c2, c1], [c2, 0.0, -c0], [-c1, c0, 0.0]])


def cross(a, b) -> np.ndarray:
    """a x b for two 3-vectors (np.cross costs ~10 times more on such small arrays)."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def axis_rotation(axis, angle) -> np.ndarray:
    """Rotation by ``angle`` about the unit ``axis``: ``cos I + sin u~ + (1 - cos) u u^T`` (Rodrigues)."""
    c, s = np.cos(angle), np.sin(angle)
    a = np.asarray(axis, dtype=float)
    return c * EYE3 + s * skew(a) + (1.0 - c) * np.outer(a, a)


def axis_rotations(axis, angles) -> np.ndarray:
    """Batched :func:`axis_rotation`: angles (...,) -> (..., 3, 3)."""
    angles = np.asarray(angles, dtype=float)
    c, s = np.cos(angles)[..., None, None], np.sin(angles)[..., None, None]
    a = np.asarray(axis, dtype=float)
    return c * EYE3 + s * skew(a) + (1.0 - c) * np.outer(a, a)


_TIP_AXES = ((2, np.array([0.0, 0.0, 1.0])), (1, np.array([0.0, 1.0, 0.0])), (0, np.array([1.0, 0.0, 0.0])))


class _Frame:
    """Velocity state of one frame during the recursion (see the module docstring).

    ``Fv = [Tv | v | av]`` and ``Fo = [To | om | ao]``, each (3, n + 2): the columns of the speed
    coefficients, then the velocity, then the velocity-product part of the component derivative, so that
    one matrix product carries all three through a translation or a rotation.
    """

    __slots__ = ("R", "Fv", "Fo", "n")

    def __init__(self, R, n):
        self.R = R
        self.n = n
        self.Fv, self.Fo = np.zeros((3, n + 2)), np.zeros((3, n + 2))

    def translate(self, r, r_dot=None, Tr=None, cols=None):
        """Move the origin to the point r of the frame (moving with r_dot = Tr y[cols] if given)."""
        self.Fv = self.Fv - skew(r) @ self.Fo        # Tv - r~ To,  v + om x r,  av + ao x r
        if r_dot is not None:
            n = self.n
            self.Fv[:, n] += r_dot
            self.Fv[:, n + 1] += cross(self.Fo[:, n], r_dot)
            self.Fv[:, cols] += Tr

    def rotate_fixed(self, R):
        Rt = R.T
        self.R = self.R @ R
        self.Fv, self.Fo = Rt @ self.Fv, Rt @ self.Fo

    def rotate(self, R, u, rate, cols, coeff):
        """Rotate by R about the unit u, with angular rate ``rate = coeff . y[cols]``."""
        n = self.n
        Rt = R.T
        self.R = self.R @ R
        Fv, Fo = Rt @ self.Fv, Rt @ self.Fo
        Fv[:, n + 1] -= rate * cross(u, Fv[:, n])
        Fo[:, n + 1] -= rate * cross(u, Fo[:, n])
        Fo[:, n] += rate * u
        Fo[:, cols] += np.multiply.outer(u, coeff)
        self.Fv, self.Fo = Fv, Fo


def cross_contraction(NN) -> np.ndarray:
    """``eps_cab NN[a, i, b, j]`` (3, m, m) of a link's ``NN`` (3, m, 3, m), eps the permutation symbol."""
    eps = np.zeros((3, 3, 3))
    eps[0, 1, 2] = eps[1, 2, 0] = eps[2, 0, 1] = 1.0
    eps[0, 2, 1] = eps[2, 1, 0] = eps[1, 0, 2] = -1.0
    return np.ascontiguousarray(np.einsum("cab,aibj->cij", eps, NN))


class SpatialDynamics(KaneSolutions):
    """Invariants of one design and the equations of motion built from them."""

    def __init__(self, arm: Arm):
        self.arm = arm
        self._stack_links([
            link_invariants(link, k + 1, arm.geometric_stiffening, arm.rayleigh_alpha_1_s, arm.rayleigh_beta_s)
            for k, link in enumerate(arm.links)])
        self.joints = arm.joints
        self.gravity = np.array(arm.gravity_m_s2, dtype=float)
        # per-link contractions of R (NN) used by the right-hand side, and constant blocks of Mz
        self._NNe = [cross_contraction(inv.NN) for inv in self.links]
        self._NNr = [np.ascontiguousarray(inv.NN.transpose(1, 3, 0, 2).reshape(inv.n_modes, inv.n_modes, 9))
                     for inv in self.links]
        self._tip_rotations = [tuple((i, u) for i, u in _TIP_AXES if inv.C_tip[i].any()) for inv in self.links]
        self._has_tip_body = [bool(inv.tip_mass > 0.0 or inv.Mb[3:, 3:].any()) for inv in self.links]
        self._Mz0 = []
        for inv in self.links:
            mk = inv.n_modes
            Mz = np.zeros((6 + mk, 6 + mk))
            Mz[:3, :3] = inv.m * EYE3
            Mz[:3, 6:] = inv.SN
            Mz[6:, :3] = inv.SN.T
            Mz[6:, 6:] = inv.MNN + inv.TT
            self._Mz0.append(Mz)

    @property
    def NNe(self) -> list:
        """Per link, ``eps_cab NN[a, i, b, j]`` (3, m, m): the contraction of R with the permutation symbol that
        couples the modal rates to the angular velocity (the compiled kernel's ``NNe``)."""
        return self._NNe

    @property
    def has_tip_body(self) -> tuple:
        """Per link, whether its tip body has mass or rotary inertia (its terms are then assembled)."""
        return tuple(self._has_tip_body)

    # ------------------------------------------------------------------ equations of motion
    def mass_and_forces(self, theta, eta, theta_dot, eta_dot):
        """Generalised mass matrix M (n, n) and every generalised force but the joint torques, f (n,):
        ``M y_dot = f + [tau; 0]``."""
        n = self.n
        M = np.zeros((n, n))
        f = np.zeros(n)
        F = _Frame(self.arm.base_rotation, n)
        g = self.gravity
        for k, inv in enumerate(self.links):
            jt = self.joints[k]
            if jt.offset_m.any():
                F.translate(jt.offset_m)
            F.rotate_fixed(jt.offset_rotation)
            F.rotate(axis_rotation(jt.axis, theta[k]), jt.axis, theta_dot[k], k, 1.0)
            sl = self.eta_slices[k]
            q, qd = eta[self.modal_slice(sl)], eta_dot[self.modal_slice(sl)]
            gF = F.R.T @ g
            self._link_terms(inv, k, F, q, qd, gF, M, f)
            # tip frame
            p_tip = inv.length_m * EX + inv.N_tip @ q
            F.translate(p_tip, inv.N_tip @ qd, inv.N_tip, sl)
            psi, psi_dot = inv.C_tip @ q, inv.C_tip @ qd
            for i, u in self._tip_rotations[k]:       # a rotation no mode can excite is the identity
                F.rotate(axis_rotation(u, psi[i]), u, psi_dot[i], sl, inv.C_tip[i])
            if self._has_tip_body[k]:
                self._tip_terms(inv, F, F.R.T @ g, M, f)
        return M, f

    def _link_terms(self, inv: LinkInvariants, k, F: _Frame, q, qd, g, M, f):
        mk, n = inv.n_modes, self.n
        sl = self.eta_slices[k]
        v, om, av, ao = F.Fv[:, n], F.Fo[:, n], F.Fv[:, n + 1], F.Fo[:, n + 1]
        NNe, NNr = self._NNe[k], self._NNr[k]
        S = inv.SN @ q                                                # int p dm
        S[0] += inv.sx
        U = inv.NN @ q                                                # U[a,i,b] = sum_j NN[a,i,b,j] q_j
        XNq = inv.XN @ q
        P2 = q @ U                                                    # int p p^T dm
        P2[0, 0] += inv.I0
        P2[0, :] += XNq
        P2[:, 0] += XNq
        Jb = np.trace(P2) * EYE3 - P2                                 # inertia about the frame origin
        pN = q @ NNe                                                  # int p~ N dm
        pN[1] -= inv.XN[2]
        pN[2] += inv.XN[1]
        Mz = self._Mz0[k].copy()
        Sx = skew(S)
        Mz[:3, 3:6] = -Sx
        Mz[3:6, :3] = Sx
        Mz[3:6, 3:6] = Jb
        Mz[3, 3] += inv.Ipt
        pN[0] += inv.tI
        Mz[3:6, 6:] = pN
        Mz[6:, 3:6] = pN.T
        # velocity products h = int B^T c dm (+ the sections' spin about the link axis)
        wxw = cross(om, v)
        A = q @ (inv.NN @ qd)                                        # int p (N qd)^T dm
        A[0] += inv.XN @ qd
        Hx = inv.Ipt * om[0] + inv.tI @ qd
        O2 = np.outer(om, om)
        O2[np.diag_indices(3)] -= om @ om
        h = np.empty(6 + mk)
        h[:3] = inv.m * wxw + cross(om, cross(om, S)) + 2.0 * cross(om, inv.SN @ qd)
        h[3:6] = (cross(S, wxw) + cross(om, Jb @ om) + 2.0 * (om * np.trace(A) - A.T @ om)
                  + Hx * np.array([0.0, om[2], -om[1]]))
        h[6:] = (inv.SN.T @ wxw + O2[:, 0] @ inv.XN + (NNr @ O2.ravel()) @ q
                 + 2.0 * ((NNr @ skew(om).ravel()) @ qd))
        force = -(Mz[:, :3] @ av + Mz[:, 3:6] @ ao) - h
        force[:3] += inv.m * g
        force[3:6] += cross(S, g)
        force[6:] += inv.SN.T @ g
        stiff = inv.K @ q + inv.D @ qd
        if self.arm.geometric_stiffening:
            stiff = stiff + (om[1] ** 2 + om[2] ** 2) * (inv.KG @ q)
        force[6:] -= stiff
        T = np.zeros((6 + mk, n))
        T[:3] = F.Fv[:, :n]
        T[3:6] = F.Fo[:, :n]
        T[6:, sl] = np.eye(mk)
        M += T.T @ Mz @ T
        f += T.T @ force

    @staticmethod
    def _tip_terms(inv: LinkInvariants, F: _Frame, g, M, f):
        n = F.n
        Mb, m, c = inv.Mb, inv.tip_mass, inv.tip_offset
        v, om = F.Fv[:, n], F.Fo[:, n]
        wxw = cross(om, v)
        h = np.empty(6)
        h[:3] = m * (wxw + cross(om, cross(om, c)))
        h[3:] = m * cross(c, wxw) + cross(om, Mb[3:, 3:] @ om)
        force = -(Mb[:, :3] @ F.Fv[:, n + 1] + Mb[:, 3:] @ F.Fo[:, n + 1]) - h
        force[:3] += m * g
        force[3:] += m * cross(c, g)
        T = np.vstack([F.Fv[:, :n], F.Fo[:, :n]])
        M += T.T @ Mb @ T
        f += T.T @ force

    def static_deflection(self, theta, iterations: int = 50, tol: float = 1e-14):
        """Modal coordinates of static equilibrium under gravity at a pose, zero without gravity
        (:meth:`KaneSolutions.static_deflection` to convergence: relative 1e-14, at most 50 steps)."""
        return super().static_deflection(theta, iterations, tol)

    # ------------------------------------------------------------------ kinematics and energy
    def frames(self, theta, eta):
        """Global poses along the chain for coordinates (..., n_links), (..., n_modes).

        Returns a dict of arrays: ``link_origin`` (..., N, 3), ``link_rotation`` (..., N, 3, 3),
        ``tip_origin``, ``tip_rotation`` (same shapes) and ``end_effector`` (..., 3).
        """
        theta = np.asarray(theta, dtype=float)
        eta = np.asarray(eta, dtype=float)
        lead = theta.shape[:-1]
        R = np.broadcast_to(self.arm.base_rotation, lead + (3, 3))
        r = np.broadcast_to(self.arm.base_position_m, lead + (3,))
        out = {"link_origin": [], "link_rotation": [], "tip_origin": [], "tip_rotation": []}
        for k, inv in enumerate(self.links):
            jt = self.joints[k]
            r = r + np.einsum("...ij,j->...i", R, jt.offset_m)
            R = R @ jt.offset_rotation @ axis_rotations(jt.axis, theta[..., k])
            out["link_origin"].append(r)
            out["link_rotation"].append(R)
            q = eta[..., self.modal_slice(self.eta_slices[k])]
            p_tip = inv.length_m * EX + q @ inv.N_tip.T
            r = r + np.einsum("...ij,...j->...i", R, p_tip)
            psi = q @ inv.C_tip.T
            for i, u in _TIP_AXES:
                R = R @ axis_rotations(u, psi[..., i])
            out["tip_origin"].append(r)
            out["tip_rotation"].append(R)
        res = {key: np.stack(val, axis=-3 if "rotation" in key else -2) for key, val in out.items()}
        res["end_effector"] = r + np.einsum("...ij,j->...i", R, self.arm.end_effector_offset_m)
        return res

    def rigid_link_rates(self, theta, theta_dot):
        """Angular velocity of every rigid link frame in its own axes (all eta = 0), (N, 3)."""
        om = np.zeros(3)
        out = []
        for k, jt in enumerate(self.joints):
            R = jt.offset_rotation @ axis_rotation(jt.axis, theta[k])
            om = R.T @ om + theta_dot[k] * jt.axis
            out.append(om)
        return np.array(out)

    def end_effector(self, theta, eta):
        return self.frames(theta, eta)["end_effector"]

    def energy(self, theta, eta, theta_dot, eta_dot):
        """Kinetic + elastic + gravitational potential energy (J) at one state."""
        M, _ = self.mass_and_forces(theta, eta, theta_dot, eta_dot)
        y = np.concatenate([theta_dot, eta_dot])
        e = 0.5 * y @ M @ y + 0.5 * eta @ self.K @ eta
        if self.gravity.any():
            fr = self.frames(theta, eta)
            for k, inv in enumerate(self.links):
                q = eta[self.modal_slice(self.eta_slices[k])]
                S = inv.sx * EX + inv.SN @ q
                e -= self.gravity @ (inv.m * fr["link_origin"][k] + fr["link_rotation"][k] @ S)
                e -= inv.tip_mass * self.gravity @ (fr["tip_origin"][k] + fr["tip_rotation"][k] @ inv.tip_offset)
        return float(e)
