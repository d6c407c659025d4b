"""The core's general interfaces: any end-effector path, given torques, nodal displacements."""
import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.model.dynamics import ArmDynamics
from om_flexarm.model.integration import simulate_arm
from om_flexarm.model.trajectory import CartesianPath, cycloid



def test_general_path_reproduces_the_paper_line(horizontal_case):
    case = horizontal_case
    line = case.make_trajectory()

    def path(t):
        s, sd, sdd = (np.asarray(a)[..., None] for a in cycloid(t, 0.5))
        d = np.array([0.6, 0.6])
        return line.start_m + s * d, sd * d, sdd * d

    general = CartesianPath(line.lengths_m, line.initial_rad, path, 0.5)
    t = np.linspace(0.0, 0.5, 21)
    for a, b in zip(line.joint_motion(t), general.joint_motion(t)):
        assert np.allclose(a, b, atol=1e-12)
    # rigid kinematics: the forward kinematics of the inverse kinematics is the path itself
    theta = general.joint_motion(t)[0]
    l1, l2 = line.lengths_m
    tip = np.stack([l1 * np.cos(theta[:, 0]) + l2 * np.cos(theta.sum(1)),
                    l1 * np.sin(theta[:, 0]) + l2 * np.sin(theta.sum(1))], axis=1)
    assert np.allclose(tip, path(t)[0], atol=1e-12)


def test_path_must_start_at_the_initial_pose():
    with pytest.raises(ValueError, match="starts at"):
        CartesianPath((0.6, 0.6), (0.0, 0.5), lambda t: (np.zeros(np.shape(t) + (2,)),) * 3, 0.5)


def test_given_torques_equal_to_rigid_torques_reproduce_the_default(case_with):
    case = case_with('simulation.driving="torque"', "simulation.n_time_points=51", reading="horizontal")
    arm, traj = case.arm(), case.make_trajectory()
    dyn = ArmDynamics(arm)

    def rigid(t):
        th, thd, thdd = traj.joint_motion(np.atleast_1d(t))
        return np.array([dyn.rigid_torques(a, b, c) for a, b, c in zip(th, thd, thdd)]).reshape(np.shape(t) + (2,))

    default = simulate_arm(arm, traj, case.simulation)
    given = simulate_arm(arm, traj, case.simulation, torques=rigid)
    assert np.allclose(given.theta_rad, default.theta_rad, atol=1e-12)
    # zero torques: the arm is not driven; from rest without gravity it stays at its initial pose
    still = simulate_arm(arm, traj, case.simulation, torques=lambda t: np.zeros(np.shape(t) + (2,)))
    assert np.allclose(still.theta_rad, still.theta_rad[0], atol=1e-12)


def test_nodal_displacements_match_the_tip_kinematics(case_with):
    case = case_with("simulation.n_time_points=51", reading="horizontal")
    r = fa.simulate(case)
    dyn = ArmDynamics(case.arm())
    tip2 = r.nodal_displacements[1][:, -1]          # (u, v, psi) of the end effector in link-2 axes
    assert np.all(r.nodal_displacements[0][:, 0] == 0.0)   # clamped root
    assert np.allclose(tip2[:, :2], r.eta[:, 3:] @ dyn.links[1].N_tip.T, atol=1e-15)
    assert np.allclose(tip2[:, 2], r.eta[:, 3:] @ dyn.links[1].c_tip, atol=1e-15)


def test_simulate_command_json(capsys, horizontal_case_path, mcc_design):
    import json

    from om_flexarm.cli import main
    assert main(["simulate", str(horizontal_case_path), "--json", "--diameters-mm", mcc_design.diameters_mm_arg,
                 "--set", "simulation.n_time_points=51"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("weight_N", "max_deviation_m", "time_of_max_deviation_s", "max_abs_stress_Pa", "rhs_evaluations",
                "wall_s"):
        assert key in out
    # Table 1's MCC weight (g = 9.81), independent of the simulation
    assert out["weight_N"] == pytest.approx(mcc_design.weight_N, abs=5e-4)
    assert out["n_time_points"] == 51 and 0.0 <= out["time_of_max_deviation_s"] <= 0.5
    assert out["max_deviation_m"] > 0.0 and out["rhs_evaluations"] > 0


def test_settle_time_holds_the_final_pose_and_keeps_vibrating(case_with):
    case = case_with("simulation.settle_time_s=0.1", "simulation.n_time_points=61", reading="horizontal")
    r = fa.simulate(case)
    assert r.t_s[-1] == pytest.approx(0.6)
    after = r.t_s > 0.5
    # the joints hold the paper's final pose (60, -30) deg, at rest
    assert np.allclose(np.degrees(r.theta_rad[after]), [60.0, -30.0], atol=1e-9)
    assert np.allclose(r.theta_dot_rad_s[after], 0.0, atol=1e-12)
    # undamped, the residual vibration goes on after the motion stops
    assert r.deviation_m[after].max() > 1e-6
