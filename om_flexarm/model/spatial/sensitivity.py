"""Exact design sensitivities of a spatial simulation, as :mod:`om_flexarm.model.sensitivity` does for the
planar model.

A design direction moves every element's section arrays (:class:`~om_flexarm.model.spatial.sections.SectionArrays`:
A, I_y, I_z, J, I_p, the shear radius and the stress points).  Its effect is followed through the computation as
it is performed:

* the element stiffness and mass are linear in the section arrays, so the free-DOF ``K`` and ``M`` and the
  quadrature weights are assembled with complex sections ``value + i h derivative``;
* the modes of each family (bending about z and y, axial, torsion) by Nelson's method
  (:func:`om_flexarm.model.modes.mode_derivatives`), and a static-corrected basis's static shapes by the chain of
  their construction (:func:`om_flexarm.model.modes.basis_derivatives`);
* the invariants of eq. 8 in 3-D by complex arithmetic (they are polynomials in the above);
* the static initial deflection by the implicit derivative of its equilibrium (its Jacobian and load term from
  the tangent equations of motion);
* the fixed-step integration (rk4, the trapezoidal rule, esdirk4) and the joint torques: by default
  (``method='lanes'``, prescribed joint motion) every direction is a lane of the hand-differentiated kernel
  (:mod:`om_flexarm.model.spatial.kernel_tangent`: the residual ``M y_dot - f`` differentiated at the solved
  accelerations) beside one real integration; with ``method='complex'`` (and for torque driving) the compiled
  kernel runs once per direction in complex arithmetic.  Either way the exact tangent of the discrete scheme;
  the two agree to round-off (tests/test_spatial_tangent.py).

The invariants' derivatives are the imaginary parts of the complex-step invariants (one complex assembly per
direction; exact, since the assembly has no real-only operation), packed as the lanes of one
:class:`~om_flexarm.model.spatial.kernel.SpatialInvariants` (:func:`lane_invariants`).
"""
from __future__ import annotations

import copy
import dataclasses
from typing import Sequence

import numpy as np

from .. import integrators
from ..integration import DIRK_METHODS, FIXED_STEP, TRAPEZOIDAL_ITERATIONS, drive_times
from ..joints import uses_joint_model
from ..modes import Modes, basis_derivatives
from ..sensitivity import COMPLEX_STEP, Sensitivities
from . import fem
from . import kernel as _kernel
from . import kernel_tangent
from .arm import Arm
from .dynamics import SpatialDynamics, cross_contraction
from .invariants import contracted_invariants
from .modes import eigenproblem_mass, spatial_families
from .recovery import SpatialResponse
from .sections import SectionArrays
from .simulate import SimulationOptions, _simulate_compiled, fixed_substeps, simulate


# the integrators with exact derivatives here (lanes: kernel_tangent.rk4_tangent, trapezoidal_tangent, dirk_tangent)
EXACT_INTEGRATORS = FIXED_STEP


def stepped_sections(sec: SectionArrays, tangent: SectionArrays, h: float) -> SectionArrays:
    """``sec + i h tangent`` field by field (the labels are kept)."""
    return SectionArrays(*(getattr(sec, f.name) + 1j * h * np.asarray(getattr(tangent, f.name))
                           for f in dataclasses.fields(SectionArrays) if f.name != "labels"), labels=sec.labels)


