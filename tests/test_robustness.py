"""Nothing crashes, nothing hangs, nothing silently wrong (issue 11): each break found is a test here.

Case files that are not case files, values the schema accepts but the model cannot honour, command-line
options, the library API, the validity range and the JSON output.  docs/robustness.md names these tests."""
import json
import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.cli import main
from om_flexarm.case.loading import MAX_CASE_BYTES

ROOT = Path(__file__).resolve().parents[1]
CASE = str(ROOT / "cases" / "two_link_deploy_horizontal.toml")
FAILING = ["links.*.outer_diameters_m=[0.005,0.005]", "model.gravity_m_s2=[0.0,-9.81]"]


def one_line_error(capsys, argv, code=2):
    """Run the command line; exactly one line on stderr starting 'om-flexarm', no traceback."""
    capsys.readouterr()
    assert main(argv) == code
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("om-flexarm") and len(lines[0]) <= 500, err
    assert "Traceback" not in err
    return out, lines[0]


# --- files that are not case files -------------------------------------------------------------------

@pytest.mark.parametrize("make, fragment", [
    (lambda d: "/dev/zero", "not a regular file"),
    (lambda d: "/dev/urandom", "not a regular file"),
    (lambda d: str(d), "not a regular file"),
    (lambda d: (os.mkfifo(d / "fifo"), str(d / "fifo"))[1], "not a regular file"),
    (lambda d: ((d / "big.toml").write_text("#" * (MAX_CASE_BYTES + 1)), str(d / "big.toml"))[1], "bytes"),
    (lambda d: ((d / "rnd.toml").write_bytes(bytes(range(128, 256)) * 4), str(d / "rnd.toml"))[1], "not UTF-8"),
    (lambda d: ((d / "lat.toml").write_bytes('name = "café"'.encode("latin-1")), str(d / "lat.toml"))[1],
     "not UTF-8"),
    (lambda d: ((d / "deep.toml").write_text("a = " + "[" * 5000), str(d / "deep.toml"))[1], "nested too deeply"),
    (lambda d: ((d / "dig.toml").write_text("a = " + "1" * 5000), str(d / "dig.toml"))[1], "digits"),
])
def test_files_that_are_not_case_files_are_one_line(tmp_path, make, fragment):
    path = make(tmp_path)
    with pytest.raises(fa.CaseError) as err:
        fa.load_case(path)
    message = str(err.value)
    assert fragment in message and "\n" not in message and len(message) < 300, message


# --- values the schema accepts are values the model honours ----------------------------------------------

@pytest.mark.parametrize("override", [
    "links.*.density_kg_m3=1e-300", "links.*.density_kg_m3=1e-6", "links.*.length_m=1e-300",
    "links.*.outer_diameters_m=[1e-300,1e-300]", "simulation.max_step_s=1e-300", "links.*.youngs_modulus_Pa=1e-300",
    "trajectory.duration_s=1e-300", "links.1.n_elements=" + "1" * 400, "links.1.n_elements=" + "1" * 5000,
    "links.1.length_m=" + "9" * 400, "design.lower_m=1e-300",
])
def test_values_the_model_cannot_honour_are_refused_by_the_schema(override):
    with pytest.raises(fa.CaseError) as err:
        fa.load_case(CASE, [override])
    assert "\n" not in str(err.value) and len(str(err.value)) < 300


def test_trapezoidal_needs_the_compiled_kernel_one_line():
    with pytest.raises(fa.CaseError, match=r"simulation.kernel: expected 'compiled' with integrator 'trapezoidal'"):
        fa.load_case(CASE, ['simulation.integrator="trapezoidal"', 'simulation.kernel="numpy"'])


def test_a_huge_value_is_cut_in_the_message():
    with pytest.raises(fa.CaseError) as err:
        fa.load_case(CASE, ["links.1.outer_diameters_m=" + "[" + ",".join(["1e9"] * 100000) + "]"])
    assert len(str(err.value)) < 300


def test_full_width_digits_are_not_a_link_number():
    with pytest.raises(fa.CaseError, match="link index expected"):
        fa.load_case(CASE, ["links.\uff11.length_m=1.0"])


# --- the budget and the validity range ----------------------------------------------------------------------

# rk4, the explicit scheme: its stable step (set by the stiffest coupled frequency) is what the budget bounds
RK4 = ['simulation.integrator="rk4"', "simulation.max_step_s=1e-4"]

@pytest.mark.parametrize("overrides, key", [
    (["simulation.max_step_s=1e-7", "simulation.settle_time_s=1e3"], "simulation.max_step_s"),
    (["simulation.n_time_points=1000000", "links.*.n_elements=512"], "simulation.n_time_points"),
    (["links.*.density_kg_m3=1.0", "links.*.youngs_modulus_Pa=1e13", "simulation.settle_time_s=1e3", *RK4],
     "stiffest coupled frequency"),
])
def test_over_budget_is_refused_at_once_naming_the_key(overrides, key, capsys):
    case = fa.load_case(CASE, overrides)
    with pytest.raises(fa.BudgetError, match=key):
        fa.simulate(case)
    with pytest.raises(fa.BudgetError, match=key):
        fa.build_problem(case)
    _, line = one_line_error(capsys, ["simulate", CASE] + [a for o in overrides for a in ("--set", o)])
    assert "above the budget" in line and key in line


