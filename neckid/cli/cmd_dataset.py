"""``neckid dataset build``, ``neckid dataset import-humasoft`` and ``neckid dataset merge``."""

from __future__ import annotations

import sys
import warnings

from neckid.cli.common import add_command, add_output_args, emit_json, finite_float, positive_int, seed_int

__all__ = ["register"]

DESCRIPTION = """Build datasets (samples.parquet + manifest.json) from recorded logs or real CSVs.

examples:
  neckid dataset build runs/grid.mcap --out datasets/grid
  neckid dataset build runs/*.mcap --out datasets/all --settle 1.0 --split 0.7 --seed 3
  neckid dataset import-humasoft data/humasoft/spring-open-loop/*.csv --neck spring --out datasets/humasoft
  neckid dataset merge datasets/open datasets/closed --out datasets/spring-all
"""

BUILD = """Turn recorded MCAP runs into one dataset: drop the transient after each
command (the settling window), split 70/30 grouped by commanded pose.
Damaged files are salvaged: what was salvaged and lost is printed on stderr.

examples:
  neckid dataset build runs/grid.mcap --out datasets/grid
  neckid dataset build a.mcap b.mcap --out datasets/ab --settle 1.0 --split 0.7 --seed 3 --json
"""

IMPORT = """Import the HumaSoft group's CSV recordings (data/humasoft) into the dataset
schema: degrees to radians, poses from changes of the commanded pose, the
settled tail of each pose, payload from the _<N>gr part of the name. Reads the
open-loop, closed-loop and step recordings; each kind's encoder unit and
settling window are its own (neckid/datasets/humasoft_sources.py).

examples:
  neckid dataset import-humasoft data/humasoft/spring-open-loop/*.csv --neck spring --out datasets/humasoft
  neckid dataset import-humasoft data/humasoft/spring-*/*.csv data/humasoft/three-necks-step/test_spring_*.csv --neck spring --out datasets/spring-all
  neckid dataset import-humasoft run.csv --out datasets/run --payload 0.5 --settle 0.5
"""


MERGE = """Merge datasets of one neck into one (neckid/datasets/merge.py): pose ids
renumbered, each part's split kept, every part's provenance and hashes in the
manifest. A dataset whose manifest names no neck is refused: re-import it with --neck.

examples:
  neckid dataset import-humasoft data/humasoft/spring-open-loop/*.csv --neck spring --out datasets/open
  neckid dataset import-humasoft data/humasoft/spring-closed-loop/*.csv --neck spring --out datasets/closed
  neckid dataset merge datasets/open datasets/closed --out datasets/spring-all
"""


def register(sub) -> None:
    parser = add_command(sub, "dataset", help="build datasets from logs or real CSVs",
                         description=DESCRIPTION)
    inner = parser.add_subparsers(dest="dataset_command", metavar="ACTION", parser_class=type(parser))
    b = add_command(inner, "build", help="recorded MCAP logs to a dataset", description=BUILD)
    b.add_argument("files", nargs="+", metavar="FILE", help="MCAP files")
    add_output_args(b, help="dataset folder to write")
    b.add_argument("--settle", type=finite_float("--settle", 0.0), default=None,
                   help="seconds dropped after each command (default: min(2 s, half the shortest dwell))")
    b.add_argument("--split", type=finite_float("--split", 0.0, 1.0, lo_open=True, hi_open=True),
                   default=0.7, help="train fraction, in (0, 1) (0.7)")
    b.add_argument("--seed", type=seed_int(), default=0, help="seed of the split, 0 .. 2**32-1 (0)")
    b.add_argument("--json", action="store_true", help="print the report as JSON")
    b.set_defaults(func=_build)
    h = add_command(inner, "import-humasoft", help="HumaSoft CSVs to a dataset", description=IMPORT)
    h.add_argument("files", nargs="+", metavar="FILE", help="CSV files from data/humasoft")
    add_output_args(h, help="dataset folder to write")
    h.add_argument("--neck", default=None,
                   help="the neck the files were recorded on (a preset or YAML); its limits apply")
    h.add_argument("--payload", type=finite_float("--payload", 0.0), default=None,
                   help="payload in kg for every file (default: from _<N>gr in the name)")
    h.add_argument("--settle", type=finite_float("--settle", 0.0), default=None,
                   help="seconds dropped after each commanded pose "
                   "(default per kind: open loop 0.5, closed loop 2, step 2)")
    h.add_argument("--keep-last", type=positive_int("--keep-last"), default=None,
                   help="keep the last N rows of each pose instead")
    h.add_argument("--split", type=finite_float("--split", 0.0, 1.0, lo_open=True, hi_open=True),
                   default=0.7, help="train fraction, in (0, 1) (0.7)")
    h.add_argument("--seed", type=seed_int(), default=0, help="seed of the split, 0 .. 2**32-1 (0)")
    h.add_argument("--json", action="store_true", help="print the counts as JSON")
    h.set_defaults(func=_import)
    m = add_command(inner, "merge", help="datasets of one neck to one dataset", description=MERGE)
    m.add_argument("datasets", nargs="+", metavar="DIR", help="dataset folders (two or more)")
    add_output_args(m, help="dataset folder to write (never inside one of the inputs)")
    m.add_argument("--json", action="store_true", help="print the counts as JSON")
    m.set_defaults(func=_merge, files=None)
    parser.set_defaults(func=lambda args: (parser.print_help(sys.stderr), 2)[1])


def _sources(args) -> list[tuple[str, str]]:
    """The command's inputs, which its --out may never be, contain or lie inside."""
    if getattr(args, "files", None):
        return [("FILE", f) for f in args.files]
    return [("DIR", d) for d in getattr(args, "datasets", None) or []]


