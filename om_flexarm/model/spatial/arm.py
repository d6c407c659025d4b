"""Physical description of a spatial serial arm of flexible links (SI units, frozen dataclasses).

Frames (all right-handed, components of a child frame map to its parent by ``x_parent = R x_child``):

* the base frame, at ``base_position_m`` with orientation ``base_rotation`` in the global frame (any
  mounting); gravity ``gravity_m_s2`` is a global 3-vector;
* joint k sits in the frame at the (deformed) tip of link k-1 (the base frame for k = 1): a fixed offset
  ``offset_m`` and a fixed rotation ``offset_rotation`` (both in that frame), then the revolute rotation by
  ``theta_k`` about the unit ``axis`` (components in the offset frame) give link k's floating frame, whose
  x axis is the undeformed link axis;
* the tip frame of link k rides on its deformed tip node: origin at the tip node's displaced position,
  orientation turned by the tip node's three small rotations (:mod:`om_flexarm.spatial.dynamics`);
* a tip body (mass, inertia tensor about its centre of mass in tip-frame axes, offset of the centre of
  mass from the tip node) is carried rigidly by the tip frame: the next joint's actuator, or the end
  effector and payload.  The end effector is the point ``end_effector_offset_m`` of the last tip frame.

A link may be rigid (:class:`RigidLink`): a rigid body of any length (zero included) with no modes, whose
tip frame is its floating frame moved by ``(length_m, 0, 0)``; a yaw-and-shoulder base, a spherical wrist or
an actuator housing between two joints.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..modes import check_basis
from .modes import n_coordinates
from .sections import CircularTube, Section, stack


def _vector(name, value, n=3) -> np.ndarray:
    v = np.array(value, dtype=float).reshape(-1)
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name}: expected {n} finite numbers, got {value!r}")
    v.setflags(write=False)
    return v


def _rotation(name, value) -> np.ndarray:
    R = np.array(value, dtype=float)
    if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-10) or np.linalg.det(R) < 0:
        raise ValueError(f"{name}: expected a proper rotation matrix (3x3, orthonormal, det +1)")
    R.setflags(write=False)
    return R


@dataclass(frozen=True, eq=False)
class TipBody:
    """Rigid body at a link tip: mass, inertia about its centre of mass (tip axes), centre offset."""

    mass_kg: float = 0.0
    inertia_kg_m2: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))
    offset_m: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self):
        if not (np.isfinite(self.mass_kg) and self.mass_kg >= 0.0):
            raise ValueError(f"tip mass_kg: expected a finite value >= 0, got {self.mass_kg!r}")
        J = np.array(self.inertia_kg_m2, dtype=float)
        if J.shape != (3, 3) or not np.allclose(J, J.T, rtol=0, atol=1e-14 * max(1.0, np.abs(J).max())) \
                or np.linalg.eigvalsh(0.5 * (J + J.T)).min() < -1e-14 * max(1.0, np.abs(J).max()):
            raise ValueError("tip inertia_kg_m2: expected a symmetric positive semi-definite 3x3 tensor")
        J.setflags(write=False)
        object.__setattr__(self, "inertia_kg_m2", J)
        object.__setattr__(self, "offset_m", _vector("tip offset_m", self.offset_m))


@dataclass(frozen=True, eq=False)
class Joint:
    """Revolute joint: fixed offset and rotation in the previous tip frame, then rotation about ``axis``."""

    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    offset_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    offset_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self):
        a = np.array(_vector("joint axis", self.axis))
        if np.linalg.norm(a) < 1e-12:
            raise ValueError("joint axis: expected a non-zero vector")
        a = a / np.linalg.norm(a)
        a.setflags(write=False)
        object.__setattr__(self, "axis", a)
        object.__setattr__(self, "offset_m", _vector("joint offset_m", self.offset_m))
        object.__setattr__(self, "offset_rotation", _rotation("joint offset_rotation", self.offset_rotation))


@dataclass(frozen=True, eq=False)
class Link:
    """One flexible link: a clamped-free chain of equal 12-DOF elements with per-element sections."""

    length_m: float
    sections: tuple
    youngs_modulus_Pa: float
    shear_modulus_Pa: float
    density_kg_m3: float
    tip: TipBody = field(default_factory=TipBody)
    n_bending_z: int = 2
    n_bending_y: int = 0
    n_axial: int = 1
    n_torsion: int = 0
    modes_include_attached: bool = False
    basis: str = "clamped-free"       # or "static-corrected" (om_flexarm.model.modes)

    def __post_init__(self):
        check_basis(self.basis)
        for name in ("length_m", "youngs_modulus_Pa", "shear_modulus_Pa", "density_kg_m3"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0.0):
                raise ValueError(f"link {name}: expected a positive finite value, got {v!r}")
        secs = tuple(s.section() if hasattr(s, "section") else s for s in self.sections)
        if not secs or not all(isinstance(s, Section) for s in secs):
            raise ValueError("link sections: expected one section per element")
        object.__setattr__(self, "sections", secs)
        for name in ("n_bending_z", "n_bending_y", "n_axial", "n_torsion"):
            v = getattr(self, name)
            if int(v) != v or v < 0:
                raise ValueError(f"link {name}: expected an integer >= 0, got {v!r}")

    rigid = False

    @property
    def n_elements(self) -> int:
        return len(self.sections)

    @property
    def section_arrays(self):
        return stack(self.sections)

    @property
    def mode_counts(self) -> dict:
        return {"bending_z": self.n_bending_z, "bending_y": self.n_bending_y, "axial": self.n_axial,
                "torsion": self.n_torsion}

    @property
    def n_coordinates(self) -> int:
        """The link's modal coordinates: its normal modes and (static-corrected) static shapes."""
        return n_coordinates(self.mode_counts, self.n_elements, self.basis)

    @property
    def structural_mass_kg(self) -> float:
        return float(self.density_kg_m3 * self.section_arrays.A.sum() * self.length_m / self.n_elements)


