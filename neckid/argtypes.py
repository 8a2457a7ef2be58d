"""Typed command-line values: the argparse ``type`` callables every command uses.

They live below every package (layer 0) so that the CLI and the benchmarks
(``neckid bench NAME``, whose modules parse their own arguments) share one set
without importing each other. Each refuses a value with one line that names the
option, the value as typed, and the rule: "wrong type" (not a number, NaN,
inf) or "out of range" with the allowed range.
"""

from __future__ import annotations

import argparse
import math

__all__ = ["SEED_MAX", "finite_float", "int_arg", "payload_list", "positive_int", "seed_int"]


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


def payload_list(name: str = "--payload"):
    """An argparse ``type``: payloads in kg separated by commas (``0,0.5,1``), each a
    finite number >= 0; the neck's own limit is checked by the command."""

    def parse(text: str) -> list[float]:
        parts = [p.strip() for p in text.split(",")]
        if not any(parts):
            raise argparse.ArgumentTypeError(f"{_label(name, repr(text))}: give at least one payload in kg")
        values = []
        for p in parts:
            try:
                v = float(p)
            except ValueError:
                raise argparse.ArgumentTypeError(
                    f"{_label(name, repr(text))}: wrong type, expected numbers in kg separated by "
                    "commas, e.g. 0,0.5,1") from None
            if not math.isfinite(v) or v < 0:
                raise argparse.ArgumentTypeError(f"{_label(name, text)}: {p} is out of range, "
                                                 "each payload must be a finite number >= 0 kg")
            values.append(v)
        return values

    parse.__name__ = name
    return parse
