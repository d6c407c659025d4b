"""Critical-point constraints: every local minimum of a constraint history becomes its own constraint.

Plain numpy, no OpenMDAO; :class:`om_flexarm.components.CriticalPoints` wraps :func:`critical_points`.

In the spirit of Haug and Arora's critical-point method, but with the critical points re-identified at
every design (the paper's objection to the classical method, section 1, is that it keeps them fixed):

1. each history ``g_j`` (uniform grid, time in units of the grid step) is interpolated by the
   Catmull-Rom cubic Hermite spline: slopes by central differences (one-sided, second order, at the two
   ends), so the interpolant is C1 in time and each piece depends only on four neighbouring samples;
2. its local minima are found exactly, piece by piece, from the roots of the quadratic ``p'(s)``; the end
   points count as minima when the interpolant rises away from them; a history without any (flat, as
   the penalty values of a failed simulation are) gets its grid minimum;
3. the ``max_points`` smallest local minima fill the slots of a constant-size vector, most critical
   first (slot 0 is the most critical constraint located between grid points); a slot holds its
   minimum's value if it is below ``threshold`` (a constraint) and ``threshold`` otherwise (inactive, zero
   gradient), and unused slots hold ``threshold`` too, so a minimum crossing the threshold enters or
   leaves continuously.  The default ``threshold = 1`` makes every local peak of the response towards its
   limit a candidate.

Why slots by rank and not by time: the number of minima far from the critical ones changes often along
an optimisation path (small wiggles merge); with slots in time order that relabels the critical peak's
slot, SLSQP's multiplier and BFGS update are then applied to the wrong constraint and it jumps away (we
saw it leave for D = 5 mm within four iterations on the paper's case).  Ranked slots keep "the most
critical peak" in slot 0 and relabel only where two peaks exchange rank.

Smoothness: the value of a non-degenerate local minimum ``v = p(s*; g)`` is a C1 function of the samples
(``p`` is C1 in time and linear in ``g``; by the envelope theorem ``dv/dg = dp/dg`` at ``s*``), also when
``s*`` crosses a grid point, and it does not jump when the grid argmin jumps (refined MCC's parabola
does, by O(h^2 g'')).  Two peaks of nearly equal height are two constraints, each smooth, and SLSQP's
linearisation sees both: the tie that makes MCC's ``min`` non-differentiable (and SLSQP zig-zag between
the two one-sided gradients) is described by two smooth constraints; only their slot labels swap where
they exchange rank.  What remains non-smooth: a minimum below the threshold created or annihilated with
a neighbouring maximum (at an inflection), which changes the ranked list.
"""
from __future__ import annotations

import numpy as np


def _slope_stencil(i, n):
    """Indices (…, 3) and weights (…, 3) of the slope m_i = sum w g[idx] at grid points ``i``."""
    i = np.asarray(i)
    idx = np.stack([i - 1, i, i + 1], axis=-1)
    w = np.broadcast_to(np.array([-0.5, 0.0, 0.5]), idx.shape).copy()
    first, last = i == 0, i == n - 1
    idx[first] = [0, 1, 2]
    w[first] = [-1.5, 2.0, -0.5]
    idx[last] = [n - 3, n - 2, n - 1]
    w[last] = [0.5, -2.0, 1.5]
    return idx, w


def slopes(g):
    """Catmull-Rom slopes dg/dn (per grid step) of each row: central inside, one-sided at the ends."""
    g = np.atleast_2d(np.asarray(g, dtype=float))
    m = np.empty_like(g)
    m[:, 1:-1] = 0.5 * (g[:, 2:] - g[:, :-2])
    m[:, 0] = -1.5 * g[:, 0] + 2.0 * g[:, 1] - 0.5 * g[:, 2]
    m[:, -1] = 0.5 * g[:, -3] - 2.0 * g[:, -2] + 1.5 * g[:, -1]
    return m


def _hermite(s):
    """Cubic Hermite basis (h00, h01, h10, h11) at s in [0, 1]."""
    s2, s3 = s * s, s * s * s
    return 2 * s3 - 3 * s2 + 1, -2 * s3 + 3 * s2, s3 - 2 * s2 + s, s3 - s2


