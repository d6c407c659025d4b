"""The paper's planar case through the spatial model against the planar model (fa.simulate), and its
invariance under a rotation of the whole plane (base orientation and gravity rotated together)."""
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.model.spatial import planar_case as pc
from om_flexarm.model.spatial.dynamics import axis_rotation
from om_flexarm.model.spatial.simulate import simulate

CASES = Path(__file__).parent.parent / "cases"

MCC = [0.054266, 0.044150, 0.037552, 0.026315]   # Table 1, most-critical-constraint optimum
# the spatial core integrates with rk4 only: both models at the same rk4 step, whatever the planar file says


def read_rk4(path) -> str:
    """The case file's text with rk4 at 0.1 ms."""
    text = Path(path).read_text()
    text, n = re.subn(r'(?m)^integrator = "[A-Za-z0-9]+"', 'integrator = "rk4"', text)
    text, m = re.subn(r"(?m)^max_step_s = \S+", "max_step_s = 1.0e-4", text)
    assert n == 1 and m == 1
    return text


def load_rk4(path, tmp_path):
    """(the planar Case, the parsed TOML) of the case file with rk4 at 0.1 ms."""
    copy = tmp_path / Path(path).name
    copy.write_text(read_rk4(path))
    return fa.load_case(copy), tomllib.loads(copy.read_text())


@pytest.mark.parametrize("name, design", [("two_link_deploy.toml", None),
                                          ("two_link_deploy_horizontal.toml", MCC)])
def test_planar_case_reproduced(name, design, tmp_path):
    case, data = load_rk4(CASES / name, tmp_path)
    planar = fa.simulate(case, design)
    r = simulate(pc.spatial_arm(data, design), pc.motion(data), pc.options(data))
    assert np.allclose(r.t_s, planar.t_s, rtol=0, atol=1e-15)
    dev = np.max(np.abs(r.deviation_m - planar.deviation_m)) / np.max(planar.deviation_m)
    index = {label: i for i, label in enumerate(r.stress_labels)}
    cols = [index[label] for label in planar.stress_labels]      # top and bottom points of every node
    sig = np.max(np.abs(r.stress_Pa[:, cols] - planar.stress_Pa)) / np.max(np.abs(planar.stress_Pa))
    tq = np.max(np.abs(r.torques_Nm - planar.torques_Nm)) / np.max(np.abs(planar.torques_Nm))
    assert dev < 1e-8 and sig < 1e-8 and tq < 1e-8, (dev, sig, tq)     # achieved ~2e-13, 1e-14, 5e-15
    assert np.allclose(r.end_effector_m[:, :2], planar.end_effector_m, rtol=0, atol=1e-12)
    assert np.all(r.end_effector_m[:, 2] == 0.0)


def test_rotated_plane_gives_the_same_deviation():
    data = tomllib.loads(read_rk4(CASES / "two_link_deploy.toml"))
    m, opts = pc.motion(data), pc.options(data)
    Q = axis_rotation(np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]), 1.1)
    flat = simulate(pc.spatial_arm(data), m, opts)
    turned = simulate(pc.spatial_arm(data, base_rotation=Q, base_position=np.array([0.2, -0.1, 0.4])), m, opts)
    assert np.max(np.abs(turned.deviation_m - flat.deviation_m)) / np.max(flat.deviation_m) < 1e-9
    assert np.allclose(turned.deviation_vector_m, flat.deviation_vector_m @ Q.T, rtol=0, atol=1e-12)
    assert np.allclose(turned.stress_Pa, flat.stress_Pa, rtol=0, atol=1e-9 * np.abs(flat.stress_Pa).max())


def test_solve_ivp_and_stability_raised_rk4_agree_with_the_default_rk4():
    """The adaptive DOP853 path (compiled right-hand side) and an rk4 whose requested step (5 ms) is far
    beyond its stability limit, raised automatically to the stable substep count, against the case's rk4."""
    import dataclasses

    from om_flexarm.model.spatial.dynamics import SpatialDynamics
    from om_flexarm.model.spatial.simulate import fixed_substeps, highest_frequency

    data = tomllib.loads(read_rk4(CASES / "two_link_deploy_horizontal.toml"))
    m, opts = pc.motion(data), pc.options(data)
    dyn = SpatialDynamics(pc.spatial_arm(data))
    ref = simulate(dyn, m, opts)
    # the adaptive path on a faster, shorter move (0.1 s; its step count is set by the axial mode)
    quick = dataclasses.replace(m, displacement_m=(0.1, 0.1), duration_s=0.1)
    quick_opts = dataclasses.replace(opts, n_time_points=41)
    rk4 = simulate(dyn, quick, quick_opts)
    adaptive = simulate(dyn, quick, dataclasses.replace(quick_opts, integrator="DOP853", rtol=1e-9, atol=1e-13))
    assert np.max(np.abs(adaptive.deviation_m - rk4.deviation_m)) < 1e-6 * np.max(rk4.deviation_m)
    coarse = dataclasses.replace(opts, max_step_s=5e-3)
    sub = fixed_substeps(ref.t_s, coarse, dyn, m)
    interval = ref.t_s[1] - ref.t_s[0]
    assert sub == int(np.ceil(interval * highest_frequency(dyn, m) / 2.5)) and sub > 1
    raised = simulate(dyn, m, coarse)
    assert np.max(np.abs(raised.deviation_m - ref.deviation_m)) < 1e-3 * np.max(ref.deviation_m)


VARIANTS = {
    "stiffening": {"geometric_stiffening = false": "geometric_stiffening = true"},
    "rayleigh": {"rayleigh_alpha_1_s = 0.0": "rayleigh_alpha_1_s = 3.0",
                 "rayleigh_beta_s = 0.0": "rayleigh_beta_s = 2.0e-5"},
    "torque_driving": {'driving = "prescribed"': 'driving = "torque"'},
    "tip_inertia_attached": {"tip_rotary_inertia_kg_m2 = 0.0": "tip_rotary_inertia_kg_m2 = 0.004",
                             "modes_include_attached = false": "modes_include_attached = true"},
    "undeformed_displacement": {'initial_state = "static"': 'initial_state = "undeformed"',
                                'deviation = "position"': 'deviation = "displacement"'},
}


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_planar_model_options_reproduced(variant, tmp_path):
    """The planar model's options (a modified copy of the vertical-plane case file, read by fa.load_case):
    centrifugal stiffening, Rayleigh damping, open-loop torque driving, tip rotary inertia with attached
    modes, the undeformed start with the displacement deviation."""
    text = read_rk4(CASES / "two_link_deploy.toml")
    for old, new in VARIANTS[variant].items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "variant.toml"
    path.write_text(text)
    data = tomllib.loads(text)
    planar = fa.simulate(fa.load_case(path), MCC)
    r = simulate(pc.spatial_arm(data, MCC), pc.motion(data), pc.options(data))
    dev = np.max(np.abs(r.deviation_m - planar.deviation_m)) / np.max(planar.deviation_m)
    index = {label: i for i, label in enumerate(r.stress_labels)}
    cols = [index[label] for label in planar.stress_labels]
    sig = np.max(np.abs(r.stress_Pa[:, cols] - planar.stress_Pa)) / np.max(np.abs(planar.stress_Pa))
    tq = np.max(np.abs(r.torques_Nm - planar.torques_Nm)) / np.max(np.abs(planar.torques_Nm))
    th = np.max(np.abs(r.theta_rad - planar.theta_rad))
    assert dev < 1e-8 and sig < 1e-8 and tq < 1e-8 and th < 1e-10, (dev, sig, tq, th)   # achieved <= 6e-12
