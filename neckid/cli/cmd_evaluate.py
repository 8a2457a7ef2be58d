"""``neckid evaluate``: closed-loop evaluation of IK models through the CAN stack (thesis Section 6.6).

Thin: parses the arguments and calls
:func:`neckid.pipeline.evaluate_closed_loop.evaluate_closed_loop`.
"""

from __future__ import annotations

from neckid.argtypes import payload_list
from neckid.cli.common import add_command, add_output_args, emit_json, seed_int
from neckid.errors import InputError

__all__ = ["register"]

DESCRIPTION = """Evaluate IK models on the neck in closed loop: each model, at each payload, runs the
trajectory through the CAN stack (three simulated iPOS drives on python-can's
virtual bus moving the virtual neck, in lock-step with SYNC), and the settled IMU
pose of every target is compared with the target. Reported per model and payload:
mean and max |inclination error| in deg and in % of the target (thesis Figure
6.26), the circular orientation error, the settling time and the poses refused.
--outer-loop closes the IMU loop (FOPI on the tilt-vector error, thesis Figure
6.11, gains kp 2.99, ki 22.744, lambda 0.9) on top of each IK.

Writes into --out: poses.csv, trace.csv, summary.json, workspace.png, time.png,
error-per-level.png. A non-empty folder neckid did not write is refused.

examples:
  neckid evaluate --neck thesis-soft --ik analytical --trajectory quick --out runs/eval
  neckid evaluate --neck thesis-soft --ik analytical models/elu-constant --payload 0,0.5,1 --trajectory thesis-grid --out runs/eval-grid
  neckid evaluate --neck thesis-soft --ik analytical --trajectory quick --outer-loop --out runs/eval-ol --json
  neckid evaluate --neck thesis-soft --ik models/elu-constant --outer-loop --loop-config loop.yaml --out runs/eval-ol2

The thesis's outer-loop gains were tuned for its neck; the virtual neck's IMU filter
(0.5 s) is slower, and a model more sensitive than the analytical IK can limit-cycle
with them: a loop.yaml with 'kp: 1.0' and 'ki: 2.0' settles there.
"""


def register(sub) -> None:
    p = add_command(sub, "evaluate", help="closed-loop evaluation of IK models across payloads (virtual CAN bus)",
                    description=DESCRIPTION)
    p.add_argument("--neck", required=True, help="neck preset or YAML (e.g. thesis-soft)")
    p.add_argument("--ik", nargs="+", default=["analytical"], metavar="analytical|MODEL_DIR",
                   help="one or more models: 'analytical' or model folders (default analytical)")
    p.add_argument("--payload", type=payload_list("--payload"), default=[0.0, 0.5, 1.0], metavar="KG,KG,...",
                   help="payloads in kg, comma separated (default 0,0.5,1)")
    p.add_argument("--trajectory", default="quick", help="trajectory preset or YAML (default quick)")
    p.add_argument("--outer-loop", action="store_true", help="close the outer IMU loop (Figure 6.11)")
    p.add_argument("--loop-config", default=None, metavar="FILE.yaml",
                   help="outer-loop gains, period, settle tolerance/hold and timeout (keys of "
                        "neckid.control.outer_loop.OuterLoopConfig; default the thesis's gains)")
    p.add_argument("--bus", default="virtual", help="only 'virtual' (simulated drives) is evaluated")
    p.add_argument("--mode", choices=("pp", "csp"), default="pp", help="drive mode (default pp)")
    p.add_argument("--seed", type=seed_int(), default=0, help="seed of the virtual neck, 0 .. 2**32-1 (0)")
    add_output_args(p, help="report folder to write (new, empty, or one neckid evaluate wrote)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_run)


def _run(args) -> int:
    import dataclasses
    from pathlib import Path

    from neckid.cli.common import resolve_ik
    from neckid.necks import get_neck
    from neckid.outputs import check_output_folder, output_folder
    from neckid.pipeline.evaluate_closed_loop import evaluate_closed_loop, summarise, write_results

    if args.bus != "virtual":
        raise InputError(f"--bus {args.bus}: the evaluation runs on the virtual bus only (--bus virtual)")
    geometry = get_neck(args.neck)
    payloads = list(args.payload)
    limit = geometry.limits.payload_max_kg
    if max(payloads) > limit:
        raise InputError(f"--payload {max(payloads):g}: above the neck's payload limit {limit:g} kg")
    models = {}
    for spec in args.ik:
        label = "analytical" if spec == "analytical" else Path(spec).name
        if label in models:
            raise InputError(f"--ik {spec}: two models named {label!r}")
        models[label] = resolve_ik(geometry, spec)
    loop = None
    if args.loop_config is not None:
        from neckid.control.outer_loop import load_outer_loop_config

        loop = load_outer_loop_config(args.loop_config)
    sources = [("--ik", spec) for spec in args.ik if spec != "analytical"]
    sources.append(("--loop-config", args.loop_config))
    check_output_folder(args.out, command="neckid evaluate", force=args.force, sources=sources)
    out = Path(args.out)
    poses, trace = evaluate_closed_loop(geometry, models, args.trajectory, payloads_kg=payloads,
                                        outer_loop=args.outer_loop, loop_config=loop, seed=args.seed,
                                        mode=args.mode, progress=not args.json)
    summary = summarise(poses)
    with output_folder(args.out, command="neckid evaluate", force=args.force, sources=sources) as work:
        meta = {"neck": geometry.name, "trajectory": args.trajectory, "payloads_kg": payloads,
                "outer_loop": args.outer_loop,
                "loop_config": None if loop is None else dataclasses.asdict(loop),
                "bus": args.bus, "mode": args.mode, "seed": args.seed, "models": list(args.ik)}
        doc = write_results(poses, trace, summary, work, meta, final=out)
    if args.json:
        emit_json(doc)
        return 0
    for s in summary:
        print(f"{s['model']:>16} {s['payload_kg']:4g} kg: |inclination error| mean "
              f"{s['inclination_mean_abs_error_deg']:.2f} deg ({s['inclination_mean_abs_error_pct']:.1f} %), "
              f"max {s['inclination_max_abs_error_deg']:.2f} deg; orientation mean "
              f"{s['orientation_mean_abs_error_deg']:.2f} deg; settling {s['settling_time_mean_s']:.2f} s; "
              f"refused {s['poses_refused']}/{s['poses']}")
    print(f"results in {out}")
    return 0
