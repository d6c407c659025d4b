"""Waypoint trajectories (issue 13): joint-space via points, Cartesian segments by numerical inverse
kinematics, their errors, and task tables.  Reference numbers are computed here from the formulas, not
from om_flexarm.waypoints."""
import math
import time

import numpy as np
import pytest
from scipy.optimize import brentq

from om_flexarm.model.trajectory import CartesianLineCycloidal, UnreachablePathError
from pathlib import Path

import om_flexarm as fa
from om_flexarm.model.integration import simulate_arm
from om_flexarm.model.waypoints import (CartesianWaypoints, JointWaypoints, KinematicsFunctions, PlanarChain,
                                        WaypointPathError)

PAPER = (Path(__file__).resolve().parent.parent / "cases" / "two_link_deploy.toml").read_text()


def case_with(trajectory_toml: str, tmp_path, name="case.toml"):
    """The paper's case with its [trajectory] table replaced by ``trajectory_toml`` (tables of TOML)."""
    head, rest = PAPER.split("[trajectory]", 1)
    tail = rest[rest.index("[model]"):]
    path = tmp_path / name
    path.write_text(head + trajectory_toml + "\n" + tail)
    return fa.load_case(path)

L = (0.6, 0.6)
TH0 = np.radians([120.0, -150.0])     # the paper's initial pose


def s_ref(tau, blend):
    """The blends written out independently: position and derivatives in tau."""
    tau = np.clip(tau, 0.0, 1.0)
    if blend == "cycloidal":
        return (tau - np.sin(2 * np.pi * tau) / (2 * np.pi), 1 - np.cos(2 * np.pi * tau),
                2 * np.pi * np.sin(2 * np.pi * tau))
    return 10 * tau**3 - 15 * tau**4 + 6 * tau**5, 30 * tau**2 - 60 * tau**3 + 30 * tau**4, \
        60 * tau - 180 * tau**2 + 120 * tau**3


def fk2(theta):
    """Two-link forward kinematics, written out."""
    t1, t2 = theta[..., 0], theta[..., 1]
    return np.stack([L[0] * np.cos(t1) + L[1] * np.cos(t1 + t2), L[0] * np.sin(t1) + L[1] * np.sin(t1 + t2)], -1)


def one_line(exc_info):
    msg = str(exc_info.value)
    assert "\n" not in msg and msg
    return msg


# ------------------------------------------------------------------------------- the paper's line
def test_one_segment_cartesian_is_the_paper_line():
    ref = CartesianLineCycloidal(L, tuple(TH0), (0.6, 0.6), 0.5)
    start = fk2(TH0)
    traj = CartesianWaypoints(PlanarChain(L), TH0, [start, start + [0.6, 0.6]], [0.5])
    assert traj.duration_s == ref.duration_s
    t = np.concatenate([np.linspace(-0.05, 0.75, 20001), [0.0, 0.25, 0.5]])
    for got, want in zip(traj.joint_motion(t), ref.joint_motion(t)):
        assert got.shape == want.shape == (t.size, 2)
        assert np.max(np.abs(got - want)) <= 1e-12
    for got, want in zip(traj.joint_motion(0.3141), ref.joint_motion(0.3141)):      # scalar t
        assert got.shape == (2,)
        assert np.max(np.abs(got - want)) <= 1e-12

def test_one_segment_cartesian_waypoints_in_a_case_file_is_the_paper_case(tmp_path):
    """The paper's line written as a one-segment cartesian_waypoints table simulates as the paper's case."""
    paper = fa.load_case(Path(__file__).resolve().parent.parent / "cases" / "two_link_deploy.toml")
    start = fk2(TH0)
    case = case_with(f"""[trajectory]
kind = "cartesian_waypoints"
initial_joint_angles_deg = [120.0, -150.0]
waypoints_m = [[{float(start[0] + 0.6)!r}, {float(start[1] + 0.6)!r}]]
segment_durations_s = [0.5]
""", tmp_path)
    ref, got = fa.simulate(paper), fa.simulate(case)
    for name in ("theta_rad", "deviation_m", "stress_Pa", "torques_Nm"):
        a, b = getattr(got, name), getattr(ref, name)
        assert np.max(np.abs(a - b)) <= 1e-12 * max(1.0, np.max(np.abs(b))), name


