"""Case files load into validated dataclasses; bad values get one-line errors naming the key."""
import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.case import case_reference_markdown

CASE = "cases/two_link_deploy.toml"


def test_paper_case_weights():
    # Table 1 of the paper: the MCC optimum weighs 15.719 N; the 50 mm initial design 22.47 N (g = 9.81).
    case = fa.load_case(CASE)
    assert case.arm().weight_N == pytest.approx(22.47, abs=0.005)
    mcc = np.array([54.266, 44.150, 37.552, 26.315]) * 1e-3
    assert case.arm(mcc).weight_N == pytest.approx(15.719, abs=0.0005)


def test_paper_case_end_pose():
    # the paper's final pose (60, -30) deg is reached after the 0.6 m move in X and Y
    case = fa.load_case(CASE)
    theta, theta_dot, _ = case.make_trajectory().joint_motion(0.5)
    assert np.degrees(theta) == pytest.approx([60.0, -30.0], abs=1e-9)
    assert theta_dot == pytest.approx([0.0, 0.0], abs=1e-12)


@pytest.mark.parametrize("override, fragment", [
    ("links.1.length_m=-0.6", "links.1.length_m: expected a number with 0.001 <= value"),
    ("links.2.wall_ratio=0.6", "links.2.wall_ratio"),
    ("links.1.n_elements=3", "links.1.n_elements: expected a multiple"),
    ("links.1.bending_modes=5", "links.1.bending_modes: expected at most 4"),
    ("simulation.n_time_points=1", "simulation.n_time_points"),
    ("trajectory.duration_s=0", "trajectory.duration_s"),
    ("trajectory.displacement_m=[2.0,2.0]", "leaves the workspace"),
    ("design.lower_m=0.5", "design.lower_m: expected <= design.upper_m"),
    ("simulation.integrater=\"rk4\"", "simulation.integrater: unknown key"),
    ("links.1.tip_mass_kg=\"heavy\"", "links.1.tip_mass_kg: expected a number"),
])
def test_bad_values_name_the_key(override, fragment):
    with pytest.raises(fa.CaseError) as err:
        fa.load_case(CASE, [override])
    message = str(err.value)
    assert fragment in message and "\n" not in message and message.startswith(CASE)


def test_case_reference_is_current():
    with open("docs/case-reference.md") as fh:
        assert fh.read().strip() == case_reference_markdown().strip()
