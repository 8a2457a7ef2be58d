"""Command-line flags that override config fields, derived from the config schema.

A schema marks a field as overridable with :func:`neckid.configio.overridable`
(``epochs: Annotated[int, overridable("epochs", "number of training epochs", ge=1)]``);
:func:`add_override_flags` turns every marked field into ``--NAME`` with the
field's type, constraints, choices and help, and :func:`apply_args` sets the
given flags on a loaded config (validated again, one-line errors naming the key).
There is no second hand-written list of flags.
"""

from __future__ import annotations

import argparse
from typing import Annotated, Any, Literal, Union, get_args, get_origin

from pydantic import TypeAdapter, ValidationError

from neckid.configio import apply_overrides, override_fields, show_value

__all__ = ["add_override_flags", "apply_args", "override_values"]


def _base(annotation: Any) -> Any:
    """The annotation without ``Optional``/``Annotated`` wrappers."""
    while get_origin(annotation) is Annotated:
        annotation = get_args(annotation)[0]
    if get_origin(annotation) is Union:
        members = [a for a in get_args(annotation) if a is not type(None)]
        if len(members) == 1:
            return _base(members[0])
    return annotation


def _converter(flag: str, info: Any):
    """An argparse ``type`` that parses the text as the field's type and checks its constraints."""
    base = _base(info.annotation)
    # A tuple field (``seeds: tuple[int, ...]``) is given as a comma-separated list.
    many = get_origin(base) is tuple
    item = _base(get_args(base)[0]) if many and get_args(base) else base
    py = int if item is int else float if item is float else str
    adapter = TypeAdapter(Annotated[(info.annotation, *info.metadata)]) if info.metadata \
        else TypeAdapter(info.annotation)
    noun = {int: "an integer", float: "a number", str: "a string"}[py]
    if many:
        noun = f"a comma-separated list of {noun.split(' ', 1)[1]}s"

    def parse(text: str) -> Any:
        try:
            value = tuple(py(t) for t in text.split(",")) if many else py(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{flag}={text!r}: wrong type, expected {noun}") from None
        try:
            return adapter.validate_python(value)
        except ValidationError as exc:
            raise argparse.ArgumentTypeError(f"{flag}={show_value(value)}: {_rule(exc.errors()[0])}") from None

    parse.__name__ = flag  # argparse names the type in "invalid <name> value"
    return parse


_BOUNDS = {"greater_than_equal": (">=", "ge"), "greater_than": (">", "gt"),
           "less_than_equal": ("<=", "le"), "less_than": ("<", "lt")}


def _rule(error: dict) -> str:
    """One pydantic error as the CLI's wording: "out of range, must be >= 1" or
    "wrong type, expected ..." (the same words as :mod:`neckid.argtypes`)."""
    kind, ctx = error.get("type", ""), error.get("ctx") or {}
    if kind in _BOUNDS:
        op, key = _BOUNDS[kind]
        return f"out of range, must be {op} {show_value(ctx.get(key))}"
    msg = error["msg"].replace("Input should be ", "must be ").removeprefix("Value error, ")
    return msg if msg.startswith(("out of range", "wrong type")) else f"out of range, {msg}"


def _grouped(schema: Any) -> dict[str, tuple[list[str], Any]]:
    out: dict[str, tuple[list[str], Any]] = {}
    for name, path, info in override_fields(schema):
        paths, first = out.setdefault(name, ([], info))
        paths.append(path)
    return out


def add_override_flags(parser: argparse.ArgumentParser, schema: Any) -> list[str]:
    """Add ``--NAME`` for every overridable field of ``schema``; returns the option names.

    Flags default to None (keep the config's value). A ``Literal`` field gets
    ``choices``; the help names every key the flag overrides.
    """
    names = []
    for name, (paths, info) in _grouped(schema).items():
        flag = f"--{name}"
        base = _base(info.annotation)
        kwargs: dict[str, Any] = {"default": None, "dest": name.replace("-", "_")}
        if get_origin(base) is Literal:
            kwargs["choices"] = get_args(base)
        else:
            kwargs["type"] = _converter(flag, info)
            kwargs["metavar"] = name.upper().replace("-", "_")
        help_text = info.description or name
        kwargs["help"] = f"{help_text} (overrides {', '.join(sorted(paths))})"
        parser.add_argument(flag, **kwargs)
        names.append(name)
    return names


def override_values(args: argparse.Namespace, schema: Any) -> dict[str, Any]:
    """The override flags given on the command line, by override name (None: not given)."""
    return {name: getattr(args, name.replace("-", "_"), None) for name in _grouped(schema)}


def apply_args(config: Any, args: argparse.Namespace) -> Any:
    """``config`` with the override flags in ``args`` applied (a validated copy)."""
    return apply_overrides(config, override_values(args, type(config)))