# --------------------------------------------------------------------------------- joint space
WP_DEG = np.array([[120.0, -150.0, 10.0], [90.0, -90.0, -20.0], [60.0, -30.0, 45.0]])


@pytest.mark.parametrize("blend", ["cycloidal", "quintic"])
@pytest.mark.parametrize("dwell", [[0.1, 0.2, 0.05], 0.0])
def test_three_waypoint_joint_task(blend, dwell):
    wp = np.radians(WP_DEG)
    T = [0.3, 0.4]
    traj = JointWaypoints(wp, T, dwell_s=dwell, blend=blend)
    d = np.broadcast_to(np.asarray(dwell, float), (3,)) if np.ndim(dwell) else np.zeros(3)
    starts = [d[0], d[0] + T[0] + d[1]]
    arrivals = [d[0], starts[0] + T[0], starts[1] + T[1]]
    assert traj.duration_s == pytest.approx(sum(T) + d.sum(), abs=1e-15)
    # positions hit every waypoint (and hold it before the start and after the end)
    for k, ta in enumerate(arrivals):
        assert np.allclose(traj.joint_motion(ta)[0], wp[k], atol=1e-14, rtol=0)
    assert np.allclose(traj.joint_motion(-1.0)[0], wp[0], atol=0) and np.allclose(traj.joint_motion(9.0)[0], wp[2])
    # independent numbers mid-segment: s(1/2) = 1/2; peak speed s'(1/2) dtheta / T; acceleration at tau = 1/4
    for k in range(2):
        dth = wp[k + 1] - wp[k]
        th, thd, _ = traj.joint_motion(starts[k] + 0.5 * T[k])
        assert np.allclose(th, wp[k] + 0.5 * dth, atol=1e-14)
        assert np.allclose(thd, (2.0 if blend == "cycloidal" else 1.875) * dth / T[k], atol=1e-12)
        _, _, thdd = traj.joint_motion(starts[k] + 0.25 * T[k])
        assert np.allclose(thdd, s_ref(0.25, blend)[2] * dth / T[k] ** 2, atol=1e-10)
    # zero velocity and acceleration at every waypoint and during dwells (exactly, inside dwells)
    for ta in arrivals:
        _, thd, thdd = traj.joint_motion(ta)
        assert np.max(np.abs(thd)) < 1e-12 and np.max(np.abs(thdd)) < 1e-9
    if np.ndim(dwell):
        t_dwell = np.array([0.05, arrivals[1] + 0.1, arrivals[2] + 0.02])
        th, thd, thdd = traj.joint_motion(t_dwell)
        assert np.all(thd == 0.0) and np.all(thdd == 0.0)
        assert np.allclose(th, wp, atol=1e-14)
    # continuity across every segment boundary, by finite differences of theta alone
    h = 1e-4
    for tb in starts + arrivals[1:]:
        left = (traj.joint_motion(tb)[0] - traj.joint_motion(tb - h)[0]) / h
        right = (traj.joint_motion(tb + h)[0] - traj.joint_motion(tb)[0]) / h
        second = (traj.joint_motion(tb + h)[0] - 2 * traj.joint_motion(tb)[0] + traj.joint_motion(tb - h)[0]) / h**2
        assert np.max(np.abs(left)) < 1e-5 and np.max(np.abs(right)) < 1e-5       # velocity -> 0 both sides
        assert np.max(np.abs(second)) < 0.1     # O(h) of a continuous, vanishing one (its scale: ~70 rad/s^2)
    # and the analytic derivatives are those of theta everywhere (central differences across boundaries)
    t = np.linspace(-0.05, traj.duration_s + 0.05, 4001)
    t = t[np.min(np.abs(t[:, None] - np.array(starts + arrivals)), axis=1) > 2 * h]   # jerk jumps there
    th, thd, thdd = traj.joint_motion(t)
    th_p, thd_p, _ = traj.joint_motion(t + h)
    th_m, thd_m, _ = traj.joint_motion(t - h)
    assert np.max(np.abs((th_p - th_m) / (2 * h) - thd)) < 1e-5 * np.max(np.abs(thd))
    assert np.max(np.abs((thd_p - thd_m) / (2 * h) - thdd)) < 1e-5 * np.max(np.abs(thdd))
    # analytic velocity and acceleration have no jump at the boundaries
    eps = 1e-9
    for tb in arrivals[1:2]:
        for a, b in zip(traj.joint_motion(tb - eps)[1:], traj.joint_motion(tb + eps)[1:]):
            assert np.max(np.abs(a - b)) < 1e-4      # ~ jerk * eps; a jump would be O(1)


