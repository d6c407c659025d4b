"""Drives sized by their loads (``[drives]``): the catalog file format, the fitted law and the drives of a case.

A drive catalog (``om_flexarm/data/drives/NAME.toml``, keys ``SCHEMA["drive catalog"]`` and ``SCHEMA["drive
catalog units"]``) lists real units: rated and peak output torque, largest output speed, mass, rotor inertia
reflected to the output (``J_rotor N^2``), torsional stiffness and the source of the numbers.

:class:`DriveLaw` fits power laws ``y = a T^b`` of the rated torque ``T`` to the catalog (least squares of
``ln y`` on ``ln T``) for the mass, the rotor inertia, the peak torque and the largest speed, so that a joint's
drive size is one continuous design variable (its rated torque).

Where a drive acts (both model kinds):

* its mass is a point mass at the tip of the previous link (drive k + 1 on link k's tip; the base drive sits on
  the ground and moves nothing), replacing or adding to that link's ``tip_mass_kg`` (``tip_mass_is_drive``);
* its rotor inertia at the output, ``J``, acts on its own joint: with the joint motion prescribed the drive
  must deliver ``tau_drive = tau + J theta_ddot`` (``tau`` the simulated joint torque, ``theta_ddot`` the
  joint's relative acceleration); the reaction on the previous link is ``J theta_ddot / N`` (N the gear
  ratio), neglected (rigid-joint model, as Spong's);
* its limits over every task: ``|tau_drive| <= peak (1 - |theta_dot| / speed)`` (the torque-speed line from the
  peak torque at standstill to no torque at the no-load speed ``speed``), ``rms(tau_drive) <= rated``,
  ``|theta_dot| <= speed``.

Plain Python and numpy (no OpenMDAO): :mod:`om_flexarm.components.drive_sizing` and
:mod:`om_flexarm.components.drive_limits` wrap it.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .schema import SCHEMA, CaseError, check_table, short_repr

CATALOG_DIR = Path(__file__).resolve().parent.parent / "data" / "drives"
# the quantities of the law, each a power law of the rated torque fitted to the catalog
LAW_QUANTITIES = ("mass_kg", "rotor_inertia_kg_m2", "peak_torque_Nm", "max_speed_rad_s")


@dataclass(frozen=True)
class DriveUnit:
    """One catalog unit (SI units at the output); ``torsional_stiffness_Nm_rad`` 0 when not given."""

    name: str
    rated_torque_Nm: float
    peak_torque_Nm: float
    max_speed_rad_s: float
    mass_kg: float
    rotor_inertia_kg_m2: float
    torsional_stiffness_Nm_rad: float
    source: str


@dataclass(frozen=True)
class DriveCatalog:
    name: str
    description: str
    source: str
    units: tuple[DriveUnit, ...]
    path: str = ""

    def unit(self, name: str) -> DriveUnit:
        for u in self.units:
            if u.name == name:
                return u
        raise KeyError(name)

    @property
    def rated_range_Nm(self) -> tuple[float, float]:
        rated = [u.rated_torque_Nm for u in self.units]
        return min(rated), max(rated)

    def by_size(self) -> tuple[DriveUnit, ...]:
        """The units from the lightest (ties: the smaller rated torque first)."""
        return tuple(sorted(self.units, key=lambda u: (u.mass_kg, u.rated_torque_Nm)))


def load_catalog(path) -> DriveCatalog:
    """Read and check a drive catalog file; every failure is a one-line CaseError naming the file and key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise CaseError(f"{path}: cannot read the drive catalog ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise CaseError(f"{path}: not a drive catalog (not UTF-8 text)") from None
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path}: not valid TOML ({exc})") from None
    return catalog_from_dict(data, str(path))


