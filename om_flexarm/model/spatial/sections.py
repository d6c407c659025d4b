"""Cross-sections of spatial beam elements (the paper's design variables, eq. 1: cross-sectional dimensions).

A :class:`Section` holds the properties one 12-DOF element needs, in SI units and in the element's local
axes (``x`` along the beam, ``y`` "up" = the paper's top fibre, ``z = x cross y``):

* ``area_m2`` A, ``iy_m4`` I_y = int z^2 dA (bending about local y, deflection w along z),
  ``iz_m4`` I_z = int y^2 dA (bending about local z, deflection v along y; the planar model's I);
* ``torsion_constant_m4`` J (torsional stiffness G J) and ``torsion_shear_radius_m`` r_t, so that the
  largest torsional shear stress is ``tau = T r_t / J``;
* ``polar_moment_m4`` I_p = I_y + I_z (polar mass inertia per length rho I_p);
* the stress points: a ring of points ``(y, z)`` on the section outline with labels, "top" (+y) and
  "bottom" (-y) among them.

Shapes: :class:`CircularTube` (outer diameter, wall ratio; the paper's section), :class:`RectangularTube`
(width along z, height along y, wall) and :class:`GivenSection` (properties given directly).  Bad input
raises a one-line ``ValueError`` that names the field.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def _positive(name: str, value) -> float:
    v = float(value)
    if not np.isfinite(v) or v <= 0.0:
        raise ValueError(f"section {name}: expected a positive finite value in SI units, got {value!r}")
    return v


@dataclass(frozen=True)
class Section:
    """Properties of one element's cross-section (SI units, local axes; see the module docstring)."""

    area_m2: float
    iy_m4: float
    iz_m4: float
    torsion_constant_m4: float
    torsion_shear_radius_m: float
    points_y_m: tuple[float, ...]
    points_z_m: tuple[float, ...]
    point_labels: tuple[str, ...]

    def __post_init__(self):
        for name in ("area_m2", "iy_m4", "iz_m4", "torsion_constant_m4", "torsion_shear_radius_m"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        y = tuple(float(v) for v in self.points_y_m)
        z = tuple(float(v) for v in self.points_z_m)
        labels = tuple(str(s) for s in self.point_labels)
        if not (len(y) == len(z) == len(labels)) or len(y) == 0:
            raise ValueError(f"section points: expected equal non-zero numbers of y, z and labels, got "
                             f"{len(y)}, {len(z)}, {len(labels)}")
        if not np.all(np.isfinite(y + z)):
            raise ValueError("section points: expected finite coordinates in m")
        if len(set(labels)) != len(labels):
            raise ValueError(f"section point_labels: expected distinct labels, got {labels}")
        object.__setattr__(self, "points_y_m", y)
        object.__setattr__(self, "points_z_m", z)
        object.__setattr__(self, "point_labels", labels)

    @property
    def polar_moment_m4(self) -> float:
        """I_p = I_y + I_z: the polar second moment (its product with rho is the polar mass inertia)."""
        return self.iy_m4 + self.iz_m4

    @property
    def n_points(self) -> int:
        return len(self.point_labels)


def ring_labels(n: int) -> tuple[str, ...]:
    """Labels of ``n`` ring points at angles 360 i / n from +y towards +z: 'top', 'bottom', 'a045', ..."""
    out = []
    for i in range(n):
        deg = 360.0 * i / n
        out.append("top" if i == 0 else "bottom" if 2 * i == n else f"a{deg:05.1f}".replace(".0", ""))
    return tuple(out)


@dataclass(frozen=True)
class CircularTube:
    """Hollow circular tube, wall thickness ``wall_ratio * D`` (paper: 0.1); ``n_ring`` stress points."""

    outer_diameter_m: float
    wall_ratio: float = 0.1
    n_ring: int = 8

    def __post_init__(self):
        _positive("outer_diameter_m", self.outer_diameter_m)
        if not 0.0 < float(self.wall_ratio) <= 0.5:
            raise ValueError(f"section wall_ratio: expected a value in (0, 0.5], got {self.wall_ratio!r}")
        if int(self.n_ring) != self.n_ring or self.n_ring < 8 or self.n_ring % 2:
            raise ValueError(f"section n_ring: expected an even integer >= 8, got {self.n_ring!r}")

    def section(self) -> Section:
        D = float(self.outer_diameter_m)
        d = D * (1.0 - 2.0 * self.wall_ratio)
        A = np.pi / 4.0 * (D**2 - d**2)
        Ib = np.pi / 64.0 * (D**4 - d**4)
        ang = 2.0 * np.pi * np.arange(self.n_ring) / self.n_ring
        y, z = 0.5 * D * np.cos(ang), 0.5 * D * np.sin(ang)
        y[np.abs(y) < 1e-15 * D] = 0.0
        z[np.abs(z) < 1e-15 * D] = 0.0
        return Section(A, Ib, Ib, 2.0 * Ib, 0.5 * D, tuple(y), tuple(z), ring_labels(self.n_ring))


@dataclass(frozen=True)
class RectangularTube:
    """Hollow rectangular tube: ``width_m`` along local z, ``height_m`` along local y, uniform ``wall_m``.

    Torsion by Bredt's thin-walled formulas on the wall's mid-line (A_m = (b - t)(h - t)):
    J = 4 A_m^2 t / perimeter_m, tau = T / (2 A_m t), so r_t = J / (2 A_m t).  Eight stress points:
    the mid-sides ('top' = +y, 'bottom', '+z', '-z') and the four outer corners.
    """

    width_m: float
    height_m: float
    wall_m: float

    def __post_init__(self):
        for name in ("width_m", "height_m", "wall_m"):
            _positive(name, getattr(self, name))
        if not 2.0 * self.wall_m < min(self.width_m, self.height_m):
            raise ValueError(f"section wall_m: expected less than half the smaller outer dimension, "
                             f"got {self.wall_m!r}")

    def section(self) -> Section:
        b, h, t = float(self.width_m), float(self.height_m), float(self.wall_m)
        bi, hi = b - 2 * t, h - 2 * t
        A = b * h - bi * hi
        Iz = (b * h**3 - bi * hi**3) / 12.0
        Iy = (h * b**3 - hi * bi**3) / 12.0
        Am = (b - t) * (h - t)
        J = 4.0 * Am**2 * t / (2.0 * (b - t) + 2.0 * (h - t))
        y = (h / 2, h / 2, 0.0, -h / 2, -h / 2, -h / 2, 0.0, h / 2)
        z = (0.0, b / 2, b / 2, b / 2, 0.0, -b / 2, -b / 2, -b / 2)
        labels = ("top", "top+z", "+z", "bottom+z", "bottom", "bottom-z", "-z", "top-z")
        return Section(A, Iy, Iz, J, J / (2.0 * Am * t), y, z, labels)


@dataclass(frozen=True)
class GivenSection:
    """A section given by its properties and its stress points (``points`` = ((label, y, z), ...))."""

    area_m2: float
    iy_m4: float
    iz_m4: float
    torsion_constant_m4: float
    torsion_shear_radius_m: float
    points: tuple[tuple[str, float, float], ...]

    def section(self) -> Section:
        try:
            labels, y, z = zip(*self.points)
        except (TypeError, ValueError):
            raise ValueError("section points: expected ((label, y_m, z_m), ...)") from None
        return Section(self.area_m2, self.iy_m4, self.iz_m4, self.torsion_constant_m4,
                       self.torsion_shear_radius_m, y, z, labels)


@dataclass(frozen=True)
class SectionArrays:
    """Per-element properties of one link stacked into arrays of length n_elements (for vectorised FE)."""

    A: np.ndarray
    Iy: np.ndarray
    Iz: np.ndarray
    J: np.ndarray
    Ip: np.ndarray
    r_t: np.ndarray
    py: np.ndarray       # (n_el, n_points)
    pz: np.ndarray       # (n_el, n_points)
    labels: tuple[str, ...]


def stack(sections) -> SectionArrays:
    """Stack element sections (all with the same stress-point labels) into :class:`SectionArrays`."""
    sections = tuple(s.section() if hasattr(s, "section") else s for s in sections)
    if not sections:
        raise ValueError("section list: expected at least one element section")
    labels = sections[0].point_labels
    if any(s.point_labels != labels for s in sections):
        raise ValueError("section point_labels: expected the same stress points on every element of a link")

    def arr(name):
        return np.array([getattr(s, name) for s in sections], dtype=float)

    return SectionArrays(arr("area_m2"), arr("iy_m4"), arr("iz_m4"), arr("torsion_constant_m4"),
                         arr("polar_moment_m4"), arr("torsion_shear_radius_m"),
                         np.array([s.points_y_m for s in sections]), np.array([s.points_z_m for s in sections]),
                         labels)
