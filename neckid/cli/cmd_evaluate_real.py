"""``neckid evaluate-real``: leave-one-payload-out on every real spring recording."""

from __future__ import annotations

from pathlib import Path

from neckid.cli.common import (
    add_command,
    add_output_args,
    emit_json,
    int_arg,
    positive_int,
    seed_int,
)
from neckid.errors import InputError

__all__ = ["register", "run"]

DESCRIPTION = """Can a model serve a payload it never saw? Imports every spring-neck recording
of data/humasoft (open loop, closed loop, step; six payloads 0..1 kg), holds out one
payload at a time (0.2..0.8 kg: interpolation, 0 and 1 kg: extrapolation), trains every
candidate on the rest (val split grouped by pose) with several seeds and scores the
motor-angle RMSE (deg) on the held-out payload. Also a per-source consistency report:
each file against a model fitted to all the others. Writes lopo.csv, lopo.md (the
table), lopo.png (error against held-out payload), consistency.csv, verdict.json.
Candidates: neckid/report/realdata_lopo.py (CANDIDATES); configs from --configs.

--preset readme regenerates every table and figure of the README's section "On the real
necks" (per kind; the two closed-loop files that disagree left out, and again scored;
the consistency report, the closed-loop evidence, the import report; readme.md holds
them all); --seeds, --epochs, --rows-per-pose and --models shrink its budget.

examples:
  neckid evaluate-real --preset readme --out reports/realdata
  neckid evaluate-real --preset readme --out reports/readme-quick --seeds 0 --epochs 20 --rows-per-pose 5
  neckid evaluate-real --out reports/pooled
  neckid evaluate-real --out reports/quick --seeds 0 1 2 --epochs 60 --rows-per-pose 10
  neckid evaluate-real --out reports/mlp --models calibrated payload-mlp-tilt payload-mlp-sincos --json
  neckid evaluate-real --out reports/per-kind --pooling per-kind --train-exclude frontier_test_000gr.csv frontier_test_200gr.csv
  neckid evaluate-real --out reports/transfer --models analytical-cc --no-consistency --transfer --epochs 100

--transfer adds the sim-to-real study (neckid/report/transfer.py): the twin calibrated on
the training files only, a payload-aware net pretrained on it and fine-tuned on the real
files of the nearest one, two nearest and all other payloads, against real-only training;
writes transfer.csv, transfer.md, transfer.png and transfer_calibration.csv. The
candidates transfer-<config> and twin-only-<config> also work in --models.
"""


