"""Equations of motion of a planar arm of flexible links (the paper's eqs. 2-9), Kane's method.

Generalised coordinates are the relative joint angles ``theta`` and the modal coordinates ``eta`` of every
link; the generalised speeds are their time derivatives, ``y = [theta_dot, eta_dot]``.  The frame of link
k rides on the deformed tip of link k-1: its origin is that tip's position and its orientation is the
tip's slope plus ``theta_k`` (floating frame of reference, clamped-free modes).

For a point of link k, the velocity in link-frame components is ``B z_k`` with
``B = [I_2, J p, N]``, ``z_k = [w_k, omega_k, eta_dot_k]`` (origin velocity in link axes, absolute angular
rate, modal rates) and ``J`` the planar cross-product matrix.  The recursion over links gives
``z_k = T_k y`` and the velocity-product part ``a_k = T_k_dot y``; the acceleration of the point is
``B (T_k y_dot + a_k) + c`` with ``c = omega J w - omega^2 p + 2 omega J N eta_dot``.  Kane's equations
(eq. 3) then read

    sum_k T_k^T [ Mz_k (T_k y_dot + a_k) + h_k ] = F,   Mz_k = int B^T B dm,   h_k = int B^T c dm,

so that ``M = sum_k T_k^T Mz_k T_k`` (eqs. 4, 8) and ``Q = -sum_k T_k^T (Mz_k a_k + h_k)`` (eqs. 5, 9).
``Mz_k`` and ``h_k`` are polynomials in ``eta_k`` whose coefficients are the invariants of
:mod:`om_flexarm.invariants`; no element is visited here.  Every nonlinear rigid-elastic coupling term of
this model is kept (no term of ``Mz`` or ``h`` is dropped).  ``F`` holds the joint torques, the modal
elastic forces ``-K eta`` (eq. 6), Rayleigh damping, gravity and, as an option, the centrifugal geometric
stiffness ``-omega_k^2 K_G eta_k``.
"""
from __future__ import annotations

import numpy as np

from .arm import Arm
from .invariants import link_invariants, link_matrices

J2 = np.array([[0.0, -1.0], [1.0, 0.0]])


