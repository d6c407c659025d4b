"""DriveLimits: joint torque histories and the drives' ratings -> normalised drive-limit constraints (>= 0).

With the joint motion prescribed, each drive delivers ``tau_drive = tau + J theta_ddot`` (``J`` its rotor
inertia at the output, :mod:`om_flexarm.case.drives`).  Outputs, feasible when >= 0:

* ``g`` (2 n, N_t): ``1 - |theta_dot| / max_speed - tau_drive / peak`` for every joint, then
  ``1 - |theta_dot| / max_speed + tau_drive / peak``: the torque-speed histories, aggregated over time by the
  case's aggregation as the other histories are.  ``|tau_drive| <= peak (1 - |theta_dot| / max_speed)`` is the
  straight line from the peak torque at standstill to no torque at the no-load speed (``max_speed``): a drive
  has no torque left at its no-load speed, so the speed at which it must deliver a torque counts, not only the
  largest speed (:func:`om_flexarm.case.drives.torque_speed_demand`);
* ``g_rms`` (n): ``1 - rms(tau_drive) / rated`` over the task (trapezoidal mean, as ``[actuators]``);
* ``g_speed`` (n): ``1 - max |theta_dot| / max_speed`` (the prescribed speed: a constraint on the drive alone).

Partials are analytic: sparse in the torque histories, dense in the n ratings.
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..case.drives import drive_torque
from ..constraints.histories import rms_torque
from ..constraints.violation_integral import trapezoid_weights


def drive_limit_labels(n_joints: int) -> tuple[str, ...]:
    """Row labels of ``g`` then of ``g_rms`` and ``g_speed``."""
    j = range(1, n_joints + 1)
    return (tuple(f"joint {k} drive tau<=+peak(1-|w|/w0)" for k in j)
            + tuple(f"joint {k} drive tau>=-peak(1-|w|/w0)" for k in j)
            + tuple(f"joint {k} drive rms(tau)<=rated" for k in j) + tuple(f"joint {k} drive speed<=max" for k in j))


def drive_limit_values(torque_Nm, theta_dot, theta_ddot, peak, rated, inertia, speed):
    """``(g, g_rms, g_speed)`` of :class:`DriveLimits` in plain numpy (also the fine-grid check's)."""
    tau = drive_torque(torque_Nm, theta_ddot, inertia)
    s = np.abs(theta_dot) / np.asarray(speed)          # the fraction of the no-load speed
    g = np.vstack([1.0 - s.T - (tau / peak).T, 1.0 - s.T + (tau / peak).T])
    g_rms = 1.0 - rms_torque(tau) / np.asarray(rated)
    g_speed = 1.0 - np.max(np.abs(theta_dot), axis=0) / np.asarray(speed)
    return g, g_rms, g_speed


class DriveLimits(om.ExplicitComponent):
    """Peak-torque, RMS-torque and speed limits of every joint's drive over one task."""

    def initialize(self):
        self.options.declare("theta_dot", types=np.ndarray, desc="prescribed joint speeds (N_t, n), rad/s")
        self.options.declare("theta_ddot", types=np.ndarray, desc="prescribed joint accelerations (N_t, n), rad/s^2")

    def setup(self):
        qd = self.options["theta_dot"]
        n_t, n = qd.shape
        self.add_input("torque", shape=(n_t, n), units="N*m", desc="joint torque histories (the simulation's)")
        self.add_input("peak_torque", shape=n, units="N*m", desc="peak torque of each drive")
        self.add_input("rated_torque_limit", shape=n, units="N*m", desc="rated torque of each drive")
        self.add_input("rotor_inertia", shape=n, units="kg*m**2", desc="rotor inertia of each drive at the output")
        self.add_input("max_speed", shape=n, units="rad/s", desc="largest output speed of each drive")
        self.add_output("g", shape=(2 * n, n_t), desc="1 - |theta_dot| / max_speed -/+ tau_drive / peak (rows: "
                                                       "joints upper, joints lower)")
        self.add_output("g_rms", shape=n, desc="1 - rms(tau_drive) / rated of each joint")
        self.add_output("g_speed", shape=n, desc="1 - max |theta_dot| / max_speed of each joint")
        time, j = np.meshgrid(np.arange(n_t), np.arange(n), indexing="ij")
        col = (time * n + j).ravel()
        row = (j * n_t + time).ravel()
        self._torque_rows = np.concatenate([row, row + n * n_t])
        self.declare_partials("g", "torque", rows=self._torque_rows, cols=np.concatenate([col, col]))
        for wrt in ("peak_torque", "rotor_inertia", "max_speed"):
            self.declare_partials("g", wrt, rows=np.concatenate([row, row + n * n_t]),
                                  cols=np.concatenate([j.ravel(), j.ravel()]))
        self.declare_partials("g_rms", "torque", rows=np.repeat(np.arange(n), n_t),
                              cols=(np.arange(n_t)[None, :] * n + np.arange(n)[:, None]).ravel())
        for wrt in ("rated_torque_limit", "rotor_inertia"):
            self.declare_partials("g_rms", wrt, rows=np.arange(n), cols=np.arange(n))
        self.declare_partials("g_speed", "max_speed", rows=np.arange(n), cols=np.arange(n))

    def compute(self, inputs, outputs):
        outputs["g"], outputs["g_rms"], outputs["g_speed"] = drive_limit_values(
            inputs["torque"], self.options["theta_dot"], self.options["theta_ddot"], inputs["peak_torque"],
            inputs["rated_torque_limit"], inputs["rotor_inertia"], inputs["max_speed"])

    def compute_partials(self, inputs, partials):
        qd, qdd = self.options["theta_dot"], self.options["theta_ddot"]
        peak, J = inputs["peak_torque"], inputs["rotor_inertia"]
        tau = drive_torque(inputs["torque"], qdd, J)                   # (N_t, n)
        # the entries of the upper block in (time, joint) order, as declared; the lower block is its negative
        d_tau = ((-1.0 / peak)[None, :] * np.ones_like(tau)).ravel()
        partials["g", "torque"] = np.concatenate([d_tau, -d_tau])
        d_peak = (tau / peak**2).ravel()
        partials["g", "peak_torque"] = np.concatenate([d_peak, -d_peak])
        d_J = (-qdd / peak).ravel()
        partials["g", "rotor_inertia"] = np.concatenate([d_J, -d_J])
        d_speed = (np.abs(qd) / inputs["max_speed"] ** 2).ravel()          # the same in both blocks
        partials["g", "max_speed"] = np.concatenate([d_speed, d_speed])
        w = trapezoid_weights(len(tau))
        rms = rms_torque(tau)
        rated = inputs["rated_torque_limit"]
        safe = np.where(rms > 0, rms, 1.0)
        partials["g_rms", "torque"] = (-(w[:, None] * tau) / (safe * rated)).T.ravel()
        partials["g_rms", "rated_torque_limit"] = rms / rated**2
        partials["g_rms", "rotor_inertia"] = -(w @ (tau * qdd)) / (safe * rated)
        partials["g_speed", "max_speed"] = np.max(np.abs(qd), axis=0) / inputs["max_speed"] ** 2
