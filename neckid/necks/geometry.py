"""Neck geometry as data: a frozen, validated dataclass loaded from YAML.

Every model, dataset and exported file names the geometry it belongs to by its
``name``. Lengths are metres, angles in the YAML are degrees (keys end in
``_deg``) and are kept in degrees only in those named fields.

Conventions (thesis Section 4.1.1, reference section 1): cable i passes the base
at A_i and ends on the platform at B_i, at angles phi_i = 90, 210, 330 deg from
the X axis, on circles of radius ``base_radius_m`` (a) and
``platform_radius_m`` (b).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

from neckid.configio import load_yaml_config
from neckid.errors import ConfigError
from neckid.necks.limits import Limits

__all__ = [
    "KINDS",
    "Workspace",
    "SpringParams",
    "LinkParams",
    "NeckGeometry",
    "geometry_from_dict",
    "load_geometry",
]

#: Known neck kinds. ``soft-link`` and ``spring`` have straight cables from A_i to
#: B_i; ``soft-arm`` has tendons routed through the link (thesis Section 3.6).
KINDS = ("soft-link", "spring", "soft-arm")


def _positive(key: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"{key}: expected a number, got {value!r}") from None
    if not math.isfinite(v) or v <= 0.0:
        raise ConfigError(f"{key}: must be a finite number > 0, got {value!r}")
    return v


@dataclass(frozen=True)
class Workspace:
    """Allowed inclination range, degrees (thesis: 0..40 deg, Section 3.1)."""

    inclination_min_deg: float = 0.0
    inclination_max_deg: float = 40.0

    def __post_init__(self) -> None:
        lo, hi = self.inclination_min_deg, self.inclination_max_deg
        for key, v in (("inclination_min_deg", lo), ("inclination_max_deg", hi)):
            if not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ConfigError(f"workspace.{key}: expected a finite number, got {v!r}")
        if lo < 0.0:
            raise ConfigError(f"workspace.inclination_min_deg: must be >= 0, got {lo!r}")
        if hi <= lo or hi >= 180.0:
            raise ConfigError(
                f"workspace.inclination_max_deg: must be in ({lo}, 180), got {hi!r}"
            )


@dataclass(frozen=True)
class SpringParams:
    """Compression-spring backbone (thesis Table 3.1; D from the group's 2018 paper).

    ``platform_mass_kg`` is the moving platform's own mass (m_0 of Eq. 3.9); the
    thesis does not state it, see ``configs/necks/spring.yaml`` for the value used.
    """

    wire_diameter_m: float = 0.003
    coil_diameter_m: float = 0.03
    active_coils: float = 15.0
    shear_modulus_pa: float = 80e9
    elastic_modulus_pa: float = 200e9
    platform_mass_kg: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "platform_mass_kg":
                if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                    raise ConfigError(f"spring.platform_mass_kg: must be >= 0, got {v!r}")
            else:
                _positive(f"spring.{f.name}", v)


@dataclass(frozen=True)
class LinkParams:
    """Material and cross-section of a soft link (thesis Table 3.6: NinjaFlex).

    The thesis gives the material, not the effective section of the printed,
    vertebra-shaped link; ``outer_diameter_m``/``inner_diameter_m`` describe an
    equivalent tube and are calibration parameters of the virtual neck.
    """

    youngs_modulus_pa: float = 12e6
    density_kg_m3: float = 1040.0
    outer_diameter_m: float = 0.025
    inner_diameter_m: float = 0.0

    def __post_init__(self) -> None:
        _positive("link.youngs_modulus_pa", self.youngs_modulus_pa)
        _positive("link.density_kg_m3", self.density_kg_m3)
        _positive("link.outer_diameter_m", self.outer_diameter_m)
        v = self.inner_diameter_m
        if not isinstance(v, (int, float)) or not (0.0 <= v < self.outer_diameter_m):
            raise ConfigError(
                f"link.inner_diameter_m: must be in [0, {self.outer_diameter_m}), got {v!r}"
            )


@dataclass(frozen=True)
class NeckGeometry:
    """Geometry of one cable-driven neck (thesis Table 4.1 and Section 3).

    Attributes:
        name: the id every model and file refers to (e.g. ``"thesis-soft"``).
        kind: one of :data:`KINDS`.
        length_m: L0, the link (arc) length at rest.
        base_radius_m: a, radius of the circle of the base points A_i.
        platform_radius_m: b, radius of the circle of the platform points B_i.
        winch_radius_m: r, radius of the motor winch (pulley).
        cable_angles_deg: phi_i, the angular positions of the three cables.
        routing_radius_m: d, distance of the routed tendons from the link's axis
            (``soft-arm`` only).
        workspace: allowed inclination range.
        limits: motor, payload and rate limits (:class:`neckid.necks.limits.Limits`).
    """

    name: str
    kind: str
    length_m: float
    base_radius_m: float
    platform_radius_m: float
    winch_radius_m: float
    cable_angles_deg: tuple[float, float, float] = (90.0, 210.0, 330.0)
    routing_radius_m: float | None = None
    workspace: Workspace = field(default_factory=Workspace)
    spring: SpringParams | None = None
    link: LinkParams | None = None
    limits: Limits = field(default_factory=Limits)
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigError(f"name: expected a non-empty string, got {self.name!r}")
        if self.kind not in KINDS:
            raise ConfigError(f"kind: expected one of {', '.join(KINDS)}, got {self.kind!r}")
        for key in ("length_m", "base_radius_m", "platform_radius_m", "winch_radius_m"):
            object.__setattr__(self, key, _positive(key, getattr(self, key)))
        angles = self.cable_angles_deg
        if not isinstance(angles, (list, tuple)) or len(angles) != 3:
            raise ConfigError(f"cable_angles_deg: expected 3 numbers, got {angles!r}")
        try:
            angles_f = tuple(float(x) for x in angles)
        except (TypeError, ValueError):
            raise ConfigError(f"cable_angles_deg: expected 3 numbers, got {angles!r}") from None
        if not all(math.isfinite(x) for x in angles_f):
            raise ConfigError(f"cable_angles_deg: expected finite numbers, got {angles!r}")
        object.__setattr__(self, "cable_angles_deg", angles_f)
        if self.kind == "soft-arm":
            if self.routing_radius_m is None:
                raise ConfigError("routing_radius_m: required for kind 'soft-arm', got None")
            object.__setattr__(
                self, "routing_radius_m", _positive("routing_radius_m", self.routing_radius_m)
            )
        if self.kind == "spring" and self.spring is None:
            raise ConfigError("spring: the 'spring' kind needs a spring block, got None")
        if self.workspace.inclination_max_deg > 90.0 and self.kind != "soft-arm":
            raise ConfigError(
                "workspace.inclination_max_deg: must be <= 90 for straight cables, got "
                f"{self.workspace.inclination_max_deg!r}"
            )

    @property
    def cable_angles_rad(self) -> tuple[float, float, float]:
        """phi_i in radians."""
        return tuple(math.radians(x) for x in self.cable_angles_deg)  # type: ignore[return-value]

    @property
    def symmetric(self) -> bool:
        """True when a == b, the case where the chord form (4.36) is exact."""
        return self.base_radius_m == self.platform_radius_m

    def to_dict(self) -> dict[str, Any]:
        """A plain, YAML/JSON-ready dict that :func:`geometry_from_dict` reads back."""
        d = dataclasses.asdict(self)
        d["cable_angles_deg"] = list(self.cable_angles_deg)
        return {k: v for k, v in d.items() if v is not None}


_NESTED = {"workspace": Workspace, "spring": SpringParams, "link": LinkParams, "limits": Limits}


def _build(cls: type, data: Mapping[str, Any], prefix: str) -> Any:
    if not isinstance(data, Mapping):
        raise ConfigError(f"{prefix.rstrip('.') or 'neck'}: expected a mapping, got {data!r}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(
            f"{prefix}{unknown[0]}: unknown key (allowed: {', '.join(sorted(known))})"
        )
    kwargs = {}
    for key, value in data.items():
        if key in _NESTED and cls is NeckGeometry:
            value = None if value is None else _build(_NESTED[key], value, f"{key}.")
        elif isinstance(value, str) and key not in ("name", "kind", "description"):
            # YAML 1.1 reads "80e9" as a string; accept it as the number it means.
            try:
                value = float(value)
            except ValueError:
                raise ConfigError(f"{prefix}{key}: expected a number, got {value!r}") from None
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except TypeError as exc:  # a required key is missing
        raise ConfigError(f"{prefix}: {exc}") from None
    except ConfigError as exc:
        msg = str(exc)
        raise ConfigError(msg if msg.startswith(prefix) else prefix + msg) from None


def geometry_from_dict(data: Mapping[str, Any]) -> NeckGeometry:
    """Build and validate a :class:`NeckGeometry` from a mapping (parsed YAML)."""
    return _build(NeckGeometry, data, "")


def load_geometry(path: str | Path) -> NeckGeometry:
    """Load one neck YAML file; errors name the file, the key and the value."""
    return load_yaml_config(path, geometry_from_dict)
