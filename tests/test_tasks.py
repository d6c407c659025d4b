"""Several tasks in one design, and actuator torque limits (issue 13)."""
from pathlib import Path

import numpy as np
import pytest
from openmdao.utils.assert_utils import assert_check_totals

import om_flexarm as fa

CASES = Path(__file__).resolve().parent.parent / "cases"
FAST = ["simulation.n_time_points=101"]
# SLSQP's line searches visit designs beyond the small-deformation range (penalty values, warned): expected here
pytestmark = pytest.mark.filterwarnings("ignore:.*returning penalty values:RuntimeWarning")


def _paper_as_tasks(tmp_path, copies: int):
    """The paper's case written as ``copies`` identical [[tasks]] (payload 0: the 1 kg stays on the link)."""
    text = (CASES / "two_link_deploy.toml").read_text()
    head, rest = text.split("[trajectory]", 1)
    tail = rest[rest.index("[model]"):]
    task = ('kind = "cartesian_line"\nduration_s = 0.5\ninitial_joint_angles_deg = [120.0, -150.0]\n'
            'displacement_m = [0.6, 0.6]\n')
    tasks = "".join(f'[[tasks]]\nname = "copy{k}"\n{task}\n' for k in range(copies))
    path = tmp_path / f"tasks{copies}.toml"
    path.write_text(head + tasks + tail)
    return fa.load_case(path, FAST)


def test_a_copied_task_gives_the_single_task_optimum(tmp_path):
    single = fa.run_problem(fa.build_problem(fa.load_case(CASES / "two_link_deploy.toml", FAST), "ks", rho=30.0))
    double = fa.run_problem(fa.build_problem(_paper_as_tasks(tmp_path, 2), "ks", rho=30.0))
    assert single.success and double.success
    assert double.weight_N == pytest.approx(single.weight_N, rel=1e-6)
    np.testing.assert_allclose(double.diameters_mm, single.diameters_mm, rtol=1e-5)
    assert set(double.task_constraint_min) == {"copy0", "copy1"}
    assert double.task_constraint_min["copy0"] == pytest.approx(double.task_constraint_min["copy1"], abs=1e-12)


def test_one_task_of_the_tasks_form_is_the_paper_case(tmp_path):
    case = _paper_as_tasks(tmp_path, 1)
    paper = fa.load_case(CASES / "two_link_deploy.toml", FAST)
    a, b = fa.simulate(case.for_task(0)), fa.simulate(paper)
    np.testing.assert_array_equal(a.deviation_m, b.deviation_m)
    prob = fa.build_problem(case, "ks")
    assert not hasattr(prob.model, "tasks") and hasattr(prob.model, "simulation")
    assert prob.model.task_prefixes == ("",)              # one task: the flat layout of the paper's case


def test_totals_of_a_multi_task_problem():
    case = fa.load_case(CASES / "two_link_pick_and_place.toml", ["simulation.n_time_points=51"])
    prob = fa.build_problem(case, "ks", rho=30.0, fd_form="central", fd_step=1e-5)
    prob.set_val("design.D", [60.0, 50.0, 40.0, 30.0], units="mm")
    prob.run_model()
    assert prob.model.task_prefixes == ("tasks.deploy.", "tasks.return.", "tasks.short.")
    data = prob.check_totals(method="fd", form="central", step=1e-5, step_calc="rel_element", out_stream=None)
    assert_check_totals(data, atol=1e-6, rtol=2e-4)


def test_the_three_task_example_converges_feasible_on_the_fine_grid():
    case = fa.load_case(CASES / "two_link_pick_and_place.toml", FAST)
    result = fa.run_problem(fa.build_problem(case, "ks", rho=50.0))
    assert result.success
    assert result.fine_constraint_min >= -2e-3            # KS-50 is conservative; the fine grid agrees
    assert result.critical_task == "short"                # the fast short move governs the design
    single = fa.run_problem(fa.build_problem(fa.load_case(CASES / "two_link_deploy.toml", FAST), "ks", rho=50.0))
    assert result.weight_N > single.weight_N              # the duty cycle needs a heavier arm than the deployment


def test_a_torque_limit_below_the_optimum_peak_is_met_or_reported(tmp_path):
    """A peak-torque limit at the shoulder 5 % below the unconstrained optimum's peak torque there: the
    optimiser either ends feasible with the limit active, or reports the problem infeasible naming it."""
    case = fa.load_case(CASES / "two_link_deploy.toml", FAST)
    free = fa.run_problem(fa.build_problem(case, "ks", rho=30.0))
    peak = float(np.max(np.abs(fa.simulate(case, np.array(free.diameters_mm) * 1e-3).torques_Nm[:, 0])))
    limit = 0.95 * peak
    limited_case = fa.load_case(CASES / "two_link_deploy.toml", FAST + [f"actuators.peak_torque_Nm=[{limit!r}, 0.0]"])
    assert limited_case.actuators.limited("peak") == (0,)
    result = fa.run_problem(fa.build_problem(limited_case, "ks", rho=30.0))
    if result.success:
        r = fa.simulate(limited_case, np.array(result.diameters_mm) * 1e-3)
        shoulder = float(np.max(np.abs(r.torques_Nm[:, 0])))
        assert shoulder <= limit * (1 + 1e-3)
        assert shoulder >= limit * (1 - 2e-2)             # the limit is active
        assert result.fine_constraint_min >= -2e-3
    else:      # infeasible: reported as such, the violated constraints named with their margins
        assert "infeasible at the final design" in result.message
        violated = {label: v for label, v in result.fine_active_constraints.items() if v < 0}
        assert violated and all(label in result.message for label in violated), result.message


def test_a_tasks_case_asked_for_its_task_again_adds_the_payload_once():
    # for_task of a task's case (as the advisor, the figures and the fine-grid check may ask) is that case:
    # asking twice once added the payload twice (simulate --basis-check compared the short move's response
    # with a 0.5 kg heavier arm's)
    case = fa.load_case(CASES / "two_link_pick_and_place.toml")
    for task in case.task_list:
        once = case.for_task(task.name)
        assert once.for_task(0) is once and once.for_task(task.name) is once
        assert once.links[-1].tip_mass_kg == pytest.approx(case.links[-1].tip_mass_kg + task.payload_kg, abs=0)
