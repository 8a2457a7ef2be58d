"""The ``neckid`` command line.

Each sub-command lives in its own module ``neckid/cli/cmd_<name>.py`` with a
``register(subparsers)`` function that adds its parser and sets
``func=callable(args) -> int``. Commands are discovered, so adding one touches no
other file.

Errors a user can cause (:class:`neckid.errors.NeckidError`, argparse errors, a
path the OS refuses) print one line on stderr and exit with status 2; nothing is
printed on stdout (a command's output is held until it has finished). The global
``--debug`` flag shows the traceback. A closed pipe (``| head``) ends quietly.
"""

from __future__ import annotations

import argparse
import importlib
import io
import os
import pkgutil
import re
import sys
import traceback
import warnings
from typing import Sequence

import neckid
from neckid.errors import NeckidError

__all__ = ["main", "build_parser", "error_line", "UsageError", "EXIT_BROKEN_PIPE", "EXIT_USER_ERROR"]

EPILOG = """examples:
  neckid ik --neck thesis-soft --inclination 20 --orientation 90 --json
  neckid fk --neck thesis-soft --motor-angles 2.3876 -1.0853 -1.0853 --json
  neckid bench kinematics
run 'neckid COMMAND --help' for a command's options and a full example."""


_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$", re.IGNORECASE)


class UsageError(NeckidError):
    """Bad command-line usage (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors raise instead of printing usage and exiting.

    Negative numbers in any float notation (``-1.5e-06``, ``-inf``) are values, not
    options: argparse's own pattern knows only ``-12`` and ``-1.5``, so
    ``--motor-angles 1e-6 -1e-06 0`` (what ``ik`` prints) failed to parse.
    """

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def _get_values(self, action, arg_strings):
        # argparse drops a value '--' (its end-of-options marker) even when written
        # ``--seed=--``, and then hands the command an empty list instead of a number.
        if action.nargs is None and arg_strings == ["--"]:
            return self._get_value(action, "--")
        return super()._get_values(action, arg_strings)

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
    parser.add_argument("--debug", action="store_true",
                        help="show the full traceback of an error instead of one line")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    import neckid.cli as cli_pkg

    for info in sorted(pkgutil.iter_modules(cli_pkg.__path__), key=lambda m: m.name):
        if info.name.startswith("cmd_"):
            module = importlib.import_module(f"neckid.cli.{info.name}")
            module.register(sub)
    return parser


# numpy scalars' reprs (np.float64(nan), np.int64(3), np.str_('a')) as the plain
# values they stand for: the safety net of the error printer.
_NP_REPR = re.compile(r"\bnp\.(?:float|int|uint|complex|bool|str|bytes)_?(?:\d+)?_?\((.*?)\)")

#: Exit status of a process whose output pipe was closed (killed by SIGPIPE, 128 + 13).
EXIT_BROKEN_PIPE = 128 + 13

#: Exit status of a user error.
EXIT_USER_ERROR = 2


def error_line(exc: BaseException) -> str:
    """The one stderr line of a user error: plain numbers, no newline."""
    if isinstance(exc, OSError) and not isinstance(exc, NeckidError):
        where = f"{exc.filename!s}: " if exc.filename is not None else ""
        text = f"{where}{exc.strerror or exc}"
    else:
        text = str(exc)
    text = _NP_REPR.sub(r"\1", text)
    return "neckid: error: " + " ".join(text.split())


def _print_warnings(caught) -> None:
    """The warnings of a command that finished, each once, as ``neckid: warning: ...``.

    They are held like stdout: a command that fails prints its one error line only
    (``--debug`` prints them anyway)."""
    seen = set()
    for w in caught:
        text = _NP_REPR.sub(r"\1", " ".join(str(w.message).split()))
        if text not in seen:
            seen.add(text)
            print(f"neckid: warning: {text}", file=sys.stderr)


def _silence_stdout() -> None:
    """After a closed pipe: point stdout at /dev/null so the final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a real file (tests)
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``neckid`` script; returns the exit status.

    A command's stdout is held back until it has finished, so an error can never
    leave half a result (half a JSON document) on stdout: a user error
    (:class:`NeckidError`, an argparse error, a file the OS refuses) prints one
    line on stderr, nothing on stdout, and returns 2; ``--debug`` shows the
    traceback instead. A closed output pipe (``neckid ... | head``) ends quietly
    with status 141, as Unix tools killed by SIGPIPE do. Anything else is a bug
    and keeps its traceback.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    # --debug is global wherever it is written (before or after the sub-command).
    head = argv[: argv.index("--")] if "--" in argv else argv
    debug = "--debug" in head
    if debug:
        argv = [a for a in head if a != "--debug"] + argv[len(head):]
    real_stdout = sys.stdout
    buffer = io.StringIO()
    try:
        parser = build_parser()
        args = parser.parse_args(argv)  # --help and --version print and raise SystemExit(0)
        if not getattr(args, "func", None):
            parser.print_help(sys.stderr)
            return EXIT_USER_ERROR
        sys.stdout = buffer
        try:
            with warnings.catch_warnings(record=True) as caught:
                try:
                    status = int(args.func(args) or 0)
                finally:
                    if debug:
                        _print_warnings(caught)
        finally:
            sys.stdout = real_stdout
        if not debug:
            _print_warnings(caught)
        real_stdout.write(buffer.getvalue())
        real_stdout.flush()
        return status
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except (NeckidError, OSError) as exc:
        if debug:
            traceback.print_exc(file=sys.stderr)
        print(error_line(exc), file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        if debug:
            traceback.print_exc(file=sys.stderr)
        print("neckid: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
