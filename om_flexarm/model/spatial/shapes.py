"""Deformed shapes of a spatial arm's links in global coordinates, the elastic deformation magnified (the 3-D
counterpart of :mod:`om_flexarm.model.shapes`).

A point at abscissa x of link k sits, in the link's floating frame, at ``(x + u(x), v(x), w(x))``; the nodal
displacements are ``phi @ eta_k`` (six DOF per node, root clamped, :mod:`om_flexarm.model.spatial.fem`) and
within each element u is linear and v, w are the cubic Hermite interpolations of the element's own shape
functions (:func:`om_flexarm.model.spatial.fem.shape_functions`).  The link frames come from
:meth:`om_flexarm.model.spatial.dynamics.SpatialDynamics.frames`.

Magnifying by ``scale`` multiplies every modal coordinate, ``eta -> scale * eta``, before both the link
shapes and the frames are computed: each link starts at the magnified tip of the one before it (position and
rotation), and the picture is the arm's exact kinematics of a ``scale`` times larger deformation (the rigid
arm is ``scale = 0``).  The end-effector point (``end_effector_offset_m`` in the last tip frame) is
:func:`arm_shape`'s last point when the offset is not zero.
"""
from __future__ import annotations

import numpy as np

from ..shapes import round_scale      # one round magnification for both kinds
from . import fem
from .dynamics import SpatialDynamics


def link_shape(dyn: SpatialDynamics, k: int, eta_k, points_per_element: int = 8) -> np.ndarray:
    """Link-frame positions (n_points, 3) along link ``k`` (0-based) for its modal coordinates ``eta_k``."""
    inv, link = dyn.links[k], dyn.arm.links[k]
    if link.rigid:                     # a straight segment from the joint to the next (a point if L = 0)
        return np.array([[0.0, 0.0, 0.0], [link.length_m, 0.0, 0.0]])
    n_el = link.n_elements
    l = link.length_m / n_el
    d = np.concatenate([np.zeros(6), inv.modes.phi @ np.asarray(eta_k, dtype=float)])      # (6 (n_el + 1),)
    xi = np.linspace(0.0, 1.0, points_per_element + 1)
    S = fem.shape_functions(xi, np.full(n_el, l))[0]                                        # (n_el, n, 3, 12)
    out = []
    for e in range(n_el):
        disp = S[e] @ d[6 * e:6 * e + 12]                                                   # (n, 3)
        x = (e + xi) * l
        out.append((np.column_stack([x, np.zeros_like(x), np.zeros_like(x)]) + disp)[(1 if e else 0):])
    return np.vstack(out)


def arm_shape(dyn: SpatialDynamics, theta, eta, scale: float = 1.0, points_per_element: int = 8) -> list:
    """Global positions of every link at one instant, deformation x ``scale``: a list of (n_points, 3) arrays,
    one per link from the base, and a last two-point segment from the last tip to the end effector when the
    case has an end-effector offset."""
    eta = scale * np.asarray(eta, dtype=float)
    fr = dyn.frames(np.asarray(theta, dtype=float), eta)
    shapes = []
    for k in range(dyn.n_links):
        local = link_shape(dyn, k, eta[dyn.modal_slice(dyn.eta_slices[k])], points_per_element)
        shapes.append(fr["link_origin"][k] + local @ fr["link_rotation"][k].T)
    if np.any(dyn.arm.end_effector_offset_m):
        shapes.append(np.vstack([fr["tip_origin"][-1], fr["end_effector"]]))
    return shapes


def largest_deflection_m(dyn: SpatialDynamics, theta, eta) -> float:
    """The largest elastic displacement (3-D, m) over the history (theta (n_t, n_links), eta (n_t, n_modes)):
    of any node in its link's frame, and of any link tip and the end effector from the rigid arm's (which
    adds the rotations of the links inboard)."""
    theta, eta = np.atleast_2d(theta), np.atleast_2d(eta)
    largest = 0.0
    for k, inv in enumerate(dyn.links):
        nodal = (eta[:, dyn.modal_slice(dyn.eta_slices[k])] @ inv.modes.phi.T).reshape(len(eta), -1, 6)
        largest = max(largest, float(np.max(np.linalg.norm(nodal[..., :3], axis=-1), initial=0.0)))
    flex, rigid = dyn.frames(theta, eta), dyn.frames(theta, np.zeros_like(eta))
    for key in ("tip_origin", "end_effector"):
        largest = max(largest, float(np.max(np.linalg.norm(flex[key] - rigid[key], axis=-1))))
    return largest


def auto_scale(dyn: SpatialDynamics, theta, eta, fraction: float = 0.05) -> float:
    """A round magnification (1, 2 or 5 times a power of ten, at least 1) that shows the largest elastic
    displacement over the history (:func:`largest_deflection_m`) as about ``fraction`` of the arm's reach (the
    sum of the link lengths)."""
    return round_scale(sum(link.length_m for link in dyn.arm.links), largest_deflection_m(dyn, theta, eta), fraction)
