"""The most critical constraint (the paper's eq. 11), on the grid and refined between grid points.

* :func:`mcc`: the most critical constraint, ``min_n g_jn`` (eq. 11);
* :func:`mcc_refined`: the same minimum located between grid points by the parabola through the grid
  minimum and its two neighbours, so that the value depends much less on the sampling grid.

Rows of ``g`` are constraint histories (:mod:`om_flexarm.constraints.histories`).  Plain numpy;
:class:`om_flexarm.components.MostCritical` wraps these functions.
"""
from __future__ import annotations

import numpy as np


def mcc(g):
    """Most critical constraint of each row, ``(min_n g_jn, argmin_n)``."""
    g = np.atleast_2d(g)
    index = np.argmin(g, axis=-1)
    return g[np.arange(g.shape[0]), index], index


def mcc_jacobian(g):
    """d mcc / d g, (n_c, n_c, N_t): one at each row's argmin (a one-sided derivative at ties)."""
    g = np.atleast_2d(g)
    _, index = mcc(g)
    jac = np.zeros((g.shape[0],) + g.shape)
    jac[np.arange(g.shape[0]), np.arange(g.shape[0]), index] = 1.0
    return jac


def _parabola(g):
    """Per row: grid argmin i, and (a, b) of the parabola g_i + b s + a s^2 through i-1, i, i+1."""
    g = np.atleast_2d(g)
    n_c, n_t = g.shape
    _, i = mcc(g)
    interior = (i > 0) & (i < n_t - 1)
    im = np.clip(i - 1, 0, n_t - 1)
    ip = np.clip(i + 1, 0, n_t - 1)
    rows = np.arange(n_c)
    gm, g0, gp = g[rows, im], g[rows, i], g[rows, ip]
    a = 0.5 * (gp - 2.0 * g0 + gm)
    b = 0.5 * (gp - gm)
    # at the ends of the window, or on a flat spot, the grid minimum is kept
    curved = interior & (a > 1e-300)
    a = np.where(curved, a, 1.0)
    b = np.where(curved, b, 0.0)
    return i, im, ip, a, b, curved


def mcc_refined(g):
    """Refined most critical constraint of each row: ``(value, fractional index of the minimum)``.

    The minimum of the parabola through the grid minimum ``g_i`` and its neighbours, ``g_i - b^2 / 4a`` at
    ``s = -b / 2a`` (|s| <= 1/2 since g_i is the grid minimum).  At the first and last time points the grid
    value is kept (the constraint is then critical at the end of the window).
    """
    i, _, _, a, b, _ = _parabola(g)
    g = np.atleast_2d(g)
    value = g[np.arange(g.shape[0]), i] - b**2 / (4.0 * a)
    return value, i + (-b / (2.0 * a))


def mcc_refined_jacobian(g):
    """d mcc_refined / d g, (n_c, n_c, N_t); three entries per row."""
    g = np.atleast_2d(g)
    i, im, ip, a, b, curved = _parabola(g)
    n_c = g.shape[0]
    rows = np.arange(n_c)
    r = b / a
    jac = np.zeros((n_c,) + g.shape)
    d0 = np.where(curved, 1.0 - 0.25 * r**2, 1.0)
    dm = np.where(curved, 0.25 * r + 0.125 * r**2, 0.0)
    dp = np.where(curved, -0.25 * r + 0.125 * r**2, 0.0)
    jac[rows, rows, im] += dm
    jac[rows, rows, ip] += dp
    jac[rows, rows, i] += d0
    return jac


def mcc_refined_index_jacobian(g):
    """d (fractional critical index of mcc_refined) / d g, (n_c, n_c, N_t)."""
    g = np.atleast_2d(g)
    i, im, ip, a, b, curved = _parabola(g)
    n_c = g.shape[0]
    rows = np.arange(n_c)
    # index = i - b / (2a), with db = (dg_p - dg_m) / 2 and da = (dg_p + dg_m) / 2 - dg_0
    c_b = np.where(curved, -1.0 / (2.0 * a), 0.0)
    c_a = np.where(curved, b / (2.0 * a**2), 0.0)
    jac = np.zeros((n_c,) + g.shape)
    jac[rows, rows, ip] += 0.5 * c_b + 0.5 * c_a
    jac[rows, rows, im] += -0.5 * c_b + 0.5 * c_a
    jac[rows, rows, i] += -c_a
    return jac