def test_budget_is_overridable_and_long_runs_warn(monkeypatch):
    case = fa.load_case(CASE, RK4)
    monkeypatch.setenv("OM_FLEXARM_MAX_STEPS", "1000")
    with pytest.raises(fa.BudgetError, match="OM_FLEXARM_MAX_STEPS"):
        fa.simulate(case)
    monkeypatch.delenv("OM_FLEXARM_MAX_STEPS")
    monkeypatch.setenv("OM_FLEXARM_WARN_SECONDS", "1e-3")
    from om_flexarm.model.budget import LongRunWarning
    with pytest.warns(LongRunWarning, match="will take long"):
        fa.simulate(case)
    monkeypatch.setenv("OM_FLEXARM_MAX_MEMORY_BYTES", "lots")
    with pytest.raises(fa.BudgetError, match="OM_FLEXARM_MAX_MEMORY_BYTES: expected a positive number"):
        fa.simulate(case)


def test_hundred_one_element_links_warn_before_they_start(monkeypatch):
    """100 one-element links ran 210 s with no output: now the estimate warns before the integration (and a
    tight budget refuses it at once); the long simulation itself is not run here."""
    text = Path(CASE).read_text()
    head, links = text.split("[[links]]", 1)[0], "[[links]]" + text.split("[[links]]", 1)[1].split("[trajectory]")[0]
    link = links.split("[[links]]")[1]
    import re
    link = re.sub(r"n_elements = \d+", "n_elements = 1", link)
    link = re.sub(r"outer_diameters_m = \[[^\]]*\]", "outer_diameters_m = [0.05]", link)
    rest = "[trajectory]" + text.split("[trajectory]", 1)[1]
    rest = re.sub(r'kind = "cartesian_line"', 'kind = "joint_cycloidal"', rest)
    rest = re.sub(r"initial_joint_angles_deg = \[[^\]]*\]", "initial_joint_angles_deg = [" +
                  ",".join(["1.0"] * 100) + "]\nfinal_joint_angles_deg = [" + ",".join(["2.0"] * 100) + "]", rest)
    path = Path(os.environ.get("TMPDIR", "/tmp")) / f"hundred_{os.getpid()}.toml"
    path.write_text(head + ("[[links]]" + link) * 100 + rest)
    try:
        case = fa.load_case(path, RK4)          # the run that took 210 s was rk4's
    finally:
        path.unlink()
    monkeypatch.setenv("OM_FLEXARM_MAX_STEPS", "10")
    from om_flexarm.model.budget import checked_dynamics, seconds, _sizes
    from om_flexarm.model.integration import fixed_substeps
    with pytest.raises(fa.BudgetError, match="integration steps"):
        fa.simulate(case)
    monkeypatch.delenv("OM_FLEXARM_MAX_STEPS")
    n_state = _sizes(case.arm(), case.simulation)[2]
    assert seconds(5000, n_state, case.simulation) > 30.0      # the default threshold warns for it
    from om_flexarm.model.budget import LongRunWarning
    with pytest.warns(LongRunWarning, match="will take long"):     # before the integration starts
        checked_dynamics(case.arm(), case.make_trajectory(), case.simulation, None, fixed_substeps)


def test_deformation_beyond_the_small_range_is_not_a_result(capsys):
    case = fa.load_case(CASE, ["links.*.length_m=5.0", "links.*.outer_diameters_m=[0.01,0.01]"])
    with pytest.raises(fa.ValidityError, match="small-deformation range"):
        fa.simulate(case)
    one_line_error(capsys, ["simulate", CASE, "--set", "links.*.length_m=5.0", "--set",
                            "links.*.outer_diameters_m=[0.01,0.01]", "--json"])
    ok = fa.simulate(fa.load_case(CASE))
    assert ok.deformation_ratio < 0.01


# --- the library API ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("call, name", [
    (lambda: fa.load_case({"name": "x"}), "path"), (lambda: fa.load_case(None), "path"),
    (lambda: fa.load_case(3), "path"), (lambda: fa.load_case(CASE, [None]), r"overrides\[0\]"),
    (lambda: fa.load_case(CASE, "a=b"), "overrides"), (lambda: fa.simulate(None), "case"),
    (lambda: fa.simulate(fa.load_case(CASE), "abc"), "diameters"),
])
def test_api_misuse_is_a_one_line_type_error_naming_the_argument(call, name):
    with pytest.raises(TypeError, match=f"^{name}: expected") as err:
        call()
    assert "\n" not in str(err.value)


def test_load_case_takes_a_bytes_path():
    assert fa.load_case(os.fsencode(CASE)).name == "two_link_deploy_horizontal"


