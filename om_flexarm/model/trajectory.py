"""Prescribed tasks: joint-space motions, the paper's cycloidal straight-line deployment, kinematics.

A trajectory is anything with ``duration_s`` and ``joint_motion(t) -> (theta, theta_dot, theta_ddot)``
(arrays of shape (n_joints,) for scalar ``t``, (len(t), n_joints) for an array).  After ``duration_s``
the joints hold their final pose.

The paper's task (section 4): the end effector moves on a straight line with the cycloidal profile
``Delta(t) = Delta_total (t/T - sin(2 pi t / T) / (2 pi))``; the joint angles follow from the rigid
inverse kinematics on the elbow branch of the initial pose.

Input shaping (:func:`shaper`, :class:`ShapedTrajectory`): the joint reference convolved with a sequence of
impulses that cancels the residual vibration of one mode (N. C. Singer and W. P. Seering, "Preshaping command
inputs to reduce system vibration", J. Dyn. Sys. Meas. Control 112, 1990): the zero-vibration (ZV) and the
zero-vibration-and-derivative (ZVD) shapers.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

TWO_PI = 2.0 * np.pi


class UnreachablePathError(ValueError):
    """The end-effector path leaves the workspace or passes through a kinematic singularity."""


def cycloid(t, duration_s):
    """Normalised cycloidal profile s(t) in [0, 1] and its first two time derivatives (held after T)."""
    if not duration_s > 0.0:
        raise ValueError(f"duration_s: expected a positive duration, got {duration_s!r}")
    t = np.asarray(t, dtype=float)
    tau = np.clip(t / duration_s, 0.0, 1.0)
    moving = (t >= 0.0) & (t <= duration_s)
    s = tau - np.sin(TWO_PI * tau) / TWO_PI
    sd = np.where(moving, (1.0 - np.cos(TWO_PI * tau)) / duration_s, 0.0)
    sdd = np.where(moving, TWO_PI * np.sin(TWO_PI * tau) / duration_s**2, 0.0)
    return s, sd, sdd


def forward_kinematics(lengths, theta):
    """Rigid joint positions of a planar chain; theta (..., n) relative angles -> (..., n + 1, 2)."""
    theta = np.asarray(theta, dtype=float)
    phi = np.cumsum(theta, axis=-1)
    steps = np.asarray(lengths, dtype=float)[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=-1)
    zero = np.zeros(theta.shape[:-1] + (1, 2))
    return np.concatenate([zero, np.cumsum(steps, axis=-2)], axis=-2)


@dataclass(frozen=True)
class JointCycloidal:
    """Every joint moves from its initial to its final angle (rad) on the cycloidal profile."""

    initial_rad: tuple[float, ...]
    final_rad: tuple[float, ...]
    duration_s: float

    def joint_motion(self, t):
        s, sd, sdd = cycloid(t, self.duration_s)
        th0, dth = np.asarray(self.initial_rad), np.asarray(self.final_rad) - np.asarray(self.initial_rad)
        s, sd, sdd = (np.asarray(a)[..., None] for a in (s, sd, sdd))
        return th0 + s * dth, sd * dth, sdd * dth


@dataclass(frozen=True)
class JointFunctions:
    """Joint motion given by three callables of time (for verification tasks such as a spin-up)."""

    theta: Callable
    theta_dot: Callable
    theta_ddot: Callable
    duration_s: float

    def joint_motion(self, t):
        return (np.asarray(self.theta(t), dtype=float), np.asarray(self.theta_dot(t), dtype=float),
                np.asarray(self.theta_ddot(t), dtype=float))


class TwoLinkCartesianPath:
    """Two-link arm following an end-effector path by rigid inverse kinematics (the general interface).

    Subclasses (or :class:`CartesianPath`) provide ``end_effector(t) -> (r, v, a)``, position, velocity
    and acceleration (m, m/s, m/s^2; arrays (..., 2)), and ``lengths_m``, ``initial_rad`` (the pose at
    t = 0, whose elbow branch, the sign of theta_2, is kept all along) and ``duration_s``.
    """

    singularity_margin = 1e-3   # minimum |sin theta_2| along the path

    @property
    def elbow_sign(self) -> float:
        return 1.0 if np.sin(self.initial_rad[1]) >= 0.0 else -1.0

    @property
    def start_m(self) -> np.ndarray:
        return forward_kinematics(self.lengths_m, np.asarray(self.initial_rad))[-1]

    def check_path(self, n_samples: int = 401):
        l1, l2 = self.lengths_m
        r, _, _ = self.end_effector(np.linspace(0.0, self.duration_s, n_samples))
        c2 = (np.sum(r**2, axis=-1) - l1**2 - l2**2) / (2 * l1 * l2)
        worst = int(np.argmax(np.abs(c2)))
        if np.abs(c2[worst]) > 1.0:
            raise UnreachablePathError(
                f"trajectory: the end-effector path leaves the workspace (reach {l1 + l2:.4g} m) at "
                f"({r[worst, 0]:.4g}, {r[worst, 1]:.4g}) m")
        if np.sqrt(1.0 - np.max(c2**2)) < self.singularity_margin:
            raise UnreachablePathError(
                f"trajectory: the end-effector path passes through a kinematic singularity "
                f"(elbow straight or folded) at ({r[worst, 0]:.4g}, {r[worst, 1]:.4g}) m")

    def joint_motion(self, t):
        l1, l2 = self.lengths_m
        r, v, a = self.end_effector(t)
        x, y = r[..., 0], r[..., 1]
        c2 = np.clip((x**2 + y**2 - l1**2 - l2**2) / (2 * l1 * l2), -1.0, 1.0)
        s2 = self.elbow_sign * np.sqrt(1.0 - c2**2)
        th2 = np.arctan2(s2, c2)
        th1 = np.arctan2(y, x) - np.arctan2(l2 * s2, l1 + l2 * c2)
        # keep theta_1 continuous with the initial pose
        th1 = th1 + TWO_PI * np.round((self.initial_rad[0] - th1) / TWO_PI)
        theta = np.stack([th1, th2], axis=-1)
        # J = [[a, b], [c, d]] of the rigid forward kinematics; det = l1 l2 sin(theta_2)
        s1, c1, s12, c12 = np.sin(th1), np.cos(th1), np.sin(th1 + th2), np.cos(th1 + th2)
        a_, b_ = -l1 * s1 - l2 * s12, -l2 * s12
        c_, d_ = l1 * c1 + l2 * c12, l2 * c12
        det = a_ * d_ - b_ * c_

        def solve(r):
            return np.stack([(d_ * r[..., 0] - b_ * r[..., 1]) / det, (a_ * r[..., 1] - c_ * r[..., 0]) / det], axis=-1)

        theta_dot = solve(v)
        w1, w12 = theta_dot[..., 0], theta_dot[..., 0] + theta_dot[..., 1]
        jdot_thdot = np.stack([-l1 * c1 * w1**2 - l2 * c12 * w12**2, -l1 * s1 * w1**2 - l2 * s12 * w12**2], axis=-1)
        theta_ddot = solve(a - jdot_thdot)
        return theta, theta_dot, theta_ddot


@dataclass(frozen=True)
class CartesianLineCycloidal(TwoLinkCartesianPath):
    """The paper's task: the end effector moves by ``displacement_m`` on a straight line, cycloidal in time,
    from the rigid end-effector position of ``initial_rad``."""

    lengths_m: tuple[float, float]
    initial_rad: tuple[float, float]
    displacement_m: tuple[float, float]
    duration_s: float

    def __post_init__(self):
        if len(self.lengths_m) != 2 or len(self.initial_rad) != 2:
            raise ValueError("trajectory: the cartesian line needs a two-link arm and two initial angles")
        self.check_path()

    def end_effector(self, t):
        """Position, velocity and acceleration of the end effector on the path, each (..., 2)."""
        s, sd, sdd = (np.asarray(a)[..., None] for a in cycloid(t, self.duration_s))
        d = np.asarray(self.displacement_m, dtype=float)
        return self.start_m + s * d, sd * d, sdd * d


@dataclass(frozen=True)
class CartesianPath(TwoLinkCartesianPath):
    """Any end-effector path given as a callable ``path(t) -> (r, v, a)`` (each (..., 2), SI units).

    ``path(0)`` must be the rigid end-effector position of ``initial_rad``.
    """

    lengths_m: tuple[float, float]
    initial_rad: tuple[float, float]
    path: Callable
    duration_s: float

    def __post_init__(self):
        r0 = np.asarray(self.path(np.array([0.0]))[0])[0]
        if not np.allclose(r0, self.start_m, atol=1e-9):
            raise UnreachablePathError(f"trajectory: the path starts at {r0} m, not at the end effector of "
                                       f"the initial pose {self.start_m} m")
        self.check_path()

    def end_effector(self, t):
        return tuple(np.asarray(a, dtype=float) for a in self.path(np.asarray(t, dtype=float)))


SHAPERS = ("zv", "zvd")


@dataclass(frozen=True)
class Shaper:
    """An input shaper: impulses of ``amplitudes`` (summing to 1) at ``times_s`` (the first at 0), tuned to a mode
    of natural circular frequency ``omega_rad_s`` and damping ratio ``zeta``."""

    kind: str
    omega_rad_s: float
    zeta: float
    amplitudes: tuple[float, ...]
    times_s: tuple[float, ...]

    @property
    def duration_s(self) -> float:
        """The shaper's length: what it adds to the motion (its cycle-time penalty), s."""
        return float(self.times_s[-1])

    def summary(self) -> dict:
        return {"kind": self.kind, "frequency_hz": self.omega_rad_s / TWO_PI, "damping_ratio": self.zeta,
                "impulse_amplitudes": list(self.amplitudes), "impulse_times_s": list(self.times_s),
                "cycle_time_penalty_s": self.duration_s}


