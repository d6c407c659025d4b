"""Clamped-free modal reduction of one link (the paper's "modal variables", section 2), and its
static correction (issue 22).

The straight beam's axial and bending DOF are uncoupled, so the two eigenproblems are solved separately
with :func:`scipy.linalg.eigh` and the lowest ``n_bending`` bending and ``n_axial`` axial modes are kept.
Modes are normalised to unit generalised mass on the mass matrix used in the eigenproblem (the beam's
consistent mass matrix, plus the tip body when ``include_attached`` is set), and signed so that the tip
displacement (transverse for bending modes, axial for axial modes) is positive.

A link's ``basis`` is either ``"clamped-free"`` (those modes, the paper's basis) or ``"static-corrected"``:
the kept modes plus, per family, the static shapes of the family's unit tip loads, ``psi = K^-1 f``
(planar: tip force across the link and tip moment for bending, tip force along it for axial), by the
Rayleigh-Ritz method on span{kept modes, psi} (:func:`add_static_shapes`, shared by the planar and the spatial
model).  The span then contains the link's exact static response to any tip load, at any number of kept modes.
The result is mass-orthonormal and stiffness-diagonal: the kept modes come out unchanged (their Ritz values are
the exact eigenvalues) and the static shapes get Ritz frequencies above them, so everything downstream that
reads the modes (modal stiffness, Rayleigh damping, geometric stiffening, stress recovery) reads the static
shapes the same way.  Their kind is ``"static_" + family`` (:data:`STATIC_PREFIX`), after all normal modes.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigh, lu_factor, lu_solve

BASES = ("clamped-free", "static-corrected")
STATIC_PREFIX = "static_"        # the kind of a static correction shape: "static_bending", "static_axial", ...
RANK_TOLERANCE = 1e-10           # a static shape whose part outside the kept modes is below this (mass norm,
                                 # relative to its own) adds no direction and is left out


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
    return family_modes(K, M, _families(n_free, n_bending, n_axial))


def family_modes(K, M, families) -> Modes:
    """The lowest modes of a link's uncoupled eigenproblems (the planar and the spatial link's): for each
    ``(free DOF, count, kind, tip DOF)`` of ``families``, in that order, the ``count`` lowest eigenpairs of ``K``,
    ``M`` restricted to those DOF, of unit generalised mass, each signed so that its tip DOF is positive."""
    n_free = K.shape[0]
    shapes, omegas, kinds = [], [], []
    for dofs, count, kind, tip_dof in families:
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


def link_basis(K, M, n_bending, n_axial, tip_mass_kg=0.0, tip_rotary_inertia_kg_m2=0.0, include_attached=False,
               basis="clamped-free") -> Modes:
    """The reduced basis of a link: :func:`clamped_free_modes`, plus the static shapes of the tip loads if
    ``basis`` is ``"static-corrected"`` (:func:`add_static_shapes` with :func:`planar_families`)."""
    modes = clamped_free_modes(K, M, n_bending, n_axial, tip_mass_kg, tip_rotary_inertia_kg_m2, include_attached)
    if basis == "clamped-free":
        return modes
    check_basis(basis)
    return add_static_shapes(K, eigenproblem_mass(M, tip_mass_kg, tip_rotary_inertia_kg_m2, include_attached),
                             modes, planar_families(K.shape[0]))


def check_basis(basis) -> None:
    if basis not in BASES:
        raise ValueError(f"link basis: expected one of {', '.join(repr(b) for b in BASES)}, got {basis!r}")


@dataclass(frozen=True)
class Family:
    """One uncoupled eigenproblem of a link: its name (the kind of its modes), its free DOF and the unit tip
    loads of its static correction shapes (n_free, s)."""

    kind: str
    dofs: np.ndarray
    loads: np.ndarray


def unit_loads(n_free, load_dofs) -> np.ndarray:
    """Unit loads (n_free, len(load_dofs)) at the free DOF ``load_dofs``."""
    F = np.zeros((n_free, len(load_dofs)))
    F[list(load_dofs), np.arange(len(load_dofs))] = 1.0
    return F


def planar_families(n_free) -> tuple[Family, ...]:
    """The planar link's bending (tip force across and tip moment) and axial (tip force along) families."""
    (bending, _, _, _), (axial, _, _, _) = _families(n_free, 0, 0)
    return (Family("bending", bending, unit_loads(n_free, (n_free - 2, n_free - 1))),
            Family("axial", axial, unit_loads(n_free, (n_free - 3,))))


