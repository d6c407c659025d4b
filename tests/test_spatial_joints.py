"""Flexible joints (Spong's model) and closed-loop driving in the spatial core (issue 24), the planar module's
equations compiled on the spatial ones (om_flexarm/model/spatial/kernel_joints.py), each against an independent
number:

1. rigid limit: a small SCARA on joints 1e6 times stiffer than a harmonic drive, the motor side prescribed, gives
   the spatial prescribed motion's max deviation to 1e-4; a closed loop of rising gains tends to it;
2. one rigid body on a flexible joint about a tilted axis: the two-inertia frequency
   sqrt(k (1/J_link + 1/(N^2 J_rotor))) of its free response (J_link from the body's inertia tensor, the parallel
   axis theorem and the axis), to 1e-4; a PD loop on the motor angle: the poles identified from the simulated
   states against the roots of the characteristic polynomial, to 1e-3;
3. a planar two-link arm on flexible joints under PD + feedforward through the spatial core against the planar
   core (another discretisation of the links, another kernel): link and motor angles to 1e-8;
4. saturation at the peak torque (the drive delivers the peak, the torque constraint is active); the case keys in
   a spatial case (one-line refusals as planar); assert_check_totals with the gains as design variables.
"""
import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.case import CaseError
from om_flexarm.constraints.histories import torque_histories
from om_flexarm.model.integration import SimulationOptions, simulate_arm
from om_flexarm.model.joints import Controller, Joint
from om_flexarm.model.spatial import arm as sa
from om_flexarm.model.spatial import examples as ex
from om_flexarm.model.spatial import planar_case as pc
from om_flexarm.model.spatial.dynamics import axis_rotation
from om_flexarm.model.spatial.simulate import simulate
from om_flexarm.model.trajectory import JointCycloidal

CASES = Path(__file__).resolve().parents[1] / "cases"
HARMONIC_DRIVE = 1.0e4      # N m/rad, the order of a size-20 harmonic drive's torsional stiffness
SMALL = dict(n_bending_z=1, n_bending_y=1, n_axial=0, n_torsion=1, modes_include_attached=True)


@pytest.fixture(scope="module")
def scara():
    """A small SCARA (two elements and three modes per link), its motion and options (esdirk4 at 0.2 ms)."""
    return (ex.scara_arm(n_elements=2, modes=SMALL), ex.scara_motion(0.3),
            SimulationOptions(n_time_points=31, settle_time_s=0.05, integrator="esdirk4", max_step_s=2e-4))


@pytest.fixture(scope="module")
def scara_prescribed(scara):
    arm, motion, options = scara
    return simulate(arm, motion, options)


# ---------------------------------------------------------------- 1. rigid limit
def test_stiff_joints_with_an_ideal_servo_reproduce_the_prescribed_motion(scara, scara_prescribed):
    arm, motion, options = scara
    rigid = scara_prescribed
    r = simulate(dataclasses.replace(arm, joint_drives=(Joint(HARMONIC_DRIVE * 1e6),) * 2), motion, options)
    assert r.joints is not None and rigid.joints is None
    assert r.max_deviation_m == pytest.approx(rigid.max_deviation_m, rel=1e-4)
    # the link side lags the motor by the joint torque over k, and the drive torque is the rigid one
    assert np.max(np.abs(r.joints.tracking_error_rad)) < 1e-7
    np.testing.assert_allclose(r.torques_Nm, rigid.torques_Nm, rtol=0, atol=1e-4 * np.max(np.abs(rigid.torques_Nm)))
    # a harmonic drive's compliance is not negligible: it multiplies the deviation
    soft = simulate(dataclasses.replace(arm, joint_drives=(Joint(HARMONIC_DRIVE),) * 2), motion, options)
    assert soft.max_deviation_m > 2 * rigid.max_deviation_m