def test_joint_waypoints_vectorised_shapes_and_single_joint():
    traj = JointWaypoints([[0.0], [1.0], [-0.5]], 0.5)
    assert traj.n_joints == 1 and traj.duration_s == 1.0
    th, thd, thdd = traj.joint_motion(np.zeros((3, 4)))
    assert th.shape == thd.shape == thdd.shape == (3, 4, 1)
    assert traj.joint_motion(0.75)[0] == pytest.approx([0.25])
    assert traj.joint_motion(0.25)[1] == pytest.approx([2.0 * 1.0 / 0.5])


# ---------------------------------------------------------------------------- Cartesian: the IK
WP_M = [[0.9, 0.6], [0.2, 0.9], [-0.4, 0.7]]     # after the start at fk2(TH0) = (0.2196, 0.2196)


def path_ref(t, points, durations, dwell, blend="cycloidal"):
    """The straight-line path with the blend, written out segment by segment."""
    points, t = np.asarray(points, float), np.asarray(t, float)
    r = np.repeat(points[:1], t.size, 0).astype(float)
    v, a = np.zeros_like(r), np.zeros_like(r)
    t0 = dwell[0]
    for k, T in enumerate(durations):
        after = t >= t0
        tau = (t[after] - t0) / T
        s, ds, dds = s_ref(tau, blend)
        inside = (tau > 0) & (tau < 1)
        step = points[k + 1] - points[k]
        r[after] = points[k] + s[:, None] * step
        v[after] = np.where(inside[:, None], ds[:, None] * step / T, 0.0)
        a[after] = np.where(inside[:, None], dds[:, None] * step / T**2, 0.0)
        t0 += T + dwell[k + 1]
    return r, v, a


@pytest.mark.parametrize("blend", ["cycloidal", "quintic"])
def test_cartesian_ik_matches_every_path_point(blend):
    start = fk2(TH0)
    points = np.vstack([start, WP_M])
    durations, dwell = [0.4, 0.3, 0.35], [0.05, 0.1, 0.0, 0.2]
    traj = CartesianWaypoints(L, TH0, points, durations, dwell, blend)
    rng = np.random.default_rng(1)
    arrivals = np.cumsum([0.05, 0.4, 0.1, 0.3, 0.0, 0.35])[[0, 1, 3, 5]]
    t = np.concatenate([rng.uniform(-0.1, traj.duration_s + 0.1, 20000), arrivals])
    t0 = time.perf_counter()
    theta, theta_dot, theta_ddot = traj.joint_motion(t)
    elapsed = time.perf_counter() - t0
    r, v, a = path_ref(t, points, durations, dwell, blend)
    assert np.max(np.abs(fk2(theta) - r)) <= 1e-10
    assert np.max(np.abs(fk2(theta[-4:]) - points)) <= 1e-10          # every waypoint
    # rates: J theta_dot = v (independent Jacobian) and the accelerations by differences of the rates
    t1, t12 = theta[:, 0], theta[:, 0] + theta[:, 1]
    jv = np.stack([-L[0] * np.sin(t1) * theta_dot[:, 0] - L[1] * np.sin(t12) * (theta_dot[:, 0] + theta_dot[:, 1]),
                   L[0] * np.cos(t1) * theta_dot[:, 0] + L[1] * np.cos(t12) * (theta_dot[:, 0] + theta_dot[:, 1])], -1)
    assert np.max(np.abs(jv - v)) <= 1e-10
    h = 1e-5
    ends = np.concatenate([[0.05, 0.55, 0.85], arrivals])                 # segment starts and arrivals
    away = np.min(np.abs(t[:, None] - ends), axis=1) > 2 * h
    t, theta_dot, theta_ddot = t[away], theta_dot[away], theta_ddot[away]
    fd = (traj.joint_motion(t + h)[1] - traj.joint_motion(t - h)[1]) / (2 * h)
    assert np.max(np.abs(fd - theta_ddot)) <= 1e-6 * np.max(np.abs(theta_ddot))
    fd = (traj.joint_motion(t + h)[0] - traj.joint_motion(t - h)[0]) / (2 * h)
    assert np.max(np.abs(fd - theta_dot)) <= 1e-6 * np.max(np.abs(theta_dot))
    # continuous branch: the elbow keeps the sign of the initial pose, no jump of 2 pi anywhere
    tt = np.linspace(0.0, traj.duration_s, 5001)
    th = traj.joint_motion(tt)[0]
    assert np.all(th[:, 1] < 0.0) and np.max(np.abs(np.diff(th, axis=0))) < 0.01
    # zero rates while dwelling at waypoint 1
    _, thd, thdd = traj.joint_motion(arrivals[1] + 0.05)
    assert np.all(thd == 0.0) and np.all(thdd == 0.0)
    assert elapsed < 2.0     # ~0.03 s on one core


