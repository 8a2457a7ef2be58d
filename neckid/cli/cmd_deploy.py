"""``neckid deploy``: run an IK on the neck's CAN bus (simulated drives by default), logging to MCAP.

A deployment is a recording: :func:`deploy` builds the neck on the bus
(:class:`neckid.hardware.CanNeck`) and runs the trajectory through
:func:`neckid.logs.session.record_run`, the recorder of ``neckid record``, so
every deployment is also an MCAP data-collection run, closed and complete up to
a fault. On the virtual bus the drives are simulated iPOS slaves moving the
virtual neck (:class:`neckid.hardware.simulated.VirtualRig`); on a real bus the
same host code talks to the drives. It sits here, above the hardware layer,
because it joins three layer-3 packages (hardware, twin, logs).
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from neckid.cli.common import add_command, check_payload, emit_json, finite_float, resolve_ik
from neckid.errors import ConfigError, InputError

__all__ = ["register", "deploy"]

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
  neckid deploy --neck thesis-soft --trajectory quick --bus socketcan:can0 --imu arduino:/dev/ttyACM0 --log runs/real.mcap
"""


class _Tracked:
    """The neck, noting for each pose where the motors were when the next was commanded."""

    def __init__(self, neck) -> None:
        self.neck = neck
        self.targets: list[np.ndarray] = []
        self.reached: list[np.ndarray] = []

    @property
    def time_s(self) -> float:
        return self.neck.time_s

    def command(self, motor_targets_rad) -> None:
        self._close_pose()
        self.neck.command(motor_targets_rad)
        self.targets.append(np.asarray(motor_targets_rad, float).reshape(3))

    def _close_pose(self) -> None:
        if len(self.reached) < len(self.targets):
            self.reached.append(self.neck.read_encoders()[0])

    def advance(self, duration_s: float) -> None:
        self.neck.advance(duration_s)

    def read_encoders(self):
        return self.neck.read_encoders()

    def read_imu(self):
        return self.neck.read_imu()