def test_closed_loop_with_rising_gains_tends_to_the_prescribed_motion(scara, scara_prescribed):
    """Rigid joints, PD plus the rigid inverse-dynamics feedforward: the deviation's history tends to the
    prescribed motion's as the loop's stiffness and damping rise (kp and kd x 100 at each step)."""
    arm, motion, options = scara
    rigid = scara_prescribed
    gaps, tracking = [], []
    for scale in (1.0, 1e2, 1e4):
        control = Controller((2e3 * scale, 1e3 * scale), (40.0 * scale, 20.0 * scale))
        r = simulate(arm, motion, dataclasses.replace(options, driving="closed-loop", control=control))
        gaps.append(np.max(np.abs(r.deviation_m - rigid.deviation_m)) / rigid.max_deviation_m)
        tracking.append(np.max(np.abs(r.joints.tracking_error_rad)))
    assert gaps[0] > 0.05                                  # a soft loop is visibly off the ideal servo
    assert gaps[1] < 0.1 * gaps[0] and gaps[2] < 0.1 * gaps[1]
    assert gaps[2] < 1e-3
    assert tracking[2] < 1e-3 * tracking[0]


@pytest.mark.parametrize("integrator", ["esdirk4", pytest.param("trapezoidal", marks=pytest.mark.slow)])
def test_integrators_agree_on_a_flexible_spatial_closed_loop(scara, integrator):
    """rk4, esdirk4 and the trapezoidal rule (slow: its spatial joint-drive kernel compiles for this test alone) run
    the spatial joint-drive model and agree."""
    arm, motion, options = scara
    arm = dataclasses.replace(arm, joint_drives=(Joint(HARMONIC_DRIVE, 1.0, 1e-4, 50.0),) * 2)
    loop = dataclasses.replace(options, driving="closed-loop", control=Controller((2e3, 1e3), (50.0, 20.0)))
    ref = simulate(arm, motion, dataclasses.replace(loop, integrator="rk4", max_step_s=1e-4))
    r = simulate(arm, motion, dataclasses.replace(loop, integrator=integrator))
    assert r.max_deviation_m == pytest.approx(ref.max_deviation_m, rel=1e-4)
    np.testing.assert_allclose(r.joints.motor_theta_rad, ref.joints.motor_theta_rad, rtol=0, atol=1e-6)


# ---------------------------------------------------------------- 2. one rigid body on a flexible joint, tilted axis
K_JOINT, J_ROTOR, GEAR = 1000.0, 1e-4, 50.0
AXIS = np.array([1.0, -2.0, 2.0]) / 3.0                          # a unit axis, tilted from every base axis
BODY_MASS, BODY_COM = 3.0, np.array([0.25, 0.04, -0.03])        # kg, m (link axes, from the joint)
BODY_J = np.array([[0.020, 0.002, -0.001], [0.002, 0.030, 0.003], [-0.001, 0.003, 0.025]])   # kg m^2 about the c.o.m.


def tilted_link(damping=0.0):
    """One rigid body on a flexible joint about the tilted :data:`AXIS` (behind a fixed offset rotation), no
    gravity."""
    body = sa.RigidLink(0.3, sa.TipBody(BODY_MASS, BODY_J, BODY_COM))
    joint = sa.Joint(AXIS, offset_rotation=axis_rotation(np.array([0.0, 1.0, 0.0]), 0.4))
    return sa.Arm((body,), (joint,), gravity_m_s2=np.zeros(3),
                  joint_drives=(Joint(K_JOINT, damping, J_ROTOR, GEAR),))


def link_inertia():
    """The body's inertia about the joint axis: a^T (J_c + m (|r|^2 I - r r^T)) a, r the c.o.m. from the joint (the
    axis passes through the joint; its components in the link's axes are those in the offset frame)."""
    r = BODY_COM
    return float(AXIS @ (BODY_J + BODY_MASS * (r @ r * np.eye(3) - np.outer(r, r))) @ AXIS)