def _stepped_dynamics(dyn: SpatialDynamics, arm: Arm, tangent: Sequence[SectionArrays], h: float):
    """A copy of ``dyn`` with complex invariants along one design direction, and the frequency derivatives."""
    links, domegas = [], []
    for k, (link, inv, tan) in enumerate(zip(arm.links, dyn.links, tangent)):
        if link.rigid:                 # no design variable, no modes: its invariants do not move
            links.append(inv)
            domegas.append(np.zeros(0))
            continue
        mesh = fem.LinkMesh(link.length_m, link.n_elements)
        sec = link.section_arrays
        sec_c = stepped_sections(sec, tan, h)
        E, G, rho = link.youngs_modulus_Pa, link.shear_modulus_Pa, link.density_kg_m3
        K, M = fem.link_matrices(mesh, E, G, rho, sec)
        Kc, Mc = fem.link_matrices(mesh, E, G, rho, sec_c)
        tip = link.tip
        M_eig = eigenproblem_mass(M, tip.mass_kg, tip.inertia_kg_m2, tip.offset_m, link.modes_include_attached)
        modes = inv.modes
        dphi, domega = basis_derivatives(K, M_eig, Kc.imag / h, Mc.imag / h, modes, spatial_families(K.shape[0]))
        stepped_modes = Modes(modes.phi + 1j * h * dphi, modes.omega_rad_s + 1j * h * domega, modes.kinds)
        links.append(contracted_invariants(link, k + 1, mesh, sec_c, Kc, fem.link_quadrature(mesh, rho, sec_c),
                                           stepped_modes, arm.geometric_stiffening, arm.rayleigh_alpha_1_s,
                                           arm.rayleigh_beta_s))
        domegas.append(domega)
    stepped = copy.copy(dyn)
    stepped.links = links
    stepped._NNe = [cross_contraction(inv.NN) for inv in links]      # SpatialDynamics.NNe of the stepped links
    stepped.K = np.zeros(dyn.K.shape, dtype=complex)
    stepped.D = np.zeros(dyn.D.shape, dtype=complex)
    for inv, sl in zip(links, dyn.eta_slices):
        e = dyn.modal_slice(sl)
        stepped.K[e, e] = inv.K
        stepped.D[e, e] = inv.D
    return stepped, domegas


def _forces(model, theta, eta, n):
    """Generalised forces f of the complex ``model`` at rest (joint rates and modal rates zero) at ``eta``."""
    work = _kernel.workspace(model, n)
    nr = len(theta)
    _kernel.eom(model, work, np.asarray(theta, dtype=float), eta.astype(complex), np.zeros(nr),
                np.zeros(eta.size, complex))
    return work.f


def _static_deflection_tangent(dyn: SpatialDynamics, stepped: SpatialDynamics, theta0, eta0, h: float):
    """d eta0: the implicit derivative of the static equilibrium f_modes(theta0, eta0) = 0."""
    nr, nm = dyn.n_links, dyn.n_modes
    load = _forces(_kernel.pack(stepped), theta0, eta0, dyn.n)[nr:].imag / h
    real = _kernel.as_complex(_kernel.pack(dyn))
    jac = np.empty((nm, nm))
    for j in range(nm):
        e = eta0.astype(complex)
        e[j] += 1j * COMPLEX_STEP
        jac[:, j] = _forces(real, theta0, e, dyn.n)[nr:].imag / COMPLEX_STEP
    return np.linalg.solve(jac, -load)


def lane_invariants(real: _kernel.SpatialInvariants, stepped: Sequence[SpatialDynamics], h: float):
    """The derivatives of the packed invariants along every direction as lanes (trailing axis): the imaginary
    parts of the complex-step models ``stepped`` (one per direction, :func:`_stepped_dynamics`) over ``h``."""
    parts = []
    for s in stepped:
        packed = _kernel.pack(s)
        parts.append(_kernel.SpatialInvariants(*(np.asarray(a).imag / h if isinstance(a, np.ndarray) else a
                                                 for a in packed)))
    return kernel_tangent.lanes(real, parts)


def _static_deflection_tangents(real: _kernel.SpatialInvariants, dmodel: _kernel.SpatialInvariants,
                                dyn: SpatialDynamics, theta0, eta0):
    """d eta0 (n_modes, P): the implicit derivative of the static equilibrium f_modes(theta0, eta0) = 0,
    ``-(d f_modes / d eta)^-1 d f_modes / d design``, both from :func:`~om_flexarm.model.spatial.kernel_tangent.
    eom_tangent` at rest (the Jacobian with the unit vectors as lanes)."""
    nr, nm, n = dyn.n_links, dyn.n_modes, dyn.n
    P = dmodel.SN.shape[-1]
    theta0 = np.ascontiguousarray(theta0, dtype=float)
    eta0 = np.ascontiguousarray(eta0, dtype=float)
    zero_r, zero_m = np.zeros(nr), np.zeros(nm)
    work = _kernel.workspace(real, n)
    still = kernel_tangent.lanes(real, [_kernel.SpatialInvariants(*(np.zeros_like(a) if isinstance(a, np.ndarray)
                                                                    else a for a in real))] * nm)
    tw = kernel_tangent.tangent_work(real, n, nm)
    kernel_tangent.eom_tangent(real, still, work, tw, theta0, eta0, np.eye(nm), zero_r, zero_m, np.zeros((nm, nm)))
    jac = tw.df[nr:].copy()
    tw = kernel_tangent.tangent_work(real, n, P)
    kernel_tangent.eom_tangent(real, dmodel, work, tw, theta0, eta0, np.zeros((nm, P)), zero_r, zero_m,
                               np.zeros((nm, P)))
    return np.linalg.solve(jac, -tw.df[nr:])


