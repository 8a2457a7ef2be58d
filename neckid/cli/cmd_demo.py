"""``neckid demo``: the main job on the embedded default."""

from __future__ import annotations

from neckid.cli.common import add_command, add_output_args, emit_json, positive_int, seed_int

__all__ = ["register"]

DESCRIPTION = """Run the main job on the embedded default: the virtual neck.

Collects the thesis grid on the virtual neck with the analytical IK (MCAP log),
builds the dataset, trains configs/train/neckid-best.yaml, exports the model
folder, deploys it on the virtual neck next to the analytical IK and compares
the reached poses (IMU) with random targets. Writes summary.json, report.md and
PNG plots under --out.

examples:
  neckid demo --out runs/demo
  neckid demo --quick --out runs/demo-quick
  neckid demo --neck teo --seed 3 --train-config thesis-table-5-4 --out runs/demo-teo --json
"""


def _run(args) -> int:
    from neckid.pipeline import DemoConfig, run_demo

    from pathlib import Path

    cfg = DemoConfig(out=args.out, neck=args.neck, seed=args.seed, quick=args.quick,
                     train_config=args.train_config, epochs=args.epochs, eval_poses=args.eval_poses,
                     force=args.force)
    summary = run_demo(cfg, progress=not args.json)
    if args.json:
        emit_json(summary)
    else:
        print((Path(args.out) / "report.md").read_text())
        print(f"wrote {args.out}/ in {summary['wall_time_s']:.1f} s")
    return 0


def register(sub) -> None:
    p = add_command(sub, "demo", help="run the main job on the default neck", description=DESCRIPTION)
    add_output_args(p, required=False, default="runs/demo", help="output folder (default runs/demo)")
    p.add_argument("--neck", default="thesis-soft", help="neck preset")
    p.add_argument("--seed", type=seed_int(), default=0, help="seed, 0 .. 2**32-1 (default 0)")
    p.add_argument("--quick", action="store_true", help="smallest budgets (for tests)")
    p.add_argument("--train-config", default="neckid-best", help="a configs/train/ name")
    p.add_argument("--epochs", type=positive_int("--epochs"), help="override the training epochs (>= 1)")
    p.add_argument("--eval-poses", type=positive_int("--eval-poses"), default=60,
                   help="random poses to evaluate (>= 1)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_run)