def test_planar_chain_kinematics_against_finite_differences():
    """Four links: position = forward_kinematics, Jacobian and Jdot theta_dot by central differences."""
    from om_flexarm.model.trajectory import forward_kinematics
    chain = PlanarChain((0.3, 0.5, 0.2, 0.4))
    rng = np.random.default_rng(3)
    th, thd = rng.normal(size=(200, 4)), rng.normal(size=(200, 4))
    assert np.max(np.abs(chain.position(th) - forward_kinematics(chain.lengths_m, th)[:, -1])) <= 1e-15
    h = 1e-6
    J_fd = np.stack([(chain.position(th + h * e) - chain.position(th - h * e)) / (2 * h) for e in np.eye(4)], -1)
    assert np.max(np.abs(chain.jacobian(th) - J_fd)) <= 1e-8
    jdot = (chain.jacobian(th + h * thd) - chain.jacobian(th - h * thd)) / (2 * h)
    assert np.max(np.abs(np.einsum("tij,tj->ti", jdot, thd) - chain.velocity_product(th, thd))) <= 1e-8


def spatial_arm(h=0.3, a2=0.5, a3=0.4):
    """A 3-joint spatial arm (base yaw, shoulder and elbow pitch), written out."""
    def parts(q):
        q1, q2, q23 = q[..., 0], q[..., 1], q[..., 1] + q[..., 2]
        rho = a2 * np.cos(q2) + a3 * np.cos(q23)
        return q1, q2, q23, rho

    def position(q):
        q1, q2, q23, rho = parts(np.asarray(q, float))
        return np.stack([rho * np.cos(q1), rho * np.sin(q1), h + a2 * np.sin(q2) + a3 * np.sin(q23)], -1)

    def jacobian(q):
        q1, q2, q23, rho = parts(np.asarray(q, float))
        dr2, dr3 = -a2 * np.sin(q2) - a3 * np.sin(q23), -a3 * np.sin(q23)
        dz2, dz3 = a2 * np.cos(q2) + a3 * np.cos(q23), a3 * np.cos(q23)
        c1, s1, z = np.cos(q1), np.sin(q1), np.zeros_like(q1)
        return np.stack([np.stack([-rho * s1, dr2 * c1, dr3 * c1], -1),
                         np.stack([rho * c1, dr2 * s1, dr3 * s1], -1),
                         np.stack([z, dz2, dz3], -1)], -2)

    def velocity_product(q, qd):
        q1, q2, q23, rho = parts(np.asarray(q, float))
        w1, w2, w23 = qd[..., 0], qd[..., 1], qd[..., 1] + qd[..., 2]
        rho_d = -a2 * np.sin(q2) * w2 - a3 * np.sin(q23) * w23
        rho_vp = -a2 * np.cos(q2) * w2**2 - a3 * np.cos(q23) * w23**2
        c1, s1 = np.cos(q1), np.sin(q1)
        return np.stack([rho_vp * c1 - 2 * rho_d * s1 * w1 - rho * c1 * w1**2,
                         rho_vp * s1 + 2 * rho_d * c1 * w1 - rho * s1 * w1**2,
                         -a2 * np.sin(q2) * w2**2 - a3 * np.sin(q23) * w23**2], -1)

    return KinematicsFunctions(3, 3, position, jacobian, velocity_product)


