"""Reading case files: TOML text -> validated :class:`~om_flexarm.case.case.Case`, with ``--set`` overrides."""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path

from .case import Case, case_from_dict
from .schema import CaseError


def parse_override(text: str):
    """``dotted.key=value`` -> (path list, value); the value is read as TOML, else as a string."""
    if "=" not in text:
        raise CaseError(f"--set {text}: expected dotted.key=value")
    path, raw = text.split("=", 1)
    path = path.strip()
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    parts = path.split(".")
    if not path or any(not p for p in parts):
        raise CaseError(f"--set {text}: expected dotted.key=value")
    return parts, value


def apply_overrides(data: dict, overrides, source: str = "<case>") -> dict:
    """Apply ``--set`` overrides; ``links.2.x`` is link 2 (1-based), ``links.*.x`` every link."""
    data = copy.deepcopy(data)
    for text in overrides or ():
        parts, value = parse_override(text)
        if parts[0] == "links":
            if len(parts) != 3:
                raise CaseError(f"--set {text}: expected links.K.key=value (K = 1..n or *)")
            links = data.get("links", [])
            if parts[1] == "*":
                targets = links
            elif parts[1].isdigit() and 1 <= int(parts[1]) <= len(links):
                targets = [links[int(parts[1]) - 1]]
            else:
                raise CaseError(f"--set {text}: link index expected in 1..{len(links)} or *, got {parts[1]}")
            for link in targets:
                link[parts[2]] = value
            continue
        node = data
        for p in parts[:-1]:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise CaseError(f"--set {text}: {p} is not a table")
        node[parts[-1]] = value
    return data


def load_case(path, overrides=()) -> Case:
    """Read and validate a case file; ``overrides`` are ``dotted.key=value`` strings."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise CaseError(f"{path}: cannot read the case file ({exc.strerror})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path}: not valid TOML ({exc})") from None
    return case_from_dict(apply_overrides(data, overrides, str(path)), str(path))


