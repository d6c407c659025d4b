"""Property: every schema-valid value either simulates or fails with the one-line error, within the budget.

Values are drawn inside each key's declared bounds (om_flexarm.case.SCHEMA: its ends, log-uniform between,
and every choice) for one or two keys of the paper's case, and given to `om-flexarm simulate --json` as
--set overrides.  Either the exit status is 0 and standard output is one JSON document (no NaN, no
Infinity), or it is 2 with one line on standard error; never a traceback, and never longer than the budget
allows (here OM_FLEXARM_MAX_STEPS = 1e5, OM_FLEXARM_MAX_MEMORY_BYTES = 1 GiB).  SciPy's integrators, valid
too but ~100x slower per step, are covered by test_every_scipy_integrator_simulates_or_fails_in_one_line
(slow)."""
import json
import math
import os
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from om_flexarm.case import SCHEMA
from om_flexarm.cli import main
from om_flexarm.model.integration import SCIPY_METHODS

ROOT = Path(__file__).resolve().parents[1]
CASE = str(ROOT / "cases" / "two_link_deploy.toml")
BUDGET = {"OM_FLEXARM_MAX_STEPS": "1e5", "OM_FLEXARM_MAX_MEMORY_BYTES": str(2 ** 30)}
SECONDS = 60.0      # a generous wall-clock bound of one example on a shared machine, far below an unbounded run


@pytest.fixture(scope="module", autouse=True)
def small_budget():
    saved = {k: os.environ.get(k) for k in BUDGET}
    os.environ.update(BUDGET)
    yield
    for k, v in saved.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_toml(v) for v in value) + "]"
    return str(value)


def _number(key):
    lo, hi = key.lo, key.hi
    ends = [st.just(lo), st.just(hi)]
    if lo > 0:
        between = st.floats(0.0, 1.0).map(lambda u: lo * (hi / lo) ** u)
    else:
        between = st.floats(lo, hi)
    return st.one_of(*ends, between).map(lambda v: min(max(v, lo), hi))


def valid_value(key):
    if key.choices:
        return st.sampled_from([c for c in key.choices if c not in SCIPY_METHODS])
    if key.type == "bool":
        return st.booleans()
    if key.type == "str":
        return st.text(max_size=20)
    if key.type == "int":     # n_elements above 64 costs seconds of mass-matrix assembly: the slow test has 512
        return st.integers(int(key.lo), min(int(key.hi), 64 if key.name == "n_elements" else int(key.hi)))
    if key.type == "float":
        return _number(key)
    if key.type == "strs":
        return st.lists(st.text(max_size=8), max_size=3)
    return st.lists(_number(key), min_size=key.length or 1, max_size=key.length or 3)


def _paths():
    out = []
    for table, keys in SCHEMA.items():
        for key in keys:
            if table == "links":
                out += [(f"links.{k}.{key.name}", key) for k in ("1", "2", "*")]
            else:
                out.append((f"{table}.{key.name}" if table else key.name, key))
    return out


PATHS = _paths()
override = st.sampled_from(PATHS).flatmap(lambda pk: valid_value(pk[1]).map(lambda v: f"{pk[0]}={_toml(v)}"))


def check_simulate(capsys, overrides):
    capsys.readouterr()
    start = time.monotonic()
    argv = ["simulate", CASE, "--json"] + [a for o in overrides for a in ("--set", o)]
    code = main(argv)
    elapsed = time.monotonic() - start
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    assert elapsed < SECONDS, (overrides, elapsed)
    if code == 0:
        doc = json.loads(out, parse_constant=lambda c: pytest.fail(f"{c} in the JSON of {overrides}"))
        assert math.isfinite(doc["weight_N"]) and math.isfinite(doc["max_deviation_m"])
        assert all(line.startswith("om-flexarm: ") for line in err.splitlines()), err
    else:
        assert code == 2 and out == "", (overrides, code, out)
        lines = [line for line in err.strip().splitlines() if not line.startswith("om-flexarm: warning:")]
        assert len(lines) == 1 and lines[0].startswith("om-flexarm: error: ") and len(lines[0]) <= 500, err


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                HealthCheck.function_scoped_fixture])
@given(st.lists(override, min_size=1, max_size=2))
def test_every_schema_valid_value_simulates_or_fails_in_one_line(capsys, overrides):
    check_simulate(capsys, overrides)


@pytest.mark.parametrize("overrides", [
    ["links.*.density_kg_m3=1.0"], ["links.*.density_kg_m3=100000.0"], ["links.*.length_m=0.001"],
    ["links.*.length_m=1000.0"], ["links.*.youngs_modulus_Pa=100000.0"], ["links.*.youngs_modulus_Pa=1e13"],
    ["design.lower_m=0.0001", "links.*.outer_diameters_m=[0.0001,0.0001]"], ["simulation.max_step_s=1e-7"],
    ["trajectory.duration_s=0.001"], ["trajectory.duration_s=10000.0"], ["simulation.settle_time_s=10000.0"],
    ["simulation.n_time_points=1000000"], ["constraints.allowable_stress_Pa=1.0"],
    ['simulation.integrator="trapezoidal"', "simulation.max_step_s=1.0"], ["links.*.wall_ratio=0.001"],
])
def test_schema_ends_simulate_or_fail_in_one_line(capsys, overrides):
    check_simulate(capsys, overrides)


@pytest.mark.slow
# esdirk4 has no stable-step limit, so this mesh passes the step budget and is warned of its eigenproblems
# ("om-flexarm: warning: this simulation will take long ..."): the warning is shown, not raised
@pytest.mark.filterwarnings("default::om_flexarm.model.budget.LongRunWarning")
def test_the_largest_mesh_simulates_or_fails_in_one_line(capsys):
    check_simulate(capsys, ["links.*.n_elements=512"])


class _Stop(Exception):
    pass


def test_the_largest_model_warns_before_its_eigenproblems(monkeypatch):
    """512 elements and 1536 modes per link: valid, minutes of eigenproblems, and warned before they start
    (the dynamics are replaced by a stop: the warning must come first)."""
    import om_flexarm as fa
    from om_flexarm.model import budget
    from om_flexarm.model.integration import fixed_substeps
    case = fa.load_case(CASE, ["links.*.n_elements=512", "links.*.bending_modes=1024", "links.*.axial_modes=512"])

    def stop(arm):
        raise _Stop

    monkeypatch.setattr(budget, "ArmDynamics", stop)
    with pytest.warns(budget.LongRunWarning, match="eigenproblems"), pytest.raises(_Stop):
        budget.checked_dynamics(case.arm(), case.make_trajectory(), case.simulation, None, fixed_substeps)


@pytest.mark.slow
@pytest.mark.parametrize("method", SCIPY_METHODS)
def test_every_scipy_integrator_simulates_or_fails_in_one_line(capsys, method):
    for extra in ([], ["simulation.rtol=0.1", "simulation.atol=1.0"], ["simulation.rtol=1e-13"]):
        check_simulate(capsys, [f'simulation.integrator="{method}"'] + extra)
