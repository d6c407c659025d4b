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
* the static initial deflection by the implicit derivative of its equilibrium;
* the fixed-step rk4 integration and the joint torques by the compiled kernel run in complex arithmetic, once per
  direction: the exact tangent of the discrete scheme.
"""
from __future__ import annotations

import copy
import dataclasses
from typing import Sequence

import numpy as np

from ..modes import Modes, basis_derivatives
from ..sensitivity import COMPLEX_STEP, Sensitivities
from . import fem
from . import kernel as _kernel
from .arm import Arm
from .dynamics import SpatialDynamics, cross_contraction
from .invariants import contracted_invariants
from .modes import eigenproblem_mass, spatial_families
from .recovery import SpatialResponse
from .sections import SectionArrays
from .simulate import SimulationOptions, _simulate_compiled, simulate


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


def simulate_with_sensitivities(arm: Arm, motion, tangents: Sequence[Sequence[SectionArrays]],
                                options: SimulationOptions = SimulationOptions(),
                                response: SpatialResponse | None = None,
                                dynamics: SpatialDynamics | None = None) -> tuple[SpatialResponse, Sensitivities]:
    """The response of :func:`~om_flexarm.model.spatial.simulate` and its exact derivatives along each design
    direction in ``tangents`` (one :class:`~om_flexarm.model.spatial.sections.SectionArrays` of derivatives per
    link for each direction); the compiled rk4 integrator only.  ``response``: the response of this very
    design, if already simulated; ``dynamics``: the :class:`SpatialDynamics` of ``arm``, if already built."""
    if options.integrator != "rk4" or options.kernel != "compiled" or not _kernel.available():
        raise ValueError(f"simulation.integrator: exact derivatives need the compiled rk4 integrator, got "
                         f"{options.integrator!r} with kernel {options.kernel!r}")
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
    d_nodal = []
    h = COMPLEX_STEP
    for j, tangent in enumerate(tangents):
        stepped, domegas = _stepped_dynamics(dyn, arm, tangent, h)
        deta0 = (_static_deflection_tangent(dyn, stepped, theta0, eta0, h) if options.initial_state == "static"
                 else np.zeros(nm))
        theta, _, eta, _, tau, _ = _simulate_compiled(dyn, motion, t_grid, options, theta0, theta_dot0,
                                                      eta0 + 1j * h * deta0, np.zeros(nm), None, stepped=stepped)
        d_eta[:, :, j] = eta.imag / h
        d_tau[:, :, j] = np.asarray(tau).imag / h
        if options.driving != "prescribed":
            d_theta[:, :, j] = np.asarray(theta).imag / h
        per_link = []
        for k, (inv, stepped_inv, sl) in enumerate(zip(dyn.links, stepped.links, dyn.eta_slices)):
            e = dyn.modal_slice(sl)
            dphi = stepped_inv.modes.phi.imag / h
            free = d_eta[:, e, j] @ inv.modes.phi.T + response.eta[:, e] @ dphi.T
            per_link.append(np.concatenate([np.zeros((n_t, 6)), free], axis=1))
            d_freq[k][:, j] = domegas[k] / (2.0 * np.pi)
        d_nodal.append(np.concatenate(per_link, axis=1))
    return response, Sensitivities(theta_rad=d_theta, eta=d_eta, nodal_displacements=np.stack(d_nodal, axis=-1),
                                   torques_Nm=d_tau, frequencies_hz=tuple(d_freq))
