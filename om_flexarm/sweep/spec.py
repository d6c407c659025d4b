"""Sweep files: a TOML description of a design study, validated into a :class:`SweepSpec`.

A sweep file names a case, the case keys to vary (the dotted ``--set`` paths), an optional multistart
(random initial designs) and the optimisation settings::

    name = "pareto_duration"
    case = "../cases/two_link_deploy.toml"      # relative to the sweep file
    set = ["simulation.n_time_points=201"]      # fixed overrides, applied to every point (optional)

    [vary]
    method = "grid"                             # grid (default): every combination; list: i-th values
                                                # together; lhs: Latin hypercube of n points
    [vary.keys]
    "trajectory.duration_s" = { start = 0.25, stop = 1.0, num = 7 }   # grid: evenly spaced, ends included
    "links.2.tip_mass_kg" = [0.5, 1.0, 2.0]                           # grid or list: the values

    [multistart]                                # optional: n random initial designs for every point
    n = 12
    seed = 1
    key = "design"                              # every diameter; or "links.K.outer_diameters_m"
    lower_m = 0.025
    upper_m = 0.09

    [optimization]
    aggregation = "ks-adaptive"
    rho = 50.0
    maxiter = 100

The ``[optimization]`` keys are the design problem's options, declared once
(:data:`om_flexarm.components.options.OPTIONS`): the same names as :func:`om_flexarm.build_problem`'s keywords
and ``om-flexarm optimize``'s flags (``fd_step``, ``--fd-step``), the same defaults, choices and bounds, and
the same one-line error for a bad value (``optimization.tol: expected a positive finite number, got -1``);
``move_limit = "off"`` is plain SLSQP (TOML has no None).
Every mistake is one :class:`SweepError` line naming the file and the key.  The sweep file and its case
file are read as case files are (:func:`om_flexarm.case.loading.read_case_text`: a regular file of at most
1 MiB, UTF-8; a FIFO or a device is refused without reading it).  A sweep has at most :data:`MAX_POINTS`
points (varied points times multistart designs; every ``num``, ``vary.n`` and ``multistart.n`` too): a
larger study is refused before any point is made.  Only the stable public API of the package is used
(``load_case``, ``build_problem``, the ``Case`` dataclasses).
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import om_flexarm as fa
from om_flexarm.case.loading import _toml, read_case_text
from om_flexarm.case.schema import short_repr
from om_flexarm.components.options import OPTIONS, OptionError, check_together

METHODS = ("grid", "list", "lhs")
DESIGN_KEY = "design"       # multistart key meaning the whole design vector (every link's diameters)
MAX_POINTS = 10_000       # points of one sweep (varied points x multistart designs): a larger study is refused
# the options a sweep's settings always hold (given or at their default; their values are hashed into the point
# ids, so these stay the ones of earlier versions and the ids of a sweep file that gives no other key stay the
# same); every other option of OPTIONS is held only where the file gives it
RECORDED = ("aggregation", "rho", "derivatives", "tol", "maxiter", "first_step_mm", "on_failure")


class SweepError(fa.CaseError):
    """A sweep file is malformed; the message is one line naming the file and the key."""


@dataclass(frozen=True)
class VaryKey:
    key: str                         # dotted --set path
    values: tuple = ()               # grid / list: the values
    lower: float | None = None       # lhs: the interval
    upper: float | None = None


@dataclass(frozen=True)
class Multistart:
    n: int
    seed: int
    key: str                         # "design" or "links.K.outer_diameters_m"
    lower_m: float
    upper_m: float


@dataclass(frozen=True)
class SweepSpec:
    name: str
    description: str
    source: str                      # the sweep file
    case_path: Path                  # resolved
    case_text: str                   # the case file (shipped to the workers)
    case_data: dict                  # parsed (hashed into the point ids)
    fixed: tuple[str, ...]           # overrides applied to every point
    method: str
    keys: tuple[VaryKey, ...]
    n: int | None                    # lhs: number of points
    seed: int                        # lhs seed
    multistart: Multistart | None
    optimization: dict = field(default_factory=dict)


TOP_KEYS = ("name", "description", "case", "set", "vary", "multistart", "optimization")


def _fail(source, where, msg):
    raise SweepError(f"{source}: {where}: {msg}")


def _number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _known(table: dict, allowed, source, where):
    for k in table:
        if k not in allowed:
            _fail(source, f"{where}{k}", f"unknown key (expected one of {', '.join(allowed)})")


def check_case_key(case, key: str, source: str, where: str) -> None:
    """A dotted --set path must name a field of the case: ``table.key`` or ``links.K.key`` (K = 1..n, *)."""
    parts = key.split(".")
    if parts[0] == "links":
        if len(parts) != 3:
            _fail(source, where, f"expected links.K.key (K = 1..{len(case.links)} or *), got {key!r}")
        if parts[1] != "*" and not (parts[1].isdigit() and 1 <= int(parts[1]) <= len(case.links)):
            _fail(source, where, f"link index expected in 1..{len(case.links)} or *, got {key!r}")
        names = [f.name for f in dataclasses.fields(case.links[0])]
    elif len(parts) == 1:
        names = ["name", "description"]
    elif len(parts) == 2 and parts[0] in ("trajectory", "model", "simulation", "constraints", "design"):
        names = [f.name for f in dataclasses.fields(getattr(case, parts[0]))]
    else:
        _fail(source, where, f"expected a case key such as trajectory.duration_s or links.2.tip_mass_kg, "
                             f"got {key!r}")
    if parts[-1] not in names:
        _fail(source, where, f"{key!r} is not a case key (expected one of {', '.join(sorted(names))} "
                             f"after {'.'.join(parts[:-1]) or 'the top level'})")


def _vary_value(value, source, where):
    if _number(value) or isinstance(value, (bool, str)):
        return value
    if isinstance(value, list) and all(_number(v) for v in value):
        return [float(v) for v in value]
    _fail(source, where, f"expected a number, string, boolean or list of numbers, got {value!r}")


def _parse_vary(raw, method, source):
    if not isinstance(raw, dict) or not raw:
        _fail(source, "vary.keys", "expected a table of case keys, e.g. \"trajectory.duration_s\" = [0.25, 0.5]")
    keys = []
    for key, spec in raw.items():
        where = f'vary.keys."{key}"'
        if method == "lhs":
            if not isinstance(spec, dict) or set(spec) != {"lower", "upper"}:
                _fail(source, where, f"expected {{ lower = ..., upper = ... }} for method 'lhs', got {spec!r}")
            lo, hi = spec["lower"], spec["upper"]
            if not (_number(lo) and _number(hi)) or not lo < hi:
                _fail(source, where, f"expected numbers with lower < upper, got {spec!r}")
            keys.append(VaryKey(key, lower=float(lo), upper=float(hi)))
            continue
        if isinstance(spec, dict):
            if method != "grid" or set(spec) != {"start", "stop", "num"}:
                _fail(source, where, "expected a list of values" + (" or { start, stop, num }" if method == "grid"
                                                                    else f" for method '{method}'")
                      + f", got {spec!r}")
            start, stop, num = spec["start"], spec["stop"], spec["num"]
            if not (_number(start) and _number(stop)) or not _int(num) or not 1 <= num <= MAX_POINTS:
                _fail(source, where, f"expected numbers start, stop and an integer num from 1 to {MAX_POINTS} "
                                     f"(the most points of a sweep), got {short_repr(spec)}")
            values = [float(start)] if num == 1 else [start + (stop - start) * i / (num - 1) for i in range(num)]
            if _int(start) and _int(stop) and all(float(v).is_integer() for v in values):
                values = [int(round(v)) for v in values]       # integer keys, e.g. simulation.n_time_points
            else:
                values = [float(v) for v in values]
        elif isinstance(spec, list) and spec:
            values = [_vary_value(v, source, f"{where}[{i}]") for i, v in enumerate(spec)]
        else:
            _fail(source, where, f"expected a non-empty list of values, got {spec!r}")
        keys.append(VaryKey(key, values=tuple(tuple(v) if isinstance(v, list) else v for v in values)))
    if method == "list":
        lengths = {len(k.values) for k in keys}
        if len(lengths) > 1:
            first = keys[0]
            for k in keys:
                if len(k.values) != len(first.values):
                    _fail(source, f'vary.keys."{k.key}"', f"expected {len(first.values)} values (as many as "
                                                          f"{first.key!r}, method 'list'), got {len(k.values)}")
    return tuple(keys)


def load_sweep(path) -> SweepSpec:
    """Read and validate a sweep file (and its case, with the fixed overrides)."""
    path = Path(path)
    source = str(path)
    try:
        data = _toml(read_case_text(path, "sweep file"), source, "sweep file")
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{source}: not valid TOML ({exc})") from None
    except fa.CaseError as exc:
        raise SweepError(str(exc)) from None
    _known(data, TOP_KEYS, source, "")

    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name or any(c in name for c in "/\\"):
        _fail(source, "name", f"expected a non-empty string without slashes, got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        _fail(source, "description", f"expected a string, got {description!r}")
    if "case" not in data:
        _fail(source, "case", "missing key, expected the case file (path relative to the sweep file)")
    if not isinstance(data["case"], str):
        _fail(source, "case", f"expected a path string, got {data['case']!r}")
    case_path = (path.parent / data["case"]).resolve()
    try:
        case_text = read_case_text(case_path)
        case_data = _toml(case_text, str(case_path))
    except fa.CaseError as exc:
        _fail(source, "case", str(exc))
    except tomllib.TOMLDecodeError as exc:
        _fail(source, "case", f"{case_path} is not valid TOML ({exc})")
    fixed = data.get("set", [])
    if not isinstance(fixed, list) or not all(isinstance(s, str) for s in fixed):
        _fail(source, "set", f"expected a list of \"dotted.key=value\" strings, got {fixed!r}")
    try:
        case = fa.load_case(case_path, fixed)
    except fa.CaseError as exc:
        _fail(source, "set" if fixed else "case", str(exc))

    vary = data.get("vary", {})
    if not isinstance(vary, dict):
        _fail(source, "vary", f"expected a table, got {vary!r}")
    _known(vary, ("method", "n", "seed", "keys"), source, "vary.")
    method = vary.get("method", "grid")
    if method not in METHODS:
        _fail(source, "vary.method", f"expected one of {', '.join(METHODS)}, got {method!r}")
    keys: tuple[VaryKey, ...] = ()
    if "keys" in vary:
        keys = _parse_vary(vary["keys"], method, source)
        for k in keys:
            check_case_key(case, k.key, source, f'vary.keys."{k.key}"')
    elif vary:
        _fail(source, "vary.keys", "missing table, expected the case keys to vary")
    n = vary.get("n")
    seed = vary.get("seed", 0)
    if method == "lhs":
        if not _int(n) or not 1 <= n <= MAX_POINTS:
            _fail(source, "vary.n", f"expected an integer from 1 to {MAX_POINTS} (number of Latin hypercube "
                                    f"points; the most points of a sweep), got {short_repr(n)}")
    elif n is not None:
        _fail(source, "vary.n", f"only for method 'lhs', got method {method!r}")
    if not _int(seed):
        _fail(source, "vary.seed", f"expected an integer, got {seed!r}")

    multistart = None
    if "multistart" in data:
        ms = data["multistart"]
        if not isinstance(ms, dict):
            _fail(source, "multistart", f"expected a table, got {ms!r}")
        _known(ms, ("n", "seed", "key", "lower_m", "upper_m"), source, "multistart.")
        n_ms = ms.get("n")
        if not _int(n_ms) or not 1 <= n_ms <= MAX_POINTS:
            _fail(source, "multistart.n", f"expected an integer from 1 to {MAX_POINTS} (number of initial designs; "
                                          f"the most points of a sweep), got {short_repr(n_ms)}")
        ms_seed = ms.get("seed", 0)
        if not _int(ms_seed):
            _fail(source, "multistart.seed", f"expected an integer, got {ms_seed!r}")
        key = ms.get("key", DESIGN_KEY)
        if key != DESIGN_KEY:
            if not isinstance(key, str) or not key.endswith(".outer_diameters_m") or key.split(".")[0] != "links":
                _fail(source, "multistart.key", f"expected \"design\" or \"links.K.outer_diameters_m\", got {key!r}")
            check_case_key(case, key, source, "multistart.key")
        lo = ms.get("lower_m", case.design.lower_m)
        hi = ms.get("upper_m", case.design.upper_m)
        for k, v in (("lower_m", lo), ("upper_m", hi)):
            if not _number(v) or v <= 0:
                _fail(source, f"multistart.{k}", f"expected a positive diameter in m, got {v!r}")
        if not lo < hi:
            _fail(source, "multistart.upper_m", f"expected > lower_m ({lo:g} m), got {hi:g}")
        if lo < case.design.lower_m or hi > case.design.upper_m:
            _fail(source, "multistart.lower_m" if lo < case.design.lower_m else "multistart.upper_m",
                  f"expected within the case's design bounds [{case.design.lower_m:g}, {case.design.upper_m:g}] m, "
                  f"got [{lo:g}, {hi:g}]")
        multistart = Multistart(n_ms, ms_seed, key, float(lo), float(hi))

    varied = (n if method == "lhs" else len(keys[0].values) if method == "list" and keys
              else math.prod(len(k.values) for k in keys))
    total = varied * (multistart.n if multistart else 1)
    if total > MAX_POINTS:
        _fail(source, "multistart.n" if multistart else "vary.keys",
              f"expected at most {MAX_POINTS} points in the sweep, got {total} ({varied} varied points"
              + (f" x {multistart.n} initial designs)" if multistart else ")"))

    opt = data.get("optimization", {})
    if not isinstance(opt, dict):
        _fail(source, "optimization", f"expected a table, got {opt!r}")
    _known(opt, tuple(OPTIONS), source, "optimization.")
    settings = {}
    for key in OPTIONS:          # each key checked as build_problem checks it (one declaration, one wording)
        if key in opt or key in RECORDED:
            try:
                settings[key] = OPTIONS[key].check(opt.get(key, OPTIONS[key].default), f"optimization.{key}")
            except OptionError as exc:
                raise SweepError(f"{source}: {exc}") from None
    try:
        check_together(settings, lambda k: f"optimization.{k}", off='"off"')
    except OptionError as exc:
        raise SweepError(f"{source}: {exc}") from None
    try:        # the package's own checks of the settings, on the base case (no recording, nothing run)
        fa.build_problem(case, recorder=None, **settings).cleanup()
    except (ValueError, TypeError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        key = next((k for k in settings if msg.startswith(f"{k}: ")), None) or \
            next((k for k in ("aggregation", "derivatives", "on_failure") if k in msg), "")
        if key and msg.startswith(f"{key}: "):
            msg = msg[len(key) + 2:]
        _fail(source, f"optimization.{key}" if key else "optimization", msg)

    return SweepSpec(name=name, description=description, source=source, case_path=case_path,
                     case_text=case_text, case_data=case_data, fixed=tuple(fixed), method=method, keys=keys,
                     n=n if method == "lhs" else None, seed=seed, multistart=multistart, optimization=settings)
