"""Exact design sensitivities (om_flexarm.model.sensitivity, derivatives='exact'), each against an independent
number: the analytic scaling of a uniform cantilever's modes, central finite differences of the whole
simulation, and a complex step whose eigenpairs come from a complex Newton solve instead of Nelson's method."""
from __future__ import annotations

import dataclasses
import types

import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.model import sensitivity
from om_flexarm.model.arm import Link
from om_flexarm.model.integration import simulate_arm
from om_flexarm.model.invariants import link_matrices
from om_flexarm.model.modes import clamped_free_modes, eigenproblem_mass, mode_derivatives
from om_flexarm.model.sections import Tube
from om_flexarm.model.sensitivity import simulate_with_sensitivities

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")


def _stacked(response):
    return np.concatenate([d.reshape(len(response.t_s), -1) for d in response.nodal_displacements], axis=1)


def _central(case, d, j, rel=1e-6):
    """Central differences of the nodal displacements and torques with respect to design variable j."""
    h = rel * d[j]
    up, down = d.copy(), d.copy()
    up[j] += h
    down[j] -= h
    rp = simulate_arm(case.arm(up), case.make_trajectory(), case.simulation)
    rm = simulate_arm(case.arm(down), case.make_trajectory(), case.simulation)
    return ((_stacked(rp) - _stacked(rm)) / (2 * h), (rp.torques_Nm - rm.torques_Nm) / (2 * h),
            (rp.theta_rad - rm.theta_rad) / (2 * h))


