"""Clamped-free modal reduction of one spatial link (the paper's "modal variables", section 2).

A straight link's axial (u), torsion (rx), bending about local y (w, ry) and bending about local z (v, rz)
DOF are uncoupled in its stiffness and consistent mass matrices, so each family is its own generalised
eigenproblem, solved with :func:`scipy.linalg.eigh`; the lowest ``n`` modes of each family are kept, in the
order bending_z, bending_y, axial, torsion (the planar model's selection, two bending_z modes and one
axial mode, comes out in its order).  Modes are normalised to unit generalised mass on the matrix of the
eigenproblem and signed so that the tip's family DOF (v, w, u, rx) is positive.

With ``include_attached`` the tip body (mass m, inertia J_c about its centre of mass, offset c from the tip
node, all in link axes) enters the eigenproblem through its rigid-body mass matrix at the tip node,
``[[m I, -m c~], [m c~, J_c + m (|c|^2 I - c c^T)]]``, restricted to each family's DOF: the terms of an
offset body that couple two families are left out of the eigenproblems (the modes remain a Ritz basis; the
equations of motion keep the body's full inertia).

A ``"static-corrected"`` basis (:func:`link_basis`) adds, per family, the static shapes of the family's unit
tip loads: bending_z the force along y and the moment about z, bending_y the force along z and the moment
about y, axial the force along x, torsion the moment about x (all six tip loads), by the planar model's
construction (:func:`om_flexarm.model.modes.add_static_shapes`).
"""
from __future__ import annotations

import numpy as np

from .fem import RX, RY, RZ, U, V, W
from ..modes import Family, Modes, add_static_shapes, check_basis, family_modes, static_shape_count, unit_loads

FAMILIES = ("bending_z", "bending_y", "axial", "torsion")
FAMILY_DOFS = {"bending_z": (V, RZ), "bending_y": (W, RY), "axial": (U,), "torsion": (RX,)}
FAMILY_TIP_DOF = {"bending_z": V, "bending_y": W, "axial": U, "torsion": RX}


def skew(c) -> np.ndarray:
    """Cross-product matrix: skew(c) @ b = c x b."""
    c = np.asarray(c, dtype=float)
    return np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])


def rigid_body_mass(mass_kg, inertia_kg_m2, offset_m) -> np.ndarray:
    """6x6 mass matrix of a rigid body for the [translation, small rotation] of a point it is fixed to."""
    c = np.asarray(offset_m, dtype=float)
    C = skew(c)
    J = np.asarray(inertia_kg_m2, dtype=float) + mass_kg * (c @ c * np.eye(3) - np.outer(c, c))
    return np.block([[mass_kg * np.eye(3), -mass_kg * C], [mass_kg * C, J]])


def clamped_free_modes(K, M, counts: dict, tip_mass_kg=0.0, tip_inertia_kg_m2=np.zeros((3, 3)),
                       tip_offset_m=np.zeros(3), include_attached=False) -> Modes:
    """Lowest modes of each family for free-DOF matrices ``K``, ``M`` (node order u, v, w, rx, ry, rz).

    ``counts`` maps family names (:data:`FAMILIES`) to numbers of modes; missing families count zero.
    """
    unknown = set(counts) - set(FAMILIES)
    if unknown:
        raise ValueError(f"modes: unknown families {sorted(unknown)}, expected some of {FAMILIES}")
    n_free = K.shape[0]
    n_el = n_free // 6
    M = eigenproblem_mass(M, tip_mass_kg, tip_inertia_kg_m2, tip_offset_m, include_attached)
    families = []
    for fam in FAMILIES:
        count = int(counts.get(fam, 0))
        available = len(FAMILY_DOFS[fam]) * n_el
        if count < 0 or count > available:
            raise ValueError(f"modes: {n_el} elements have {available} {fam} modes, asked for {count}")
        families.append((family_dofs(fam, n_free), count, fam, n_free - 6 + FAMILY_TIP_DOF[fam]))
    return family_modes(K, M, families)


def link_basis(K, M, counts: dict, tip_mass_kg=0.0, tip_inertia_kg_m2=np.zeros((3, 3)), tip_offset_m=np.zeros(3),
               include_attached=False, basis="clamped-free") -> Modes:
    """The reduced basis of a link: :func:`clamped_free_modes`, plus the static shapes of the six tip loads if
    ``basis`` is ``"static-corrected"``."""
    modes = clamped_free_modes(K, M, counts, tip_mass_kg, tip_inertia_kg_m2, tip_offset_m, include_attached)
    if basis == "clamped-free":
        return modes
    check_basis(basis)
    return add_static_shapes(K, eigenproblem_mass(M, tip_mass_kg, tip_inertia_kg_m2, tip_offset_m, include_attached),
                             modes, spatial_families(K.shape[0]))


def spatial_families(n_free: int) -> tuple:
    """The four families with the unit tip loads of their static shapes (:class:`~om_flexarm.model.modes.Family`)."""
    return tuple(Family(fam, family_dofs(fam, n_free), unit_loads(n_free, [n_free - 6 + d for d in FAMILY_DOFS[fam]]))
                 for fam in FAMILIES)


def n_coordinates(counts: dict, n_elements: int, basis: str) -> int:
    """The modal coordinates of a link: its normal modes and (static-corrected) its static shapes."""
    n = sum(counts.values())
    if basis == "clamped-free":
        return n
    return n + sum(static_shape_count(len(FAMILY_DOFS[fam]) * n_elements, counts.get(fam, 0), len(FAMILY_DOFS[fam]))
                   for fam in FAMILIES)


def family_dofs(family: str, n_free: int) -> np.ndarray:
    """The free DOF of one family's eigenproblem."""
    return np.sort(np.concatenate([np.arange(d, n_free, 6) for d in FAMILY_DOFS[family]]))


def eigenproblem_mass(M, tip_mass_kg=0.0, tip_inertia_kg_m2=np.zeros((3, 3)), tip_offset_m=np.zeros(3),
                      include_attached=False):
    """The mass matrix of the modal eigenproblem: the beam's, plus the tip body if ``include_attached``."""
    M = np.array(M, dtype=float)
    if include_attached:
        M[-6:, -6:] += rigid_body_mass(tip_mass_kg, tip_inertia_kg_m2, tip_offset_m)
    return M


def families_of(modes: Modes, n_free: int) -> list:
    """``(free DOF, count)`` of each family present in ``modes``, in their order (for
    :func:`om_flexarm.model.modes.mode_derivatives`)."""
    return [(family_dofs(fam, n_free), modes.kinds.count(fam)) for fam in FAMILIES if fam in modes.kinds]
