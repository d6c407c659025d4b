"""Rigid links of a spatial arm (``[[links]] rigid = true``): equivalence with the joint offsets and the tip body
they replace, closed-form rigid inverse dynamics of an arm of rigid links only, and one-line errors."""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from om_flexarm.case import CaseError
from om_flexarm.case.document import case_from_dict
from om_flexarm.model.arm import STANDARD_GRAVITY
from om_flexarm.model.spatial import arm as sa
from om_flexarm.model.spatial.simulate import SimulationOptions, simulate
from om_flexarm.model.trajectory import JointCycloidal

ROOT = Path(__file__).resolve().parents[1]


def _articulated(duration_s=0.05, n_time_points=11) -> dict:
    """The articulated example, a short move, the clamped-free basis (no stiff static shapes: fewer rk4 steps)."""
    data = tomllib.loads((ROOT / "cases" / "articulated_3dof.toml").read_text())
    data["trajectory"]["duration_s"] = duration_s
    data["simulation"]["n_time_points"] = n_time_points
    for link in data["links"]:
        link["basis"] = "clamped-free"
    return data


def _insert_rigid(data: dict, index: int, table: dict) -> dict:
    """``data`` with a rigid link inserted before link ``index`` (0-based), its joint held at 0."""
    out = copy.deepcopy(data)
    out["links"].insert(index, {"rigid": True, **table})
    for key in ("initial_joint_angles_deg", "final_joint_angles_deg"):
        out["trajectory"][key].insert(index, 0.0)
    return out


def _assert_same_response(ra, rb, drop_joint):
    for name in ("eta", "eta_dot", "end_effector_m", "deviation_m", "equivalent_stress_Pa"):
        a, b = getattr(ra, name), getattr(rb, name)
        assert a.shape == b.shape, name
        scale = max(float(np.max(np.abs(a))), 1e-300)
        assert np.max(np.abs(a - b)) <= 1e-10 * scale, name
    tau_b = np.delete(rb.torques_Nm, drop_joint, axis=1)
    assert np.max(np.abs(ra.torques_Nm - tau_b)) <= 1e-10 * np.max(np.abs(ra.torques_Nm))
    assert len(ra.stress_labels) == len(rb.stress_labels)


def test_zero_length_massless_rigid_link_equals_the_joint_offsets_it_replaces():
    """Link 2's joint offset (a translation and a fixed rotation) moved onto a rigid link of zero length and
    zero mass in front of it, whose own joint is held at 0: the same histories to 1e-10."""
    base = _articulated()
    offsets = {"joint_offset_m": [0.03, 0.01, -0.02], "joint_offset_axis": [1.0, 0.0, 0.0],
               "joint_offset_angle_deg": 30.0}
    a = copy.deepcopy(base)
    a["links"][1].update(offsets)
    b = _insert_rigid(base, 1, {"length_m": 0.0, "joint_axis": [0.3, 0.5, 0.2], **offsets})
    ca, cb = case_from_dict(a, "a"), case_from_dict(b, "b")
    assert cb.design_labels == ("D11", "D12", "D31", "D32", "D41", "D42")     # no design variable of its own
    assert not any(label.startswith("L2") for label in cb.stress_labels)       # no stress point of its own
    assert cb.weight_N() == pytest.approx(ca.weight_N(), rel=1e-14)             # no structural weight
    _assert_same_response(ca.kind.simulate(ca), cb.kind.simulate(cb), 1)