def _relative(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_mode_derivatives_of_a_uniform_tube_follow_its_scaling():
    """A uniform tube scaled in D: bending frequencies ~ sqrt(EI / rho A) ~ D, axial ones ~ sqrt(EA / rho A)
    do not change, and the unit-modal-mass shapes ~ 1 / sqrt(rho A) ~ 1 / D: d omega / dD = omega / D (bending),
    0 (axial), and d phi / dD = -phi / D exactly (no tip body)."""
    D = 0.04
    tube = Tube(0.1)
    link = Link(0.8, 6, 70e9, 2700.0, tube.properties(np.full(6, D)), n_bending_modes=3, n_axial_modes=2)
    mesh, K, M, _ = link_matrices(link)
    modes = clamped_free_modes(K, M, 3, 2)
    dA, dI, _ = tube.derivatives(np.full(6, D))
    from om_flexarm.model import fem
    dK = fem.scatter(fem.element_stiffness(70e9, dA, dI, mesh.element_length), mesh.element_dofs(), mesh.n_free)
    dM = fem.consistent_mass(fem.beam_quadrature(mesh, 2700.0 * dA))
    dphi, domega = mode_derivatives(K, eigenproblem_mass(M), dK, dM, modes)
    bending = np.array([kind == "bending" for kind in modes.kinds])
    np.testing.assert_allclose(domega[bending], modes.omega_rad_s[bending] / D, rtol=1e-9)
    np.testing.assert_allclose(domega[~bending], 0.0, atol=1e-9 * modes.omega_rad_s.max() / D)
    np.testing.assert_allclose(dphi, -modes.phi / D, rtol=0, atol=1e-9 * np.max(np.abs(modes.phi)) / D)


def test_invariant_tangents_equal_a_complex_step_of_the_contraction():
    """The product rule of the invariants, all directions at once (invariants.invariant_tangents), against a
    complex step of the contraction itself (contracted_invariants on value + i h derivative of the section, the
    quadrature weights, K and the modes), per direction, with geometric stiffening, damping and a tip body."""
    from om_flexarm.model import fem
    from om_flexarm.model.invariants import contracted_invariants, invariant_tangents
    from om_flexarm.model.modes import Modes
    tube = Tube(0.1)
    D = np.array([0.05, 0.045, 0.04, 0.035])
    link = Link(0.6, 4, 72e9, 2700.0, tube.properties(D), n_bending_modes=2, n_axial_modes=1, tip_mass_kg=1.5,
                tip_rotary_inertia_kg_m2=0.02, modes_include_attached=True)
    mesh, K, M, q = link_matrices(link)
    modes = clamped_free_modes(K, M, 2, 1, 1.5, 0.02, True)
    inv = contracted_invariants(link, 1, mesh, K, q, modes, True, 1.0, 2e-5)
    dA, dI, dc = tube.derivatives(D)
    P = D.size
    unit = np.eye(P)
    dAs, dIs, dcs = unit * dA, unit * dI, unit * dc            # direction j moves element j only
    dK = np.stack([fem.scatter(fem.element_stiffness(72e9, a, i, mesh.element_length), mesh.element_dofs(),
                               mesh.n_free) for a, i in zip(dAs, dIs)])
    dw = np.repeat(2700.0 * dAs, fem.N_GAUSS, axis=1) * q.dx[None, :]
    dM = np.einsum("Pp,pai,paj->Pij", dw, q.S, q.S)
    dphi, domega = mode_derivatives(K, eigenproblem_mass(M, 1.5, 0.02, True), dK, dM, modes)
    tangents = invariant_tangents(link, inv, mesh, K, q, dK, dw, dphi, True, 1.0, 2e-5)
    h = sensitivity.COMPLEX_STEP
    for j in range(P):
        sec = link.section
        stepped = dataclasses.replace(link, section=types.SimpleNamespace(
            area_m2=sec.area_m2 + 1j * h * dAs[j], second_moment_m4=sec.second_moment_m4 + 1j * h * dIs[j],
            fibre_distance_m=sec.fibre_distance_m + 1j * h * dcs[j]))
        qc = dataclasses.replace(q, w=q.w + 1j * h * dw[j])
        mc = Modes(modes.phi + 1j * h * dphi[j], modes.omega_rad_s + 1j * h * domega[j], modes.kinds)
        ref = contracted_invariants(stepped, 1, mesh, K + 1j * h * dK[j], qc, mc, True, 1.0, 2e-5)
        for name, d in tangents.items():
            expected = np.imag(getattr(ref, name)) / h
            assert np.max(np.abs(d[j] - expected)) <= 1e-12 * max(np.max(np.abs(expected)), 1e-300) + 1e-300, name


@pytest.mark.parametrize("where", ["initial", "KS-50", "MCC"])
# rk4 (no longer the cases' integrator) under -m slow: its tangent and complex kernels cost about a minute
# of numba compile on a fresh machine, which the default suite's ten minutes cannot spare
@pytest.mark.parametrize("integrator", [pytest.param("rk4", marks=pytest.mark.slow), "trapezoidal", "esdirk4"])
def test_exact_histories_match_central_differences(paper_case, paper_designs, where, integrator):
    """Every output history of the simulation (nodal displacements, joint torques) against central
    differences of the whole simulation, at the initial design and at a Table 1 design, to 1e-5 relative."""
    case = paper_case
    if integrator != "rk4":
        case = dataclasses.replace(case, simulation=dataclasses.replace(
            case.simulation, integrator=integrator, max_step_s=1.25e-3 if integrator == "trapezoidal" else 2.5e-3))
    d = np.array(paper_designs[where].diameters_m)
    _, sens = simulate_with_sensitivities(case.arm(d), case.make_trajectory(), case.section_tangents(d),
                                          case.simulation)
    for j in range(d.size):
        du, dtau, dtheta = _central(case, d, j)
        assert _relative(sens.nodal_displacements[:, :, j], du) < 1e-5
        assert _relative(sens.torques_Nm[:, :, j], dtau) < 1e-5
        assert np.all(sens.theta_rad[:, :, j] == 0.0) and np.all(dtheta == 0.0)    # prescribed joints


def _variant(case, **simulation):
    return dataclasses.replace(case, simulation=dataclasses.replace(case.simulation, **simulation))


def test_exact_histories_of_richer_models_match_central_differences(paper_case):
    """Torque driving, geometric stiffening, Rayleigh damping, tip bodies in the modes, two elements per
    design segment and a settling phase: every history against central differences, 1e-5 relative.  The step is
    1e-5 relative: the free joint angles are O(1) rad and change by O(1e-2) rad/m, so at 1e-6 round-off alone
    gives differences ~3e-6 off (they converge to the exact values as the step grows: 3e-6, 4e-7, 6e-8 at 1e-6,
    1e-5, 1e-4)."""
    links = [dataclasses.replace(link, n_elements=4, modes_include_attached=True, tip_rotary_inertia_kg_m2=0.01)
             for link in paper_case.links]
    model = dataclasses.replace(paper_case.model, geometric_stiffening=True, rayleigh_alpha_1_s=2.0,
                                rayleigh_beta_s=1e-5)
    case = _variant(dataclasses.replace(paper_case, links=tuple(links), model=model), driving="torque",
                    settle_time_s=0.1, n_time_points=121, integrator="trapezoidal", max_step_s=5e-4)
    d = np.array([0.055, 0.045, 0.04, 0.03])
    _, sens = simulate_with_sensitivities(case.arm(d), case.make_trajectory(), case.section_tangents(d),
                                          case.simulation)
    for j in range(d.size):
        du, dtau, dtheta = _central(case, d, j, rel=1e-5)
        assert _relative(sens.nodal_displacements[:, :, j], du) < 1e-5
        assert _relative(sens.torques_Nm[:, :, j], dtau) < 1e-5
        assert _relative(sens.theta_rad[:, :, j], dtheta) < 1e-5     # free joints respond to the design


def _newton_mode_tangent(K, M, dK, dM, modes):
    """(dphi, domega) from eigenpairs of the complex-stepped matrices, solved by Newton's method on
    (K - lambda M) phi = 0, phi^T M phi = 1 in complex arithmetic (no Nelson formula); directions one by one
    when ``dK``, ``dM`` carry a leading axis of them."""
    if np.ndim(dK) == 3:
        pairs = [_newton_mode_tangent(K, M, dK_j, dM_j, modes) for dK_j, dM_j in zip(dK, dM)]
        return np.stack([p[0] for p in pairs]), np.stack([p[1] for p in pairs])
    h = sensitivity.COMPLEX_STEP
    Kc, Mc = K + 1j * h * dK, M + 1j * h * dM
    n_free = K.shape[0]
    axial = np.arange(0, n_free, 3)
    bending = np.sort(np.concatenate([axial + 1, axial + 2]))
    dphi, domega = np.zeros_like(modes.phi), np.zeros_like(modes.omega_rad_s)
    for i, kind in enumerate(modes.kinds):
        dofs = bending if kind == "bending" else axial
        Kf, Mf = Kc[np.ix_(dofs, dofs)], Mc[np.ix_(dofs, dofs)]
        phi = modes.phi[dofs, i].astype(complex)
        lam = complex(modes.omega_rad_s[i] ** 2)
        n = len(dofs)
        for _ in range(4):
            r = np.concatenate([(Kf - lam * Mf) @ phi, [phi @ Mf @ phi - 1.0]])
            J = np.zeros((n + 1, n + 1), dtype=complex)
            J[:n, :n] = Kf - lam * Mf
            J[:n, n] = -Mf @ phi
            J[n, :n] = 2.0 * Mf @ phi
            step = np.linalg.solve(J, -r)
            phi, lam = phi + step[:n], lam + step[n]
        dphi[dofs, i] = phi.imag / h
        domega[i] = np.sqrt(lam).imag / h
    return dphi, domega


def test_exact_histories_match_a_complex_step_with_newton_eigenpairs(paper_case, monkeypatch):
    """The whole chain by complex step, the eigenpairs solved in complex arithmetic by Newton's method in
    place of Nelson's formula: the two agree to 1e-9 relative on every history."""
    case = _variant(paper_case, integrator="trapezoidal", max_step_s=1.25e-3)
    d = np.array([0.05, 0.045, 0.04, 0.035])
    args = (case.arm(d), case.make_trajectory(), case.section_tangents(d), case.simulation)
    _, nelson = simulate_with_sensitivities(*args)
    monkeypatch.setattr(sensitivity, "mode_derivatives", _newton_mode_tangent)
    _, newton = simulate_with_sensitivities(*args)
    assert _relative(nelson.nodal_displacements, newton.nodal_displacements) < 1e-9
    assert _relative(nelson.torques_Nm, newton.torques_Nm) < 1e-9
    for a, b in zip(nelson.frequencies_hz, newton.frequencies_hz):
        assert _relative(a, b) < 1e-9


@pytest.mark.parametrize("aggregation", ["ks", "critical-points"])
def test_exact_totals_of_the_whole_problem(paper_case, aggregation):
    """assert_check_totals of the whole design problem with exact partials against finite differences of the
    whole model (central, the step of the smoothness study); critical points at N_t = 101 run on the dense grid
    (501 samples): the tangent is recorded at every one of them."""
    from openmdao.utils.assert_utils import assert_check_totals
    case = _variant(paper_case, integrator="trapezoidal", max_step_s=1.25e-3,
                    n_time_points=101 if aggregation == "critical-points" else paper_case.simulation.n_time_points)
    prob = fa.build_problem(case, aggregation, derivatives="exact")
    prob.setup()
    if aggregation == "critical-points":
        assert prob.get_val("simulation.t").size == 501
        prob.set_val("design.D", [52.0, 46.0, 40.0, 30.0], units="mm")   # off the initial design's ties
    prob.run_model()
    data = prob.check_totals(method="fd", form="central", step=1e-6, step_calc="rel_element", out_stream=None)
    assert_check_totals(data, atol=1e-6, rtol=1e-5)


def test_exact_derivatives_refuse_what_has_no_tangent(paper_case):
    case = _variant(paper_case, integrator="LSODA")
    with pytest.raises(ValueError, match="simulation.integrator: exact derivatives need"):
        simulate_with_sensitivities(case.arm(), case.make_trajectory(), case.section_tangents(), case.simulation)
    with pytest.raises(ValueError, match="simulation.integrator: derivatives 'exact' need"):
        fa.build_problem(case, "ks", derivatives="exact").setup()


# rk4 (no longer the cases' integrator) under -m slow: its tangent and complex kernels cost about a minute
# of numba compile on a fresh machine, which the default suite's ten minutes cannot spare
@pytest.mark.parametrize("integrator", [pytest.param("rk4", marks=pytest.mark.slow), "trapezoidal", "esdirk4"])
def test_tangent_kernel_equals_the_complex_step_kernel(paper_case, integrator):
    """The hand-differentiated kernel (all directions beside one real run, model.kernel_tangent) against the
    complex-step run of the real kernel per direction: two independent derivations of the same tangent,
    equal to round-off (1e-11), with geometric stiffening, Rayleigh damping and tip bodies in the modes."""
    links = [dataclasses.replace(link, modes_include_attached=True, tip_rotary_inertia_kg_m2=0.02)
             for link in paper_case.links]
    model = dataclasses.replace(paper_case.model, geometric_stiffening=True, rayleigh_alpha_1_s=1.0,
                                rayleigh_beta_s=2e-5)
    case = _variant(dataclasses.replace(paper_case, links=tuple(links), model=model), integrator=integrator,
                    max_step_s={"rk4": 1e-4, "trapezoidal": 1e-3, "esdirk4": 2.5e-3}[integrator], n_time_points=101)
    d = np.array([0.06, 0.05, 0.04, 0.03])
    args = (case.arm(d), case.make_trajectory(), case.section_tangents(d), case.simulation)
    _, lanes = simulate_with_sensitivities(*args, method="lanes")
    _, complex_ = simulate_with_sensitivities(*args, method="complex")
    for name in ("eta", "nodal_displacements", "torques_Nm"):
        assert _relative(getattr(lanes, name), getattr(complex_, name)) < 1e-11, name


@pytest.mark.parametrize("aggregation", ["ks", pytest.param("critical-points", marks=pytest.mark.slow),
                                         pytest.param("ks-adaptive", marks=pytest.mark.slow)])
def test_exact_optimum_equals_the_fd_optimum(paper_case, aggregation):
    """The paper's case as shipped (esdirk4 at 2.5 ms, the default optimiser) optimised with exact derivatives
    and with FD partials: the same weight to 0.1 %.  Iterations: SLSQP's path differs by a few either way
    (measured at N_t = 101, 151, 201, 501, exact against FD: KS-50 17/17, 24/25, 32/28, 17/17; adaptive KS
    26/26, 37/38, 45/41, 37/37; critical points 39/42, 34/33, 34/33, 39/42; 381 against 379 in all), so
    "no more iterations" holds within 15 % here, not run by run (the exact runs end at weights 1e-6 lower)."""
    results = {}
    for derivatives in ("fd-partials", "exact"):
        prob = fa.build_problem(paper_case, aggregation, derivatives=derivatives)
        prob.setup()
        results[derivatives] = fa.run_problem(prob)
    fd, exact = results["fd-partials"], results["exact"]
    assert fd.success and exact.success
    assert abs(exact.weight_N - fd.weight_N) <= 1e-3 * fd.weight_N
    assert exact.weight_N <= fd.weight_N * (1 + 1e-5)
    assert exact.iterations <= 1.15 * fd.iterations
    assert exact.constraint_min >= -1e-6