@dataclass(frozen=True, eq=False)
class RigidLink:
    """A rigid link: a body (mass, centre of mass ``center_of_mass_m`` from the joint and inertia tensor
    about it, both in the link's floating-frame axes) and the length to the next joint along its x axis (any
    value >= 0; 0: two joints at one point).  No modes, no sections, no stress points; its mass is not
    structure (it is no part of the weight, as a tip body is not)."""

    length_m: float = 0.0
    body: TipBody = field(default_factory=TipBody)

    rigid = True
    sections = ()
    n_elements = 0
    n_coordinates = 0
    structural_mass_kg = 0.0

    def __post_init__(self):
        if not (np.isfinite(self.length_m) and self.length_m >= 0.0):
            raise ValueError(f"rigid link length_m: expected a finite value >= 0, got {self.length_m!r}")
        if not isinstance(self.body, TipBody):
            raise ValueError("rigid link body: expected a TipBody (mass, inertia about the centre of mass, "
                             "centre of mass from the joint)")

    @property
    def mode_counts(self) -> dict:
        return {"bending_z": 0, "bending_y": 0, "axial": 0, "torsion": 0}

    @property
    def tip(self) -> TipBody:
        """The body seen from the link's tip frame (the centre of mass from the tip): what the equations of
        motion carry, as a flexible link's tip body."""
        b = self.body
        return TipBody(b.mass_kg, b.inertia_kg_m2, b.offset_m - np.array([self.length_m, 0.0, 0.0]))