def test_spatial_three_joint_arm_plugs_in():
    kin = spatial_arm()
    q0 = np.array([0.2, 0.4, -1.2])
    start = kin.position(q0)
    points = np.vstack([start, [0.3, 0.5, 0.5], [-0.2, 0.5, 0.2]])
    traj = CartesianWaypoints(kin, q0, points, [0.5, 0.4], dwell_s=0.1)
    t = np.linspace(-0.1, traj.duration_s + 0.1, 5001)
    q, qd, qdd = traj.joint_motion(t)
    r, v, _ = path_ref(t, points, [0.5, 0.4], [0.0, 0.1, 0.0])
    assert q.shape == (t.size, 3)
    assert np.max(np.abs(kin.position(q) - r)) <= 1e-10
    assert np.max(np.abs(np.einsum("tij,tj->ti", kin.jacobian(q), qd) - v)) <= 1e-10
    h = 1e-5
    t, qdd = (x[np.min(np.abs(t[:, None] - [0.0, 0.5, 0.6, 1.0]), axis=1) > 2 * h] for x in (t, qdd))
    fd = (traj.joint_motion(t + h)[1] - traj.joint_motion(t - h)[1]) / (2 * h)
    assert np.max(np.abs(fd - qdd)) <= 1e-6 * np.max(np.abs(qdd))


# ------------------------------------------------------------------------------ Cartesian: errors
def test_waypoint_out_of_reach_names_the_waypoint_and_time():
    start = fk2(TH0)
    with pytest.raises(WaypointPathError) as info:
        CartesianWaypoints(L, TH0, [start, [0.9, 0.6], [1.5, 0.3]], [0.5, 0.4], dwell_s=0.1)
    msg = one_line(info)
    assert isinstance(info.value, UnreachablePathError)
    assert "waypoint 2" in msg and "out of reach" in msg and "t = 1 s" in msg
    assert info.value.reason == "out of reach" and info.value.waypoint == 2 and info.value.time_s == 1.0


def test_segment_through_the_workspace_hole_names_segment_and_time():
    """Unequal links (0.6, 0.4) cannot reach |r| < 0.2 m; the straight line from the start to its mirror
    image through the origin enters that hole at a time found here by root finding."""
    lengths = (0.6, 0.4)
    start = np.array([lengths[0] * math.cos(TH0[0]) + lengths[1] * math.cos(TH0.sum()),
                      lengths[0] * math.sin(TH0[0]) + lengths[1] * math.sin(TH0.sum())])
    s_hole = (1.0 - 0.2 / np.linalg.norm(start)) / 2.0            # |start (1 - 2 s)| = 0.2
    t_hole = brentq(lambda t: s_ref(t / 0.5, "cycloidal")[0] - s_hole, 0.0, 0.5)
    with pytest.raises(WaypointPathError) as info:
        CartesianWaypoints(lengths, TH0, [start, -start], [0.5])
    msg = one_line(info)
    assert "segment 1 (waypoint 0 -> 1) leaves the workspace" in msg
    assert info.value.reason == "out of reach"
    assert abs(info.value.time_s - t_hole) < 1e-3 and f"t = {info.value.time_s:.6g} s" in msg
    # an arm without a workspace test finds the same by least squares
    chain = PlanarChain(lengths)
    bare = KinematicsFunctions(2, 2, chain.position, chain.jacobian, chain.velocity_product)
    with pytest.raises(WaypointPathError, match="segment 1 .* leaves the workspace") as info:
        CartesianWaypoints(bare, TH0, [start, -start], [0.5])
    assert abs(info.value.time_s - t_hole) < 0.01


