"""The design problem's options, each declared once: name, type, default, choices or bounds, unit, help.

:data:`OPTIONS` is the one declaration of every option that :func:`om_flexarm.build_problem` (its keywords),
``om-flexarm optimize`` (its flags), a sweep file's ``[optimization]`` table (its keys) and, where they are the
group's, :class:`~om_flexarm.components.ArmDesignGroup` (its ``options.declare`` calls) all take.  Everything
else is made from it (dymos declares a phase's options once in the same spirit, ``dymos/phase/options.py``):

* :func:`check` validates one value and raises :class:`OptionError`, one line ``LABEL: expected ..., got ...``;
  the label is the name as each front spells it (``tol``, ``--tol``, ``optimization.tol``), the rest of the
  line is the same from every front;
* :func:`check_together` refuses the settings another one would make ignored (``n_postures`` with the dynamic
  method, ``confirm_restarts`` without the move limit), with the same wording from every front;
* :func:`add_arguments` makes the command line's argparse arguments (the flag is the name in kebab case; an old
  spelling a shipped file uses stays as a second flag, :attr:`Option.old_flags`);
* :func:`declare` makes the group's ``options.declare`` calls.

One vocabulary: the option's name is the build_problem keyword, the sweep key and the group option, and its
flag is that name in kebab case.  Old spellings keep working, each saying once that it is old and naming the new
one (docs/architecture.md): the keyword and group option ``ks_rho`` (now ``rho``: a DeprecationWarning,
:func:`warn_old_name`) and the flags ``--postures`` (``--n-postures``) and ``--dense-spacing``
(``--dense-spacing-s``: one note line on stderr, :func:`add_arguments`).  The simulation component's
``derivatives`` is this option too (its partials are exact with ``exact``, finite differences otherwise); its
old value ``fd`` (now ``fd-partials``) keeps working with a DeprecationWarning (:data:`OLD_VALUES`).

Why frozen dataclasses rather than an ``om.OptionsDictionary`` subclass: three of the four fronts are not
OpenMDAO (a keyword, a flag's text, a TOML value), each needs its own one-line wording and its own spelling of
the name, and the command line parses text; an OptionsDictionary would be one more front to translate
from.  The group's options are still an OptionsDictionary, declared from here (:func:`declare`), so OpenMDAO's
own tools and ``options.to_table`` see the same types, values, defaults and descriptions.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
import warnings
from dataclasses import dataclass

from ..case.schema import short_repr
from ..model.postures import POSTURE_METHODS
from .aggregations import AGGREGATIONS, DEFAULT_AGGREGATION, DEFAULT_SETTINGS

DERIVATIVES = ("fd-partials", "fd-totals", "exact")
METHODS = ("dynamic",) + POSTURE_METHODS
FD_FORMS = ("forward", "backward", "central")
FD_STEP_CALCS = ("abs", "rel", "rel_avg", "rel_element", "rel_legacy")
ON_FAILURE = ("penalty", "raise")
DEFAULT_MOVE_LIMIT = 0.2
DEFAULT_CONFIRM = 3          # restarts confirming SLSQP's success
DEFAULT_POSTURES = 21        # instants of the posture methods over the task
MAXITER_LIMIT = 10 ** 6
OFF = "off"                  # move_limit: plain SLSQP (None in Python)

NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")   # ASCII, no '_'
INTEGER = re.compile(r"[+-]?[0-9]{1,12}")


class OptionError(ValueError):
    """A value of a design-problem option that cannot work: one line naming the option and the expectation."""


@dataclass(frozen=True)
class Option:
    """One option of the design problem.

    ``form``: ``'choice'`` (one of ``choices``), ``'positive'`` (a positive finite number), ``'integer'`` (from
    ``lower`` to ``upper``) or ``'fraction'`` (a positive number, or ``'off'``: None).  ``default``: the value in
    force when the option is not given.  ``unset``: the option is None until given (build_problem then takes the
    default, or the value given another way: ``aggregation_options`` for ``rho`` and ``dense_spacing_s``; the
    cross-checks of :func:`check_together` need to know whether it was given).  ``group``: the design group takes
    it as an option too.  ``old_flags``: earlier spellings of the flag that stay working."""

    name: str
    form: str
    default: object
    help: str
    choices: tuple = ()
    lower: int | None = None
    upper: int | None = None
    unit: str = ""
    unset: bool = False
    group: bool = True
    metavar: str | None = None
    old_flags: tuple = ()

    @property
    def flag(self) -> str:
        return "--" + self.name.replace("_", "-")

    @property
    def flags(self) -> tuple:
        return (self.flag,) + self.old_flags

    @property
    def expectation(self) -> str:
        if self.form == "choice":
            return f"expected one of {', '.join(self.choices)}"
        if self.form == "positive":
            return "expected a positive finite number" + (f" (in {self.unit})" if self.unit else "")
        if self.form == "integer":
            return f"expected an integer from {self.lower} to {self.upper}"
        return f"expected a positive fraction (e.g. {DEFAULT_MOVE_LIMIT}) or {OFF}"

    def python_type(self):
        return {"choice": str, "positive": (int, float), "integer": int, "fraction": (int, float)}[self.form]

    def check(self, value, label: str | None = None):
        """``value`` checked and normalised (floats for numbers, None for 'off'); else one OptionError line."""
        label = label or self.name
        if value is None and (self.unset or self.form == "fraction"):
            return None
        if self.form == "fraction" and isinstance(value, str) and value.strip().lower() == OFF:
            return None
        ok = False
        if self.form == "choice":
            ok = isinstance(value, str) and value in self.choices
        elif _is_number(value):
            if self.form in ("positive", "fraction"):
                ok = math.isfinite(value) and value > 0
                value = float(value) if ok else value
            else:
                ok = isinstance(value, int) and self.lower <= value <= self.upper
        if not ok:
            raise OptionError(f"{label}: {self.expectation}, got {shown(value)}")
        return value

    def parse(self, text: str, label: str | None = None):
        """The value of a command-line flag's ``text``, checked (:meth:`check`)."""
        stripped = text.strip()
        if self.form == "choice":
            return self.check(text, label)
        if self.form == "fraction" and stripped.lower() == OFF:
            return None
        if self.form == "integer":
            if not INTEGER.fullmatch(stripped):
                raise OptionError(f"{label or self.name}: {self.expectation}, got {short_repr(text)}")
            return self.check(int(stripped), label)
        if not NUMBER.fullmatch(stripped):
            raise OptionError(f"{label or self.name}: {self.expectation}, got {short_repr(text)}")
        return self.check(float(stripped), label)


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def shown(value) -> str:
    """A value in an error line: an integral float as an integer (-1.0 and -1 read the same from every front)."""
    if isinstance(value, float) and math.isfinite(value) and value.is_integer() and abs(value) < 1e16:
        return str(int(value))
    if isinstance(value, float):
        return repr(value)
    return short_repr(value)


