"""The time integral of the constraint violation (the paper's ref. [2], the historical baseline).

``psi_j = (1/T) int max(0, -g_j)^2 dt`` by the trapezoidal rule, the mean-square violation: zero in the
whole feasible domain (hence the paper's objection: no warning when a constraint is nearly critical), C1
in ``g`` thanks to the square.  Plain numpy; :class:`om_flexarm.components.ViolationIntegral` wraps it.
"""
from __future__ import annotations

import numpy as np


def trapezoid_weights(n_time_points: int) -> np.ndarray:
    """Trapezoidal weights for the time mean over a uniform grid: sum to 1."""
    w = np.full(n_time_points, 1.0 / (n_time_points - 1))
    w[[0, -1]] *= 0.5
    return w


def violation_integral(g):
    """Mean-square violation ``(1/T) int max(0, -g)^2 dt`` of each row (trapezoidal rule)."""
    g = np.atleast_2d(np.asarray(g, dtype=float))
    v = np.maximum(-g, 0.0)
    return (v * v) @ trapezoid_weights(g.shape[1])


def violation_integral_jacobian(g):
    """d violation_integral / d g per row, (n_c, N_t): ``-2 w_n max(0, -g_n)``."""
    g = np.atleast_2d(np.asarray(g, dtype=float))
    return -2.0 * np.maximum(-g, 0.0) * trapezoid_weights(g.shape[1])
