"""The compiled kernel computes the same equations as the numpy reference, and rk4 is accurate and smooth.

Independent numbers here: the numpy implementation in om_flexarm.dynamics (a different code path for the
same equations), SciPy's DOP853 at tight tolerance (a different integrator), and central differences at
two step sizes (noise would make them disagree).
"""
import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.model import integration, integrators, kernel, kernel_implicit
from om_flexarm.model.arm import Arm, Link
from om_flexarm.model.dynamics import ArmDynamics
from om_flexarm.model.invariants import LinkInvariants
from om_flexarm.model.sections import Tube
from om_flexarm.model.integration import SimulationOptions, simulate_arm
from om_flexarm.model.trajectory import JointCycloidal



@pytest.fixture(scope="module")
def MCC_M(mcc_design):
    return mcc_design.diameters_m


RK4 = ('simulation.integrator="rk4"', "simulation.max_step_s=1e-4")


@pytest.fixture(scope="module")
def case_of(case_with):
    """The horizontal reading with rk4 at 0.1 ms (the integrator these tests are about), and overrides."""
    return lambda *overrides: case_with(*RK4, *overrides, reading="horizontal")


def three_link_arm(**kw):
    tube = Tube(0.1)
    links = (Link(0.5, 4, 72e9, 2700, tube.properties([0.05, 0.05, 0.045, 0.045]), 2.0, 0.01, 3, 1),
             Link(0.4, 2, 72e9, 2700, tube.properties([0.04, 0.04]), 1.5, 0.0, 2, 0),
             Link(0.3, 3, 72e9, 2700, tube.properties([0.03, 0.03, 0.025]), 1.0, 0.002, 4, 2, True))
    return Arm(links, **kw)


@pytest.mark.parametrize("options", [dict(), dict(gravity_m_s2=(0.5, -9.81), geometric_stiffening=True,
                                                  rayleigh_alpha_1_s=0.3, rayleigh_beta_s=1e-4)])
def test_compiled_eom_equals_numpy_reference(options):
    dyn = ArmDynamics(three_link_arm(**options))
    arm = kernel.pack(dyn)
    rng = np.random.default_rng(1)
    work = kernel.workspace(arm, dyn.n)
    for _ in range(5):
        th, thd = rng.normal(size=3), rng.normal(size=3) * 3
        q, qd = rng.normal(size=dyn.n_modes) * 0.03, rng.normal(size=dyn.n_modes)
        M_ref, f_ref = dyn.mass_and_forces(th, q, thd, qd)
        kernel.eom(arm, th, q, thd, qd, work)
        M, f = work.M, work.f
        assert np.allclose(M, M_ref, rtol=1e-13, atol=1e-13 * np.abs(M_ref).max())
        assert np.allclose(f, f_ref, rtol=1e-12, atol=1e-12 * np.abs(f_ref).max())
        assert np.all(np.linalg.eigvalsh(M) > 0.0)


def test_packed_invariants_are_the_link_invariants_by_name():
    # the kernel's structure holds each link's LinkInvariants under the same names, zero-padded
    dyn = ArmDynamics(three_link_arm(gravity_m_s2=(0.5, -9.81)))
    arm = kernel.pack(dyn)
    layout = {"n_modes", "eta_start", "gravity"}
    assert set(kernel.ArmInvariants._fields) - layout <= set(LinkInvariants.__dataclass_fields__)
    for k, (inv, sl) in enumerate(zip(dyn.links, dyn.eta_slices)):
        assert arm.n_modes[k] == inv.n_modes and arm.eta_start[k] == sl.start
        for name in set(kernel.ArmInvariants._fields) - layout:
            value = np.asarray(getattr(inv, name))
            assert np.array_equal(getattr(arm, name)[k][tuple(slice(0, s) for s in value.shape)], value), name
    assert np.array_equal(arm.gravity, dyn.gravity)


@pytest.mark.parametrize("driving", ["prescribed", "torque"])
def test_compiled_simulation_equals_numpy_path(driving):
    arm = three_link_arm(gravity_m_s2=(0.0, -9.81))
    traj = JointCycloidal((0.3, 0.8, -0.5), (1.0, -0.2, 0.4), 0.05)
    opts = dict(n_time_points=6, driving=driving, max_step_s=2.5e-5)
    fast = simulate_arm(arm, traj, SimulationOptions(**opts))
    slow = simulate_arm(arm, traj, SimulationOptions(kernel="numpy", **opts))
    assert fast.rhs_evaluations == slow.rhs_evaluations
    assert np.max(np.abs(fast.eta - slow.eta)) <= 1e-12 * np.max(np.abs(slow.eta))
    assert np.max(np.abs(fast.theta_rad - slow.theta_rad)) <= 1e-12
    for a, b in ((fast.torques_Nm, slow.torques_Nm), (fast.stress_Pa, slow.stress_Pa)):
        assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(b))


def test_rk4_matches_an_independent_integrator(case_of, MCC_M):
    # DOP853 at rtol 1e-12 is an adaptive 8th-order method: a different discretisation of the same ODE
    case = case_of("simulation.n_time_points=101")
    reference = case_of("simulation.n_time_points=101", 'simulation.integrator="DOP853"',
                        "simulation.rtol=1e-12", "simulation.atol=1e-14")
    a, b = fa.simulate(case, MCC_M), fa.simulate(reference, MCC_M)
    assert np.max(np.abs(a.deviation_m - b.deviation_m)) < 1e-6 * b.max_deviation_m
    # the axial modes (2.5-2.7 kHz, omega h ~ 1.7) carry rk4's largest error, into the axial stress
    assert np.max(np.abs(a.stress_Pa - b.stress_Pa)) < 1e-5 * b.max_abs_stress_Pa


