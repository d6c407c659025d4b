"""Cross-section properties of beam elements.

A section type turns design variables (here outer diameters) into the element properties the finite
element model needs: area ``A``, second moment of area ``I`` and the outer-fibre distance ``c`` used for
bending stress.  Section types are small frozen dataclasses so that other shapes (solid, rectangular) can
be added beside :class:`Tube` without touching the FE code.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SectionProperties:
    """Per-element section properties of one link (arrays of length n_elements), SI units."""

    area_m2: np.ndarray
    second_moment_m4: np.ndarray
    fibre_distance_m: np.ndarray

    def __post_init__(self):
        for name in ("area_m2", "second_moment_m4", "fibre_distance_m"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.ndim != 1 or not np.all(np.isfinite(value)) or np.any(value <= 0.0):
                raise ValueError(f"section {name}: expected positive finite values, got {value}")
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class Tube:
    """Thin- or thick-walled circular tube with wall thickness ``wall_ratio * D`` (paper: 0.1)."""

    wall_ratio: float = 0.1

    def __post_init__(self):
        if not 0.0 < self.wall_ratio <= 0.5:
            raise ValueError(f"tube wall_ratio: expected a value in (0, 0.5], got {self.wall_ratio}")

    @property
    def inner_ratio(self) -> float:
        """Inner over outer diameter."""
        return 1.0 - 2.0 * self.wall_ratio

    def area_factor(self) -> float:
        """A = area_factor * D**2."""
        return np.pi / 4.0 * (1.0 - self.inner_ratio**2)

    def inertia_factor(self) -> float:
        """I = inertia_factor * D**4."""
        return np.pi / 64.0 * (1.0 - self.inner_ratio**4)

    def properties(self, outer_diameters_m) -> SectionProperties:
        d = np.asarray(outer_diameters_m, dtype=float)
        if np.any(~np.isfinite(d)) or np.any(d <= 0.0):
            raise ValueError(f"tube outer diameter: expected positive values in m, got {d}")
        return SectionProperties(self.area_factor() * d**2, self.inertia_factor() * d**4, 0.5 * d)

    def derivatives(self, outer_diameters_m):
        """``(dA/dD, dI/dD, dc/dD)`` per element at the given outer diameters (m)."""
        d = np.asarray(outer_diameters_m, dtype=float)
        return 2.0 * self.area_factor() * d, 4.0 * self.inertia_factor() * d**3, np.full_like(d, 0.5)


@dataclass(frozen=True)
class GivenSection:
    """A section given directly by A, I and c (no design variables); for verification cases."""

    area_m2: float
    second_moment_m4: float
    fibre_distance_m: float

    def properties(self, n_elements: int) -> SectionProperties:
        ones = np.ones(int(n_elements))
        return SectionProperties(self.area_m2 * ones, self.second_moment_m4 * ones,
                                 self.fibre_distance_m * ones)
