"""Time-dependent constraints as normalised histories (the paper's eq. 1, ``g_j(x, t) >= 0``).

Constraint histories are arrays ``g`` of shape ``(n_constraints, n_time_points)``, normalised so that a
design is feasible where ``g >= 0``:

* ``g = 1 - sigma / sigma_allow`` and ``g = 1 + sigma / sigma_allow`` at every stress point (the paper's
  ``-75 MPa <= sigma <= 75 MPa``), and ``g = 1 - delta / delta_max`` for the end-effector deviation.
* settling (``[constraints] settle_time_s``, ``settle_tolerance_m``): ``g = 1 - delta / delta_settle`` on the
  samples from ``T + settle_time_s`` on (T the end of the motion; the joints then hold the final pose, so that
  the deviation is the end effector's distance from its target), 1 before them (no constraint there):
  :func:`settle_row`; the settling time and residual amplitude it implies, :func:`settling`.

Plain numpy; :class:`om_flexarm.components.ConstraintHistories` wraps :func:`constraint_histories`.
"""
from __future__ import annotations

import numpy as np

from .violation_integral import trapezoid_weights


def constraint_labels(stress_labels) -> tuple[str, ...]:
    """Row labels of :func:`constraint_histories`: upper stress limits, lower stress limits, deviation."""
    return (tuple(f"{s} sigma<=+allow" for s in stress_labels)
            + tuple(f"{s} sigma>=-allow" for s in stress_labels) + ("deviation",))


def constraint_histories(stress_Pa, deviation_m, allowable_stress_Pa: float, max_deviation_m: float):
    """Normalised constraint histories ``g`` (2 n_s + 1, N_t) from stresses (N_t, n_s) and deviation (N_t,)."""
    s = np.asarray(stress_Pa, dtype=float) / allowable_stress_Pa
    d = np.asarray(deviation_m, dtype=float) / max_deviation_m
    return np.vstack([1.0 - s.T, 1.0 + s.T, (1.0 - d)[np.newaxis, :]])


def all_points(g):
    """Every time point of every constraint, flattened row by row."""
    return np.atleast_2d(g).ravel()


def torque_labels(joints) -> tuple[str, ...]:
    """Row labels of :func:`torque_histories` for the limited ``joints`` (0-based)."""
    return (tuple(f"joint {j + 1} tau<=+peak" for j in joints) + tuple(f"joint {j + 1} tau>=-peak" for j in joints))


def torque_histories(torque_Nm, joints, peak_torque_Nm):
    """Normalised peak-torque histories ``1 -/+ tau_j / tau_max_j`` (2 n_j, N_t) of the limited ``joints``."""
    tau = np.asarray(torque_Nm)[:, list(joints)] / np.asarray([peak_torque_Nm[j] for j in joints])
    return np.vstack([1.0 - tau.T, 1.0 + tau.T])


def rms_torque(torque_Nm):
    """RMS over the task of each joint's torque (trapezoidal mean on the uniform grid), (n_joints,)."""
    tau = np.asarray(torque_Nm)
    return np.sqrt(trapezoid_weights(len(tau)) @ tau**2)


def buckling_rows(normal_stress_Pa, sigma_cr_Pa):
    """Local buckling constraint histories ``1 + sigma / sigma_cr`` (rows: points, columns: time), feasible when
    >= 0: ``1 - compression / sigma_cr`` where the wall is compressed (sigma < 0), above 1 in tension; linear in
    the stress, so smooth (:mod:`om_flexarm.model.buckling`)."""
    return (1.0 + np.asarray(normal_stress_Pa) / np.asarray(sigma_cr_Pa)[None, :]).T


SETTLE_LABEL = "settle deviation<=tolerance"


def settle_start(t_s, end_of_motion_s: float, settle_time_s: float) -> int:
    """Index of the first sample of ``t_s`` at or after ``T + settle_time_s`` (to 1e-9 of a sample spacing)."""
    t = np.asarray(t_s, dtype=float)
    h = (t[-1] - t[0]) / max(len(t) - 1, 1)
    return int(np.searchsorted(t, end_of_motion_s + settle_time_s - 1e-9 * h, side="left"))


def settle_row(deviation_m, start: int, tolerance_m: float):
    """The settling constraint history (1, N_t): ``1 - delta / delta_settle`` from sample ``start`` on, 1 before
    (as a zero deviation would give: no constraint).  Linear in the deviation; zero exactly where the deviation
    is the tolerance."""
    d = np.asarray(deviation_m, dtype=float)
    g = np.ones_like(d)
    g[start:] = 1.0 - d[start:] / tolerance_m
    return g[np.newaxis, :]


def settling(t_s, deviation_m, end_of_motion_s: float, settle_time_s: float = 0.0, tolerance_m: float = 0.0) -> dict:
    """What the post-motion window says of a response (SI units): ``max_deviation_in_motion_m`` (the peak on
    [0, T], which a window never hides), ``residual_amplitude_m`` (the largest deviation from ``T +
    settle_time_s`` to the end: the residual vibration with any static offset), and with a tolerance
    ``settling_time_s``, the time after T from which the deviation stays within ``tolerance_m`` (the last
    crossing, linearly interpolated between the samples; 0 if it never leaves it after T; None if it is still
    outside at the last sample: not settled within the simulated window).  {} without samples after T."""
    t, d = np.asarray(t_s, dtype=float), np.asarray(deviation_m, dtype=float)
    h = (t[-1] - t[0]) / max(len(t) - 1, 1)
    after = t >= end_of_motion_s - 1e-9 * h
    if not np.any(t > end_of_motion_s + 1e-9 * h):
        return {}
    start = settle_start(t, end_of_motion_s, settle_time_s)
    motion = t <= end_of_motion_s + 1e-9 * h
    out = {"max_deviation_in_motion_m": float(np.max(d[motion])),
           "residual_amplitude_m": float(np.max(d[start:])) if start < len(t) else None,
           "post_motion_window_s": float(t[-1] - end_of_motion_s)}
    if tolerance_m > 0:
        first = int(np.argmax(after))
        outside = np.nonzero(d[first:] > tolerance_m)[0]
        if outside.size == 0:
            settled = 0.0
        elif first + outside[-1] == len(t) - 1:
            settled = None
        else:
            i = first + int(outside[-1])
            settled = float(t[i] + (d[i] - tolerance_m) / (d[i] - d[i + 1]) * (t[i + 1] - t[i]) - end_of_motion_s)
        out.update({"settle_tolerance_m": float(tolerance_m), "settling_time_s": settled})
    return out
