"""Exact design sensitivities of a simulated response: the tangent of the computation actually performed.

A design change moves the section properties of some elements, ``(dA, dI, dc)`` per element
(:class:`SectionTangent`; the case layer maps a design variable to them).  Its effect is followed through
every step of :func:`~om_flexarm.model.integration.simulate_arm`:

1. the free-DOF stiffness and mass matrices, which are linear in ``A`` and ``I`` element by element, so that
   ``dK`` and ``dM`` are the same assembly of the tangents;
2. the clamped-free modes and frequencies, by Nelson's method (:func:`~om_flexarm.model.modes.mode_derivatives`,
   one factorisation per mode, every design direction a right-hand side), and a static-corrected basis's static
   shapes by the chain of their construction (:func:`~om_flexarm.model.modes.basis_derivatives`);
3. the time-invariant arrays of eq. 8, by the product rule of their polynomials
   (:func:`~om_flexarm.model.invariants.invariant_tangents`, all directions at once), and the static initial
   deflection (the implicit derivative of its equilibrium, its Jacobian and load term from the tangent
   equations of motion);
4. the whole fixed-step time integration (rk4, trapezoidal or esdirk4, with the same steps, stages and Newton
   iterations) and the joint torques: by default every direction is a lane of the hand-differentiated kernel
   (:mod:`~om_flexarm.model.kernel_tangent`), beside one real integration; with ``method='complex'`` (and for
   torque driving) the compiled kernel runs once per direction in complex arithmetic on
   ``value + i h derivative`` with ``h`` = :data:`COMPLEX_STEP`.  The kernel has no real-only operation (no
   ``abs``, no branch on a value but the positive-definiteness test of the real part), so the imaginary part
   of every result, divided by ``h``, is its exact forward-mode derivative, free of the cancellation of
   finite differences (Squire and Trapp, SIAM Review 40, 1998; Martins, Sturdza and Alonso, ACM TOMS 29,
   2003).  Either way it is the tangent of the discrete scheme, not of the differential equation.

Only the compiled fixed-step integrators have a tangent here; a SciPy integrator's adaptive steps do not
(their responses are not smooth in the design), which :func:`simulate_with_sensitivities` refuses in one
line.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

from . import fem, kernel, kernel_implicit, kernel_tangent
from .arm import Arm
from .dynamics import ArmDynamics
from .joints import uses_joint_model
from .integration import (DIRK_METHODS, FIXED_STEP, TRAPEZOIDAL_ITERATIONS, SimulationOptions, _simulate_compiled,
                          _simulate_dirk, simulate_arm)
from .invariants import invariant_tangents
from .modes import Modes, basis_derivatives, eigenproblem_mass, mode_derivatives, planar_families
from .recovery import Response

COMPLEX_STEP = 1e-30     # the imaginary step: tiny, since it suffers no cancellation


class SectionTangent(NamedTuple):
    """The derivative of one link's per-element section properties along one design direction (SI units;
    zeros where an element does not change)."""

    area_m2: np.ndarray
    second_moment_m4: np.ndarray
    fibre_distance_m: np.ndarray


@dataclass(frozen=True)
class Sensitivities:
    """Derivatives of a :class:`~om_flexarm.model.recovery.Response`'s histories, design direction last.

    ``nodal_displacements`` is stacked as the simulation component outputs it: per time, every link's nodes
    (root included) with ``[u, v, psi]`` each, links from the base.
    """

    theta_rad: np.ndarray               # (n_t, n_links, P)
    eta: np.ndarray                     # (n_t, n_modes, P)
    nodal_displacements: np.ndarray     # (n_t, n_u, P)
    torques_Nm: np.ndarray              # (n_t, n_links, P)
    frequencies_hz: tuple               # per link: (n_modes_k, P)


class _SteppedDynamics:
    """What the kernel reads of a model (``links``, ``eta_slices``, ``gravity``, ``K``, ``D``), complex."""

    def __init__(self, dyn: ArmDynamics, links):
        self.links = links
        self.eta_slices = dyn.eta_slices
        self.gravity = dyn.gravity.astype(complex)
        self.n_links, self.n_modes = dyn.n_links, dyn.n_modes
        nr = dyn.n_links
        self.K = np.zeros((dyn.n_modes, dyn.n_modes), dtype=complex)
        self.D = np.zeros_like(self.K)
        for inv, sl in zip(links, dyn.eta_slices):
            e = slice(sl.start - nr, sl.stop - nr)
            self.K[e, e] = inv.K
            self.D[e, e] = inv.D


def _scatter_directions(element_matrices, dofs, n_free):
    """:func:`~om_flexarm.model.fem.scatter` of P directions' element matrices (P, n_el, 6, 6) at once."""
    full = np.zeros((element_matrices.shape[0], n_free + 3, n_free + 3))
    d = dofs + 3
    np.add.at(full, (slice(None), d[:, :, None], d[:, None, :]), element_matrices)
    return full[:, 3:, 3:]