def shaper(kind: str, omega_rad_s: float, zeta: float) -> Shaper:
    """The ZV or ZVD shaper of a mode (Singer and Seering 1990): with ``K = exp(-zeta pi / sqrt(1 - zeta^2))`` and
    the damped period ``T_d = 2 pi / (omega sqrt(1 - zeta^2))``,

    * ZV: amplitudes ``[1, K] / (1 + K)`` at ``[0, T_d / 2]`` (zero residual vibration at the tuned mode);
    * ZVD: ``[1, 2 K, K^2] / (1 + K)^2`` at ``[0, T_d / 2, T_d]`` (and zero derivative of it with respect to the
      frequency: robust to a mistuned mode).
    """
    if kind not in SHAPERS:
        raise ValueError(f"trajectory.shaping: expected one of {', '.join(SHAPERS)}, got {kind!r}")
    if not (np.isfinite(omega_rad_s) and omega_rad_s > 0):
        raise ValueError(f"trajectory.shaping: expected a mode of positive frequency, got {omega_rad_s!r} rad/s")
    if not 0.0 <= zeta < 1.0:
        raise ValueError(f"trajectory.shaping: expected an underdamped mode (0 <= zeta < 1), got zeta = {zeta!r}")
    root = np.sqrt(1.0 - zeta ** 2)
    K = float(np.exp(-zeta * np.pi / root))
    half = float(np.pi / (omega_rad_s * root))
    if kind == "zv":
        amplitudes, times = (1.0 / (1.0 + K), K / (1.0 + K)), (0.0, half)
    else:
        amplitudes, times = (1.0 / (1.0 + K) ** 2, 2.0 * K / (1.0 + K) ** 2, K ** 2 / (1.0 + K) ** 2), (0.0, half, 2 * half)
    return Shaper(kind, float(omega_rad_s), float(zeta), amplitudes, times)


@dataclass(frozen=True)
class ShapedTrajectory:
    """``base``'s joint motion convolved with ``shaper``'s impulses: ``theta(t) = sum_i A_i theta_base(t - t_i)``
    (and its rates), ``theta_base`` held at its initial pose before 0 and at its final pose after its end.  The
    motion lasts the shaper's duration longer; start and final poses are the base's (the amplitudes sum to 1)."""

    base: object
    shaper: Shaper

    @property
    def duration_s(self) -> float:
        return float(self.base.duration_s) + self.shaper.duration_s

    def joint_motion(self, t):
        t = np.asarray(t, dtype=float)
        out = None
        for a, delay in zip(self.shaper.amplitudes, self.shaper.times_s):
            tau = t - delay
            theta, theta_dot, theta_ddot = (np.asarray(v, dtype=float) for v in self.base.joint_motion(np.maximum(tau, 0.0)))
            moving = (tau >= 0.0)[..., None]
            parts = (theta, np.where(moving, theta_dot, 0.0), np.where(moving, theta_ddot, 0.0))
            out = [a * p for p in parts] if out is None else [o + a * p for o, p in zip(out, parts)]
        return tuple(out)
