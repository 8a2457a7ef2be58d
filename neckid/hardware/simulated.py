"""Simulated iPOS drives: CANopen slaves on python-can's virtual bus, moving the virtual neck.

Each :class:`SimulatedIpos` is a canopen :class:`~canopen.LocalNode` with the
drive's own object dictionary (``ipos.eds``), so the host talks to it exactly as
to a real drive: NMT, SDO, the PDO mapping the host writes at start-up, SYNC,
heartbeat and EMCY. Behind it sits one axis of the virtual neck's drive model,
so there is one motion model and not two (:mod:`neckid.twin`).

Time is lock-step with SYNC by default: every SYNC the drives apply their
synchronous RPDOs (CiA 301 transmission type 1), the neck advances one SYNC
period, then every drive sends its heartbeat when due and its TPDOs. The host
waits for those TPDOs before the next SYNC, so a run is deterministic whatever
the threads do. With ``clock="wall"`` the neck advances by the wall time between
SYNCs instead (for the bus benchmark).

In profile position mode a new set-point moves its axis with the profile velocity
and acceleration the host last wrote (0x6081, 0x6083), as the drive does; the
host scales them per move so that the three axes arrive together.

The CiA 402 state machine is the standard one (CiA 402-2 Figure 4) as the iPOS
implements it, with two simplifications: QUICK STOP ACTIVE stays until the host
disables the voltage (quick stop option code 6: stop, then stay), and a software
position limit (0x607D: a target beyond it, or the motor itself past it after a
SYNC period), like an over-current or a following error, puts the drive in FAULT
(the motor is held, at the nearest position within the limits, then unpowered)
until the host resets it.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import can
import canopen
import numpy as np
from canopen.nmt import NMT_STATES
from canopen.sdo import SdoAbortedError

from neckid.errors import ConfigError, InputError
from neckid.hardware.bus import LockstepBus
from neckid.hardware.config import HardwareConfig
from neckid.hardware.protocol import (
    COB_HEARTBEAT, COB_SYNC, CW_FAULT_RESET, CW_NEW_SET_POINT, EDS_PATH, EMCY_FOLLOWING_ERROR,
    EMCY_OVER_CURRENT, EMCY_SOFT_LIMIT_NEGATIVE, EMCY_SOFT_LIMIT_POSITIVE, ERR_REG_CURRENT,
    ERR_REG_GENERIC, ERR_REG_PROFILE, OBJ, SDO_ABORT_CANNOT_TRANSFER, SW_REMOTE, SW_SET_POINT_ACK,
    SW_TARGET_REACHED, OperationMode, State402, pdo_fields, pdo_value,
)
from neckid.hardware.units import counts_per_rad

__all__ = ["FAULT_KINDS", "FaultInjection", "parse_fault", "TwinAxes", "SimulatedIpos", "VirtualRig"]

#: Faults the virtual bus can inject, ``KIND@SECONDS[:NODE]`` on the command line.
FAULT_KINDS = ("overcurrent", "following-error", "limit", "silent", "sdo-abort", "bus-error",
               "imu-silent")
_NMT_CODE = {name: code for code, name in NMT_STATES.items()}
_WINDOW_COUNTS = 8  # "target reached" window, counts (the twin's own is 2; the host allows a few more)


@dataclass(frozen=True)
class FaultInjection:
    """One fault to inject: its kind (:data:`FAULT_KINDS`), when (s of simulated
    time) and on which drive (its index 1..3 on the neck, not its node id)."""

    kind: str
    at_s: float
    motor: int = 1

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise InputError(f"fault kind {self.kind!r}: expected one of {', '.join(FAULT_KINDS)}")
        if not (math.isfinite(self.at_s) and self.at_s >= 0):
            raise InputError(f"fault time {self.at_s!r} s: must be a finite number >= 0")
        if self.motor not in (1, 2, 3):
            raise InputError(f"fault motor {self.motor!r}: expected 1, 2 or 3")


def parse_fault(text: str) -> FaultInjection:
    """``KIND@SECONDS[:MOTOR]`` (e.g. ``overcurrent@2.5:2``) as a :class:`FaultInjection`."""
    kind, sep, rest = text.partition("@")
    if not sep:
        raise InputError(f"--inject-fault {text!r}: expected KIND@SECONDS[:MOTOR], e.g. overcurrent@2.5:2")
    when, _, motor = rest.partition(":")
    try:
        at = float(when)
        m = int(motor) if motor else 1
    except ValueError:
        raise InputError(f"--inject-fault {text!r}: expected KIND@SECONDS[:MOTOR], e.g. overcurrent@2.5:2") from None
    return FaultInjection(kind, at, m)


class TwinAxes:
    """Today's virtual neck (:class:`neckid.twin.NeckSimulator`) as three single-axis drives.

    The one adapter between the simulated drives and the twin: each axis offers
    ``set_target(rad)``, ``set_profile(rad/s, rad/s^2)``, ``position_rad``, ``velocity_rad_s``, ``current_a``,
    ``encoder_counts``, ``following_error_rad`` and ``reset()``, and the group
    ``advance(duration_s)``; the twin couples the three axes through the neck's
    statics, so it advances them together. A target the twin refuses (a holding
    torque above the drive's current limit) raises :class:`InputError`, which the
    drive reports as an over-current.
    """

    def __init__(self, simulator) -> None:
        self.sim = simulator
        pos, vel, cur = simulator.read_encoders()
        self._targets = np.array(pos, float)
        self._dirty = False
        self._take(pos, vel, cur)
        self.axes = tuple(_TwinAxis(self, i) for i in range(3))

    def _set(self, i: int, rad: float) -> None:
        if self._targets[i] != rad:
            self._targets[i] = rad
            self._dirty = True

    def commit(self) -> None:
        """Hand the three latched targets to the twin (raises InputError if refused)."""
        if self._dirty:
            self._dirty = False
            self.sim.command(self._targets.copy())

    def advance(self, duration_s: float) -> None:
        self.commit()
        self.sim.advance(duration_s)
        self._take(*self.sim.read_encoders())

    def _take(self, pos, vel, cur) -> None:
        # As Python floats (the same numbers): the drives read them a dozen times per SYNC.
        self._read = tuple([float(x) for x in np.asarray(a, float)] for a in (pos, vel, cur))

    def hold(self) -> None:
        """All axes hold where they are (their target becomes their position)."""
        self._targets = np.array([self._within(x) for x in self._read[0]], float)
        self._dirty = True

    def _within(self, rad: float) -> float:
        """A position to hold, within the neck's position limit: a motor a fault found
        past it (the drive's software limit) is held at the limit, the nearest target
        the twin takes (it refuses any other, as every command)."""
        lim = self.sim.neck.geometry.limits.motor_position_max_rad
        return min(max(rad, -lim), lim)


class _TwinAxis:
    def __init__(self, group: TwinAxes, index: int) -> None:
        self._g, self.index = group, index

    def set_target(self, rad: float) -> None:
        self._g._set(self.index, float(rad))

    def set_profile(self, velocity_rad_s: float, acceleration_rad_s2: float) -> None:
        self._g.sim.axes[self.index].set_profile(velocity_rad_s, acceleration_rad_s2)

    def reset(self) -> None:
        self._g._set(self.index, self._g._within(self._g._read[0][self.index]))

    @property
    def target_rad(self) -> float:
        return float(self._g._targets[self.index])

    @property
    def position_rad(self) -> float:
        return self._g._read[0][self.index]

    @property
    def velocity_rad_s(self) -> float:
        return self._g._read[1][self.index]

    @property
    def current_a(self) -> float:
        return self._g._read[2][self.index]

    @property
    def encoder_counts(self) -> int:
        return int(round(self.position_rad * self._g.sim.config.drive.counts_per_rad))

    @property
    def following_error_rad(self) -> float:
        return self.target_rad - self.position_rad


class _SimNetwork(canopen.Network):
    """The drives' side of the bus: a silent drive's frames are dropped here (its
    transmitter is dead; it still hears the bus)."""

    def __init__(self, bus) -> None:
        super().__init__(bus)
        self.muted: set[int] = set()

    def send_message(self, can_id: int, data: bytes, remote: bool = False) -> None:
        if can_id & 0x7F in self.muted and can_id not in (0, COB_SYNC):
            return
        super().send_message(can_id, data, remote)


class SimulatedIpos:
    """One simulated iPOS drive (CANopen slave) driving one axis of the virtual neck."""

    def __init__(self, node_id: int, axis, config: HardwareConfig) -> None:
        self.node = canopen.LocalNode(node_id, EDS_PATH)
        self.axis = axis
        self.config = config
        self._cpr = counts_per_rad(config)
        self.state = "SWITCH ON DISABLED"
        self.set_point_ack = False
        self._prev_cw = 0
        self._heartbeat_ms = 0
        self._next_heartbeat_s = 0.0
        self._abort_next_sdo = False
        self._internal = False
        self.faults: list[tuple[float, int]] = []   # (time, EMCY code) this drive reported
        # Objects the drive reads every SYNC, cached until written (by SDO or internally).
        self._cache: dict[tuple[int, int], int] = {}
        # The actual values (0x6041, 0x6064, 0x606C, 0x6078) are the drive's live state:
        # an SDO read gets them from here, the TPDOs are packed from them.
        self._live = {OBJ["statusword"]: 0, OBJ["position_actual"]: 1, OBJ["velocity_actual"]: 2,
                      OBJ["current_actual"]: 3}
        self._rx: dict[int, tuple] = {}
        self._tx: dict[int, tuple] = {}
        # Heartbeats are produced in simulated time by step(): keep canopen's slave
        # from starting its wall-clock timer when 0x1017 is written or the state changes.
        self.node.nmt.start_heartbeat = self._set_heartbeat
        self.node.nmt.stop_heartbeat = lambda: self._set_heartbeat(0)
        self.node.add_read_callback(self._sdo_hook)
        self.node.add_write_callback(self._sdo_hook_write)

    # -- SDO fault injection --------------------------------------------------------
    def _sdo_hook(self, index, subindex, od):
        if self._abort_next_sdo and not self._internal:
            self._abort_next_sdo = False
            raise SdoAbortedError(SDO_ABORT_CANNOT_TRANSFER)
        if index in self._live:
            return self.actual_values()[self._live[index]]
        return None

    def _sdo_hook_write(self, index, subindex, od, data):
        self._sdo_hook(index, subindex, od)
        self._cache.pop((index, subindex), None)

    def _set_heartbeat(self, ms: int) -> None:
        self._heartbeat_ms = int(ms)

    def _get(self, index: int, subindex: int = 0) -> int:
        value = self._cache.get((index, subindex))
        if value is not None:
            return value
        self._internal = True
        try:
            value = self.node.sdo[index].raw if subindex == 0 else self.node.sdo[index][subindex].raw
        finally:
            self._internal = False
        if index not in self._live:
            self._cache[(index, subindex)] = value
        return value

    def _put(self, index: int, value: int) -> None:
        self._internal = True
        try:
            self.node.sdo[index].raw = value
        finally:
            self._internal = False

    # -- NMT ------------------------------------------------------------------------
    def on_nmt(self, can_id, data, timestamp) -> None:
        """After canopen's slave changed state: entering OPERATIONAL, take the PDO
        mapping the host wrote over SDO (the drive reads its mapping objects then)."""
        if self.node.nmt.state == "OPERATIONAL":
            self._internal = True
            try:
                self.node.rpdo.read()
                self.node.tpdo.read()
            finally:
                self._internal = False
            self._layouts()
            self._heartbeat_ms = int(self._get(OBJ["heartbeat_producer"]))
            self._put(OBJ["modes_display"], int(self._get(OBJ["modes_of_operation"])))

    def _layouts(self) -> None:
        """Where the mapped objects sit in the PDOs the host mapped (read at NMT start):
        the drive then packs and unpacks its PDOs with :mod:`struct` (the byte layout
        canopen's PdoMap gives them, :func:`neckid.hardware.protocol.pdo_fields`), not
        object by object through canopen's maps."""
        self._rx = {no: (self.node.rpdo[no], pdo_fields(self.node.rpdo[no])) for no in (1, 2)}
        self._tx = {}
        for no in (1, 2):
            pdo_map = self.node.tpdo[no]
            at = pdo_fields(pdo_map)
            fields = [(at.get(v.name), self._live.get(v.od.index)) for v in pdo_map.map]
            if fields and all(a is not None and k is not None for a, k in fields):
                self._tx[no] = (pdo_map, [(a[0], a[1], k) for a, k in fields])

    def _rpdo(self, no: int, name: str) -> int:
        """The value of ``name`` in the last RPDO ``no`` received."""
        at = self._rx.get(no)
        if at is None:  # not mapped yet (before NMT start): canopen's map
            return int(self.node.rpdo[no][name].raw)
        return pdo_value(at[0], at[1], name)

    def pack_tpdo(self, no: int, values: tuple) -> bytes:
        """The data of TPDO ``no`` with the actual values (statusword, position, velocity,
        current), laid out as the host mapped it."""
        layout = self._tx.get(no)
        if layout is None:  # a mapping without a fixed byte layout: canopen packs it
            pdo_map = self.node.tpdo[no]
            for var in pdo_map.map:
                var.raw = values[self._live[var.od.index]]
            return bytes(pdo_map.data)
        data = bytearray(len(layout[0].data))
        for byte, fmt, k in layout[1]:
            fmt.pack_into(data, byte, values[k])
        return bytes(data)

    # -- the drive --------------------------------------------------------------------
    def actual_values(self) -> tuple[int, int, int, int]:
        """(statusword, position counts, velocity counts/s, current in thousandths of
        the rated current): 0x6041, 0x6064, 0x606C, 0x6078 now."""
        pos = int(round(self.axis.position_rad * self._cpr))
        vel = int(round(self.axis.velocity_rad_s * self._cpr))
        permille = min(max(round(1000.0 * self.axis.current_a / self.config.rated_current_a), -32768), 32767)
        return self.statusword(), pos, vel, permille

    def statusword(self) -> int:
        sw = State402.SW_MASK[self.state][1] | SW_REMOTE
        if self.set_point_ack:
            sw |= SW_SET_POINT_ACK
        if abs(self.axis.following_error_rad) * self._cpr <= _WINDOW_COUNTS and abs(self.axis.velocity_rad_s) < 1e-3:
            sw |= SW_TARGET_REACHED
        return sw

    def fault(self, t_s: float, code: int, register: int) -> None:
        """Enter FAULT: report the EMCY, hold the motor, drop the power stage."""
        if self.state == "FAULT":
            return
        self.state = "FAULT"
        self.set_point_ack = False
        self.axis.reset()
        self._put(OBJ["error_code"], code)
        self._put(OBJ["error_register"], register)
        self.faults.append((t_s, code))
        self.node.emcy.send(code, register)

    def latch(self, t_s: float) -> None:
        """Apply the synchronous RPDOs received since the last SYNC (state machine,
        set-points): called at every SYNC, before the neck advances."""
        if self.node.nmt.state != "OPERATIONAL":
            return
        cw = int(self._rpdo(1, "Controlword"))
        rising = cw & ~self._prev_cw
        self._prev_cw = cw
        st = self.state
        if st == "FAULT":
            if rising & CW_FAULT_RESET:  # reset only when the host asks, and never re-enable
                self.state = "SWITCH ON DISABLED"
                self._put(OBJ["error_code"], 0)
                self._put(OBJ["error_register"], 0)
                self.node.emcy.reset()
            return
        shutdown = cw & 0x87 == State402.CW_SHUTDOWN
        switch_on = cw & 0x8F == State402.CW_SWITCH_ON
        enable = cw & 0x8F == State402.CW_OPERATION_ENABLED
        disable_voltage = cw & 0x82 == State402.CW_DISABLE_VOLTAGE
        quick_stop = cw & 0x86 == State402.CW_QUICK_STOP
        was_enabled = st == "OPERATION ENABLED"
        if st == "SWITCH ON DISABLED":
            if shutdown:
                self.state = "READY TO SWITCH ON"
        elif st == "READY TO SWITCH ON":
            if switch_on:
                self.state = "SWITCHED ON"
            elif disable_voltage or quick_stop:
                self.state = "SWITCH ON DISABLED"
        elif st == "SWITCHED ON":
            if enable:
                self.state = "OPERATION ENABLED"
            elif shutdown:
                self.state = "READY TO SWITCH ON"
            elif disable_voltage or quick_stop:
                self.state = "SWITCH ON DISABLED"
        elif st == "OPERATION ENABLED":
            if quick_stop:
                self.state = "QUICK STOP ACTIVE"
            elif disable_voltage:
                self.state = "SWITCH ON DISABLED"
            elif shutdown:
                self.state = "READY TO SWITCH ON"
            elif switch_on:
                self.state = "SWITCHED ON"
        elif st == "QUICK STOP ACTIVE":
            if disable_voltage:
                self.state = "SWITCH ON DISABLED"
        if was_enabled and self.state != "OPERATION ENABLED":
            self.axis.reset()  # quick stop / disable: the motor stops where it is
            self.set_point_ack = False
        if self.state != "OPERATION ENABLED":
            return
        mode = int(self._get(OBJ["modes_of_operation"]))
        target = int(self._rpdo(2, "Target position"))
        if mode == OperationMode.PROFILED_POSITION:
            if rising & CW_NEW_SET_POINT:
                if self._within_limits(t_s, target):
                    # The set-point takes the profile the host wrote (0x6081, 0x6083, counts).
                    set_profile = getattr(self.axis, "set_profile", None)
                    if set_profile is not None:
                        set_profile(self._get(OBJ["profile_velocity"]) / self._cpr,
                                    self._get(OBJ["profile_acceleration"]) / self._cpr)
                    self.axis.set_target(target / self._cpr)
                    self.set_point_ack = True
            elif not cw & CW_NEW_SET_POINT:
                self.set_point_ack = False
        elif mode == OperationMode.CYCLIC_SYNCHRONOUS_POSITION:
            if self._within_limits(t_s, target):
                self.axis.set_target(target / self._cpr)
                self.set_point_ack = True

    def _within_limits(self, t_s: float, counts: int) -> bool:
        """``counts`` (a target, or the position actual) within the software position
        limits 0x607D; beyond them the drive faults (EMCY 0xFF06 / 0xFF07)."""
        lo = int(self._get(OBJ["software_limit"], 1))
        hi = int(self._get(OBJ["software_limit"], 2))
        if counts > hi:
            self.fault(t_s, EMCY_SOFT_LIMIT_POSITIVE, ERR_REG_GENERIC | ERR_REG_PROFILE)
            return False
        if counts < lo:
            self.fault(t_s, EMCY_SOFT_LIMIT_NEGATIVE, ERR_REG_GENERIC | ERR_REG_PROFILE)
            return False
        return True

    def check_position(self, t_s: float) -> None:
        """The software position limit on the motor itself, after the neck advanced:
        a powered motor past 0x607D (a position loop that overshoots a target near the
        limit, a motor back-driven by its cable) puts the drive in FAULT, as the
        iPOS's software limits do; it stays there until the host resets it."""
        if self.node.nmt.state == "OPERATIONAL" and self.state in ("OPERATION ENABLED", "QUICK STOP ACTIVE"):
            self._within_limits(t_s, int(round(self.axis.position_rad * self._cpr)))

    def report(self, t_s: float) -> None:
        """After the neck advanced: heartbeat when due, then the TPDOs (last, so
        the host holds every frame of this SYNC once it has them)."""
        nmt = self.node.nmt.state
        if self._heartbeat_ms and t_s + 1e-9 >= self._next_heartbeat_s:
            self.node.network.send_message(COB_HEARTBEAT + self.node.id, bytes([_NMT_CODE[nmt]]))
            self._next_heartbeat_s = t_s + self._heartbeat_ms / 1000.0
        if nmt != "OPERATIONAL":
            return
        values = self.actual_values()
        send = self.node.network.send_message
        for no in (2, 1):
            send(self.node.tpdo[no].cob_id, self.pack_tpdo(no, values))


class VirtualRig:
    """Three simulated iPOS drives on a python-can virtual channel, moving one virtual neck.

    Args:
        simulator: a running virtual neck (:meth:`neckid.twin.VirtualNeck.simulator`).
        channel: the virtual channel name; the host opens its own bus on it.
        config: node ids, SYNC period and encoder of the drives.
        faults: faults to inject (:class:`FaultInjection`), in simulated time.
        clock: ``"sync"`` (lock-step: one SYNC period per SYNC) or ``"wall"``.
        motion: the three axes the drives move; default the virtual neck's
            (:class:`TwinAxes` over ``simulator``). ``simulator`` may then be None
            (no IMU), as in the bus benchmark, which measures the bus alone.
        lockstep: the drives' bus delivers synchronously
            (:class:`neckid.hardware.bus.LockstepBus`): each frame is handled in
            the thread that sent it, so a SYNC is answered before the host's
            ``transmit`` returns; the frames are the same. Only with ``clock="sync"``.

    Use as a context manager, or call :meth:`close`.
    """

    def __init__(self, simulator, channel: str, config: HardwareConfig | None = None,
                 faults: tuple[FaultInjection, ...] | list = (), clock: str = "sync",
                 motion=None, lockstep: bool = False) -> None:
        if clock not in ("sync", "wall"):
            raise InputError(f"clock {clock!r}: expected 'sync' or 'wall'")
        if lockstep and clock != "sync":
            raise InputError("lockstep delivery needs clock='sync' (simulated time)")
        self.config = config or HardwareConfig()
        if motion is None:
            twin_cpr = simulator.config.drive.counts_per_rad
            if abs(twin_cpr - counts_per_rad(self.config)) > 1e-9 * twin_cpr:
                raise ConfigError(
                    f"encoder: the virtual neck's drives count {twin_cpr:.4f} counts/rad, the hardware "
                    f"config {counts_per_rad(self.config):.4f}; give both the neck's encoder")
            motion = TwinAxes(simulator)
        self.motion = motion
        self.simulator = simulator
        self.clock = clock
        self.faults = sorted(faults, key=lambda f: f.at_s)
        self._pending = list(self.faults)
        self.lockstep = bool(lockstep)
        self.bus = LockstepBus(channel) if lockstep else can.Bus(interface="virtual", channel=channel)
        self.network = _SimNetwork(self.bus)
        self.drives = []
        for nid, axis in zip(self.config.node_ids, self.motion.axes):
            drive = SimulatedIpos(nid, axis, self.config)
            self.network.add_node(drive.node)
            self.network.subscribe(0, drive.on_nmt)
            self.drives.append(drive)
        self.network.subscribe(COB_SYNC, self._on_sync)
        self.syncs = 0
        self._time = 0.0
        self._wall = None
        self.imu_frozen = None
        self._lock = threading.Lock()
        if self.lockstep:
            self.bus.attach(self.network.listeners)  # no receiving thread: frames come to us
        else:
            self.network.connect()

    @property
    def time_s(self) -> float:
        """Simulated time since the rig started, s (the SYNC periods it advanced)."""
        return self._time

    def _inject(self, t_s: float) -> None:
        while self._pending and self._pending[0].at_s <= t_s + 1e-9:
            f = self._pending.pop(0)
            d = self.drives[f.motor - 1]
            if f.kind == "overcurrent":
                d.fault(t_s, EMCY_OVER_CURRENT, ERR_REG_GENERIC | ERR_REG_CURRENT)
            elif f.kind == "following-error":
                d.fault(t_s, EMCY_FOLLOWING_ERROR, ERR_REG_GENERIC | ERR_REG_PROFILE)
            elif f.kind == "limit":
                d.fault(t_s, EMCY_SOFT_LIMIT_POSITIVE, ERR_REG_GENERIC | ERR_REG_PROFILE)
            elif f.kind == "silent":
                self.network.muted.add(d.node.id)
            elif f.kind == "sdo-abort":
                d._abort_next_sdo = True
            elif f.kind == "bus-error":
                # A burst of error frames, as a controller reports a disturbed bus.
                for _ in range(16):
                    self.bus.send(can.Message(is_error_frame=True, arbitration_id=0x20000004,
                                              is_extended_id=True, data=bytes(8)))
            elif f.kind == "imu-silent" and self.simulator is not None:
                self.imu_frozen = self.simulator.read_imu()

    def _on_sync(self, can_id, data, timestamp) -> None:
        with self._lock:
            period = self.config.sync_period_s
            if self.clock == "wall":
                now = time.perf_counter()
                period = period if self._wall is None else min(max(now - self._wall, 0.0), 0.1)
                self._wall = now
            t = self.time_s
            self._inject(t)
            for d in self.drives:
                d.latch(t)
            try:
                self.motion.commit()
            except InputError:
                # The twin refuses a target whose holding torque exceeds the current
                # limit: a drive would trip on over-current there.
                for d in self.drives:
                    if d.axis.following_error_rad != 0.0:
                        d.fault(t, EMCY_OVER_CURRENT, ERR_REG_GENERIC | ERR_REG_CURRENT)
                        break
                self.motion.hold()
            self.motion.advance(period)
            self._time += period
            self.syncs += 1
            t = self.time_s
            self._inject(t)
            for d in self.drives:
                d.check_position(t)
            for d in self.drives:
                d.report(t)

    def read_imu(self):
        """The virtual neck's IMU (frozen once an ``imu-silent`` fault was injected)."""
        return self.imu_frozen if self.imu_frozen is not None else self.simulator.read_imu()

    def imu_time_s(self) -> float:
        """The time stamp of the sample :meth:`read_imu` returns, s (for the host's IMU
        watchdog: the virtual neck then solves its statics only when they are read)."""
        if self.imu_frozen is not None:
            return float(self.imu_frozen.t_s)
        stamp = getattr(self.simulator, "imu_time_s", None)
        return float(stamp() if stamp is not None else self.simulator.read_imu().t_s)

    def close(self) -> None:
        self.network.disconnect()

    def __enter__(self) -> "VirtualRig":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
