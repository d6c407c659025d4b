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

from . import integrators
from .kernel import chol_solve, eom, njit, workspace

# the tableaux live with the integrators (named here as before)
TABLEAUX, Tableau, drive_nodes = integrators.TABLEAUX, integrators.Tableau, integrators.drive_nodes


@njit(cache=True)
def static_deflection(arm, theta, stiffness, iterations):
    """Modal coordinates of static equilibrium under gravity at pose ``theta``: the fixed-point iteration of
    :meth:`om_flexarm.model.dynamics.ArmDynamics.static_deflection` (``iterations`` times
    ``eta = K^-1 (f_modal(eta) + K eta)`` from zero, at rest), through the compiled :func:`kernel.eom`."""
    N = arm.length_m.shape[0]
    nm = stiffness.shape[0]
    eta = np.zeros(nm)
    if nm == 0 or (arm.gravity[0] == 0.0 and arm.gravity[1] == 0.0):
        return eta
    work = workspace(arm, N + nm)
    zero_r = np.zeros(N)
    zero_m = np.zeros(nm)
    load = np.zeros(nm)
    ws = np.zeros(nm * nm)
    for _ in range(iterations):
        eom(arm, theta, eta, zero_r, zero_m, work)
        for r in range(nm):
            acc = work.f[N + r]
            for c in range(nm):
                acc += stiffness[r, c] * eta[c]
            load[r] = acc
        chol_solve(stiffness, load, 0, nm, ws, eta)
    return eta