def static_shape_count(n_family_dofs, n_kept, n_loads) -> int:
    """The number of static shapes a family adds (at most: fewer only if a load's static shape happens to
    lie in the span of the kept modes): one per load, while the family has directions left."""
    return max(0, min(n_loads, n_family_dofs - n_kept))


def _family_complement(Kf, Mf, phi, loads):
    """The static shapes of one family's ``loads`` (nf, s), mass-orthogonalised against the kept modes ``phi``
    (nf, m) and reduced to independent directions: ``(chosen, psi, B, lam, Q)`` with ``chosen`` the indices
    of the loads kept, ``psi`` their static shapes (each scaled to unit mass norm), ``B = psi - phi phi^T M psi``
    and ``(lam, Q)`` the eigenpairs of ``B^T K B q = lam B^T M B q`` (``Q^T B^T M B Q = I``), each signed so
    that the largest entry of ``B q`` is positive; the new shapes are ``B Q``.

    Independent directions: a pivoted Gram-Schmidt in the mass norm takes, while the family has directions
    left (``nf - m``), the load whose remaining part is largest, if above :data:`RANK_TOLERANCE`."""
    nf, m = phi.shape
    lu = lu_factor(Kf)
    psi = lu_solve(lu, loads)
    psi = psi / np.sqrt(np.einsum("ij,ij->j", psi, Mf @ psi))
    resid = psi - phi @ (phi.T @ (Mf @ psi))
    resid = resid - phi @ (phi.T @ (Mf @ resid))       # twice is enough (exact arithmetic: no change)
    chosen, R = [], resid.copy()
    for _ in range(static_shape_count(nf, m, loads.shape[1])):
        norms = np.sqrt(np.maximum(np.einsum("ij,ij->j", R, Mf @ R), 0.0))
        norms[chosen] = 0.0
        j = int(np.argmax(norms))
        if norms[j] <= RANK_TOLERANCE:
            break
        chosen.append(j)
        r = R[:, j] / norms[j]
        R = R - np.outer(r, r @ (Mf @ R))
    B = resid[:, chosen]
    psi = psi[:, chosen]
    if not chosen:
        return chosen, psi, B, np.zeros(0), np.zeros((0, 0))
    Kb, Mb = B.T @ Kf @ B, B.T @ Mf @ B
    lam, Q = eigh(0.5 * (Kb + Kb.T), 0.5 * (Mb + Mb.T))
    shapes = B @ Q
    Q = Q * np.where(shapes[np.argmax(np.abs(shapes), axis=0), np.arange(len(chosen))] < 0, -1.0, 1.0)
    return chosen, psi, B, lam, Q


def _normal_part(modes: Modes) -> Modes:
    keep = [i for i, kind in enumerate(modes.kinds) if not kind.startswith(STATIC_PREFIX)]
    return Modes(modes.phi[:, keep], modes.omega_rad_s[keep], tuple(modes.kinds[i] for i in keep))


def add_static_shapes(K, M, modes: Modes, families) -> Modes:
    """``modes`` (normal modes of ``K``, ``M``, family by family in the order of ``families``) followed by each
    family's static correction shapes (kind ``"static_" + family``): the Rayleigh-Ritz basis of
    span{kept modes, K^-1 loads}, mass-orthonormal on ``M`` (the eigenproblem's mass), stiffness-diagonal.

    Within a family the kept modes are exact eigenvectors, so the span splits mass- and stiffness-orthogonally
    into them and the static shapes' part ``B`` outside them: the Ritz problem reduces to the small one on ``B``
    (:func:`_family_complement`), whose Ritz values lie above the kept modes' eigenvalues."""
    n_free = K.shape[0]
    shapes, omegas, kinds = [modes.phi], [modes.omega_rad_s], list(modes.kinds)
    col = 0
    for fam in families:
        count = modes.kinds.count(fam.kind)
        d = fam.dofs
        ix = np.ix_(d, d)
        chosen, _, B, lam, Q = _family_complement(K[ix], M[ix], modes.phi[d, col:col + count], fam.loads[d])
        col += count
        if not chosen:
            continue
        full = np.zeros((n_free, len(chosen)))
        full[d] = B @ Q
        shapes.append(full)
        omegas.append(np.sqrt(np.maximum(lam, 0.0)))
        kinds.extend([STATIC_PREFIX + fam.kind] * len(chosen))
    return Modes(np.hstack(shapes), np.concatenate(omegas), tuple(kinds))


