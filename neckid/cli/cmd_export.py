"""``neckid export``: a run, a checkpoint or a model folder to a model folder (and ONNX)."""

from __future__ import annotations

from neckid.cli.common import add_command, add_output_args, emit_json

__all__ = ["register"]

DESCRIPTION = """Export a trained model as a self-describing model folder.

--run takes a run folder written by 'neckid train' (its model/ folder is
verified and copied), a model folder (verified and copied), or a run whose
training was interrupted (its checkpoint/ becomes a model folder, metrics
empty). --onnx also writes model.onnx (float32, raw inputs to motor angles;
derived from the weights, outside the folder checksum).

examples:
  neckid export --run runs/simple --out models/simple
  neckid export --run runs/best --out models/best --onnx --json
  neckid export --run runs/interrupted/checkpoint --out models/partial --neck thesis-soft
"""


def register(sub) -> None:
    p = add_command(sub, "export", help="export a run or checkpoint as a model folder (ONNX too)",
                    description=DESCRIPTION)
    p.add_argument("--run", required=True, metavar="DIR", help="run folder, model folder or checkpoint")
    add_output_args(p, help="model folder to write (an earlier export there is replaced; never "
                            "around --run)")
    p.add_argument("--onnx", action="store_true", help="also write DIR/model.onnx")
    p.add_argument("--neck", default=None,
                   help="neck the model must serve: a run or model folder of another neck is refused; "
                        "the neck of a checkpoint that does not record it")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from neckid.models.run import export_run

    if args.neck is not None:
        from neckid.necks import get_neck

        get_neck(args.neck)  # an unknown neck is refused before anything is read
    summary = export_run(args.run, args.out, onnx=args.onnx, neck=args.neck, force=args.force)
    if args.json:
        emit_json(summary)
    else:
        print(f"{summary['folder']}: {summary['model_kind']} model from a {summary['source']}, "
              f"checksum {summary['checksum'][:16]}" + (f", ONNX {summary['onnx']}" if summary["onnx"] else ""))
    return 0