@dataclass(frozen=True, eq=False)
class Arm:
    """A spatial serial arm: links and joints from the base, base mounting, gravity and model options.

    ``geometric_stiffening`` adds the centrifugal axial-force stiffness of each link's own rotation
    (rate components normal to the link axis).  Rayleigh damping ``alpha M + beta K`` acts on the modal
    coordinates, ``M`` the beam's modal mass (translation and polar inertia) plus the tip mass point (not
    its rotary inertia), which in a plane is the planar model's choice.  ``joint_drives``: the drive train of
    every joint (:class:`om_flexarm.model.joints.Joint`: Spong's flexible joint and the rotor, as the planar
    ``Arm.joints``; docs/joints.md); (): rigid joints without rotors.
    """

    links: tuple
    joints: tuple
    base_position_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    base_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    gravity_m_s2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    geometric_stiffening: bool = False
    rayleigh_alpha_1_s: float = 0.0
    rayleigh_beta_s: float = 0.0
    end_effector_offset_m: np.ndarray = field(default_factory=lambda: np.zeros(3))
    joint_drives: tuple = ()     # one om_flexarm.model.joints.Joint per joint from the base; (): rigid, no rotors

    def __post_init__(self):
        object.__setattr__(self, "links", tuple(self.links))
        object.__setattr__(self, "joint_drives", tuple(self.joint_drives))
        if self.joint_drives and len(self.joint_drives) != len(self.links):
            raise ValueError(f"arm joint_drives: expected one drive train per joint ({len(self.links)}) or none, "
                             f"got {len(self.joint_drives)}")
        object.__setattr__(self, "joints", tuple(self.joints))
        if len(self.links) == 0 or len(self.links) != len(self.joints):
            raise ValueError(f"arm joints: expected one joint per link, got {len(self.joints)} joints for "
                             f"{len(self.links)} links")
        object.__setattr__(self, "base_position_m", _vector("arm base_position_m", self.base_position_m))
        object.__setattr__(self, "base_rotation", _rotation("arm base_rotation", self.base_rotation))
        object.__setattr__(self, "gravity_m_s2", _vector("arm gravity_m_s2", self.gravity_m_s2))
        object.__setattr__(self, "end_effector_offset_m",
                           _vector("arm end_effector_offset_m", self.end_effector_offset_m))
        for name in ("rayleigh_alpha_1_s", "rayleigh_beta_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"arm {name}: expected a finite value >= 0, got {v!r}")

    @property
    def n_links(self) -> int:
        return len(self.links)

    @property
    def structural_mass_kg(self) -> float:
        return float(sum(link.structural_mass_kg for link in self.links))


def tube_link(length_m, outer_diameters_m, n_elements, youngs_modulus_Pa, density_kg_m3, wall_ratio=0.1,
              poisson_ratio=0.3, tip: TipBody | None = None, n_ring=8, **modes) -> Link:
    """A link of circular tubes from its design variables, the outer diameters of its segments (the paper's
    D_ki) and optionally their wall ratios (one value for all, or one per segment): each segment covers
    ``n_elements / len(outer_diameters_m)`` consecutive elements.  ``modes``: ``n_bending_z``,
    ``n_bending_y``, ``n_axial``, ``n_torsion``, ``modes_include_attached``, ``basis``."""
    d = np.atleast_1d(np.asarray(outer_diameters_m, dtype=float))
    if d.ndim != 1 or len(d) == 0 or n_elements % len(d):
        raise ValueError(f"link n_elements: expected a multiple of the number of diameters ({len(d)}), "
                         f"got {n_elements}")
    w = np.asarray(wall_ratio, dtype=float).reshape(-1)
    if w.size == 1:
        w = np.full(len(d), w[0])
    if w.size != len(d):
        raise ValueError(f"link wall_ratio: expected one value or one per diameter ({len(d)}), got {wall_ratio!r}")
    if not -1.0 < poisson_ratio < 0.5:
        raise ValueError(f"link poisson_ratio: expected a value in (-1, 0.5), got {poisson_ratio!r}")
    per = n_elements // len(d)
    sections = tuple(CircularTube(float(di), float(wi), n_ring) for di, wi in zip(d, w) for _ in range(per))
    return Link(length_m, sections, youngs_modulus_Pa, youngs_modulus_Pa / (2.0 * (1.0 + poisson_ratio)),
                density_kg_m3, tip if tip is not None else TipBody(), **modes)
