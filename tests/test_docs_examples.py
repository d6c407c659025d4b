"""The README's run script and docs/recorded-cases.md's example run as written; docs/index.md links."""
import re
import shutil
import subprocess
import sys


def _python_blocks(path):
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


def test_readme_run_script_then_recorded_cases_example(tmp_path, repo_root, paper_case_path):
    (tmp_path / "cases").mkdir()
    shutil.copy(paper_case_path, tmp_path / "cases")
    script = _python_blocks(repo_root / "README.md")[0]
    assert len(script.strip().splitlines()) <= 10
    run = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr
    assert run.stdout.splitlines()[-1].startswith("True 16.86")
    assert {"fig2_design_history.png", "design_filmstrip.png", "design_margin_map.png"} <= {
        p.name for p in (tmp_path / "figures").iterdir()}
    example = _python_blocks(repo_root / "docs" / "recorded-cases.md")[0]
    run = subprocess.run([sys.executable, "-c", example], cwd=tmp_path, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr
    assert "-> 16.86" in run.stdout and re.search(r"max deviation (1\.000|0\.999)\d mm", run.stdout)
    assert "two_link_deploy ('D11', 'D12', 'D21', 'D22')" in run.stdout


def test_index_links_the_docs_of_this_issue(repo_root):
    text = (repo_root / "docs" / "index.md").read_text()
    for name in ("theory", "verification", "reproduction", "performance", "aggregation", "case-reference",
                 "recorded-cases", "robustness"):
        assert f"]({name}.md)" in text
    for name in ("theory", "reproduction", "case-reference", "recorded-cases", "robustness"):
        assert (repo_root / "docs" / f"{name}.md").is_file()
