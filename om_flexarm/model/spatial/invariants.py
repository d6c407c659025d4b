"""Per-design invariants of one spatial link: the paper's time-invariant arrays P and R (eq. 8) in 3-D.

A point of link k at undeformed abscissa x has link-frame position ``p = p0 + N(x) eta`` with
``p0 = (x, 0, 0)`` and ``N = S(x) phi`` (3 x m) the modal shape matrix (``S`` the element shape functions
``phi^{ki}`` of eq. 7 scattered to the link's free DOF, ``phi`` the modes).  The paper's
``P^{ki}_{zs} = int rho phi_zs dV`` and ``R^{ki}_{zusv} = int rho phi_zs phi_uv dV``, contracted with the
modes once per design, are

========  =====================================  =========================================
symbol    definition                             paper
========  =====================================  =========================================
m         int dm                                 sum_i m^{ki}
sx, I0    int x dm, int x^2 dm                   rigid moments (P, R with the rigid shape)
SN        int N dm                   (3, m)      P^{ki} with the modes
XN        int x N dm                 (3, m)      R^{ki} with the rigid shape and the modes
NN        int N_ai N_bj dm     (3, m, 3, m)      R^{ki} with the modes (a, b the p, r = 1..3 of eq. 7)
MNN       sum_a NN[a, :, a, :]       (m, m)      its trace: the modal mass of the translations
Ipt, tI,  int rho I_p dx, int rho I_p t dx,      the polar mass inertia of the sections about the
TT        int rho I_p t t^T dx                   link axis, t(x) = twist per mode
========  =====================================  =========================================

plus the tip node's translation ``N_tip`` (3, m) and rotations ``C_tip`` (3, m), the tip body's 6x6 mass
matrix ``Mb`` in tip-frame axes, and the modal stiffness ``K`` (eq. 6), geometric stiffness ``KG``, Rayleigh
damping ``D`` and the stress-recovery matrices.  The equations of motion touch only these arrays.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import fem
from .arm import Link, RigidLink
from .modes import Modes, link_basis, rigid_body_mass
from ..invariants import LinkInvariantsBase, centrifugal_axial_force


@dataclass(frozen=True)
class StressPoint:
    """A stress sampling point: a section ring point at a node, evaluated in an adjacent element."""

    link: int      # 1-based
    element: int   # 1-based within the link
    node: int      # 0-based within the link (0 = joint)
    point: str     # section point label ("top", "bottom", ...)

    @property
    def label(self) -> str:
        return f"L{self.link}E{self.element}N{self.node}-{self.point}"


@dataclass(frozen=True, eq=False)
class LinkInvariants(LinkInvariantsBase):
    SN: np.ndarray
    XN: np.ndarray
    NN: np.ndarray
    MNN: np.ndarray
    Ipt: float
    tI: np.ndarray
    TT: np.ndarray
    N_tip: np.ndarray
    C_tip: np.ndarray
    tip_mass: float
    tip_offset: np.ndarray
    Mb: np.ndarray
    K: np.ndarray
    KG: np.ndarray
    D: np.ndarray
    sigma: np.ndarray            # (n_el * 2 * n_ring, m): normal stress at the ring points
    tau: np.ndarray              # (n_el * 2, m): torsional shear stress (largest over the section)
    n_ring: int
    stress_points: tuple

    @property
    def P(self) -> np.ndarray:
        """The paper's P^{ki} summed over the link's elements and contracted with the modes: int N dm."""
        return self.SN

    @property
    def R(self) -> np.ndarray:
        """The paper's R^{ki} summed over the elements and contracted with the modes: int N_ai N_bj dm."""
        return self.NN


def stress_recovery(link: Link, mesh: fem.LinkMesh, phi: np.ndarray, sec=None):
    """Matrices mapping the modal coordinates to stresses at both nodes of every element (own shape functions):
    ``sigma = E (u' - y v'' - z w'')`` at every ring point (y, z) and ``tau = G r_t rx'``; ``sec``: the link's
    section arrays (default ``link.section_arrays``)."""
    sec = link.section_arrays if sec is None else sec
    n_el, l = mesh.n_elements, mesh.element_length
    _, _, dS, ddS, dT = fem.shape_functions(np.array([0.0, 1.0]), np.full(n_el, l))
    E, G = link.youngs_modulus_Pa, link.shear_modulus_Pa
    # (n_el, 2 ends, n_ring, 12)
    rows = E * (dS[:, :, None, 0, :] - sec.py[:, None, :, None] * ddS[:, :, None, 1, :]
                - sec.pz[:, None, :, None] * ddS[:, :, None, 2, :])
    trows = G * sec.r_t[:, None, None] * dT                                  # (n_el, 2, 12)
    n_ring = sec.py.shape[1]
    cols = mesh.element_dofs() + 6
    full = np.zeros((n_el, 2, n_ring, mesh.n_free + 6), dtype=np.result_type(rows, phi))
    full[np.arange(n_el)[:, None, None, None], np.arange(2)[None, :, None, None],
         np.arange(n_ring)[None, None, :, None], cols[:, None, None, :]] = rows
    tfull = np.zeros((n_el, 2, mesh.n_free + 6), dtype=np.result_type(trows, phi))
    tfull[np.arange(n_el)[:, None, None], np.arange(2)[None, :, None], cols[:, None, :]] = trows
    return (full.reshape(-1, mesh.n_free + 6)[:, 6:] @ phi, tfull.reshape(-1, mesh.n_free + 6)[:, 6:] @ phi,
            n_ring)


