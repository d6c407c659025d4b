"""Issue 20, items 1-5, 8, 11 and 16: a settle window that thinned out the motion's samples, `simulate` of a
multi-task case, margins and outputs that contradicted each other, a setting accepted and dropped, and
messages that were tracebacks or misleading."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm import cli
from om_flexarm.cli import main
from om_flexarm.problem.run import fine_grid_check, response_constraints

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "two_link_deploy.toml"
PICK = ROOT / "cases" / "two_link_pick_and_place.toml"
PICK_D_MM = "72.746,57.748,44.049,30.122"          # the design: task short is the critical one
CHEAP = ["simulation.n_time_points=31"]
EXIT_NOT_CONVERGED, EXIT_INFEASIBLE = 3, 4          # optimize's documented exit statuses (optimize --help)


def one_error_line(capsys, argv) -> str:
    code = main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("om-flexarm: error: "), captured.err
    assert "Traceback" not in captured.err
    return lines[0]


# ---------------------------------------------------------------------------------- 1. the settle window

def test_a_settle_window_keeps_the_motions_samples_and_adds_its_own():
    plain = fa.load_case(CASE)
    settled = fa.load_case(CASE, ["simulation.settle_time_s=20"])
    T, n_t = plain.duration_s, plain.simulation.n_time_points
    motion = np.linspace(0.0, T, n_t)                  # the motion's grid, independent of the code's
    h = T / (n_t - 1)
    grid = settled.time_grid_s
    assert np.allclose(grid[:n_t], motion, rtol=0, atol=1e-12 * T)
    assert np.allclose(np.diff(grid), h, rtol=1e-9)                        # the window at the motion's spacing
    assert grid[-1] >= T + 20.0 - 1e-9 and grid[-1] < T + 20.0 + h        # the whole window, at most h more
    r0, r1 = fa.simulate(plain), fa.simulate(settled)
    assert len(r1.t_s) == len(grid) and np.allclose(r1.t_s, grid)
    # the motion's peak is still sampled: a window can only add samples, never lower the maximum
    assert np.max(r1.deviation_m) >= np.max(r0.deviation_m)
    assert np.allclose(r1.deviation_m[:n_t], r0.deviation_m, rtol=1e-9, atol=1e-15)


def test_the_settle_window_in_the_optimisation_chain_and_its_finer_grids():
    settled = fa.load_case(CASE, ["simulation.settle_time_s=0.05", *CHEAP])
    prob = fa.build_problem(settled, "mcc")
    prob.run_model()
    t = prob.get_val("simulation.t")
    assert len(t) == settled.n_output_points and np.allclose(t, settled.time_grid_s)
    fine = fa.problem.fine_case(settled)                 # 10x finer: every sample of the coarse grid is on it
    assert np.allclose(fine.time_grid_s[::10], settled.time_grid_s, rtol=0, atol=1e-12)


# -------------------------------------------------------------------------- 2. simulate of a multi-task case

def test_simulate_of_a_multi_task_case_reports_every_task_and_marks_the_critical_one(capsys):
    # the numbers were measured on the clamped-free basis, the default before issue 22
    paper_basis = 'links.*.basis="clamped-free"'
    assert main(["simulate", str(PICK), "--diameters-mm", PICK_D_MM, "--set", paper_basis, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    case = fa.load_case(PICK, [paper_basis])
    names = [t.name for t in case.task_list]
    assert set(out["tasks"]) == set(names) and out["critical_task"] == "short"
    d = np.array([float(x) for x in PICK_D_MM.split(",")]) * 1e-3
    for name in names:              # each task's numbers are that task's own simulation, done here by hand
        r = fa.simulate(case.for_task(name), d)
        assert out["tasks"][name]["max_deviation_m"] == pytest.approx(float(np.max(r.deviation_m)), rel=1e-12)
        assert out["tasks"][name]["critical"] is (name == "short")
    assert out["tasks"]["short"]["max_deviation_m"] == pytest.approx(0.999e-3, abs=1e-6)   # the 0.999 mm
    assert main(["simulate", str(PICK), "--diameters-mm", PICK_D_MM]) == 0
    text = capsys.readouterr().out
    assert "critical task short" in text and all(f"task {n}" in text for n in names)
    assert "task short (critical)" in text


def test_simulate_task_names_one_task_and_refuses_an_unknown_one(capsys):
    assert main(["simulate", str(PICK), "--diameters-mm", PICK_D_MM, "--task", "return", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    case = fa.load_case(PICK)
    r = fa.simulate(case.for_task("return"), np.array([float(x) for x in PICK_D_MM.split(",")]) * 1e-3)
    assert out["task"] == "return" and out["max_deviation_m"] == pytest.approx(float(np.max(r.deviation_m)))
    line = one_error_line(capsys, ["simulate", str(PICK), "--task", "bogus"])
    assert "--task 'bogus'" in line and "deploy, return, short" in line


# ----------------------------------------------------------------------------------- 3. the three margins

@pytest.fixture(scope="module")
def pick_result():
    case = fa.load_case(PICK, ["simulation.n_time_points=51"])
    return case, fa.run_problem(fa.build_problem(case, "ks", maxiter=3, move_limit=None))


def test_each_margin_is_the_number_it_is_named(pick_result):
    case, result = pick_result
    d = np.asarray(result.diameters_mm) * 1e-3
    sampled, fine = {}, {}
    for task in case.task_list:     # recomputed outside the problem: the sampled and the fine-grid minimum
        one = case.for_task(task.name)
        sampled[task.name] = float(np.min(response_constraints(one, fa.simulate(one, d), d)[0]))
        fine[task.name] = fine_grid_check(one, d)["fine_constraint_min"]
    assert result.task_sampled_constraint_min == pytest.approx(sampled, abs=1e-9)
    assert result.task_fine_constraint_min == pytest.approx(fine, abs=1e-9)
    assert result.sampled_constraint_min == pytest.approx(min(sampled.values()), abs=1e-9)
    assert result.fine_constraint_min == pytest.approx(min(fine.values()), abs=1e-9)
    assert result.critical_task == min(fine, key=fine.get)
    # the aggregated constraint of KS-50 is a conservative envelope: below the sampled minimum of each task
    for name in sampled:
        assert result.task_constraint_min[name] <= sampled[name] + 1e-12


def test_the_summary_names_each_kind_of_margin(pick_result, capsys, monkeypatch):
    case, result = pick_result
    monkeypatch.setattr(cli, "run_problem", lambda prob: result)
    monkeypatch.setattr(cli, "build_problem", lambda *a, **k: None)
    main(["optimize", str(PICK), "--aggregation", "ks", "--quiet"])
    text = capsys.readouterr().out
    assert "aggregated constraint" in text and "sampled minimum" in text and "fine-grid minimum" in text
    tasks = next(line for line in text.splitlines() if line.strip().startswith("tasks"))
    for name in result.task_sampled_constraint_min:
        assert (f"{name} {result.task_sampled_constraint_min[name]:+.2e} / "
                f"{result.task_fine_constraint_min[name]:+.2e}") in tasks
    assert f"{result.critical_task} " in tasks and "(critical)" in tasks
    help_text = cli.build_parser()._subparsers._group_actions[0].choices["optimize"].format_help()
    assert "sampled_constraint_min" in help_text and "fine_constraint_min" in help_text


# ------------------------------------------------------------------- 4. exit statuses, the posture methods

def _fake(**overrides):
    base = dict(success=True, feasible=True, message="m", diameters_mm=[50.0] * 4, weight_N=1.0,
                max_deviation_m=1e-3, fine_max_deviation_m=1e-3, max_abs_stress_Pa=1e6, fine_max_abs_stress_Pa=1e6,
                critical_stress_point="L1E1N0-top", constraint_min=0.0, sampled_constraint_min=0.0,
                fine_constraint_min=0.0, fine_worst_constraint="deviation", fine_n_time_points=2001,
                critical_task="", task_sampled_constraint_min={}, task_fine_constraint_min={}, iterations=1,
                model_evaluations=1, simulations=1, wall_s=0.0, recorder=None, optimizer="SLSQP",
                posture_max_deviation_m=None, posture_max_abs_stress_Pa=None, drives=[], buckling_margin_min=None,
                fatigue_life_h=None, fatigue_checks={}, gains={}, duration_s=0.5)
    base.update(overrides)
    result = SimpleNamespace(**base)
    result.to_dict = lambda: dict(base)
    return result


@pytest.mark.parametrize("success, feasible, code, words", [
    (True, True, 0, "converged:"), (True, False, EXIT_INFEASIBLE, "INFEASIBLE"),
    (False, None, EXIT_NOT_CONVERGED, "NOT converged"), (False, False, EXIT_NOT_CONVERGED, "NOT converged"),
])
def test_infeasible_and_not_converged_have_their_own_exit_status(monkeypatch, capsys, success, feasible, code,
                                                                   words):
    monkeypatch.setattr(cli, "run_problem", lambda prob: _fake(success=success, feasible=feasible))
    monkeypatch.setattr(cli, "build_problem", lambda *a, **k: None)
    assert main(["optimize", str(CASE), "--quiet"]) == code
    assert words in capsys.readouterr().out
    assert (cli.EXIT_NOT_CONVERGED, cli.EXIT_INFEASIBLE) == (EXIT_NOT_CONVERGED, EXIT_INFEASIBLE)
    epilog = cli.EXIT_STATUS_HELP
    assert f"  {EXIT_NOT_CONVERGED}  not converged" in epilog and f"  {EXIT_INFEASIBLE}  converged, but" in epilog
    doc = (ROOT / "docs" / "robustness.md").read_text()
    assert f"exit status {EXIT_INFEASIBLE}" in doc and f"exit status {EXIT_NOT_CONVERGED}" in doc


def test_a_converged_but_infeasible_run_is_not_exit_0(capsys):
    # a huge tolerance: SLSQP stops at once, "successfully", at the 50 mm start, which deviates 1.5 mm
    code = main(["optimize", str(CASE), "--aggregation", "mcc", "--move-limit", "off", "--tol", "1e6",
                 "--set", "simulation.n_time_points=31", "--json", "--quiet"])
    out = json.loads(capsys.readouterr().out)
    assert out["success"] is True and out["feasible"] is False and out["fine_constraint_min"] < 0
    assert code == EXIT_INFEASIBLE


def test_static_postures_numbers_say_which_model_they_come_from(capsys):
    argv = ["optimize", str(CASE), "--method", "static-postures", "--n-postures", "5", "--aggregation", "mcc",
            "--move-limit", "off", "--maxiter", "30", "--set", "simulation.n_time_points=31", "--quiet"]
    main(argv + ["--json"])
    out = json.loads(capsys.readouterr().out)
    d = np.asarray(out["diameters_mm"]) * 1e-3
    case = fa.problem.build.posture_case(fa.load_case(CASE, ["simulation.n_time_points=31"]), 5)
    dynamic = fine_grid_check(case, d)          # the dynamic check, by hand
    assert out["method"] == "static-postures"
    assert out["max_deviation_m"] == pytest.approx(dynamic["fine_max_deviation_m"], rel=1e-12)
    assert out["posture_max_deviation_m"] is not None
    assert out["posture_max_deviation_m"] != pytest.approx(out["max_deviation_m"], rel=1e-3)
    main(argv)
    text = capsys.readouterr().out
    assert text.startswith("case two_link_deploy: mcc, method static-postures (5 postures)")
    assert "in the posture model" in text and "dynamic" in text


# ------------------------------------------------------------------------- 5. one source for each setting

def _rho(prob) -> float:
    return float(prob.model.aggregate.options["rho"])


def test_rho_given_either_way_is_the_same_run_and_two_values_are_refused():
    case = fa.load_case(CASE, CHEAP)
    assert _rho(fa.build_problem(case, "ks", aggregation_options={"rho": 30})) == 30.0
    assert _rho(fa.build_problem(case, "ks", rho=30)) == 30.0
    assert _rho(fa.build_problem(case, "ks", rho=30, aggregation_options={"rho": 30})) == 30.0
    assert _rho(fa.build_problem(case, "ks")) == 50.0
    with pytest.raises(ValueError, match=r"rho = 40 and aggregation_options\['rho'\] = 30"):
        fa.build_problem(case, "ks", rho=40, aggregation_options={"rho": 30})
    with pytest.warns(DeprecationWarning, match="pass rho"):      # the old name, the same settings
        assert _rho(fa.build_problem(case, "ks", ks_rho=30, aggregation_options={"rho": 30})) == 30.0
    with pytest.warns(DeprecationWarning), \
            pytest.raises(ValueError, match=r"ks_rho = 40 and aggregation_options\['rho'\] = 30"):
        fa.build_problem(case, "ks", ks_rho=40, aggregation_options={"rho": 30})
    group = fa.ArmDesignGroup(case=case, aggregation="ks", aggregation_options={"rho": 30})
    assert group.settings["rho"] == 30.0


# ----------------------------------------------------------------- 8. exact derivatives where there are none

@pytest.mark.parametrize("extra, words", [
    (["--set", 'simulation.integrator="LSODA"'], "simulation.integrator"),
    (["--method", "static-postures"], "method 'dynamic'"),
])
def test_exact_derivatives_where_there_are_none_is_one_line(capsys, extra, words):
    line = one_error_line(capsys, ["optimize", str(CASE), "--derivatives", "exact", *extra])
    assert "--derivatives exact" in line and words in line


def test_build_problem_refuses_exact_derivatives_before_building():
    case = fa.load_case(CASE, ['simulation.integrator="LSODA"'])
    with pytest.raises(ValueError, match="simulation.integrator: derivatives 'exact' need"):
        fa.build_problem(case, derivatives="exact")


# ------------------------------------------------------------------------------- 11. misleading messages

def test_a_recording_under_a_regular_file_says_so(capsys, tmp_path):
    base = tmp_path / "base.toml"
    base.write_text("x")
    line = one_error_line(capsys, ["optimize", str(CASE), "--record", str(base / "x.sql")])
    assert "is a file, not a folder" in line and "another run" not in line


def test_a_dense_spacing_too_small_names_the_option(capsys):
    line = one_error_line(capsys, ["optimize", str(CASE), "--aggregation", "critical-points",
                                   "--dense-spacing-s", "1e-300"])
    assert line.startswith("om-flexarm: error: --dense-spacing-s 1e-300:") and len(line) < 300
    assert "n_time_points" not in line


def test_sweep_out_a_regular_file_fails_at_once(capsys, tmp_path):
    base = tmp_path / "base.toml"
    base.write_text("x")
    sweep = ROOT / "studies" / "sweeps" / "pareto_duration.toml"
    line = one_error_line(capsys, ["sweep", str(sweep), "--out", str(base)])
    assert f"--out {base}: expected a results folder, it is a file" in line


def test_sweep_exit_status_matches_its_help():
    from om_flexarm.sweep import cli as sweep_cli

    def report(total, ok, failed=0, lost=0):
        return SimpleNamespace(total=total, ok=ok, failed=failed, lost=lost)
    assert sweep_cli.sweep_exit_status(report(4, 4)) == 0
    assert sweep_cli.sweep_exit_status(report(4, 3, failed=1)) == 1
    assert sweep_cli.sweep_exit_status(report(4, 3, lost=1)) == 1
    assert sweep_cli.sweep_exit_status(report(4, 2)) == sweep_cli.EXIT_UNFINISHED == 3     # --limit 2, 0 failed
    assert "1 when some failed" in sweep_cli.EXAMPLES and "3 when none failed but some are not run" \
        in sweep_cli.EXAMPLES.replace("\n", " ")


# ---------------------------------------------------------------------------------------------- 16. smaller

def test_the_optimiser_label_and_its_restart_count_agree():
    from om_flexarm.problem.move_limit import MoveLimitedSLSQP
    from om_flexarm.problem.run import optimizer_label
    driver = SimpleNamespace(options={"optimizer": MoveLimitedSLSQP(0.2, 3)})
    assert optimizer_label(driver) == "SLSQP, move limit 0.2, up to 3 confirming restarts"


def test_the_run_script_offers_exact_derivatives():
    run = subprocess.run([sys.executable, str(ROOT / "cases" / "two_link_deploy.py"), "--help"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and "exact" in run.stdout.split("--derivatives", 1)[1].split("\n")[0]


def test_argparse_usage_before_a_one_line_option_error_is_documented(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["optimize", str(CASE), "--tol", "x"])
    err = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2 and err[0].startswith("usage: om-flexarm optimize")
    assert err[-1].startswith("om-flexarm optimize: error: argument --tol")
    doc = " ".join((ROOT / "docs" / "robustness.md").read_text().split())
    assert "argparse prints its usage block before the one-line error" in doc


@pytest.mark.parametrize("argv, name", [
    (["optimize", str(CASE), "--n-postures", "5"], "--n-postures"),
    (["optimize", str(CASE), "--move-limit", "off", "--confirm-restarts", "2"], "--confirm-restarts"),
    (["table1", str(CASE), "--move-limit", "off", "--confirm-restarts", "1"], "--confirm-restarts")])
def test_an_option_the_others_would_ignore_is_refused(argv, name, capsys, tmp_path, monkeypatch):
    """Item 5's class: a setting accepted and then dropped.  --postures with the dynamic method and confirming
    restarts without the move limit were ignored; now one line naming the option, exit 2, before any work."""
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"om-flexarm: error: {name}:")
    assert not list(tmp_path.iterdir())                       # nothing written: refused before any work


def test_build_problem_refuses_the_settings_it_would_ignore(paper_case):
    with pytest.raises(ValueError, match=r"^n_postures: .*with method 'dynamic' expected none, got 5$"):
        fa.build_problem(paper_case, n_postures=5)
    with pytest.raises(ValueError, match=r"^confirm_restarts: .*move_limit None .* got 2$"):
        fa.build_problem(paper_case, move_limit=None, confirm_restarts=2)
    # the same settings where they apply are taken
    prob = fa.build_problem(paper_case, method="static-postures", n_postures=5, move_limit=None, confirm_restarts=0)
    assert prob.model.options["case"].simulation.n_time_points == 5
