"""Case files load into validated dataclasses; bad values get one-line errors naming the key."""
import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.case import case_reference_markdown
from om_flexarm.reproduction import PAPER_TABLE1


def test_the_package_under_test_is_this_repository(repo_root):
    # conftest.py puts the repository first on sys.path: from any folder the tests exercise this checkout
    assert fa.__file__ == str(repo_root / "om_flexarm" / "__init__.py")


def test_paper_designs(paper_case, paper_designs):
    # the case file starts from the paper's 50 mm design; Table 1 has four rows of four diameters
    np.testing.assert_array_equal(paper_case.initial_diameters_m, paper_designs["initial"].diameters_m)
    assert list(paper_designs) == ["initial", *PAPER_TABLE1]
    assert all(d.diameters_m.shape == (4,) and not d.diameters_m.flags.writeable for d in paper_designs.values())


def test_paper_case_weights(paper_case, mcc_design):
    # Table 1 of the paper: the MCC optimum weighs 15.719 N; the 50 mm initial design 22.47 N (g = 9.81).
    assert paper_case.arm().weight_N == pytest.approx(22.47, abs=0.005)
    assert paper_case.arm(mcc_design.diameters_m).weight_N == pytest.approx(mcc_design.weight_N, abs=0.0005)


def test_paper_case_end_pose(paper_case):
    # the paper's final pose (60, -30) deg is reached after the 0.6 m move in X and Y
    theta, theta_dot, _ = paper_case.make_trajectory().joint_motion(0.5)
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
def test_bad_values_name_the_key(override, fragment, paper_case_path):
    with pytest.raises(fa.CaseError) as err:
        fa.load_case(paper_case_path, [override])
    message = str(err.value)
    assert fragment in message and "\n" not in message and message.startswith(str(paper_case_path))


def test_case_reference_is_current(repo_root):
    assert (repo_root / "docs" / "case-reference.md").read_text().strip() == case_reference_markdown().strip()
