"""The Kreisselmeier-Steinhauser envelope (the paper's eq. 10) and its bias bound.

:func:`ks` is ``-(1/c) ln sum_n exp(-c g_jn)``, a reference for tests (in the OpenMDAO model KS is
``om.KSComp``).  It is always below the minimum over time, by at most :func:`ks_bias_bound` ``= ln(N_t)/c``.
"""
from __future__ import annotations

import numpy as np


def ks(g, rho: float):
    """The paper's KS equivalent constraint (eq. 10), ``-(1/rho) ln sum_n exp(-rho g_jn)``, per row."""
    g = np.atleast_2d(g)
    g_min = g.min(axis=-1)
    return g_min - np.log(np.exp(-rho * (g - g_min[:, np.newaxis])).sum(axis=-1)) / rho


def ks_bias_bound(n_time_points: int, rho: float) -> float:
    """Upper bound of ``min g - ks(g)``: ``ln(N_t) / rho`` (reached when all N_t values are equal)."""
    return float(np.log(n_time_points) / rho)
