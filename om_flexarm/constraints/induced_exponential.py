"""The induced-exponential aggregate (Kennedy and Hicken 2015), beyond the paper's KS (eq. 10) and MCC (eq. 11).

Plain numpy, no OpenMDAO; :class:`om_flexarm.components.InducedExponential` wraps these functions.  Rows of ``g`` (n_c, N_t) are
constraint histories, feasible when ``g >= 0`` (:func:`om_flexarm.constraints.histories.constraint_histories`);
every aggregate here is written for the *minimum* over time of ``g``, which is minus the maximum over time
of the violation ``f = -g``:

* :func:`induced_exponential` (Kennedy and Hicken 2015): ``sum g e^{-rho g} / sum e^{-rho g}``, the
  exponentially weighted mean of ``g``; it is >= min g (for ``f``: a lower bound of the max, where KS is an
  upper bound), and its error for the same ``rho`` is typically far smaller than KS's ``ln(N_t)/rho``;
* the lower-bound KS, ``KS + ln(N_t)/rho`` in ``g`` terms, needs no function here: it is ``om.KSComp`` with
  the constraint ``KS <= ln(N_t)/rho`` (:func:`om_flexarm.constraints.ks.ks_bias_bound`);
"""
from __future__ import annotations

import numpy as np


def induced_exponential(g, rho: float):
    """Induced-exponential estimate of ``min_n g_jn`` per row (>= the minimum)."""
    g = np.atleast_2d(np.asarray(g, dtype=float))
    w = np.exp(-rho * (g - g.min(axis=-1, keepdims=True)))
    return (g * w).sum(axis=-1) / w.sum(axis=-1)


def induced_exponential_jacobian(g, rho: float):
    """d induced_exponential / d g per row, (n_c, N_t): ``w_k (1 - rho (g_k - IE))``, ``w`` the weights."""
    g = np.atleast_2d(np.asarray(g, dtype=float))
    e = np.exp(-rho * (g - g.min(axis=-1, keepdims=True)))
    w = e / e.sum(axis=-1, keepdims=True)
    ie = (g * w).sum(axis=-1, keepdims=True)
    return w * (1.0 - rho * (g - ie))
