"""``neckid train``: train a model from a config and a dataset folder."""

from __future__ import annotations

from neckid.cli.common import add_command, add_output_args, emit_json

__all__ = ["register"]

DESCRIPTION = """Train a network (thesis Chapter 5) from a training config and a dataset folder.

Writes a run folder: config.yaml (the resolved config), run.json (neck, dataset
hash, metrics on the grouped validation set), history.csv, loss.png,
checkpoint/ (resumable) and model/ (the model folder LearnedIK and
'neckid ik --model' load). With --seeds (or ensemble.seeds in the config) it trains
one member per seed and model/ is a seed ensemble: 'neckid ik --model' serves the
members' mean and reports their spread, and warns (--strict: refuses) where the
spread exceeds the threshold recorded from the training poses (no checkpoint).

examples:
  neckid train --config configs/train/thesis-simple-mlp.yaml --data datasets/grid --out runs/simple
  neckid train --config configs/train/thesis-table-5-2-constant-elu.yaml --data datasets/grid \\
      --out runs/const-elu --epochs 100 --seed 1 --json
  neckid train --config configs/train/thesis-table-5-4.yaml --data datasets/grid --out runs/best --resume
  neckid train --config configs/train/payload-mlp-tilt.yaml --data datasets/spring --out runs/ens \\
      --seeds 0,1,2
"""


def register(sub) -> None:
    p = add_command(sub, "train", help="train a model (writes a run folder with the model)",
                    description=DESCRIPTION)
    p.add_argument("--config", required=True, metavar="FILE", help="training config YAML")
    p.add_argument("--data", required=True, metavar="DIR", help="dataset folder (samples.parquet + manifest.json)")
    add_output_args(p, help="run folder to write (never around --data or --config)")
    from neckid.cli.overrides import add_override_flags
    from neckid.models.config_train import TrainConfig

    add_override_flags(p, TrainConfig)  # --epochs, --seed: from the schema's overridable fields
    p.add_argument("--neck", default=None, help="neck preset (default: the dataset manifest's neck)")
    p.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint (refused when there is none, or when the "
                        "config or the dataset differs from the checkpoint's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the run summary as JSON")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from neckid.cli.overrides import apply_args
    from neckid.models.config_train import load_train_config
    from neckid.models.run import run_training

    config = apply_args(load_train_config(args.config), args)
    try:
        summary = run_training(config, args.data, args.out, neck=args.neck, resume=args.resume,
                               progress=False if args.no_progress else None, force=args.force,
                               config_path=args.config)
    except KeyboardInterrupt:
        import sys
        from pathlib import Path

        from neckid.models.checkpoint import checkpoint_exists, load_checkpoint

        ck = Path(args.out) / "checkpoint"
        where = (f"checkpoint of epoch {load_checkpoint(ck)['state']['epoch']} in {ck}; "
                 f"continue with --resume" if checkpoint_exists(ck) else "no checkpoint written")
        print(f"neckid: interrupted ({where})", file=sys.stderr)
        return 130
    if args.json:
        emit_json(summary)
    else:
        if summary.get("resumed_from_epoch") is not None:
            print(f"resumed from epoch {summary['resumed_from_epoch']}")
        m = summary["metrics"]
        epochs = f"{m['epochs_run']} epochs " if "epochs_run" in m else ""
        print(f"{summary['name']}: val RMSE {m['rmse_deg']:.3f} deg, R2 {m['r2']:.5f}, "
              f"{epochs}in {m['train_time_s']:.1f} s, {m['n_params']} parameters")
        if summary.get("seeds"):
            print(f"ensemble of {m['n_members']} members (seeds {', '.join(map(str, summary['seeds']))}): "
                  f"median spread {m['spread_median_rad']:.4g} rad over the training poses, "
                  f"threshold {m['spread_threshold_rad']:.4g} rad")
        print(f"model folder: {summary.get('model', '(not finished; resume with --resume)')}")
    return 0