class _LinkTangent(NamedTuple):
    """One link's derivatives along all P directions, direction first."""

    invariants: dict         # LinkInvariants field -> (P, ...)
    dphi: np.ndarray         # (P, n_free, m)
    domega: np.ndarray       # (P, m), rad/s


def _link_tangents(arm: Arm, dyn: ArmDynamics, tangents: Sequence[Sequence[SectionTangent]]):
    """The derivatives of every link's invariants, mode shapes and frequencies along all design directions:
    ``dK`` and ``dM`` assembled from the section tangents, Nelson's method with every direction a right-hand
    side of one factorisation per mode, and the product rule of the invariants, vectorised over directions."""
    out = []
    for k, (link, inv, matrices) in enumerate(zip(arm.links, dyn.links, dyn.link_matrices)):
        mesh, K, M, q = matrices
        M_eig = eigenproblem_mass(M, link.tip_mass_kg, link.tip_rotary_inertia_kg_m2, link.modes_include_attached)
        dA = np.stack([np.asarray(t[k].area_m2, dtype=float) for t in tangents])
        dI = np.stack([np.asarray(t[k].second_moment_m4, dtype=float) for t in tangents])
        dK = _scatter_directions(fem.element_stiffness(link.youngs_modulus_Pa, dA, dI, mesh.element_length),
                                 mesh.element_dofs(), mesh.n_free)
        # the quadrature's mass weights are linear in the mass per length: w = rho A dx per Gauss point
        dw = np.repeat(link.density_kg_m3 * dA, fem.N_GAUSS, axis=1) * q.dx[None, :]
        # dM = sum over points g of dw_g S_g^T S_g, all directions: (S^T diag(dw) S) as one batched product
        S2 = q.S.reshape(-1, mesh.n_free)                                   # (points * rows, n_free)
        dM = np.matmul(S2.T[None] * np.repeat(dw, q.S.shape[1], axis=1)[:, None, :], S2)
        if link.basis == "clamped-free":
            dphi, domega = mode_derivatives(K, M_eig, dK, dM, inv.modes)
        else:
            dphi, domega = basis_derivatives(K, M_eig, dK, dM, inv.modes, planar_families(mesh.n_free))
        out.append(_LinkTangent(invariant_tangents(link, inv, mesh, K, q, dK, dw, dphi, arm.geometric_stiffening,
                                                   arm.rayleigh_alpha_1_s, arm.rayleigh_beta_s), dphi, domega))
    return out


def _lanes_last(a):
    """``a`` (P, ...) as a view (..., P): ``np.moveaxis(a, 0, -1)`` without its argument checks."""
    return a.transpose(tuple(range(1, a.ndim)) + (0,))


def _lane_invariants(arm_r: kernel.ArmInvariants, dyn: ArmDynamics, link_tangents, P: int):
    """The derivatives of the packed invariants (:func:`~om_flexarm.model.kernel.pack`) as lanes, direction
    last (:func:`~om_flexarm.model.kernel_tangent.lanes`), and of the block-diagonal modal stiffness and
    damping (n_modes, n_modes, P)."""
    fields = {}
    for name in kernel.ArmInvariants._fields:
        value = getattr(arm_r, name)
        fields[name] = value if value.dtype.kind == "i" else np.zeros(value.shape + (P,))
    nr, nm = dyn.n_links, dyn.n_modes
    dK = np.zeros((nm, nm, P))
    dD = np.zeros((nm, nm, P))
    for k, (lt, sl) in enumerate(zip(link_tangents, dyn.eta_slices)):
        for name, d in lt.invariants.items():
            if name not in fields or fields[name].dtype.kind == "i":
                continue
            d = _lanes_last(d)
            fields[name][(k,) + tuple(slice(0, s) for s in d.shape[:-1])] = d
        e = slice(sl.start - nr, sl.stop - nr)
        dK[e, e] = _lanes_last(lt.invariants["K"])
        dD[e, e] = _lanes_last(lt.invariants["D"])
    return kernel.ArmInvariants(**fields), dK, dD


