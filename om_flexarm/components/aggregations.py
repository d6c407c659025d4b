"""The registry of equivalent constraints: one entry per ``aggregation`` choice, the only place that knows them.

Each :class:`Aggregation` says which component aggregates the constraint histories over time (or none),
which of its outputs is constrained and how, how its value reads back as a margin (``>= 0`` feasible), and
one line of description that ``--help``, the docstrings and the docs print.  Adding an aggregation is
adding one entry to :data:`AGGREGATIONS`.

================ ============================================ ===================================== ===========
name             aggregate (component)                        constraint                            reference
================ ============================================ ===================================== ===========
ks-adaptive      om.KSComp, rho raised between SLSQP restarts KS <= 0                               Poon & Martins 2007
mcc              min over the grid (MostCritical)             g_min >= 0                            eq. 11
mcc-refined      parabola-refined min (MostCritical)          g_min >= 0
ks               om.KSComp, lower_flag                        KS <= 0 (conservative)                eq. 10
ks-lower         om.KSComp, lower_flag                        KS <= ln(N_t)/rho (optimistic)
ie               induced exponential (InducedExponential)     g_bar >= 0 (optimistic)               Kennedy & Hicken 2015
integral         mean-square violation (ViolationIntegral)    psi <= integral_tol                   paper ref. [2]
critical-points  local minima of the C1 interpolant           g_cp >= 0 (max_points per history)    Haug & Arora
                 (CriticalPoints), on the dense grid
all              none: every grid point                       g >= 0
================ ============================================ ===================================== ===========

Settings (``aggregation_options``, validated by :func:`aggregation_settings`): ``rho`` (KS factor c of ks,
ks-lower, ie; the first rho of ks-adaptive), ``threshold``, ``max_points`` and ``dense_spacing_s``
(critical-points), ``integral_tol`` (integral), ``adaptive_tol``, ``adaptive_max_rounds``, ``adaptive_rho_max``
(ks-adaptive).

The dense grid (critical-points, :meth:`Aggregation.chain_case`): the simulation, recovery and histories of a
dynamic design run on ``(N_t - 1) f + 1`` samples, ``f`` the smallest integer that makes their spacing at most
``dense_spacing_s`` (default 1 ms), so that the peaks are located on the integrator's own states between the
case's N_t samples; the number of constraints (``max_points`` slots per history) does not change with ``f``.
1 ms was chosen by measurement (docs/convergence.md, "Critical points between the samples"): the located
peak is then within 7e-6 of the true one on the paper's case and its faster motion, against 6e-4 at N_t = 101.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
import openmdao.api as om

from ..case import Case
from ..constraints.ks import ks_bias_bound
from .critical_points import CriticalPoints
from .induced_exponential import InducedExponential
from .most_critical import MostCritical
from .violation_integral import ViolationIntegral

DEFAULT_SETTINGS = {"rho": 50.0, "threshold": 1.0, "max_points": 6, "dense_spacing_s": 1e-3, "integral_tol": 1e-8,
                    "adaptive_tol": 1e-3, "adaptive_max_rounds": 5, "adaptive_rho_max": 5000.0}
_POSITIVE = ("rho", "dense_spacing_s", "integral_tol", "adaptive_tol", "adaptive_rho_max")


def settings_with_rho(options: dict | None, rho: float | None) -> dict:
    """:func:`aggregation_settings` of ``options`` with the KS factor ``rho`` given on its own (the option ``rho``
    of :class:`~om_flexarm.components.ArmDesignGroup`, :mod:`om_flexarm.components.options`): one setting with two
    ways in.  Either way gives the same run; given both ways with two values it is refused (a ValueError naming
    both), never one silently dropped."""
    settings = aggregation_settings(options)
    if rho is None:
        return settings
    given = (options or {}).get("rho")
    if given is not None and float(given) != float(rho):
        raise ValueError(f"rho = {rho!r} and aggregation_options['rho'] = {given!r}: the KS factor given twice "
                         f"with two values; pass one of them")
    return aggregation_settings(options, rho=rho)


def aggregation_settings(options: dict | None = None, **overrides) -> dict:
    """:data:`DEFAULT_SETTINGS` updated with ``options`` and ``overrides``; unknown keys and values outside
    their ranges are refused with a one-line ValueError naming the key."""
    out = dict(DEFAULT_SETTINGS)
    for key, value in {**(options or {}), **overrides}.items():
        if key not in out:
            raise ValueError(f"aggregation_options: unknown key {key!r} (expected one of {sorted(out)})")
        kind = type(DEFAULT_SETTINGS[key])
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"aggregation_options.{key}: expected a number, got {value!r}")
        if kind is int and float(value) != int(value):
            raise ValueError(f"aggregation_options.{key}: expected an integer, got {value!r}")
        value = kind(value)
        if not math.isfinite(value):
            raise ValueError(f"aggregation_options.{key}: expected a finite number, got {value!r}")
        if key in _POSITIVE and not value > 0.0:
            raise ValueError(f"aggregation_options.{key}: expected a positive number, got {value!r}")
        if key in ("max_points", "adaptive_max_rounds") and value < 1:
            raise ValueError(f"aggregation_options.{key}: expected an integer >= 1, got {value!r}")
        out[key] = value
    return out


@dataclass(frozen=True)
class Aggregation:
    """One way of turning the constraint histories ``g (n_c, N_t) >= 0`` into time-independent constraints.

    ``make(n_c, n_t, settings)`` builds the aggregating component (None: the histories are constrained at
    every point); ``output`` is the constrained output, relative to the design group (``aggregate.g_min``);
    ``sense`` is ``'lower'`` (``value >= bound``) or ``'upper'`` (``value <= bound``); ``bound(n_t, s)``
    and ``ref(s)`` its bound and scaling.
    """

    name: str
    description: str
    make: Callable[[int, int, dict], om.System | None]
    output: str
    sense: str
    bound: Callable[[int, dict], float] = lambda n_t, s: 0.0
    ref: Callable[[dict], float | None] = lambda s: None
    uses_rho: bool = False
    adaptive: bool = False             # rho raised between SLSQP restarts (om_flexarm.problem.adaptive)
    dense: bool = False                # the chain runs on the dense grid (dense_spacing_s; chain_case)

    def dense_factor(self, case: Case, settings: dict) -> int:
        """Samples of the chain's grid per interval of the case's N_t grid: 1, or for a ``dense`` aggregation
        the smallest integer ``f`` with ``interval / f <= dense_spacing_s``."""
        if not self.dense:
            return 1
        return dense_factor(case.duration_s / (case.simulation.n_time_points - 1),
                            settings["dense_spacing_s"])

    def chain_case(self, case: Case, settings: dict) -> Case:
        """``case`` with the output grid its simulation, recovery and histories run on: the case itself, or
        ``(N_t - 1) f + 1`` samples over the same time span (:meth:`dense_factor`; the case's N_t samples are
        every f-th of them)."""
        f = self.dense_factor(case, settings)
        if f == 1:
            return case
        return case.with_motion_points(f * (case.simulation.n_time_points - 1) + 1)

    def add_constraint(self, group: om.Group, n_t: int, settings: dict) -> None:
        """Declare this aggregation's constraint on ``group`` (an ArmDesignGroup)."""
        key = "lower" if self.sense == "lower" else "upper"
        group.add_constraint(self.output, **{key: self.bound(n_t, settings)}, ref=self.ref(settings))

    def margins(self, values, n_t: int, settings: dict) -> np.ndarray:
        """The constrained values as margins, ``>= 0`` where the design meets the constraint."""
        values = np.ravel(values)
        b = self.bound(n_t, settings)
        return values - b if self.sense == "lower" else b - values


