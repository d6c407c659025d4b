"""The points of a sweep: grid, list or Latin hypercube of case keys, times the multistart designs.

Everything here is deterministic and portable: the random numbers of the Latin hypercube and of the
initial designs come from SHA-256 of (seed, stream, index), not from a library generator whose stream
could change between versions, so the same sweep file gives the same points, and the same point ids,
on any machine.  A point's id is a hash of what defines its run: the parsed case file, the full list of
overrides, the mode (optimise or simulate) and the optimisation settings.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass

import om_flexarm as fa

from .spec import DESIGN_KEY, SweepError, SweepSpec

DIAMETER_RESOLUTION_M = 1e-6        # random initial diameters are rounded to 1 um (readable overrides)


@dataclass(frozen=True)
class Point:
    index: int
    id: str
    overrides: tuple[str, ...]       # every --set override of this point, the fixed ones first
    inputs: dict                     # varied key -> value
    start: int | None                # multistart index
    initial_diameters_m: tuple | None

    def to_dict(self) -> dict:
        return {"index": self.index, "id": self.id, "overrides": list(self.overrides), "inputs": self.inputs,
                "start": self.start, "initial_diameters_m": None if self.initial_diameters_m is None
                else list(self.initial_diameters_m)}


def uniform(seed: int, stream: str, i: int) -> float:
    """A portable pseudo-random number in [0, 1) for (seed, stream, i)."""
    digest = hashlib.sha256(f"{seed}:{stream}:{i}".encode()).digest()
    return int.from_bytes(digest[:7], "big") / 2.0**56


def permutation(seed: int, stream: str, n: int) -> list[int]:
    """A portable pseudo-random permutation of range(n)."""
    return sorted(range(n), key=lambda i: hashlib.sha256(f"{seed}:{stream}:perm:{i}".encode()).digest())


def latin_hypercube(n: int, dims: int, seed: int, stream: str = "lhs") -> list[list[float]]:
    """n points in [0, 1)^dims, one in each of the n strata of every dimension."""
    out = [[0.0] * dims for _ in range(n)]
    for d in range(dims):
        perm = permutation(seed, f"{stream}:{d}", n)
        for i in range(n):
            out[i][d] = (perm[i] + uniform(seed, f"{stream}:{d}", i)) / n
    return out


def toml_literal(value) -> str:
    """A value as a TOML literal for a ``--set`` override (floats round-trip exactly)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"not a finite number: {value!r}")
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_literal(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as a TOML value")


def _varied_points(spec: SweepSpec) -> list[dict]:
    if not spec.keys:
        return [{}]
    if spec.method == "grid":
        return [dict(zip((k.key for k in spec.keys), combo))
                for combo in itertools.product(*(k.values for k in spec.keys))]
    if spec.method == "list":
        return [{k.key: k.values[i] for k in spec.keys} for i in range(len(spec.keys[0].values))]
    unit = latin_hypercube(spec.n, len(spec.keys), spec.seed)
    return [{k.key: k.lower + (k.upper - k.lower) * u for k, u in zip(spec.keys, row)} for row in unit]


def multistart_designs(spec: SweepSpec) -> list[dict]:
    """The multistart's initial designs: a Latin hypercube over the started diameters, as override maps."""
    ms = spec.multistart
    if ms is None:
        return [{}]
    case = fa.load_case(spec.case_path, spec.fixed)
    if ms.key == DESIGN_KEY:
        groups = [(f"links.{k + 1}.outer_diameters_m", len(link.outer_diameters_m))
                  for k, link in enumerate(case.links)]
    else:
        k = ms.key.split(".")[1]
        links = case.links if k == "*" else [case.links[int(k) - 1]]
        groups = [(ms.key, len(links[0].outer_diameters_m))]
    dims = sum(n for _, n in groups)
    unit = latin_hypercube(ms.n, dims, ms.seed, stream="multistart")
    out = []
    for row in unit:
        values, start = {}, 0
        for key, n in groups:
            d = [ms.lower_m + (ms.upper_m - ms.lower_m) * u for u in row[start:start + n]]
            values[key] = [round(x / DIAMETER_RESOLUTION_M) * DIAMETER_RESOLUTION_M for x in d]
            values[key] = [float(f"{x:.9g}") for x in values[key]]
            start += n
        out.append(values)
    return out


def point_id(spec: SweepSpec, overrides, simulate_only: bool) -> str:
    payload = {"case": spec.case_data, "overrides": list(overrides), "mode": "simulate" if simulate_only else "optimize",
               "optimization": None if simulate_only else spec.optimization}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def plan(spec: SweepSpec, simulate_only: bool = False) -> list[Point]:
    """Every point of the sweep, in a fixed order: the varied values (first key slowest), then the starts."""
    points = []
    starts = multistart_designs(spec)
    for inputs in _varied_points(spec):
        for s, design in enumerate(starts):
            overrides = list(spec.fixed) + [f"{k}={toml_literal(v)}" for k, v in inputs.items()]
            overrides += [f"{k}={toml_literal(v)}" for k, v in design.items()]
            initial = tuple(x for v in design.values() for x in v) if design else None
            points.append(Point(index=len(points), id=point_id(spec, overrides, simulate_only),
                                overrides=tuple(overrides),
                                inputs={k: (list(v) if isinstance(v, tuple) else v) for k, v in inputs.items()},
                                start=s if spec.multistart else None, initial_diameters_m=initial))
    ids = [p.id for p in points]
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise SweepError(f"{spec.source}: vary.keys: two points are the same run (id {dup}): "
                         "repeated values?")
    return points
