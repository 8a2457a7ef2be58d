"""Neck geometry as data: a frozen schema (pydantic dataclass) loaded from YAML.

Every model, dataset and exported file names the geometry it belongs to by its
``name``. Lengths are metres, angles in the YAML are degrees (keys end in
``_deg``) and are kept in degrees only in those named fields.

Conventions (thesis Section 4.1.1): cable i passes the base
at A_i and ends on the platform at B_i, at angles phi_i = 90, 210, 330 deg from
the X axis, on circles of radius ``base_radius_m`` (a) and
``platform_radius_m`` (b).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import field
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping, Optional

from pydantic import Field, model_validator

from neckid.configio import (
    FieldError,
    Float,
    NonNegFloat,
    PosFloat,
    Str,
    load_yaml_config,
    schema,
    validate_config,
)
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


@schema
class Workspace:
    """Allowed inclination range, degrees (thesis: 0..40 deg, Section 3.1)."""

    inclination_min_deg: NonNegFloat = 0.0
    inclination_max_deg: Float = Field(40.0, lt=180.0)

    @model_validator(mode="after")
    def _ordered(self) -> "Workspace":
        if self.inclination_max_deg <= self.inclination_min_deg:
            raise FieldError("inclination_max_deg", self.inclination_max_deg,
                             f"must be > inclination_min_deg ({self.inclination_min_deg})")
        return self


@schema
class SpringParams:
    """Compression-spring backbone (thesis Table 3.1; D from the group's 2018 paper).

    ``platform_mass_kg`` is the moving platform's own mass (m_0 of Eq. 3.9); the
    thesis does not state it, see ``configs/necks/spring.yaml`` for the value used.
    """

    wire_diameter_m: PosFloat = 0.003
    coil_diameter_m: PosFloat = 0.03
    active_coils: PosFloat = 15.0
    shear_modulus_pa: PosFloat = 80e9
    elastic_modulus_pa: PosFloat = 200e9
    platform_mass_kg: NonNegFloat = 0.0


@schema
class LinkParams:
    """Material and cross-section of a soft link (thesis Table 3.6: NinjaFlex).

    The thesis gives the material, not the effective section of the printed,
    vertebra-shaped link; ``outer_diameter_m``/``inner_diameter_m`` describe an
    equivalent tube and are calibration parameters of the virtual neck.
    """

    youngs_modulus_pa: PosFloat = 12e6
    density_kg_m3: PosFloat = 1040.0
    outer_diameter_m: PosFloat = 0.025
    inner_diameter_m: NonNegFloat = 0.0

    @model_validator(mode="after")
    def _tube(self) -> "LinkParams":
        if self.inner_diameter_m >= self.outer_diameter_m:
            raise FieldError("inner_diameter_m", self.inner_diameter_m,
                             f"must be < outer_diameter_m ({self.outer_diameter_m})")
        return self


@schema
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

    name: Annotated[Str, Field(min_length=1, pattern=r"\S")]
    kind: Literal["soft-link", "spring", "soft-arm"]
    length_m: PosFloat
    base_radius_m: PosFloat
    platform_radius_m: PosFloat
    winch_radius_m: PosFloat
    cable_angles_deg: tuple[Float, Float, Float] = (90.0, 210.0, 330.0)
    routing_radius_m: Optional[PosFloat] = None
    workspace: Workspace = field(default_factory=Workspace)
    spring: Optional[SpringParams] = None
    link: Optional[LinkParams] = None
    limits: Limits = field(default_factory=Limits)
    description: Str = ""

    @model_validator(mode="after")
    def _kind_rules(self) -> "NeckGeometry":
        if self.kind == "soft-arm" and self.routing_radius_m is None:
            raise FieldError("routing_radius_m", None, "required for kind 'soft-arm'")
        if self.kind == "spring" and self.spring is None:
            raise FieldError("spring", None, "the 'spring' kind needs a spring block")
        if self.workspace.inclination_max_deg > 90.0 and self.kind != "soft-arm":
            raise FieldError("workspace.inclination_max_deg", self.workspace.inclination_max_deg,
                             "must be <= 90 for straight cables")
        return self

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


def geometry_from_dict(data: Mapping[str, Any]) -> NeckGeometry:
    """Build and validate a :class:`NeckGeometry` from a mapping (parsed YAML)."""
    return validate_config(NeckGeometry, data)


def load_geometry(path: str | Path) -> NeckGeometry:
    """Load one neck YAML file; errors name the file, the key path, the value and the rule."""
    return load_yaml_config(path, geometry_from_dict)
