"""ViolationIntegral: the time integral of the constraint violation (the paper's ref. [2], the historical baseline).

``psi[j] = (1/T) int max(0, -g_j)^2 dt`` by the trapezoidal rule (:func:`om_flexarm.constraints.violation_integral.violation_integral`),
constrained ``psi <= tol``.  Zero, with zero gradient, everywhere in the feasible domain: the optimiser
learns of a constraint only once it is violated.  Analytic partials, a dense row per history.
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..constraints.violation_integral import violation_integral, violation_integral_jacobian


class ViolationIntegral(om.ExplicitComponent):
    """Mean-square violation over time of each constraint history."""

    def initialize(self):
        self.options.declare("n_constraints", types=int, desc="number of constraint histories (rows of g)")
        self.options.declare("n_time_points", types=int, desc="number of time points N_t (columns of g)")

    def setup(self):
        n_c, n_t = self.options["n_constraints"], self.options["n_time_points"]
        self.add_input("g", shape=(n_c, n_t), units=None, desc="constraint histories, feasible when >= 0")
        self.add_output("psi", shape=n_c, units=None,
                        desc="mean-square violation (1/T) int max(0, -g)^2 dt of each history (feasible when <= tol)")
        self.declare_partials("psi", "g", rows=np.repeat(np.arange(n_c), n_t), cols=np.arange(n_c * n_t))

    def compute(self, inputs, outputs):
        outputs["psi"] = violation_integral(inputs["g"])

    def compute_partials(self, inputs, partials):
        partials["psi", "g"] = violation_integral_jacobian(inputs["g"]).ravel()