def catalog_from_dict(data: dict, source: str = "<catalog>") -> DriveCatalog:
    """Validate a parsed catalog document: a [catalog] table and at least two [[drive]] tables."""
    for key in data:
        if key not in ("catalog", "drive"):
            raise CaseError(f"{source}: {short_repr(key, 40)}: unknown key (expected catalog, drive)")
    head = check_table(data.get("catalog", {}), SCHEMA["drive catalog"], "catalog", source)
    rows = data.get("drive")
    if not isinstance(rows, list) or len(rows) < 2:
        raise CaseError(f"{source}: drive: expected two or more [[drive]] tables (one per unit), got "
                        f"{short_repr(rows)}")
    units, names = [], set()
    for k, row in enumerate(rows, start=1):
        values = check_table(row, SCHEMA["drive catalog units"], f"drive.{k}", source)
        unit = DriveUnit(**values)
        if not unit.name.strip():
            raise CaseError(f"{source}: drive.{k}.name: expected a non-empty name, got {unit.name!r}")
        if unit.name in names:
            raise CaseError(f"{source}: drive.{k}.name: expected a name no other unit has, got {unit.name!r} twice")
        if unit.peak_torque_Nm < unit.rated_torque_Nm:
            raise CaseError(f"{source}: drive.{k}.peak_torque_Nm: expected at least rated_torque_Nm "
                            f"({unit.rated_torque_Nm:g}), got {unit.peak_torque_Nm:g}")
        if not unit.source.strip():
            raise CaseError(f"{source}: drive.{k}.source: expected where the numbers come from, got an empty string")
        names.add(unit.name)
        units.append(unit)
    if len({u.rated_torque_Nm for u in units}) < 2:
        raise CaseError(f"{source}: drive.*.rated_torque_Nm: expected at least two different rated torques (the "
                        f"law is fitted over them), got {units[0].rated_torque_Nm:g} for every unit")
    return DriveCatalog(head["name"], head["description"], head["source"], tuple(units), source)


def catalog_path(name: str, case_source: str = "<case>") -> Path:
    """The file of ``[drives] catalog``: a shipped catalog by name, or a .toml path relative to the case file."""
    if name.endswith(".toml") or "/" in name or "\\" in name:
        p = Path(name)
        if not p.is_absolute() and not case_source.startswith("<"):
            p = Path(case_source).parent / p
        return p
    return CATALOG_DIR / f"{name}.toml"


def shipped_catalogs() -> tuple[str, ...]:
    return tuple(sorted(p.stem for p in CATALOG_DIR.glob("*.toml")))


@dataclass(frozen=True)
class PowerLaw:
    """``y = a T^b`` (T the rated torque, N m)."""

    a: float
    b: float

    def __call__(self, T):
        return self.a * np.asarray(T, dtype=float) ** self.b

    def derivative(self, T):
        T = np.asarray(T, dtype=float)
        return self.a * self.b * T ** (self.b - 1.0)


def fit_power_law(T, y) -> PowerLaw:
    """Least squares of ``ln y = ln a + b ln T`` over the points (T, y), all positive."""
    x, z = np.log(np.asarray(T, dtype=float)), np.log(np.asarray(y, dtype=float))
    A = np.column_stack([np.ones_like(x), x])
    (ln_a, b), *_ = np.linalg.lstsq(A, z, rcond=None)
    return PowerLaw(float(math.exp(ln_a)), float(b))


@dataclass(frozen=True)
class DriveLaw:
    """The catalog's power laws, one per :data:`LAW_QUANTITIES`, of the rated torque."""

    laws: dict
    rated_range_Nm: tuple[float, float]

    @classmethod
    def fit(cls, catalog: DriveCatalog) -> "DriveLaw":
        T = [u.rated_torque_Nm for u in catalog.units]
        return cls({q: fit_power_law(T, [getattr(u, q) for u in catalog.units]) for q in LAW_QUANTITIES},
                   catalog.rated_range_Nm)

    def __call__(self, quantity: str, T):
        return self.laws[quantity](T)

    def derivative(self, quantity: str, T):
        return self.laws[quantity].derivative(T)

    def __hash__(self):
        return hash(tuple((q, law.a, law.b) for q, law in sorted(self.laws.items())))


