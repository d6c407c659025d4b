"""ConstraintHistories: stress and deviation histories -> normalised constraints, feasible when g >= 0.

Rows of ``g`` (shape ``(2 n_s + 1, N_t)``, time along the last axis as ``om.KSComp`` expects):
``1 - sigma/sigma_allow`` for every stress point, then ``1 + sigma/sigma_allow``, then
``1 - delta/delta_max`` (:func:`om_flexarm.constraints.constraint_histories`).  The map is linear; its
partials are constant and declared once.
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..constraints.histories import constraint_histories, constraint_labels


class ConstraintHistories(om.ExplicitComponent):
    """Normalised stress and deviation constraint histories."""

    def initialize(self):
        self.options.declare("n_time_points", types=int, desc="number of output time points N_t")
        self.options.declare("stress_labels", types=tuple, desc="labels of the stress points (n_s)")
        self.options.declare("allowable_stress_Pa", types=float, desc="allowable |stress| sigma_allow (Pa)")
        self.options.declare("max_deviation_m", types=float, desc="allowable end-effector deviation (m)")

    @property
    def labels(self) -> tuple[str, ...]:
        """Row labels of the output ``g``."""
        return constraint_labels(self.options["stress_labels"])

    def setup(self):
        n_t, n_s = self.options["n_time_points"], len(self.options["stress_labels"])
        sa, dm = self.options["allowable_stress_Pa"], self.options["max_deviation_m"]
        self.add_input("stress", shape=(n_t, n_s), units="Pa", desc="fibre stress history at every stress point")
        self.add_input("deviation", shape=n_t, units="m", desc="end-effector deviation history")
        self.add_output("g", shape=(2 * n_s + 1, n_t), units=None,
                        desc="normalised constraint histories (rows: upper stress, lower stress, deviation; "
                             "feasible when >= 0)")
        time, point = np.meshgrid(np.arange(n_t), np.arange(n_s), indexing="ij")
        stress_col = (time * n_s + point).ravel()
        upper_row = (point * n_t + time).ravel()
        rows = np.concatenate([upper_row, upper_row + n_s * n_t])
        cols = np.concatenate([stress_col, stress_col])
        vals = np.concatenate([np.full(n_t * n_s, -1.0 / sa), np.full(n_t * n_s, 1.0 / sa)])
        self.declare_partials("g", "stress", rows=rows, cols=cols, val=vals)
        self.declare_partials("g", "deviation", rows=2 * n_s * n_t + np.arange(n_t), cols=np.arange(n_t),
                              val=-1.0 / dm)

    def compute(self, inputs, outputs):
        outputs["g"] = constraint_histories(inputs["stress"], inputs["deviation"],
                                            self.options["allowable_stress_Pa"], self.options["max_deviation_m"])
