"""``neckid compare``: a table and thesis-style plots of model folders and grid runs."""

from __future__ import annotations

from pathlib import Path

from neckid.cli.common import add_command, add_output_args, emit_json
from neckid.errors import InputError

__all__ = ["register", "run"]

# The calibrated and hybrid kinds register their model-folder loaders on import,
# so `neckid ik --model DIR` serves them too (every cmd_* module is imported).
import neckid.ik.calibrated  # noqa: E402,F401
import neckid.ik.hybrid  # noqa: E402,F401

DESCRIPTION = """Compare runs: a table of validation MSE, R^2, motor-angle RMSE (deg), training
time and parameter count, and PNG plots: loss curves per architecture family (thesis
Figures 5.10/5.11, from grid runs) and predicted motor angles over the pose grid
(Figures 5.5/5.6/5.12, from model folders). Writes comparison.csv/json and the PNGs.

examples:
  neckid compare runs/families --out reports/families
  neckid compare runs/simple/model runs/table-5-4/model runs/best/model --data datasets/h1000 --split all --out reports/real
  neckid compare runs/best/model --data datasets/h0 --out reports/val --json
"""


def register(sub) -> None:
    p = add_command(sub, "compare", help="compare model folders and grid runs (table + plots)",
                    description=DESCRIPTION)
    p.add_argument("runs", nargs="+", metavar="RUN", help="model folder or grid output folder")
    add_output_args(p, help="output folder (never around a RUN or --data)")
    p.add_argument("--data", help="dataset folder to evaluate the model folders on (of their neck; "
                                  "a dataset of another neck is refused)")
    p.add_argument("--split", default="val", choices=("train", "val", "all"),
                   help="rows of --data to evaluate on (default val)")
    p.add_argument("--neck", help="neck the model folders must serve (default: the one each names)")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from neckid.datasets.schema import Dataset
    from neckid.necks import get_neck
    from neckid.report.compare import compare_runs

    for r in args.runs:
        if not Path(r).is_dir():
            raise InputError(f"{r!r}: not a folder")
    dataset = None
    if args.data:
        if not Path(args.data).is_dir():
            raise InputError(f"--data {args.data!r}: not a dataset folder")
        dataset = Dataset.load(args.data)
    geometry = get_neck(args.neck) if args.neck else None
    summary = compare_runs(args.runs, args.out, dataset=dataset, split=args.split, geometry=geometry,
                           force=args.force, data_dir=args.data)
    if args.json:
        emit_json(summary)
    else:
        for row in summary["rows"]:
            rm = row.get("rmse_deg")
            print(f"{row['name']:<60} rmse {rm if rm is None else f'{rm:.3f}'} deg  r2 {row.get('r2')}")
        print(f"written: {Path(args.out) / 'comparison.csv'} and {len(summary['plots'])} plot(s)")
    return 0