def interpolate(g, tau):
    """The interpolant of each row at fractional grid indices ``tau`` (same for every row)."""
    g = np.atleast_2d(np.asarray(g, dtype=float))
    n = g.shape[1]
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, n - 1)
    i = np.minimum(np.floor(tau).astype(int), n - 2)
    s = tau - i
    m = slopes(g)
    h00, h01, h10, h11 = _hermite(s)
    return h00 * g[:, i] + h01 * g[:, i + 1] + h10 * m[:, i] + h11 * m[:, i + 1]


def local_minima(g_row):
    """All local minima of the interpolant of one history: (fractional indices, values), in time order."""
    y = np.asarray(g_row, dtype=float)
    n = y.size
    if n < 3:
        raise ValueError(f"critical points need at least 3 time points, got {n}")
    m = slopes(y)[0]
    y0, y1, m0, m1 = y[:-1], y[1:], m[:-1], m[1:]
    a = 2 * y0 - 2 * y1 + m0 + m1          # p(s) = a s^3 + b s^2 + c s + y0 on [i, i + 1]
    b = -3 * y0 + 3 * y1 - 2 * m0 - m1
    c = m0
    disc = b * b - 3 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    den = b + root                         # the root with p'' = 2 sqrt(disc) > 0 is s = -c / (b + sqrt(disc))
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > 0.0, -c / den, np.nan)
    ok = (disc > 0.0) & (s >= 0.0) & (s < 1.0)
    # an interior knot with s = 0 would be counted twice otherwise; the first point is handled below
    ok[0] &= s[0] > 0.0
    tau = np.flatnonzero(ok) + s[ok]
    if m[0] > 0.0:                          # rising away from the start: the start is a minimum
        tau = np.concatenate([[0.0], tau])
    if m[-1] < 0.0:                         # falling into the end: the end is a minimum
        tau = np.concatenate([tau, [n - 1.0]])
    if tau.size == 0:                       # a flat history (e.g. a failed simulation's penalty values)
        tau = np.array([float(np.argmin(y))])
    return tau, interpolate(y, tau)[0]


def _value_gradient(tau, n):
    """d p(tau) / d g (n,) of the interpolant at fractional index ``tau``."""
    i = min(int(np.floor(tau)), n - 2)
    s = tau - i
    h00, h01, h10, h11 = _hermite(s)
    grad = np.zeros(n)
    grad[i] += h00
    grad[i + 1] += h01
    idx, w = _slope_stencil(np.array([i, i + 1]), n)
    np.add.at(grad, idx[0], h10 * w[0])
    np.add.at(grad, idx[1], h11 * w[1])
    return grad


def critical_points(g, max_points: int = 6, threshold: float = 1.0, jacobian: bool = False):
    """Critical-point constraints of each row of ``g`` (n_c, N_t).

    Returns ``values`` (n_c, max_points) and ``tau`` (n_c, max_points, fractional grid indices, -1 in
    unused slots), and with ``jacobian=True`` also ``d values / d g`` as (n_c, max_points, N_t) (row j's
    slots depend on row j only).
    """
    g = np.atleast_2d(np.asarray(g, dtype=float))
    n_c, n_t = g.shape
    values = np.full((n_c, max_points), float(threshold))
    taus = np.full((n_c, max_points), -1.0)
    jac = np.zeros((n_c, max_points, n_t)) if jacobian else None
    for j in range(n_c):
        tau, v = local_minima(g[j])
        order = np.argsort(v, kind="stable")[:max_points]      # the most critical first
        tau, v = tau[order], v[order]
        k = tau.size
        active = v < threshold
        values[j, :k] = np.where(active, v, threshold)
        taus[j, :k] = tau
        if jacobian:
            for slot in np.flatnonzero(active):
                jac[j, slot] = _value_gradient(tau[slot], n_t)
    if jacobian:
        return values, taus, jac
    return values, taus