def test_two_inertia_frequency_of_the_free_response_about_a_tilted_axis():
    """A constant drive torque from rest: the twist rate theta_m' - theta' is (u / (B omega)) sin(omega t), its
    zero crossings n pi / omega."""
    still = JointCycloidal((0.0,), (0.0,), 0.1)
    options = SimulationOptions(n_time_points=601, settle_time_s=0.5, driving="torque", integrator="rk4",
                                max_step_s=1e-4, initial_state="undeformed")
    r = simulate(tilted_link(), still, options, torques=lambda t: np.full((np.size(t), 1), 2.0))
    rate = (r.joints.motor_theta_dot_rad_s - r.theta_dot_rad_s)[:, 0]
    t = r.t_s
    i = np.nonzero(np.sign(rate[1:-1]) != np.sign(rate[2:]))[0] + 1     # sign changes after the first sample
    crossings = t[i] - rate[i] * (t[i + 1] - t[i]) / (rate[i + 1] - rate[i])
    slope = np.polyfit(np.arange(len(crossings)), crossings, 1)[0]      # pi / omega
    omega = np.sqrt(K_JOINT * (1 / link_inertia() + 1 / (GEAR ** 2 * J_ROTOR)))
    assert len(crossings) > 10
    assert abs(np.pi / slope / omega - 1) < 1e-4


def test_pd_loop_poles_about_a_tilted_axis_against_its_characteristic_polynomial():
    kp, kd, c = 200.0, 8.0, 0.5
    final = 0.3
    motion = JointCycloidal((0.0,), (final,), 0.1)
    options = SimulationOptions(n_time_points=221, settle_time_s=1.0, driving="closed-loop", integrator="rk4",
                                max_step_s=1e-4, initial_state="undeformed",
                                control=Controller((kp,), (kd,), feedforward="none"))
    r = simulate(tilted_link(c), motion, options)
    J, B = link_inertia(), GEAR ** 2 * J_ROTOR
    # (J s^2 + c s + k)(B s^2 + (c + kd) s + k + kp) - (c s + k)^2 = 0
    poly = np.polysub(np.polymul([J, c, K_JOINT], [B, c + kd, K_JOINT + kp]), np.polymul([c, K_JOINT], [c, K_JOINT]))
    roots = np.roots(poly)
    free = r.t_s > motion.duration_s + 0.02
    j = r.joints
    X = np.column_stack([r.theta_rad[free, 0] - final, j.motor_theta_rad[free, 0] - final,
                         r.theta_dot_rad_s[free, 0], j.motor_theta_dot_rad_s[free, 0]])
    dt = r.t_s[1] - r.t_s[0]
    Phi = np.linalg.lstsq(X[:-1], X[1:], rcond=None)[0].T          # the states' transition matrix over one sample
    poles = np.log(np.linalg.eigvals(Phi).astype(complex)) / dt

    def modes(p):
        p = p[np.imag(p) > 0]
        p = p[np.argsort(np.abs(p))]
        return np.abs(p), -np.real(p) / np.abs(p)

    (w_ref, z_ref), (w_sim, z_sim) = modes(roots), modes(poles)
    assert len(w_ref) == 2 and len(w_sim) == 2
    np.testing.assert_allclose(w_sim, w_ref, rtol=1e-3)
    np.testing.assert_allclose(z_sim, z_ref, rtol=1e-3)


# ---------------------------------------------------------------- 3. the planar core's joint model, another core
def test_a_planar_arm_on_flexible_joints_through_the_spatial_core_equals_the_planar_core():
    """The paper's arm (gravity, the static start wound up on the springs) on compliant drives under PD on the motor
    angle plus feedforward, rk4 at 0.1 ms, over 0.5 s and a 0.1 s settle window: the spatial core's 12-DOF beams in
    the plane against the planar core's 3-DOF beams."""
    keys = ["simulation.integrator='rk4'", "simulation.max_step_s=1e-4", "simulation.n_time_points=31",
            "simulation.settle_time_s=0.1", "simulation.driving='closed-loop'", "control.kp_Nm_rad=[2e4, 5e3]",
            "control.kd_Nms_rad=[4e2, 1e2]", "links.*.joint_stiffness_Nm_rad=3e4", "links.*.joint_damping_Nms_rad=5",
            "links.*.rotor_inertia_kg_m2=2e-4", "links.*.gear_ratio=100"]
    case = fa.load_case(CASES / "two_link_deploy.toml", keys)
    planar = simulate_arm(case.arm(), case.make_trajectory(), case.output_options)
    data = tomllib.loads((CASES / "two_link_deploy.toml").read_text())
    spatial_arm = dataclasses.replace(pc.spatial_arm(data), joint_drives=case.arm().joints)
    r = simulate(spatial_arm, pc.motion(data), case.output_options)
    np.testing.assert_allclose(r.t_s, planar.t_s, rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.theta_rad, planar.theta_rad, rtol=0, atol=1e-8)
    np.testing.assert_allclose(r.joints.motor_theta_rad, planar.joints.motor_theta_rad, rtol=0, atol=1e-8)
    np.testing.assert_allclose(r.joints.drive_torque_Nm, planar.joints.drive_torque_Nm, rtol=0,
                               atol=1e-8 * np.max(np.abs(planar.joints.drive_torque_Nm)))
    assert np.max(np.abs(planar.joints.motor_theta_rad - planar.theta_rad)) > 1e-4     # the joints do wind up


