"""The planar arm's diagonally implicit Runge-Kutta integration (SDIRK, ESDIRK) and its compiled static
equilibrium under gravity.

The integration is :func:`om_flexarm.model.integrators.dirk` (the integrator shared by both model kinds, whose
docstring gives the simplified Newton iteration), called with the planar invariants of
:mod:`om_flexarm.model.kernel` and their workspace (:func:`om_flexarm.model.kernel.integrator_workspace`); the
tableaux (:data:`TABLEAUX`, :func:`drive_nodes`) live with the integrators and are named here as before.
``tests/test_kernel_implicit.py`` checks their order conditions.
"""
from __future__ import annotations

import numpy as np

from . import compiling, integrators
from .kernel import chol_solve, eom, new_workspace

# the tableaux live with the integrators (named here as before)
TABLEAUX, Tableau, drive_nodes = integrators.TABLEAUX, integrators.Tableau, integrators.drive_nodes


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
    work = new_workspace(arm, N + nm)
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
