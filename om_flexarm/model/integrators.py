"""Compiled fixed-step integrators, written once for every model kind (planar, spatial): classical rk4, the
implicit trapezoidal rule and diagonally implicit Runge-Kutta methods (esdirk4), with a fixed amount of work per
step, so that a response is a smooth function of the design.

A kind's equations of motion reach the integrators through three generic functions, resolved when numba compiles
an integrator for the kind's invariants (a ``typing.NamedTuple`` class; :func:`register` names its functions), so
that an integrator is compiled once per kind, and its machine code calls the kind's equations directly:

* ``rates(model, work, drive, prescribed, x, a, out)``: the state rates at drive sample ``a`` into ``out``
  (prescribed joints: ``x = [eta, eta_dot]``; free joints: ``x = [theta, eta, theta_dot, eta_dot]``);
* ``forces(model, work, drive, prescribed, x, a, out)``: the generalised forces ``r`` of ``M y_dot = r`` on the
  integrated coordinates into ``out[:m]`` and their mass matrix in ``work.M`` (rows and columns ``lo:lo + m``,
  ``lo`` the number of joints if they are prescribed, else 0): what ``rates`` solves for the accelerations;
* ``joint_torques(model, work, drive, x, a, out)``: the joint torques that enforce the prescribed motion at
  state ``x`` (returned), the state rates into ``out``.

``work`` is the kind's workspace (a NamedTuple whose ``M`` is the generalised mass matrix the right-hand side
fills), ``drive`` a :class:`Drive` of the joint motion (and torques) at the integrator's sample times.

The implicit methods solve each stage value ``Y = X + h gamma F(Y)`` by a fixed number of simplified Newton
iterations whose matrix keeps the stiff linear part exactly.  With ``x = [q, v]``, ``F = [v, a(q, v)]`` and
``M a = -K q - D v + (the rest)``, one iteration is::

    G  = Y - X - h gamma F(Y)                         (residual; one right-hand side)
    (M + c D + c^2 K) dv = M G_v - c K G_q,  c = h gamma
    Y_v -= dv,  Y_q -= G_q + c dv

with ``M`` the mass matrix of the integrated coordinates from that right-hand side; :func:`dirk` forms
``M G_v`` as ``M (Y_v - X_v) - c r`` from the forces ``r`` (no solve for the accelerations) and takes the stage
derivative from the stage equation, ``F_i = (Y_i - X_i) / (h gamma)``.  The tableaux (:data:`TABLEAUX`) are
published ones, named with their source; ``tests/test_kernel_implicit.py`` checks their order conditions.
"""
from __future__ import annotations

import os
import types
from typing import NamedTuple

import numpy as np

from . import compiling

try:
    if os.environ.get("OM_FLEXARM_NO_NUMBA"):
        raise ImportError
    from numba import njit
    from numba.extending import overload
    HAVE_NUMBA = True
    compiling.watch()
except ImportError:  # pragma: no cover - exercised with OM_FLEXARM_NO_NUMBA=1
    HAVE_NUMBA = False
    overload = None

    def njit(*args, **kwargs):
        if args and callable(args[0]):
            return args[0]
        return lambda f: f


class Drive(NamedTuple):
    """The joint drive at the integrator's sample times (one row per sample, one column per joint).

    ``theta``, ``theta_dot``, ``theta_ddot`` are the prescribed joint motion; ``tau`` the applied joint
    torques when the joints are free (unused, one row, when the motion is prescribed).
    """

    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
    tau: np.ndarray


# ---------------------------------------------------------------- the kinds' equations, resolved by type
_EQUATIONS: dict = {}     # invariants class -> {"rates": f, "forces": f, "joint_torques": f}


def register(invariants, rates, forces, joint_torques) -> None:
    """Make the integrators accept ``invariants`` (a NamedTuple class) as their model, with these compiled
    equations (module docstring).  Called by each kind's kernel module at import."""
    _EQUATIONS[invariants] = {"rates": rates, "forces": forces, "joint_torques": joint_torques}


def _equation(model_type, name):
    """The registered function ``name`` of the invariants class behind numba type ``model_type``."""
    entry = _EQUATIONS.get(getattr(model_type, "instance_class", None))
    return None if entry is None else entry[name]


def rates(model, work, drive, prescribed, x, a, out):
    """State rates of ``model``'s kind (module docstring); pure Python: the registered function."""
    return _EQUATIONS[type(model)]["rates"](model, work, drive, prescribed, x, a, out)


def forces(model, work, drive, prescribed, x, a, out):
    """Generalised forces on the integrated coordinates of ``model``'s kind (module docstring)."""
    return _EQUATIONS[type(model)]["forces"](model, work, drive, prescribed, x, a, out)


