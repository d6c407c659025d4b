"""CriticalPoints: every local minimum of each constraint history as its own constraint.

``g_cp[j, k]`` is the k-th smallest local minimum of the C1 cubic interpolant of
``g[j, :]``, located between grid points; unused slots hold ``threshold``
(:func:`om_flexarm.constraints.critical_points.critical_points`).  Analytic partials: by the envelope theorem the
derivative of a local minimum's value is the interpolant's derivative with respect to the samples at the
minimum, eight non-zeros at most per slot; declared as a dense block per row.

In a design group the histories ``g`` are those of the dense grid (``dense_spacing_s``, 1 ms by default:
:meth:`om_flexarm.components.Aggregation.chain_case`), so that the peaks are located on the response between the
case's N_t samples; ``critical_index`` counts samples of that grid (``simulation.t``).
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..constraints.critical_points import critical_points


class CriticalPoints(om.ExplicitComponent):
    """Critical-point constraints: the local minima of each history, re-identified at every design."""

    def initialize(self):
        self.options.declare("n_constraints", types=int, desc="number of constraint histories (rows of g)")
        self.options.declare("n_time_points", types=int, desc="number of time points N_t (columns of g)")
        self.options.declare("max_points", types=int, default=6,
                             desc="constraint slots per history (the smallest local minima are kept)")
        self.options.declare("threshold", types=float, default=1.0,
                             desc="local minima at or above this value are not constraints; the value of unused slots")

    def setup(self):
        n_c, n_t, k = self.options["n_constraints"], self.options["n_time_points"], self.options["max_points"]
        self.add_input("g", shape=(n_c, n_t), units=None, desc="constraint histories, feasible when >= 0")
        self.add_output("g_cp", shape=(n_c, k), units=None,
                        desc="critical-point constraints per history, most critical first (feasible when >= 0)")
        self.add_output("critical_index", shape=(n_c, k), units=None,
                        desc="fractional index of each critical point on the grid of g, simulation.t (-1 in unused slots)")
        # slot (j, s) depends on row j of g: a dense (k, n_t) block per row
        rows = np.repeat(np.arange(n_c * k), n_t)
        cols = (np.repeat(np.arange(n_c), k * n_t) * n_t + np.tile(np.arange(n_t), n_c * k))
        self.declare_partials("g_cp", "g", rows=rows, cols=cols)

    def compute(self, inputs, outputs):
        outputs["g_cp"], outputs["critical_index"] = critical_points(
            inputs["g"], self.options["max_points"], self.options["threshold"])

    def compute_partials(self, inputs, partials):
        _, _, jac = critical_points(inputs["g"], self.options["max_points"], self.options["threshold"],
                                    jacobian=True)
        partials["g_cp", "g"] = jac.ravel()