def register(sub) -> None:
    p = add_command(sub, "evaluate-real", help="leave-one-payload-out on the real spring data",
                    description=DESCRIPTION)
    add_output_args(p, help="report folder to write (never around --data-dir or --configs)")
    p.add_argument("--data-dir", default="data/humasoft", help="the HumaSoft data folder (data/humasoft)")
    p.add_argument("--configs", default=None, metavar="DIR",
                   help="train configs folder (default: the shipped configs/train)")
    p.add_argument("--preset", choices=("readme",), default=None,
                   help="readme: every table of the README's real-data section (see above)")
    p.add_argument("--seeds", type=seed_int("--seeds"), nargs="+", default=[0, 1, 2], help="seeds (0 1 2)")
    p.add_argument("--epochs", type=positive_int("--epochs"), default=None,
                   help="every network's epochs (default: each config's own)")
    p.add_argument("--rows-per-pose", type=int_arg("--rows-per-pose", 0), default=20,
                   help="evenly spaced settled rows kept per pose (20; 0 keeps all)")
    p.add_argument("--pooling", choices=("all", "per-kind"), default=None,
                   help="all (default): pool every training file; per-kind: one model per recording kind")
    p.add_argument("--exclude", nargs="+", default=[], metavar="FILE",
                   help="source files left out of training and testing (name them in the report)")
    p.add_argument("--train-exclude", nargs="+", default=[], metavar="FILE",
                   help="source files never trained on, still scored when held out "
                   "(e.g. those the consistency report flags)")
    p.add_argument("--models", nargs="+", default=None, help="candidates (default: all)")
    p.add_argument("--consistency-model", default="calibrated",
                   help="the model each source is checked against (calibrated)")
    p.add_argument("--no-consistency", action="store_true", help="skip the per-source report")
    p.add_argument("--transfer", action="store_true",
                   help="also run the sim-to-real transfer study (transfer.csv/.md/.png)")
    p.add_argument("--transfer-config", default="payload-mlp-tilt",
                   help="the payload-aware train config of the transfer study (payload-mlp-tilt)")
    p.add_argument("--json", action="store_true", help="print the verdict as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from neckid.outputs import check_output_folder, output_folder
    from neckid.report import realdata_lopo as rl

    if args.configs is None:  # the shipped train configs, wherever neckid runs from
        from neckid.necks.presets import configs_dir

        args.configs = str(configs_dir() / "train")
    sources = [("--data-dir", args.data_dir), ("--configs", args.configs)]
    check_output_folder(args.out, command="neckid evaluate-real", force=args.force, sources=sources)
    if not Path(args.data_dir).is_dir():
        raise InputError(f"--data-dir {args.data_dir!r}: not a folder (the HumaSoft recordings, "
                         "data/humasoft in a clone of neckid)")
    models = tuple(args.models) if args.models else (
        rl.README["candidates"] if args.preset == "readme" else rl.CANDIDATES)
    from neckid.report.transfer import PREFIXES, split_name

    named = [("--models", m) for m in models]
    if args.transfer:
        named.append(("--transfer-config", args.transfer_config))
    for flag, m in named:
        c = split_name(m)[1] if m.startswith(PREFIXES) else m
        if c not in ("analytical-cc", "calibrated") and not (Path(args.configs) / f"{c}.yaml").is_file():
            raise InputError(f"{flag} {m}: no config {Path(args.configs) / (c + '.yaml')}")
    rows = args.rows_per_pose or None
    if args.preset == "readme":
        return _run_readme(args, rl, models, rows, sources)
    pooling = args.pooling or "all"
    df = rl.run_lopo(args.data_dir, args.configs, seeds=tuple(args.seeds), candidates=models,
                     epochs=args.epochs, rows_per_pose=rows, pooling=pooling,
                     exclude=tuple(args.exclude), train_exclude=tuple(args.train_exclude),
                     progress=True)
    cons = None
    if not args.no_consistency:
        import pandas as pd

        cons = pd.concat([rl.source_consistency(
            args.data_dir, args.configs, model=args.consistency_model, epochs=args.epochs,
            rows_per_pose=rows, scope=scope, progress=True) for scope in ("kind", "all")],
            ignore_index=True)
    info = {"seeds": list(args.seeds), "epochs": args.epochs, "rows_per_pose": rows,
            "models": list(models), "pooling": pooling, "excluded": list(args.exclude),
            "train_excluded": list(args.train_exclude)}
    study = None
    if args.transfer:
        from neckid.report.transfer import run_transfer_study

        study = run_transfer_study(args.data_dir, args.configs, seeds=tuple(args.seeds),
                                   epochs=args.epochs, rows_per_pose=rows, progress=True,
                                   config=args.transfer_config)
    with output_folder(args.out, command="neckid evaluate-real", force=args.force,
                       sources=sources) as work:
        rl.write_report(work, df, cons, info)
        if study is not None:
            from neckid.report.transfer import write_transfer

            write_transfer(work, study)
    paths = rl.report_paths(Path(args.out), with_consistency=cons is not None)
    if study is not None:
        from neckid.report.transfer import transfer_paths

        paths.update(transfer_paths(Path(args.out)))
    return _finish(args, rl, df, paths, study)


def _finish(args, rl, df, paths, study=None) -> int:
    if args.json:
        emit_json({**rl.verdict(df), "files": {k: str(v) for k, v in paths.items()}})
    else:
        print(paths["md"].read_text(), end="")
        if study is not None:
            print(paths["transfer_md"].read_text(), end="")
        print(f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0


def _run_readme(args, rl, models, rows, sources) -> int:
    from neckid.outputs import output_folder

    # The preset fixes the treatment; only the budget may be shrunk.
    for flag, given in (("--pooling", args.pooling), ("--exclude", args.exclude),
                        ("--train-exclude", args.train_exclude), ("--no-consistency", args.no_consistency),
                        ("--consistency-model", args.consistency_model != "calibrated"),
                        ("--transfer", args.transfer)):
        if given:
            raise InputError(f"{flag}: not with --preset readme (it fixes per-kind pooling, leaves out "
                             f"{' and '.join(rl.FLAGGED)} and scores them again; drop {flag})")
    epochs = args.epochs if args.epochs is not None else rl.README["epochs"]
    parts = rl.readme_report(args.data_dir, args.configs, seeds=tuple(args.seeds), epochs=epochs,
                             rows_per_pose=rows, candidates=models, progress=True)
    info = {"preset": "readme", "seeds": list(args.seeds), "epochs": epochs, "rows_per_pose": rows,
            "models": list(models), "pooling": rl.README["pooling"]}
    with output_folder(args.out, command="neckid evaluate-real", force=args.force,
                       sources=sources) as work:
        written = rl.write_readme_report(work, parts, info)
    paths = {k: Path(args.out) / v.name for k, v in written.items()}
    if args.json:
        emit_json({**rl.verdict(parts["lopo"]), "files": {k: str(v) for k, v in paths.items()}})
    else:
        print(paths["readme"].read_text(), end="")
        print(f"wrote {', '.join(str(p) for p in paths.values())}")
    return 0
