"""Helpers shared by the CLI commands: JSON output and IK resolution."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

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


def _fmt(v: float) -> str:
    """A bound as a plain number (``3``, ``0.5``, ``1e+20``), never a numpy repr."""
    return f"{float(v):g}"


def _label(name: str, text) -> str:
    """``--seed=-1``, ``inclination_deg=nan``: the name and the value as typed."""
    return f"{name}={text}"


def finite_float(name: str, lo: float | None = None, hi: float | None = None, *,
                 lo_open: bool = False, hi_open: bool = False):
    """An argparse ``type``: a finite float, optionally within [lo, hi] (open ends on request).

    The message says "wrong type" (not a number, NaN, inf) or "out of range" and
    gives the allowed range, e.g. ``--settle=-1: out of range, must be >= 0``.
    """

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{_label(name, repr(text))}: wrong type, expected a number") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{_label(name, text)}: wrong type, expected a finite number")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            raise argparse.ArgumentTypeError(f"{_label(name, text)}: out of range, must be "
                                             f"{'>' if lo_open else '>='} {_fmt(lo)}"
                                             + (f" and {'<' if hi_open else '<='} {_fmt(hi)}" if hi is not None else ""))
        if hi is not None and (v > hi or (hi_open and v == hi)):
            raise argparse.ArgumentTypeError(f"{_label(name, text)}: out of range, must be "
                                             f"{'<' if hi_open else '<='} {_fmt(hi)}"
                                             + (f" and {'>' if lo_open else '>='} {_fmt(lo)}" if lo is not None else ""))
        return v

    parse.__name__ = name
    return parse


#: Seeds are what numpy's SeedSequence and torch both take: 0 <= seed < 2**32.
SEED_MAX = 2**32 - 1


def int_arg(name: str, lo: int | None = None, hi: int | None = None, *, exclude: tuple[int, ...] = ()):
    """An argparse ``type``: an integer (decimal) within [lo, hi], not one of ``exclude``."""

    def parse(text: str) -> int:
        try:
            v = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{_label(name, repr(text))}: wrong type, expected an integer") from None
        rng = (f"in [{lo}, {hi}]" if lo is not None and hi is not None
               else f">= {lo}" if lo is not None else f"<= {hi}" if hi is not None else "")
        if (lo is not None and v < lo) or (hi is not None and v > hi) or v in exclude:
            extra = f" other than {', '.join(map(str, exclude))}" if exclude else ""
            raise argparse.ArgumentTypeError(f"{_label(name, v)}: out of range, must be an integer {rng}{extra}")
        return v

    parse.__name__ = name
    return parse


def seed_int(name: str = "--seed"):
    """An argparse ``type`` for seeds: an integer in [0, 2**32 - 1]."""
    return int_arg(name, 0, SEED_MAX)


def positive_int(name: str):
    """An argparse ``type``: an integer >= 1."""
    return int_arg(name, 1)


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