def stress_points_of(link_number: int, link: Link) -> tuple:
    labels = link.sections[0].point_labels
    return tuple(StressPoint(link_number, e + 1, e + end, p)
                 for e in range(link.n_elements) for end in range(2) for p in labels)


def rigid_invariants(link: RigidLink) -> LinkInvariants:
    """The invariants of a rigid link: no modes and no beam (every beam moment zero), its body as the tip body
    of its tip frame (the floating frame moved by ``(L, 0, 0)``), no stress points.  The equations of motion
    need nothing else: a link with zero modes and a tip body is a rigid body."""
    tip = link.tip
    z3, z = np.zeros((3, 0)), np.zeros((0, 0))
    modes = Modes(np.zeros((0, 0)), np.zeros(0), ())
    return LinkInvariants(
        length_m=float(link.length_m), modes=modes, m=0.0, sx=0.0, I0=0.0, SN=z3, XN=z3,
        NN=np.zeros((3, 0, 3, 0)), MNN=z, Ipt=0.0, tI=np.zeros(0), TT=z, N_tip=z3, C_tip=z3,
        tip_mass=float(tip.mass_kg), tip_offset=np.array(tip.offset_m),
        Mb=rigid_body_mass(tip.mass_kg, tip.inertia_kg_m2, tip.offset_m), K=z, KG=z, D=z,
        sigma=z, tau=z, n_ring=0, stress_points=())


def link_invariants(link: Link, link_number: int = 1, geometric_stiffening: bool = False,
                    rayleigh_alpha_1_s: float = 0.0, rayleigh_beta_s: float = 0.0) -> LinkInvariants:
    """All per-design invariants of one link; ``link_number`` (1-based) labels its stress points.  A
    :class:`~om_flexarm.model.spatial.arm.RigidLink`: :func:`rigid_invariants`."""
    if link.rigid:
        return rigid_invariants(link)
    mesh = fem.LinkMesh(link.length_m, link.n_elements)
    sec = link.section_arrays
    K, M = fem.link_matrices(mesh, link.youngs_modulus_Pa, link.shear_modulus_Pa, link.density_kg_m3, sec)
    tip = link.tip
    modes = link_basis(K, M, link.mode_counts, tip.mass_kg, tip.inertia_kg_m2, tip.offset_m,
                       link.modes_include_attached, link.basis)
    q = fem.link_quadrature(mesh, link.density_kg_m3, sec)
    return contracted_invariants(link, link_number, mesh, sec, K, q, modes, geometric_stiffening,
                                 rayleigh_alpha_1_s, rayleigh_beta_s)


def contracted_invariants(link: Link, link_number: int, mesh: fem.LinkMesh, sec, K, q: fem.Quadrature, modes,
                          geometric_stiffening: bool = False, rayleigh_alpha_1_s: float = 0.0,
                          rayleigh_beta_s: float = 0.0) -> LinkInvariants:
    """The invariants of one link from its section arrays ``sec``, free-DOF stiffness ``K``, quadrature ``q``
    and ``modes``: polynomials in them with no real-only operation, so that complex inputs (a complex step of
    the design, :mod:`om_flexarm.model.spatial.sensitivity`) carry exact derivatives in their imaginary parts."""
    tip = link.tip
    rho = link.density_kg_m3
    phi = modes.phi
    N = q.S @ phi                                                   # (n_p, 3, m)
    tw = q.T @ phi                                                  # (n_p, m)
    NN = np.einsum("p,pai,pbj->aibj", q.w, N, N)
    sel = fem.node_selector(mesh, -1)
    N_tip, C_tip = sel[:3] @ phi, sel[3:] @ phi
    MNN = np.einsum("aiaj->ij", NN)
    Kmod = phi.T @ K @ phi
    if geometric_stiffening:
        P = centrifugal_axial_force(mesh, rho * sec.A, tip.mass_kg, q.x, tip_x_m=link.length_m + tip.offset_m[0])
        KG = phi.T @ fem.geometric_stiffness(q, P) @ phi
    else:
        KG = np.zeros_like(Kmod)
    TT = np.einsum("p,pi,pj->ij", q.wp, tw, tw)
    # Rayleigh: alpha times the modal mass of the beam (translation and polar inertia, so that torsion modes
    # are damped too) and the tip mass point, as the planar model (which has no polar term), plus beta K
    D = rayleigh_alpha_1_s * (MNN + TT + tip.mass_kg * N_tip.T @ N_tip) + rayleigh_beta_s * Kmod
    sigma, tau, n_ring = stress_recovery(link, mesh, phi, sec)
    scalar = float if not np.iscomplexobj(q.w) else complex
    return LinkInvariants(
        length_m=float(link.length_m), modes=modes, m=scalar(q.w.sum()), sx=scalar(q.w @ q.x),
        I0=scalar(q.w @ q.x**2), SN=np.einsum("p,pam->am", q.w, N), XN=np.einsum("p,p,pam->am", q.w, q.x, N),
        NN=NN, MNN=MNN, Ipt=scalar(q.wp.sum()), tI=q.wp @ tw, TT=TT,
        N_tip=N_tip, C_tip=C_tip, tip_mass=float(tip.mass_kg), tip_offset=np.array(tip.offset_m),
        Mb=rigid_body_mass(tip.mass_kg, tip.inertia_kg_m2, tip.offset_m), K=Kmod, KG=KG, D=D,
        sigma=sigma, tau=tau, n_ring=n_ring, stress_points=stress_points_of(link_number, link))
