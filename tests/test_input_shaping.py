"""Input shaping (issue 24): ``[trajectory] shaping = "zv" | "zvd"`` (Singer and Seering 1990), each against an
independent number:

1. the shapers' impulses against the published closed form and its defining property, the residual vibration
   of a damped mode ``V(omega) = exp(-zeta omega t_n) |sum_i A_i exp(zeta omega t_i) exp(j omega_d t_i)|``: zero at
   the tuned mode (ZV, ZVD), with a zero frequency derivative (ZVD);
2. the mode it is tuned to, from the linearised model: a stiff link on a flexible joint (sqrt(k / J),
   c / (2 sqrt(k J)), the motor side prescribed) and under a PD loop (the roots of the characteristic polynomial);
3. on that one-mode system: ZV removes the residual vibration (below 1e-3 of the unshaped one), and ZVD is robust
   (at +-10 % frequency error its residual is below ZV's); the cycle-time penalty is the shaper's length;
4. the case key: simulate's report, the tuning to the simulated design;
5. the spatial kind: its own linearisation tunes the shaper (a joint about a tilted axis: the closed form), and
   the paper's arm through the spatial core is shaped as through the planar one.
"""
import dataclasses
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.case import CaseError
from om_flexarm.case.document import case_from_dict
from om_flexarm.cli import main
from om_flexarm.model.dynamics import ArmDynamics
from om_flexarm.model.integration import simulate_arm
from om_flexarm.model.linear_modes import first_mode, linear_modes
from om_flexarm.model.trajectory import JointCycloidal, ShapedTrajectory, shaper

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "cases" / "two_link_deploy.toml"


# ------------------------------------------------------------ 1. the impulses
def residual_vibration(s, omega, zeta):
    """Singer and Seering's residual vibration of a mode (omega, zeta) after the shaper's last impulse, relative
    to a single unit impulse's."""
    wd = omega * np.sqrt(1 - zeta ** 2)
    A, t = np.asarray(s.amplitudes), np.asarray(s.times_s)
    w = A * np.exp(zeta * omega * t)
    return np.exp(-zeta * omega * t[-1]) * np.hypot(np.sum(w * np.cos(wd * t)), np.sum(w * np.sin(wd * t)))


@pytest.mark.parametrize("zeta", [0.0, 0.05, 0.2])
def test_the_impulses_are_singer_and_seerings(zeta):
    omega = 2 * np.pi * 7.0
    K = np.exp(-zeta * np.pi / np.sqrt(1 - zeta ** 2))
    Td = 2 * np.pi / (omega * np.sqrt(1 - zeta ** 2))
    zv, zvd = shaper("zv", omega, zeta), shaper("zvd", omega, zeta)
    np.testing.assert_allclose(zv.amplitudes, [1 / (1 + K), K / (1 + K)], rtol=1e-14)
    np.testing.assert_allclose(zv.times_s, [0.0, Td / 2], rtol=1e-14)
    np.testing.assert_allclose(zvd.amplitudes, np.array([1, 2 * K, K ** 2]) / (1 + K) ** 2, rtol=1e-14)
    np.testing.assert_allclose(zvd.times_s, [0.0, Td / 2, Td], rtol=1e-14)
    if zeta == 0.0:                                  # the undamped values printed in the paper
        np.testing.assert_allclose(zv.amplitudes, [0.5, 0.5])
        np.testing.assert_allclose(zvd.amplitudes, [0.25, 0.5, 0.25])
    assert zv.duration_s == pytest.approx(Td / 2) and zvd.duration_s == pytest.approx(Td)
    for s in (zv, zvd):
        assert sum(s.amplitudes) == pytest.approx(1.0, abs=1e-15)
        assert residual_vibration(s, omega, zeta) < 1e-14
    # near the tuned frequency ZV's residual grows linearly with the error, ZVD's quadratically (V' = 0 there)
    for s, order in ((zv, 1), (zvd, 2)):
        ratio = residual_vibration(s, 1.002 * omega, zeta) / residual_vibration(s, 1.004 * omega, zeta)
        assert ratio == pytest.approx(0.5 ** order, rel=1e-2)


def test_bad_shaper_input_is_one_line():
    for args, words in ((("zx", 1.0, 0.0), "expected one of zv, zvd"), (("zv", -1.0, 0.0), "positive frequency"),
                        (("zv", 1.0, 1.0), "underdamped")):
        with pytest.raises(ValueError, match=words):
            shaper(*args)


