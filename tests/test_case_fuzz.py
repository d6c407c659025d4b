"""Property-based: mutated case files either load or fail with one clear line naming file and key."""
import copy
import re

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import om_flexarm as fa
from om_flexarm.case import SCHEMA, case_from_dict

KEY_PATHS = ([(name,) for name in ("name", "description")]
             + [("links", k, key.name) for k in range(2) for key in SCHEMA["links"]]
             + [(table, key.name) for table in ("trajectory", "model", "simulation", "constraints", "design")
                for key in SCHEMA[table]])

values = st.one_of(
    st.none(), st.booleans(), st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8), st.lists(st.floats(-1e3, 1e3), max_size=4), st.dictionaries(st.text(max_size=3),
                                                                                       st.integers(), max_size=2))
mutation = st.tuples(st.sampled_from(["set", "delete", "unknown", "scale"]), st.sampled_from(KEY_PATHS), values,
                     st.floats(-3.0, 3.0))


def mutate(data, operations):
    data = copy.deepcopy(data)
    for op, path, value, factor in operations:
        node = data
        for p in path[:-1]:
            node = node[p] if isinstance(node, dict) or isinstance(p, int) else node
            if not isinstance(node, (dict, list)):
                return data
        leaf = path[-1]
        if op == "set":
            node[leaf] = value
        elif op == "delete":
            node.pop(leaf, None)
        elif op == "unknown":
            node[leaf + "_x"] = 1.0
        elif op == "scale" and isinstance(node.get(leaf), (int, float)) and not isinstance(node.get(leaf), bool):
            node[leaf] = type(node[leaf])(node[leaf] * factor) if isinstance(node[leaf], float) else node[leaf]
    return data


ONE_LINE = re.compile(r"^<fuzz>: [^\n]+$")


@settings(max_examples=1200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(mutation, min_size=1, max_size=3))
def test_mutated_cases_fail_with_one_clear_line(paper_case_data, operations):
    data = mutate(paper_case_data, operations)
    if data is None:
        return
    try:
        case_from_dict(data, "<fuzz>")
    except fa.CaseError as exc:
        message = str(exc)
        assert ONE_LINE.match(message), message
        # the line names a key path (or the path problem) and says what was expected
        assert "expected" in message or "trajectory" in message, message
    # any other exception type fails the test


@pytest.mark.parametrize("text", ["name = ", "[[links]\n", "name = 'x'\n[trajectory]\nduration_s = 'a"])
def test_invalid_toml_is_one_line(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(fa.CaseError, match=r"bad.toml: not valid TOML") as err:
        fa.load_case(path)
    assert "\n" not in str(err.value)


def _toml_value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, float):
        return repr(value) if value == value and abs(value) != float("inf") else ("nan" if value != value else
                                                                                  ("inf" if value > 0 else "-inf"))
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return str(value)


def dump_toml(data) -> str:
    """Just enough TOML writing for case files (top-level scalars, [[links]], tables of scalars)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, (dict, list))
             or (isinstance(v, list) and not (v and isinstance(v[0], dict)))]
    for k, v in data.items():
        if isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines.append(f"[[{k}]]")
                lines += [f"{kk} = {_toml_value(vv)}" for kk, vv in item.items() if not isinstance(vv, dict)]
        elif isinstance(v, dict):
            lines.append(f"[{k}]")
            lines += [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items() if not isinstance(vv, dict)]
    return "\n".join(lines) + "\n"


@settings(max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.lists(mutation, min_size=1, max_size=2))
def test_command_line_reports_bad_cases_in_one_line(tmp_path, capsys, paper_case_data, operations):
    from om_flexarm.cli import main
    data = mutate(paper_case_data, operations)
    path = tmp_path / "case.toml"
    path.write_text(dump_toml(data))
    try:
        fa.load_case(path)
        return        # a valid mutation: nothing to report (simulating it is another test's job)
    except fa.CaseError:
        pass
    capsys.readouterr()
    code = main(["simulate", str(path)])
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"om-flexarm: error: {path}: "), err
    assert "Traceback" not in err
