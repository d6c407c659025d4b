"""The design problem's options are declared once (om_flexarm/components/options.py) and every front takes the
same set: build_problem's keywords, ``om-flexarm optimize``'s flags, a sweep file's ``[optimization]`` keys and the
design group's options; the same names, defaults and choices, and the same one-line error for a bad value."""
from __future__ import annotations

import inspect
import json
import re
import warnings
from pathlib import Path

import openmdao.api as om
import pytest

import om_flexarm as fa
from om_flexarm.cli import build_parser, main
from om_flexarm.components import ArmDesignGroup, ArmSimulation
from om_flexarm.components.aggregations import DEFAULT_SETTINGS
from om_flexarm.components.options import GROUP_OPTIONS, OPTIONS, check_together
from om_flexarm.sweep.spec import RECORDED, SweepError, load_sweep

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "om_flexarm"
CASE = ROOT / "cases" / "two_link_deploy.toml"
CHEAP = ["simulation.n_time_points=21", 'simulation.integrator="trapezoidal"', "simulation.max_step_s=2.5e-3"]

# what each front takes besides the design problem's options (the run's plumbing, not the problem's)
BUILD_ONLY = {"case", "recorder", "progress", "aggregation_options", "name", "overwrite", "ks_rho"}
CLI_ONLY = {"help", "case", "overrides", "json", "quiet", "record", "overwrite", "drives"}
GROUP_ONLY = {"case", "aggregation_options", "declare_problem"}


@pytest.fixture(scope="module")
def case():
    return fa.load_case(CASE, CHEAP)


def _optimize_parser():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return sub.choices["optimize"]


def _cli_actions():
    return {a.dest: a for a in _optimize_parser()._actions}


def _sweep(path: Path, optimization: dict) -> Path:
    body = "".join(f"{k} = {json.dumps(v)}\n" for k, v in optimization.items())
    path.write_text(f'name = "{path.stem}"\ncase = {json.dumps(str(CASE))}\nset = {json.dumps(CHEAP)}\n'
                    f"[optimization]\n{body}")
    return path


# ------------------------------------------------------------------------------------ declared once

# a component of a lower level whose own parameter has an option's name: set from the resolved option, not a
# front (the aggregating component's factor, as om.KSComp's rho)
OWN_PARAMETER = {("rho", "induced_exponential.py")}


def _sources():
    return {p: p.read_text() for p in sorted(PACKAGE.rglob("*.py")) if p.name != "options.py"}


@pytest.mark.parametrize("name", list(OPTIONS))
def test_every_option_is_declared_once(name):
    """No options.declare, argparse flag or table of defaults of a design-problem option outside options.py."""
    o = OPTIONS[name]
    declare = re.compile(r"\.declare\(\s*['\"]" + re.escape(name) + r"['\"]")
    flag = re.compile(r"add_argument\(\s*(?:['\"][^'\"]*['\"]\s*,\s*)*['\"](" +
                      "|".join(re.escape(f) for f in o.flags) + r")['\"]")
    default_entry = re.compile(r"['\"]" + re.escape(name) + r"['\"]\s*:\s*[^,}]+")
    for path, text in _sources().items():
        where = path.relative_to(ROOT)
        if (name, path.name) not in OWN_PARAMETER:
            assert not declare.search(text), f"{where}: declares the option {name!r} again"
        assert not flag.search(text), f"{where}: declares the flag of {name!r} again"
        if path.parent.name == "sweep":
            assert not default_entry.search(text), f"{where}: a default of {name!r} of its own"


# ------------------------------------------------------------------------------------ the same set

def test_build_problem_the_cli_the_sweep_and_the_group_take_the_same_options(tmp_path, case):
    keywords = set(inspect.signature(fa.build_problem).parameters)
    assert keywords - BUILD_ONLY == set(OPTIONS)
    actions = _cli_actions()
    assert set(actions) - CLI_ONLY == set(OPTIONS)
    group = ArmDesignGroup().options
    assert set(group) - set(om.Group().options) - GROUP_ONLY == set(GROUP_OPTIONS) <= set(OPTIONS)
    # every option at a valid value other than its default, in a sweep file: taken, and handed on unchanged
    other = {"aggregation": "ks", "rho": 30.0, "dense_spacing_s": 5e-4, "derivatives": "fd-totals",
             "method": "static-postures", "n_postures": 5, "tol": 1e-5, "maxiter": 7, "move_limit": 0.3,
             "confirm_restarts": 1, "first_step_mm": 2.0, "on_failure": "raise", "fd_step": 1e-5,
             "fd_form": "central", "fd_step_calc": "abs"}
    assert set(other) == set(OPTIONS)
    assert all(other[n] != OPTIONS[n].default for n in OPTIONS)
    spec = load_sweep(_sweep(tmp_path / "every.toml", other))
    assert spec.optimization == other
    # ... and the same values on the command line parse to the same keywords
    argv = ["optimize", str(CASE)] + [a for n, v in other.items() for a in (OPTIONS[n].flag, str(v))]
    args = build_parser().parse_args(argv)
    assert {n: getattr(args, n) for n in OPTIONS} == other
    prob = fa.build_problem(case, **other)
    assert prob.model.options["rho"] == 30.0 and prob.model.options["fd_form"] == "central"
    assert prob.driver.options["maxiter"] == 7 and prob.driver.options["optimizer"].fraction == 0.3


