"""``neckid demo``: the main job on the embedded default, the thesis's study on the virtual neck."""

from __future__ import annotations

from neckid.argtypes import int_arg, payload_list
from neckid.cli.common import add_command, add_output_args, emit_json, positive_int, seed_int

__all__ = ["register"]

DESCRIPTION = """Run the main job on the embedded default: the thesis's study on the virtual neck.

Every step goes through the CAN stack (three simulated iPOS drives on
python-can's virtual bus moving the virtual neck, the host code of 'neckid
deploy'): the collection grid (thesis Section 5.3) is commanded with the
analytical IK and recorded as an MCAP log; the dataset is built from the log;
the thesis's models (simple MLP, constant 10x25 TANH and ELU, the grid-optimised
Table 5.4 network) and neckid-best are trained and exported; every model and the
analytical IK are deployed on random poses at 0, 0.5 and 1 kg, open loop and
with the outer IMU loop (configs/control/outer-loop-twin.yaml), and compared
(Section 6.6, Figure 6.26). Writes report.md (the comparison table, also
printed at the end), comparison.png, summary.json, the log, the dataset, the
model folders and the evaluation's CSV files and plots under --out. A few
minutes on two cores; --quick runs every step on the smallest budgets.

examples:
  neckid demo --out runs/demo
  neckid demo --quick --out runs/demo-quick
  neckid demo --train-config thesis-table-5-4 neckid-best --payload 0,1 --eval-poses 8 --out runs/demo-two
  neckid demo --neck teo --seed 3 --epochs 50 --workers 1 --out runs/demo-teo --json
"""


def _run(args) -> int:
    from pathlib import Path

    from neckid.pipeline import DemoConfig, run_demo

    cfg = DemoConfig(out=args.out, neck=args.neck, seed=args.seed, quick=args.quick,
                     train_configs=None if args.train_config is None else tuple(args.train_config),
                     epochs=args.epochs, eval_poses=args.eval_poses,
                     payloads_kg=None if args.payload is None else tuple(args.payload),
                     **({} if args.collect_orientation_step is None
                        else {"collect_orientation_step_deg": args.collect_orientation_step}),
                     loop_config=args.loop_config, bus_config=args.bus_config, workers=args.workers,
                     force=args.force)
    summary = run_demo(cfg, progress=not args.json)
    if args.json:
        emit_json(summary)
    else:
        print((Path(args.out) / "report.md").read_text())
        print(f"wrote {args.out}/ in {summary['wall_time_s']:.1f} s ({summary['cpu_time_s']:.1f} s of CPU)")
    return 0


def register(sub) -> None:
    p = add_command(sub, "demo", help="run the thesis's study on the default (virtual) neck",
                    description=DESCRIPTION)
    add_output_args(p, required=False, default="runs/demo", help="output folder (default runs/demo)")
    p.add_argument("--neck", default="thesis-soft", help="neck preset")
    p.add_argument("--seed", type=seed_int(), default=0, help="seed, 0 .. 2**32-1 (default 0)")
    p.add_argument("--quick", action="store_true",
                   help="smallest budgets that still run every step (a 3x8 grid, neckid-best alone, "
                        "1 pose at 0 and 1 kg; for tests)")
    p.add_argument("--train-config", nargs="+", default=None, metavar="NAME",
                   help="configs/train/ names to train and evaluate (default: thesis-simple-mlp "
                        "thesis-table-5-2-constant-tanh thesis-table-5-2-constant-elu thesis-table-5-4 neckid-best)")
    p.add_argument("--epochs", type=positive_int("--epochs"), help="override every model's epochs (>= 1)")
    p.add_argument("--eval-poses", type=positive_int("--eval-poses"), default=None,
                   help="random poses to evaluate (>= 1; default 4, 1 with --quick)")
    p.add_argument("--payload", type=payload_list("--payload"), default=None, metavar="KG,KG,...",
                   help="evaluation payloads in kg (default 0,0.5,1; 0,1 with --quick)")
    p.add_argument("--collect-orientation-step", type=int_arg("--collect-orientation-step", 5, 120),
                   default=None, metavar="DEG",
                   help="orientation step of the collection grid, 5..120 deg (default 10, the thesis's)")
    p.add_argument("--loop-config", default="outer-loop-twin", metavar="NAME|FILE.yaml",
                   help="outer-loop gains and settle criterion: a configs/control/ name or a YAML file "
                        "(default outer-loop-twin)")
    p.add_argument("--bus-config", default="virtual-bus", metavar="NAME|FILE.yaml",
                   help="the simulated drives' bus (SYNC period ...): a configs/demo/ name or a YAML file "
                        "(default virtual-bus: SYNC 20 ms)")
    p.add_argument("--workers", type=int_arg("--workers", 1, 64), default=2,
                   help="processes evaluating side by side, 1..64 (default 2; the numbers do not depend on it)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_run)
