"""Waypoint trajectories for any serial arm: joint-space via points and straight Cartesian segments.

Both follow the trajectory protocol of :mod:`om_flexarm.trajectory`: ``duration_s`` and
``joint_motion(t) -> (theta, theta_dot, theta_ddot)``, vectorised over ``t`` (shape (n_joints,) for a
scalar, (len(t), n_joints) for an array); before 0 the arm holds the first waypoint, after
``duration_s`` the last.

Timing
------
A path through ``n`` waypoints (0 is the start) has ``n - 1`` segments; segment ``k`` runs from waypoint
``k`` to ``k + 1`` in ``segment_durations_s[k]`` on a point-to-point blend ``s(tau)``, ``tau`` in [0, 1]:

* ``"cycloidal"`` (default, the paper's profile): ``s = tau - sin(2 pi tau) / (2 pi)``;
* ``"quintic"`` (minimum jerk): ``s = 10 tau^3 - 15 tau^4 + 6 tau^5``.

Both have zero velocity and zero acceleration at both ends, so position, velocity and acceleration are
continuous across waypoints and vanish there (the jerk is continuous for neither at a waypoint).
``dwell_s`` is either one number, the rest at every interior waypoint, or one value per waypoint: the
rest at waypoint ``k`` after arriving (``dwell_s[0]`` before the first segment starts, ``dwell_s[-1]``
after the last one ends, both part of ``duration_s``).  Segments are located by ``searchsorted`` over
their start times; there is no loop over time points.

Cartesian waypoints
-------------------
The end effector moves on straight lines between positions in m, each segment on the blend above; the
joint motion is the rigid arm's inverse kinematics.  Any arm fits whose joint count equals the task
dimension (position only): it is described by a kinematics object with

* ``n_joints``, ``task_dim``;
* ``position(theta) -> (..., task_dim)``, ``jacobian(theta) -> (..., task_dim, n_joints)``;
* ``velocity_product(theta, theta_dot) -> (..., task_dim)``, the term ``Jdot theta_dot``;
* optionally ``in_reach(r) -> bool`` and ``reach_text`` (a workspace test, for better messages).

:class:`PlanarChain` is the planar serial chain of :func:`om_flexarm.trajectory.forward_kinematics`; a
spatial arm plugs in through :class:`KinematicsFunctions` (three callables).

The inverse kinematics is Newton's method on the position residual with the analytic Jacobian.  At
construction a continuation from the initial pose along the path (a predictor from the joint rate and
acceleration, step halving when Newton needs many iterations or the joints move more than
``max_joint_step_rad``) stores nodes of the branch; ``det J`` must keep its sign along the path and
``cond J`` stay below ``max_condition``, otherwise a singularity lies on the path.  Each call then
starts Newton, vectorised over all requested times, from the cubic Hermite interpolant of the nodes and
iterates to machine precision, so positions are exact at any ``t`` (not interpolated); joint rates are
``J^-1 v`` and accelerations ``J^-1 (a - Jdot theta_dot)``.  A waypoint out of reach, a path leaving the
workspace or a singularity on it raises :class:`WaypointPathError` (a subclass of
:class:`~om_flexarm.trajectory.UnreachablePathError`), one line naming the waypoint or segment and the
time.

In case files
-------------
The trajectory table (``[trajectory]`` or each ``[[tasks]]`` table) selects these with ``kind =
"joint_waypoints"`` or ``"cartesian_waypoints"``; its waypoints are the targets *after* the start pose
``initial_joint_angles_deg`` (so a case never repeats it), validated by the one case schema
(:mod:`om_flexarm.case.schema`) and built by :func:`om_flexarm.case.case.trajectory_of`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from .trajectory import TWO_PI, UnreachablePathError

BLENDS = ("cycloidal", "quintic")


class WaypointPathError(UnreachablePathError):
    """A Cartesian waypoint path leaves the workspace or meets a singularity (one-line message).

    ``reason`` is ``"out of reach"`` or ``"singular"``; ``waypoint`` (the index, 0 = start) and
    ``segment`` (1-based: segment k goes from waypoint k - 1 to k) say where, ``time_s`` when.
    """

    def __init__(self, message: str, reason: str, waypoint: int | None, segment: int | None,
                 time_s: float | None):
        super().__init__(message)
        self.reason, self.waypoint, self.segment, self.time_s = reason, waypoint, segment, time_s


# --------------------------------------------------------------------------------------------- blends
def blend_profile(tau, blend: str = "cycloidal"):
    """Point-to-point blend ``s(tau)`` on [0, 1] and its derivatives ``ds/dtau``, ``d2s/dtau2``.

    ``tau`` is clipped to [0, 1]; the derivatives are exactly zero outside the open interval.
    """
    tau = np.asarray(tau, dtype=float)
    inside = (tau > 0.0) & (tau < 1.0)
    u = np.clip(tau, 0.0, 1.0)
    if blend == "cycloidal":
        s = u - np.sin(TWO_PI * u) / TWO_PI
        ds = 1.0 - np.cos(TWO_PI * u)
        dds = TWO_PI * np.sin(TWO_PI * u)
    elif blend == "quintic":
        s = u**3 * (10.0 + u * (-15.0 + 6.0 * u))
        ds = 30.0 * u**2 * (1.0 - u) ** 2
        dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u)
    else:
        raise ValueError(f"waypoints: blend: expected one of {', '.join(map(repr, BLENDS))}, got {blend!r}")
    return s, np.where(inside, ds, 0.0), np.where(inside, dds, 0.0)


def _finite_array(value, field: str, where: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: {field}: expected numbers, got {value!r}") from None
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{where}: {field}: expected finite numbers, got {value!r}")
    return arr


@dataclass(frozen=True)
class WaypointTiming:
    """Segment start times and durations of a waypoint path (see the module docstring for dwells)."""

    segment_durations_s: tuple[float, ...]
    dwell_s: tuple[float, ...]          # one per waypoint
    blend: str = "cycloidal"

    @classmethod
    def build(cls, n_waypoints: int, segment_durations_s, dwell_s, blend: str, where: str) -> "WaypointTiming":
        n_seg = n_waypoints - 1
        durations = _finite_array(segment_durations_s, "segment_durations_s", where)
        if durations.ndim == 0:
            durations = np.full(n_seg, float(durations))
        if durations.shape != (n_seg,) or np.any(durations <= 0.0):
            raise ValueError(f"{where}: segment_durations_s: expected {n_seg} positive durations in s (one per "
                             f"segment) or one positive number, got {np.asarray(segment_durations_s).tolist()!r}")
        dwell = _finite_array(dwell_s, "dwell_s", where)
        if dwell.ndim == 0 and dwell >= 0.0:
            dwell = np.concatenate([[0.0], np.full(n_seg - 1, float(dwell)), [0.0]])
        if dwell.shape != (n_waypoints,) or np.any(dwell < 0.0):
            raise ValueError(f"{where}: dwell_s: expected one non-negative number (rest at every interior "
                             f"waypoint) or {n_waypoints} (one per waypoint), got {np.asarray(dwell_s).tolist()!r}")
        if blend not in BLENDS:
            raise ValueError(f"{where}: blend: expected one of {', '.join(map(repr, BLENDS))}, got {blend!r}")
        return cls(tuple(durations.tolist()), tuple(dwell.tolist()), blend)

    @property
    def starts_s(self) -> np.ndarray:
        """Start time of every segment."""
        d, w = np.asarray(self.segment_durations_s), np.asarray(self.dwell_s)
        return np.cumsum(w[:-1]) + np.concatenate([[0.0], np.cumsum(d[:-1])])

    @property
    def arrivals_s(self) -> np.ndarray:
        """Arrival time at every waypoint (waypoint 0: the start of the first segment)."""
        starts = self.starts_s
        return np.concatenate([starts[:1], starts + np.asarray(self.segment_durations_s)])

    @property
    def duration_s(self) -> float:
        return float(sum(self.segment_durations_s) + sum(self.dwell_s))

    def locate(self, t):
        """Segment index and blend ``(s, s_dot, s_ddot)`` (time derivatives) at times ``t`` (any shape)."""
        t = np.asarray(t, dtype=float)
        starts, durations = self.starts_s, np.asarray(self.segment_durations_s)
        k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(durations) - 1)
        T = durations[k]
        s, ds, dds = blend_profile((t - starts[k]) / T, self.blend)
        return k, s, ds / T, dds / T**2


# ------------------------------------------------------------------------------------ joint space
class JointWaypoints:
    """Joints move through via points ``waypoints_rad`` (shape (n_waypoints, n_joints), rad, the first
    the initial pose), every segment on the blend, all joints together."""

    def __init__(self, waypoints_rad, segment_durations_s, dwell_s=0.0, blend: str = "cycloidal"):
        where = "joint waypoints"
        w = _finite_array(waypoints_rad, "waypoints_rad", where)
        if w.ndim != 2 or w.shape[0] < 2 or w.shape[1] < 1:
            raise ValueError(f"{where}: waypoints_rad: expected at least 2 waypoints of n_joints angles each "
                             f"(shape (n_waypoints >= 2, n_joints)), got shape {w.shape}")
        w.flags.writeable = False
        self.waypoints_rad = w
        self.timing = WaypointTiming.build(w.shape[0], segment_durations_s, dwell_s, blend, where)
        self.duration_s = self.timing.duration_s

    @property
    def n_joints(self) -> int:
        return self.waypoints_rad.shape[1]

    @property
    def initial_rad(self) -> np.ndarray:
        return self.waypoints_rad[0]

    def joint_motion(self, t):
        k, s, sd, sdd = (np.asarray(a)[..., None] for a in self.timing.locate(t))
        k = k[..., 0]
        start, step = self.waypoints_rad[k], self.waypoints_rad[k + 1] - self.waypoints_rad[k]
        return start + s * step, sd * step, sdd * step


# ------------------------------------------------------------------------------------- kinematics
@dataclass(frozen=True)
class PlanarChain:
    """Rigid planar serial chain (relative joint angles, links ``lengths_m``), end-effector position."""

    lengths_m: tuple[float, ...]
    task_dim = 2

    @property
    def n_joints(self) -> int:
        return len(self.lengths_m)

    def _angles(self, theta):
        """Absolute link angles phi_i = theta_1 + ... + theta_i, as a list of arrays (one per link)."""
        theta = np.asarray(theta, dtype=float)
        phi = [theta[..., 0]]
        for j in range(1, theta.shape[-1]):
            phi.append(phi[-1] + theta[..., j])
        return phi

    def position(self, theta):
        """End-effector position (the last point of :func:`~om_flexarm.trajectory.forward_kinematics`)."""
        x = y = 0.0
        for length, phi in zip(self.lengths_m, self._angles(theta)):
            x, y = x + length * np.cos(phi), y + length * np.sin(phi)
        return np.stack([x, y], axis=-1)

    def jacobian(self, theta):
        """d position / d theta, (..., 2, n): column j sums the links from j outwards."""
        cols_x, cols_y, jx, jy = [], [], 0.0, 0.0
        for length, phi in reversed(list(zip(self.lengths_m, self._angles(theta)))):
            jx, jy = jx - length * np.sin(phi), jy + length * np.cos(phi)
            cols_x.append(jx), cols_y.append(jy)
        return np.stack([np.stack(cols_x[::-1], axis=-1), np.stack(cols_y[::-1], axis=-1)], axis=-2)

    def velocity_product(self, theta, theta_dot):
        """Jdot theta_dot = -sum_i l_i omega_i^2 (cos phi_i, sin phi_i), omega_i the absolute link rates."""
        x = y = 0.0
        for length, phi, omega in zip(self.lengths_m, self._angles(theta), self._angles(theta_dot)):
            x, y = x - length * omega**2 * np.cos(phi), y - length * omega**2 * np.sin(phi)
        return np.stack([x, y], axis=-1)

    @property
    def _reach(self):
        L = np.asarray(self.lengths_m, dtype=float)
        return max(0.0, 2.0 * L.max() - L.sum()), L.sum()

    def in_reach(self, r):
        lo, hi = self._reach
        rho = np.linalg.norm(np.asarray(r, dtype=float), axis=-1)
        return (rho <= hi * (1.0 + 1e-12)) & (rho >= lo * (1.0 - 1e-12))

    @property
    def reach_text(self) -> str:
        lo, hi = self._reach
        return f"{lo:.4g} m <= |r| <= {hi:.4g} m"


@dataclass(frozen=True)
class KinematicsFunctions:
    """Any arm's rigid kinematics from callables (e.g. a 3-joint spatial arm), shapes as in the module
    docstring; ``in_reach`` is optional."""

    n_joints: int
    task_dim: int
    position: Callable
    jacobian: Callable
    velocity_product: Callable
    in_reach: Callable | None = None
    reach_text: str = ""


def _solve(J, b):
    """Solve J x = b over leading axes (explicitly for 2 x 2, the planar arm: ~3 times faster)."""
    if J.shape[-2:] == (2, 2):
        a, c, d, e = J[..., 0, 0], J[..., 0, 1], J[..., 1, 0], J[..., 1, 1]
        det = a * e - c * d
        return np.stack([(e * b[..., 0] - c * b[..., 1]) / det, (a * b[..., 1] - d * b[..., 0]) / det], axis=-1)
    return np.linalg.solve(J, b[..., None])[..., 0]


# ---------------------------------------------------------------------------------- Cartesian space
class CartesianWaypoints:
    """End effector on straight lines through ``waypoints_m`` (shape (n_waypoints, task_dim), m), by rigid
    inverse kinematics from ``initial_rad`` (whose end effector must be waypoint 0, within
    ``start_tolerance_m``; the path starts exactly there).

    ``kinematics`` is a :class:`PlanarChain`, a :class:`KinematicsFunctions` or anything with that
    interface; a tuple of link lengths means a planar chain.
    """

    start_tolerance_m = 1e-6
    max_condition = 1e4            # cond(J) above this on the path is a singularity
    max_joint_step_rad = 0.05      # joint motion between continuation nodes
    min_nodes_per_segment = 64
    max_steps_per_segment = 20000  # continuation attempts (accepted or halved) before giving up

    def __init__(self, kinematics, initial_rad, waypoints_m, segment_durations_s, dwell_s=0.0,
                 blend: str = "cycloidal"):
        where = "cartesian waypoints"
        if isinstance(kinematics, (tuple, list, np.ndarray)):
            kinematics = PlanarChain(tuple(float(x) for x in kinematics))
        self.kinematics = kin = kinematics
        if kin.n_joints != kin.task_dim:
            raise ValueError(f"{where}: kinematics: expected as many joints as task coordinates (position-only "
                             f"inverse kinematics), got {kin.n_joints} joints for a {kin.task_dim}-dimensional task")
        th0 = _finite_array(initial_rad, "initial_rad", where)
        if th0.shape != (kin.n_joints,):
            raise ValueError(f"{where}: initial_rad: expected {kin.n_joints} joint angles in rad, "
                             f"got shape {th0.shape}")
        w = _finite_array(waypoints_m, "waypoints_m", where)
        if w.ndim != 2 or w.shape[0] < 2 or w.shape[1] != kin.task_dim:
            raise ValueError(f"{where}: waypoints_m: expected at least 2 waypoints of {kin.task_dim} coordinates "
                             f"each (shape (n_waypoints >= 2, {kin.task_dim})), got shape {w.shape}")
        self.timing = WaypointTiming.build(w.shape[0], segment_durations_s, dwell_s, blend, where)
        self.duration_s = self.timing.duration_s
        self.initial_rad = th0
        start = np.asarray(kin.position(th0), dtype=float)
        gap = float(np.linalg.norm(w[0] - start))
        if gap > self.start_tolerance_m:
            raise ValueError(f"{where}: waypoints_m: expected waypoint 0 at the end effector of the initial pose "
                             f"{_fmt(start)} m, got {_fmt(w[0])} m ({gap:.3g} m away)")
        w = w.copy()
        w[0] = start
        w.flags.writeable = th0.flags.writeable = False
        self.waypoints_m = w
        self._check_reach()
        self._continuation()

    @property
    def n_joints(self) -> int:
        return self.kinematics.n_joints

    # ---------------------------------------------------------------------------------------- path
    def end_effector(self, t):
        """Position, velocity and acceleration of the end effector on the path, each (..., task_dim)."""
        k, s, sd, sdd = (np.asarray(a)[..., None] for a in self.timing.locate(t))
        k = k[..., 0]
        start, step = self.waypoints_m[k], self.waypoints_m[k + 1] - self.waypoints_m[k]
        return start + s * step, sd * step, sdd * step

    def _error(self, reason, segment, t, r, detail):
        """One-line error for segment ``segment`` (1-based, waypoint segment - 1 -> segment) at time t."""
        what = {"out of reach": "leaves the workspace", "singular": "passes through a kinematic singularity"}[reason]
        w_to = segment
        msg = (f"cartesian waypoints: segment {segment} (waypoint {segment - 1} -> {w_to}) {what} at "
               f"t = {t:.6g} s at {_fmt(r)} m ({detail})")
        return WaypointPathError(msg, reason, w_to, segment, t)

    def _check_reach(self, samples_per_segment: int = 2001):
        kin = self.kinematics
        in_reach = getattr(kin, "in_reach", None)
        if in_reach is None:
            return
        arrivals = self.timing.arrivals_s
        text = getattr(kin, "reach_text", "")
        for i, p in enumerate(self.waypoints_m):
            if not bool(in_reach(p)):
                raise WaypointPathError(f"cartesian waypoints: waypoint {i} at {_fmt(p)} m is out of reach "
                                        f"({text}), due at t = {arrivals[i]:.6g} s", "out of reach", i,
                                        max(i, 1), float(arrivals[i]))
        for k, (t0, T) in enumerate(zip(self.timing.starts_s, self.timing.segment_durations_s)):
            t = t0 + T * np.linspace(0.0, 1.0, samples_per_segment)
            r = self.end_effector(t)[0]
            bad = np.flatnonzero(~np.asarray(in_reach(r)))
            if bad.size:
                j = bad[0]
                raise self._error("out of reach", k + 1, float(t[j]), r[j], text)

    # -------------------------------------------------------------------------------- continuation
    def _newton(self, theta, target, max_iter=12, tol=None):
        """Newton on position(theta) = target (batched over leading axes); returns theta, iterations,
        converged."""
        kin = self.kinematics
        tol = self._tol if tol is None else tol
        for it in range(max_iter + 1):
            res = target - kin.position(theta)
            if np.max(np.abs(res)) <= tol:
                return theta, it, True
            if it == max_iter:
                break
            with np.errstate(all="ignore"):
                theta = theta + _solve(kin.jacobian(theta), res)
            if not np.all(np.isfinite(theta)):
                break
        return theta, max_iter, False

    @property
    def _tol(self) -> float:
        scale = max(1.0, float(np.max(np.abs(self.waypoints_m))))
        return 4e-15 * scale

    def _rates(self, theta, v, a):
        kin = self.kinematics
        J = kin.jacobian(theta)
        theta_dot = _solve(J, v)
        return theta_dot, _solve(J, a - kin.velocity_product(theta, theta_dot))

    def _conditioning(self, theta):
        J = np.asarray(self.kinematics.jacobian(theta), dtype=float)
        return float(np.linalg.det(J)), float(np.linalg.cond(J))

    def _continuation(self):
        """Follow the branch of the initial pose along the path; store Hermite nodes (t, theta, theta_dot)."""
        timing = self.timing
        theta = self.initial_rad.copy()
        det0, cond0 = self._conditioning(theta)
        if not cond0 <= self.max_condition:
            raise WaypointPathError(f"cartesian waypoints: waypoint 0 (the initial pose) is singular (condition "
                                    f"number of J {cond0:.3g} > {self.max_condition:.3g}) at t = 0 s",
                                    "singular", 0, 1, 0.0)
        sign = math.copysign(1.0, det0)
        zero = np.zeros_like(theta)
        nodes_t, nodes_th, nodes_thd = [0.0], [theta], [zero]
        starts = timing.starts_s
        for k, (t0, T) in enumerate(zip(starts, timing.segment_durations_s)):
            if t0 > nodes_t[-1] + 1e-12 * T:             # the dwell before this segment
                nodes_t.append(t0), nodes_th.append(theta), nodes_thd.append(zero)
            h_max = T / self.min_nodes_per_segment
            h, tc, thd, thdd = h_max, t0, zero, zero
            t_end = t0 + T
            attempts = 0
            while tc < t_end:
                attempts += 1
                if attempts > self.max_steps_per_segment:
                    _, cond = self._conditioning(theta)
                    raise self._singular(k + 1, tc, self.end_effector(np.array(tc))[0], theta,
                                         f"the inverse kinematics needs more than {self.max_steps_per_segment} "
                                         f"steps, condition number of J {cond:.3g}")
                tn = min(tc + h, t_end)
                if t_end - tn < 1e-3 * h_max:
                    tn = t_end
                step = tn - tc
                r, v, a = (x for x in self.end_effector(np.array(tn)))
                guess = theta + thd * step + 0.5 * thdd * step**2
                th_new, iters, ok = self._newton(guess, r, max_iter=8)
                ok = ok and iters <= 5 and np.max(np.abs(th_new - theta)) <= self.max_joint_step_rad
                if ok:
                    det, cond = self._conditioning(th_new)
                    ok = math.copysign(1.0, det) == sign
                    if ok and not cond <= self.max_condition:
                        raise self._singular(k + 1, tn, r, th_new, f"condition number of J {cond:.3g} > "
                                             f"{self.max_condition:.3g}")
                if not ok:
                    h = 0.5 * step
                    if h < 1e-10 * T:
                        raise self._classify_failure(k + 1, tn, r, theta)
                    continue
                theta, tc = th_new, tn
                thd, thdd = self._rates(theta, v, a)
                nodes_t.append(tc), nodes_th.append(theta), nodes_thd.append(thd)
                h = min(2.0 * step, h_max)
        if timing.duration_s > nodes_t[-1] + 1e-12 * timing.duration_s:    # final dwell
            nodes_t.append(timing.duration_s), nodes_th.append(theta), nodes_thd.append(zero)
        self.nodes_t = np.array(nodes_t)
        self._guess = CubicHermiteSpline(self.nodes_t, np.array(nodes_th), np.array(nodes_thd), axis=0)

    def _gap(self, theta, r, iterations: int = 200):
        """Distance from r to the nearest reachable point near theta (Levenberg-Marquardt) and that pose."""
        kin = self.kinematics
        th, mu = np.array(theta, dtype=float), 1e-3
        cost = float(np.sum((r - kin.position(th)) ** 2))
        for _ in range(iterations):
            res = r - kin.position(th)
            J = kin.jacobian(th)
            step = np.linalg.solve(J.T @ J + mu * np.eye(len(th)), J.T @ res)
            trial = float(np.sum((r - kin.position(th + step)) ** 2))
            if trial < cost:
                th, cost, mu = th + step, trial, max(mu / 3.0, 1e-12)
                if np.max(np.abs(step)) < 1e-13:
                    break
            else:
                mu *= 4.0
                if mu > 1e12:
                    break
        return math.sqrt(cost), th

    def _first_unreachable(self, segment, t_from, theta):
        """For arms without a workspace test: the first time from t_from on segment ``segment`` (1-based)
        at which the path is out of reach (least squares, warm-started along the path), or None."""
        t0 = self.timing.starts_s[segment - 1]
        t_end = t0 + self.timing.segment_durations_s[segment - 1]
        th = theta
        for t in np.linspace(t_from, t_end, 101):
            r = self.end_effector(np.array(t))[0]
            gap, th = self._gap(th, r)
            if gap > 1e-8 * max(1.0, float(np.max(np.abs(r)))):
                return float(t), r, gap
        return None

    def _singular(self, segment, t, r, theta, detail):
        if getattr(self.kinematics, "in_reach", None) is None:
            out = self._first_unreachable(segment, t, theta)
            if out is not None:
                t_out, r_out, gap = out
                return self._error("out of reach", segment, t_out, r_out, f"nearest reachable point {gap:.3g} m away")
        return self._error("singular", segment, t, r, detail)

    def _classify_failure(self, segment, t, r, theta):
        """Continuation stalled: is the path out of reach there, or singular?"""
        gap, _ = self._gap(theta, r, iterations=500)
        if gap > 1e-8:
            return self._error("out of reach", segment, t, r, f"nearest reachable point {gap:.3g} m away")
        _, cond = self._conditioning(theta)
        return self._singular(segment, t, r, theta, f"the inverse kinematics branch ends, condition number "
                              f"of J {cond:.3g}")

    # ------------------------------------------------------------------------------- joint motion
    def joint_motion(self, t):
        t = np.asarray(t, dtype=float)
        shape = t.shape
        tf = t.reshape(-1)
        r, v, a = self.end_effector(tf)
        guess = self._guess(np.clip(tf, 0.0, self.duration_s))
        theta, _, ok = self._newton(guess, r)
        if not ok or np.max(np.abs(theta - guess)) > self.max_joint_step_rad:
            worst = int(np.argmax(np.max(np.abs(r - self.kinematics.position(theta)), axis=-1)))
            raise RuntimeError(f"cartesian waypoints: the inverse kinematics did not converge at t = {tf[worst]:.6g} s")
        theta_dot, theta_ddot = self._rates(theta, v, a)
        n = self.n_joints
        return theta.reshape(shape + (n,)), theta_dot.reshape(shape + (n,)), theta_ddot.reshape(shape + (n,))


def _fmt(p) -> str:
    return "(" + ", ".join(f"{x:.4g}" for x in np.atleast_1d(p)) + ")"


# ------------------------------------------------------------------------------------------- tasks
TASK_KINDS = ("joint_waypoints", "cartesian_waypoints", "cartesian_line")
_TASK_KEYS = {
    "joint_waypoints": ("waypoints_deg", "segment_durations_s"),
    "cartesian_waypoints": ("waypoints_m", "segment_durations_s"),
    "cartesian_line": ("displacement_m", "duration_s"),
}
_COMMON_KEYS = ("name", "kind", "dwell_s", "blend", "payload_kg", "initial_joint_angles_deg")