def test_the_same_defaults_and_choices_everywhere(tmp_path):
    actions = _cli_actions()
    group = ArmDesignGroup().options
    spec = load_sweep(_sweep(tmp_path / "defaults.toml", {}))
    params = inspect.signature(fa.build_problem).parameters
    for name, o in OPTIONS.items():
        unset = None if o.unset else o.default
        assert actions[name].default == unset, name
        assert tuple(actions[name].choices or ()) == o.choices, name
        assert actions[name].option_strings[0] == "--" + name.replace("_", "-"), name   # one vocabulary
        assert params[name].default == unset, name
        if name in RECORDED:
            assert spec.optimization[name] == o.default, name
        else:
            assert name not in spec.optimization, name
        if name in GROUP_OPTIONS:
            assert group._dict[name]["val"] == unset, name
            assert tuple(group._dict[name]["values"] or ()) == o.choices, name
    assert OPTIONS["rho"].default == DEFAULT_SETTINGS["rho"]
    assert OPTIONS["dense_spacing_s"].default == DEFAULT_SETTINGS["dense_spacing_s"]


def test_a_default_problem_is_the_declared_defaults(case):
    prob = fa.build_problem(case)
    model, driver = prob.model, prob.driver
    for name in GROUP_OPTIONS:
        if not OPTIONS[name].unset:
            assert model.options[name] == OPTIONS[name].default, name
    assert model.settings["rho"] == OPTIONS["rho"].default
    assert driver.options["tol"] == OPTIONS["tol"].default and driver.options["maxiter"] == OPTIONS["maxiter"].default
    assert driver.options["optimizer"].fraction == OPTIONS["move_limit"].default
    assert driver.options["optimizer"].confirm == OPTIONS["confirm_restarts"].default


# ------------------------------------------------------------------------------------ the same error

BAD = {"aggregation": ("kss", "kss"), "rho": (0, "0"), "dense_spacing_s": (-1e-3, "-0.001"),
       "derivatives": ("complex-step", "complex-step"), "method": ("static", "static"), "n_postures": (1, "1"),
       "tol": (-1.0, "-1"), "maxiter": (0, "0"), "move_limit": (-0.5, "-0.5"), "confirm_restarts": (101, "101"),
       "first_step_mm": (0.0, "0"), "on_failure": ("ignore", "ignore"), "fd_step": (0, "0"),
       "fd_form": ("sideways", "sideways"), "fd_step_calc": ("relative", "relative")}


def test_every_option_has_a_bad_value_below():
    assert set(BAD) == set(OPTIONS)


@pytest.mark.parametrize("name", list(OPTIONS))
def test_a_bad_value_is_the_same_one_line_error_from_every_front(name, case, tmp_path, capsys):
    value, text = BAD[name]
    with pytest.raises(ValueError) as err:
        fa.build_problem(case, **{name: value})
    library = str(err.value)
    assert library.startswith(f"{name}: expected ") and "\n" not in library
    body = library.split(": ", 1)[1]
    with pytest.raises(SystemExit) as exit_:
        main(["optimize", str(CASE), f"{OPTIONS[name].flag}={text}"])
    err_lines = capsys.readouterr().err.strip().splitlines()
    assert exit_.value.code == 2
    assert err_lines[-1] == f"om-flexarm optimize: error: argument {', '.join(OPTIONS[name].flags)}: {body}" \
        or err_lines[-1] == f"om-flexarm optimize: error: argument {'/'.join(OPTIONS[name].flags)}: {body}"
    path = _sweep(tmp_path / "bad.toml", {name: value})
    with pytest.raises(SweepError) as sweep_err:
        load_sweep(path)
    assert str(sweep_err.value) == f"{path}: optimization.{name}: {body}"


