"""Time-constraint mathematics (the paper's section 3), plain numpy: no OpenMDAO, no matplotlib.

* :mod:`histories`: stresses and deviation -> normalised constraint histories ``g >= 0`` (eq. 1);
* :mod:`most_critical`: the most critical constraint, on the grid and refined (eq. 11);
* :mod:`ks`: the Kreisselmeier-Steinhauser envelope and its bias bound (eq. 10);
* :mod:`critical_points`: every local minimum over time as its own constraint;
* :mod:`induced_exponential`, :mod:`violation_integral`: two more aggregates beyond the paper.

The OpenMDAO components of :mod:`om_flexarm.components` wrap these functions; their registry is
:mod:`om_flexarm.components.aggregations`.
"""
from .critical_points import critical_points
from .histories import all_points, constraint_histories, constraint_labels
from .induced_exponential import induced_exponential
from .ks import ks, ks_bias_bound
from .most_critical import mcc, mcc_jacobian, mcc_refined, mcc_refined_jacobian
from .violation_integral import trapezoid_weights, violation_integral

__all__ = ["all_points", "constraint_histories", "constraint_labels", "critical_points", "induced_exponential",
           "ks", "ks_bias_bound", "mcc", "mcc_jacobian", "mcc_refined", "mcc_refined_jacobian", "trapezoid_weights",
           "violation_integral"]
