"""The work-precision peer comparison (benchmarks/peer_work_precision.py, issue 14): the numbers behind the
matched-accuracy ratios agree.  The independent numbers are Exudyn's (geometrically exact shear-deformable 2-D
beams, joints as constraints, generalized-alpha): a different discretisation of the same arm and motion.
Needs the optional ``bench`` extra; the full study is the script itself (docs/performance.md)."""
from __future__ import annotations

import importlib.util
import warnings

import numpy as np
import pytest

from conftest import ROOT

pytestmark = pytest.mark.slow
pytest.importorskip("exudyn", reason="exudyn (the optional bench extra, pip install -e .[bench]) is not installed")


def _study():
    spec = importlib.util.spec_from_file_location("peer_work_precision", ROOT / "benchmarks" / "peer_work_precision.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def study():
    return _study()


@pytest.fixture(scope="module")
def exudyn_fine(study):
    """Exudyn, 16 elements per link, 1000 steps: 3e-4 from the study's 32-element reference (in the JSON)."""
    import om_flexarm as of
    case = of.load_case(study.CASE, study.pe.RK4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        d, _, _ = study.run_exudyn(case, 16, 1000, 0.9)
    return d


def test_both_codes_within_two_percent_of_the_fine_peer(study, exudyn_fine):
    import om_flexarm as of
    ref_max = np.linalg.norm(exudyn_fine, axis=1).max()
    # om_flexarm: the schema's default integrator at the paper's discretisation and at the full 2-element basis
    for n_el, modes, tol, tol_rms in ((2, 2, 0.02, 0.06), (2, 4, 0.005, 0.005)):
        r = of.simulate(of.load_case(study.CASE, study.ours_overrides("esdirk4", 2.5e-3, n_el, modes)))
        err = study.errors(r.end_effector_m - r.rigid_end_effector_m, exudyn_fine)
        assert err["max"] < tol, (n_el, modes, err)
        assert err["rms"] < tol_rms, (n_el, modes, err)
    # om_flexarm's full FE basis converged in the elements: 4 and 16 elements per link agree to 1e-6
    a, b = (of.simulate(of.load_case(study.CASE, study.ours_overrides("esdirk4", 2.5e-3, n, 2 * n)))
            for n in (4, 16))
    assert abs(a.max_deviation_m / b.max_deviation_m - 1) < 1e-5
    assert abs(b.max_deviation_m / ref_max - 1) < 0.002
    # Exudyn coarse (the cheapest peer setting of the 1 % level)
    case = of.load_case(study.CASE, study.pe.RK4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        d, _, _ = study.run_exudyn(case, 4, 200, 0.9)
    assert study.errors(d, exudyn_fine)["max"] < 0.02


def test_prestep_offsets_bit_identical_to_offset_user_functions(study):
    """The faster way of prescribing the joint angles (once per step) changes nothing."""
    import om_flexarm as of
    case = of.load_case(study.CASE, study.pe.RK4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        _, r1, _, _ = study.pe.build_and_solve(case, 4, 200)
        _, r2, _, _ = study.pe.build_and_solve(case, 4, 200, prestep_offsets=True)
    np.testing.assert_array_equal(r1, r2)


def test_errors_measure():
    study = _study()
    ref = np.array([[0.0, 0.0], [3e-4, 4e-4], [0.0, 1e-4]])
    err = study.errors(ref * 1.01, ref)
    assert abs(err["max"] - 0.01) < 1e-12
    assert abs(err["rms"] - 0.01 * np.sqrt((0.25 + 0.01) / 3) / 0.5) < 1e-12