def dense_factor(interval_s: float, spacing_s: float) -> int:
    """The smallest integer ``f >= 1`` with ``interval_s / f <= spacing_s`` (to 1e-9 of a sample, so that an
    interval of exactly ``k`` spacings gives ``k``)."""
    return max(1, math.ceil(interval_s / spacing_s - 1e-9))


def _ks(n_c, n_t, s):
    return om.KSComp(width=n_t, vec_size=n_c, rho=float(s["rho"]), lower_flag=True, upper=0.0)


AGGREGATIONS: dict[str, Aggregation] = {a.name: a for a in (
    Aggregation("ks-adaptive", "Kreisselmeier-Steinhauser envelope with rho raised between SLSQP restarts until "
                "it matches the most critical constraint to adaptive_tol (default; the most robust)",
                _ks, "aggregate.KS", "upper", uses_rho=True, adaptive=True),
    Aggregation("mcc", "most critical constraint over the time grid, min_n g (the paper's eq. 11; not "
                "differentiable where two deviation peaks tie, as at the vertical-plane default case's optimum)",
                lambda n_c, n_t, s: MostCritical(n_constraints=n_c, n_time_points=n_t),
                "aggregate.g_min", "lower"),
    Aggregation("mcc-refined", "most critical constraint located between grid points by a local parabola",
                lambda n_c, n_t, s: MostCritical(n_constraints=n_c, n_time_points=n_t, refined=True),
                "aggregate.g_min", "lower"),
    Aggregation("ks", "Kreisselmeier-Steinhauser envelope with a fixed rho (the paper's eq. 10; conservative "
                "by up to ln(N_t)/rho)", _ks, "aggregate.KS", "upper", uses_rho=True),
    Aggregation("ks-lower", "KS shifted by its bias bound ln(N_t)/rho (optimistic: may slightly violate)",
                _ks, "aggregate.KS", "upper", bound=lambda n_t, s: ks_bias_bound(n_t, s["rho"]), uses_rho=True),
    Aggregation("ie", "induced-exponential estimate of the minimum over time (Kennedy and Hicken 2015; "
                "optimistic)",
                lambda n_c, n_t, s: InducedExponential(n_constraints=n_c, n_time_points=n_t, rho=float(s["rho"])),
                "aggregate.g_bar", "lower", uses_rho=True),
    Aggregation("integral", "mean-square violation over time <= integral_tol (the paper's ref. [2]; no "
                "gradient while feasible)",
                lambda n_c, n_t, s: ViolationIntegral(n_constraints=n_c, n_time_points=n_t),
                "aggregate.psi", "upper", bound=lambda n_t, s: s["integral_tol"], ref=lambda s: s["integral_tol"]),
    Aggregation("critical-points", "every local minimum over time of each history as its own constraint, "
                "re-identified at every design (max_points slots per history), located on a dense grid of the "
                "response (spacing <= dense_spacing_s, 1 ms)",
                lambda n_c, n_t, s: CriticalPoints(n_constraints=n_c, n_time_points=n_t,
                                                   max_points=int(s["max_points"]), threshold=float(s["threshold"])),
                "aggregate.g_cp", "lower", dense=True),
    Aggregation("all", "no aggregation: every time point of every history is a constraint (the reference)",
                lambda n_c, n_t, s: None, "histories.g", "lower"),
)}
DEFAULT_AGGREGATION = "ks-adaptive"


def aggregation(name: str) -> Aggregation:
    """The registry entry ``name``; a one-line ValueError lists the choices otherwise."""
    try:
        return AGGREGATIONS[name]
    except (KeyError, TypeError):
        raise ValueError(f"aggregation: expected one of {', '.join(AGGREGATIONS)}, got {name!r}") from None


def aggregation_help() -> str:
    """One line per aggregation, for ``--help`` and the docs."""
    width = max(len(n) for n in AGGREGATIONS)
    return "\n".join(f"  {a.name:<{width}}  {a.description}" for a in AGGREGATIONS.values())
