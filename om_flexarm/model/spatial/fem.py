"""12-DOF Euler-Bernoulli space-frame elements and the clamped-free assembly of one link.

These are the paper's element shape functions ``phi^{ki}`` (eq. 7: p, r = 1, 2, 3 displacement components,
s = 1..12 element DOF).  Each node carries six DOF in the link (or element) axes, ordered
``[u, v, w, rx, ry, rz]``: displacements along x (axial), y, z and small rotations about x (twist), y and z.
Interpolation on ``xi = s / l`` in [0, 1]:

* axial ``u`` and twist ``rx``: linear;
* bending in the x-y plane (about local z): ``v`` by cubic Hermite polynomials with ``rz = dv/dx``;
* bending in the x-z plane (about local y): ``w`` by cubic Hermite polynomials with ``ry = -dw/dx``.

Stiffness: ``int (E A u'^2 + G J rx'^2 + E I_z v''^2 + E I_y w''^2) dx``.  Consistent mass: translation
``int rho A (u^2 + v^2 + w^2) dx`` plus the torsional polar mass inertia ``int rho I_p rx^2 dx``; the rotary
inertia of bending (``rho I_y ry^2``, ``rho I_z rz^2``, Rayleigh beam) is NOT kept, as in the paper's
Euler-Bernoulli elements and the planar model.  All integrals use 4-point Gauss-Legendre quadrature per
element (exact for every polynomial product that occurs, degree <= 7), vectorised over elements, so the
element matrices and the inertia invariants (:mod:`om_flexarm.spatial.invariants`) share sample points.

Node 0 of a link is clamped at its joint: a link of ``E`` elements has ``6 E`` free DOF, node by node.
:func:`frame_stiffness` assembles elements of arbitrary orientation into a space frame (static checks).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import fem as planar_fem
from ..fem import hermite, node_selector, scatter     # one assembly, node gather and Hermite basis for both kinds
from .sections import SectionArrays

DOF_PER_NODE = 6
N_GAUSS = 4
_XI, _WG = np.polynomial.legendre.leggauss(N_GAUSS)
GAUSS_XI = 0.5 * (_XI + 1.0)
GAUSS_W = 0.5 * _WG
U, V, W, RX, RY, RZ = range(6)


def shape_functions(xi, l):
    """Element interpolation at xi (n,) for element lengths l (n_el,).

    Returns ``S`` (n_el, n, 3, 12): displacement (u, v, w) per element DOF; ``T`` (n_el, n, 12): twist rx;
    ``dS`` (n_el, n, 3, 12): d/dx of (u, v, w); ``ddS`` (n_el, n, 3, 12): d2/dx2 of (u, v, w);
    ``dT`` (n_el, n, 12): d(rx)/dx.
    """
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    l = np.atleast_1d(np.asarray(l, dtype=float))[:, None, None]
    h, dh, ddh = (a[None] for a in hermite(xi))
    n_el, n = l.shape[0], xi.size
    S = np.zeros((n_el, n, 3, 12))
    dS = np.zeros_like(S)
    ddS = np.zeros_like(S)
    T = np.zeros((n_el, n, 12))
    dT = np.zeros_like(T)
    lin, dlin = np.stack([1 - xi, xi], -1)[None], np.array([-1.0, 1.0])[None, None] / l
    S[:, :, 0, [U, U + 6]] = lin
    dS[:, :, 0, [U, U + 6]] = dlin
    T[:, :, [RX, RX + 6]] = lin
    dT[:, :, [RX, RX + 6]] = dlin
    # v: [v1, rz1, v2, rz2] -> [H1, l H2, H3, l H4];  w: [w1, ry1, w2, ry2] -> [H1, -l H2, H3, -l H4]
    one = np.ones_like(l)
    fv = np.concatenate([one, l, one, l], axis=-1)
    fw = np.concatenate([one, -l, one, -l], axis=-1)
    for comp, dofs, f in ((1, [V, RZ, V + 6, RZ + 6], fv), (2, [W, RY, W + 6, RY + 6], fw)):
        S[:, :, comp, dofs] = h * f
        dS[:, :, comp, dofs] = dh * f / l
        ddS[:, :, comp, dofs] = ddh * f / l**2
    return S, T, dS, ddS, dT


def element_matrices(E, G, rho, sec: SectionArrays, l):
    """Stiffness and consistent mass of every element, each (n_el, 12, 12), local DOF order (node 1, node 2)."""
    l = np.broadcast_to(np.asarray(l, dtype=float), sec.A.shape)
    S, T, dS, ddS, dT = shape_functions(GAUSS_XI, l)
    wl = GAUSS_W[None, :] * l[:, None]                                   # (n_el, n_g) length weights
    k = (np.einsum("eg,egi,egj->eij", (E * sec.A)[:, None] * wl, dS[:, :, 0], dS[:, :, 0])
         + np.einsum("eg,egi,egj->eij", (G * sec.J)[:, None] * wl, dT, dT)
         + np.einsum("eg,egi,egj->eij", (E * sec.Iz)[:, None] * wl, ddS[:, :, 1], ddS[:, :, 1])
         + np.einsum("eg,egi,egj->eij", (E * sec.Iy)[:, None] * wl, ddS[:, :, 2], ddS[:, :, 2]))
    m = (np.einsum("eg,egai,egaj->eij", (rho * sec.A)[:, None] * wl, S, S)
         + np.einsum("eg,egi,egj->eij", (rho * sec.Ip)[:, None] * wl, T, T))
    return k, m


@dataclass(frozen=True)
class LinkMesh(planar_fem.LinkMesh):
    """Uniform mesh of one straight link along its local x axis: the one :class:`om_flexarm.model.fem.LinkMesh`
    with six DOF per node (element DOF -6..-1 for the clamped root node)."""

    dof_per_node: int = DOF_PER_NODE


def link_matrices(mesh: LinkMesh, E, G, rho, sec: SectionArrays):
    """Free-DOF stiffness and consistent mass matrices (6E x 6E) of a clamped-free link."""
    if sec.A.shape != (mesh.n_elements,):
        raise ValueError(f"link sections: expected {mesh.n_elements} element sections, got {sec.A.shape[0]}")
    k, m = element_matrices(E, G, rho, sec, mesh.element_length)
    dofs = mesh.element_dofs()
    return scatter(k, dofs, mesh.n_free), scatter(m, dofs, mesh.n_free)


@dataclass(frozen=True)
class Quadrature:
    """Gauss points of a link: abscissa ``x``, length weights ``dx``, mass weights ``w`` (rho A dx), polar
    inertia weights ``wp`` (rho I_p dx), and maps of the free DOF to displacement ``S`` (n_p, 3, n_free),
    twist ``T`` (n_p, n_free) and the slopes (v', w') ``dS`` (n_p, 2, n_free)."""

    x: np.ndarray
    dx: np.ndarray
    w: np.ndarray
    wp: np.ndarray
    S: np.ndarray
    T: np.ndarray
    dS: np.ndarray


def link_quadrature(mesh: LinkMesh, rho, sec: SectionArrays) -> Quadrature:
    n_el, l = mesh.n_elements, mesh.element_length
    S, T, dS, _, _ = shape_functions(GAUSS_XI, np.full(n_el, l))
    x = (mesh.node_x[:-1, None] + GAUSS_XI[None, :] * l).ravel()
    dx = np.tile(GAUSS_W * l, n_el)
    n_p, nf = n_el * N_GAUSS, mesh.n_free
    cols = mesh.element_dofs() + 6                                       # (n_el, 12)
    rows = np.arange(n_p).reshape(n_el, N_GAUSS)
    Sf = np.zeros((n_p, 3, nf + 6))
    Tf = np.zeros((n_p, nf + 6))
    dSf = np.zeros((n_p, 2, nf + 6))
    Sf[rows[:, :, None, None], np.arange(3)[None, None, :, None], cols[:, None, None, :]] = S
    Tf[rows[:, :, None], cols[:, None, :]] = T
    dSf[rows[:, :, None, None], np.arange(2)[None, None, :, None], cols[:, None, None, :]] = dS[:, :, 1:]
    return Quadrature(x, dx, np.repeat(rho * sec.A, N_GAUSS) * dx, np.repeat(rho * sec.Ip, N_GAUSS) * dx,
                      Sf[:, :, 6:], Tf[:, 6:], dSf[:, :, 6:])


def geometric_stiffness(q: Quadrature, axial_force) -> np.ndarray:
    """Geometric stiffness int P(x) (v'^2 + w'^2) dx of the free DOF for the axial force P at the points."""
    return np.einsum("p,pai,paj->ij", np.asarray(axial_force) * q.dx, q.dS, q.dS)


def element_rotation(start, end, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Rows = the element's local axes in global components: x along the element, z = x cross ``up``
    (normalised), y = z cross x."""
    ex = np.asarray(end, float) - np.asarray(start, float)
    ex = ex / np.linalg.norm(ex)
    ez = np.cross(ex, np.asarray(up, float))
    if np.linalg.norm(ez) < 1e-12:
        raise ValueError("frame element: the 'up' vector must not be parallel to the element")
    ez = ez / np.linalg.norm(ez)
    return np.array([ex, np.cross(ez, ex), ez])


