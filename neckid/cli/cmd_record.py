"""``neckid record``: run a trajectory on the virtual neck and record it to MCAP."""

from __future__ import annotations


from neckid.cli.common import add_command, emit_json, finite_float, resolve_ik

__all__ = ["register"]

DESCRIPTION = """Run a trajectory on the virtual neck through an IK model and record the run
as one MCAP file in ROS 2 types (IMU, measured and commanded joint states,
commanded pose, run metadata). Until the CAN path lands this drives the
virtual neck's simulator directly through the IK interface.

examples:
  neckid record --neck thesis-soft --trajectory quick --out runs/quick.mcap
  neckid record --neck thesis-soft --trajectory thesis-grid --payload 0.2 --ik analytical --out runs/grid.mcap
  neckid record --neck thesis-soft --trajectory quick --ik models/elu-constant --out runs/learned.mcap --json
"""


def register(sub) -> None:
    p = add_command(sub, "record", help="record a trajectory on the virtual neck to MCAP",
                    description=DESCRIPTION)
    p.add_argument("--neck", required=True, help="neck preset or YAML (e.g. thesis-soft)")
    p.add_argument("--trajectory", required=True, help="trajectory preset or YAML (e.g. quick)")
    p.add_argument("--payload", type=finite_float("--payload"), default=None,
                   help="payload in kg for every pose (default: the trajectory's)")
    p.add_argument("--ik", default="analytical", help="'analytical' (default) or a model folder")
    p.add_argument("--out", required=True, help="MCAP file to write")
    p.add_argument("--seed", type=int, default=0, help="seed of the virtual neck (0)")
    p.add_argument("--start-ns", type=int, default=None,
                   help="log time of t = 0, ns since the epoch (default: now; fix it for reproducible files)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from pathlib import Path

    from neckid.errors import InputError
    from neckid.logs.session import record_run, run_metadata
    from neckid.necks import get_neck
    from neckid.trajectories import load_trajectory
    from neckid.twin import VirtualNeck

    geometry = get_neck(args.neck)
    traj = load_trajectory(args.trajectory, payload_kg=args.payload)
    ik = resolve_ik(geometry, args.ik)
    out = Path(args.out)
    if not out.parent.is_dir():
        raise InputError(f"--out {args.out!r}: folder {str(out.parent)!r} does not exist")
    neck = VirtualNeck(geometry, seed=args.seed)
    sim = neck.simulator(payload_kg=float(traj.payload_kg[0]))
    meta = run_metadata(geometry, ik, traj, payload_kg=args.payload, seed=args.seed,
                        plant="neckid.twin.VirtualNeck", extra={"ik_spec": args.ik})
    summary = record_run(sim, ik, traj, out, metadata=meta, start_ns=args.start_ns,
                         progress=not args.json)
    summary["bytes"] = out.stat().st_size
    if args.json:
        emit_json(summary)
    else:
        total = sum(summary["messages"].values())
        print(f"recorded {args.out}: {summary['poses']} poses, {summary['samples']} samples, "
              f"{total} messages, {summary['neck_time_s']:g} s of neck time, {summary['bytes']} bytes")
    return 0