def _stepped_dynamics(dyn: ArmDynamics, link_tangents, j: int, h: float):
    """A complex copy of ``dyn`` (what the kernel reads of it), invariants ``value + i h derivative`` along
    direction ``j``: the complex-step kernel's input (``method='complex'``, torque driving)."""
    links = []
    for inv, lt in zip(dyn.links, link_tangents):
        modes = inv.modes
        stepped_modes = Modes(modes.phi + 1j * h * lt.dphi[j], modes.omega_rad_s + 1j * h * lt.domega[j], modes.kinds)
        links.append(dataclasses.replace(inv, modes=stepped_modes,
                                         **{name: getattr(inv, name) + 1j * h * d[j]
                                            for name, d in lt.invariants.items()}))
    return _SteppedDynamics(dyn, links)


def _static_deflection_tangents(arm_r: kernel.ArmInvariants, darm: kernel.ArmInvariants, dyn: ArmDynamics,
                                theta0, eta0):
    """d eta0 (n_modes, P): the implicit derivative of the static equilibrium f_modes(theta0, eta0) = 0,
    ``-(d f_modes / d eta)^-1 d f_modes / d design``, both from the tangent equations of motion
    (:func:`~om_flexarm.model.kernel_tangent.eom_tangent`): the Jacobian with the unit vectors as lanes."""
    nr, nm, n = dyn.n_links, dyn.n_modes, dyn.n
    P = darm.m.shape[-1]
    theta0 = np.asarray(theta0, dtype=float)
    eta0 = np.ascontiguousarray(eta0, dtype=float)
    zero_r, zero_m = np.zeros(nr), np.zeros(nm)
    work = kernel.workspace(arm_r, n)
    still = kernel.ArmInvariants(*(a if a.dtype.kind == "i" else np.zeros(a.shape[:-1] + (nm,)) for a in darm))
    tw = kernel_tangent.tangent_workspace(arm_r, n, nm)
    kernel_tangent.eom_tangent(arm_r, still, theta0, eta0, np.eye(nm), zero_r, zero_m, np.zeros((nm, nm)), work, tw)
    jac = tw.df[nr:].copy()
    tw = kernel_tangent.tangent_workspace(arm_r, n, P)
    kernel_tangent.eom_tangent(arm_r, darm, theta0, eta0, np.zeros((nm, P)), zero_r, zero_m, np.zeros((nm, P)),
                               work, tw)
    return np.linalg.solve(jac, -tw.df[nr:])          # d f / d design moves the equilibrium


