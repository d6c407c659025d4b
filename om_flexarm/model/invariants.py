"""Per-design inertia and stiffness invariants of one link (the paper's P and R arrays, eq. 8).

A point of link k at undeformed abscissa x has link-frame position ``p = p0 + N(x) eta``, with
``p0 = (x, 0)`` and ``N = S(x) phi`` the modal shape matrix (2 x m).  Everything the equations of motion
need about the link's mass distribution reduces to a handful of integrals over the link (tip body
included), contracted with the modes once per design:

=========  ===========================================  ===========================================
symbol     definition                                   paper
=========  ===========================================  ===========================================
m          int dm                                       sum of m^{ki}
sx         int x dm                                     (rigid first moment)
I0         int x^2 dm                                   (rigid second moment)
SN         int N dm                          (2 x m)    P^{ki} contracted with the modes
g1         int x N_x dm                      (m)        R^{ki} with the rigid shape
gJ         int x N_y dm                      (m)        R^{ki} with the rigid shape
MNN        int N^T N dm                      (m x m)    R^{ki} contracted with the modes
Y          int (N_y^T N_x - N_x^T N_y) dm    (m x m)    the gyroscopic part of R^{ki}
=========  ===========================================  ===========================================

The right-hand side of the equations of motion touches only these small dense arrays, so its cost does
not depend on the number of finite elements.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import fem
from .arm import Link
from .modes import Modes, link_basis


@dataclass(frozen=True)
class StressPoint:
    """A stress sampling point: top or bottom fibre at a node, evaluated in an adjacent element."""

    link: int      # 1-based
    element: int   # 1-based within the link
    node: int      # 0-based within the link (0 = joint)
    fibre: str     # "top" or "bottom"

    @property
    def label(self) -> str:
        return f"L{self.link}E{self.element}N{self.node}-{self.fibre}"


@dataclass(frozen=True, eq=False)
class LinkInvariantsBase:
    """The first fields of a planar and of a spatial link's invariants: the link's length, its reduced basis, its
    mass ``m = int dm`` and its rigid first and second moments ``sx = int x dm``, ``I0 = int x^2 dm``."""

    length_m: float
    modes: Modes
    m: float
    sx: float
    I0: float

    @property
    def n_modes(self) -> int:
        return self.modes.phi.shape[1]


@dataclass(frozen=True)
class LinkInvariants(LinkInvariantsBase):
    J_rot: float
    SN: np.ndarray
    g1: np.ndarray
    gJ: np.ndarray
    MNN: np.ndarray
    Y: np.ndarray
    r_psi: np.ndarray
    R_psi: np.ndarray
    N_tip: np.ndarray
    c_tip: np.ndarray
    K: np.ndarray
    KG: np.ndarray
    D: np.ndarray
    stress: np.ndarray
    stress_points: tuple[StressPoint, ...]


def link_matrices(link: Link):
    """Free-DOF stiffness and consistent mass matrices and the quadrature points of a link."""
    mesh = fem.LinkMesh(link.length_m, link.n_elements)
    sec = link.section
    ke = fem.element_stiffness(link.youngs_modulus_Pa, sec.area_m2, sec.second_moment_m4, mesh.element_length)
    K = fem.scatter(ke, mesh.element_dofs(), mesh.n_free)
    q = fem.beam_quadrature(mesh, link.density_kg_m3 * sec.area_m2)
    M = fem.consistent_mass(q)
    return mesh, K, M, q


def centrifugal_axial_force(mesh: fem.LinkMesh, mass_per_length, tip_mass_kg, x, tip_x_m=None):
    """Axial force P(x) = int_x^L rho A s ds + m_tip x_tip per unit squared angular rate (N s^2), the tip mass at
    the abscissa ``tip_x_m`` (None: the link's tip, L); one definition for the planar and the spatial link."""
    nodes = mesh.node_x
    mu = np.asarray(mass_per_length)       # real, or complex under a complex step (model.sensitivity)
    seg = mu * 0.5 * (nodes[1:] ** 2 - nodes[:-1] ** 2)
    beyond = np.concatenate([np.cumsum(seg[::-1])[::-1][1:], [0.0]])   # elements strictly after e
    e = np.minimum((x // mesh.element_length).astype(int), mesh.n_elements - 1)
    tip_x_m = mesh.length_m if tip_x_m is None else tip_x_m
    return mu[e] * 0.5 * (nodes[e + 1] ** 2 - x**2) + beyond[e] + tip_mass_kg * tip_x_m


def stress_recovery(link: Link, mesh: fem.LinkMesh, phi: np.ndarray):
    """Matrix (4 n_el, m) mapping modal coordinates to fibre stresses (Pa), rows as :func:`stress_points_of`.

    Each element gives, at each of its two nodes, the top fibre stress E (eps - c kappa) and the bottom
    fibre stress E (eps + c kappa); eps = du/dx, kappa = d2v/dx2 from the element's own shape functions.
    """
    n_el, l = mesh.n_elements, mesh.element_length
    _, _, ddh = fem.hermite(np.array([0.0, 1.0]))
    E = link.youngs_modulus_Pa
    c = np.asarray(link.section.fibre_distance_m)
    rows = np.zeros((n_el, 4, 6), dtype=np.result_type(c, phi))
    for end in range(2):
        strain = np.array([-1.0, 0, 0, 1.0, 0, 0]) / l
        curvature = np.zeros(6)
        curvature[[1, 2, 4, 5]] = ddh[end] * np.array([1.0, l, 1.0, l]) / l**2
        rows[:, 2 * end] = E * (strain[None] - c[:, None] * curvature[None])
        rows[:, 2 * end + 1] = E * (strain[None] + c[:, None] * curvature[None])
    full = np.zeros((n_el * 4, mesh.n_free + 3), dtype=rows.dtype)
    cols = mesh.element_dofs() + 3
    full[np.arange(n_el * 4).reshape(n_el, 4)[:, :, None], cols[:, None, :]] = rows
    return full[:, 3:] @ phi


def stress_points_of(link_number: int, n_elements: int) -> tuple[StressPoint, ...]:
    return tuple(StressPoint(link_number, e + 1, e + end, fibre)
                 for e in range(n_elements) for end in range(2) for fibre in ("top", "bottom"))


def link_invariants(link: Link, link_number: int = 1, geometric_stiffening: bool = False,
                    rayleigh_alpha_1_s: float = 0.0, rayleigh_beta_s: float = 0.0,
                    matrices=None) -> LinkInvariants:
    """All per-design invariants of one link; ``link_number`` (1-based) labels its stress points.
    ``matrices``: :func:`link_matrices` of ``link`` if already built."""
    mesh, K, M, q = link_matrices(link) if matrices is None else matrices
    modes = link_basis(K, M, link.n_bending_modes, link.n_axial_modes, link.tip_mass_kg,
                       link.tip_rotary_inertia_kg_m2, link.modes_include_attached, link.basis)
    return contracted_invariants(link, link_number, mesh, K, q, modes, geometric_stiffening, rayleigh_alpha_1_s,
                                 rayleigh_beta_s)


def contracted_invariants(link: Link, link_number: int, mesh: fem.LinkMesh, K, q: fem.QuadraturePoints,
                          modes: Modes, geometric_stiffening: bool = False, rayleigh_alpha_1_s: float = 0.0,
                          rayleigh_beta_s: float = 0.0) -> LinkInvariants:
    """The invariants of one link from its free-DOF stiffness ``K``, quadrature ``q`` and ``modes``.

    Every value is a polynomial in the quadrature weights, the mode shapes, ``K`` and the section, with no
    real-only operation: complex inputs (a complex step of the design, :mod:`om_flexarm.model.sensitivity`)
    give complex invariants whose imaginary parts carry the exact derivatives."""
    phi = modes.phi
    tip = fem.node_selector(mesh, -1)
    # the tip body is one more mass point, at x = L
    x = np.append(q.x, link.length_m)
    w = np.append(q.w, link.tip_mass_kg)
    N = np.concatenate([q.S, tip[None, :2]], axis=0) @ phi          # (n_pts, 2, m)
    Nx, Ny = N[:, 0], N[:, 1]
    SN = np.einsum("p,pam->am", w, N)
    MNN = np.einsum("p,pai,paj->ij", w, N, N)
    Y = np.einsum("p,pi,pj->ij", w, Ny, Nx)
    Y = Y - Y.T
    c_tip = tip[2] @ phi
    J = link.tip_rotary_inertia_kg_m2
    Kmod = phi.T @ K @ phi
    if geometric_stiffening:
        mu = link.density_kg_m3 * np.asarray(link.section.area_m2)
        P = centrifugal_axial_force(mesh, mu, link.tip_mass_kg, q.x)
        KG = phi.T @ fem.geometric_stiffness(q, P) @ phi
    else:
        KG = np.zeros_like(Kmod)
    D = rayleigh_alpha_1_s * MNN + rayleigh_beta_s * Kmod
    stress = stress_recovery(link, mesh, phi)
    real = not np.iscomplexobj(w)
    return LinkInvariants(
        length_m=link.length_m, modes=modes, m=float(w.sum()) if real else w.sum(),
        sx=float(w @ x) if real else w @ x, I0=float(w @ x**2) if real else w @ x**2,
        J_rot=float(J), SN=SN, g1=np.einsum("p,p,pm->m", w, x, Nx), gJ=np.einsum("p,p,pm->m", w, x, Ny),
        MNN=MNN, Y=Y, r_psi=J * c_tip, R_psi=J * np.outer(c_tip, c_tip), N_tip=tip[:2] @ phi, c_tip=c_tip,
        K=Kmod, KG=KG, D=D, stress=stress, stress_points=stress_points_of(link_number, link.n_elements))


def invariant_tangents(link: Link, invariants: LinkInvariants, mesh: fem.LinkMesh, K, q: fem.QuadraturePoints,
                       dK, dw, dphi, geometric_stiffening: bool = False, rayleigh_alpha_1_s: float = 0.0,
                       rayleigh_beta_s: float = 0.0) -> dict:
    """The derivatives of :func:`contracted_invariants` along P design directions at once, as a dict of the
    :class:`LinkInvariants` field names the equations of motion read to arrays with a leading axis of P (not
    ``stress``: the stresses are recovered from the nodal displacements downstream).

    ``invariants``: the link's (real) invariants; ``dK`` (P, n_free, n_free), ``dw`` (P, n_pts) the derivatives
    of the free-DOF stiffness and of the quadrature's mass weights, ``dphi`` (P, n_free, m) of the mode shapes
    (:func:`~om_flexarm.model.modes.mode_derivatives`).  Every
    invariant is a polynomial in ``w``, ``phi``, ``K`` and the section, so this is its product rule, term by
    term (the tip body's mass and rotary inertia do not depend on the design).
    """
    phi = invariants.modes.phi
    P = dphi.shape[0]
    tip = fem.node_selector(mesh, -1)
    x = np.append(q.x, link.length_m)
    w = np.append(q.w, link.tip_mass_kg)
    dw = np.concatenate([dw, np.zeros((P, 1))], axis=1)
    S = np.concatenate([q.S, tip[None, :2]], axis=0)                # (n_pts, 2, n_free)
    n_pts, m = S.shape[0], phi.shape[1]
    N = S @ phi                                                      # (n_pts, 2, m)
    dN = (S.reshape(2 * n_pts, -1) @ dphi).reshape(P, n_pts, 2, m)
    Nx, Ny, dNx, dNy = N[:, 0], N[:, 1], dN[:, :, 0], dN[:, :, 1]
    wdN = w[None, :, None, None] * dN
    dSN = (dw @ N.reshape(n_pts, 2 * m)).reshape(P, 2, m) + wdN.sum(axis=1)
    cross = wdN.reshape(P, 2 * n_pts, m).transpose(0, 2, 1) @ N.reshape(2 * n_pts, m)
    NN = np.einsum("xai,xaj->xij", N, N).reshape(n_pts, m * m)
    dMNN = (dw @ NN).reshape(P, m, m) + cross + cross.transpose(0, 2, 1)
    dY = ((dw @ (Ny[:, :, None] * Nx[:, None, :]).reshape(n_pts, m * m)).reshape(P, m, m)
          + wdN[:, :, 1].transpose(0, 2, 1) @ Nx + (w[:, None] * Ny).T @ dNx)
    dY = dY - dY.transpose(0, 2, 1)
    c_tip = invariants.c_tip
    dc_tip = dphi.transpose(0, 2, 1) @ tip[2]                        # (P, m)
    J = link.tip_rotary_inertia_kg_m2
    Kphi = K @ phi
    half = dphi.transpose(0, 2, 1) @ Kphi
    dKmod = half + half.transpose(0, 2, 1) + phi.T @ dK @ phi
    if geometric_stiffening:
        mu = link.density_kg_m3 * np.asarray(link.section.area_m2)
        G = fem.geometric_stiffness(q, centrifugal_axial_force(mesh, mu, link.tip_mass_kg, q.x))
        half = dphi.transpose(0, 2, 1) @ (G @ phi)
        # the axial force is affine in the mass per length (the tip mass enters as a constant)
        dmu = dw[:, :-1].reshape(P, mesh.n_elements, fem.N_GAUSS).sum(axis=2) / mesh.element_length
        dG = np.stack([fem.geometric_stiffness(q, centrifugal_axial_force(mesh, dmu[j], 0.0, q.x))
                       for j in range(P)])
        dKG = half + half.transpose(0, 2, 1) + phi.T @ dG @ phi
    else:
        dKG = np.zeros_like(dKmod)
    dMNN_D = rayleigh_alpha_1_s * dMNN + rayleigh_beta_s * dKmod
    return dict(
        m=dw.sum(axis=1), sx=dw @ x, I0=dw @ x**2, J_rot=np.zeros(P), SN=dSN,
        g1=dw @ (x[:, None] * Nx) + (w * x) @ dNx, gJ=dw @ (x[:, None] * Ny) + (w * x) @ dNy,
        MNN=dMNN, Y=dY, r_psi=J * dc_tip,
        R_psi=J * (dc_tip[:, :, None] * c_tip[None, None, :] + c_tip[None, :, None] * dc_tip[:, None, :]),
        N_tip=tip[:2] @ dphi, c_tip=dc_tip, K=dKmod, KG=dKG, D=dMNN_D)