def test_fd_derivative_of_max_deviation_is_smooth(case_of):
    # issue 2, item 7: the FD derivative of the maximum deviation w.r.t. D21 changes by less than 1e-3
    # (relative) when the relative step goes from 1e-4 to 1e-6.  Central differences, so that the
    # truncation error (not noise) is second order; forward differences are reported in docs/verification.md.
    # (esdirk4: tests/test_kernel_implicit.py)
    case = case_of()
    d0 = case.initial_diameters_m

    def derivative(rel):
        up, down = d0.copy(), d0.copy()
        up[2] *= 1 + rel
        down[2] *= 1 - rel
        return (fa.simulate(case, up).max_deviation_m - fa.simulate(case, down).max_deviation_m) / (2 * rel * d0[2])

    coarse, fine = derivative(1e-4), derivative(1e-6)
    assert abs(fine / coarse - 1.0) < 1e-3


def test_unstable_rk4_step_is_refined_for_that_design(case_of):
    # a step far above the stability limit of the 2.2 kHz axial modes: the design gets the stable step
    coarse = fa.simulate(case_of("simulation.max_step_s=1e-3"))
    reference = fa.simulate(case_of())
    assert 8000 < coarse.rhs_evaluations < reference.rhs_evaluations
    assert coarse.max_deviation_m == pytest.approx(reference.max_deviation_m, rel=1e-6)


def test_trapezoidal_is_second_order_and_stable_beyond_rk4s_step(case_of, MCC_M):
    # reference: rk4 at a quarter of the default step (rk4 itself agrees with DOP853 to 1e-8, above)
    base = ["simulation.n_time_points=101"]
    ref = fa.simulate(case_of(*base, "simulation.max_step_s=2.5e-5"), MCC_M)
    errors = []
    for h in (5e-4, 2.5e-4, 1.25e-4):
        r = fa.simulate(case_of(*base, 'simulation.integrator="trapezoidal"', f"simulation.max_step_s={h}"), MCC_M)
        errors.append(np.max(np.abs(r.deviation_m - ref.deviation_m)) / ref.max_deviation_m)
    assert errors[0] < 1e-2
    # halving the step divides the error by about four
    for coarse, fine in zip(errors, errors[1:]):
        assert 3.5 < coarse / fine < 4.5
    # 1.25 ms steps, 12 x the rk4 stability limit set by the 2.2-2.7 kHz axial modes: bounded and within 1 %
    r = fa.simulate(case_of(*base, 'simulation.integrator="trapezoidal"', "simulation.max_step_s=1.25e-3"), MCC_M)
    assert abs(r.max_deviation_m / ref.max_deviation_m - 1.0) < 1e-2


@pytest.mark.parametrize("integrator", ["rk4", "trapezoidal", "esdirk4"])
@pytest.mark.parametrize("driving", ["prescribed", "torque"])
def test_chunked_drive_gives_the_same_numbers(integrator, driving, monkeypatch, case_with):
    """A long run is integrated in chunks of output intervals (the drive held for one chunk at a time): the
    same steps, so the same numbers to the bit as one chunk."""
    case = case_with(f'simulation.integrator="{integrator}"', f'simulation.driving="{driving}"',
                     "simulation.n_time_points=41", "simulation.max_step_s=1e-4")
    whole = fa.simulate(case)
    monkeypatch.setattr(integration, "DRIVE_CHUNK_SAMPLES", 700)     # several chunks of a few output intervals
    chunked = fa.simulate(case)
    for name in ("theta_rad", "eta", "eta_dot", "deviation_m", "stress_Pa", "torques_Nm"):
        np.testing.assert_array_equal(getattr(chunked, name), getattr(whole, name), err_msg=name)


@pytest.mark.parametrize("integrator", ["rk4", "trapezoidal", "esdirk4"])
def test_the_planar_equations_run_on_the_shared_integrators(integrator, monkeypatch, case_with):
    """Issue 21: the equations (model/kernel.py) and the integrators (model/integrators.py) a module each.  The
    planar kernel modules hold no integrator of their own, and a planar simulation calls the shared one with
    the planar invariants and their workspace (kernel.integrator_workspace), both drivings."""
    for module in (kernel, kernel_implicit):
        assert not any(hasattr(module, name) for name in ("rk4", "trapezoidal", "dirk")), module.__name__
    name = "dirk" if integrator == "esdirk4" else integrator
    specialised, seen = integrators.specialised, []

    def spying(asked, model):           # the shared integrator compiled for the planar kind (its equations inlined)
        shared = specialised(asked, model)
        assert asked == name and shared.py_func.__code__ is getattr(integrators, name).py_func.__code__

        def spy(model, work, drive, prescribed, *rest):
            seen.append((type(model), type(work), prescribed, work.M.shape))
            return shared(model, work, drive, prescribed, *rest)
        return spy

    monkeypatch.setattr(integrators, "specialised", spying)
    for driving in ("prescribed", "torque"):
        case = case_with(f'simulation.integrator="{integrator}"', f'simulation.driving="{driving}"',
                         "simulation.n_time_points=11", "simulation.max_step_s=1e-4")
        r = fa.simulate(case)
        assert np.all(np.isfinite(r.deviation_m))
    n = 2 + r.eta.shape[1]           # generalised speeds: the joints and the modes
    assert {s[:3] for s in seen} == {(kernel.ArmInvariants, kernel.Workspace, True),
                                     (kernel.ArmInvariants, kernel.Workspace, False)}
    assert {s[3] for s in seen} == {(n, n)}