OPTIONS: dict[str, Option] = {o.name: o for o in (
    Option("aggregation", "choice", DEFAULT_AGGREGATION, choices=tuple(AGGREGATIONS), metavar="NAME",
           help=f"equivalent time-independent constraints, default {DEFAULT_AGGREGATION}; one of "
                f"{', '.join(AGGREGATIONS)} (each described below)"),
    Option("rho", "positive", DEFAULT_SETTINGS["rho"], unset=True,
           help="KS aggregation factor c (default 50)"),
    Option("dense_spacing_s", "positive", DEFAULT_SETTINGS["dense_spacing_s"], unit="s", unset=True, group=False,
           metavar="SECONDS", old_flags=("--dense-spacing",),
           help="critical-points: largest sample spacing (s) of the grid the simulation runs on, to locate the "
                "peaks between the case's N_t samples (default 1e-3; docs/convergence.md)"),
    Option("derivatives", "choice", "fd-partials", choices=DERIVATIVES,
           help="fd-partials: FD of the simulation only (default); fd-totals: overall FD (the paper); exact: exact "
                "derivatives of the simulation (no FD: the tangent of the integration; docs/sensitivities.md)"),
    Option("method", "choice", "dynamic", choices=METHODS,
           help="design basis: the coupled dynamic simulation (default, the paper), or the conventional "
                "static-postures (gravity and payload) or quasi-static-postures (plus the rigid motion's "
                "inertial loads) at --n-postures instants; the result's fine-grid check always simulates"),
    Option("n_postures", "integer", DEFAULT_POSTURES, lower=2, upper=100000, unset=True, group=False,
           metavar="N", old_flags=("--postures",),
           help=f"number of postures of the static methods (default {DEFAULT_POSTURES}; refused with --method "
                f"dynamic)"),
    Option("tol", "positive", 1e-6, group=False, help="SLSQP tolerance on the scaled objective"),
    Option("maxiter", "integer", 100, lower=1, upper=MAXITER_LIMIT, group=False, help="SLSQP iteration limit"),
    Option("move_limit", "fraction", DEFAULT_MOVE_LIMIT, group=False, metavar="FRACTION",
           help=f"bound every SLSQP step to this fraction of each current diameter (default {DEFAULT_MOVE_LIMIT:g}; "
                f"docs/convergence.md); off: plain SLSQP, no limit and no confirming restarts (the optimiser "
                f"before the move limit)"),
    Option("confirm_restarts", "integer", DEFAULT_CONFIRM, lower=0, upper=100, unset=True, group=False,
           metavar="N",
           help=f"restart SLSQP from its end up to N times to confirm its success (default {DEFAULT_CONFIRM}; "
                f"0: one run; refused above 0 with --move-limit off)"),
    Option("first_step_mm", "positive", 1.0, unit="mm", metavar="MM",
           help="length of SLSQP's first step in mm (the objective's scaling; default 1)"),
    Option("on_failure", "choice", "penalty", choices=ON_FAILURE,
           help="what a simulation that fails at a design does: penalty (default: every constraint violated by a "
                "penalty, so that SLSQP's line search backs off) or raise (om.AnalysisError: the run stops)"),
    Option("fd_step", "positive", 1e-6, help="finite-difference step (relative to each diameter with "
                                             "fd_step_calc rel_element; default 1e-6)"),
    Option("fd_form", "choice", "forward", choices=FD_FORMS, help="finite-difference form (default forward)"),
    Option("fd_step_calc", "choice", "rel_element", choices=FD_STEP_CALCS,
           help="how the finite-difference step is scaled (default rel_element)"),
)}