# ---------------------------------------------------------------- 4. saturation, the case keys
SPATIAL_PAPER = CASES / "two_link_deploy_spatial.toml"
DRIVES = ["simulation.n_time_points=31", "simulation.max_step_s=2e-4", "simulation.driving='closed-loop'",
          "control.kp_Nm_rad=[2e4, 5e3]", "control.kd_Nms_rad=[4e2, 1e2]", "links.*.joint_stiffness_Nm_rad=3e4",
          "links.*.joint_damping_Nms_rad=5", "links.*.rotor_inertia_kg_m2=2e-4", "links.*.gear_ratio=100"]


@pytest.fixture(scope="module")
def spatial_closed_loop():
    return fa.load_case(SPATIAL_PAPER, DRIVES).simulate()


def test_a_spatial_drive_asked_for_more_than_its_peak_delivers_the_peak(spatial_closed_loop):
    free = spatial_closed_loop
    need = np.max(np.abs(free.torques_Nm), axis=0)
    peak = 0.6 * need
    case = fa.load_case(SPATIAL_PAPER, DRIVES + [f"actuators.peak_torque_Nm=[{float(peak[0])!r}, "
                                                 f"{float(peak[1])!r}]"])
    assert case.simulation.control.peak_torque_Nm == tuple(peak)      # the actuators' peak is the drive's clip
    r = case.simulate()
    np.testing.assert_allclose(np.max(np.abs(r.torques_Nm), axis=0), peak, rtol=1e-12)
    assert np.all(np.any(r.joints.saturated, axis=0))
    g = torque_histories(r.torques_Nm, (0, 1), tuple(peak))
    assert np.min(g) == pytest.approx(0.0, abs=1e-12)                  # the torque constraint is active, not violated
    assert np.max(np.abs(r.joints.tracking_error_rad)) > 3 * np.max(np.abs(free.joints.tracking_error_rad))


def test_the_spatial_case_reports_the_drives(spatial_closed_loop):
    case = fa.load_case(SPATIAL_PAPER, DRIVES)
    assert all(j.flexible for j in case.arm().joint_drives)
    summary = spatial_closed_loop.summary()
    assert len(summary["max_abs_tracking_error_rad"]) == 2 and summary["saturated_fraction"] == [0.0, 0.0]
    assert max(summary["max_abs_spring_torque_Nm"]) > 0
    # defaults keep today's rigid joints
    plain = fa.load_case(SPATIAL_PAPER, ["links.*.gear_ratio=50"])
    assert plain.arm().joint_drives == () and plain.simulation.control is None