# ------------------------------------------------------------ 2. the mode the shaper is tuned to
L, D, WALL, RHO, TIP_MASS = 0.5, 0.08, 0.1, 2700.0, 1.0
K_JOINT, ZETA, T_MOVE = 1000.0, 0.05, 0.2


def link_inertia():
    """The tube's inertia about the joint, rho A L^3 / 3, plus the tip mass's m L^2."""
    area = np.pi / 4 * (D ** 2 - (D * (1 - 2 * WALL)) ** 2)
    return RHO * area * L ** 3 / 3 + TIP_MASS * L ** 2


OMEGA = np.sqrt(K_JOINT / link_inertia())
C_JOINT = 2 * ZETA * np.sqrt(K_JOINT * link_inertia())


def one_mode_case(shaping="none", driving="prescribed", control=None, window=0.6):
    """A stiff link (E = 1e13) on a flexible joint; with the motor side prescribed, one mode after the move."""
    doc = {"name": "one_mode",
           "links": [{"length_m": L, "n_elements": 1, "youngs_modulus_Pa": 1e13, "density_kg_m3": RHO,
                      "wall_ratio": WALL, "outer_diameters_m": [D], "tip_mass_kg": TIP_MASS, "bending_modes": 1,
                      "axial_modes": 0, "basis": "clamped-free", "joint_stiffness_Nm_rad": K_JOINT,
                      "joint_damping_Nms_rad": C_JOINT, "rotor_inertia_kg_m2": 1e-4, "gear_ratio": 50.0}],
           "trajectory": {"kind": "joint_cycloidal", "duration_s": T_MOVE, "initial_joint_angles_deg": [0.0],
                          "final_joint_angles_deg": [20.0], "shaping": shaping},
           "simulation": {"driving": driving, "integrator": "rk4", "max_step_s": 2e-4, "n_time_points": 101,
                          "settle_time_s": window},
           "design": {"upper_m": 0.2}}
    if control:
        doc["control"] = control
    return case_from_dict(doc, "<one mode>")


def test_the_tuned_mode_is_the_flexible_joints():
    case = one_mode_case()
    omega, zeta = first_mode(ArmDynamics(case.arm()), case.simulation, np.radians([20.0]))
    assert omega == pytest.approx(OMEGA, rel=1e-4) and zeta == pytest.approx(ZETA, rel=1e-4)


def test_the_closed_loop_mode_is_a_root_of_the_characteristic_polynomial():
    kp, kd = 200.0, 8.0
    case = one_mode_case(driving="closed-loop", control={"kp_Nm_rad": [kp], "kd_Nms_rad": [kd]})
    omega, zeta = linear_modes(ArmDynamics(case.arm()), case.simulation, np.radians([20.0]))
    J, B, k, c = link_inertia(), 50.0 ** 2 * 1e-4, K_JOINT, C_JOINT
    # (J s^2 + c s + k)(B s^2 + (c + kd) s + k + kp) - (c s + k)^2
    poly = np.polysub(np.polymul([J, c, k], [B, c + kd, k + kp]), np.polymul([c, k], [c, k]))
    roots = np.roots(poly)
    roots = roots[roots.imag > 0]
    roots = roots[np.argsort(np.abs(roots))]
    # the two drive modes of the link (its bending mode, E = 1e13, is far above them)
    np.testing.assert_allclose(omega[:2], np.abs(roots), rtol=1e-3)
    np.testing.assert_allclose(zeta[:2], -roots.real / np.abs(roots), rtol=1e-3)


# ------------------------------------------------------------ 3. residual vibration on the one-mode system
def residual(response, end_of_motion):
    after = response.t_s >= end_of_motion - 1e-12
    return float(np.max(response.deviation_m[after]))


@pytest.fixture(scope="module")
def unshaped():
    case = one_mode_case()
    return residual(case.simulate(), T_MOVE)


