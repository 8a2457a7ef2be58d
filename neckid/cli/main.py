"""The ``neckid`` command line.

Each sub-command lives in its own module ``neckid/cli/cmd_<name>.py`` with a
``register(subparsers)`` function that adds its parser and sets
``func=callable(args) -> int``. Commands are discovered, so adding one touches no
other file.

Errors a user can cause (:class:`neckid.errors.NeckidError`, argparse errors)
print one line on stderr and exit with status 2; nothing is printed on stdout.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from typing import Sequence

import neckid
from neckid.errors import NeckidError

__all__ = ["main", "build_parser", "UsageError"]

EPILOG = """examples:
  neckid ik --neck thesis-soft --inclination 20 --orientation 90 --json
  neckid fk --neck thesis-soft --motor-angles 2.3876 -1.0853 -1.0853 --json
  neckid bench kinematics
run 'neckid COMMAND --help' for a command's options and a full example."""


class UsageError(NeckidError):
    """Bad command-line usage (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors raise instead of printing usage and exiting."""

    def error(self, message: str) -> None:  # noqa: D401 - argparse API
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="neckid",
        description="neckid: inverse kinematics, virtual neck, logs and CAN for soft necks.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"neckid {neckid.__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    import neckid.cli as cli_pkg

    for info in sorted(pkgutil.iter_modules(cli_pkg.__path__), key=lambda m: m.name):
        if info.name.startswith("cmd_"):
            module = importlib.import_module(f"neckid.cli.{info.name}")
            module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``neckid`` script; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            return 2
        return int(args.func(args) or 0)
    except NeckidError as exc:
        print(f"neckid: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("neckid: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
