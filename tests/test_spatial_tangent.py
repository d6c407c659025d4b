"""The spatial kernel's forward lanes tangent (om_flexarm.model.spatial.kernel_tangent), each against an
independent number: the compiled equations of motion run in complex arithmetic on complex-step invariants (the
complex-step kernel), and central differences of the whole simulation, on a short motion of both examples."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.model.sensitivity import COMPLEX_STEP
from om_flexarm.model.spatial import kernel, kernel_tangent
from om_flexarm.model.spatial.dynamics import SpatialDynamics
from om_flexarm.model.spatial.sensitivity import _stepped_dynamics, lane_invariants, simulate_with_sensitivities
from om_flexarm.model.spatial.simulate import simulate

pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

EXAMPLES = ["scara_pick", "articulated_3dof"]
CLAMPED = ['links.*.basis="clamped-free"']


def _relative(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _short_case(repo_root, name, *overrides):
    """The example with the clamped-free basis and a sixth of its motion (the same move, faster), 41 samples."""
    full = fa.load_case(repo_root / "cases" / f"{name}.toml")
    case = fa.load_case(repo_root / "cases" / f"{name}.toml",
                        [*CLAMPED, f"trajectory.duration_s={full.trajectory.duration_s / 6}", *overrides])
    return dataclasses.replace(case, simulation=dataclasses.replace(case.simulation, n_time_points=41))


def _design(case):
    return case.initial_diameters_m * np.linspace(1.15, 0.9, case.n_design_variables)


@pytest.mark.parametrize("stiffening", [False, True])
@pytest.mark.parametrize("name", EXAMPLES)
def test_eom_tangent_matches_the_complex_step_eom(repo_root, name, stiffening):
    """M, f and their derivatives along every design direction (and a random direction of the modal state) at a
    random state against the compiled eom in complex arithmetic on ``invariants + i h d invariants``, 1e-11; so
    is the residual tangent's ``d(M y_dot - f)`` at random accelerations (the rk4 and esdirk4 rates' lanes)."""
    case = _short_case(repo_root, name, f"model.geometric_stiffening={str(stiffening).lower()}")
    d = _design(case)
    arm = case.arm(d)
    dyn = SpatialDynamics(arm)
    h = COMPLEX_STEP
    stepped = [_stepped_dynamics(dyn, arm, t, h)[0] for t in case.section_tangents(d)]
    real = kernel.pack(dyn)
    dmodel = lane_invariants(real, stepped, h)
    P, N, nm, n = len(stepped), dyn.n_links, dyn.n_modes, dyn.n
    rng = np.random.default_rng(7)
    th, thd = rng.normal(size=N), 3.0 * rng.normal(size=N)
    eta, etad = 1e-3 * rng.normal(size=nm), 0.1 * rng.normal(size=nm)
    deta, detad = 1e-3 * rng.normal(size=(nm, P)), 0.1 * rng.normal(size=(nm, P))
    work = kernel.workspace(real, n)
    tw = kernel_tangent.tangent_work(real, n, P)
    kernel_tangent.eom_tangent(real, dmodel, work, tw, th, eta, deta, thd, etad, detad)
    plain = kernel.workspace(real, n)
    kernel.eom(real, plain, th, eta, thd, etad)
    assert _relative(work.M, plain.M) < 1e-13 and _relative(work.f, plain.f) < 1e-13
    acc = np.concatenate([rng.normal(size=N), 10.0 * rng.normal(size=nm)])
    tw.acc[:] = acc
    kernel_tangent.residual_tangent(real, dmodel, work, tw, th, eta, deta, thd, etad, detad)
    for j, s in enumerate(stepped):
        packed = kernel.pack(s)
        cs = kernel.workspace(packed, n)
        kernel.eom(packed, cs, th, eta + 1j * h * deta[:, j], thd, etad + 1j * h * detad[:, j])
        assert _relative(tw.dM[:, :, j], cs.M.imag / h) < 1e-11
        assert _relative(tw.df[:, j], cs.f.imag / h) < 1e-11
        # the residual's lanes, formed without dM: d(M y_dot - f) at the fixed accelerations y_dot
        assert _relative(tw.dr[:, j], (cs.M @ acc - cs.f).imag / h) < 1e-11


@pytest.fixture(scope="module", params=EXAMPLES)
def derivatives(request, repo_root):
    """(case, design, response, lanes sensitivities, complex-step sensitivities) of a short motion."""
    case = _short_case(repo_root, request.param)
    d = _design(case)
    arm, motion, options = case.arm(d), case.make_trajectory(), case.spatial_options
    dyn = SpatialDynamics(arm)
    response = simulate(dyn, motion, options)
    tangents = case.section_tangents(d)
    _, lanes = simulate_with_sensitivities(arm, motion, tangents, options, response=response, dynamics=dyn)
    _, cs = simulate_with_sensitivities(arm, motion, tangents, options, response=response, dynamics=dyn,
                                        method="complex")
    return case, d, response, lanes, cs


def test_lanes_match_the_complex_step_kernel(derivatives):
    """The rk4 tangent's modal states, joint torques and nodal displacements (static initial deflection
    included) against the compiled kernel run once per direction in complex arithmetic, 1e-11."""
    _, _, _, lanes, cs = derivatives
    assert np.max(np.abs(cs.eta)) > 0.0
    for j in range(cs.eta.shape[-1]):
        assert _relative(lanes.eta[..., j], cs.eta[..., j]) < 1e-11
        assert _relative(lanes.torques_Nm[..., j], cs.torques_Nm[..., j]) < 1e-11
        assert _relative(lanes.nodal_displacements[..., j], cs.nodal_displacements[..., j]) < 1e-11
    for a, b in zip(lanes.frequencies_hz, cs.frequencies_hz):
        np.testing.assert_array_equal(a, b)


def _stacked(response):
    return np.concatenate([d.reshape(len(response.t_s), -1) for d in response.nodal_displacements], axis=1)


def test_lanes_match_central_differences(derivatives):
    """The lanes' nodal displacements and joint torques against central differences of the whole simulation
    (step 1e-6 relative) in the first and last design variables, 1e-5 relative."""
    case, d, _, lanes, _ = derivatives
    motion, options = case.make_trajectory(), case.spatial_options
    for j in (0, d.size - 1):
        step = 1e-6 * d[j]
        up, down = d.copy(), d.copy()
        up[j] += step
        down[j] -= step
        rp, rm = simulate(case.arm(up), motion, options), simulate(case.arm(down), motion, options)
        assert _relative(lanes.nodal_displacements[:, :, j], (_stacked(rp) - _stacked(rm)) / (2 * step)) < 1e-5
        assert _relative(lanes.torques_Nm[:, :, j], (rp.torques_Nm - rm.torques_Nm) / (2 * step)) < 1e-5


def test_an_unknown_method_is_refused_in_one_line(derivatives):
    case, d, response, _, _ = derivatives
    with pytest.raises(ValueError, match="method: expected 'lanes' or 'complex', got 'adjoint'"):
        simulate_with_sensitivities(case.arm(d), case.make_trajectory(), case.section_tangents(d),
                                    case.spatial_options, response=response, method="adjoint")



@pytest.mark.parametrize("integrator", ["esdirk4", "trapezoidal"])
def test_implicit_integrator_lanes_match_the_complex_step_kernel(repo_root, integrator):
    """The planar trapezoidal and esdirk4 tangents compiled on the spatial equations
    (:func:`~om_flexarm.model.spatial.kernel_tangent.dirk_tangent`, ``trapezoidal_tangent``), Newton iterations
    differentiated, against the complex-step kernel on the same integrator (SCARA, short motion), 1e-11."""
    case = _short_case(repo_root, "scara_pick", f"simulation.integrator={integrator}", "simulation.max_step_s=5e-4")
    d = _design(case)
    arm, motion, options = case.arm(d), case.make_trajectory(), case.spatial_options
    dyn = SpatialDynamics(arm)
    response = simulate(dyn, motion, options)
    tangents = case.section_tangents(d)
    _, lanes = simulate_with_sensitivities(arm, motion, tangents, options, response=response, dynamics=dyn)
    _, cs = simulate_with_sensitivities(arm, motion, tangents, options, response=response, dynamics=dyn,
                                        method="complex")
    assert np.max(np.abs(cs.eta)) > 0.0
    for j in range(d.size):
        assert _relative(lanes.eta[..., j], cs.eta[..., j]) < 1e-11
        assert _relative(lanes.torques_Nm[..., j], cs.torques_Nm[..., j]) < 1e-11


def _assert_exact_totals(case):
    from openmdao.utils.assert_utils import assert_check_totals
    prob = fa.build_problem(case, "ks", derivatives="exact")
    prob.setup()
    prob.run_model()
    data = prob.check_totals(method="fd", form="central", step=1e-6, step_calc="rel_element", out_stream=None)
    assert_check_totals(data, atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize("integrator", ["esdirk4", "trapezoidal"])
def test_implicit_integrator_exact_totals_of_the_scara_problem(repo_root, integrator):
    """assert_check_totals of the SCARA design problem (KS, a third of the motion, 41 samples) on the implicit
    integrators at 0.5 ms, which the case layer offers for exact derivatives: the lanes' totals against central
    differences of the whole model."""
    full = fa.load_case(repo_root / "cases" / "scara_pick.toml")
    case = fa.load_case(repo_root / "cases" / "scara_pick.toml",
                        [*CLAMPED, f"trajectory.duration_s={full.trajectory.duration_s / 3}",
                         f"simulation.integrator={integrator}", "simulation.max_step_s=5e-4"])
    assert case.kind.exact_derivatives_refusal(case) == ""
    _assert_exact_totals(dataclasses.replace(case, simulation=dataclasses.replace(case.simulation,
                                                                                  n_time_points=41)))



@pytest.mark.slow
def test_six_axis_exact_totals(repo_root):
    """assert_check_totals of cases/six_axis_pick.toml (its esdirk4 at 2.5 ms, its basis) on a quarter of its
    motion, 33 samples (slow: 8.5 s here, above the default suite's 5 s a test)."""
    path = repo_root / "cases" / "six_axis_pick.toml"
    full = fa.load_case(path)
    case = fa.load_case(path, [f"trajectory.duration_s={full.trajectory.duration_s / 4}"])
    assert case.simulation.integrator == "esdirk4"
    _assert_exact_totals(dataclasses.replace(case, simulation=dataclasses.replace(case.simulation,
                                                                                  n_time_points=33)))
