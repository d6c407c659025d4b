"""Exact design sensitivities of a simulated response: the tangent of the computation actually performed.

A design change moves the section properties of some elements, ``(dA, dI, dc)`` per element
(:class:`SectionTangent`; the case layer maps a design variable to them).  Its effect is followed through
every step of :func:`~om_flexarm.model.integration.simulate_arm`:

1. the free-DOF stiffness and mass matrices, which are linear in ``A`` and ``I`` element by element, so that
   ``dK`` and ``dM`` are the same assembly of the tangents;
2. the clamped-free modes and frequencies, by Nelson's method (:func:`~om_flexarm.model.modes.mode_derivatives`);
3. the time-invariant arrays of eq. 8, the static initial deflection (the implicit derivative of its
   equilibrium) and the whole fixed-step time integration (rk4 or trapezoidal, with the same steps, stages
   and Newton iterations), and the joint torques.

Step 3 runs the compiled kernel once more in complex arithmetic, on ``value + i h derivative`` with
``h`` = :data:`COMPLEX_STEP`: the kernel has no real-only operation (no ``abs``, no branch on a value but
the positive-definiteness test of the real part), so the imaginary part of every result, divided by ``h``,
is its exact forward-mode derivative -- the tangent of the discrete scheme, not of the differential
equation, and free of the cancellation of finite differences (Squire and Trapp, SIAM Review 40, 1998;
Martins, Sturdza and Alonso, ACM TOMS 29, 2003).  One such run per design direction.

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
from .integration import (DIRK_METHODS, FIXED_STEP, TRAPEZOIDAL_ITERATIONS, SimulationOptions, _simulate_compiled,
                          _simulate_dirk, simulate_arm)
from .invariants import contracted_invariants, link_matrices
from .modes import Modes, eigenproblem_mass, mode_derivatives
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


class _Section(NamedTuple):
    area_m2: np.ndarray
    second_moment_m4: np.ndarray
    fibre_distance_m: np.ndarray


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


class _LinkBase(NamedTuple):
    mesh: fem.LinkMesh
    K: np.ndarray
    M_eig: np.ndarray
    q: fem.QuadraturePoints


def _link_bases(arm: Arm):
    """The real matrices of every link, shared by all design directions."""
    bases = []
    for link in arm.links:
        mesh, K, M, q = link_matrices(link)
        bases.append(_LinkBase(mesh, K, eigenproblem_mass(M, link.tip_mass_kg, link.tip_rotary_inertia_kg_m2,
                                                          link.modes_include_attached), q))
    return bases


def _stepped_links(arm: Arm, dyn: ArmDynamics, bases, tangent: Sequence[SectionTangent], h: float):
    """Complex invariants ``value + i h derivative`` of every link along one design direction, and the
    frequency derivatives (rad/s) per link."""
    links, domegas = [], []
    for k, (link, inv, base, tan) in enumerate(zip(arm.links, dyn.links, bases, tangent)):
        dA = np.asarray(tan.area_m2, dtype=float)
        dI = np.asarray(tan.second_moment_m4, dtype=float)
        dc = np.asarray(tan.fibre_distance_m, dtype=float)
        mesh = base.mesh
        dK = fem.scatter(fem.element_stiffness(link.youngs_modulus_Pa, dA, dI, mesh.element_length),
                         mesh.element_dofs(), mesh.n_free)
        # the quadrature's mass weights are linear in the mass per length: w = rho A dx per Gauss point
        dw = np.repeat(link.density_kg_m3 * dA, fem.N_GAUSS) * base.q.dx
        dM = np.einsum("p,pai,paj->ij", dw, base.q.S, base.q.S)
        modes = inv.modes
        dphi, domega = mode_derivatives(base.K, base.M_eig, dK, dM, modes)
        sec = link.section
        stepped_link = dataclasses.replace(link, section=_Section(sec.area_m2 + 1j * h * dA,
                                                                  sec.second_moment_m4 + 1j * h * dI,
                                                                  sec.fibre_distance_m + 1j * h * dc))
        q = dataclasses.replace(base.q, w=base.q.w + 1j * h * dw)
        stepped_modes = Modes(modes.phi + 1j * h * dphi, modes.omega_rad_s + 1j * h * domega, modes.kinds)
        links.append(contracted_invariants(stepped_link, k + 1, mesh, base.K + 1j * h * dK, q, stepped_modes,
                                           arm.geometric_stiffening, arm.rayleigh_alpha_1_s, arm.rayleigh_beta_s))
        domegas.append(domega)
    return links, domegas


def _equilibrium_jacobian(dyn: ArmDynamics, theta0, eta0):
    """d f_modes / d eta at the static equilibrium, column by column by complex step on the real model."""
    nr, nm = dyn.n_links, dyn.n_modes
    zero = np.zeros(nr)
    arm_r = kernel.ArmInvariants(*(a.astype(complex) if a.dtype.kind == "f" else a for a in kernel.pack(dyn)))
    work_r = kernel.workspace(arm_r, dyn.n)
    jac = np.empty((nm, nm))
    for j in range(nm):
        e = eta0.astype(complex)
        e[j] += 1j * COMPLEX_STEP
        kernel.eom(arm_r, np.asarray(theta0, dtype=float), e, zero, np.zeros(nm, complex), work_r)
        jac[:, j] = work_r.f[nr:].imag / COMPLEX_STEP
    return jac


def _static_deflection_tangent(dyn: ArmDynamics, stepped: _SteppedDynamics, theta0, eta0, h: float, jac):
    """d eta0: the implicit derivative of the static equilibrium f_modes(theta0, eta0) = 0, with ``jac`` its
    Jacobian in eta (:func:`_equilibrium_jacobian`)."""
    nr, nm = dyn.n_links, dyn.n_modes
    arm_c = kernel.pack(stepped)
    work = kernel.workspace(arm_c, dyn.n)
    kernel.eom(arm_c, np.asarray(theta0, dtype=float), eta0.astype(complex), np.zeros(nr), np.zeros(nm, complex),
               work)
    return np.linalg.solve(jac, -work.f[nr:].imag / h)           # d f / d design moves the equilibrium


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
    d_freq = [np.zeros((inv.n_modes, P)) for inv in dyn.links]
    d_nodal = []
    bases = _link_bases(arm)
    h = COMPLEX_STEP
    if method not in ("lanes", "complex"):
        raise ValueError(f"method: expected 'lanes' or 'complex', got {method!r}")
    lanes = (method == "lanes" and options.driving == "prescribed"     # dirk_tangent: explicit first stages only
             and (options.integrator not in DIRK_METHODS
                  or kernel_implicit.TABLEAUX[DIRK_METHODS[options.integrator][0]].explicit_first))
    integrate = _simulate_dirk if options.integrator in DIRK_METHODS else _simulate_compiled
    stepped_models, deta0s, domega_sets, jac = [], [], [], None
    for j, tangent in enumerate(tangents):
        links, domegas = _stepped_links(arm, dyn, bases, tangent, h)
        stepped = _SteppedDynamics(dyn, links)
        if options.initial_state == "static" and jac is None:
            jac = _equilibrium_jacobian(dyn, theta0, eta0)
        deta0 = (_static_deflection_tangent(dyn, stepped, theta0, eta0, h, jac) if options.initial_state == "static"
                 else np.zeros(nm))
        stepped_models.append(stepped)
        deta0s.append(deta0)
        domega_sets.append(domegas)
        if lanes:
            continue
        theta, eta, _, _, torques, _ = integrate(dyn, trajectory, t_grid, theta0, eta0 + 1j * h * deta0, options,
                                                 stepped=stepped)
        d_eta[:, :, j] = eta.imag / h
        d_tau[:, :, j] = np.asarray(torques).imag / h
        if options.driving != "prescribed":
            d_theta[:, :, j] = theta.imag / h
    if lanes and P:
        darm = kernel_tangent.lanes([kernel.ArmInvariants(*(a.imag / h if a.dtype.kind == "c" else a
                                                            for a in kernel.pack(st))) for st in stepped_models])
        dx0 = np.zeros((2 * nm, P))
        dx0[:nm] = np.stack(deta0s, axis=-1)
        run = kernel_tangent.LaneRun(darm, dx0, np.stack([st.K.imag / h for st in stepped_models], axis=-1),
                                     np.stack([st.D.imag / h for st in stepped_models], axis=-1), dyn.K, dyn.D,
                                     TRAPEZOIDAL_ITERATIONS)
        integrate(dyn, trajectory, t_grid, theta0, eta0, options, lanes=run)
        d_eta[:] = run.dstates[:, :nm]
        d_tau[:] = run.dtorques
    for j, stepped in enumerate(stepped_models):
        links, domegas = stepped.links, domega_sets[j]
        per_link = []
        for k, (inv, stepped_inv, sl) in enumerate(zip(dyn.links, links, dyn.eta_slices)):
            e = slice(sl.start - nr, sl.stop - nr)
            dphi = stepped_inv.modes.phi.imag / h
            free = d_eta[:, e, j] @ inv.modes.phi.T + response.eta[:, e] @ dphi.T
            per_link.append(np.concatenate([np.zeros((n_t, 3)), free], axis=1))
            d_freq[k][:, j] = domegas[k] / (2.0 * np.pi)
        d_nodal.append(np.concatenate(per_link, axis=1))
    sens = Sensitivities(theta_rad=d_theta, eta=d_eta, nodal_displacements=np.stack(d_nodal, axis=-1),
                         torques_Nm=d_tau, frequencies_hz=tuple(d_freq))
    return response, sens
