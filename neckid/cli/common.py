"""Helpers shared by the CLI commands: JSON output and IK resolution."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from neckid.argtypes import SEED_MAX, finite_float, int_arg, positive_int, seed_int
from neckid.errors import InputError

__all__ = ["HelpFormatter", "SEED_MAX", "add_command", "add_output_args", "emit_json", "finite_float",
           "ZERO_INCLINATION_DEG", "check_payload", "check_training_domain",
           "printable_pose_deg", "int_arg", "positive_int", "resolve_ik", "seed_int", "to_jsonable"]


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the examples in a command's description as written."""


def add_command(sub: argparse._SubParsersAction, name: str, help: str, description: str,
                **kwargs: Any) -> argparse.ArgumentParser:
    """Add a sub-command whose description (with its examples) is shown verbatim."""
    return sub.add_parser(name, help=help, description=description,
                          formatter_class=HelpFormatter, **kwargs)


def to_jsonable(value: Any) -> Any:
    """numpy arrays and scalars to lists and floats; NaN to None (JSON has no NaN)."""
    if isinstance(value, dict):
        return {k: to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return None if math.isnan(v) else v
    if isinstance(value, np.integer):
        return int(value)
    return value


def emit_json(obj: Any) -> None:
    json.dump(to_jsonable(obj), sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


def add_output_args(parser: argparse.ArgumentParser, *, kind: str = "folder", required: bool = True,
                    default: str | None = None, help: str | None = None) -> None:
    """``--out`` and ``--force`` with the rules of :mod:`neckid.outputs` in their help."""
    if kind == "folder":
        text = (help or "output folder") + (
            "; a non-empty folder neckid did not write, or an existing file, is refused")
        force = ("accept a non-empty folder neckid did not write or another command wrote: "
                 "neckid adds its files and replaces only files it wrote")
    else:
        text = (help or "output file") + "; an existing file is refused, a folder always"
        force = "replace an existing output file"
    kw = {"required": True} if required and default is None else {"default": default}
    parser.add_argument("--out", metavar="DIR" if kind == "folder" else "FILE", help=text, **kw)
    parser.add_argument("--force", action="store_true", help=force)


#: An inclination below this (deg) is zero: its orientation is undefined and printed
#: as null (JSON) or "undefined". 1e-6 deg is the precision neckid keeps for angles
#: (:data:`neckid.units.MAX_ANGLE_DEG`); below it the direction of the bend is
#: rounding noise (atan2 of two ~1e-17 numbers).
ZERO_INCLINATION_DEG = 1e-6


def printable_pose_deg(inclination_deg: float, orientation_deg: float) -> tuple[float, float | None]:
    """A pose for output: inclination, and orientation wrapped exactly into [0, 360)
    (never 360), or None when it is undefined (NaN, or zero inclination)."""
    from neckid.units import wrap_deg

    inc = float(inclination_deg)
    if inc < ZERO_INCLINATION_DEG or math.isnan(float(orientation_deg)):
        return (0.0 if inc < ZERO_INCLINATION_DEG else inc), None
    return inc, float(wrap_deg(float(orientation_deg)))


def check_payload(payload_kg, geometry, option: str = "--payload", *, ik=None) -> None:
    """Refuse a payload outside [0, the neck's ``limits.payload_max_kg``], and a payload
    other than 0 for a model that does not take one (``ik.payload_aware`` False).

    The same limit holds in ``ik``, ``fk``, ``twin`` and ``record``: it is the neck's.
    ``payload_kg`` is None, a number or an array (the first bad value is named).
    """
    if payload_kg is None:
        return
    p = np.atleast_1d(np.asarray(payload_kg, dtype=float))
    bad = ~np.isfinite(p) | (p < 0) | (p > geometry.limits.payload_max_kg)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        where = f" (index {i})" if np.ndim(payload_kg) > 0 else ""
        raise InputError(f"{option}={float(p[i]):g}{where}: out of range, the payload of neck "
                         f"{geometry.name!r} must be in [0, {geometry.limits.payload_max_kg:g}] kg")
    if ik is not None and not getattr(ik, "payload_aware", False) and np.any(p != 0):
        i = int(np.flatnonzero(p != 0)[0])
        raise InputError(f"{option}={float(p[i]):g}: the model {ik.model_id} does not take a payload "
                         "(its output is the same for every payload); leave --payload out")


def check_training_domain(ik, inclination_deg, orientation_deg, payload_kg=None, *,
                          strict: bool = False) -> None:
    """Poses outside a learned model's recorded training domain: a warning
    (:class:`neckid.errors.OutOfDomainWarning`, printed once on stderr), or with
    ``strict`` an :class:`InputError` (``InverseKinematics.check_domain``).

    Analytical models have no training domain (theirs is the workspace, which the
    IK checks itself)."""
    check = getattr(ik, "check_domain", None)
    if check is None:
        return
    check(inclination_deg, orientation_deg, payload_kg, strict=strict)


def resolve_ik(geometry, model: str | None):
    """The IK that ``--ik`` / ``--model`` names (:func:`neckid.ik.resolve_ik`)."""
    from neckid.ik import resolve_ik as _resolve

    return _resolve(model, geometry)
