"""The compiled kernel against the numpy reference equations of motion (same model, two codes)."""
from pathlib import Path

import numpy as np
import pytest

from om_flexarm.model.spatial import arm as sa
from om_flexarm.model.spatial import kernel
from om_flexarm.model.spatial import sections as ss
from om_flexarm.model.spatial.dynamics import SpatialDynamics, axis_rotation
from om_flexarm.model.spatial.simulate import JointFunctions, SimulationOptions, simulate

pytestmark = pytest.mark.skipif(not kernel.available(), reason="numba not installed")


def _unit(v):
    return np.asarray(v, float) / np.linalg.norm(v)


def spatial_arm(stiffening=False):
    E, G = 5.0e9, 2.0e9
    tip1 = sa.TipBody(0.4, np.diag([1e-3, 2e-3, 1.5e-3]), [0.01, -0.02, 0.015])
    tip2 = sa.TipBody(0.3, [[2e-3, 1e-4, 0.0], [1e-4, 1e-3, 2e-4], [0.0, 2e-4, 1.5e-3]], [0.02, 0.01, -0.01])
    l1 = sa.Link(0.5, (ss.CircularTube(0.03), ss.CircularTube(0.025)), E, G, 2700.0, tip1, 2, 1, 1, 1)
    l2 = sa.Link(0.4, (ss.RectangularTube(0.02, 0.03, 0.002),) * 3, E, G, 2700.0, tip2, 1, 2, 0, 1)
    l3 = sa.Link(0.3, (ss.CircularTube(0.02),) * 2, E, G, 2700.0, sa.TipBody(0.2), 1, 1, 1, 0)
    joints = (sa.Joint([0, 0, 1]), sa.Joint(_unit([0, 1, 0.3]), [0.01, 0.0, 0.02],
                                               axis_rotation(_unit([1, 1, 0]), 0.3)),
              sa.Joint([0, 1, 0]))
    return sa.Arm((l1, l2, l3), joints, base_position_m=[0.1, 0.2, 0.3],
                  base_rotation=axis_rotation(_unit([0.2, 0.5, 1.0]), 0.7), gravity_m_s2=[0.0, 0.0, -9.81],
                  geometric_stiffening=stiffening, rayleigh_alpha_1_s=0.5, rayleigh_beta_s=1e-5)


@pytest.mark.parametrize("stiffening", [False, True])
def test_mass_and_forces_match_the_reference(stiffening):
    dyn = SpatialDynamics(spatial_arm(stiffening))
    model = kernel.pack(dyn)
    work = kernel.workspace(model, dyn.n)
    work.scratch[:] = np.nan                                                    # scratch: must be written first
    rng = np.random.default_rng(7)
    for _ in range(3):
        th, thd = rng.normal(size=3), 2 * rng.normal(size=3)
        q, qd = 1e-2 * rng.normal(size=dyn.n_modes), rng.normal(size=dyn.n_modes)
        M0, f0 = dyn.mass_and_forces(th, q, thd, qd)
        kernel.eom(model, work, th, q, thd, qd)
        M1, f1 = work.M, work.f
        assert np.max(np.abs(M1 - M0)) <= 1e-13 * np.max(np.abs(M0))
        assert np.max(np.abs(f1 - f0)) <= 1e-13 * np.max(np.abs(f0))
        thdd = rng.normal(size=3)
        out = np.empty(2 * dyn.n_modes)
        tau = kernel.prescribed_rates(model, work, np.concatenate([q, qd]), th, thd, thdd, out)
        qdd, tau0 = dyn.accelerations_prescribed(th, thd, thdd, q, qd)
        assert np.allclose(out[dyn.n_modes:], qdd, rtol=1e-10, atol=1e-10 * np.abs(qdd).max())
        assert np.allclose(tau, tau0, rtol=1e-10, atol=1e-10 * np.abs(tau0).max())