def test_rigid_link_with_a_body_equals_the_tip_body_it_replaces():
    """A rigid link of zero length carrying link 1's tip body (mass, offset centre of mass, full inertia
    tensor) right after link 1, joint held at 0, equals that tip body on link 1 (with the tip body out of
    the eigenproblem, which a rigid link does not enter)."""
    base = _articulated()
    for link in base["links"]:
        link["modes_include_attached"] = False
    body = {"mass_kg": 3.0, "center_of_mass_m": [0.02, -0.01, 0.03],
            "inertia_kg_m2": [[5e-3, 1e-4, -2e-4], [1e-4, 4e-3, 3e-4], [-2e-4, 3e-4, 6e-3]]}
    a = copy.deepcopy(base)
    a["links"][0].update(tip_mass_kg=body["mass_kg"], tip_offset_m=body["center_of_mass_m"],
                         tip_inertia_kg_m2=body["inertia_kg_m2"])
    b = copy.deepcopy(base)
    b["links"][0].update(tip_mass_kg=0.0, tip_inertia_kg_m2=[[0.0] * 3] * 3)
    b = _insert_rigid(b, 1, {"length_m": 0.0, "joint_axis": [0.0, 1.0, 0.0], **body})
    ca, cb = case_from_dict(a, "a"), case_from_dict(b, "b")
    _assert_same_response(ca.kind.simulate(ca), cb.kind.simulate(cb), 1)


# ---------------------------------------------------------------- closed-form rigid inverse dynamics
def _rotation(axis, angle):
    u = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K


def _newton_euler(chain, base_R, gravity, q, qd, qdd):
    """Joint torques of a serial chain of rigid bodies by the recursive Newton-Euler algorithm, in global
    coordinates.  ``chain``: per joint (offset, offset rotation, axis, length, mass, centre of mass, inertia
    about it), offset and length in the previous body's axes, as om_flexarm's joints."""
    R, o = base_R, np.zeros(3)
    w, dw, a = np.zeros(3), np.zeros(3), -np.asarray(gravity, dtype=float)    # gravity as a base acceleration
    bodies = []
    for k, (off, R_off, axis, length, m, c, J) in enumerate(chain):
        o_new = o + R @ off
        a = a + np.cross(dw, o_new - o) + np.cross(w, np.cross(w, o_new - o))   # the joint point of body k-1
        o = o_new
        R = R @ R_off
        z = R @ (np.asarray(axis) / np.linalg.norm(axis))
        dw = dw + z * qdd[k] + np.cross(w, z * qd[k])
        w = w + z * qd[k]
        R = R @ _rotation(axis, q[k])
        r = R @ c
        a_c = a + np.cross(dw, r) + np.cross(w, np.cross(w, r))
        I = R @ J @ R.T
        bodies.append((o, z, r, m * a_c, I @ dw + np.cross(w, I @ w)))
        tip = o + R @ np.array([length, 0.0, 0.0])
        a = a + np.cross(dw, tip - o) + np.cross(w, np.cross(w, tip - o))
        o = tip
    tau = np.zeros(len(chain))
    f_next, n_next, o_next = np.zeros(3), np.zeros(3), None
    for k in range(len(chain) - 1, -1, -1):
        o, z, r, F, N = bodies[k]
        f = F + f_next
        n = N + np.cross(r, F) + n_next + (np.cross(o_next - o, f_next) if o_next is not None else 0.0)
        tau[k] = z @ n
        f_next, n_next, o_next = f, n, o
    return tau


def _six_axis_chain():
    """Six joints of a Puma-560-like geometry (Armstrong, Khatib and Burdick 1986: the lengths 0.4318 m and
    0.4331 m, masses 17.4, 4.8, 0.82, 0.34, 0.09 kg) with offset centres of mass and full inertia tensors
    (off-diagonal terms added so that every coupling shows)."""
    rng = np.random.default_rng(21)
    axes = ([0, 0, 1], [0, 1, 0], [0, 1, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0])
    offsets = ([0, 0, 0], [0, 0.2435, 0], [0.0203, -0.0934, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0])
    lengths = (0.0, 0.4318, 0.4331, 0.0, 0.0, 0.056)
    masses = (2.0, 17.4, 4.8, 0.82, 0.34, 0.09)
    chain = []
    for k in range(6):
        A = rng.normal(size=(3, 3))
        J = 0.05 * masses[k] * (A @ A.T + 0.5 * np.eye(3)) * 0.05
        R_off = _rotation(rng.normal(size=3), 0.4) if k in (1, 3) else np.eye(3)
        c = rng.uniform(-0.05, 0.05, 3) + np.array([0.5 * lengths[k], 0.0, 0.0])
        chain.append((np.array(offsets[k], float), R_off, np.array(axes[k], float), lengths[k], masses[k], c, J))
    return chain


