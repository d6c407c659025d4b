"""The package's layers: imports run one way (downward), no function-level imports of the package, and the
physics core, the case files and the constraint mathematics import without OpenMDAO or matplotlib."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "om_flexarm"
# rank of each layer: a module may import from its own layer and from layers of lower rank only
RANK = {"model": 0, "spatial": 0, "constraints": 0, "case": 1, "components": 2, "problem": 3, "figures": 4,
        "sweep": 5, "reproduction": 5, "cli": 6, "__main__": 7}


def _layer(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0].removesuffix(".py") if len(rel.parts) > 1 or rel.name != "__init__.py" else "__init__"


def _package_imports(path: Path):
    """(line, target layer, at module level) of every import of om_flexarm in ``path``."""
    tree = ast.parse(path.read_text())
    top = set(map(id, tree.body))
    rel = path.relative_to(PACKAGE)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(rel.parts[:-1])[:len(rel.parts) - node.level]
                parts = base + (node.module.split(".") if node.module else [])
                names = [a.name for a in node.names] if not parts else [None]
                for name in names:
                    target = (parts or [name])[0]
                    if not (PACKAGE / target).is_dir() and not (PACKAGE / f"{target}.py").is_file():
                        target = "__init__"        # a name of the flat namespace (om_flexarm/__init__.py)
                    yield node.lineno, target, id(node) in top
            elif node.module and node.module.split(".")[0] == "om_flexarm":
                parts = node.module.split(".")[1:]
                yield node.lineno, parts[0] if parts else "__init__", id(node) in top
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "om_flexarm":
                    parts = a.name.split(".")[1:]
                    yield node.lineno, parts[0] if parts else "__init__", id(node) in top


MODULES = sorted(p for p in PACKAGE.rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_imports_run_downward_at_module_level(path):
    layer = _layer(path)
    for line, target, top_level in _package_imports(path):
        where = f"{path.relative_to(PACKAGE)}:{line}"
        assert top_level, f"{where}: a function-level import of om_flexarm.{target}"
        if layer == "__init__" or target == layer:
            continue
        target_rank = RANK.get(target.removesuffix(".py"), 0 if target == "__init__" else None)
        assert target_rank is not None, f"{where}: import of an unknown layer {target!r}"
        if target == "__init__":
            assert layer in ("cli", "reproduction", "__main__", "sweep"), f"{where}: imports the flat namespace"
            continue
        assert target_rank <= RANK[layer], f"{where}: {layer} imports the higher layer {target}"


BLOCKER = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("openmdao", "matplotlib"):
            raise ImportError(f"blocked: {name}")
sys.meta_path.insert(0, Block())
"""


def test_core_case_and_constraints_import_without_openmdao_and_matplotlib(paper_case_path, tmp_path):
    code = BLOCKER + f"""
sys.path.insert(0, {str(PACKAGE.parent)!r})
import numpy as np
import om_flexarm as fa
import om_flexarm.model, om_flexarm.case, om_flexarm.constraints, om_flexarm.model.fem
case = fa.load_case({str(paper_case_path)!r}, ["simulation.n_time_points=21"])
r = fa.simulate(case)
g = om_flexarm.constraints.constraint_histories(r.stress_Pa, r.deviation_m, 75e6, 1e-3)
print(g.shape, "openmdao" in sys.modules, "matplotlib" in sys.modules)
try:
    fa.build_problem
except ImportError as exc:
    print("lazy:", exc)
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[0] == "(33, 21) False False"
    assert lines[1].startswith("lazy: blocked: openmdao")