# the options the design group takes (ArmDesignGroup.options, declared from here)
GROUP_OPTIONS = tuple(n for n, o in OPTIONS.items() if o.group)
# the command line's table1 takes these of the optimiser's options (its runs fix the aggregation and rho)
TABLE1_OPTIONS = ("derivatives", "tol", "maxiter", "move_limit", "confirm_restarts")
# the aggregation settings (aggregation_options) that are also options of their own: one setting, two ways in
AGGREGATION_SETTINGS = ("rho", "dense_spacing_s")


# the old names of options (a build_problem keyword, a group option): old -> the option's name
OLD_NAMES = {"ks_rho": "rho"}
# the old values of options (the simulation component's derivatives): (option, old value) -> the value
OLD_VALUES = {("derivatives", "fd"): "fd-partials"}


def warn_old_name(old: str, stacklevel: int = 3) -> str:
    """Say (a DeprecationWarning, attributed to the caller's caller) that ``old`` is the old name of an option;
    returns the option's name (:data:`OLD_NAMES`)."""
    new = OLD_NAMES[old]
    warnings.warn(f"{old} is the old name of the option {new} (it still works, for now); pass {new}",
                  DeprecationWarning, stacklevel=stacklevel)
    return new


def new_value(name: str, value, stacklevel: int = 3):
    """``value`` of option ``name``, an old value (:data:`OLD_VALUES`) replaced by its new spelling with a
    DeprecationWarning naming it; any other value unchanged."""
    if not isinstance(value, str) or (name, value) not in OLD_VALUES:
        return value
    new = OLD_VALUES[name, value]
    warnings.warn(f"{name} {value!r} is the old spelling of {new!r} (it still works, for now); pass {new!r}",
                  DeprecationWarning, stacklevel=stacklevel)
    return new


def check(name: str, value, label: str | None = None):
    """``value`` of option ``name`` checked (:meth:`Option.check`); ``label`` names it as the caller spells it."""
    return OPTIONS[name].check(value, label)


def defaults() -> dict:
    """Every option at its value when not given (None for the :attr:`Option.unset` ones)."""
    return {n: None if o.unset else o.default for n, o in OPTIONS.items()}


def check_together(values: dict, label=lambda name: name, off: str = "None") -> None:
    """Refuse a setting the others would make ignored (issue 20, item 5), in one line from every front.
    ``values``: the options, unset ones None; ``label(name)``: the name as the front spells it; ``off``: how the
    front writes ``move_limit`` off."""
    if values.get("n_postures") is not None and values.get("method", "dynamic") == "dynamic":
        m = label("method")
        raise OptionError(f"{label('n_postures')}: the number of postures of the posture methods ({m} "
                          f"'static-postures' or 'quasi-static-postures'); with {m} 'dynamic' expected none, got "
                          f"{shown(values['n_postures'])}")
    if values.get("move_limit", DEFAULT_MOVE_LIMIT) is None and values.get("confirm_restarts"):
        raise OptionError(f"{label('confirm_restarts')}: the confirming restarts belong to the move-limited SLSQP; "
                          f"with {label('move_limit')} {off} (plain SLSQP) expected 0 or none, got "
                          f"{shown(values['confirm_restarts'])}")


