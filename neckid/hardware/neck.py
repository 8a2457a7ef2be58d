"""The neck on a CAN bus: three iPOS drives and an IMU as a :class:`neckid.plant.Plant`.

:class:`CanNeck` is what the recorder (:func:`neckid.logs.session.record_run`)
and the IK drive, exactly as they drive the virtual neck, so recording data and
deploying a model are one code path. The host runs the bus in SYNC periods
(``HardwareConfig.sync_period_s``): in each it sends the drives' RPDOs, then the
SYNC, then waits for the three drives' TPDOs. Time is the SYNC count times the
period (lock-step): the same run gives the same frames.

Modes (CiA 402):

* ``pp`` profile position: a new target goes out in RPDO2, then the controlword's
  new-set-point bit 4 rises and stays up until the drive acknowledges it with
  statusword bit 12. The three moves are synchronised: each drive's profile
  velocity and acceleration (0x6081, 0x6083, by SDO) are scaled by its share of
  the largest move, so the three arrive together.
* ``csp`` cyclic synchronous position: every SYNC carries one set-point per drive
  on a common trapezoidal profile from the last target to the new one (all three
  at the same progress), at most the profile velocity.

Safety. Every set-point passes, before it is sent: finite and within the neck's
limits (:func:`neckid.necks.limits.validate_motor_angles`) and, streamed, the
rate limit ``geometry.limits.motor_velocity_max_rad_s`` times the SYNC period.
The poses were checked by the IK (workspace) and, strict, by its training
domain. A pp move taken while a drive still moves keeps that drive's full
acceleration, so no drive brakes past its last target (see
:meth:`CanNeck._pp_acceleration`). A motor past its position limit anyway (a
position loop overshooting a target near it) is a fault of its own: the drive's
software limit (0x607D) trips it, and the host names the motor, the position and
the limit. Any fault (an EMCY, a lost heartbeat, missing TPDOs, an SDO abort or
timeout, bus error frames, a silent IMU, a refused target, a motor past its
limit) quick-stops all
three drives in the next SYNC period, disables them, puts them in NMT
PRE-OPERATIONAL, and raises :class:`HardwareFault`; no set-point follows it.
Leaving the ``with`` block (Ctrl-C included) shuts down the same way.
"""

from __future__ import annotations

import math
import threading
import time
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable

import can
import canopen
import numpy as np
from canopen.sdo import SdoAbortedError, SdoCommunicationError

from neckid.errors import InputError, NeckidError
from neckid.hardware.config import HardwareConfig
from neckid.hardware.ipos import IposDrive
from neckid.hardware.protocol import (
    CW_FAULT_RESET, CW_NEW_SET_POINT, EMCY_TEXT, SW_SET_POINT_ACK, SW_TARGET_REACHED, State402,
)
from neckid.hardware.units import counts_per_rad, rad_to_counts
from neckid.necks.limits import validate_motor_angles

__all__ = ["CanNeck", "Fault", "HardwareFault", "BUS_ERROR_LIMIT"]

#: Error frames in one SYNC period that make the bus faulty (a controller goes
#: error-passive after 128 errors; a burst of 8 in 10 ms is far from a healthy bus).
BUS_ERROR_LIMIT = 8
_ENABLE_CYCLES = 20   # SYNC periods a state transition may take before it is a fault


@dataclass(frozen=True)
class Fault:
    """A fault the host saw: its kind, the drive (node id, or None), when (s, the
    neck's clock) and what."""

    kind: str
    node_id: int | None
    t_s: float
    detail: str

    def __str__(self) -> str:
        where = f"node {self.node_id}" if self.node_id is not None else "bus"
        return f"{self.kind} on {where} at {self.t_s:.3f} s: {self.detail}"


class HardwareFault(NeckidError):
    """The neck stopped on a fault (all three drives quick-stopped and disabled)."""

    def __init__(self, faults: list[Fault]) -> None:
        self.faults = list(faults)
        super().__init__("neck stopped on a fault: " + "; ".join(str(f) for f in self.faults))

    def __reduce__(self):
        # An exception is pickled as (type, args); args here is the message, which
        # __init__ does not take. Rebuild from the faults, so a fault raised in a
        # worker process (the demo's evaluation pool) arrives whole.
        return (type(self), (self.faults,))


