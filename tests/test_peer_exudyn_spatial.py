"""The spatial peer (benchmarks/peer_exudyn_spatial.py, issue 12): both spatial examples at their optima simulated
with Exudyn's geometrically exact 3-D beams at a coarse level (8 elements per link, two steps per output interval),
against om_flexarm at the case files' own setting.  The independent number is Exudyn's: a different
discretisation (two-node shear-deformable beams, nonlinear strains, joints as constraints, implicit integration).
The full convergence study is the script itself (docs/spatial.md).  Needs the optional ``bench`` extra."""
from __future__ import annotations

import importlib.util
import warnings

import numpy as np
import pytest

from conftest import ROOT

pytestmark = pytest.mark.slow
pytest.importorskip("exudyn", reason="exudyn (the optional bench extra, pip install -e .[bench]) is not installed")


def _peer():
    spec = importlib.util.spec_from_file_location("peer_exudyn_spatial", ROOT / "benchmarks" / "peer_exudyn_spatial.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("example", ["scara", "articulated"])
def test_exudyn_agrees_within_two_percent(example):
    import om_flexarm as of
    peer = _peer()
    ex = peer.EXAMPLES[example]
    case = of.load_case(ex["case"])
    ours = of.simulate(case, ex["design_m"])
    # the peer's own rigid forward kinematics is the rigid path of om_flexarm's deviation
    np.testing.assert_allclose(peer.rigid_end_effector(case, ours.theta_rad), ours.rigid_end_effector_m, rtol=0,
                               atol=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        t, r_e, r_static, _, _ = peer.build_and_solve(case, ex["design_m"], 8, 2 * (case.simulation.n_time_points - 1))
    np.testing.assert_allclose(t, ours.t_s, rtol=0, atol=1e-9)
    dev = peer.deviation(case, t, r_e)
    assert abs(dev.max() / ours.max_deviation_m - 1) < 0.02
    # the static sag under gravity at t = 0 (out of the plane, with the twist of the links)
    assert abs(dev[0] / ours.deviation_m[0] - 1) < 0.02
    # and the whole history of the end effector, not only its peak
    assert np.max(np.linalg.norm(r_e - ours.end_effector_m, axis=1)) < 0.05 * ours.max_deviation_m


def test_exudyn_beam_as_configured_against_closed_forms():
    """The peer's beam statically: tip deflection in both planes (bending plus the configured shear stiffness)
    and tip twist T L / G J, on a tilted cantilever; two-node elements converge as 1 / n^2 in bending."""
    peer = _peer()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        coarse, fine = peer.element_check(4)["rel_errors"], peer.element_check(16)["rel_errors"]
    for plane in ("force_y", "force_z"):
        assert abs(fine[plane]) < 2e-3
        assert 12.0 < coarse[plane] / fine[plane] < 20.0          # h^2: 16 for 4x the elements
    assert abs(fine["torque_x"]) < 1e-8 and abs(coarse["torque_x"]) < 1e-8