def resolve(values: dict) -> dict:
    """The options in force: ``values`` (unset ones None) with the defaults filled in where the combination
    allows (``confirm_restarts`` is 0 with the move limit off, ``n_postures`` the default for posture methods).
    ``rho`` and ``dense_spacing_s`` stay None when not given (the aggregation settings hold their defaults)."""
    out = dict(values)
    if out.get("confirm_restarts") is None:
        out["confirm_restarts"] = 0 if out.get("move_limit") is None else DEFAULT_CONFIRM
    if out.get("n_postures") is None and out.get("method") != "dynamic":
        out["n_postures"] = DEFAULT_POSTURES
    return out


# ----------------------------------------------------------------------------------------- the command line
class _Typed(argparse._StoreAction):
    """Stores the value and the flag typed (``args.flags_typed[dest]``), for messages that name it."""

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, values)
        typed = dict(getattr(namespace, "flags_typed", None) or {})
        if option_string in OPTIONS[self.dest].old_flags and typed.get(self.dest) != option_string:
            new = OPTIONS[self.dest].flag       # an old spelling: one note line (once per flag and command line)
            print(f"{parser.prog}: note: {option_string} is the old spelling of {new} (it still works, for now); "
                  f"use {new}", file=sys.stderr)
        typed[self.dest] = option_string
        namespace.flags_typed = typed


def add_arguments(parser, names) -> None:
    """One argparse argument per option of ``names``: flag(s) from :attr:`Option.flags`, the option's help, its
    default (None for the unset ones), its choices, and a type that checks with :meth:`Option.parse` (so a bad
    value is argparse's one line ``argument --tol: expected ..., got ...``).  The flag typed is kept in
    ``args.flags_typed[name]`` for messages that name it (:func:`flag_typed`); an old spelling
    (:attr:`Option.old_flags`) works as the flag and says so in one note line on stderr, naming the flag."""
    for name in names:
        o = OPTIONS[name]

        def parse(text, o=o):
            try:
                return o.parse(text, o.flag)
            except OptionError as exc:
                raise argparse.ArgumentTypeError(str(exc).split(": ", 1)[1]) from None

        parse.__name__ = name          # argparse names the type in some of its messages
        text = o.help + (f"; {', '.join(o.old_flags)}: its old spelling (still works, with a note)"
                         if o.old_flags else "")
        parser.add_argument(*o.flags, dest=name, type=parse, default=None if o.unset else o.default,
                            choices=o.choices or None, metavar=o.metavar, help=text.replace("%", "%%"),
                            action=_Typed)


def flag_typed(args, name: str) -> str:
    """The flag the user typed for option ``name`` (an old spelling too), else the option's flag."""
    return (getattr(args, "flags_typed", None) or {}).get(name) or OPTIONS[name].flag


# ----------------------------------------------------------------------------------------- the group
def _check_valid(name, value) -> None:
    """OpenMDAO's ``check_valid`` of an option declared here (a module-level function: recorders pickle it)."""
    OPTIONS[name].check(value)


def declare(options, names) -> None:
    """``options.declare`` of each option of ``names`` (an OpenMDAO OptionsDictionary): the same default, the
    choices as ``values``, the type, the help as ``desc``, and the same check (:meth:`Option.check`)."""
    for name in names:
        o = OPTIONS[name]
        kwargs = dict(default=None if o.unset else o.default, desc=o.help, allow_none=o.unset,
                      check_valid=_check_valid)
        if o.choices:
            kwargs["values"] = o.choices
        else:
            kwargs["types"] = o.python_type()
        options.declare(name, **kwargs)


# ----------------------------------------------------------------------------------------- the docs
def _bounds(o: Option) -> str:
    if o.form == "choice":
        return ", ".join(f"`{c}`" for c in o.choices)
    if o.form == "integer":
        return f"{o.lower} .. {o.upper}"
    return "> 0, finite" + (", or `off` (None)" if o.form == "fraction" else "")


def options_markdown() -> str:
    """The table of :data:`OPTIONS` in docs/architecture.md (tests/test_options.py checks that it is there)."""
    rows = ["| option (keyword, sweep key, group option) | flag | default | choices / bounds | unit | group | help |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for o in OPTIONS.values():
        flags = f"`{o.flag}`" + "".join(f" (`{f}`)" for f in o.old_flags)
        default = f"`{o.default}`" if isinstance(o.default, str) else f"{o.default:g}"
        if o.unset:
            default += " (unset until given)"
        rows.append(f"| `{o.name}` | {flags} | {default} | {_bounds(o)} | {o.unit} | {'yes' if o.group else ''} | "
                    f"{o.help.replace('|', '/')} |")
    return "\n".join(rows)
