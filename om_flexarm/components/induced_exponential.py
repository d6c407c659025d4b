"""InducedExponential: the induced-exponential aggregate of each constraint history (Kennedy and Hicken 2015).

``g_bar[j] = sum_n g_jn e^{-rho g_jn} / sum_n e^{-rho g_jn}`` (:func:`om_flexarm.aggregates.induced_exponential`):
an estimate of ``min_n g_jn`` from above (for the violation ``-g``, a lower bound of its maximum, where KS
is an upper bound).  The constraint is ``g_bar >= 0``; being optimistic, its optimum violates the true
minimum slightly.  Analytic partials, a dense row per history.
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..constraints.induced_exponential import induced_exponential, induced_exponential_jacobian


class InducedExponential(om.ExplicitComponent):
    """Induced-exponential estimate of the most critical value of each history over time."""

    def initialize(self):
        self.options.declare("n_constraints", types=int, desc="number of constraint histories (rows of g)")
        self.options.declare("n_time_points", types=int, desc="number of time points N_t (columns of g)")
        self.options.declare("rho", types=(int, float), default=50.0, desc="aggregation factor rho")

    def setup(self):
        n_c, n_t = self.options["n_constraints"], self.options["n_time_points"]
        self.add_input("g", shape=(n_c, n_t), units=None, desc="constraint histories, feasible when >= 0")
        self.add_output("g_bar", shape=n_c, units=None,
                        desc="induced-exponential estimate of min over time of each history (feasible when >= 0)")
        self.declare_partials("g_bar", "g", rows=np.repeat(np.arange(n_c), n_t), cols=np.arange(n_c * n_t))

    def compute(self, inputs, outputs):
        outputs["g_bar"] = induced_exponential(inputs["g"], float(self.options["rho"]))

    def compute_partials(self, inputs, partials):
        partials["g_bar", "g"] = induced_exponential_jacobian(inputs["g"], float(self.options["rho"])).ravel()
