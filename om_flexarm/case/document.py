"""A parsed case document -> its validated Case: planar (:mod:`om_flexarm.case.case`) or spatial
(``[model] kind = "spatial"``, :mod:`om_flexarm.case.spatial`)."""
from __future__ import annotations

from .case import Case, planar_case_from_dict
from .spatial import spatial_case_from_dict


def case_from_dict(data: dict, source: str = "<case>") -> Case:
    """Validate a parsed TOML document and build the :class:`Case` (a spatial one for ``model.kind``)."""
    if isinstance(data.get("model"), dict) and data["model"].get("kind") == "spatial":
        return spatial_case_from_dict(data, source)
    return planar_case_from_dict(data, source)