def _check_out(args, command: str) -> None:
    """Refuse a bad --out before any file is read (the rules of neckid.outputs)."""
    from neckid.outputs import check_output_folder

    check_output_folder(args.out, command=command, force=args.force, sources=_sources(args))


def _save(ds, args, command: str) -> None:
    """Write the dataset folder through a temporary folder renamed into place."""
    from neckid.outputs import output_folder

    with output_folder(args.out, command=command, force=args.force, sources=_sources(args)) as work:
        ds.save(work)


def _build(args) -> int:
    from neckid.datasets.builder import build_dataset

    _check_out(args, "neckid dataset build")
    with warnings.catch_warnings():
        # The salvage lines are printed below, once, as part of the report.
        warnings.simplefilter("ignore")
        ds, report = build_dataset(args.files, settle_s=args.settle, train_fraction=args.split,
                                   seed=args.seed, progress=True)
    _save(ds, args, "neckid dataset build")
    for line in build_warnings(report):
        print(f"neckid: warning: {line}", file=sys.stderr)
    if args.json:
        emit_json({"out": args.out, **report})
        return 0
    c = report["counts"]
    lo, hi = report["settle_s_range"]
    window = f"{lo:g} s" if lo == hi else f"{lo:g} to {hi:g} s (per pose)"
    print(f"dataset {args.out}: {c['samples']} samples of {c['poses']} poses "
          f"(train {c['train_samples']} / val {c['val_samples']}), settling window {window} "
          f"dropped {report['dropped_settling']} samples")
    for f in report["files"]:
        line = f"  {f['name']}: {f['imu_samples']} IMU samples, kept {f['kept']}"
        if f.get("salvage"):
            s = f["salvage"]
            line += (f"; DAMAGED: salvaged {s['salvaged_messages']} messages, lost {s['lost_bytes']} bytes "
                     f"and {s['lost_messages']} messages")
        if f["recording"]["summary"]:
            line += "; SHORT LOG"
        print(line)
    return 0


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def build_warnings(report: dict) -> list[str]:
    """The warning lines of a ``dataset build`` report: damaged files, short logs, damaged poses."""
    lines = [f["salvage"]["summary"] for f in report["files"] if f.get("salvage")]
    lines += [s["summary"] for s in report.get("short_logs", [])]
    poses = report.get("poses", {})
    damaged = report.get("damaged_poses", [])
    if damaged or poses.get("dropped"):
        reasons = ", ".join(f"{n} {why}" for why, n in sorted(poses.get("dropped_by_reason", {}).items()))
        lines.append(f"{_plural(len(damaged), 'damaged pose')} of {poses['segments']}: "
                     f"{poses['damaged_kept']} kept; {_plural(poses['dropped'], 'pose')} dropped"
                     + (f" ({reasons})" if reasons else ""))
    if poses.get("lost_entirely"):
        lines.append(f"{_plural(poses['lost_entirely'], 'pose')} lost entirely (no command survived)")
    return lines


def _import(args) -> int:
    from neckid.datasets.humasoft import import_humasoft
    from neckid.necks import get_neck

    _check_out(args, "neckid dataset import-humasoft")
    geometry = get_neck(args.neck) if args.neck is not None else None
    ds = import_humasoft(args.files, payload_kg=args.payload, settle_s=args.settle,
                         keep_last=args.keep_last, train_fraction=args.split, seed=args.seed,
                         geometry=geometry)
    _save(ds, args, "neckid dataset import-humasoft")
    c = ds.counts()
    sources = ds.manifest["sources"]
    for n in sources:
        if n["dropped_out_of_range"]:
            print(f"neckid: warning: {n['name']}: {_plural(n['dropped_out_of_range'], 'row')} dropped, "
                  f"a measured value out of range ({_by_column(n)})", file=sys.stderr)
    if args.json:
        emit_json({"out": args.out, "counts": c, "sources": sources})
        return 0
    print(f"dataset {args.out}: {c['samples']} samples of {c['poses']} poses "
          f"(train {c['train_samples']} / val {c['val_samples']}) from {_plural(len(args.files), 'file')}")
    for n in sources:
        line = (f"  {n['name']}: {n['rows']} rows, kept {n['kept']}, dropped {n['dropped_settling']} by "
                f"settling, {n['dropped_out_of_range']} out of range")
        if n["dropped_out_of_range"]:
            line += f" ({_by_column(n)})"
        line += (f"; {n.get('kind')}, {n['payload_kg']:g} kg, encoders "
                 f"{n.get('deg_per_encoder_unit', 1.0):g} deg/unit, settle {n.get('settle_s', 0.5):g} s")
        print(line)
    return 0


def _merge(args) -> int:
    from neckid.datasets.merge import merge_datasets

    _check_out(args, "neckid dataset merge")
    ds = merge_datasets(args.datasets)
    _save(ds, args, "neckid dataset merge")
    c = ds.counts()
    if args.json:
        emit_json({"out": args.out, "counts": c, "parts": ds.manifest["parts"]})
        return 0
    print(f"dataset {args.out}: {c['samples']} samples of {c['poses']} poses (train {c['train_samples']} / "
          f"val {c['val_samples']}), neck {ds.neck}, from {_plural(len(args.datasets), 'dataset')}")
    for part in ds.manifest["parts"]:
        print(f"  {part['dataset']}: {part['counts']['samples']} samples, "
              f"{_plural(len(part['sources']), 'source file')}, manifest {part['manifest_sha256'][:12]}")
    return 0


def _by_column(note: dict) -> str:
    return ", ".join(f"{col}: {k}" for col, k in sorted(note["dropped_out_of_range_by_column"].items()))