def simulate_with_sensitivities(arm: Arm, trajectory, tangents: Sequence[Sequence[SectionTangent]],
                                options: SimulationOptions = SimulationOptions(),
                                dynamics: ArmDynamics | None = None,
                                response: Response | None = None,
                                method: str = "lanes") -> tuple[Response, Sensitivities]:
    """The response of :func:`~om_flexarm.model.integration.simulate_arm` and its exact derivatives along
    each design direction in ``tangents`` (one :class:`SectionTangent` per link for each direction).

    Prescribed joint motion or joint torques (the rigid inverse-dynamics torques, themselves differentiated);
    the compiled fixed-step integrators only (rk4, trapezoidal, esdirk4).  ``response``: the response of this very design and
    these options, if already simulated (it is not simulated again).  ``method``: ``'lanes'`` (default) carries
    every direction beside one real integration (:mod:`om_flexarm.model.kernel_tangent`; prescribed joints, else
    as ``'complex'``), ``'complex'`` runs the kernel once per direction in complex arithmetic.  The two give the
    same derivatives to round-off (tests/test_sensitivity.py).
    """
    if options.integrator not in FIXED_STEP or options.kernel != "compiled":
        raise ValueError(f"simulation.integrator: exact derivatives need a compiled fixed-step integrator "
                         f"({' or '.join(FIXED_STEP)}), got {options.integrator!r} with kernel {options.kernel!r}")
    if uses_joint_model(arm, options) or getattr(arm, "joints", ()):
        raise ValueError("links.*.joint_stiffness_Nm_rad: exact derivatives need rigid joints without rotors and "
                         "driving 'prescribed' or 'torque' (the joint drives' are finite differences: "
                         "derivatives 'fd-partials' or 'fd-totals')")
    for j, tangent in enumerate(tangents):
        if len(tangent) != arm.n_links:
            raise ValueError(f"tangents[{j}]: expected one SectionTangent per link ({arm.n_links}), got {len(tangent)}")
    dyn = dynamics if dynamics is not None else ArmDynamics(arm)
    if response is None:
        response = simulate_arm(arm, trajectory, options, dynamics=dyn)
    t_grid = response.t_s
    nr, nm = dyn.n_links, dyn.n_modes
    theta0 = trajectory.joint_motion(0.0)[0]
    eta0 = response.eta[0]
    P = len(tangents)
    n_t = len(t_grid)
    d_theta = np.zeros((n_t, nr, P))
    d_eta = np.zeros((n_t, nm, P))
    d_tau = np.zeros((n_t, nr, P))
    h = COMPLEX_STEP
    if method not in ("lanes", "complex"):
        raise ValueError(f"method: expected 'lanes' or 'complex', got {method!r}")
    lanes = (method == "lanes" and options.driving == "prescribed"     # dirk_tangent: explicit first stages only
             and (options.integrator not in DIRK_METHODS
                  or kernel_implicit.TABLEAUX[DIRK_METHODS[options.integrator][0]].explicit_first))
    integrate = _simulate_dirk if options.integrator in DIRK_METHODS else _simulate_compiled
    link_tangents = _link_tangents(arm, dyn, tangents) if P else []
    d_freq = [np.zeros((inv.n_modes, P)) for inv in dyn.links]
    d_nodal = np.zeros((n_t, sum(3 * (link.n_elements + 1) for link in arm.links), P))
    if P:
        arm_r = kernel.pack(dyn)
        darm, dstiffness, ddamping = _lane_invariants(arm_r, dyn, link_tangents, P)
        deta0 = (_static_deflection_tangents(arm_r, darm, dyn, theta0, eta0) if options.initial_state == "static"
                 else np.zeros((nm, P)))
        if lanes:
            dx0 = np.zeros((2 * nm, P))
            dx0[:nm] = deta0
            run = kernel_tangent.LaneRun(darm, dx0, dstiffness, ddamping, dyn.K, dyn.D, TRAPEZOIDAL_ITERATIONS)
            integrate(dyn, trajectory, t_grid, theta0, eta0, options, lanes=run, arm=arm_r)
            d_eta[:] = run.dstates[:, :nm]
            d_tau[:] = run.dtorques
        else:
            for j in range(P):
                stepped = _stepped_dynamics(dyn, link_tangents, j, h)
                theta, eta, _, _, torques, _ = integrate(dyn, trajectory, t_grid, theta0, eta0 + 1j * h * deta0[:, j],
                                                         options, stepped=stepped)
                d_eta[:, :, j] = eta.imag / h
                d_tau[:, :, j] = np.asarray(torques).imag / h
                if options.driving != "prescribed":
                    d_theta[:, :, j] = theta.imag / h
        col = 0
        for k, (inv, lt, sl) in enumerate(zip(dyn.links, link_tangents, dyn.eta_slices)):
            e = slice(sl.start - nr, sl.stop - nr)
            n_free = inv.modes.phi.shape[0]
            # d(phi eta) = phi d eta + d phi eta, every time and direction (as matrix products)
            d_nodal[:, col + 3:col + 3 + n_free] = (
                np.matmul(inv.modes.phi, d_eta[:, e])
                + np.tensordot(response.eta[:, e], lt.dphi, axes=([1], [2])).transpose(0, 2, 1))
            col += 3 + n_free
            d_freq[k][:] = lt.domega.T / (2.0 * np.pi)
    sens = Sensitivities(theta_rad=d_theta, eta=d_eta, nodal_displacements=d_nodal,
                         torques_Nm=d_tau, frequencies_hz=tuple(d_freq))
    return response, sens