def _lanes_apply(options: SimulationOptions) -> bool:
    """Whether the lanes tangent integrates ``options``: prescribed joints and rk4, the trapezoidal rule or a DIRK
    method with an explicit first stage (esdirk4)."""
    if options.driving != "prescribed":
        return False
    if options.integrator in DIRK_METHODS:
        return bool(integrators.TABLEAUX[DIRK_METHODS[options.integrator][0]].explicit_first)
    return options.integrator in ("rk4", "trapezoidal")


def _integrate_lanes(dyn: SpatialDynamics, stepped, real, dmodel, motion, t_grid, options, eta0, deta0, h_cs):
    """The tangent integrator of ``options`` (:mod:`om_flexarm.model.spatial.kernel_tangent`: rk4, trapezoidal,
    esdirk4) on the steps and drive samples of :func:`~om_flexarm.model.spatial.simulate._simulate_compiled`:
    (d eta (n_t, n_modes, P), d tau (n_t, N, P)); ``stepped``: the complex-step models of the directions (the
    implicit methods' modal stiffness and damping derivatives, their imaginary parts over ``h_cs``)."""
    sub = fixed_substeps(t_grid, options, dyn, motion)
    n_out = len(t_grid)
    total = sub * (n_out - 1)
    t0, t1 = float(t_grid[0]), float(t_grid[-1])
    h = (t1 - t0) / total
    method = options.integrator
    t_drive = drive_times(method, t0, t1, sub, n_out)
    TH, THD, THDD = (np.ascontiguousarray(np.broadcast_to(a, (len(t_drive), dyn.n_links)), dtype=float)
                     for a in motion.joint_motion(t_drive))
    drive = integrators.Drive(TH, THD, THDD, np.zeros((1, dyn.n_links)))
    nm = dyn.n_modes
    x0 = np.concatenate([eta0, np.zeros(nm)]).astype(float)
    dx0 = np.zeros((2 * nm, deta0.shape[1]))
    dx0[:nm] = deta0
    with np.errstate(all="ignore"):
        if method == "rk4":
            _, dstates, _, dtau = kernel_tangent.rk4_tangent(real, dmodel, drive, x0, dx0, h, sub, n_out)
        else:
            stiffness, damping = (np.ascontiguousarray(a, dtype=float) for a in (dyn.K, dyn.D))
            dstiffness, ddamping = (np.ascontiguousarray(np.stack([getattr(s, name).imag / h_cs for s in stepped],
                                                                  axis=-1)) for name in ("K", "D"))
            if method == "trapezoidal":
                _, dstates, _, dtau = kernel_tangent.trapezoidal_tangent(
                    real, dmodel, drive, x0, dx0, h, sub, n_out, stiffness, dstiffness, damping, ddamping,
                    TRAPEZOIDAL_ITERATIONS)
            else:
                name, n_iter, _ = DIRK_METHODS[method]
                tab = integrators.TABLEAUX[name]
                _, dstates, _, dtau = kernel_tangent.dirk_tangent(
                    real, dmodel, drive, x0, dx0, h, sub, n_out, stiffness, dstiffness, damping, ddamping, tab.A,
                    tab.b, n_iter)
    return dstates[:, :nm], dtau