def test_singular_paths_fail_naming_segment_and_time():
    start = fk2(TH0)
    # through the origin (elbow folded, theta_2 = -pi) at s = 1/2, i.e. t = T/2 = 0.35 s after a 0.1 s dwell
    with pytest.raises(WaypointPathError) as info:
        CartesianWaypoints(L, TH0, [start, -start], [0.5], dwell_s=[0.1, 0.0])
    msg = one_line(info)
    assert "segment 1 (waypoint 0 -> 1) passes through a kinematic singularity at t = 0.35 s" in msg
    assert info.value.reason == "singular" and info.value.segment == 1
    # the second segment ends fully stretched (|r| = l1 + l2): singular at its arrival, t = 0.9 s
    far = 1.2 / math.sqrt(2.0)
    with pytest.raises(WaypointPathError) as info:
        CartesianWaypoints(L, TH0, [start, [0.5, 0.6], [far, far]], [0.5, 0.4])
    msg = one_line(info)
    assert "segment 2 (waypoint 1 -> 2) passes through a kinematic singularity" in msg
    assert 0.85 < info.value.time_s <= 0.9
    # near-singular passage (2e-6 m from the origin) is singular too
    with pytest.raises(WaypointPathError, match="singularity"):
        CartesianWaypoints(L, TH0, [start, -start + [2e-6, -2e-6]], [0.5])


def test_errors_in_a_task_name_the_task(tmp_path):
    with pytest.raises(fa.CaseError) as info:
        case_with("""[[tasks]]
name = "reach"
kind = "cartesian_waypoints"
initial_joint_angles_deg = [120.0, -150.0]
waypoints_m = [[0.9, 0.6], [1.5, 0.3]]
segment_durations_s = [0.5, 0.4]
""", tmp_path)
    msg = one_line(info)
    assert "tasks.1 (reach): cartesian waypoints: waypoint 2 at (1.5, 0.3) m is out of reach" in msg, msg


# ---------------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("build, field", [
    (lambda: JointWaypoints([[0.0, 1.0]], [0.5]), "waypoints_rad"),
    (lambda: JointWaypoints([0.0, 1.0], [0.5]), "waypoints_rad"),
    (lambda: JointWaypoints([[0, 0], [1, 1], [2, 2]], [0.5, 0.0]), "segment_durations_s"),
    (lambda: JointWaypoints([[0, 0], [1, 1]], [-0.5]), "segment_durations_s"),
    (lambda: JointWaypoints([[0, 0], [1, 1], [2, 2]], [0.5]), "segment_durations_s"),
    (lambda: JointWaypoints([[0, 0], [1, 1]], 0.5, dwell_s=-0.1), "dwell_s"),
    (lambda: JointWaypoints([[0, 0], [1, 1]], 0.5, dwell_s=[0.1, 0.1, 0.1]), "dwell_s"),
    (lambda: JointWaypoints([[0, 0], [1, 1]], 0.5, blend="linear"), "blend"),
    (lambda: JointWaypoints([[0, 0], [1, math.nan]], 0.5), "waypoints_rad"),
    (lambda: CartesianWaypoints(L, TH0, [fk2(TH0)], [0.5]), "waypoints_m"),
    (lambda: CartesianWaypoints(L, TH0, [[*fk2(TH0), 0.0], [0.5, 0.5, 0.0]], [0.5]), "waypoints_m"),
    (lambda: CartesianWaypoints(L, TH0, [fk2(TH0), [0.5, 0.5]], [0.0]), "segment_durations_s"),
    (lambda: CartesianWaypoints(L, TH0, [[0.3, 0.3], [0.5, 0.5]], [0.5]), "waypoints_m"),     # not the start
    (lambda: CartesianWaypoints(L, TH0[:1], [fk2(TH0), [0.5, 0.5]], [0.5]), "initial_rad"),
    (lambda: CartesianWaypoints((0.4, 0.4, 0.4), [0.1, 0.2, 0.3], [[0, 0], [0.1, 0]], [0.5]), "kinematics"),
])
def test_bad_input_is_a_one_line_value_error_naming_the_field(build, field):
    with pytest.raises(ValueError) as info:
        build()
    assert f": {field}: " in one_line(info)
    assert not isinstance(info.value, UnreachablePathError)