def test_rotor_inertia_on_rigid_spatial_joints_adds_its_torque(scara, scara_prescribed):
    """Rigid joints, prescribed motion: a rotor adds N^2 J_rotor theta'' to the joint torque, nothing to the motion."""
    arm, motion, options = scara
    r = simulate(dataclasses.replace(arm, joint_drives=(Joint(0.0, 0.0, 1e-4, 100.0),) * 2), motion, options)
    assert r.joints is None
    _, _, thdd = motion.joint_motion(r.t_s)
    np.testing.assert_allclose(r.torques_Nm - scara_prescribed.torques_Nm, 1.0 * thdd, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(r.deviation_m, scara_prescribed.deviation_m)


def test_rigid_links_take_the_joint_keys():
    """The six-axis example's rigid links (a base, a wrist) carry drive trains as its flexible links do."""
    case = fa.load_case(CASES / "six_axis_pick.toml", ["links.*.joint_stiffness_Nm_rad=2e4", "links.*.gear_ratio=80"])
    assert any(link.rigid for link in case.links)
    drives = case.arm().joint_drives
    assert len(drives) == len(case.links) and all(j.flexible and j.gear_ratio == 80.0 for j in drives)


@pytest.mark.parametrize("overrides, message", [
    (["links.1.joint_stiffness_Nm_rad=1e4"], "links.2.joint_stiffness_Nm_rad: expected a stiffness > 0 on every link"),
    (["links.*.joint_damping_Nms_rad=2"], "links.1.joint_damping_Nms_rad: expected 0 on a rigid joint"),
    (["simulation.driving='closed-loop'"], "control: missing table"),
    (["control.kp_Nm_rad=[1, 2]", "control.kd_Nms_rad=[1, 2]"], "simulation.driving: expected 'closed-loop'"),
    (["simulation.driving='closed-loop'", "control.kp_Nm_rad=[1]", "control.kd_Nms_rad=[1, 2]"],
     "control.kp_Nm_rad: expected 2 values"),
    (["simulation.driving='closed-loop'", "links.*.joint_stiffness_Nm_rad=1e4", "control.kp_Nm_rad=[1, 2]",
      "control.kd_Nms_rad=[1, 2]"], "links.1.rotor_inertia_kg_m2: expected a rotor inertia > 0"),
    (["links.*.joint_stiffness_Nm_rad=1e4", "simulation.integrator='LSODA'"],
     "simulation.integrator: expected a compiled fixed-step integrator"),
    (["links.*.joint_stiffness_Nm_rad=-1"], "links.1.joint_stiffness_Nm_rad: expected a number with 0 <= value"),
])
def test_bad_joint_and_control_keys_in_a_spatial_case_are_one_line(overrides, message):
    with pytest.raises(CaseError) as err:
        fa.load_case(SPATIAL_PAPER, overrides)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_exact_derivatives_are_refused_for_spatial_joint_drives():
    from om_flexarm.components.arm_simulation import exact_derivatives_refusal
    case = fa.load_case(SPATIAL_PAPER, ["links.*.joint_stiffness_Nm_rad=1e4"])
    assert "finite differences" in exact_derivatives_refusal(case)
    assert exact_derivatives_refusal(fa.load_case(SPATIAL_PAPER)) == ""
    from om_flexarm.model.spatial.sensitivity import simulate_with_sensitivities
    with pytest.raises(ValueError, match="exact derivatives need rigid joints"):
        simulate_with_sensitivities(case.arm(), case.make_trajectory(), case.section_tangents(),
                                    dataclasses.replace(case.output_options, integrator="rk4"))


def test_check_totals_with_the_gains_as_design_variables_in_a_spatial_case():
    """[design] gains = "free" in the spatial kind: the gains beside the diameters, the simulation's partials by
    finite differences, OpenMDAO's totals against central differences of the whole model (a one-element mesh)."""
    from openmdao.utils.assert_utils import assert_check_totals
    small = ["simulation.n_time_points=11", "simulation.max_step_s=5e-4", "links.*.n_elements=1",
             "links.*.outer_diameters_m=[0.05]", "links.*.bending_z_modes=1", "links.*.axial_modes=0",
             "design.gains='free'"]
    case = fa.load_case(SPATIAL_PAPER, DRIVES + small)
    assert case.gain_labels == ("kp1", "kp2", "kd1", "kd2")
    prob = fa.build_problem(case, "ks", fd_form="central")
    prob.final_setup()
    assert {"design.D", "design.kp", "design.kd"} <= set(prob.model.get_design_vars())
    prob.run_model()
    data = prob.check_totals(method="fd", form="central", step=1e-5, step_calc="rel_element", out_stream=None)
    assert_check_totals(data, atol=1e-6, rtol=2e-3)
