"""Clamped-free modal reduction of one link (the paper's "modal variables", section 2).

The straight beam's axial and bending DOF are uncoupled, so the two eigenproblems are solved separately
with :func:`scipy.linalg.eigh` and the lowest ``n_bending`` bending and ``n_axial`` axial modes are kept.
Modes are normalised to unit generalised mass on the mass matrix used in the eigenproblem (the beam's
consistent mass matrix, plus the tip body when ``include_attached`` is set), and signed so that the tip
displacement (transverse for bending modes, axial for axial modes) is positive.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh


@dataclass(frozen=True)
class Modes:
    """Mode shapes ``phi`` (n_free, m) over the free DOF, circular frequencies (rad/s) and kinds."""

    phi: np.ndarray
    omega_rad_s: np.ndarray
    kinds: tuple[str, ...]

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega_rad_s / (2.0 * np.pi)


def clamped_free_modes(K, M, n_bending, n_axial, tip_mass_kg=0.0, tip_rotary_inertia_kg_m2=0.0,
                       include_attached=False) -> Modes:
    """Lowest bending and axial modes of a link's free-DOF matrices ``K``, ``M`` (DOF order u, v, psi)."""
    n_free = K.shape[0]
    n_el = n_free // 3
    M = eigenproblem_mass(M, tip_mass_kg, tip_rotary_inertia_kg_m2, include_attached)
    if n_bending > 2 * n_el or n_axial > n_el:
        raise ValueError(f"modes: {n_el} elements have {2 * n_el} bending and {n_el} axial modes, "
                         f"asked for {n_bending} and {n_axial}")
    shapes, omegas, kinds = [], [], []
    for dofs, count, kind, tip_dof in _families(n_free, n_bending, n_axial):
        if count == 0:
            continue
        lam, vec = eigh(K[np.ix_(dofs, dofs)], M[np.ix_(dofs, dofs)], subset_by_index=[0, count - 1])
        full = np.zeros((n_free, count))
        full[dofs] = vec
        sign = np.sign(full[tip_dof])
        sign[sign == 0] = 1.0
        shapes.append(full * sign)
        omegas.append(np.sqrt(np.maximum(lam, 0.0)))
        kinds.extend([kind] * count)
    if not shapes:
        return Modes(np.zeros((n_free, 0)), np.zeros(0), ())
    return Modes(np.hstack(shapes), np.concatenate(omegas), tuple(kinds))


def eigenproblem_mass(M, tip_mass_kg=0.0, tip_rotary_inertia_kg_m2=0.0, include_attached=False):
    """The mass matrix of the modal eigenproblem: the beam's, plus the tip body if ``include_attached``."""
    M = np.array(M, dtype=float)
    if include_attached:
        M[-3, -3] += tip_mass_kg
        M[-2, -2] += tip_mass_kg
        M[-1, -1] += tip_rotary_inertia_kg_m2
    return M


def _families(n_free, n_bending, n_axial):
    """(free DOF, count, kind, tip DOF) of the bending and the axial eigenproblem, in the order of the modes."""
    axial = np.arange(0, n_free, 3)
    bending = np.sort(np.concatenate([axial + 1, axial + 2]))
    return ((bending, n_bending, "bending", n_free - 2), (axial, n_axial, "axial", n_free - 3))


def mode_derivatives(K, M, dK, dM, modes: Modes, families=None):
    """Exact derivatives ``(dphi, domega)`` of ``modes`` (from :func:`clamped_free_modes` of ``K``, ``M``, with
    ``M`` the eigenproblem's mass, :func:`eigenproblem_mass`) along a design change ``dK``, ``dM``; with a leading
    axis of P directions on ``dK`` and ``dM`` (P, n, n), the results carry it too ((P, n, m) and (P, m)).

    Nelson's method (Nelson, AIAA J. 14, 1976), family by family, for the normalisation phi^T M phi = 1 and
    distinct eigenvalues (those of a clamped-free beam family are): with F = dK - lambda dM,
    dlambda = phi^T F phi, and dphi = v + c phi, where v solves (K - lambda M) v = (dlambda M - F) phi with its
    entry of the largest |phi| held at zero, and c = -phi^T M v - phi^T dM phi / 2.  The matrix of that solve
    does not depend on the direction: it is factorised once per mode, and all directions are its right-hand
    sides.  The sign convention (positive tip displacement) is locally constant, so it does not enter the
    derivative.  ``families``: the ``(free DOF, count)`` of each eigenproblem in the order of the modes (default:
    the planar bending and axial ones; the spatial model passes its four).
    """
    single = np.ndim(dK) == 2
    dK = np.asarray(dK)[None] if single else np.asarray(dK)
    dM = np.asarray(dM)[None] if single else np.asarray(dM)
    phi, omega = modes.phi, modes.omega_rad_s
    if families is None:
        n_bending = sum(kind == "bending" for kind in modes.kinds)
        families = [(dofs, count) for dofs, count, _, _ in
                    _families(K.shape[0], n_bending, len(modes.kinds) - n_bending)]
    P = dK.shape[0]
    dphi = np.zeros((P,) + phi.shape)
    domega = np.zeros((P,) + omega.shape)
    col = 0
    for dofs, count in families:
        if count == 0:
            continue
        ix = np.ix_(dofs, dofs)
        Kf, Mf = K[ix], M[ix]
        dKf, dMf = dK[:, dofs[:, None], dofs[None, :]], dM[:, dofs[:, None], dofs[None, :]]
        for i in range(col, col + count):
            p = phi[dofs, i]
            lam = omega[i] ** 2
            Fp = dKf @ p - lam * (dMf @ p)                  # (P, n): F phi per direction
            dMp = dMf @ p
            dlam = Fp @ p
            rhs = dlam[:, None] * (Mf @ p)[None] - Fp
            keep = np.arange(len(dofs)) != np.argmax(np.abs(p))
            v = np.zeros((P, len(dofs)))
            v[:, keep] = np.linalg.solve((Kf - lam * Mf)[np.ix_(keep, keep)], rhs[:, keep].T).T
            dphi[:, dofs, i] = v - ((v @ (Mf @ p)) + 0.5 * (dMp @ p))[:, None] * p[None]
            domega[:, i] = dlam / (2.0 * omega[i])
        col += count
    return (dphi[0], domega[0]) if single else (dphi, domega)
