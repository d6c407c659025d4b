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
    M = np.array(M, dtype=float)
    if include_attached:
        M[-3, -3] += tip_mass_kg
        M[-2, -2] += tip_mass_kg
        M[-1, -1] += tip_rotary_inertia_kg_m2
    axial = np.arange(0, n_free, 3)
    bending = np.sort(np.concatenate([axial + 1, axial + 2]))
    if n_bending > 2 * n_el or n_axial > n_el:
        raise ValueError(f"modes: {n_el} elements have {2 * n_el} bending and {n_el} axial modes, "
                         f"asked for {n_bending} and {n_axial}")
    shapes, omegas, kinds = [], [], []
    for dofs, count, kind, tip_dof in ((bending, n_bending, "bending", n_free - 2),
                                       (axial, n_axial, "axial", n_free - 3)):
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
