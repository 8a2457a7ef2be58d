"""``neckid bench can``: the CAN layer on the wall clock, three drives in cyclic synchronous position."""

from __future__ import annotations

import time
import uuid

import numpy as np

__all__ = ["DESCRIPTION", "add_arguments", "run"]

#: Orientation speed of the benchmark's circle, deg/s (one turn in 4 s, well inside the rate limit).
_TURN_DEG_S = 90.0

DESCRIPTION = """CAN layer timing: three simulated iPOS drives in CSP on the virtual bus, on the wall clock.

Every SYNC period the host calls the IK for the next pose of a circle (inclination
15 deg, a turn of orientation every 4 s), validates the set-points, sends the three
RPDOs and the SYNC, and waits for the three drives' TPDOs. The simulated drives
move ideal axes (the set-point is the position), so the figures are those of the
bus stack (python-can virtual bus, canopen, the host's checks), not of the
virtual neck's physics. Figures:
  * sustained set-point rate (Hz) and the share of periods on time (a SYNC sent
    within 1 ms of its slot on the period grid);
  * jitter: p99 of |SYNC interval - period|, ms;
  * IK-to-frame latency: from the IK call to the last of the three set-point
    frames handed to the bus, p99, ms.
Targets: 100 Hz, 99 % on time, jitter p99 <= 2 ms, IK-to-frame <= 1 ms. The
baseline is the group's own C++ loop rate, 50 Hz, run the same way in the same
process; ratios are against it. The machine's floor (the same wall-clock pacing
with nothing on the bus) is printed too: on a loaded machine it bounds the jitter.

examples:
  neckid bench can
  neckid bench can --rate 100 --seconds 5 --json
"""


def add_arguments(parser) -> None:
    parser.add_argument("--neck", default="thesis-soft", help="neck preset (default thesis-soft)")
    parser.add_argument("--rate", type=float, default=100.0, help="SYNC rate, Hz (default 100)")
    parser.add_argument("--baseline-rate", type=float, default=50.0,
                        help="baseline SYNC rate, Hz (default 50, the group's C++ loop)")
    parser.add_argument("--seconds", type=float, default=3.0, help="length of each run, s (default 3)")
    parser.add_argument("--heartbeat-timeout", type=float, default=0.05,
                        help="drive lost after this long without heartbeat or TPDO, s (default 0.05; "
                             "raise it on a loaded machine)")


class _IdealAxes:
    """Three axes that are where they are told, at once (the bench measures the bus)."""

    def __init__(self) -> None:
        self.axes = tuple(_IdealAxis() for _ in range(3))

    def commit(self) -> None:
        pass

    def advance(self, duration_s: float) -> None:
        for a in self.axes:
            a.position_rad = a.target_rad

    def hold(self) -> None:
        for a in self.axes:
            a.reset()


class _IdealAxis:
    def __init__(self) -> None:
        self.position_rad = self.target_rad = 0.0
        self.velocity_rad_s = self.current_a = 0.0

    def set_target(self, rad: float) -> None:
        self.target_rad = float(rad)

    def reset(self) -> None:
        self.target_rad = self.position_rad

    @property
    def following_error_rad(self) -> float:
        return self.target_rad - self.position_rad


def _one_run(geometry, rate_hz: float, seconds: float, heartbeat_timeout_s: float) -> dict:
    import can

    from neckid.hardware.config import HardwareConfig
    from neckid.hardware.neck import CanNeck
    from neckid.hardware.simulated import VirtualRig
    from neckid.ik import analytical_ik

    period = 1.0 / rate_hz
    cfg = HardwareConfig(sync_period_s=period, heartbeat_timeout_s=heartbeat_timeout_s)
    ik = analytical_ik(geometry)
    channel = f"bench-{uuid.uuid4().hex[:8]}"
    rig = VirtualRig(None, channel, cfg, clock="wall", motion=_IdealAxes())
    bus = can.Bus(interface="virtual", channel=channel)
    neck = CanNeck(geometry, bus, None, config=cfg, mode="csp", clock="wall")
    n = int(round(seconds * rate_hz))
    orientation = (_TURN_DEG_S * period * np.arange(n)) % 360.0
    ik_to_frame = np.empty(n)
    try:
        neck.start()
        # Ease in: the first pose from the rest position, within the rate limit.
        neck.command(ik.motor_angles(15.0, 0.0))
        neck.advance(1.0)
        first = len(neck.sync_times)
        t_start = time.perf_counter()
        for k in range(n):
            t0 = time.perf_counter()
            theta = ik.motor_angles(15.0, float(orientation[k]))
            neck.send_setpoint(theta)
            ik_to_frame[k] = time.perf_counter() - t0
            neck.advance(period)
        elapsed = time.perf_counter() - t_start
        syncs = np.array(list(neck.sync_times)[first:])
    finally:
        neck.shutdown()
        bus.shutdown()
        rig.close()
    intervals = np.diff(syncs)
    # A late period restarts the grid (CanNeck), so judge each SYNC against its
    # predecessor's slot: on time when the interval is within 1 ms of the period.
    on_time = float(np.mean(np.abs(intervals - period) <= 1e-3)) if len(intervals) else 0.0
    return {
        "rate_hz": rate_hz,
        "setpoints": n,
        "sustained_rate_hz": n / elapsed,
        "on_time_share": on_time,
        "jitter_p99_ms": float(np.percentile(np.abs(intervals - period), 99) * 1e3),
        "ik_to_frame_p99_ms": float(np.percentile(ik_to_frame, 99) * 1e3),
        "ik_to_frame_median_ms": float(np.median(ik_to_frame) * 1e3),
    }


