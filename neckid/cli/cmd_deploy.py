"""``neckid deploy``: run an IK on the neck's CAN bus (simulated drives by default), logging to MCAP."""

from __future__ import annotations

from neckid.cli.common import add_command, emit_json, finite_float, resolve_ik

__all__ = ["register"]

DESCRIPTION = """Deploy an IK model to the neck on a CAN bus: every pose of the trajectory goes
through the IK, is validated (workspace, training domain, motor limits, rate
limit) and is sent to the three iPOS drives (CANopen CiA 402, profile position
'pp' or cyclic synchronous position 'csp' under SYNC). Every deployment is also
a recording: the run is logged to MCAP like 'neckid record'. Any fault (EMCY,
lost heartbeat, SDO abort, bus errors, silent IMU, bad target) quick-stops all
three drives, disables them, and exits with status 2 after the summary.

The default bus is 'virtual': simulated iPOS drives on python-can's virtual bus
move the virtual neck, in lock-step with SYNC (deterministic). Faults can be
injected there with --inject-fault KIND@SECONDS[:MOTOR], KIND one of overcurrent,
following-error, limit, silent, sdo-abort, bus-error, imu-silent.

examples:
  neckid deploy --neck thesis-soft --ik analytical --trajectory quick --log runs/deploy.mcap
  neckid deploy --neck thesis-soft --ik models/elu-constant --trajectory quick --mode csp --log runs/csp.mcap --can-trace runs/csp.asc
  neckid deploy --neck thesis-soft --trajectory quick --log runs/fault.mcap --inject-fault overcurrent@2.0:2
  neckid deploy --neck thesis-soft --trajectory quick --bus socketcan:can0 --log runs/real.mcap
"""


def register(sub) -> None:
    p = add_command(sub, "deploy", help="run an IK on the neck's CAN bus (virtual by default), logged to MCAP",
                    description=DESCRIPTION)
    p.add_argument("--neck", required=True, help="neck preset or YAML (e.g. thesis-soft)")
    p.add_argument("--ik", default="analytical", help="'analytical' (default) or a model folder")
    p.add_argument("--bus", default="virtual",
                   help="virtual (default), virtual:NAME, socketcan:can0, pcan:PCAN_USBBUS1, ...")
    p.add_argument("--trajectory", required=True, help="trajectory preset or YAML (e.g. quick)")
    p.add_argument("--payload", type=finite_float("--payload"), default=None,
                   help="payload in kg for every pose (default: the trajectory's)")
    p.add_argument("--mode", choices=("pp", "csp"), default="pp",
                   help="pp: profile position (default); csp: cyclic synchronous position")
    p.add_argument("--log", default=None,
                   help="MCAP file to write (default: deploy-NECK-TRAJECTORY-UTCTIME.mcap here)")
    p.add_argument("--can-trace", default=None, help="write every CAN frame to this .asc or .blf file")
    p.add_argument("--inject-fault", action="append", default=[], metavar="KIND@SECONDS[:MOTOR]",
                   help="inject a fault on the virtual bus (repeatable)")
    p.add_argument("--seed", type=int, default=0, help="seed of the virtual neck (0)")
    p.add_argument("--start-ns", type=int, default=None,
                   help="log time of t = 0, ns since the epoch (default: now)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_run)


def _print(summary: dict, as_json: bool) -> None:
    if as_json:
        emit_json(summary)
        return
    errs = summary.get("max_error_rad") or []
    worst = max(errs) if errs else float("nan")
    print(f"deployed {summary['trajectory']} on {summary['bus']} ({summary['mode']}): "
          f"{summary['poses_reached']}/{summary['poses']} poses reached, largest motor error "
          f"{worst:.2e} rad, {summary['setpoints_sent']} set-points in {summary['sync_periods']} SYNC periods; "
          f"log {summary['log']}")
    for f in summary["faults"]:
        print(f"fault: {f}")


def _run(args) -> int:
    import time

    from neckid.hardware.deploy import deploy
    from neckid.hardware.neck import HardwareFault
    from neckid.hardware.simulated import parse_fault
    from neckid.necks import get_neck
    from neckid.trajectories import load_trajectory

    geometry = get_neck(args.neck)
    traj = load_trajectory(args.trajectory, payload_kg=args.payload)
    faults = [parse_fault(text) for text in args.inject_fault]
    ik = resolve_ik(geometry, args.ik)
    log = args.log or f"deploy-{geometry.name}-{traj.name}-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}.mcap"
    try:
        summary = deploy(geometry, ik, traj, bus=args.bus, mode=args.mode, log_path=log,
                         can_trace=args.can_trace, faults=faults, seed=args.seed,
                         start_ns=args.start_ns, progress=not args.json, ik_spec=args.ik)
    except HardwareFault as exc:
        _print(exc.summary, args.json) if hasattr(exc, "summary") else None
        raise
    _print(summary, args.json)
    return 0