class _ErrorFrames(can.Listener):
    """Counts the bus's error frames (canopen ignores them)."""

    def __init__(self) -> None:
        self.count = 0

    def on_message_received(self, msg: can.Message) -> None:
        if msg.is_error_frame:
            self.count += 1


class CanNeck:
    """The neck's three drives on ``bus`` and an IMU, as a plant.

    Args:
        geometry: the neck (its ``limits`` bound every target).
        bus: a python-can bus (``can.Bus(interface="virtual", ...)``,
            ``socketcan``, ``pcan`` ...); the caller owns it.
        imu: an IMU source: an object whose ``read_imu()`` returns the latest
            sample (``t_s`` in the neck's clock, ``quaternion_xyzw``), e.g. the
            virtual neck's (:class:`neckid.hardware.simulated.VirtualRig`). The
            watchdog checks that sample's age every SYNC period; a source with an
            ``imu_time_s()`` (that sample's ``t_s``, without reading the sample)
            is asked that instead, which spares a simulated IMU its work.
        config: node ids, encoder, timing (:class:`HardwareConfig`).
        mode: ``"pp"`` or ``"csp"``.
        ik: the IK whose targets the neck follows in :meth:`move_to`.
        strict_domain: refuse poses outside the IK's training domain.
        fault_reset: reset a drive found in FAULT at start-up (never otherwise).
        clock: ``"wall"`` (default): one SYNC per period on the wall clock, as real
            drives need; ``"sync"``: lock-step, the next SYNC as soon as the TPDOs
            of the last are in (simulated drives only: their time is the SYNC count).

    Use as a context manager: entering starts and enables the drives, leaving
    shuts them down.
    """

    def __init__(self, geometry, bus: can.BusABC, imu, *, config: HardwareConfig | None = None,
                 mode: str = "pp", ik=None, strict_domain: bool = True,
                 fault_reset: bool = False, clock: str = "wall",
                 on_cycle: Callable[["CanNeck"], None] | None = None) -> None:
        if mode not in ("pp", "csp"):
            raise InputError(f"mode {mode!r}: expected 'pp' or 'csp'")
        if clock not in ("wall", "sync"):
            raise InputError(f"clock {clock!r}: expected 'wall' or 'sync'")
        self.clock = clock
        self.geometry = geometry
        self.limits = geometry.limits
        self.config = config or HardwareConfig()
        vmax = self.limits.motor_velocity_max_rad_s
        if self.config.profile_velocity_rad_s > vmax:
            raise InputError(f"profile velocity {self.config.profile_velocity_rad_s} rad/s: above the "
                             f"neck's velocity limit of {vmax} rad/s")
        self.mode = mode
        self.ik = ik
        self.strict_domain = strict_domain
        self.fault_reset = fault_reset
        self.imu = imu
        self.on_cycle = on_cycle
        self.bus = bus
        self.network = canopen.Network(bus)
        self._errors = _ErrorFrames()
        self.network.listeners.append(self._errors)
        self._cond = threading.Condition()
        self._faults: list[Fault] = []
        self._last_heartbeat: dict[int, float] = {}
        self._missed = {nid: 0 for nid in self.config.node_ids}
        self.drives = [IposDrive(self.network, nid, self.config, self.limits, self._event)
                       for nid in self.config.node_ids]
        self.cycles = 0
        self._cpr = counts_per_rad(self.config)
        # The drives' software position limit 0x607D, counts (as IposDrive.configure writes it).
        self._limit_counts = int(rad_to_counts(self.limits.motor_position_max_rad, self.config))
        self._setpoint = np.zeros(3)          # last set-point sent (rad)
        self._goal = np.zeros(3)              # csp: where the stream is heading
        self._stream_v = 0.0                  # csp: progress speed along the move (rad/s of the lead axis)
        self._pp_pending: np.ndarray | None = None
        self._pp_phase = 0
        self._started = False
        self._stopped = False
        self._not_waiting: set[int] = set()
        self._errors_seen = 0
        self._t_started = 0.0
        self._imu_offset = 0.0
        self.setpoints_sent = 0
        self.stop_reason: list[Fault] = []
        # Wall-clock instants of the SYNCs sent, and the time to hand the three
        # set-points to the bus (for the bus benchmark; bounded).
        self.sync_times = deque(maxlen=100_000)
        self.send_s = deque(maxlen=100_000)
        self._next_sync: float | None = None

    # -- events from the network thread ------------------------------------------------
    def _event(self, kind: str, drive: IposDrive, detail: Any) -> None:
        with self._cond:
            if kind == "emcy":
                text = EMCY_TEXT.get(detail.code, "emergency")
                self._faults.append(Fault("emcy", drive.node_id, self.time_s,
                                          f"EMCY 0x{detail.code:04X} ({text}), error register 0x{detail.register:02X}"))
            elif kind == "heartbeat":
                self._last_heartbeat[drive.node_id] = self.time_s
            self._cond.notify_all()

    # -- Plant --------------------------------------------------------------------------
    @property
    def time_s(self) -> float:
        """The neck's clock: SYNC periods since the start, s."""
        return self.cycles * self.config.sync_period_s

    def read_encoders(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position rad, velocity rad/s, current A) of the three drives, from the last TPDOs."""
        return (np.array([d.position_rad for d in self.drives]),
                np.array([d.velocity_rad_s for d in self.drives]),
                np.array([d.current_a for d in self.drives]))

    def read_imu(self):
        """The IMU source's latest sample."""
        if self.imu is None:
            raise InputError("this neck was built without an IMU source (imu=None)")
        return self.imu.read_imu()

    def command(self, motor_targets_rad) -> None:
        """New motor targets (rad, (3,)): validated, then sent over the next SYNC periods.

        Raises:
            InputError: a target that is not finite or beyond the neck's limits;
                the drives are quick-stopped first (a bad IK output is a fault).
            HardwareFault: an SDO abort or timeout while setting up the move.
        """
        self._check_running()
        try:
            th = validate_motor_angles(motor_targets_rad, self.limits)
            if th.shape[0] != 1:
                raise InputError(f"motor targets: expected 3 numbers, got shape {np.shape(motor_targets_rad)}")
        except InputError as exc:
            self._fault(Fault("target", None, self.time_s, str(exc)))
            raise
        target = th[0]
        start = self._setpoint.copy() if self.mode == "csp" else np.array(self.read_encoders()[0])
        delta = np.abs(target - start)
        lead = float(delta.max())
        # Synchronised arrival (pp): each drive's profile scaled by its share of the move.
        share = delta / lead if lead > 0 else np.ones(3)
        for d, sh in zip(self.drives, share):
            try:
                if self.mode == "pp":
                    d.set_profile(max(sh, 1e-3) * self.config.profile_velocity_rad_s,
                                  self._pp_acceleration(d, sh))
                else:  # csp: a health check per move, the error register must be clear
                    reg = d.read_error_register()
                    if reg:
                        self._fault(Fault("error-register", d.node_id, self.time_s, f"0x1001 = 0x{reg:02X}"))
            except (SdoAbortedError, SdoCommunicationError) as exc:
                kind = "sdo-abort" if isinstance(exc, SdoAbortedError) else "sdo-timeout"
                self._fault(Fault(kind, d.node_id, self.time_s, str(exc)))
        self._raise_if_faulted()
        if self.mode == "pp":
            self._pp_pending = target.copy()
            self._pp_phase = 0
        else:
            self._goal = target.copy()

    def _pp_acceleration(self, drive: IposDrive, share: float) -> float:
        """The profile acceleration (0x6083) of ``drive``'s next pp move, rad/s^2.

        From rest (statusword "target reached"), its share of the move, as the
        velocity, so the three arrive together. A drive still moving keeps the full
        acceleration: the drive brakes with 0x6083 too, so a lower one on a new
        set-point taken in motion (the outer loop's corrections) stretches its
        stopping distance, v^2 / (2 a), past the target: at 10 rad/s and the 5 %
        share of a small correction, 3 rad/s^2 stops after 17 rad, far beyond the
        position limit. With an acceleration never lowered while it moves, the
        drive stops no later than its last target would have had it (within the
        limits, as every target), and then turns to the new one.
        """
        full = self.config.profile_acceleration_rad_s2
        if drive.statusword & SW_TARGET_REACHED:
            return max(share, 1e-3) * full
        return full

    def advance(self, duration_s: float) -> None:
        """Run the bus for ``duration_s`` (whole SYNC periods)."""
        if not (isinstance(duration_s, (int, float)) and math.isfinite(duration_s) and duration_s >= 0):
            raise InputError(f"duration_s={duration_s!r}: must be a finite number >= 0")
        self._check_running()
        for _ in range(int(round(duration_s / self.config.sync_period_s))):
            self._cycle()

    # -- high level -----------------------------------------------------------------------
    def move_to(self, pose, timeout_s: float = 10.0) -> np.ndarray:
        """Move to ``pose`` = (inclination_deg, orientation_deg[, payload_kg]) through the IK,
        and wait until the three drives report "target reached". Returns the targets (rad)."""
        if self.ik is None:
            raise InputError("move_to: this neck was built without an IK")
        inc, ori, *rest = pose
        payload = rest[0] if rest else None
        check = getattr(self.ik, "check_domain", None)
        if check is not None:
            check(inc, ori, payload, strict=self.strict_domain)
        target = np.asarray(self.ik.motor_angles(inc, ori, payload), float).reshape(3)
        self.command(target)
        for _ in range(int(round(timeout_s / self.config.sync_period_s))):
            self._cycle()
            if self._reached(target):
                return target
        raise InputError(f"move_to {tuple(pose)}: target not reached within {timeout_s} s")

    def follow(self, trajectory) -> np.ndarray:
        """Follow a trajectory (a :class:`neckid.trajectories.Trajectory`) through the IK:
        every pose's targets are computed and validated before the first moves, then
        each is commanded and held for its dwell. Returns the motor angles (rad,
        (n, 3)) measured at the end of each dwell. To record the run as well, hand
        the neck to :func:`neckid.logs.session.record_run` (``neckid deploy`` does).
        """
        if self.ik is None:
            raise InputError("follow: this neck was built without an IK")
        traj = trajectory
        check = getattr(self.ik, "check_domain", None)
        if check is not None:
            check(traj.inclination_deg, traj.orientation_deg, traj.payload_kg, strict=self.strict_domain)
        targets = np.asarray(self.ik.motor_angles(traj.inclination_deg, traj.orientation_deg,
                                                  traj.payload_kg), float).reshape(-1, 3)
        reached = np.empty_like(targets)
        for k, target in enumerate(targets):
            self.command(target)
            self.advance(float(traj.dwell_s[k]))
            reached[k] = self.read_encoders()[0]
        return reached

    def _reached(self, target: np.ndarray) -> bool:
        if self.mode == "pp" and self._pp_pending is not None:
            return False
        if self.mode == "csp" and not np.array_equal(self._setpoint, self._goal):
            return False
        pos = self.read_encoders()[0]
        return bool(all(d.statusword & SW_TARGET_REACHED for d in self.drives)
                    and np.abs(pos - target).max() <= 8 / self._cpr)

    # -- the SYNC cycle ------------------------------------------------------------------------
    def _check_running(self) -> None:
        if not self._started or self._stopped:
            raise InputError("the neck is not running (use it inside 'with CanNeck(...)')")

    def _send_setpoint(self, theta: np.ndarray) -> None:
        """Validate and send one set-point (rad, (3,)): finite, within the limits and,
        streamed (csp), within the rate limit of the last one. Nothing is sent otherwise."""
        th = validate_motor_angles(theta, self.limits)[0]
        if self.mode == "csp":
            step = np.abs(th - self._setpoint)
            vmax = self.limits.motor_velocity_max_rad_s
            allowed = vmax * self.config.sync_period_s * (1 + 1e-9)
            if (step > allowed).any():
                j = int(np.argmax(step))
                raise InputError(
                    f"motor {j + 1} set-point {float(th[j])} rad: a step of {float(step[j])} rad in one "
                    f"SYNC period ({self.config.sync_period_s} s) exceeds the rate limit of {vmax} rad/s")
        counts = rad_to_counts(th, self.config)
        t0 = time.perf_counter()
        for d, c in zip(self.drives, counts):
            d.send_target_counts(int(c))
        self.send_s.append(time.perf_counter() - t0)
        self._setpoint = th.copy()
        self.setpoints_sent += 1

    def send_setpoint(self, theta) -> None:
        """Stream one csp set-point (rad, (3,)) now, for the next SYNC: for callers that
        run their own interpolation (a controller). Validated like every set-point;
        a refused one is a fault (the drives are quick-stopped)."""
        self._check_running()
        if self.mode != "csp":
            raise InputError("send_setpoint: only in csp mode (pp moves go through command())")
        try:
            self._send_setpoint(np.asarray(theta, float))
        except InputError as exc:
            self._fault(Fault("target", None, self.time_s, str(exc)))
            raise
        self._goal = self._setpoint.copy()

    def _stream(self) -> None:
        """csp: the next set-point of the common trapezoidal profile towards the goal."""
        if np.array_equal(self._setpoint, self._goal):
            return
        T = self.config.sync_period_s
        v_max, a = self.config.profile_velocity_rad_s, self.config.profile_acceleration_rad_s2
        rem_vec = self._goal - self._setpoint
        rem = float(np.abs(rem_vec).max())
        v = min(v_max, self._stream_v + a * T, math.sqrt(2.0 * a * rem))
        step = v * T
        if step >= rem:
            nxt, v = self._goal.copy(), 0.0
        else:
            nxt = self._setpoint + rem_vec * (step / rem)
        self._stream_v = v
        self._send_setpoint(nxt)

    def _pp_step(self) -> None:
        """pp: target, then the rising bit 4, held until the drives acknowledge (bit 12)."""
        enabled = State402.CW_OPERATION_ENABLED
        if self._pp_pending is None:
            return
        if self._pp_phase == 0:
            self._send_setpoint(self._pp_pending)
            for d in self.drives:
                d.send_controlword(enabled)
            self._pp_phase = 1
        elif self._pp_phase == 1:
            for d in self.drives:
                d.send_controlword(enabled | CW_NEW_SET_POINT)
            self._pp_phase = 2
        elif all(d.statusword & SW_SET_POINT_ACK for d in self.drives):
            for d in self.drives:
                d.send_controlword(enabled)
            self._pp_pending = None
        else:
            self._pp_phase += 1
            if self._pp_phase > 2 + _ENABLE_CYCLES:
                late = [d.node_id for d in self.drives if not d.statusword & SW_SET_POINT_ACK]
                self._faults.append(Fault("set-point", late[0], self.time_s,
                                          f"set-point not acknowledged (statusword bit 12) in "
                                          f"{_ENABLE_CYCLES} SYNC periods"))

    def _sync(self) -> None:
        """Send the SYNC and wait for the three drives' TPDOs (lock-step)."""
        before = [(d, d.received[1], d.received[2]) for d in self.drives]  # TPDO counts so far
        if self.clock == "wall":
            now = time.perf_counter()
            if self._next_sync is None or now - self._next_sync > self.config.sync_period_s:
                self._next_sync = now  # first SYNC, or late by a whole period: restart the grid
            if self._next_sync - now > 0.001:
                time.sleep(self._next_sync - now - 0.0005)
            while time.perf_counter() < self._next_sync:
                time.sleep(0)  # the last half millisecond: sleep() alone is too coarse
            self._next_sync += self.config.sync_period_s
        # The clock ticks before the SYNC goes out: the frames that answer it (heartbeats,
        # EMCY) are stamped with its instant, whether they arrive during transmit()
        # (a lock-step bus) or after it (a receiving thread).
        self.cycles += 1
        self.network.sync.transmit()
        self.sync_times.append(time.perf_counter())
        wait = self.config.pdo_timeout_s
        if self.clock == "wall":
            # Late TPDOs delay the next SYNC (the period grid restarts) rather than stop
            # the neck, up to the heartbeat timeout, so a lost drive is still caught in time.
            wait = min(wait, self.config.heartbeat_timeout_s)
        deadline = time.perf_counter() + wait
        with self._cond:
            while True:
                waiting = [d for d, n1, n2 in before
                           if d.node_id not in self._not_waiting
                           and not (d.received[1] > n1 and d.received[2] > n2)]
                left = deadline - time.perf_counter()
                if not waiting or left <= 0:
                    break
                self._cond.wait(left)
        self.network.check()  # an exception in a network-thread callback surfaces here
        for d, n1, n2 in before:
            got = d.received[1] > n1 and d.received[2] > n2
            self._missed[d.node_id] = 0 if got else self._missed[d.node_id] + 1
            if not got:
                self._not_waiting.add(d.node_id)
            else:
                self._not_waiting.discard(d.node_id)

    def _watch(self) -> None:
        """The checks after every SYNC: heartbeats, TPDOs, error frames, IMU."""
        t = self.time_s
        cfg = self.config
        for d in self.drives:
            last = self._last_heartbeat.get(d.node_id, self._t_started)
            if t - last > cfg.heartbeat_timeout_s:
                self._faults.append(Fault("heartbeat", d.node_id, t,
                                          f"no heartbeat for {t - last:.3f} s (timeout {cfg.heartbeat_timeout_s} s)"))
            if self._missed[d.node_id] >= cfg.missed_pdo_limit:
                self._faults.append(Fault("silent", d.node_id, t,
                                          f"no TPDO in {self._missed[d.node_id]} SYNC periods"))
        if self._errors.count - self._errors_seen >= BUS_ERROR_LIMIT:
            self._faults.append(Fault("bus-error", None, t,
                                      f"{self._errors.count - self._errors_seen} error frames in one SYNC period"))
        self._errors_seen = self._errors.count
        lim = self.limits.motor_position_max_rad
        for i, d in enumerate(self.drives):
            # The drive faults on its own software limit (0x607D, in counts); the host
            # names the motor, its position and the limit (an EMCY carries neither).
            if abs(d.position_counts) > self._limit_counts:
                self._faults.append(Fault("position-limit", d.node_id, t,
                                          f"motor {i + 1} at {d.position_rad:.4f} rad: past the neck's "
                                          f"position limit of +-{lim} rad"))
        if self.imu is not None:
            age = t + self._imu_offset - self._imu_time_s()
            if age > cfg.imu_timeout_s:
                self._faults.append(Fault("imu", None, t, f"IMU silent for {age:.3f} s (timeout {cfg.imu_timeout_s} s)"))

    def _imu_time_s(self) -> float:
        """The time stamp of the IMU's latest sample (its own clock), s."""
        stamp = getattr(self.imu, "imu_time_s", None)
        return float(stamp() if stamp is not None else self.imu.read_imu().t_s)

    def _cycle(self) -> None:
        self._raise_if_faulted()
        if self.mode == "csp":
            self._stream()
        else:
            self._pp_step()
        self._sync()
        self._watch()
        if self.on_cycle is not None:
            self.on_cycle(self)
        self._raise_if_faulted()

    def _raise_if_faulted(self) -> None:
        with self._cond:
            faults = list(self._faults)
        if faults:
            self._fault(None)

    def _fault(self, fault: Fault | None) -> None:
        """Stop everything on a fault and raise :class:`HardwareFault`."""
        with self._cond:
            if fault is not None:
                self._faults.append(fault)
            faults = list(self._faults)
        if not self.stop_reason:
            self.stop_reason = faults
            self.shutdown()
        if fault is not None and fault.kind == "target":
            return  # the caller re-raises the InputError that names the target
        raise HardwareFault(self.stop_reason)

    # -- start and stop ------------------------------------------------------------------------
    def _walk(self, cw: int, want: str, then: Callable[[], None] | None = None) -> None:
        """Send one state command (and ``then`` in the same SYNC period) and wait, SYNC
        period by period, until every drive shows ``want``."""
        for d in self.drives:
            d.send_controlword(cw)
        if then is not None:
            then()
        for _ in range(_ENABLE_CYCLES):
            self._sync()
            if all(d.state == want for d in self.drives):
                return
            if any(d.state == "FAULT" for d in self.drives):
                break
        states = ", ".join(f"node {d.node_id}: {d.state}" for d in self.drives)
        raise HardwareFault([Fault("state-machine", None, self.time_s,
                                   f"controlword 0x{cw:02X} did not reach {want} ({states})")])

    def start(self) -> None:
        """NMT pre-operational, the set-up by SDO, NMT start, then the explicit CiA 402
        walk: shutdown, switch on, enable operation."""
        self.network.connect()
        try:
            for d in self.drives:
                d.nmt("PRE-OPERATIONAL")
            for d in self.drives:
                d.configure(self.mode)
            for d in self.drives:
                d.nmt("OPERATIONAL")
            self._sync()
            self._imu_offset = 0.0
            if self.imu is not None:
                # The IMU's clock against the neck's: its newest sample is at most one
                # IMU period old now.
                self._imu_offset = self._imu_time_s() - self.time_s
            faulted = [d for d in self.drives if d.state == "FAULT"]
            if faulted:
                if not self.fault_reset:
                    raise HardwareFault([Fault("start", d.node_id, self.time_s,
                                               "drive in FAULT; reset it only deliberately (fault_reset=True)")
                                         for d in faulted])
                for d in faulted:
                    d.send_controlword(0)
                self._sync()
                self._walk(CW_FAULT_RESET, "SWITCH ON DISABLED")  # bit 7 rises: fault reset
            self._walk(State402.CW_SHUTDOWN, "READY TO SWITCH ON")
            self._walk(State402.CW_SWITCH_ON, "SWITCHED ON")
            # The first target is where the motors are, sent with the enable command
            # (both apply at the same SYNC), so enabling moves nothing.
            self._setpoint = np.array(self.read_encoders()[0])
            self._goal = self._setpoint.copy()
            self._walk(State402.CW_OPERATION_ENABLED, "OPERATION ENABLED",
                       then=lambda: self._send_setpoint(self._setpoint))
            self.setpoints_sent = 0
            self._t_started = self.time_s
            for d in self.drives:
                self._last_heartbeat.setdefault(d.node_id, self.time_s)
        except (SdoAbortedError, SdoCommunicationError) as exc:
            self._started = True
            self.stop_reason = [Fault("sdo", None, self.time_s, f"set-up failed: {exc}")]
            self.shutdown()
            raise HardwareFault(self.stop_reason) from None
        except BaseException:
            self._started = True
            self.shutdown()
            raise
        self._started = True

    def shutdown(self) -> None:
        """Quick stop, disable voltage, NMT pre-operational (each drive), once."""
        if self._stopped:
            return
        self._stopped = True
        try:
            for cw in (State402.CW_QUICK_STOP, State402.CW_DISABLE_VOLTAGE):
                for d in self.drives:
                    d.send_controlword(cw)
                self._sync()
            for d in self.drives:
                d.nmt("PRE-OPERATIONAL")
        finally:
            # The bus belongs to the caller: stop listening, leave it open.
            if self.network.notifier is not None:
                self.network.notifier.stop(self.network.NOTIFIER_SHUTDOWN_TIMEOUT)
                self.network.notifier = None

    def __enter__(self) -> "CanNeck":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.shutdown()