def test_six_axis_arm_of_rigid_links_matches_newton_euler_inverse_dynamics():
    """Every link rigid: the prescribed-motion joint torques along a joint-space cycloidal move with gravity
    equal the recursive Newton-Euler torques (written here, in global coordinates) to 1e-8 relative."""
    chain = _six_axis_chain()
    base_R = _rotation([1.0, 0.0, 0.0], 0.1)
    gravity = np.array([0.0, 0.0, -9.81])
    links = tuple(sa.RigidLink(L, sa.TipBody(m, J, c)) for _, _, _, L, m, c, J in chain)
    joints = tuple(sa.Joint(axis, off, R_off) for off, R_off, axis, *_ in chain)
    arm = sa.Arm(links, joints, base_rotation=base_R, gravity_m_s2=gravity)
    motion = JointCycloidal((0.0, -0.5, 0.8, 0.1, -0.3, 0.2), (1.2, 0.4, -0.6, 1.5, 0.9, -1.0), 0.5)
    response = simulate(arm, motion, SimulationOptions(n_time_points=11, max_step_s=0.05))
    assert response.eta.shape == (11, 0) and response.stress_labels == ()
    q, qd, qdd = motion.joint_motion(response.t_s)
    expected = np.array([_newton_euler(chain, base_R, gravity, q[i], qd[i], qdd[i]) for i in range(len(q))])
    scale = float(np.max(np.abs(expected)))
    assert scale > 10.0                                      # gravity and inertia load the joints
    assert np.max(np.abs(response.torques_Nm - expected)) <= 1e-8 * scale


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize("table, message", [
    ({"inertia_kg_m2": [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]},
     "links.2.inertia_kg_m2: expected a symmetric positive semi-definite 3x3 tensor"),
    ({"inertia_kg_m2": [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]]},
     "links.2.inertia_kg_m2: expected a symmetric positive semi-definite 3x3 tensor"),
    ({"basis": "clamped-free"}, "links.2.basis: expected no value with rigid = true"),
    ({"bending_z_modes": 2}, "links.2.bending_z_modes: expected no value with rigid = true"),
    ({"outer_diameters_m": [0.05]}, "links.2.outer_diameters_m: expected no value with rigid = true"),
    ({"material": "al6061_t6"}, "links.2.material: expected no value with rigid = true"),
    ({"length_m": -0.1}, "links.2.length_m: expected"),
    ({"mass_kg": -1.0}, "links.2.mass_kg: expected"),
    ({"joint_axis": [0.0, 0.0, 0.0]}, "links.2.joint_axis: expected a non-zero vector"),
])
def test_bad_rigid_link_input_is_one_line(table, message):
    data = _insert_rigid(_articulated(), 1, {"length_m": 0.1, **table})
    with pytest.raises(CaseError) as err:
        case_from_dict(data, "case.toml")
    text = str(err.value)
    assert message in text and "\n" not in text


# ---------------------------------------------------------------- the six-axis example
SIX_AXIS = ROOT / "cases" / "six_axis_pick.toml"
SHORT = ["trajectory.duration_s=0.05", "simulation.n_time_points=11",      # 50 ms, every joint 1 deg
         "trajectory.final_joint_angles_deg=[1.0,-29.0,76.0,1.0,46.0,1.0]"]


