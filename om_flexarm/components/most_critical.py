"""MostCritical: the most critical value of each constraint history over time (the paper's eq. 11).

``g_min[j] = min_n g[j, n]``; with ``refined=True`` the minimum of the parabola through the grid minimum
and its two neighbours (:func:`om_flexarm.constraints.mcc_refined`), so that the equivalent constraint
depends far less on the time grid.  The partials are those of the active grid point(s): exact away from the
instants where the critical time jumps from one grid point to another, one-sided there (the paper's
"piecewise-smooth" equivalent constraint).
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..constraints.most_critical import mcc, mcc_jacobian, mcc_refined, mcc_refined_index_jacobian, mcc_refined_jacobian


class MostCritical(om.ExplicitComponent):
    """Most critical constraint (MCC) over the time axis, optionally refined between grid points."""

    def initialize(self):
        self.options.declare("n_constraints", types=int, desc="number of constraint histories (rows of g)")
        self.options.declare("n_time_points", types=int, desc="number of time points N_t (columns of g)")
        self.options.declare("refined", types=bool, default=False,
                             desc="locate the minimum between grid points by a local parabola fit")

    def setup(self):
        n_c, n_t = self.options["n_constraints"], self.options["n_time_points"]
        self.add_input("g", shape=(n_c, n_t), units=None, desc="constraint histories, feasible when >= 0")
        self.add_output("g_min", shape=n_c, units=None,
                        desc="most critical value of each constraint over time (feasible when >= 0)")
        self.add_output("critical_index", shape=n_c, units=None,
                        desc="(fractional) time index where each constraint is most critical")
        rows = np.repeat(np.arange(n_c), n_t)
        cols = np.arange(n_c * n_t)
        self.declare_partials("g_min", "g", rows=rows, cols=cols)
        if self.options["refined"]:
            self.declare_partials("critical_index", "g", rows=rows, cols=cols)

    def compute(self, inputs, outputs):
        if self.options["refined"]:
            outputs["g_min"], outputs["critical_index"] = mcc_refined(inputs["g"])
        else:
            outputs["g_min"], outputs["critical_index"] = mcc(inputs["g"])

    def compute_partials(self, inputs, partials):
        g = inputs["g"]
        jac = mcc_refined_jacobian(g) if self.options["refined"] else mcc_jacobian(g)
        n_c = g.shape[0]
        diagonal = (np.arange(n_c), np.arange(n_c))
        partials["g_min", "g"] = jac[diagonal].ravel()
        if self.options["refined"]:
            partials["critical_index", "g"] = mcc_refined_index_jacobian(g)[diagonal].ravel()