def frame_stiffness(nodes, elements, E, G, sections, ups) -> np.ndarray:
    """Global stiffness (6 n_nodes square) of a space frame.

    ``nodes`` (n, 3) positions; ``elements`` (n_el, 2) node indices; ``sections`` a :class:`SectionArrays`
    of the elements; ``ups`` (n_el, 3) vectors fixing each element's local axes (:func:`element_rotation`).
    """
    nodes = np.asarray(nodes, float)
    elements = np.asarray(elements, int)
    lengths = np.linalg.norm(nodes[elements[:, 1]] - nodes[elements[:, 0]], axis=1)
    K = np.zeros((6 * len(nodes), 6 * len(nodes)))
    for e, (a, b) in enumerate(elements):
        one = SectionArrays(*(getattr(sections, f)[e:e + 1] for f in ("A", "Iy", "Iz", "J", "Ip", "r_t", "py", "pz")),
                            sections.labels)
        k, _ = element_matrices(E, G, 1.0, one, lengths[e])
        lam = element_rotation(nodes[a], nodes[b], ups[e])
        Tm = np.kron(np.eye(4), lam)
        dofs = np.concatenate([6 * a + np.arange(6), 6 * b + np.arange(6)])
        K[np.ix_(dofs, dofs)] += Tm.T @ k[0] @ Tm
    return K
