"""``neckid bench NAME``: speed against a named baseline, in one run, as ratios.

Each benchmark is a module ``neckid/bench/<name>.py`` with ``DESCRIPTION``,
``add_arguments(parser)`` and ``run(args) -> dict``; it prints its own table and
returns the figures. With ``--json`` its table goes to stderr and stdout holds the
figures as one JSON document, so that ``neckid bench X --json > figures.json`` is
valid JSON.
"""

from __future__ import annotations

import contextlib
import importlib
import pkgutil
import sys

from neckid.cli.common import add_command, emit_json

__all__ = ["register"]

DESCRIPTION = """Run a benchmark: speed against a named baseline, printed as ratios.

examples:
  neckid bench kinematics
  neckid bench kinematics --poses 1000000 --repeat 5 --json
"""


def _benchmarks() -> dict[str, object]:
    import neckid.bench as bench_pkg

    return {m.name: importlib.import_module(f"neckid.bench.{m.name}")
            for m in pkgutil.iter_modules(bench_pkg.__path__) if not m.name.startswith("_")}


def register(sub) -> None:
    parser = add_command(sub, "bench", help="run a benchmark (speed vs a baseline)",
                         description=DESCRIPTION)
    inner = parser.add_subparsers(dest="bench", metavar="NAME", parser_class=type(parser))
    for name, module in sorted(_benchmarks().items()):
        p = add_command(inner, name, help=module.DESCRIPTION.splitlines()[0],
                        description=module.DESCRIPTION)
        p.add_argument("--json", action="store_true", help="print the figures as JSON")
        module.add_arguments(p)
        p.set_defaults(func=lambda args, m=module: _run(m, args))


def _run(module, args) -> int:
    if not args.json:
        module.run(args)
        return 0
    with contextlib.redirect_stdout(sys.stderr):
        figures = module.run(args)
    emit_json(figures)
    return 0