def test_six_axis_case_loads_and_simulates_a_short_motion():
    """cases/six_axis_pick.toml: four rigid links (no design variable, stress point or weight) and two tubes;
    a 50 ms move of 1 deg per joint simulates, and its weight is that of the two tubes (pi D^2 (w - w^2) rho L_e)."""
    from om_flexarm import load_case
    case = load_case(SIX_AXIS, SHORT)
    assert [link.rigid for link in case.links] == [True, False, False, True, True, True]
    assert case.design_labels == ("D21", "D22", "D31", "D32")
    assert {label.split("E")[0] for label in case.stress_labels} == {"L2", "L3"}
    w = 0.1
    tubes = sum(np.pi * D**2 * (w - w**2) * 2710.0 * L / 2 for L, ds in ((0.4318, (0.08, 0.07)), (0.4331, (0.06, 0.05)))
                for D in ds)
    assert case.weight_N() == pytest.approx(STANDARD_GRAVITY * tubes, rel=1e-12)
    r = case.kind.simulate(case)
    assert r.torques_Nm.shape == (11, 6) and r.eta.shape[1] == 24
    assert [d.shape[1] for d in r.nodal_displacements] == [1, 3, 3, 1, 1, 1]   # a rigid link: its joint's node
    assert 0.0 < r.max_deviation_m < 0.01
    assert np.all(np.isfinite(r.equivalent_stress_Pa)) and r.max_abs_stress_Pa > 0.0
    # the wrist's gravity torque at the start: pitch joint 5 holds the flange and payload (1.59 kg at 0.0962 m)
    # and its own centre on the axis; the flange roll joint 6 holds nothing about its own axis (the roll axis)
    assert abs(r.torques_Nm[0, 5]) < 1e-6 * abs(r.torques_Nm[0, 4])


@pytest.mark.slow
def test_six_axis_optimisation():
    """The six-axis example optimises from its shipped start (minutes): success, the deviation active on the
    fine grid, and the weight that of the two tubes at the optimum's diameters (the rigid links weigh
    nothing); docs/spatial.md quotes the run."""
    import om_flexarm as fa
    case = fa.load_case(SIX_AXIS)
    result = fa.run_problem(fa.build_problem(case))
    assert result.success and result.fine_constraint_min > -1e-3
    assert result.max_deviation_m == pytest.approx(case.constraints.max_deviation_m, rel=2e-3)
    D = np.asarray(result.diameters_mm) / 1e3
    tubes = sum(np.pi * d**2 * 0.09 * 2710.0 * L / 2 for L, d in zip((0.4318, 0.4318, 0.4331, 0.4331), D))
    assert result.weight_N == pytest.approx(STANDARD_GRAVITY * tubes, rel=1e-9)
    assert result.weight_N < 0.6 * case.weight_N()            # well below the shipped start (28.3 N)


def test_exact_derivatives_with_a_rigid_link_match_central_differences():
    """A rigid link with a body and a length between links 1 and 2 (its joint moving): the complex-step
    derivatives of the modal histories agree with central finite differences of the design (1e-6)."""
    data = _insert_rigid(_articulated(), 1, {"length_m": 0.1, "mass_kg": 1.0, "center_of_mass_m": [0.05, 0.01, 0.0],
                                             "inertia_kg_m2": [[1e-3, 0, 0], [0, 2e-3, 0], [0, 0, 2e-3]],
                                             "joint_axis": [0.0, 1.0, 0.0]})
    data["trajectory"]["initial_joint_angles_deg"][1] = 5.0
    data["trajectory"]["final_joint_angles_deg"][1] = 20.0
    case = case_from_dict(data, "rigid")
    d = case.initial_diameters_m
    response = case.kind.simulate(case, d)
    exact = case.kind.sensitivities(case, d, response)
    assert exact.nodal_displacements.shape[1] == case.n_nodal_dofs == 3 * 18 + 6
    h = 1e-6
    for j in (0, 3):
        step = np.eye(len(d))[j] * h
        fd = (case.kind.simulate(case, d + step).eta - case.kind.simulate(case, d - step).eta) / (2 * h)
        assert np.max(np.abs(exact.eta[:, :, j] - fd)) <= 1e-6 * np.max(np.abs(fd))