def test_compiled_and_numpy_simulations_agree():
    arm = spatial_arm()
    motion = JointFunctions(lambda t: np.stack([0.3 * np.sin(5 * np.asarray(t)), 0.2 + 0 * np.asarray(t),
                                                 -0.4 * np.asarray(t)], -1),
                            lambda t: np.stack([1.5 * np.cos(5 * np.asarray(t)), 0 * np.asarray(t),
                                                -0.4 + 0 * np.asarray(t)], -1),
                            lambda t: np.stack([-7.5 * np.sin(5 * np.asarray(t)), 0 * np.asarray(t),
                                                0 * np.asarray(t)], -1), 0.02)
    for driving in ("prescribed", "torque"):
        opts = SimulationOptions(n_time_points=5, driving=driving, max_step_s=1e-4)
        a = simulate(arm, motion, opts)
        b = simulate(arm, motion, SimulationOptions(n_time_points=5, driving=driving, max_step_s=1e-4, kernel="numpy"))
        assert np.max(np.abs(a.deviation_m - b.deviation_m)) <= 1e-9 * np.max(b.deviation_m)
        assert np.allclose(a.torques_Nm, b.torques_Nm, rtol=1e-9, atol=1e-9 * np.abs(b.torques_Nm).max())


def test_the_torque_series_is_the_prescribed_torques_at_every_state():
    """The joint torques along a prescribed-motion solution (a Python loop over the compiled prescribed rates,
    so that no compiled loop links the equations of motion once more) against the numpy reference's inverse
    dynamics at each state."""
    dyn = SpatialDynamics(spatial_arm())
    model = kernel.pack(dyn)
    work = kernel.workspace(model, dyn.n)
    rng = np.random.default_rng(11)
    n_s, nm = 4, dyn.n_modes
    states = np.concatenate([1e-2 * rng.normal(size=(n_s, nm)), rng.normal(size=(n_s, nm))], axis=1)
    TH, THD, THDD = (rng.normal(size=(n_s, 3)) for _ in range(3))
    tau = kernel.prescribed_torque_series(model, work, states, TH, THD, THDD)
    assert tau.shape == (n_s, 3)
    for s in range(n_s):
        _, tau0 = dyn.accelerations_prescribed(TH[s], THD[s], THDD[s], states[s, :nm], states[s, nm:])
        assert np.allclose(tau[s], tau0, rtol=1e-10, atol=1e-10 * np.abs(tau0).max())


@pytest.fixture(scope="module")
def shipped_dynamics():
    from om_flexarm import load_case
    root = Path(__file__).resolve().parents[1] / "cases"
    out = {}
    for name in ("scara_pick", "articulated_3dof", "six_axis_pick"):
        case = load_case(root / f"{name}.toml")
        out[name] = case.kind.dynamics(case)
    return out


@pytest.mark.parametrize("name", ["scara_pick", "articulated_3dof", "six_axis_pick"])
def test_the_shipped_arms_mass_and_forces_match_the_reference(shipped_dynamics, name):
    """The compiled equations (active columns, upper triangle mirrored, NN on its support) against the numpy
    reference on the shipped arms: 2, 3 and 6 links with tip bodies, static-corrected modes of every family (so
    NN's support is a strict subset of its entries), rigid links in the six-axis arm."""
    dyn = shipped_dynamics[name]
    model = kernel.pack(dyn)
    mk = model.n_modes.max()
    assert (model.n_moving[model.n_modes > 0] < mk).all()            # the sparse contraction is exercised
    work = kernel.workspace(model, dyn.n)
    work.scratch[:] = np.nan
    rng = np.random.default_rng(3)
    N, nm = dyn.n_links, dyn.n_modes
    for _ in range(2):
        th, thd = rng.normal(size=N), 2.0 * rng.normal(size=N)
        q, qd = 1e-3 * rng.normal(size=nm), 0.1 * rng.normal(size=nm)
        M0, f0 = dyn.mass_and_forces(th, q, thd, qd)
        work.M[:] = np.nan
        kernel.eom(model, work, th, q, thd, qd)
        assert np.max(np.abs(work.M - M0)) <= 1e-12 * np.max(np.abs(M0))
        assert np.max(np.abs(work.f - f0)) <= 1e-12 * np.max(np.abs(f0))
