"""Deploy an IK to the neck on a CAN bus: the library behind ``neckid deploy``.

A deployment is a recording: :func:`deploy` builds the neck on the bus
(:class:`~neckid.hardware.neck.CanNeck`) and runs the trajectory through
:func:`neckid.logs.session.record_run`, the recorder of ``neckid record``, so
every deployment is also an MCAP data-collection run (closed and complete up to
a fault). On the virtual bus the drives are simulated iPOS slaves moving the
virtual neck (:class:`~neckid.hardware.simulated.VirtualRig`); on a real bus
(``socketcan:can0``, ``pcan:PCAN_USBBUS1``) the same host code talks to the
drives. ``can_trace`` writes every frame on the bus in a python-can log format
(``.asc`` or ``.blf``), read back with :class:`can.LogReader`.
"""

from __future__ import annotations

import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import can
import numpy as np

from neckid.errors import ConfigError, InputError
from neckid.hardware.config import HardwareConfig
from neckid.hardware.neck import CanNeck, HardwareFault
from neckid.hardware.simulated import FaultInjection, VirtualRig

__all__ = ["BusSpec", "parse_bus", "CanTrace", "deploy"]

_TRACE_SUFFIXES = (".asc", ".blf")


@dataclass(frozen=True)
class BusSpec:
    """A bus named on the command line: ``virtual[:CHANNEL]`` or ``INTERFACE:CHANNEL``."""

    interface: str
    channel: str

    @property
    def virtual(self) -> bool:
        return self.interface == "virtual"


def parse_bus(text: str) -> BusSpec:
    """``virtual``, ``virtual:NAME``, ``socketcan:can0``, ``pcan:PCAN_USBBUS1``, ... as a BusSpec."""
    interface, _, channel = text.partition(":")
    if not interface:
        raise InputError(f"--bus {text!r}: expected virtual, socketcan:can0, pcan:PCAN_USBBUS1, ...")
    if interface == "virtual":
        return BusSpec("virtual", channel or f"neckid-{uuid.uuid4().hex[:8]}")
    if interface not in can.VALID_INTERFACES:
        raise InputError(f"--bus {text!r}: unknown python-can interface {interface!r}")
    if not channel:
        raise InputError(f"--bus {text!r}: name the channel, e.g. {interface}:can0")
    return BusSpec(interface, channel)


class CanTrace:
    """Every frame on the bus to an ASC or BLF file, through a second (listen-only)
    handle on the same bus and a :class:`can.Notifier` with python-can's writer."""

    def __init__(self, path: str | os.PathLike, spec: BusSpec) -> None:
        path = Path(path)
        if path.suffix.lower() not in _TRACE_SUFFIXES:
            raise InputError(f"--can-trace {str(path)!r}: expected a .asc or .blf file")
        if path.exists():
            raise InputError(f"--can-trace {str(path)!r}: exists; neckid does not overwrite files")
        if spec.interface not in ("virtual", "socketcan"):
            raise ConfigError(f"--can-trace on {spec.interface}: only virtual and socketcan buses can be "
                              "opened twice (use candump on the bus instead)")
        self.path = path
        self.bus = can.Bus(interface=spec.interface, channel=spec.channel)
        self.writer = can.Logger(str(path))
        self.notifier = can.Notifier(self.bus, [self.writer], timeout=0.05)

    def close(self) -> None:
        # Let the listener drain what is already queued before stopping it.
        queue = getattr(self.bus, "queue", None)
        deadline = time.monotonic() + 2.0
        while queue is not None and not queue.empty() and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.1)
        self.notifier.stop()  # stops (flushes and closes) the writer too
        self.bus.shutdown()


class _Tracked:
    """The neck, noting for each pose where the motors were when the next was commanded."""

    def __init__(self, neck: CanNeck) -> None:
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
           faults: list[FaultInjection] | tuple = (), seed: int = 0, start_ns: int | None = None,
           config: HardwareConfig | None = None, strict_domain: bool = True,
           progress: bool = False, ik_spec: str | None = None) -> dict[str, Any]:
    """Run ``trajectory`` on the neck on ``bus`` through ``ik``, logging to ``log_path``.

    Returns the summary: poses, poses reached (every motor within
    ``reach_tolerance_rad`` of its target at the end of the pose's dwell), the
    largest motor error per pose (rad), the faults and the message counts. A
    fault raises :class:`HardwareFault` after the drives stopped and the log was
    closed; its ``summary`` attribute holds the same summary.
    """
    from neckid.logs.session import record_run, run_metadata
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
    # Every target before anything moves: the IK validates each pose (workspace).
    np.asarray(ik.motor_angles(traj.inclination_deg, traj.orientation_deg, traj.payload_kg), float)

    rig = None
    if spec.virtual:
        from neckid.twin import VirtualNeck

        sim = VirtualNeck(geometry, seed=seed).simulator(payload_kg=float(traj.payload_kg[0]))
        rig = VirtualRig(sim, spec.channel, config, faults)
        imu = rig
    else:
        raise ConfigError(f"--bus {bus}: a real neck needs an IMU source, and neckid has no serial "
                          "IMU reader yet (MPU-9250, 3DM-GX5); run on the virtual bus")
    trace = CanTrace(can_trace, spec) if can_trace is not None else None
    host_bus = can.Bus(interface=spec.interface, channel=spec.channel)
    summary: dict[str, Any] = {"bus": f"{spec.interface}:{spec.channel}", "mode": mode,
                               "trajectory": traj.name, "poses": traj.n_poses, "log": str(log_path),
                               "can_trace": None if can_trace is None else str(can_trace),
                               "faults": [], "injected": [f"{f.kind}@{f.at_s}:{f.motor}" for f in faults]}
    neck = CanNeck(geometry, host_bus, imu, config=config, mode=mode, ik=ik,
                   strict_domain=strict_domain)
    tracked = _Tracked(neck)
    meta = run_metadata(geometry, ik, traj, payload_kg=None, seed=seed,
                        plant=f"neckid.hardware.CanNeck({spec.interface}, {mode})",
                        extra={"ik_spec": ik_spec, "bus": summary["bus"], "can_mode": mode,
                               "node_ids": list(config.node_ids), "injected_faults": summary["injected"]})
    fault: HardwareFault | None = None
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
    finally:
        host_bus.shutdown()
        if trace is not None:
            trace.close()
        if rig is not None:
            rig.close()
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