def basis_derivatives(K, M, dK, dM, modes: Modes, families):
    """Exact derivatives ``(dphi, domega)`` of a basis from :func:`add_static_shapes` (or of bare normal modes)
    along P design directions ``dK``, ``dM`` (P, n, n) (or one, (n, n)), ``M`` the eigenproblem's mass.

    The kept modes by Nelson's method (:func:`mode_derivatives`); a family's static shapes by the chain of their
    construction: ``dpsi = -K^-1 dK psi``, ``dB = dpsi - dphi (phi^T M psi) - phi d(phi^T M psi)``, the small
    matrices' ``dKb = dB^T K B + B^T dK B + B^T K dB`` (``dMb`` alike), and the small eigenproblem's derivative
    for distinct eigenvalues, ``dQ = Q C``, ``C_ij = q_i^T (dKb - lam_j dMb) q_j / (lam_j - lam_i)``,
    ``C_jj = -q_j^T dMb q_j / 2``, ``dlam_j = q_j^T (dKb - lam_j dMb) q_j``.  The unit-norm scaling of ``psi``
    and the choice of independent loads do not enter: the shapes ``B Q`` do not depend on them."""
    single = np.ndim(dK) == 2
    dK = np.asarray(dK)[None] if single else np.asarray(dK)
    dM = np.asarray(dM)[None] if single else np.asarray(dM)
    normal = _normal_part(modes)
    n_normal = normal.phi.shape[1]
    dphi = np.zeros((dK.shape[0],) + modes.phi.shape)
    domega = np.zeros((dK.shape[0],) + modes.omega_rad_s.shape)
    dphi[:, :, :n_normal], domega[:, :n_normal] = mode_derivatives(
        K, M, dK, dM, normal, [(fam.dofs, normal.kinds.count(fam.kind)) for fam in families])
    col, out = 0, n_normal
    for fam in families:
        count = normal.kinds.count(fam.kind)
        n_static = modes.kinds.count(STATIC_PREFIX + fam.kind)
        d = fam.dofs
        ix = np.ix_(d, d)
        Kf, Mf = K[ix], M[ix]
        phi = normal.phi[d, col:col + count]
        if n_static:                                  # (a clamped-free basis has none)
            chosen, psi, B, lam, Q = _family_complement(Kf, Mf, phi, fam.loads[d])
            if len(chosen) != n_static:
                raise ValueError(f"basis_derivatives: {fam.kind}: {n_static} static shapes in the basis, "
                                 f"{len(chosen)} rebuilt (not this basis's K and M?)")
            dKf, dMf = dK[:, d[:, None], d[None, :]], dM[:, d[:, None], d[None, :]]
            dph = dphi[:, d, col:col + count]
            P, nf, r = dK.shape[0], len(d), n_static
            dpsi = -lu_solve(lu_factor(Kf), (dKf @ psi).transpose(1, 0, 2).reshape(nf, P * r))
            dpsi = dpsi.reshape(nf, P, r).transpose(1, 0, 2)
            proj = phi.T @ (Mf @ psi)
            dproj = dph.transpose(0, 2, 1) @ (Mf @ psi) + phi.T @ (dMf @ psi) + (phi.T @ Mf) @ dpsi
            dB = dpsi - dph @ proj - phi @ dproj
            half_k = dB.transpose(0, 2, 1) @ (Kf @ B)
            half_m = dB.transpose(0, 2, 1) @ (Mf @ B)
            dKb = half_k + half_k.transpose(0, 2, 1) + B.T @ dKf @ B
            dMb = half_m + half_m.transpose(0, 2, 1) + B.T @ dMf @ B
            G, H = Q.T @ dKb @ Q, Q.T @ dMb @ Q
            F = G - lam[None, None, :] * H                            # F_ij = q_i^T (dKb - lam_j dMb) q_j
            gap = lam[None, :] - lam[:, None]
            np.fill_diagonal(gap, 1.0)
            C = F / gap
            idx = np.arange(r)
            C[:, idx, idx] = -0.5 * H[:, idx, idx]
            dphi[:, d, out:out + r] = dB @ Q + (B @ Q) @ C
            domega[:, out:out + r] = F[:, idx, idx] / (2.0 * np.sqrt(lam))[None]
        col += count
        out += n_static
    return (dphi[0], domega[0]) if single else (dphi, domega)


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
        families = [(dofs, count) for dofs, count, _, _ in
                    _families(K.shape[0], modes.kinds.count("bending"), modes.kinds.count("axial"))]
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