def joint_torques(model, work, drive, x, a, out):
    """Joint torques enforcing the prescribed motion, for ``model``'s kind (module docstring)."""
    return _EQUATIONS[type(model)]["joint_torques"](model, work, drive, x, a, out)


def _body(fn, stub):
    """The implementation of an overload of ``stub`` below: the registered function ``fn``'s own Python code,
    compiled in the overload's place, so that the integrator calls the kind's equations one compiled level
    closer (each level re-optimises and re-emits the machine code of everything it links, the equations of
    motion included: a wrapper that only called ``fn`` cost as much to compile as ``fn`` itself).  numba
    wants the stub's parameter names: the code's are renamed to them (``arm`` -> ``model``)."""
    if fn is None:
        return None
    py = fn.py_func
    code = py.__code__
    names = stub.__code__.co_varnames[:stub.__code__.co_argcount]
    if code.co_varnames[:code.co_argcount] != names:
        code = code.replace(co_varnames=names + code.co_varnames[code.co_argcount:])
        py = types.FunctionType(code, py.__globals__, py.__name__, py.__defaults__, py.__closure__)
        py.__qualname__ = fn.py_func.__qualname__
    return py


if HAVE_NUMBA:
    @overload(rates, jit_options={"cache": True})
    def _rates(model, work, drive, prescribed, x, a, out):
        return _body(_equation(model, "rates"), rates)

    @overload(forces, jit_options={"cache": True})
    def _forces(model, work, drive, prescribed, x, a, out):
        return _body(_equation(model, "forces"), forces)

    @overload(joint_torques, jit_options={"cache": True})
    def _joint_torques(model, work, drive, x, a, out):
        return _body(_equation(model, "joint_torques"), joint_torques)


# ---------------------------------------------------------------- linear algebra
@njit(cache=True)
def chol_solve(A, b, lo, hi, ws, x):
    """Solve A[lo:hi, lo:hi] x = b into ``x`` for symmetric positive definite A (small, dense), by LDL^T.

    ``ws`` holds at least (hi - lo)^2 floats; x is NaN where A is not positive definite.
    """
    m = hi - lo
    # ws[i * m + j] (j < i) holds L[i, j]; ws[i * m + i] holds D[i]
    for i in range(m):
        for j in range(i):
            s = A[lo + i, lo + j]
            for p in range(j):
                s -= ws[i * m + p] * ws[j * m + p] * ws[p * m + p]
            ws[i * m + j] = s / ws[j * m + j]
        d = A[lo + i, lo + i]
        for p in range(i):
            d -= ws[i * m + p] * ws[i * m + p] * ws[p * m + p]
        if not d.real > 0.0:
            for r in range(m):
                x[r] = np.nan
            return
        ws[i * m + i] = d
    ldl_solve(ws, m, b, x)


@njit(cache=True)
def ldl_solve(ws, m, b, x):
    """Solve with the LDL^T factor that :func:`chol_solve` left in ``ws`` (right-hand side ``b`` into ``x``)."""
    for i in range(m):
        s = b[i]
        for p in range(i):
            s -= ws[i * m + p] * x[p]
        x[i] = s
    for i in range(m - 1, -1, -1):
        s = x[i] / ws[i * m + i]
        for p in range(i + 1, m):
            s -= ws[p * m + i] * x[p]
        x[i] = s