@pytest.mark.parametrize("kwargs", [{"rho": -5.0}, {"rho": math.nan}, {"fd_step": 0.0}, {"fd_step": -1e-6},
                                    {"first_step_mm": 0.0}, {"first_step_mm": -1.0}, {"tol": math.inf},
                                    {"maxiter": 0}])
def test_build_problem_refuses_bad_settings(kwargs):
    with pytest.raises(ValueError, match=f"^{next(iter(kwargs))}: expected"):
        fa.build_problem(fa.load_case(CASE), "ks", **kwargs)


def test_a_recorded_problem_runs_once(tmp_path):
    prob = fa.build_problem(fa.load_case(CASE, ["simulation.n_time_points=21"]), "mcc",
                            recorder=tmp_path / "r.sql", maxiter=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fa.run_problem(prob)
    with pytest.raises(RuntimeError, match="run already"):
        fa.run_problem(prob)


# --- command-line options validated before any work ---------------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["optimize", CASE, "--rho", "0"], ["optimize", CASE, "--rho", "nan"], ["optimize", CASE, "--rho", "inf"],
    ["optimize", CASE, "--rho", "-5"], ["optimize", CASE, "--maxiter", "-1"], ["optimize", CASE, "--maxiter", "0"],
    ["optimize", CASE, "--maxiter", "9" * 40], ["optimize", CASE, "--tol", "-1"], ["optimize", CASE, "--tol", "nan"],
    ["simulate", CASE, "--diameters-mm", "1_0,50,50,50"], ["simulate", CASE, "--diameters-mm", "\uff15\uff10,50,50,50"],
    ["simulate", CASE, "--diameters-mm", "nan,50,50,50"], ["simulate", CASE, "--diameters-mm", "-5,50,50,50"],
    ["plot", CASE, "--scale", "nan"], ["animate", CASE, "--scale", "0"],
])
def test_bad_options_exit_2_before_any_work(argv, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "error: argument" in err


@pytest.mark.parametrize("argv", [
    lambda d: ["animate", CASE, "--out-dir", CASE],
    lambda d: ["plot", CASE, "--out-dir", CASE],
    lambda d: ["table1", CASE, "--doc", "/proc/no/doc.md", "--maxiter", "1"],
    lambda d: ["table1", CASE, "--doc", str(d), "--maxiter", "1"],
    lambda d: ["table1", CASE, "--doc", str(d / "doc.md"), "--record-dir", CASE, "--maxiter", "1"],
    lambda d: ["optimize", CASE, "--record", "/proc/no/run.sql", "--maxiter", "1"],
    lambda d: ["optimize", CASE, "--record", str(d), "--maxiter", "1"],
    lambda d: ["optimize", CASE, "--record", "", "--maxiter", "1"],
])
def test_unwritable_places_are_one_line_before_any_work(argv, tmp_path, capsys):
    out, line = one_line_error(capsys, argv(tmp_path))
    assert out == "" and "error" in line


def test_diameters_beyond_the_schema_are_one_line(capsys):
    out, line = one_line_error(capsys, ["simulate", CASE, "--diameters-mm", "1e9,50,50,50"])
    assert "expected outer diameters in m from 0.0001 to 10" in line and out == ""


def test_simulate_notes_diameters_outside_the_bounds_and_json_is_json(capsys):
    capsys.readouterr()
    assert main(["simulate", CASE, "--diameters-mm", "300,50,50,50", "--json"]) == 0
    out, err = capsys.readouterr()
    assert "outside the design bounds" in err and len(err.strip().splitlines()) == 1
    json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))


def test_failed_final_design_gives_json_without_nan(capsys):
    capsys.readouterr()
    code = main(["optimize", CASE, "--aggregation", "mcc", "--maxiter", "2", "--json", "--quiet"]
                + [a for o in FAILING for a in ("--set", o)])
    out, err = capsys.readouterr()
    assert code == 3                 # not converged (optimize --help: exit status)
    data = json.loads(out.strip().splitlines()[-1], parse_constant=lambda c: pytest.fail(f"{c} in JSON"))
    assert data["success"] is False


def test_table1_exit_status_says_whether_any_run_succeeded(tmp_path, capsys, monkeypatch):
    import om_flexarm.cli as cli

    class Run:
        def __init__(self, success):
            self.success, self.recorder = success, None

        def to_dict(self):
            return {"success": self.success, "weight_N": math.nan}

    for outcomes, code in (((False, False), 1), ((False, True), 0)):
        monkeypatch.setattr(cli, "run_table1", lambda *a, **k: {f"r{i}": Run(o) for i, o in enumerate(outcomes)})
        monkeypatch.setattr(cli, "write_reproduction", lambda *a, **k: None)
        assert main(["table1", CASE, "--doc", str(tmp_path / "doc.md"), "--json"]) == code
        json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"{c} in JSON"))


@pytest.mark.slow
def test_table1_exits_nonzero_when_every_run_fails(tmp_path, capsys):
    code = main(["table1", CASE, "--doc", str(tmp_path / "doc.md"), "--maxiter", "1", "--quiet"]
                + [a for o in FAILING for a in ("--set", o)])
    assert code == 1
