"""The optimize, plot and table1 subcommands, the run script and its N2 diagram."""
import json
import subprocess
import sys

import pytest

from om_flexarm.cli import main


@pytest.fixture(scope="module")
def case_file(horizontal_case_path):
    return str(horizontal_case_path)


def test_optimize_json_then_plot(tmp_path, capsys, monkeypatch, case_file):
    monkeypatch.chdir(tmp_path)
    record = tmp_path / "ks10.sql"
    assert main(["optimize", case_file, "--aggregation", "ks", "--rho", "10", "--record", str(record), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("weight_N", "diameters_mm", "iterations", "success", "max_deviation_m", "max_abs_stress_Pa",
                "model_evaluations", "wall_s"):
        assert key in out
    assert out["success"] is True
    assert out["weight_N"] == pytest.approx(14.680, rel=1e-3)
    assert len(out["diameters_mm"]) == 4
    assert main(["plot", str(record), "--out-dir", str(tmp_path / "figs")]) == 0
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == [
        "fig2_design_history.png", f"fig3_stress_{out['critical_stress_point']}.png", "fig4_deviation.png",
        "ks10_filmstrip.png", "ks10_margin_map.png"]      # Fig. 3 at the optimum's most stressed point
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figs", "ks10.sql"]     # no litter


@pytest.mark.parametrize("argv, fragment", [
    (["optimize", "{tmp}/missing.toml"], "cannot read the case file"),
    (["optimize", "{case}", "--set", "links.1.length_m=-1"], "links.1.length_m"),
    (["plot", "{tmp}/missing.sql"], "no such recording file"),
])
def test_errors_are_one_line_exit_2(argv, fragment, capsys, case_file, tmp_path):
    assert main([a.format(case=case_file, tmp=tmp_path) for a in argv]) == 2
    err = capsys.readouterr().err.strip()
    assert fragment in err and "\n" not in err


def test_run_script_and_n2_headless(tmp_path, repo_root):
    script = repo_root / "cases" / "two_link_deploy.py"
    run = subprocess.run([sys.executable, "-m", "openmdao", "n2", "--no_browser", str(script)], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "n2.html").stat().st_size > 100_000


def test_run_script_model_components_and_connections(tmp_path, monkeypatch, repo_root):
    """What the N2 diagram shows: the run script's components and their connections."""
    import importlib.util
    from openmdao.visualization.n2_viewer.n2_viewer import _get_viewer_data
    monkeypatch.chdir(tmp_path)
    spec = importlib.util.spec_from_file_location("two_link_deploy", repo_root / "cases" / "two_link_deploy.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    prob = module.make_problem("ks", 30.0, recorder=None)
    prob.final_setup()
    data = _get_viewer_data(prob)
    names = [child["name"] for child in data["tree"]["children"] if child.get("type") != "filler"]
    # the paper's steps in order: geometry/mass, dynamic simulation, recovery, constraint histories, aggregation
    assert names[:6] == ["design", "geometry", "simulation", "recovery", "histories", "aggregate"]
    connections = {(c["src"], c["tgt"]) for c in data["connections_list"]}
    assert {("design.D", "geometry.D"), ("design.D", "simulation.D"), ("geometry.c", "recovery.c"),
            ("simulation.theta", "recovery.theta"), ("simulation.nodal_displacements", "recovery.nodal_displacements"),
            ("recovery.stress", "histories.stress"), ("recovery.deviation", "histories.deviation"),
            ("histories.g", "aggregate.g")} <= connections


@pytest.mark.slow
def test_table1_command(tmp_path, capsys, case_file):
    doc = tmp_path / "reproduction.md"
    assert main(["table1", case_file, "--doc", str(doc), "--quiet"]) == 0
    text = doc.read_text()
    assert "| MCC | ours |" in text and "fig3_stress_L2E2N1-top.png" in text
    assert (tmp_path / "figures" / "reproduction" / "fig4_deviation.png").is_file()
