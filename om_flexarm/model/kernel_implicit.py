"""Compiled diagonally implicit Runge-Kutta integration (SDIRK, ESDIRK) with a fixed amount of work per step,
and the compiled static equilibrium under gravity.

Built on the right-hand side of :mod:`om_flexarm.model.kernel` only (``_stage``, ``prescribed_joint_torques``)
and its ``chol_solve``: every stage value solves ``Y = X + h gamma F(Y)`` by a fixed number of simplified
Newton iterations whose matrix keeps the stiff linear part exactly, as :func:`om_flexarm.model.kernel.trapezoidal`
does.  With ``x = [q, v]``, ``F = [v, a(q, v)]`` and ``M a = -K q - D v + (the rest)``, one iteration is::

    G  = Y - X - h gamma F(Y)                         (residual; one right-hand side)
    (M + c D + c^2 K) dv = M G_v - c K G_q,  c = h gamma
    Y_v -= dv,  Y_q -= G_q + c dv

with ``M`` the mass matrix of the integrated coordinates from that right-hand side; ``M G_v`` is formed as
``M (Y_v - X_v) - c r`` from the generalised forces ``r`` of ``M a = r`` (:func:`_stage_forces`, the forces
that ``kernel._stage`` solves for the accelerations), so an iteration needs no solve for the accelerations:
the same iteration, one solve fewer.  The stage derivative is
then taken from the stage equation, ``F_i = (Y_i - X_i) / (h gamma)`` (no further right-hand side; for the
stiff modes it is the better estimate).  No adaptive step and no convergence test: a response is a smooth
function of the design, as finite differences and an exact tangent of the scheme need.

The tableaux (:data:`TABLEAUX`) are published ones, named with their source; ``tests/test_kernel_implicit.py``
checks their order conditions.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .kernel import _n_speeds, _stage, chol_solve, eom, njit, prescribed_joint_torques, workspace


class Tableau(NamedTuple):
    """A diagonally implicit Runge-Kutta method: ``A`` (s, s) lower triangular with a constant diagonal
    ``gamma`` (ESDIRK: ``A[0, 0] = 0``, an explicit first stage at ``c = 0``), weights ``b``, nodes ``c``."""

    A: np.ndarray
    b: np.ndarray
    c: np.ndarray
    order: int
    source: str

    @property
    def explicit_first(self) -> bool:
        return bool(self.A[0, 0] == 0.0)

    @property
    def stages(self) -> int:
        return self.A.shape[0]

    @property
    def implicit_stages(self) -> int:
        return self.stages - int(self.explicit_first)


def _tableau(rows, order, source) -> Tableau:
    A = np.array([[float(v) for v in row] + [0.0] * (len(rows) - len(row)) for row in rows])
    return Tableau(A, A[-1].copy(), A.sum(axis=1), order, source)


_G3 = 0.435866521508459     # root of x^3 - 3 x^2 + 3 x / 2 - 1/6 (L-stable SDIRK3, Alexander 1977)

TABLEAUX = {
    # Kennedy & Carpenter, "Additive Runge-Kutta schemes for convection-diffusion-reaction equations",
    # Appl. Numer. Math. 44 (2003), ARK4(3)6L[2]SA, implicit part: 4th order, L-stable, stiffly accurate,
    # stage order 2, gamma = 1/4, an explicit first stage.
    "esdirk4": _tableau([
        [0.0],
        [1 / 4, 1 / 4],
        [8611 / 62500, -1743 / 31250, 1 / 4],
        [5012029 / 34652500, -654441 / 2922500, 174375 / 388108, 1 / 4],
        [15267082809 / 155376265600, -71443401 / 120774400, 730878875 / 902184768, 2285395 / 8070912, 1 / 4],
        [82889 / 524892, 0.0, 15625 / 83664, 69875 / 102672, -2260 / 8211, 1 / 4]],
        4, "Kennedy & Carpenter 2003, ARK4(3)6L[2]SA (implicit part)"),
    # Hairer & Wanner, Solving ODEs II, 2nd ed., Table IV.6.5: 5-stage SDIRK, 4th order, L-stable, gamma = 1/4.
    "sdirk4": _tableau([
        [1 / 4],
        [1 / 2, 1 / 4],
        [17 / 50, -1 / 25, 1 / 4],
        [371 / 1360, -137 / 2720, 15 / 544, 1 / 4],
        [25 / 24, -49 / 48, 125 / 16, -85 / 12, 1 / 4]],
        4, "Hairer & Wanner, Solving ODEs II, Table IV.6.5"),
    # Alexander, SIAM J. Numer. Anal. 14 (1977): 3-stage SDIRK, 3rd order, L-stable, stiffly accurate.
    "sdirk3": _tableau([
        [_G3],
        [(1 - _G3) / 2, _G3],
        [-(6 * _G3 ** 2 - 16 * _G3 + 1) / 4, (6 * _G3 ** 2 - 20 * _G3 + 5) / 4, _G3]],
        3, "Alexander 1977, 3-stage L-stable SDIRK"),
    # the trapezoidal rule as a 2-stage ESDIRK (2nd order, A-stable, no numerical damping): a check of the engine
    "trapezoidal": _tableau([[0.0], [1 / 2, 1 / 2]], 2, "the trapezoidal rule (Lobatto IIIA, 2 stages)"),
}


@njit(cache=True)
def _stage_forces(arm, work, drive, prescribed, x, a, out):
    """The generalised forces on the integrated coordinates at drive sample ``a``, into ``out[:m]``, and their
    mass matrix in ``work.M`` (rows and columns ``lo:lo + m``): ``M y_dot = out`` is what :func:`kernel._stage`
    solves (prescribed joints: ``f_modal - M_modal,joint theta_ddot``; free joints: ``f + [tau, 0]``)."""
    N = arm.length_m.shape[0]
    M = work.M
    f = work.f
    if prescribed:
        nm = x.shape[0] // 2
        eom(arm, drive.theta[a], x[:nm], drive.theta_dot[a], x[nm:], work)
        thdd = drive.theta_ddot[a]
        for i in range(nm):
            acc = f[N + i]
            for j in range(N):
                acc -= M[N + i, j] * thdd[j]
            out[i] = acc
    else:
        n = M.shape[0]
        eom(arm, x[:N], x[N:n], x[n:n + N], x[n + N:], work)
        tau = drive.tau[a]
        for i in range(n):
            out[i] = f[i] + (tau[i] if i < N else 0.0)


@njit(cache=True)
def dirk(arm, drive, prescribed, x0, h, sub, n_out, stiffness, damping, A, b, n_iter, tau_out):
    """A diagonally implicit Runge-Kutta method of tableau ``A``, ``b`` (lower triangular, constant diagonal;
    ``A[0, 0] = 0``: an explicit first stage), ``sub`` steps of size h per output interval.

    ``drive`` is sampled at the start of every step and at its stages: with ``P = s`` rows per step for an
    explicit first stage (which is at the start) and ``P = s + 1`` otherwise, row ``step * P`` is the start
    ``t`` and row ``step * P + P - s + i`` is stage i at ``t + c_i h``; one row more at the end (row
    ``steps * P``, ``steps = sub * (n_out - 1)``); :func:`drive_nodes` gives the offsets.  ``n_iter`` simplified Newton
    iterations per implicit stage (module docstring); ``stiffness``, ``damping`` those of the integrated
    coordinates.  With prescribed joints, ``tau_out`` (n_out, N) receives the joint torques at the output
    states (the explicit first stage evaluates the right-hand side there; otherwise one evaluation more per
    output point).  Returns the states at the output times.
    """
    ns = x0.shape[0]
    m = ns // 2
    s = A.shape[0]
    lo = arm.length_m.shape[0] if prescribed else 0
    work = workspace(arm, _n_speeds(arm, prescribed, ns))
    M = work.M
    dt = x0.dtype      # float64, or complex128 for a complex step (om_flexarm.model.sensitivity)
    S = np.zeros((m, m), dtype=dt)
    wsS = np.zeros(m * m, dtype=dt)
    out = np.zeros((n_out, ns), dtype=dt)
    Ks = np.zeros((s, ns), dtype=dt)
    x = x0.copy()
    X = np.zeros(ns, dtype=dt)
    Y = np.zeros(ns, dtype=dt)
    Fy = np.zeros(ns, dtype=dt)
    G = np.zeros(m, dtype=dt)
    rates = np.zeros(ns, dtype=dt)
    rhs = np.zeros(m, dtype=dt)
    dv = np.zeros(m, dtype=dt)
    explicit_first = A[0, 0] == 0.0
    first = 1 if explicit_first else 0
    P = s + 1 - first
    out[0] = x
    step = 0
    # the first stage's predictor without an explicit stage: the rates at the start
    if not explicit_first:
        _stage(arm, work, drive, prescribed, x, 0, Ks[s - 1])
    for i in range(1, n_out):
        for j in range(sub):
            row = step * P
            if explicit_first:
                if prescribed and j == 0:
                    tau = prescribed_joint_torques(arm, work, x, drive.theta[row], drive.theta_dot[row],
                                                   drive.theta_ddot[row], Ks[0])
                    for c in range(tau.shape[0]):
                        tau_out[i - 1, c] = tau[c]
                else:
                    _stage(arm, work, drive, prescribed, x, row, Ks[0])
            elif prescribed and j == 0:
                tau = prescribed_joint_torques(arm, work, x, drive.theta[row], drive.theta_dot[row],
                                               drive.theta_ddot[row], rates)
                for c in range(tau.shape[0]):
                    tau_out[i - 1, c] = tau[c]
            for st in range(first, s):
                a = h * A[st, st]
                # the explicit part X and the predictor Y = X + a F_guess (the previous stage's rates)
                guess = st - 1 if st > 0 else s - 1
                for c in range(ns):
                    acc = x[c]
                    for q in range(st):
                        acc += h * A[st, q] * Ks[q, c]
                    X[c] = acc
                    Y[c] = acc + a * Ks[guess, c]
                for it in range(n_iter):
                    # M G_v = M (Y_v - X_v) - a r with M a(Y) = r: the residual's rates part needs M and the
                    # forces r only, not the accelerations (the same iteration as with F(Y), without its solve)
                    _stage_forces(arm, work, drive, prescribed, Y, row + 1 - first + st, Fy)
                    for c in range(m):
                        G[c] = Y[c] - X[c] - a * Y[m + c]
                    for r in range(m):
                        acc = -a * Fy[r]
                        for c in range(m):
                            S[r, c] = M[lo + r, lo + c] + a * damping[r, c] + a * a * stiffness[r, c]
                            acc += M[lo + r, lo + c] * (Y[m + c] - X[m + c]) - a * stiffness[r, c] * G[c]
                        rhs[r] = acc
                    chol_solve(S, rhs, 0, m, wsS, dv)
                    for c in range(m):
                        Y[m + c] -= dv[c]
                        Y[c] -= G[c] + a * dv[c]
                for c in range(ns):
                    Ks[st, c] = (Y[c] - X[c]) / a
            for c in range(ns):
                acc = x[c]
                for q in range(s):
                    acc += h * b[q] * Ks[q, c]
                x[c] = acc
            step += 1
        out[i] = x
    if prescribed:
        row = step * P
        tau = prescribed_joint_torques(arm, work, x, drive.theta[row], drive.theta_dot[row],
                                       drive.theta_ddot[row], rates)
        for c in range(tau.shape[0]):
            tau_out[n_out - 1, c] = tau[c]
    return out


def drive_nodes(tableau: Tableau) -> np.ndarray:
    """Offsets, in steps, of the drive samples :func:`dirk` reads within one step: the start, then the stages
    (the explicit first stage is the start)."""
    return tableau.c.copy() if tableau.explicit_first else np.concatenate([[0.0], tableau.c])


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