# ---------------------------------------------------------------------------------------------------------------
# Study candidates (issue 22, studies/basis_convergence.py): two other constructions of a static-corrected basis,
# each with the signature of add_static_shapes and the same number of coordinates per family, so that the study
# can put either in its place and compare at equal coordinate counts.  Neither is a case option (no derivatives).

def _m_orthonormal_extend(V, X, Mf, limit, tolerance=1e-8):
    """``V`` (nf, k), mass-orthonormal, extended by the columns of ``X`` in order (classical Gram-Schmidt in the
    mass norm, twice), each kept if its part outside the span is above ``tolerance`` of its own mass norm, up to
    ``limit`` columns in all; returns (V, the new columns)."""
    new = []
    for x in X.T:
        if V.shape[1] >= limit:
            break
        norm0 = np.sqrt(max(float(x @ Mf @ x), 0.0))
        if norm0 == 0.0:
            continue
        for _ in range(2):
            x = x - V @ (V.T @ (Mf @ x))
        norm = np.sqrt(max(float(x @ Mf @ x), 0.0))
        if norm <= tolerance * norm0:
            continue
        x = x / norm
        V = np.column_stack([V, x])
        new.append(x)
    return V, (np.column_stack(new) if new else np.zeros((V.shape[0], 0)))


def _ritz_split(Kf, Mf, V, count, n_free, dofs, kind, tip_local):
    """Rayleigh-Ritz on span ``V`` (mass-orthonormal) of one family: the lowest ``count`` Ritz vectors of kind
    ``kind`` (signed: tip DOF ``tip_local`` positive), the rest ``"static_" + kind`` (largest entry positive)."""
    Kv, Mv = V.T @ Kf @ V, V.T @ Mf @ V
    lam, Q = eigh(0.5 * (Kv + Kv.T), 0.5 * (Mv + Mv.T))
    shapes = V @ Q
    ref = np.concatenate([shapes[tip_local, :count], shapes[np.argmax(np.abs(shapes[:, count:]), axis=0),
                                                              count + np.arange(shapes.shape[1] - count)]])
    shapes = shapes * np.where(ref < 0, -1.0, 1.0)
    full = np.zeros((n_free, shapes.shape[1]))
    full[dofs] = shapes
    return full, np.sqrt(np.maximum(lam, 0.0))


def _candidate_basis(K, M, modes: Modes, families, span) -> Modes:
    n_free = K.shape[0]
    normal, static = ([], [], []), ([], [], [])
    for fam in families:
        count = modes.kinds.count(fam.kind)
        d = fam.dofs
        ix = np.ix_(d, d)
        Kf, Mf, loads = K[ix], M[ix], fam.loads[d]
        target = count + static_shape_count(len(d), count, loads.shape[1])
        if target == 0:
            continue
        V = span(Kf, Mf, loads, count, target)
        tip_local = len(d) - loads.shape[1]           # the family's first DOF at the tip node (translation)
        full, om = _ritz_split(Kf, Mf, V, count, n_free, d, fam.kind, tip_local)
        k = min(count, full.shape[1])
        normal[0].append(full[:, :k]); normal[1].append(om[:k]); normal[2].extend([fam.kind] * k)
        static[0].append(full[:, k:]); static[1].append(om[k:])
        static[2].extend([STATIC_PREFIX + fam.kind] * (full.shape[1] - k))
    shapes = normal[0] + static[0]
    if not shapes:
        return Modes(np.zeros((n_free, 0)), np.zeros(0), ())
    return Modes(np.hstack(shapes), np.concatenate(normal[1] + static[1]), tuple(normal[2] + static[2]))