def _bare_loop(rate_hz: float, seconds: float) -> dict:
    """The machine's floor: the same wall-clock pacing with nothing on the bus."""
    period = 1.0 / rate_hz
    n = int(round(seconds * rate_hz))
    stamps = np.empty(n)
    nxt = time.perf_counter()
    for k in range(n):
        if nxt - time.perf_counter() > 0.001:
            time.sleep(nxt - time.perf_counter() - 0.0005)
        while time.perf_counter() < nxt:
            time.sleep(0)
        stamps[k] = time.perf_counter()
        nxt += period
    d = np.abs(np.diff(stamps) - period)
    return {"on_time_share": float(np.mean(d <= 1e-3)), "jitter_p99_ms": float(np.percentile(d, 99) * 1e3)}


def run(args) -> dict:
    from neckid.necks import get_neck

    geometry = get_neck(args.neck)
    hb = getattr(args, "heartbeat_timeout", 0.05)
    base = _one_run(geometry, args.baseline_rate, args.seconds, hb)
    main = _one_run(geometry, args.rate, args.seconds, hb)
    targets = {"sustained_rate_hz": 100.0, "on_time_share": 0.99, "jitter_p99_ms": 2.0,
               "ik_to_frame_p99_ms": 1.0}
    floor = _bare_loop(args.rate, args.seconds)
    figures = {"baseline": base, "run": main, "machine_floor": floor, "targets": targets,
               "rate_ratio_to_baseline": main["sustained_rate_hz"] / base["sustained_rate_hz"],
               "meets": {
                   "sustained_rate_hz": main["sustained_rate_hz"] >= 0.99 * args.rate and args.rate >= 100.0,
                   "on_time_share": main["on_time_share"] >= targets["on_time_share"],
                   "jitter_p99_ms": main["jitter_p99_ms"] <= targets["jitter_p99_ms"],
                   "ik_to_frame_p99_ms": main["ik_to_frame_p99_ms"] <= targets["ik_to_frame_p99_ms"],
               }}
    if not getattr(args, "json", False):
        print(f"{'':28s}{'baseline':>12s}{'run':>12s}{'target':>10s}")
        print(f"{'SYNC rate asked (Hz)':28s}{base['rate_hz']:12.1f}{main['rate_hz']:12.1f}{100.0:10.1f}")
        print(f"{'sustained rate (Hz)':28s}{base['sustained_rate_hz']:12.1f}{main['sustained_rate_hz']:12.1f}"
              f"{100.0:10.1f}")
        print(f"{'periods on time':28s}{base['on_time_share']:12.1%}{main['on_time_share']:12.1%}{0.99:10.0%}")
        print(f"{'jitter p99 (ms)':28s}{base['jitter_p99_ms']:12.3f}{main['jitter_p99_ms']:12.3f}{2.0:10.1f}")
        print(f"{'IK-to-frame p99 (ms)':28s}{base['ik_to_frame_p99_ms']:12.3f}{main['ik_to_frame_p99_ms']:12.3f}"
              f"{1.0:10.1f}")
        print(f"rate ratio to the {base['rate_hz']:g} Hz baseline: {figures['rate_ratio_to_baseline']:.2f}x")
        print(f"machine floor (the same pacing, no bus) at {args.rate:g} Hz: {floor['on_time_share']:.1%} on time, "
              f"jitter p99 {floor['jitter_p99_ms']:.3f} ms")
    return figures