@pytest.mark.parametrize("given", [{"method": "dynamic", "n_postures": 5},
                                   {"move_limit": None, "confirm_restarts": 2}])
def test_a_setting_another_makes_ignored_is_the_same_line_from_every_front(given, case, tmp_path, capsys):
    """The wording of options.check_together, with each front's names (n_postures, --n-postures,
    optimization.n_postures) and its way of writing the move limit off (None, off, "off")."""
    with pytest.raises(ValueError) as err:
        fa.build_problem(case, **given)
    library = str(err.value)
    argv = ["optimize", str(CASE)] + [a for n, v in given.items()
                                      for a in (OPTIONS[n].flag, "off" if v is None else str(v))]
    assert main(argv) == 2
    cli = capsys.readouterr().err.strip().splitlines()
    assert len(cli) == 1 and cli[0].startswith("om-flexarm: error: --")
    with pytest.raises(SweepError) as sweep_err:
        load_sweep(_sweep(tmp_path / "ignored.toml", {n: "off" if v is None else v for n, v in given.items()}))

    def words(line, label):
        for n in OPTIONS:
            line = line.replace(label(n), n)
        return line.replace(" off ", " None ").replace(' "off" ', " None ")

    assert words(cli[0].removeprefix("om-flexarm: error: "), lambda n: OPTIONS[n].flag) == library
    assert words(str(sweep_err.value).split(": ", 1)[1], lambda n: f"optimization.{n}") == library
    with pytest.raises(ValueError, match="^n_postures|^confirm_restarts"):
        check_together(given)


# ------------------------------------------------------------------------------------ old spellings

def test_the_old_names_still_work_and_say_so(case):
    """ks_rho (build_problem, the group): the same option rho, with a DeprecationWarning naming rho (each call
    once); the new name warns nothing (the suite turns om_flexarm's warnings into errors)."""
    with pytest.warns(DeprecationWarning, match=r"^ks_rho is the old name of the option rho .*; pass rho$") as seen:
        assert fa.build_problem(case, "ks", ks_rho=30.0).model.options["rho"] == 30.0
    assert len(seen) == 1 and seen[0].filename == __file__       # attributed to the caller's line
    with pytest.warns(DeprecationWarning, match="pass rho") as seen:
        assert ArmDesignGroup(case=case, ks_rho=30.0).options["rho"] == 30.0
    assert len(seen) == 1 and seen[0].filename == __file__
    with pytest.warns(DeprecationWarning, match="pass rho"), \
            pytest.raises(ValueError, match=r"^ks_rho = 40\.0 and rho = 30\.0: "):
        fa.build_problem(case, "ks", rho=30.0, ks_rho=40.0)
    with pytest.warns(DeprecationWarning, match="pass rho"), pytest.raises(ValueError, match=r"^ks_rho: expected"):
        fa.build_problem(case, "ks", ks_rho=-5.0)             # a bad value is named as the caller spelled it
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert fa.build_problem(case, "ks", rho=30.0).model.options["rho"] == 30.0