# ---------------------------------------------------------------- explicit
@njit(cache=True)
def rk4(model, work, drive, prescribed, x0, h, sub, n_out):
    """Classical RK4, ``sub`` steps of size h per output interval.

    ``drive`` is sampled at every half step (row ``2 * step`` at the start of a step): the joint motion
    (prescribed, state [eta, eta_dot]) or the joint torques (state [theta, eta, theta_dot, eta_dot]).
    """
    ns = x0.shape[0]
    dt = x0.dtype
    out = np.zeros((n_out, ns), dtype=dt)
    x = x0.copy()
    for c in range(ns):     # element-wise: a row assignment compiles numba's shape-mismatch error (2-3 s)
        out[0, c] = x[c]
    k = np.zeros((4, ns), dtype=dt)      # the stage rates k1 .. k4
    xs = np.zeros(ns, dtype=dt)
    step = 0
    for i in range(1, n_out):
        for j in range(sub):
            a = 2 * step
            # the four stages through one call of the equations (numba types and compiles them once per call
            # written here): the states x, x + h/2 k1, x + h/2 k2, x + h k3 at the drive rows a, a + 1, a + 1, a + 2
            for st in range(4):
                if st == 0:
                    for c in range(ns):
                        xs[c] = x[c]
                else:
                    w = h if st == 3 else 0.5 * h
                    for c in range(ns):
                        xs[c] = x[c] + w * k[st - 1, c]
                rates(model, work, drive, prescribed, xs, a + (st + 1) // 2, k[st])
            for c in range(ns):
                x[c] += h / 6.0 * (k[0, c] + 2.0 * k[1, c] + 2.0 * k[2, c] + k[3, c])
            step += 1
        for c in range(ns):
            out[i, c] = x[c]
    return out


# ---------------------------------------------------------------- implicit
@njit(cache=True)
def trapezoidal(model, work, drive, prescribed, x0, h, sub, n_out, stiffness, damping, n_iter):
    """Implicit trapezoidal rule, ``sub`` steps of size h per output interval, ``drive`` sampled at every step.

    Each step solves x1 = x0 + h/2 (f(x0) + f(x1)), x = [q, q_dot], by ``n_iter`` Newton iterations whose
    matrix keeps the stiff linear part exactly: with a = h/2, the correction of the rates solves
    (M + a D + a^2 K) dv = M G_v - a K G_q, M the current mass matrix of the free coordinates (from the
    last evaluation of f) and K = ``stiffness``, D = ``damping`` theirs.  dq = G_q + a dv.  A fixed amount
    of work per step (no convergence test) keeps the response smooth in the design; A-stable and without
    numerical damping, so the stiff axial modes stay bounded at any step.
    """
    ns = x0.shape[0]
    m = ns // 2
    lo = drive.theta.shape[1] if prescribed else 0     # the free coordinates' first row in M
    M = work.M
    dt = x0.dtype
    S = np.zeros((m, m), dtype=dt)
    wsS = np.zeros(m * m, dtype=dt)
    out = np.zeros((n_out, ns), dtype=dt)
    x = x0.copy()
    for c in range(ns):
        out[0, c] = x[c]
    f0 = np.zeros(ns, dtype=dt)
    f1 = np.zeros(ns, dtype=dt)
    x1 = np.zeros(ns, dtype=dt)
    G = np.zeros(ns, dtype=dt)
    b = np.zeros(m, dtype=dt)
    dv = np.zeros(m, dtype=dt)
    a = 0.5 * h
    step = 0
    rates(model, work, drive, prescribed, x, 0, f0)
    for i in range(1, n_out):
        for j in range(sub):
            for c in range(ns):
                x1[c] = x[c] + h * f0[c]
            for it in range(n_iter):
                rates(model, work, drive, prescribed, x1, step + 1, f1)
                for c in range(ns):
                    G[c] = x1[c] - x[c] - a * (f0[c] + f1[c])
                for r in range(m):
                    s = 0.0
                    for c in range(m):
                        S[r, c] = M[lo + r, lo + c] + a * damping[r, c] + a * a * stiffness[r, c]
                        s += M[lo + r, lo + c] * G[m + c] - a * stiffness[r, c] * G[c]
                    b[r] = s
                chol_solve(S, b, np.int64(0), m, wsS, dv)     # int64, not a literal: one compiled solve
                for c in range(m):
                    x1[m + c] -= dv[c]
                    x1[c] -= G[c] + a * dv[c]
            for c in range(ns):
                x[c] = x1[c]
            rates(model, work, drive, prescribed, x, step + 1, f0)
            step += 1
        for c in range(ns):
            out[i, c] = x[c]
    return out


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


def drive_nodes(tableau: Tableau) -> np.ndarray:
    """Offsets, in steps, of the drive samples :func:`dirk` reads within one step: the start, then the stages
    (the explicit first stage is the start)."""
    return tableau.c.copy() if tableau.explicit_first else np.concatenate([[0.0], tableau.c])


@njit(cache=True)
def dirk(model, work, drive, prescribed, x0, h, sub, n_out, stiffness, damping, A, b, n_iter, tau_out):
    """A diagonally implicit Runge-Kutta method of tableau ``A``, ``b`` (lower triangular, constant diagonal;
    ``A[0, 0] = 0``: an explicit first stage), ``sub`` steps of size h per output interval.

    ``drive`` is sampled at the start of every step and at its stages: with ``P = s`` rows per step for an
    explicit first stage (which is at the start) and ``P = s + 1`` otherwise, row ``step * P`` is the start
    ``t`` and row ``step * P + P - s + i`` is stage i at ``t + c_i h``; one row more at the end (row
    ``steps * P``, ``steps = sub * (n_out - 1)``); :func:`drive_nodes` gives the offsets.  ``n_iter`` simplified
    Newton iterations per implicit stage (module docstring); ``stiffness``, ``damping`` those of the integrated
    coordinates.  With prescribed joints, ``tau_out`` (n_out, N) receives the joint torques at the output
    states (the explicit first stage evaluates the right-hand side there; otherwise one evaluation more per
    output point).  Returns the states at the output times.
    """
    ns = x0.shape[0]
    m = ns // 2
    s = A.shape[0]
    lo = drive.theta.shape[1] if prescribed else 0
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
    rates_ = np.zeros(ns, dtype=dt)
    rhs = np.zeros(m, dtype=dt)
    dv = np.zeros(m, dtype=dt)
    explicit_first = A[0, 0] == 0.0
    first = 1 if explicit_first else 0
    P = s + 1 - first
    for c in range(ns):
        out[0, c] = x[c]
    step = 0
    # the first stage's predictor without an explicit stage: the rates at the start
    if not explicit_first:
        rates(model, work, drive, prescribed, x, 0, Ks[s - 1])
    # one pass more than output intervals: the last one only evaluates the joint torques at the final state (one
    # call of each equation written here: numba types and compiles them once per call)
    for i in range(1, n_out + 1):
        for j in range(sub):
            row = step * P
            if prescribed and j == 0:
                # the explicit first stage's rates come with the joint torques
                tau = joint_torques(model, work, drive, x, row, Ks[0] if explicit_first else rates_)
                for c in range(tau.shape[0]):
                    tau_out[i - 1, c] = tau[c]
            if i == n_out:
                break
            if explicit_first and not (prescribed and j == 0):
                rates(model, work, drive, prescribed, x, row, Ks[0])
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
                    forces(model, work, drive, prescribed, Y, row + 1 - first + st, Fy)
                    for c in range(m):
                        G[c] = Y[c] - X[c] - a * Y[m + c]
                    for r in range(m):
                        acc = -a * Fy[r]
                        for c in range(m):
                            S[r, c] = M[lo + r, lo + c] + a * damping[r, c] + a * a * stiffness[r, c]
                            acc += M[lo + r, lo + c] * (Y[m + c] - X[m + c]) - a * stiffness[r, c] * G[c]
                        rhs[r] = acc
                    chol_solve(S, rhs, np.int64(0), m, wsS, dv)     # int64, not a literal: one compiled solve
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
        if i < n_out:
            for c in range(ns):
                out[i, c] = x[c]
    return out


# ---------------------------------------------------------------- one kind's integrator, its equations typed inside
_TEMPLATES = {"rk4": rk4, "trapezoidal": trapezoidal, "dirk": dirk}
_SPECIALISED: dict = {}    # (invariants class, integrator name) -> compiled integrator


def specialised(name: str, model):
    """The integrator ``name`` (``'rk4'``, ``'trapezoidal'``, ``'dirk'``: the same arguments and arithmetic as
    :func:`rk4`, :func:`trapezoidal`, :func:`dirk`) compiled for the kind of ``model`` alone, for a call from
    Python: its code is the shared integrator's, with the kind's registered equations (``rates``, ``forces``,
    ``joint_torques``) inlined into it (``inline="always"``, numba's untyped IR), so that it links the equations
    of motion directly.  The generic integrators reach them through an overload, which numba compiles as a
    function of its own (also with ``inline="always"``): one compiled level more, and each level re-optimises
    and re-emits the machine code of everything it links, the equations of motion included.  With one call of
    each equation in the integrators' code, the first spatial rk4 run compiles 6.4 s here against 10.6 s for the
    generic rk4 and its overload, the planar esdirk4 run 10.0 s against 13.4 s (benchmarks/core_notes.md).
    Without numba, or for an unregistered class, the generic integrator."""
    cls = type(model)
    key = (cls, name)
    fn = _SPECIALISED.get(key)
    if fn is not None:
        return fn
    template = _TEMPLATES[name]
    if not HAVE_NUMBA or cls not in _EQUATIONS:
        return template
    namespace = dict(template.py_func.__globals__)
    for stub, equation in _EQUATIONS[cls].items():
        namespace[stub] = njit(inline="always")(equation.py_func)
    py = template.py_func
    py = types.FunctionType(py.__code__, namespace, py.__name__, py.__defaults__, py.__closure__)
    py.__qualname__ = f"{name}_{cls.__name__}"     # its own cache files (numba names them by the qualified name)
    py.__doc__ = template.py_func.__doc__
    fn = njit(cache=True)(py)
    _SPECIALISED[key] = fn
    return fn
