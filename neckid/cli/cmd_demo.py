"""``neckid demo``: the main job on the embedded default."""

from __future__ import annotations

from neckid.cli.common import add_command, emit_json

__all__ = ["register"]

DESCRIPTION = """Run the main job on the embedded default neck and write its outputs.

examples:
  neckid demo --out runs/demo
  neckid demo --neck teo --seed 3 --out runs/demo-teo --json
"""


def _run(args) -> int:
    from neckid.pipeline import DemoConfig, run_demo

    summary = run_demo(DemoConfig(out=args.out, neck=args.neck, seed=args.seed, quick=args.quick))
    if args.json:
        emit_json(summary)
    else:
        for name, s in summary["kinematics"].items():
            print(f"{name:12s} {s['poses']} poses, IK->DK round trip within "
                  f"{s['max_roundtrip_error_deg']:.1e} deg")
        print(f"wrote {args.out}/summary.json in {summary['wall_time_s']:.1f} s")
    return 0


def register(sub) -> None:
    p = add_command(sub, "demo", help="run the main job on the default neck", description=DESCRIPTION)
    p.add_argument("--out", default="runs/demo", help="output folder")
    p.add_argument("--neck", default="thesis-soft", help="neck preset")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="smallest budgets (for tests)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_run)