def test_the_old_flags_still_work_and_say_so_once(capsys):
    """--postures and --dense-spacing: the same options, with one note line on stderr per old flag naming the
    new one (the flag given twice: still one); the new flags note nothing."""
    old = build_parser().parse_args(["optimize", str(CASE), "--postures", "7", "--dense-spacing", "1e-3",
                                     "--dense-spacing", "5e-4"])
    notes = capsys.readouterr().err.strip().splitlines()
    new = build_parser().parse_args(["optimize", str(CASE), "--n-postures", "7", "--dense-spacing-s", "5e-4"])
    assert capsys.readouterr().err == ""
    assert (old.n_postures, old.dense_spacing_s) == (new.n_postures, new.dense_spacing_s) == (7, 5e-4)
    assert old.flags_typed["n_postures"] == "--postures" and new.flags_typed["n_postures"] == "--n-postures"
    assert notes == ["om-flexarm optimize: note: --postures is the old spelling of --n-postures (it still works, "
                     "for now); use --n-postures",
                     "om-flexarm optimize: note: --dense-spacing is the old spelling of --dense-spacing-s (it "
                     "still works, for now); use --dense-spacing-s"]
    # a run's error still names the flag as typed, after the note
    assert main(["optimize", str(CASE), "--aggregation", "critical-points", "--dense-spacing", "1e-300"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "note: --dense-spacing is the old spelling" in err[0]
    assert err[1].startswith("om-flexarm: error: --dense-spacing 1e-300:")


def test_a_setting_given_two_ways_with_two_values_is_refused(case):
    with pytest.raises(ValueError, match=r"^dense_spacing_s = 0\.0005 and aggregation_options\['dense_spacing_s'\]"):
        fa.build_problem(case, "critical-points", dense_spacing_s=5e-4, aggregation_options={"dense_spacing_s": 1e-3})
    prob = fa.build_problem(case, "critical-points", dense_spacing_s=5e-4,
                            aggregation_options={"dense_spacing_s": 5e-4})
    assert prob.model.settings["dense_spacing_s"] == 5e-4


def test_a_sweep_file_of_the_old_keys_keeps_its_point_ids(tmp_path):
    """The settings a sweep always holds (hashed into its point ids) are those of the sweep before the options
    were declared once, at the same values: the points of an earlier results folder are found again."""
    spec = load_sweep(_sweep(tmp_path / "old.toml", {"aggregation": "ks-adaptive", "maxiter": 100}))
    assert spec.optimization == {"aggregation": "ks-adaptive", "rho": 50.0, "derivatives": "fd-partials",
                                 "tol": 1e-6, "maxiter": 100, "first_step_mm": 1.0, "on_failure": "penalty"}
    assert all(isinstance(spec.optimization[k], float) for k in ("rho", "tol", "first_step_mm"))


def test_the_docs_show_the_declaration():
    from om_flexarm.components.options import options_markdown
    assert options_markdown() in (ROOT / "docs" / "architecture.md").read_text()


def _simulations(prob):
    prob.setup()
    return list(prob.model.system_iter(recurse=True, typ=ArmSimulation))


def test_the_simulation_takes_the_problems_derivatives_option(case):
    """Issue 21: ArmSimulation's derivatives is the design problem's option (one vocabulary: fd-partials,
    fd-totals, exact), declared from options.py, and the group hands it down unchanged; its old value 'fd'
    still works as fd-partials, with a DeprecationWarning naming the new value."""
    declared = ArmSimulation(case=case).options._dict["derivatives"]
    assert tuple(declared["values"]) == OPTIONS["derivatives"].choices
    assert declared["val"] == OPTIONS["derivatives"].default == "fd-partials"
    for derivatives in OPTIONS["derivatives"].choices:
        sims = _simulations(fa.build_problem(case, "ks", derivatives=derivatives, recorder=None))
        assert len(sims) == 1 and sims[0].options["derivatives"] == derivatives
    with pytest.warns(DeprecationWarning, match=r"^derivatives 'fd' is the old spelling of 'fd-partials'") as seen:
        old = ArmSimulation(case=case, derivatives="fd")
    assert len(seen) == 1 and seen[0].filename == __file__
    assert old.options["derivatives"] == "fd-partials"
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert ArmSimulation(case=case, derivatives="exact").options["derivatives"] == "exact"
    with pytest.raises(ValueError, match="derivatives"):
        ArmSimulation(case=case, derivatives="complex-step")


def _run_script():
    import importlib.util
    spec = importlib.util.spec_from_file_location("two_link_deploy_script", ROOT / "cases" / "two_link_deploy.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_run_script_takes_its_flags_from_the_declarations(tmp_path, monkeypatch, capsys):
    """cases/two_link_deploy.py: its option flags are the declared ones (as om-flexarm optimize's: the same help,
    choices and one-line error), and a run with them works."""
    script = _run_script()
    with pytest.raises(SystemExit) as exit_:
        script.main(["--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    text, packed = " ".join(out.split()), "".join(out.split())      # argparse wraps at hyphens too
    for name in script.SCRIPT_OPTIONS:
        o = OPTIONS[name]
        assert f" {o.flag} " in text and "".join(o.help.split()) in packed, name
        assert _cli_actions()[name].help == o.help      # the same text as optimize's
    assert "ks-adaptive Kreisselmeier-Steinhauser" in text       # the aggregations its help refers to
    with pytest.raises(SystemExit):
        script.main(["--rho", "-1"])
    assert capsys.readouterr().err.strip().splitlines()[-1].endswith(
        f"error: argument --rho: {OPTIONS['rho'].expectation}, got -1")
    monkeypatch.chdir(tmp_path)
    result = script.main(["--aggregation", "ks", "--rho", "30", "--derivatives", "fd-partials", "--maxiter", "2",
                          *[a for o in CHEAP for a in ("--set", o)]])
    assert result.aggregation == "ks" and result.ks_rho == 30.0 and result.iterations <= 2 * (1 + 3)
    assert (tmp_path / "two_link_deploy_ks30.sql").is_file()
    assert capsys.readouterr().out.strip().splitlines()[-1].startswith("ks30: success False, weight ")
