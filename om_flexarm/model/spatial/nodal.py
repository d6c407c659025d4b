"""Recovery of a spatial arm's stresses and end-effector position from NODAL displacements (not modes), with
analytic derivatives: the design-chain form of :mod:`om_flexarm.model.spatial.recovery` (same equations,
another code path), used by the OpenMDAO recovery component.

Nodal displacements ``U`` (n_t, n_u): every link's nodes from its root (zeros) to its tip, 6 per node
``[u, v, w, rx, ry, rz]`` in link axes, links from the base (the core's ``SpatialResponse.nodal_displacements``
stacked).

* Stresses at the ring points of both nodes of every element, from that element's own shape functions:
  ``sigma = E (u' - D yh v'' - D zh w'')``, ``tau = G D rh rx'`` with the ring point ``(y, z) = D (yh, zh)``
  and the shear radius ``r_t = D rh`` of the element's segment (a designed section scales with its outer
  dimension D, at a fixed or a free wall); the equivalent (von Mises) stress ``s = sqrt(sigma^2 + 3 tau^2)``.
  Two other kinds of element: a given section (``segment = -1``: the points and ``r_t`` are absolute, no
  design variable), and a rectangle with a free wall t (``wall_segment``), whose Bredt shear radius
  ``r_t = (b - t)(h - t) / ((b - t) + (h - t))`` (b = aspect_ratio D, h = D) depends on D and t.
* End effector: the chain of :mod:`om_flexarm.model.spatial.dynamics` (``SpatialDynamics.frames``) driven by
  the tip nodes' displacements and rotations.  Its Jacobian: a revolute joint or an elementary tip rotation
  about the global axis ``w`` through ``o`` moves the end effector by ``w x (r_E - o)``; a tip displacement
  by the link frame's rotation matrix.

Every function is complex-safe (complex-step checks).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import fem

_EX = np.array([1.0, 0.0, 0.0])
_TIP_AXES = ((5, np.array([0.0, 0.0, 1.0])), (4, np.array([0.0, 1.0, 0.0])), (3, np.array([1.0, 0.0, 0.0])))


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _rotations(axis, angles):
    """Rotations (..., 3, 3) by complex-safe ``angles`` (...) about the unit ``axis`` (Rodrigues)."""
    c, s = np.cos(angles)[..., None, None], np.sin(angles)[..., None, None]
    a = np.asarray(axis, dtype=float)
    return c * np.eye(3) + s * _skew(a) + (1.0 - c) * np.outer(a, a)


@dataclass(frozen=True)
class NodalLink:
    """What the recovery needs of one link: geometry, materials, the unit section (D = 1) and the joint."""

    length_m: float
    n_elements: int
    youngs_modulus_Pa: float
    shear_modulus_Pa: float
    point_y: np.ndarray          # (n_ring,) ring point y / D (m for a given section)
    point_z: np.ndarray          # (n_ring,) ring point z / D (m for a given section)
    shear_radius: float          # r_t / D (m for a given section; 1 with a wall_segment)
    point_labels: tuple
    segment: np.ndarray          # (n_elements,) index of each element's outer dimension D in the design; -1: given
    joint_axis: np.ndarray
    joint_offset_m: np.ndarray
    joint_rotation: np.ndarray
    wall_segment: np.ndarray | None = None   # (n_elements,) index of the wall t: a rectangle with a free wall
    aspect_ratio: float = 0.0                # its width over its height D


def bredt_radius(D, t, aspect_ratio):
    """Shear radius r_t = 2 A_m / perimeter of a thin-walled rectangle (height D, width aspect_ratio D, wall t)
    and its partials (dr/dD, dr/dt); complex-safe."""
    u, v = aspect_ratio * D - t, D - t
    w = u + v
    return u * v / w, (aspect_ratio * v**2 + u**2) / w**2, -(u**2 + v**2) / w**2


class NodalRecovery:
    """Stresses, end effector and their derivatives from nodal displacement histories."""

    def __init__(self, links, base_position_m, base_rotation, end_effector_offset_m):
        self.links = tuple(links)
        self.base_position = np.asarray(base_position_m, dtype=float)
        self.base_rotation = np.asarray(base_rotation, dtype=float)
        self.ee_offset = np.asarray(end_effector_offset_m, dtype=float)
        sizes = [6 * (link.n_elements + 1) for link in self.links]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self.n_u = int(self.offsets[-1])
        self.tip_columns = np.array([self.offsets[k] + 6 * link.n_elements + np.arange(6)
                                     for k, link in enumerate(self.links)])          # (n_links, 6)
        ax, bv, bw, bt, dofs, seg, wall, aspect, labels = [], [], [], [], [], [], [], [], []
        for k, link in enumerate(self.links):
            if link.n_elements == 0:                 # a rigid link: its joint's node only, no stress point
                continue
            l = link.length_m / link.n_elements
            _, _, dS, ddS, dT = fem.shape_functions(np.array([0.0, 1.0]), np.full(link.n_elements, l))
            E, G = link.youngs_modulus_Pa, link.shear_modulus_Pa
            for e in range(link.n_elements):
                cols = self.offsets[k] + 6 * e + np.arange(12)
                for end in range(2):
                    for p, name in enumerate(link.point_labels):
                        ax.append(E * dS[e, end, 0])
                        bv.append(E * link.point_y[p] * ddS[e, end, 1])
                        bw.append(E * link.point_z[p] * ddS[e, end, 2])
                        bt.append(G * link.shear_radius * dT[e, end])
                        dofs.append(cols)
                        seg.append(link.segment[e])
                        wall.append(-1 if link.wall_segment is None else link.wall_segment[e])
                        aspect.append(link.aspect_ratio)
                        labels.append(f"L{k + 1}E{e + 1}N{e + end}-{name}")
        self.dofs = np.array(dofs)                   # (n_s, 12) columns of U
        self.segment = np.array(seg, dtype=int)      # (n_s,) outer dimension of each point (-1: a given section)
        self.wall = np.array(wall, dtype=int)        # (n_s,) wall of each point whose shear radius depends on it
        self._bredt = np.flatnonzero(self.wall >= 0)
        self._aspect = np.array(aspect)[self._bredt]
        self._ax, self._b, self._bt = np.array(ax), np.array(bv) + np.array(bw), np.array(bt)   # (n_s, 12)
        self.labels = tuple(labels)
        # the sparsity of d stress / d design: (point, column) pairs, point by point, D before t
        scaled = np.flatnonzero(self.segment >= 0)
        pairs = sorted([(p, 0, self.segment[p]) for p in scaled] + [(p, 1, self.wall[p]) for p in self._bredt])
        self.pair_point = np.array([p for p, _, _ in pairs], dtype=int)
        self.pair_column = np.array([c for _, _, c in pairs], dtype=int)
        self._pair_is_wall = np.array([w == 1 for _, w, _ in pairs], dtype=bool)

    @property
    def n_points(self) -> int:
        return len(self.labels)

    # ------------------------------------------------------------------ stresses
    def _scales(self, D):
        """Per point: the scale S of the stress point (D; 1 for a given section), the scale R of the shear
        radius (S; Bredt's radius with a free rectangular wall) and dR/dD, dR/dt (those points only)."""
        D = np.asarray(D)
        S = np.where(self.segment >= 0, D[np.maximum(self.segment, 0)] if D.size else 1.0, 1.0)
        if not self._bredt.size:
            return S, S, np.ones(len(S)), np.zeros(0)
        R = S.copy()
        r, dr_dD, dr_dt = bredt_radius(D[self.segment[self._bredt]], D[self.wall[self._bredt]], self._aspect)
        R[self._bredt] = r
        dR_dD = np.ones(len(S), dtype=np.result_type(D, float))
        dR_dD[self._bredt] = dr_dD
        return S, R, dR_dD, dr_dt

    def _parts(self, U, D):
        Ue = U[:, self.dofs]                                     # (n_t, n_s, 12)
        S, R, dR_dD, dR_dt = self._scales(D)
        strain = np.einsum("tsj,sj->ts", Ue, self._ax)
        bend = np.einsum("tsj,sj->ts", Ue, self._b)
        twist = np.einsum("tsj,sj->ts", Ue, self._bt)
        return strain - S * bend, R * twist, bend, twist, S, R, dR_dD, dR_dt

    def stresses(self, U, D):
        """Normal stress, torsional shear and von Mises equivalent stress, each (n_t, n_s), Pa."""
        sigma, tau, *_ = self._parts(np.asarray(U), np.asarray(D))
        return sigma, tau, np.sqrt(sigma**2 + 3.0 * tau**2)

    def normal_partials(self, U, D):
        """d sigma / d U[t, dofs] (n_s, 12, constant) and d sigma / d design at the pairs ``pair_point``,
        ``pair_column`` (n_t, n_pairs) of the normal stress (nothing from a wall: sigma = E (u' - S bend))."""
        sigma, tau, bend, twist, S, R, dR_dD, dR_dt = self._parts(np.asarray(U), np.asarray(D))
        d_d = -bend[:, self.pair_point]
        if self._bredt.size:
            d_d[:, self._pair_is_wall] = 0.0
        return self._ax - S[:, None] * self._b, d_d

    def equivalent_partials(self, U, D):
        """d s / d U[t, dofs] (n_t, n_s, 12) and d s / d design at the (point, column) pairs
        ``pair_point``, ``pair_column`` (n_t, n_pairs) of the equivalent stress."""
        sigma, tau, bend, twist, S, R, dR_dD, dR_dt = self._parts(np.asarray(U), np.asarray(D))
        s = np.sqrt(sigma**2 + 3.0 * tau**2)
        inv = np.divide(1.0, s, out=np.zeros_like(s), where=np.abs(s) > 0)
        d_u = (sigma[..., None] * (self._ax - S[:, None] * self._b) + 3.0 * tau[..., None] * R[:, None] * self._bt)
        d_u = d_u * inv[..., None]
        d_outer = (-sigma * bend + 3.0 * tau * twist * dR_dD) * inv
        d_d = d_outer[:, self.pair_point]
        if self._bredt.size:
            d_wall = 3.0 * tau[:, self._bredt] * twist[:, self._bredt] * dR_dt * inv[:, self._bredt]
            d_d[:, self._pair_is_wall] = d_wall      # the wall pairs are in the order of _bredt (sorted by point)
        return d_u, d_d

    # ------------------------------------------------------------------ kinematics
    def _chain(self, theta, U):
        theta = np.asarray(theta)
        U = np.asarray(U)
        dtype = np.result_type(theta, U, float)
        n_t = theta.shape[0]
        R = np.broadcast_to(self.base_rotation, (n_t, 3, 3)).astype(dtype)
        r = np.broadcast_to(self.base_position, (n_t, 3)).astype(dtype)
        axes, links = [], []          # (w, o) of every rotation; (R_link, k) of every tip translation
        for k, link in enumerate(self.links):
            r = r + R @ link.joint_offset_m
            R = R @ link.joint_rotation
            axes.append((R @ link.joint_axis, r, ("theta", k)))
            R = R @ _rotations(link.joint_axis, theta[:, k])
            tip = U[:, self.tip_columns[k]]
            links.append((R, k))
            r = r + np.einsum("tij,tj->ti", R, link.length_m * _EX + tip[:, :3])
            for i, u in _TIP_AXES:
                axes.append((R @ u, r, ("tip", k, i)))
                R = R @ _rotations(u, tip[:, i])
        r_e = r + R @ self.ee_offset
        return r_e, axes, links

    def end_effector(self, theta, U):
        """Global end-effector position (n_t, 3) for joint angles (n_t, n_links) and nodal displacements."""
        return self._chain(theta, U)[0]

    def end_effector_jacobians(self, theta, U):
        """d r_E / d theta (n_t, 3, n_links) and d r_E / d U[tip columns] (n_t, 3, n_links, 6)."""
        r_e, axes, links = self._chain(theta, U)
        n_t, n_l = r_e.shape[0], len(self.links)
        d_theta = np.zeros((n_t, 3, n_l), dtype=r_e.dtype)
        d_tip = np.zeros((n_t, 3, n_l, 6), dtype=r_e.dtype)
        for w, o, what in axes:
            col = np.cross(w, r_e - o)
            if what[0] == "theta":
                d_theta[:, :, what[1]] = col
            else:
                d_tip[:, :, what[1], what[2]] = col
        for R, k in links:
            d_tip[:, :, k, :3] = R
        return d_theta, d_tip