def _ritz_span(Kf, Mf, loads, count, target):
    nf, p = loads.shape
    lu = lu_factor(Kf)
    first = np.zeros((nf, p))
    first[np.arange(p), np.arange(p)] = 1.0           # unit loads at the first free node: their static shapes are
    R = lu_solve(lu, first)                           # the rigid fields of the family on the free DOF
    if p == 2:                                        # translation first (the weight), then the rotation
        R = np.column_stack([R @ np.array([R[1, 1], -R[1, 0]]), R])
    V = np.zeros((nf, 0))
    V, block = _m_orthonormal_extend(V, lu_solve(lu, loads), Mf, target)            # the tip loads' static shapes
    V, extra = _m_orthonormal_extend(V, lu_solve(lu, Mf @ R), Mf, target)          # the link's inertia loads'
    block = np.column_stack([block, extra])
    while V.shape[1] < target and block.shape[1]:     # Wilson's recurrence: x_{k+1} = K^-1 M x_k
        V, block = _m_orthonormal_extend(V, lu_solve(lu, Mf @ block), Mf, target)
    return V


def load_dependent_ritz(K, M, modes: Modes, families) -> Modes:
    """Study candidate: Wilson's load-dependent Ritz vectors (Wilson, Yuan & Dickens, Earthquake Eng. Struct.
    Dyn. 10, 1982) in place of ``modes`` plus static shapes, as many per family as :func:`add_static_shapes`
    gives.  Per family the sequence starts with the static shapes of the tip loads (so the tip statics stay
    exact), then the static shapes of the link's own inertia loads ``M r`` for its rigid fields ``r`` (the weight
    and the frame's angular acceleration; ``r`` from the static shapes of unit loads at the first free node, so
    no geometry enters), then Wilson's recurrence ``K^-1 M x``, each mass-orthonormalised against the previous;
    finally the Rayleigh-Ritz problem on the span.  The lowest ``count`` Ritz vectors are labelled as the
    family's normal modes (they approximate them; they are not the exact eigenvectors), the rest static shapes.
    ``modes`` gives only the counts."""
    return _candidate_basis(K, M, modes, families, _ritz_span)


def _craig_bampton_span(Kf, Mf, loads, count, target):
    nf, p = loads.shape
    interior = np.arange(nf - p)                      # the family's tip-node DOF are the last p (the interface)
    V = np.zeros((nf, 0))
    n_fixed = min(count, len(interior))
    if n_fixed:
        _, vec = eigh(Kf[np.ix_(interior, interior)], Mf[np.ix_(interior, interior)],
                      subset_by_index=[0, n_fixed - 1])
        fixed = np.zeros((nf, n_fixed))
        fixed[interior] = vec
        V, _ = _m_orthonormal_extend(V, fixed, Mf, target)
    V, _ = _m_orthonormal_extend(V, lu_solve(lu_factor(Kf), loads), Mf, target)     # constraint modes' span
    return V


def craig_bampton(K, M, modes: Modes, families) -> Modes:
    """Study candidate: Craig-Bampton (AIAA J. 6, 1968) at the tip interface, per family the lowest ``count``
    fixed-interface normal modes (root clamped, the family's tip DOF held) plus the constraint modes of the tip
    DOF (their span is that of the static shapes of the tip loads, ``K^-1 F``, used here), Rayleigh-Ritz
    orthonormalised: as many coordinates as :func:`add_static_shapes`; the lowest ``count`` Ritz vectors are
    labelled as the family's normal modes.  ``modes`` gives only the counts."""
    return _candidate_basis(K, M, modes, families, _craig_bampton_span)


STUDY_CONSTRUCTIONS = {"residual-flexibility": add_static_shapes, "load-dependent-ritz": load_dependent_ritz,
                       "craig-bampton": craig_bampton}
