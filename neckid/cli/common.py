"""Helpers shared by the CLI commands: JSON output and IK resolution."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from neckid.errors import InputError

__all__ = ["HelpFormatter", "add_command", "emit_json", "to_jsonable", "finite_float", "resolve_ik"]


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


def finite_float(name: str):
    """An argparse ``type`` that accepts a float and names the option when it is not one."""

    def parse(text: str) -> float:
        try:
            return float(text)
        except ValueError:
            raise InputError(f"{name}={text!r}: expected a number") from None

    parse.__name__ = name
    return parse


def resolve_ik(geometry, model: str | None):
    """The IK that ``--ik`` / ``--model`` names (:func:`neckid.ik.resolve_ik`)."""
    from neckid.ik import resolve_ik as _resolve

    return _resolve(model, geometry)
