"""``neckid record``: run a trajectory on the virtual neck and record it to MCAP."""

from __future__ import annotations


from neckid.cli.common import (add_command, add_output_args, check_payload, emit_json, finite_float,
                               int_arg, resolve_ik, seed_int)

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


# ROS 2 stamps (builtin_interfaces/Time) hold seconds in an int32: the last stamp of
# a log must stay below 2**31 s.
_STAMP_MAX_NS = 2**31 * 10**9 - 1


def register(sub) -> None:
    p = add_command(sub, "record", help="record a trajectory on the virtual neck to MCAP",
                    description=DESCRIPTION)
    p.add_argument("--neck", required=True, help="neck preset or YAML (e.g. thesis-soft)")
    p.add_argument("--trajectory", required=True, help="trajectory preset or YAML (e.g. quick)")
    p.add_argument("--payload", type=finite_float("--payload", 0.0), default=None,
                   help="payload in kg for every pose (default: the trajectory's), within the "
                        "neck's limits.payload_max_kg")
    p.add_argument("--ik", default="analytical", help="'analytical' (default) or a model folder")
    add_output_args(p, kind="file", help="MCAP file to write")
    p.add_argument("--seed", type=seed_int(), default=0, help="seed of the virtual neck, 0 .. 2**32-1 (0)")
    p.add_argument("--start-ns", type=int_arg("--start-ns", 0, _STAMP_MAX_NS), default=None,
                   help="log time of t = 0, ns since the epoch (default: now; fix it for reproducible files)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from pathlib import Path

    from neckid.errors import InputError
    from neckid.logs.session import record_run, run_metadata
    from neckid.necks import get_neck
    from neckid.outputs import output_file
    from neckid.trajectories import load_trajectory
    from neckid.twin import VirtualNeck

    geometry = get_neck(args.neck)
    check_payload(args.payload, geometry)
    traj = load_trajectory(args.trajectory, payload_kg=args.payload)
    check_payload(traj.payload_kg, geometry, f"--trajectory {args.trajectory} payload_kg")
    if args.start_ns is not None and args.start_ns + traj.duration_s * 1e9 > _STAMP_MAX_NS:
        raise InputError(f"--start-ns={args.start_ns}: out of range, the log of {traj.duration_s:g} s "
                         f"must end before {_STAMP_MAX_NS} ns (ROS 2 stamps hold seconds in an int32)")
    ik = resolve_ik(geometry, args.ik)
    out = Path(args.out)
    sources = [("--ik", None if args.ik == "analytical" else args.ik),
               ("--trajectory", args.trajectory if Path(args.trajectory).exists() else None)]
    neck = VirtualNeck(geometry, seed=args.seed)
    sim = neck.simulator(payload_kg=float(traj.payload_kg[0]))
    meta = run_metadata(geometry, ik, traj, payload_kg=args.payload, seed=args.seed,
                        plant="neckid.twin.VirtualNeck", extra={"ik_spec": args.ik})
    # An interrupted recording closes its log saying how many poses it holds, so
    # that partial log is kept (neckid.outputs.output_file, keep_partial).
    with output_file(out, command="neckid record", force=args.force, sources=sources,
                     keep_partial=True) as tmp:
        summary = record_run(sim, ik, traj, tmp, metadata=meta, start_ns=args.start_ns,
                             progress=not args.json)
    summary["path"] = str(out)
    summary["bytes"] = out.stat().st_size
    if args.json:
        emit_json(summary)
    else:
        total = sum(summary["messages"].values())
        print(f"recorded {args.out}: {summary['poses']} poses, {summary['samples']} samples, "
              f"{total} messages, {summary['neck_time_s']:g} s of neck time, {summary['bytes']} bytes")
    return 0