def simulate_with_sensitivities(arm: Arm, motion, tangents: Sequence[Sequence[SectionArrays]],
                                options: SimulationOptions = SimulationOptions(),
                                response: SpatialResponse | None = None,
                                dynamics: SpatialDynamics | None = None,
                                method: str = "lanes") -> tuple[SpatialResponse, Sensitivities]:
    """The response of :func:`~om_flexarm.model.spatial.simulate` and its exact derivatives along each design
    direction in ``tangents`` (one :class:`~om_flexarm.model.spatial.sections.SectionArrays` of derivatives per
    link for each direction); the compiled integrators of :data:`EXACT_INTEGRATORS`.  ``response``: the
    response of this very design, if already simulated; ``dynamics``: the :class:`SpatialDynamics` of ``arm``,
    if already built.
    ``method``: ``'lanes'`` (default) carries every direction beside one real integration
    (:mod:`om_flexarm.model.spatial.kernel_tangent`; prescribed joints, else as ``'complex'``), ``'complex'``
    runs the kernel once per direction in complex arithmetic (the check of the lanes)."""
    if options.integrator not in EXACT_INTEGRATORS or options.kernel != "compiled" or not _kernel.available():
        raise ValueError(f"simulation.integrator: exact derivatives need the compiled "
                         f"{' or '.join(EXACT_INTEGRATORS)} integrator, got {options.integrator!r} with kernel "
                         f"{options.kernel!r}")
    if method not in ("lanes", "complex"):
        raise ValueError(f"method: expected 'lanes' or 'complex', got {method!r}")
    if uses_joint_model(arm, options) or arm.joint_drives:
        raise ValueError("links.*.joint_stiffness_Nm_rad: exact derivatives need rigid joints without rotors and "
                         "driving 'prescribed' or 'torque' (the joint drives' are finite differences: "
                         "derivatives 'fd-partials' or 'fd-totals')")
    for j, tangent in enumerate(tangents):
        if len(tangent) != arm.n_links:
            raise ValueError(f"tangents[{j}]: expected one SectionArrays per link ({arm.n_links}), got {len(tangent)}")
    dyn = SpatialDynamics(arm) if dynamics is None else dynamics
    if response is None:
        response = simulate(dyn, motion, options)
    t_grid = response.t_s
    nr, nm = dyn.n_links, dyn.n_modes
    theta0, theta_dot0, _ = (np.asarray(a, dtype=float) for a in motion.joint_motion(0.0))
    eta0 = response.eta[0]
    P, n_t = len(tangents), len(t_grid)
    d_theta, d_eta, d_tau = np.zeros((n_t, nr, P)), np.zeros((n_t, nm, P)), np.zeros((n_t, nr, P))
    d_freq = [np.zeros((inv.n_modes, P)) for inv in dyn.links]
    h = COMPLEX_STEP
    steps = [_stepped_dynamics(dyn, arm, tangent, h) for tangent in tangents]
    if P and method == "lanes" and _lanes_apply(options):
        real = _kernel.pack(dyn)
        dmodel = lane_invariants(real, [stepped for stepped, _ in steps], h)
        deta0 = (_static_deflection_tangents(real, dmodel, dyn, theta0, eta0) if options.initial_state == "static"
                 else np.zeros((nm, P)))
        d_eta[:], d_tau[:] = _integrate_lanes(dyn, [stepped for stepped, _ in steps], real, dmodel, motion, t_grid,
                                              options, eta0, deta0, h)
    else:
        for j, (stepped, _) in enumerate(steps):
            deta0 = (_static_deflection_tangent(dyn, stepped, theta0, eta0, h) if options.initial_state == "static"
                     else np.zeros(nm))
            theta, _, eta, _, tau, _ = _simulate_compiled(dyn, motion, t_grid, options, theta0, theta_dot0,
                                                          eta0 + 1j * h * deta0, np.zeros(nm), None, stepped=stepped)
            d_eta[:, :, j] = eta.imag / h
            d_tau[:, :, j] = np.asarray(tau).imag / h
            if options.driving != "prescribed":
                d_theta[:, :, j] = np.asarray(theta).imag / h
    d_nodal = []
    for j, (stepped, domegas) in enumerate(steps):
        per_link = []
        for k, (inv, stepped_inv, sl) in enumerate(zip(dyn.links, stepped.links, dyn.eta_slices)):
            e = dyn.modal_slice(sl)
            dphi = stepped_inv.modes.phi.imag / h
            free = d_eta[:, e, j] @ inv.modes.phi.T + response.eta[:, e] @ dphi.T
            per_link.append(np.concatenate([np.zeros((n_t, 6)), free], axis=1))
            d_freq[k][:, j] = domegas[k] / (2.0 * np.pi)
        d_nodal.append(np.concatenate(per_link, axis=1))
    nodal = (np.stack(d_nodal, axis=-1) if d_nodal else
             np.zeros((n_t, sum(6 + inv.modes.phi.shape[0] for inv in dyn.links), 0)))
    return response, Sensitivities(theta_rad=d_theta, eta=d_eta, nodal_displacements=nodal,
                                   torques_Nm=d_tau, frequencies_hz=tuple(d_freq))
