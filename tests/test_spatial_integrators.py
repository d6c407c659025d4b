"""The spatial core on the integrators shared with the planar one (om_flexarm.model.integrators): esdirk4 and the
trapezoidal rule against rk4 at a small step (a different scheme and step), on both spatial examples."""
from pathlib import Path

import numpy as np
import pytest

from om_flexarm import load_case, simulate
from om_flexarm.case import CaseError
from om_flexarm.model import integrators
from om_flexarm.model.spatial import kernel
from om_flexarm.model.spatial.simulate import SimulationOptions

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.skipif(not kernel.available(), reason="numba not installed")

_REFERENCE = {}


def reference(case):
    """rk4 at 25 us, a quarter of the spatial default step."""
    if case not in _REFERENCE:
        _REFERENCE[case] = simulate(load_case(ROOT / "cases" / case, ["simulation.integrator=rk4",
                                                                       "simulation.max_step_s=2.5e-5"]))
    return _REFERENCE[case]


def _relative(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


# the articulated arm's rk4 reference (24 000 steps of 25 us) is the longest of the default suite: under -m slow
@pytest.mark.parametrize("case", ["scara_pick.toml", pytest.param("articulated_3dof.toml", marks=pytest.mark.slow)])
def test_esdirk4_matches_rk4_at_a_small_step(case):
    """esdirk4 at 0.5 ms (five times rk4's default step; measured: max deviation within 1.1e-5 (SCARA) and
    4e-7 (articulated) of rk4's, histories within 2.1e-5, torques within 1.5e-4; at 2.5 ms the SCARA's max
    deviation is off by 2.9e-4 and its torques by 1.1e-2: its first bending modes, 84 and 116 Hz, get five
    steps a period)."""
    r = simulate(load_case(ROOT / "cases" / case, ["simulation.integrator=esdirk4", "simulation.max_step_s=5e-4"]))
    ref = reference(case)
    assert np.array_equal(r.t_s, ref.t_s)
    assert abs(r.deviation_m.max() - ref.deviation_m.max()) <= 3e-4 * ref.deviation_m.max()
    assert _relative(r.deviation_m, ref.deviation_m) <= 3e-4
    assert _relative(r.torques_Nm, ref.torques_Nm) <= 3e-4
    # fewer right-hand sides than rk4 at its default step
    assert 2 * r.rhs_evaluations < simulate(load_case(ROOT / "cases" / case)).rhs_evaluations


def test_the_trapezoidal_rule_approaches_rk4_as_its_step_shrinks():
    """The trapezoidal rule (2nd order, no numerical damping) at 0.5 and 0.25 ms: its deviation history within
    3e-3 of rk4's at the smaller step (measured 2.3e-3; 4.5e-3 at the larger)."""
    ref = reference("scara_pick.toml")
    runs = [simulate(load_case(ROOT / "cases/scara_pick.toml", ["simulation.integrator=trapezoidal",
                                                                f"simulation.max_step_s={h}"])) for h in (5e-4, 2.5e-4)]
    errors = [_relative(r.deviation_m, ref.deviation_m) for r in runs]
    assert errors[1] <= 3e-3
    assert errors[1] <= 0.7 * errors[0]
    assert abs(runs[1].deviation_m.max() - ref.deviation_m.max()) <= 1e-3 * ref.deviation_m.max()


def test_esdirk4_with_free_joints_matches_rk4():
    # the clamped-free basis: with the static-corrected one (issue 22's default; its Ritz frequencies near 10 kHz
    # put rk4 at 2.5e-5 s past its stability limit with the joints free) the reference needs 1e-5 s and 2.5x the time
    case, basis = "scara_pick.toml", 'links.*.basis="clamped-free"'
    r = simulate(load_case(ROOT / "cases" / case, ["simulation.integrator=esdirk4", "simulation.driving=torque",
                                                   "simulation.max_step_s=5e-4", basis]))
    ref = simulate(load_case(ROOT / "cases" / case, ["simulation.driving=torque", "simulation.max_step_s=2.5e-5",
                                                     basis]))
    assert _relative(r.deviation_m, ref.deviation_m) <= 3e-4
    assert _relative(r.theta_rad, ref.theta_rad) <= 1e-6


def test_one_integrator_serves_both_kinds():
    """The same compiled rk4 takes the planar and the spatial invariants (resolved by their type), and the planar
    arm with its joint drives (om_flexarm.model.kernel_joints, issue 24) and the spatial one's
    (om_flexarm.model.spatial.kernel_joints)."""
    from om_flexarm.model import kernel as planar
    from om_flexarm.model.kernel_joints import DrivenArm
    from om_flexarm.model.spatial.kernel_joints import SpatialDrivenArm
    assert integrators.rk4.py_func.__module__ == "om_flexarm.model.integrators"
    assert set(integrators._EQUATIONS) == {planar.ArmInvariants, kernel.SpatialInvariants, DrivenArm,
                                           SpatialDrivenArm}


def test_a_spatial_case_without_an_integrator_gets_esdirk4_at_its_validated_step(tmp_path):
    """No [simulation] integrator: esdirk4 at 0.5 ms (the step of test_esdirk4_matches_rk4_at_a_small_step);
    named without a step: esdirk4 the same, the trapezoidal rule the schema's 2.5 ms, rk4 and SciPy's 0.1 ms; a
    named step is kept; the shipped cases keep what they name."""
    text = (ROOT / "cases/scara_pick.toml").read_text()
    assert 'integrator = "rk4"\nmax_step_s = 1.0e-4\n' in text

    def loaded(lines):
        (tmp_path / "scara.toml").write_text(text.replace('integrator = "rk4"\nmax_step_s = 1.0e-4\n', lines))
        sim = load_case(tmp_path / "scara.toml").simulation
        return sim.integrator, sim.max_step_s

    assert loaded("") == ("esdirk4", 5e-4)
    assert loaded("max_step_s = 2.0e-4\n") == ("esdirk4", 2e-4)
    assert loaded('integrator = "esdirk4"\n') == ("esdirk4", 5e-4)
    assert loaded('integrator = "trapezoidal"\n') == ("trapezoidal", 2.5e-3)
    assert loaded('integrator = "rk4"\n') == ("rk4", 1e-4)
    assert loaded('integrator = "LSODA"\n') == ("LSODA", 1e-4)
    assert (load_case(ROOT / "cases/scara_pick.toml").simulation.integrator,
            load_case(ROOT / "cases/scara_pick.toml").simulation.max_step_s) == ("rk4", 1e-4)


def test_an_implicit_integrator_needs_the_compiled_kernel():
    with pytest.raises(ValueError, match="simulation.integrator: 'esdirk4' runs in the compiled kernel only"):
        SimulationOptions(integrator="esdirk4", kernel="numpy")
    with pytest.raises(CaseError, match="simulation.integrator"):
        load_case(ROOT / "cases/scara_pick.toml", ["simulation.integrator=euler"])


def test_the_kernels_see_one_array_type_for_the_drive(monkeypatch):
    """The drive and the output rows the compiled kernels get are writable C-contiguous arrays, the type of the
    integrators' own state arrays: a read-only broadcast view or a strided slice would be another numba type,
    and the equations of motion would compile once more for it (three times per cold run before)."""
    seen = []

    def recording(name, original=None):
        if original is None:
            original = getattr(kernel, name) if hasattr(kernel, name) else getattr(integrators, name)

        def wrapper(*args):
            seen.extend((name, a) for a in args if isinstance(a, np.ndarray))
            seen.extend((name, a) for a in args if isinstance(a, integrators.Drive) for a in a)
            return original(*args)
        return wrapper

    from om_flexarm.model.spatial import simulate as spatial_simulate
    specialised = integrators.specialised
    monkeypatch.setattr(spatial_simulate.integrators, "specialised",
                        lambda name, model: recording(name, specialised(name, model)))
    monkeypatch.setattr(spatial_simulate._kernel, "prescribed_torque_series", recording("prescribed_torque_series"))
    simulate(load_case(ROOT / "cases/two_link_deploy_spatial.toml", ["simulation.n_time_points=11",
                                                                       "trajectory.duration_s=0.05"]))
    assert {name for name, _ in seen} == {"rk4", "prescribed_torque_series"}
    for name, a in seen:
        assert a.flags.c_contiguous and a.flags.writeable, name


def test_a_prescribed_rk4_run_compiles_the_equations_into_one_integrator_only():
    """What a first spatial simulation compiles (its cold start, issue 21): rk4 for the spatial invariants alone,
    with the equations typed inside it (not the generic rk4, whose overloads are compiled levels of their own),
    and the joint torques afterwards through the equations' own compiled code (no prescribed_rates compiled on
    its own, which would link the equations once more); each of them for one signature."""
    watched = (integrators.rk4, kernel.prescribed_rates, kernel.eom, kernel._prescribed_tail)
    before = {f: set(f.signatures) for f in watched}
    r = simulate(load_case(ROOT / "cases/two_link_deploy_spatial.toml", ["simulation.n_time_points=11",
                                                                           "trajectory.duration_s=0.05"]))
    assert np.all(np.isfinite(r.torques_Nm)) and np.any(r.torques_Nm != 0.0)
    added = {f.py_func.__name__: set(f.signatures) - before[f] for f in watched}
    assert added["rk4"] == set() and added["prescribed_rates"] == set()
    assert len(added["eom"]) <= 1 and len(added["_prescribed_tail"]) <= 1
    rk4 = integrators._SPECIALISED[(kernel.SpatialInvariants, "rk4")]
    assert rk4 is not integrators.rk4 and len(rk4.signatures) == 1
