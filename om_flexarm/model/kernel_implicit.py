"""The planar arm's diagonally implicit Runge-Kutta integration (SDIRK, ESDIRK) and its compiled static
equilibrium under gravity.

:func:`dirk` is :func:`om_flexarm.model.integrators.dirk` (the integrator shared by both model kinds, whose
docstring gives the simplified Newton iteration) for the planar invariants of :mod:`om_flexarm.model.kernel`,
with its workspace; the tableaux (:data:`TABLEAUX`, :func:`drive_nodes`) live with the integrators and are
named here as before.  ``tests/test_kernel_implicit.py`` checks their order conditions.
"""
from __future__ import annotations

import numpy as np

from . import compiling, integrators
from .integrators import TABLEAUX, Tableau, drive_nodes  # noqa: F401  (named here as before)
from .kernel import (Workspace, _n_speeds, _stage_forces, chol_solve, eom, njit, workspace,  # noqa: F401
                     workspace_size)


def dirk(arm, drive, prescribed, x0, h, sub, n_out, stiffness, damping, A, b, n_iter, tau_out):
    """:func:`om_flexarm.model.integrators.dirk` of the planar arm ``arm`` (the arguments are its, after the
    model and its workspace).  Python, not compiled: a compiled wrapper would link (re-optimise and re-emit) the
    integrator and the equations of motion once more (about 5 s of the first planar run) to allocate the
    workspace (the same arrays as :func:`kernel.workspace`'s)."""
    work = _workspace(arm, _py(_n_speeds)(arm, prescribed, x0.shape[0]))
    integrate = integrators.specialised("dirk", arm)     # the planar equations inlined: one compiled level less
    return integrate(arm, work, drive, prescribed, x0, h, sub, n_out, stiffness, damping, A, b, n_iter, tau_out)


def _py(fn):
    """The Python function behind a compiled one (itself without numba)."""
    return getattr(fn, "py_func", fn)


def _workspace(arm, n):
    """:func:`kernel.workspace` made in Python (the same arrays; nothing compiled for it)."""
    dt = arm.m.dtype     # float64, or complex128 for a complex-step (om_flexarm.model.sensitivity)
    return Workspace(np.zeros((n, n), dtype=dt), np.zeros(n, dtype=dt),
                     np.zeros(_py(workspace_size)(n, arm.SN.shape[2]), dtype=dt))


def static_deflection(arm, theta, stiffness, iterations):
    """Modal coordinates of static equilibrium under gravity at pose ``theta``: the fixed-point iteration of
    :meth:`om_flexarm.model.dynamics.ArmDynamics.static_deflection` (``iterations`` times
    ``eta = K^-1 (f_modal(eta) + K eta)`` from zero, at rest), through the compiled :func:`kernel.eom` and
    :func:`chol_solve`.  A Python loop over their entry points (the sums in the compiled code's order, so the
    same numbers): a compiled loop would link (re-optimise and re-emit) the equations of motion once more (about
    2 s of the first planar run) for a few dozen calls."""
    N = arm.length_m.shape[0]
    nm = stiffness.shape[0]
    eta = np.zeros(nm)
    if nm == 0 or (arm.gravity[0] == 0.0 and arm.gravity[1] == 0.0):
        return eta
    work = _workspace(arm, N + nm)
    theta = np.ascontiguousarray(theta, dtype=float)
    stiffness = np.ascontiguousarray(stiffness, dtype=float)
    zero_r = np.zeros(N)
    zero_m = np.zeros(nm)
    load = np.zeros(nm)
    ws = np.zeros(nm * nm)
    equations = compiling.entry(eom, arm, theta, eta, zero_r, zero_m, work)
    solve = compiling.entry(chol_solve, stiffness, load, 0, nm, ws, eta)
    f = work.f
    for _ in range(iterations):
        equations(arm, theta, eta, zero_r, zero_m, work)
        for r in range(nm):
            acc = f[N + r]
            for c in range(nm):
                acc += stiffness[r, c] * eta[c]
            load[r] = acc
        solve(stiffness, load, 0, nm, ws, eta)
    return eta