@dataclass(frozen=True)
class DriveProperties:
    """The drive of one joint at its current size: a catalog unit's numbers, or the law's at a rated torque."""

    name: str
    rated_torque_Nm: float
    peak_torque_Nm: float
    max_speed_rad_s: float
    mass_kg: float
    rotor_inertia_kg_m2: float
    sized: bool                    # True: the law's (a continuous design variable), False: a catalog unit
    torsional_stiffness_Nm_rad: float = 0.0     # a catalog unit's, when its datasheet gives it (0: rigid)

    @classmethod
    def of_unit(cls, unit: DriveUnit) -> "DriveProperties":
        return cls(unit.name, unit.rated_torque_Nm, unit.peak_torque_Nm, unit.max_speed_rad_s, unit.mass_kg,
                   unit.rotor_inertia_kg_m2, False, unit.torsional_stiffness_Nm_rad)

    @classmethod
    def of_law(cls, law: DriveLaw, T: float) -> "DriveProperties":
        """The law's drive at rated torque ``T``: rigid (no catalog gives a stiffness to fit a law to)."""
        return cls(f"law({T:.4g} N m)", float(T), *(float(law(q, T)) for q in
                                                    ("peak_torque_Nm", "max_speed_rad_s", "mass_kg",
                                                     "rotor_inertia_kg_m2")), True)


@dataclass(frozen=True)
class DrivesCase:
    """The validated ``[drives]`` table of a case: its catalog, the fitted law, which joints are sized and the
    current rated torque of each (the initial design, or a design's through :meth:`sized`)."""

    catalog: DriveCatalog
    law: DriveLaw
    mode: str
    units: tuple[str, ...]                 # per joint: a unit name (fixed) or '' (sized by the law)
    rated_torque_Nm: tuple[float, ...]     # per joint: the current size of a sized joint (a fixed one: its unit's)
    tip_mass_is_drive: bool = True

    @property
    def n_joints(self) -> int:
        return len(self.units)

    @property
    def sized_joints(self) -> tuple[int, ...]:
        """The joints whose rated torque is a design variable (0-based, from the base)."""
        return tuple(j for j, name in enumerate(self.units) if not name)

    def properties(self) -> tuple[DriveProperties, ...]:
        """Every joint's drive at the current sizes."""
        return tuple(DriveProperties.of_unit(self.catalog.unit(name)) if name else
                     DriveProperties.of_law(self.law, T) for name, T in zip(self.units, self.rated_torque_Nm))

    def sized(self, rated_torque_Nm) -> "DrivesCase":
        """These drives with the sized joints at the given rated torques (one per joint; fixed joints keep
        their unit whatever the value)."""
        T = np.asarray(rated_torque_Nm, dtype=float).ravel()
        if T.size != self.n_joints or not np.all(np.isfinite(T)) or np.any(T <= 0):
            raise CaseError(f"drives: rated torques: expected {self.n_joints} positive values in N m, got "
                            f"{short_repr(T.tolist())}")
        return replace(self, rated_torque_Nm=tuple(float(t) if not name else float(self.catalog.unit(name)
                                                                                    .rated_torque_Nm)
                                                   for t, name in zip(T, self.units)))

    def fixed_to(self, names) -> "DrivesCase":
        """These drives with every joint fixed to the named catalog units (mode 'fixed')."""
        units = tuple(names)
        return replace(self, mode="fixed", units=units,
                       rated_torque_Nm=tuple(self.catalog.unit(n).rated_torque_Nm for n in units))

    def tip_masses_kg(self, link_tip_masses_kg) -> tuple[float, ...]:
        """The tip mass of every link with the drives in place: drive k + 1 at the tip of link k (the last
        link's tip carries no drive; the base drive sits on the ground)."""
        masses = [p.mass_kg for p in self.properties()]
        out = []
        for k, m in enumerate(link_tip_masses_kg):
            if k + 1 < len(masses):
                out.append(masses[k + 1] + (0.0 if self.tip_mass_is_drive else float(m)))
            else:
                out.append(float(m))
        return tuple(out)


