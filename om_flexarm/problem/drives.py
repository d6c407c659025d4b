"""Catalog drives (``--drives catalog``, ``[drives] mode = "catalog"``): the continuous optimum snapped to units.

1. the continuous optimum: every sized joint's rated torque a design variable on the catalog's fitted law;
2. the snap: every sized joint gets the lightest catalog unit whose torque-speed line (peak torque at
   standstill to none at the no-load speed), rated torque and speed meet what the tasks ask of it
   (:func:`om_flexarm.case.drives.smallest_units`), on the fine grid, at the continuous optimum's diameters;
   the demands depend on the units (their masses load the links inside, their rotor inertias their own
   joints), so the snap is repeated with the chosen units until it stops changing;
3. the diameters re-optimised with the drives fixed to those units (the drive limits still constraints).

:func:`optimize_with_catalog` returns the second result with the first in its ``continuous_design``.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..case import Case, CaseError
from ..case.drives import smallest_units, torque_speed_demand
from .build import build_problem
from .run import OptimizationResult, fine_case, run_problem

MAX_SNAPS = 6


def _demands(case: Case, diameters_m) -> list:
    """Per joint ``(peak(J, w0), rms(J), speed)``: what every task asks of the joint's drive on the fine grid,
    the torques as functions of the drive's own rotor inertia J, the peak torque also of its no-load speed w0
    (the torque-speed line)."""
    n = len(case.links)
    histories = []
    for k in range(len(case.task_list)):
        task = fine_case(case.for_task(k))
        r = task.simulate(np.asarray(diameters_m, dtype=float))
        _, qd, qdd = task.make_trajectory().joint_motion(r.t_s)
        histories.append((np.asarray(r.torques_Nm), np.asarray(qd).reshape(-1, n), np.asarray(qdd).reshape(-1, n)))
    w = [np.full(len(h[0]), 1.0) for h in histories]
    for wk in w:                                     # trapezoidal weights of the mean over each task
        wk[0] = wk[-1] = 0.5
        wk /= wk.sum()
    out = []
    for j in range(n):
        def peak(J, w0, j=j):       # the peak torque needed on the torque-speed line of no-load speed w0
            return max(torque_speed_demand(tau[:, j] + J * qdd[:, j], qd[:, j], w0) for tau, qd, qdd in histories)

        def rms(J, j=j):
            return max(float(np.sqrt(wk @ (tau[:, j] + J * qdd[:, j]) ** 2)) for (tau, _, qdd), wk in zip(histories, w))

        out.append((peak, rms, max(float(np.max(np.abs(qd[:, j]))) for _, qd, _ in histories)))
    return out


def snap_to_catalog(case: Case, diameters_m, rated_torque_Nm) -> tuple[str, ...]:
    """The catalog unit of every joint for the design (diameters, continuous rated torques): a fixed joint
    keeps its unit, a sized one gets the lightest unit that meets its demands (repeated until stable).  A
    joint no unit can drive is a one-line CaseError."""
    drives = case.drives
    current = case.with_drive_sizes(rated_torque_Nm)
    names = None
    for _ in range(MAX_SNAPS):
        chosen = smallest_units(drives.catalog, _demands(current, diameters_m))
        missing = [j + 1 for j, name in enumerate(chosen) if name is None and not drives.units[j]]
        if missing:
            raise CaseError(f"{case.source}: drives.catalog: no unit of {drives.catalog.name} meets the torque-speed "
                            f"line, rated torque and speed that joint(s) {', '.join(map(str, missing))} need at the "
                            f"continuous optimum")
        new = tuple(fixed or name for fixed, name in zip(drives.units, chosen))
        if new == names:
            break
        names = new
        current = dataclasses.replace(case, drives=drives.fixed_to(names))
    return names


def optimize_with_catalog(case: Case, **build_options) -> OptimizationResult:
    """The continuous-drive optimum, snapped to catalog units, re-optimised with the drives fixed; the result
    of the last step, with the first's dict in ``continuous_design``.  ``build_options``: those of
    :func:`om_flexarm.build_problem` (a ``recorder`` records the catalog run only)."""
    if case.drives is None or not case.drives.sized_joints:
        raise CaseError(f"{case.source}: drives: expected a [drives] table with sized joints (units '') for the "
                        f"catalog snap, got " + ("none" if case.drives is None else "every joint fixed"))
    recorder = build_options.pop("recorder", None)
    overwrite = build_options.pop("overwrite", False)
    continuous = run_problem(build_problem(case, **build_options))
    d_m = np.asarray(continuous.diameters_mm) * 1e-3
    rated = [d["rated_torque_Nm"] for d in continuous.drives]
    names = snap_to_catalog(case, d_m, rated)
    fixed = dataclasses.replace(case, drives=case.drives.fixed_to(names))
    prob = build_problem(fixed, recorder=recorder, overwrite=overwrite, **build_options)
    prob.set_val("design.D", np.asarray(continuous.diameters_mm), units="mm")   # from the continuous optimum
    result = run_problem(prob)
    result.continuous_design = continuous.to_dict()
    return result
