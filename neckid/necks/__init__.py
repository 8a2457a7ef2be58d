"""Neck geometry: the frozen dataclass every model names, and its presets."""

from neckid.necks.geometry import (
    KINDS,
    LinkParams,
    NeckGeometry,
    SpringParams,
    Workspace,
    geometry_from_dict,
    load_geometry,
)
from neckid.necks.limits import Limits, validate_motor_angles
from neckid.necks.presets import configs_dir, get_neck, list_necks

__all__ = [
    "KINDS",
    "Limits",
    "LinkParams",
    "NeckGeometry",
    "SpringParams",
    "Workspace",
    "configs_dir",
    "geometry_from_dict",
    "get_neck",
    "list_necks",
    "load_geometry",
    "validate_motor_angles",
]