def drives_from_table(table: dict, n_joints: int, source: str) -> DrivesCase:
    """Validate a case's ``[drives]`` table (``SCHEMA["drives"]``) for an arm of ``n_joints`` joints."""
    values = check_table(table, SCHEMA["drives"], "drives", source)
    path = catalog_path(values["catalog"], source)
    if not path.is_file():
        shipped = ", ".join(shipped_catalogs())
        raise CaseError(f"{source}: drives.catalog: expected a shipped catalog ({shipped}) or a .toml file, got "
                        f"{values['catalog']!r} (no file {path})")
    catalog = load_catalog(path)
    units = values["units"] or ("",) * n_joints
    if len(units) != n_joints:
        raise CaseError(f"{source}: drives.units: expected {n_joints} names (one per joint, '' for a sized drive), "
                        f"got {len(units)}")
    known = {u.name for u in catalog.units}
    for j, name in enumerate(units):
        if name and name not in known:
            raise CaseError(f"{source}: drives.units: expected catalog units ({', '.join(sorted(known))}) or '', "
                            f"got {name!r} for joint {j + 1}")
    if values["mode"] == "fixed" and not all(units):
        raise CaseError(f"{source}: drives.units: expected a unit for every joint with mode 'fixed', got "
                        f"{list(units)}")
    lo, hi = catalog.rated_range_Nm
    initial = values["initial_rated_torque_Nm"] or (math.sqrt(lo * hi),) * n_joints
    if len(initial) != n_joints:
        raise CaseError(f"{source}: drives.initial_rated_torque_Nm: expected {n_joints} values (one per joint), "
                        f"got {len(initial)}")
    for j, T in enumerate(initial):
        if not units[j] and not lo <= T <= hi:
            raise CaseError(f"{source}: drives.initial_rated_torque_Nm: expected values within the catalog's "
                            f"rated torques [{lo:g}, {hi:g}] N m, got {T:g} for joint {j + 1}")
    drives = DrivesCase(catalog, DriveLaw.fit(catalog), values["mode"], tuple(units), tuple(float(t) for t in initial),
                        values["tip_mass_is_drive"])
    return drives.sized(initial)


def torque_speed_demand(tau_drive_Nm, theta_dot_rad_s, max_speed_rad_s) -> float:
    """The peak torque a drive of no-load speed ``max_speed_rad_s`` needs for the history: on the straight
    torque-speed line from its peak torque at standstill to none at its no-load speed, ``|tau| <= peak (1 -
    |theta_dot| / max_speed)``, so ``max |tau| / (1 - |theta_dot| / max_speed)``; infinite where it must deliver
    a torque at or above its no-load speed."""
    tau = np.abs(np.asarray(tau_drive_Nm, dtype=float))
    left = 1.0 - np.abs(np.asarray(theta_dot_rad_s, dtype=float)) / float(max_speed_rad_s)
    positive = left > 0.0
    need = np.where(positive, tau / np.where(positive, left, 1.0), np.where(tau > 0.0, np.inf, 0.0))
    return float(np.max(need)) if need.size else 0.0


def smallest_units(catalog: DriveCatalog, demands) -> tuple[str | None, ...]:
    """For each joint's demand ``(peak_fn, rms_fn, max_speed)`` the lightest unit that meets all three; the
    torques depend on the unit's own rotor inertia J and the peak torque also on its no-load speed, hence
    ``peak_fn(J, speed)`` (the peak torque it needs, :func:`torque_speed_demand`) and ``rms_fn(J)`` (N m).
    None: no unit meets them."""
    out = []
    for peak_fn, rms_fn, speed in demands:
        chosen = None
        for u in catalog.by_size():
            J, w0 = u.rotor_inertia_kg_m2, u.max_speed_rad_s
            if speed <= w0 and peak_fn(J, w0) <= u.peak_torque_Nm and rms_fn(J) <= u.rated_torque_Nm:
                chosen = u.name
                break
        out.append(chosen)
    return tuple(out)


def drive_torque(torque_Nm, theta_ddot_rad_s2, rotor_inertia_kg_m2):
    """``tau_drive = tau + J theta_ddot`` of every joint (N_t, n): what each drive delivers."""
    return np.asarray(torque_Nm) + np.asarray(theta_ddot_rad_s2) * np.asarray(rotor_inertia_kg_m2)[None, :]
