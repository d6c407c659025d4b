"""ConstraintHistories: stress and deviation histories -> normalised constraints, feasible when g >= 0.

Rows of ``g`` (shape ``(2 n_s + 1, N_t)``, time along the last axis as ``om.KSComp`` expects):
``1 - sigma/sigma_allow`` for every stress point, then ``1 + sigma/sigma_allow``, then
``1 - delta/delta_max`` (:func:`om_flexarm.constraints.constraint_histories`), then, for the joints with a
peak-torque limit, ``1 - tau/tau_max`` and ``1 + tau/tau_max`` (actuator limits), then, with ``buckling``,
the local buckling rows ``1 + sigma_n/sigma_cr`` of every stress point (normal stress ``sigma_n``, tension
positive, against the buckling stress ``sigma_cr`` of :class:`~om_flexarm.components.BucklingStress`: equal to
``1 - compression/sigma_cr`` where the wall is compressed, and smooth), then, with a settling tolerance, the
settling row ``1 - delta/delta_settle`` on the samples from ``settle_start`` on, 1 before
(:func:`om_flexarm.constraints.histories.settle_row`; the deviation row keeps constraining the whole history).  The map is linear but for the
buckling rows; the other partials are constant and declared once.  Joints with an RMS-torque limit get ``g_rms = 1 -
rms(tau)/rms_max`` (one value per joint over the task, constrained as it is).
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..constraints.histories import (SETTLE_LABEL, buckling_rows, constraint_histories, constraint_labels, rms_torque,
                                    settle_row, torque_histories, torque_labels)
from ..constraints.violation_integral import trapezoid_weights


class ConstraintHistories(om.ExplicitComponent):
    """Normalised stress and deviation constraint histories."""

    def initialize(self):
        self.options.declare("n_time_points", types=int, desc="number of output time points N_t")
        self.options.declare("stress_labels", types=tuple, desc="labels of the stress points (n_s)")
        self.options.declare("allowable_stress_Pa", types=float, desc="allowable |stress| sigma_allow (Pa)")
        self.options.declare("max_deviation_m", types=float, desc="allowable end-effector deviation (m)")
        self.options.declare("peak_torque_Nm", types=tuple, default=(),
                             desc="peak |torque| limit of each joint (N m; 0: none; (): no limits)")
        self.options.declare("rms_torque_Nm", types=tuple, default=(),
                             desc="RMS torque limit of each joint over the task (N m; 0: none; (): no limits)")
        self.options.declare("buckling", types=bool, default=False,
                             desc="append the local buckling rows (inputs normal_stress, sigma_cr)")
        self.options.declare("settle_tolerance_m", types=float, default=0.0,
                             desc="settling tolerance of the end-effector deviation (m; 0: no settling row)")
        self.options.declare("settle_start", types=int, default=0,
                             desc="first sample of the settling window (t >= T + settle_time_s)")

    @property
    def peak_joints(self) -> tuple[int, ...]:
        return tuple(j for j, v in enumerate(self.options["peak_torque_Nm"]) if v > 0)

    @property
    def rms_joints(self) -> tuple[int, ...]:
        return tuple(j for j, v in enumerate(self.options["rms_torque_Nm"]) if v > 0)

    @property
    def labels(self) -> tuple[str, ...]:
        """Row labels of the output ``g``."""
        buckling = (tuple(f"{p} buckling" for p in self.options["stress_labels"]) if self.options["buckling"]
                    else ())
        settle = (SETTLE_LABEL,) if self.settling else ()
        return constraint_labels(self.options["stress_labels"]) + torque_labels(self.peak_joints) + buckling + settle

    @property
    def settling(self) -> bool:
        return self.options["settle_tolerance_m"] > 0.0

    def setup(self):
        n_t, n_s = self.options["n_time_points"], len(self.options["stress_labels"])
        sa, dm = self.options["allowable_stress_Pa"], self.options["max_deviation_m"]
        self.add_input("stress", shape=(n_t, n_s), units="Pa", desc="fibre stress history at every stress point")
        self.add_input("deviation", shape=n_t, units="m", desc="end-effector deviation history")
        peak, rms = self.peak_joints, self.rms_joints
        n_joints = max(len(self.options["peak_torque_Nm"]), len(self.options["rms_torque_Nm"]))
        n_b = n_s if self.options["buckling"] else 0
        if self.settling and not 0 <= self.options["settle_start"] < n_t:
            raise ValueError(f"ConstraintHistories: settle_start: expected a sample index from 0 to {n_t - 1}, got "
                             f"{self.options['settle_start']}")
        n_settle = 1 if self.settling else 0
        self.add_output("g", shape=(2 * n_s + 1 + 2 * len(peak) + n_b + n_settle, n_t), units=None,
                        desc="normalised constraint histories (rows: upper stress, lower stress, deviation, "
                             "peak torques; feasible when >= 0)")
        time, point = np.meshgrid(np.arange(n_t), np.arange(n_s), indexing="ij")
        stress_col = (time * n_s + point).ravel()
        upper_row = (point * n_t + time).ravel()
        rows = np.concatenate([upper_row, upper_row + n_s * n_t])
        cols = np.concatenate([stress_col, stress_col])
        vals = np.concatenate([np.full(n_t * n_s, -1.0 / sa), np.full(n_t * n_s, 1.0 / sa)])
        self.declare_partials("g", "stress", rows=rows, cols=cols, val=vals)
        dev_rows, dev_cols, dev_vals = 2 * n_s * n_t + np.arange(n_t), np.arange(n_t), np.full(n_t, -1.0 / dm)
        if n_settle:
            window = np.arange(self.options["settle_start"], n_t)
            dev_rows = np.concatenate([dev_rows, (2 * n_s + 1 + 2 * len(peak) + n_b) * n_t + window])
            dev_cols = np.concatenate([dev_cols, window])
            dev_vals = np.concatenate([dev_vals, np.full(window.size, -1.0 / self.options["settle_tolerance_m"])])
        self.declare_partials("g", "deviation", rows=dev_rows, cols=dev_cols, val=dev_vals)
        if peak or rms:
            self.add_input("torque", shape=(n_t, n_joints), units="N*m", desc="joint torque histories")
        if peak:
            limits = np.asarray([self.options["peak_torque_Nm"][j] for j in peak])
            time, k = np.meshgrid(np.arange(n_t), np.arange(len(peak)), indexing="ij")
            col = (time * n_joints + np.asarray(peak)[k]).ravel()
            row = ((2 * n_s + 1 + k) * n_t + time).ravel()
            val = (-1.0 / limits[k]).ravel()
            self.declare_partials("g", "torque", rows=np.concatenate([row, row + len(peak) * n_t]),
                                  cols=np.concatenate([col, col]), val=np.concatenate([val, -val]))
        if n_b:
            self.add_input("normal_stress", shape=(n_t, n_s), units="Pa",
                           desc="normal stress history at every stress point (tension positive)")
            self.add_input("sigma_cr", val=np.ones(n_s), units="Pa", desc="local buckling stress of every point")
            first = 2 * n_s + 1 + 2 * len(peak)
            time, point = np.meshgrid(np.arange(n_t), np.arange(n_s), indexing="ij")
            self._b_rows = ((first + point) * n_t + time).ravel()
            self.declare_partials("g", "normal_stress", rows=self._b_rows, cols=(time * n_s + point).ravel())
            self.declare_partials("g", "sigma_cr", rows=self._b_rows, cols=point.ravel())
        if rms:
            self.add_output("g_rms", shape=len(rms), units=None,
                            desc="1 - RMS torque / limit of each RMS-limited joint (feasible when >= 0)")
            self.declare_partials("g_rms", "torque", rows=np.repeat(np.arange(len(rms)), n_t),
                                  cols=(np.arange(n_t)[None, :] * n_joints + np.asarray(rms)[:, None]).ravel())

    def compute(self, inputs, outputs):
        g = constraint_histories(inputs["stress"], inputs["deviation"],
                                 self.options["allowable_stress_Pa"], self.options["max_deviation_m"])
        if self.peak_joints:
            g = np.vstack([g, torque_histories(inputs["torque"], self.peak_joints, self.options["peak_torque_Nm"])])
        if self.options["buckling"]:
            g = np.vstack([g, buckling_rows(inputs["normal_stress"], inputs["sigma_cr"])])
        if self.settling:
            g = np.vstack([g, settle_row(inputs["deviation"], self.options["settle_start"],
                                         self.options["settle_tolerance_m"])])
        outputs["g"] = g
        if self.rms_joints:
            rms = rms_torque(inputs["torque"][:, list(self.rms_joints)])
            outputs["g_rms"] = 1.0 - rms / np.asarray([self.options["rms_torque_Nm"][j] for j in self.rms_joints])

    def compute_partials(self, inputs, partials):
        if self.options["buckling"]:
            sigma, crit = inputs["normal_stress"], inputs["sigma_cr"]
            partials["g", "normal_stress"] = np.broadcast_to(1.0 / crit, sigma.shape).ravel()
            partials["g", "sigma_cr"] = (-sigma / crit**2).ravel()
        if self.rms_joints:
            tau = inputs["torque"][:, list(self.rms_joints)]
            w = trapezoid_weights(len(tau))
            rms = rms_torque(tau)
            limits = np.asarray([self.options["rms_torque_Nm"][j] for j in self.rms_joints])
            safe = np.where(rms > 0, rms, 1.0)
            partials["g_rms", "torque"] = (-(w[:, None] * tau) / (safe * limits)).T.ravel()