# ---------------------------------------------------------------------------- case-file tables
def test_tasks_of_every_kind_from_a_case_file(tmp_path):
    case = case_with(f"""[[tasks]]
name = "back"
kind = "joint_waypoints"
initial_joint_angles_deg = [60.0, -30.0]
waypoints_deg = [[90.0, -90.0], [120.0, -150.0]]
segment_durations_s = [0.4]
dwell_s = [0.1]
blend = "quintic"

[[tasks]]
name = "pick"
kind = "cartesian_waypoints"
initial_joint_angles_deg = [120.0, -150.0]
waypoints_m = {[list(map(float, p)) for p in WP_M]}
segment_durations_s = [0.4, 0.3, 0.35]
dwell_s = [0.05, 0.1, 0.0, 0.2]
payload_kg = 0.5

[[tasks]]
name = "line"
kind = "cartesian_line"
initial_joint_angles_deg = [120.0, -150.0]
displacement_m = [0.1, 0.0]
duration_s = 1.0
""", tmp_path)
    jt, ct, lt = (case.for_task(k).make_trajectory() for k in range(3))
    assert isinstance(jt, JointWaypoints) and jt.duration_s == pytest.approx(0.9)
    assert np.allclose(jt.joint_motion(0.0)[0], np.radians([60, -30]))
    assert np.allclose(jt.joint_motion(0.4)[0], np.radians([90, -90]))
    assert np.allclose(jt.joint_motion(1.0)[0], np.radians([120, -150]))
    assert isinstance(ct, CartesianWaypoints) and ct.duration_s == pytest.approx(1.4)
    assert np.allclose(fk2(ct.joint_motion(ct.duration_s)[0]), WP_M[-1], atol=1e-12)
    assert lt.duration_s == 1.0
    assert case.for_task("pick").links[-1].tip_mass_kg == pytest.approx(1.5)   # 1 kg effector + 0.5 payload
    assert case.for_task(0).time_grid_s[-1] == pytest.approx(0.9)


BASE_TASK = """[[tasks]]
name = "move"
kind = "joint_waypoints"
initial_joint_angles_deg = [120.0, -150.0]
waypoints_deg = [[90.0, -90.0], [60.0, -30.0]]
segment_durations_s = [0.4, 0.3]
"""


@pytest.mark.parametrize("change, key", [
    ('kind = "spline"', "kind"),
    ('name = "2x"', "name"),
    ("waypoints_deg = [[90.0, -90.0, 0.0]]", "waypoints_deg"),
    ("waypoints_deg = []", "waypoints_deg"),
    ("segment_durations_s = [0.4, 0.3, 0.2]", "segment_durations_s"),
    ("segment_durations_s = [0.4, -0.1]", "segment_durations_s"),
    ("dwell_s = [0.1, 0.1]", "dwell_s"),
    ("dwell_s = [-1.0]", "dwell_s"),
    ('blend = "cubic"', "blend"),
    ("payload_kg = -1.0", "payload_kg"),
    ("payload_kg = true", "payload_kg"),
    ("initial_joint_angles_deg = [1.0]", "initial_joint_angles_deg"),
    ("duration_s = 2.0", "duration_s"),
    ("waypoints_deg = [[1.0, 2.0], [3.0]]", "waypoints_deg"),
])
def test_bad_task_tables_name_the_key(change, key, tmp_path):
    key_name = change.split(" = ")[0]
    lines = [line for line in BASE_TASK.splitlines() if not line.startswith(key_name + " ")]
    with pytest.raises(fa.CaseError) as info:
        case_with("\n".join(lines + [change]) + "\n", tmp_path)
    msg = one_line(info)
    assert f"tasks.1.{key}: " in msg, msg


# ------------------------------------------------------------------------------ in the simulation
def test_a_waypoint_task_runs_on_the_rigid_path(tmp_path):
    case = fa.load_case(Path(__file__).resolve().parent.parent / "cases" / "two_link_deploy.toml")
    theta0 = np.radians(case.trajectory.initial_joint_angles_deg)
    pick = CartesianWaypoints(L, theta0, np.vstack([fk2(theta0), WP_M]), [0.4, 0.3, 0.35],
                              [0.05, 0.1, 0.0, 0.2])
    resp = simulate_arm(case.arm(), pick, case.simulation)
    r, _, _ = path_ref(resp.t_s, np.vstack([fk2(theta0), WP_M]), [0.4, 0.3, 0.35], [0.05, 0.1, 0.0, 0.2])
    assert resp.t_s[-1] == pytest.approx(pick.duration_s + case.simulation.settle_time_s)
    assert np.max(np.abs(resp.rigid_end_effector_m - r)) <= 1e-10
    assert np.all(np.isfinite(resp.deviation_m)) and np.max(resp.deviation_m) > 0.0