def rot(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


class KaneSolutions:
    """The equations of motion ``M y_dot = f + [tau, 0]`` solved three ways, for any model with
    ``mass_and_forces(theta, eta, theta_dot, eta_dot) -> (M, f)``, ``n_links`` and ``n_modes`` (the planar
    :class:`ArmDynamics` and the spatial ``SpatialDynamics``), and the layout of their coordinates."""

    def _stack_links(self, links) -> None:
        """Lay out the coordinates of ``links`` (one invariants object a link, from the base: ``n_modes``, ``K``,
        ``D``): ``y = [theta, eta_1, eta_2, ...]``, each link's ``eta_slices`` of y, and the block-diagonal modal
        stiffness ``K`` (eq. 6) and Rayleigh damping ``D`` of the stacked eta."""
        self.links = links
        self.n_links = len(links)
        sizes = [inv.n_modes for inv in links]
        self.n_modes = int(sum(sizes))
        self.n = self.n_links + self.n_modes
        starts = self.n_links + np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(int)
        self.eta_slices = [slice(int(s), int(s) + m) for s, m in zip(starts, sizes)]
        self.K = np.zeros((self.n_modes, self.n_modes))      # modal stiffness, block-diagonal (eq. 6)
        self.D = np.zeros((self.n_modes, self.n_modes))      # modal Rayleigh damping, block-diagonal
        for inv, sl in zip(links, self.eta_slices):
            e = self.modal_slice(sl)
            self.K[e, e] = inv.K
            self.D[e, e] = inv.D

    def modal_slice(self, sl):
        """The part of the stacked eta (length n_modes) that belongs to the y-slice ``sl`` of a link."""
        return slice(sl.start - self.n_links, sl.stop - self.n_links)

    def static_deflection(self, theta, iterations: int = 8, tol: float = 0.0):
        """Modal coordinates of static equilibrium under gravity at a pose (zero without gravity): the fixed-point
        iteration ``K eta = f_gravity(eta)``, ``iterations`` steps, fewer once a step changes eta by at most ``tol``
        relative to its size (0, the planar default: every step, as the compiled kernel's static_deflection)."""
        eta = np.zeros(self.n_modes)
        if not np.any(self.gravity != 0.0) or self.n_modes == 0:
            return eta
        nr = self.n_links
        zero = np.zeros(self.n_modes)
        for _ in range(iterations):
            # f holds gravity minus K eta; add K eta back to get the gravity load at this deflection
            _, f = self.mass_and_forces(theta, eta, np.zeros(nr), zero)
            new = np.linalg.solve(self.K, f[nr:] + self.K @ eta)
            done = tol > 0.0 and np.max(np.abs(new - eta)) <= tol * max(np.max(np.abs(new)), 1e-300)
            eta = new
            if done:
                break
        return eta

    def accelerations_prescribed(self, theta, theta_dot, theta_ddot, eta, eta_dot):
        """Modal accelerations and joint torques for prescribed joint motion."""
        nr = self.n_links
        M, f = self.mass_and_forces(theta, eta, theta_dot, eta_dot)
        eta_ddot = np.linalg.solve(M[nr:, nr:], f[nr:] - M[nr:, :nr] @ theta_ddot)
        tau = M[:nr, :nr] @ theta_ddot + M[:nr, nr:] @ eta_ddot - f[:nr]
        return eta_ddot, tau

    def accelerations_torque(self, theta, theta_dot, eta, eta_dot, tau):
        """Joint and modal accelerations for given joint torques."""
        M, f = self.mass_and_forces(theta, eta, theta_dot, eta_dot)
        f[: self.n_links] += tau
        ydot = np.linalg.solve(M, f)
        return ydot[: self.n_links], ydot[self.n_links:]

    def rigid_torques(self, theta, theta_dot, theta_ddot):
        """Inverse dynamics of the rigid arm (all modal coordinates held at zero)."""
        zero = np.zeros(self.n_modes)
        nr = self.n_links
        M, f = self.mass_and_forces(theta, zero, theta_dot, zero)
        return M[:nr, :nr] @ theta_ddot - f[:nr]



class ArmDynamics(KaneSolutions):
    """Invariants of one design and the equations of motion built from them."""

    def __init__(self, arm: Arm):
        self.arm = arm
        # each link's mesh, free-DOF K and M and quadrature points (kept for the design derivatives,
        # om_flexarm.model.sensitivity)
        self.link_matrices = [link_matrices(link) for link in arm.links]
        self._stack_links([
            link_invariants(link, k + 1, arm.geometric_stiffening, arm.rayleigh_alpha_1_s, arm.rayleigh_beta_s,
                            matrices=matrices)
            for k, (link, matrices) in enumerate(zip(arm.links, self.link_matrices))])
        self.gravity = np.asarray(arm.gravity_m_s2, dtype=float)
        self.has_gravity = bool(np.any(self.gravity != 0.0))

    # ------------------------------------------------------------------ equations of motion
    def mass_and_forces(self, theta, eta, theta_dot, eta_dot):
        """Generalised mass matrix M (n, n) and all generalised forces but the joint torques, f (n,).

        ``M y_dot = f + [tau, 0]`` is the equation of motion; ``eta`` and ``eta_dot`` are the stacked
        modal coordinates of all links (length n_modes).
        """
        n, nr = self.n, self.n_links
        M = np.zeros((n, n))
        f = np.zeros(n)
        Tw = np.zeros((2, n))       # origin velocity of the current link frame, in its own axes
        Tom = np.zeros(n)           # absolute angular rate of the current link frame
        w = np.zeros(2)
        aw = np.zeros(2)            # velocity-product part of d(w)/dt
        om = 0.0
        phi = 0.0
        for k, inv in enumerate(self.links):
            sl = self.eta_slices[k]
            e = slice(sl.start - nr, sl.stop - nr)
            q, qd = eta[e], eta_dot[e]
            Tom[k] += 1.0
            om += theta_dot[k]
            phi += theta[k]
            mk = sl.stop - sl.start
            # link-frame polynomials in eta_k
            SNq = inv.SN @ q
            first = np.array([inv.sx + SNq[0], SNq[1]])            # int p dm
            Jfirst = np.array([-first[1], first[0]])               # int J p dm
            MNNq = inv.MNN @ q
            I_om = inv.I0 + 2.0 * inv.g1 @ q + q @ MNNq + inv.J_rot
            row = inv.gJ + inv.Y @ q + inv.r_psi
            Mz = np.empty((3 + mk, 3 + mk))
            Mz[:2, :2] = inv.m * np.eye(2)
            Mz[:2, 2] = Jfirst
            Mz[2, :2] = Jfirst
            Mz[:2, 3:] = inv.SN
            Mz[3:, :2] = inv.SN.T
            Mz[2, 2] = I_om
            Mz[2, 3:] = row
            Mz[3:, 2] = row
            Mz[3:, 3:] = inv.MNN + inv.R_psi
            T = np.zeros((3 + mk, n))
            T[:2] = Tw
            T[2] = Tom
            T[3:, sl] = np.eye(mk)
            M += T.T @ Mz @ T
            # velocity-product and inertial terms
            Jw = J2 @ w
            SNqd = inv.SN @ qd
            h = np.empty(3 + mk)
            h[:2] = om * inv.m * Jw - om**2 * first + 2.0 * om * (J2 @ SNqd)
            h[2] = om * (w @ first) + 2.0 * om * ((inv.g1 + MNNq) @ qd)
            h[3:] = om * (inv.SN.T @ Jw) - om**2 * (inv.g1 + MNNq) + 2.0 * om * (inv.Y @ qd)
            force = -(Mz[:, :2] @ aw + h)
            if self.has_gravity:
                gb = rot(-phi) @ self.gravity
                force[:2] += inv.m * gb
                force[2] += first @ (J2.T @ gb)
                force[3:] += inv.SN.T @ gb
            force[3:] -= inv.K @ q + inv.D @ qd + om**2 * (inv.KG @ q)
            f += T.T @ force
            if k + 1 == self.n_links:
                break
            # carry the frame to the deformed tip of link k
            p_tip = np.array([inv.length_m, 0.0]) + inv.N_tip @ q
            Jp = J2 @ p_tip
            v_rel = inv.N_tip @ qd
            s = w + om * Jp + v_rel
            Ts = Tw + np.outer(Jp, Tom)
            Ts[:, sl] += inv.N_tip
            alpha = inv.c_tip @ q + theta[k + 1]
            alpha_dot = inv.c_tip @ qd + theta_dot[k + 1]
            R = rot(-alpha)
            aw = R @ (aw + om * (J2 @ v_rel) - alpha_dot * (J2 @ s))
            w = R @ s
            Tw = R @ Ts
            Tom = Tom.copy()
            Tom[sl] += inv.c_tip
            om += inv.c_tip @ qd
            phi += inv.c_tip @ q
        return M, f

    # ------------------------------------------------------------------ kinematics and energy
    def frames(self, theta, eta):
        """Link frame origins (..., N, 2), orientations (..., N) and the end effector (..., 2)."""
        theta = np.asarray(theta, dtype=float)
        eta = np.asarray(eta, dtype=float)
        nr = self.n_links
        origin = np.zeros(theta.shape[:-1] + (2,))
        phi = np.zeros(theta.shape[:-1])
        origins, phis = [], []
        for k, inv in enumerate(self.links):
            e = slice(self.eta_slices[k].start - nr, self.eta_slices[k].stop - nr)
            q = eta[..., e]
            phi = phi + theta[..., k]
            origins.append(origin)
            phis.append(phi)
            p_tip = q @ inv.N_tip.T
            p_tip = p_tip + np.array([inv.length_m, 0.0])
            c, s = np.cos(phi), np.sin(phi)
            origin = origin + np.stack([c * p_tip[..., 0] - s * p_tip[..., 1],
                                        s * p_tip[..., 0] + c * p_tip[..., 1]], axis=-1)
            phi = phi + q @ inv.c_tip
        return np.stack(origins, axis=-2), np.stack(phis, axis=-1), origin

    def end_effector(self, theta, eta):
        return self.frames(theta, eta)[2]

    def energy(self, theta, eta, theta_dot, eta_dot):
        """Kinetic plus elastic plus gravitational potential energy (J) at one state."""
        M, _ = self.mass_and_forces(theta, eta, theta_dot, eta_dot)
        y = np.concatenate([theta_dot, eta_dot])
        energy = 0.5 * y @ M @ y + 0.5 * eta @ self.K @ eta
        if self.has_gravity:
            origins, phis, _ = self.frames(theta, eta)
            nr = self.n_links
            for k, inv in enumerate(self.links):
                e = slice(self.eta_slices[k].start - nr, self.eta_slices[k].stop - nr)
                first = np.array([inv.sx, 0.0]) + inv.SN @ eta[e]
                centre = inv.m * origins[k] + rot(phis[k]) @ first
                energy -= self.gravity @ centre
        return float(energy)