def test_zv_removes_the_residual_vibration_at_the_tuned_frequency(unshaped):
    case = one_mode_case("zv")
    trajectory = case.make_trajectory()
    assert isinstance(trajectory, ShapedTrajectory)
    Td = 2 * np.pi / (OMEGA * np.sqrt(1 - ZETA ** 2))
    assert trajectory.shaper.duration_s == pytest.approx(Td / 2, rel=1e-4)         # the cycle-time penalty
    assert case.duration_s == pytest.approx(T_MOVE + trajectory.shaper.duration_s, rel=1e-12)
    r = case.simulate()
    assert unshaped > 1e-3                                       # the unshaped move leaves a visible swing
    assert residual(r, case.duration_s) < 1e-3 * unshaped
    theta, theta_dot, _ = trajectory.joint_motion(np.array([0.0, case.duration_s, case.duration_s + 0.1]))
    np.testing.assert_allclose(theta[:, 0], np.radians([0.0, 20.0, 20.0]), atol=1e-15)    # same start and end
    np.testing.assert_allclose(theta_dot, 0.0, atol=1e-15)


def test_zvd_is_robust_to_a_mistuned_frequency():
    case = one_mode_case()
    arm, options, base = case.arm(), case.output_options, case.make_trajectory()
    for error in (0.9, 1.1):                       # the mode believed 10 % lower or higher than it is
        out = {}
        for kind in ("zv", "zvd"):
            tr = ShapedTrajectory(base, shaper(kind, error * OMEGA, ZETA))
            opts = dataclasses.replace(options, n_time_points=101 + int(round(tr.shaper.duration_s / (T_MOVE / 100))))
            out[kind] = residual(simulate_arm(arm, tr, opts), tr.duration_s)
        assert out["zvd"] < 0.5 * out["zv"]
        assert out["zv"] > 1e-2 * residual(case.simulate(), T_MOVE)     # ZV mistuned by 10 %: visibly off