def deploy(geometry, ik, trajectory, *, bus: str = "virtual", mode: str = "pp",
           log_path: str | os.PathLike, can_trace: str | os.PathLike | None = None,
           faults: list | tuple = (), seed: int = 0, start_ns: int | None = None,
           config=None, strict_domain: bool = True,
           progress: bool = False, ik_spec: str | None = None,
           imu_spec: str | None = None) -> dict[str, Any]:
    """Run ``trajectory`` on the neck on ``bus`` through ``ik``, logging to ``log_path``.

    Returns the summary: poses, poses reached (every motor within
    ``reach_tolerance_rad`` of its target at the end of the pose's dwell), the
    largest motor error per pose (rad), the faults and the message counts. A
    fault raises :class:`HardwareFault` after the drives stopped and the log was
    closed; its ``summary`` attribute holds the same summary.
    """
    import time

    import can

    from neckid.hardware.bus import CanTrace, parse_bus
    from neckid.hardware.config import HardwareConfig
    from neckid.hardware.neck import CanNeck, HardwareFault
    from neckid.logs.session import record_run, run_metadata
    from neckid.necks.limits import validate_motor_angles
    from neckid.trajectories import load_trajectory

    spec = parse_bus(bus)
    config = config or HardwareConfig()
    traj = load_trajectory(trajectory)
    log_path = Path(log_path)
    if log_path.exists():
        raise InputError(f"--log {str(log_path)!r}: exists; neckid does not overwrite files")
    if not log_path.parent.is_dir():
        raise InputError(f"--log {str(log_path)!r}: folder {str(log_path.parent)!r} does not exist")
    if faults and not spec.virtual:
        raise InputError("--inject-fault: only on the virtual bus")
    check = getattr(ik, "check_domain", None)
    if check is not None:
        # The whole trajectory against the model's training domain, before anything moves.
        check(traj.inclination_deg, traj.orientation_deg, traj.payload_kg, strict=strict_domain)
    # Every target before the bus opens: the IK validates each pose (workspace), and the
    # outputs must be finite and inside the neck's limits (a model can go wrong).
    validate_motor_angles(ik.motor_angles(traj.inclination_deg, traj.orientation_deg, traj.payload_kg),
                          geometry.limits)

    if imu_spec not in (None, "virtual") and spec.virtual:
        raise InputError(f"--imu {imu_spec}: the virtual bus uses the virtual neck's IMU")
    summary: dict[str, Any] = {"bus": f"{spec.interface}:{spec.channel}", "mode": mode,
                               "trajectory": traj.name, "poses": traj.n_poses, "log": str(log_path),
                               "can_trace": None if can_trace is None else str(can_trace),
                               "faults": [], "injected": [f"{f.kind}@{f.at_s}:{f.motor}" for f in faults]}
    fault = None
    with contextlib.ExitStack() as stack:  # closes, in reverse, whatever was opened
        if spec.virtual:
            from neckid.hardware.virtual import open_virtual_neck
            from neckid.twin import VirtualNeck

            sim = VirtualNeck(geometry, seed=seed).simulator(payload_kg=float(traj.payload_kg[0]))
            # Simulated drives run in lock-step with SYNC (deterministic).
            neck, _ = open_virtual_neck(stack, geometry, sim, channel=spec.channel, config=config, mode=mode,
                                        ik=ik, strict_domain=strict_domain, faults=faults, can_trace=can_trace)
        else:
            kind, _, port = (imu_spec or "").partition(":")
            if kind not in ("arduino", "gx5") or not port:
                raise ConfigError(f"--bus {bus}: a real neck needs its IMU, --imu arduino:PORT or gx5:PORT "
                                  "(e.g. --imu arduino:/dev/ttyACM0)")
            from neckid.hardware.imu_serial import SerialImu

            imu = SerialImu(port, kind)
            stack.callback(imu.close)
            # The first sample before anything moves (the IMU watch needs a clock to compare).
            deadline = time.monotonic() + 2.0
            while imu.samples == 0 and time.monotonic() < deadline:
                time.sleep(0.01)
            if can_trace is not None:
                stack.callback(CanTrace(can_trace, spec).close)
            host_bus = can.Bus(interface=spec.interface, channel=spec.channel)
            stack.callback(host_bus.shutdown)
            # Real drives run on the wall clock.
            neck = CanNeck(geometry, host_bus, imu, config=config, mode=mode, ik=ik,
                           strict_domain=strict_domain, clock="wall")
        tracked = _Tracked(neck)
        meta = run_metadata(geometry, ik, traj, payload_kg=None, seed=seed,
                            plant=f"neckid.hardware.CanNeck({spec.interface}, {mode})",
                            extra={"ik_spec": ik_spec, "bus": summary["bus"], "can_mode": mode,
                                   "node_ids": list(config.node_ids),
                                   "injected_faults": summary["injected"]})
        try:
            with neck:
                try:
                    out = record_run(tracked, ik, traj, log_path, metadata=meta, start_ns=start_ns,
                                     progress=progress)
                    summary.update(messages=out["messages"], neck_time_s=out["neck_time_s"])
                finally:
                    tracked._close_pose()
        except HardwareFault as exc:
            fault = exc
    errors = [float(np.abs(r - t).max()) for t, r in zip(tracked.targets, tracked.reached)]
    tol = 8.0 * 2.0 * np.pi / config.counts_per_turn
    summary.update(
        poses_commanded=len(tracked.targets),
        poses_reached=int(sum(e <= tol for e in errors)),
        reach_tolerance_rad=tol,
        max_error_rad=errors,
        setpoints_sent=neck.setpoints_sent,
        sync_periods=neck.cycles,
        faults=[str(f) for f in (fault.faults if fault else [])],
    )
    if fault is not None:
        fault.summary = summary
        raise fault
    return summary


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
    p.add_argument("--imu", default=None, metavar="virtual|arduino:PORT|gx5:PORT",
                   help="IMU source: the virtual neck's on the virtual bus (default); on a real bus "
                        "arduino:/dev/ttyACM0 (MPU-9250 stream) or gx5:/dev/ttyACM0 (3DM-GX5, MIP)")
    p.add_argument("--hardware-config", default=None, metavar="FILE.yaml",
                   help="the neck's hardware config (encoder lines, gear, node ids, SYNC period, heartbeat ...)")
    p.add_argument("--node-ids", default=None, metavar="ID,ID,ID",
                   help="CANopen node ids of the drives of motors 1, 2, 3 (default the config's, 1,2,3; "
                        "the group also used 31,32,33)")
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

    import dataclasses

    from neckid.hardware.config import HardwareConfig, load_hardware_config
    from neckid.hardware.neck import HardwareFault
    from neckid.hardware.simulated import parse_fault
    from neckid.necks import get_neck
    from neckid.trajectories import load_trajectory

    geometry = get_neck(args.neck)
    # The payload is what the neck carries (the virtual neck's, on the virtual bus), not
    # an IK input, so a model that takes none still deploys with it: only its range is checked.
    check_payload(args.payload, geometry, "--payload")
    traj = load_trajectory(args.trajectory, payload_kg=args.payload)
    faults = [parse_fault(text) for text in args.inject_fault]
    config = load_hardware_config(args.hardware_config) if args.hardware_config else HardwareConfig()
    if args.node_ids is not None:
        try:
            node_ids = tuple(int(x) for x in args.node_ids.split(","))
        except ValueError:
            raise InputError(f"--node-ids {args.node_ids!r}: expected three integers, e.g. 1,2,3") from None
        config = dataclasses.replace(config, node_ids=node_ids)
    ik = resolve_ik(geometry, args.ik)
    log = args.log or f"deploy-{geometry.name}-{traj.name}-{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}.mcap"
    try:
        summary = deploy(geometry, ik, traj, bus=args.bus, mode=args.mode, log_path=log,
                         can_trace=args.can_trace, faults=faults, seed=args.seed,
                         start_ns=args.start_ns, progress=not args.json, ik_spec=args.ik, config=config,
                         imu_spec=args.imu)
    except HardwareFault as exc:
        # A fault is not a refused input: what ran (poses reached, the log, the fault)
        # is a result the user needs, so the summary goes to stdout, the fault is the
        # one error line on stderr, and the status is 2. (Raising would make the
        # CLI's error path drop the held stdout.)
        if not hasattr(exc, "summary"):
            raise
        from neckid.cli.main import error_line

        _print(exc.summary, args.json)
        print(error_line(exc), file=sys.stderr)
        return 2
    _print(summary, args.json)
    return 0