# ------------------------------------------------------------ 4. the case key
def test_simulate_reports_the_shaper_and_tunes_it_to_the_design_simulated(capsys):
    argv = ["simulate", str(PAPER), "--set", "simulation.n_time_points=31", "--set", 'trajectory.shaping="zvd"']
    assert main(argv + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    sh = out["shaping"]
    case = fa.load_case(PAPER, ["simulation.n_time_points=31"])
    # the paper's arm at its initial design, prescribed joints: the lowest coupled elastic mode at the final pose
    dyn = ArmDynamics(case.arm())
    theta_f = case.make_trajectory().joint_motion(case.duration_s)[0]
    M = dyn.mass_and_forces(theta_f, np.zeros(dyn.n_modes), np.zeros(2), np.zeros(dyn.n_modes))[0][2:, 2:]
    w2 = np.linalg.eigvals(np.linalg.solve(M, dyn.K)).real
    assert sh["frequency_hz"] == pytest.approx(np.sqrt(np.min(w2)) / (2 * np.pi), rel=1e-9)
    assert abs(sh["damping_ratio"]) < 1e-12 and sh["cycle_time_penalty_s"] == pytest.approx(1.0 / sh["frequency_hz"])
    shaped = fa.load_case(PAPER, ["simulation.n_time_points=31", 'trajectory.shaping="zvd"'])
    assert shaped.duration_s == pytest.approx(case.duration_s + sh["cycle_time_penalty_s"], rel=1e-12)
    assert main(argv + ["--diameters-mm", "60,50,40,30", "--json"]) == 0
    other = json.loads(capsys.readouterr().out)["shaping"]
    assert other["frequency_hz"] != pytest.approx(sh["frequency_hz"], rel=1e-3)
    assert main(argv) == 0
    assert "shaping       ZVD" in capsys.readouterr().out


# ------------------------------------------------------------ 5. the spatial kind
AXIS = np.array([1.0, -2.0, 2.0]) / 3.0          # a unit joint axis tilted from every axis of the link


def spatial_one_mode_case(shaping="none"):
    """:func:`one_mode_case`'s stiff tube and joint drive as a spatial case, its joint about the tilted
    :data:`AXIS`, no gravity."""
    doc = {"name": "one_mode_spatial", "model": {"kind": "spatial", "gravity_m_s2": [0.0, 0.0, 0.0]},
           "links": [{"length_m": L, "n_elements": 1, "youngs_modulus_Pa": 1e13, "density_kg_m3": RHO,
                      "wall_ratio": WALL, "outer_diameters_m": [D], "tip_mass_kg": TIP_MASS, "bending_z_modes": 1,
                      "bending_y_modes": 1, "axial_modes": 0, "torsion_modes": 1, "basis": "clamped-free",
                      "joint_axis": AXIS.tolist(), "joint_stiffness_Nm_rad": K_JOINT,
                      "joint_damping_Nms_rad": C_SPATIAL, "rotor_inertia_kg_m2": 1e-4, "gear_ratio": 50.0}],
           "trajectory": {"kind": "joint_cycloidal", "duration_s": T_MOVE, "initial_joint_angles_deg": [0.0],
                          "final_joint_angles_deg": [20.0], "shaping": shaping},
           "simulation": {"driving": "prescribed", "integrator": "rk4", "max_step_s": 2e-4, "n_time_points": 101,
                          "settle_time_s": 0.6, "initial_state": "undeformed"},
           "constraints": {"local_buckling": False}, "design": {"upper_m": 0.2}}
    return case_from_dict(doc, "<one mode, spatial>")


def axis_inertia():
    """The stiff tube and its tip mass about the tilted axis through the joint: the transverse part
    (rho A L^3 / 3 + m L^2) (1 - a_x^2) and the tube's polar inertia rho I_p L a_x^2 (the beam model keeps the
    sections' polar inertia, not the rotary inertia of bending)."""
    d = D * (1 - 2 * WALL)
    polar = RHO * np.pi / 32 * (D ** 4 - d ** 4) * L
    return link_inertia() * (1 - AXIS[0] ** 2) + polar * AXIS[0] ** 2


C_SPATIAL = 2 * ZETA * np.sqrt(K_JOINT * axis_inertia())


def test_a_spatial_case_is_shaped_for_the_spatial_cores_mode():
    """The spatial core's linearisation tunes the shaper: the joint mode about the tilted axis is sqrt(k / J_a),
    c / (2 sqrt(k J_a)) (J_a the closed form above), and ZV removes the residual vibration there."""
    case = spatial_one_mode_case()
    omega, zeta = first_mode(case.kind.model(case.arm()), case.simulation, np.radians([20.0]))
    w_ref = np.sqrt(K_JOINT / axis_inertia())
    assert omega == pytest.approx(w_ref, rel=1e-4) and zeta == pytest.approx(ZETA, rel=1e-4)
    assert abs(w_ref / OMEGA - 1) > 1e-2                    # the tilt does change the mode
    unshaped_r = residual(case.simulate(), T_MOVE)
    shaped = spatial_one_mode_case("zv")
    assert shaped.make_trajectory().shaper.duration_s == pytest.approx(np.pi / (omega * np.sqrt(1 - zeta ** 2)))
    assert unshaped_r > 1e-3
    assert residual(shaped.simulate(), shaped.duration_s) < 1e-3 * unshaped_r


def test_the_paper_arm_is_shaped_alike_through_either_core():
    """The paper's arm on compliant drives under PD + feedforward: the spatial case (cases/two_link_deploy_spatial
    .toml, the same arm in a plane) gets the planar case's shaper, from another core's linearisation."""
    keys = ["simulation.n_time_points=31", "simulation.driving='closed-loop'", "control.kp_Nm_rad=[2e4, 5e3]",
            "control.kd_Nms_rad=[4e2, 1e2]", "links.*.joint_stiffness_Nm_rad=3e4", "links.*.rotor_inertia_kg_m2=2e-4",
            "links.*.gear_ratio=100", 'trajectory.shaping="zvd"']
    planar = fa.load_case(PAPER, keys).make_trajectory().shaper
    spatial = fa.load_case(ROOT / "cases" / "two_link_deploy_spatial.toml", keys).make_trajectory().shaper
    np.testing.assert_allclose(spatial.times_s, planar.times_s, rtol=1e-9)
    np.testing.assert_allclose(spatial.amplitudes, planar.amplitudes, rtol=1e-9)
    assert planar.duration_s > 0.05                         # a drive mode of a few Hz, not a link mode


def test_shaping_is_refused_with_sized_drives():
    doc = tomllib.loads(PAPER.read_text())
    doc["trajectory"]["shaping"] = "zv"
    doc["drives"] = {"catalog": "cubemars_ak"}
    with pytest.raises(CaseError) as err:
        case_from_dict(doc, "<paper with drives>")
    assert "trajectory.shaping: expected 'none' with [drives]" in str(err.value) and "\n" not in str(err.value)
