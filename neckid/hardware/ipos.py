"""A Technosoft iPOS drive seen from the host: CiA 402 over canopen.

:class:`IposDrive` wraps one canopen :class:`~canopen.RemoteNode` loaded with the
drive's EDS (``ipos.eds``). It does what the host of a CiA 402 drive does, and
nothing on its own:

* NMT: pre-operational for the set-up, operational to run, pre-operational again
  to stop (CiA 301 Section 7.2.8);
* set-up by SDO: heartbeat producer time 0x1017, the PDO mapping (RPDO1
  controlword, RPDO2 target position, both applied at SYNC; TPDO1 statusword and
  position actual 0x6064, TPDO2 velocity actual and current actual, both sent at
  every SYNC), the software position limits 0x607D from the neck's limits,
  profile velocity 0x6081 and acceleration 0x6083, the mode 0x6060 (1 profile
  position, 8 cyclic synchronous position);
* the CiA 402 state machine walked explicitly by the caller, one command per
  SYNC: shutdown 0x06, switch on 0x07, enable operation 0x0F; a fault reset
  0x80 only when asked; quick stop 0x02; disable voltage 0x00;
* the heartbeat it receives and the EMCY it consumes are handed to the caller's
  callbacks, stamped with the caller's clock (simulated time in lock-step).

The group's C++ layer (``roboticslab-uc3m/yarp-devices``, ``TechnosoftIpos``)
drives the same objects; this class follows the CiA 402 profile, not that code.
"""

from __future__ import annotations

import threading
from typing import Callable

import canopen
from canopen.emcy import EmcyError

from neckid.hardware.config import HardwareConfig
from neckid.hardware.protocol import (
    COB_HEARTBEAT, COB_RPDO1, COB_RPDO2, COB_TPDO1, COB_TPDO2, EDS_PATH, MODE_OF,
    OBJ, State402, pdo_fields, pdo_value, state_of,
)
from neckid.hardware.units import counts_per_rad, rad_to_counts
from neckid.necks.limits import Limits

__all__ = ["IposDrive"]

#: Transmission type "synchronous, every SYNC" (CiA 301 Table 71).
_SYNCHRONOUS = 1


class IposDrive:
    """One iPOS drive on the host's canopen network.

    Args:
        network: the host's :class:`canopen.Network` (connected).
        node_id: the drive's CANopen node id.
        config: the neck's hardware config (encoder, heartbeat, timeouts).
        limits: the neck's limits; 0x607D is written from ``motor_position_max_rad``.
        on_event: called (from the network's thread) as ``on_event(kind, drive, detail)``
            for ``"emcy"`` (an :class:`~canopen.emcy.EmcyError`), ``"heartbeat"``
            (the NMT state byte) and ``"tpdo"`` (the map number).
    """

    def __init__(self, network: canopen.Network, node_id: int, config: HardwareConfig,
                 limits: Limits, on_event: Callable[[str, "IposDrive", object], None]) -> None:
        self.network = network
        self.config = config
        self.limits = limits
        self.node = network.add_node(node_id, EDS_PATH)
        self.node.sdo.RESPONSE_TIMEOUT = config.sdo_timeout_s
        self.node_id = node_id
        self._cpr = counts_per_rad(config)
        self._on_event = on_event
        self._lock = threading.Lock()
        self.controlword = State402.CW_DISABLE_VOLTAGE
        self.statusword = 0
        self.position_counts = 0
        self.velocity_counts_s = 0
        self.current_permille = 0
        self.received = {1: 0, 2: 0}
        self._tpdo_fields: dict[int, dict] = {1: {}, 2: {}}  # see _map_pdos
        self.node.emcy.add_callback(self._emcy)
        network.subscribe(COB_HEARTBEAT + node_id, self._heartbeat)

    def __repr__(self) -> str:
        return f"IposDrive(node {self.node_id}, {self.state})"

    # -- callbacks (network thread) -----------------------------------------------------
    def _emcy(self, err: EmcyError) -> None:
        if err.code & 0xFF00:  # 0x00xx is "error reset / no error"
            self._on_event("emcy", self, err)

    def _heartbeat(self, can_id, data, timestamp) -> None:
        if data:
            self._on_event("heartbeat", self, data[0])

    def _tpdo1(self, pdo_map) -> None:
        at = self._tpdo_fields[1]
        with self._lock:
            self.statusword = int(pdo_value(pdo_map, at, "Statusword"))
            self.position_counts = int(pdo_value(pdo_map, at, "Position actual value"))
            self.received[1] += 1
        self._on_event("tpdo", self, 1)

    def _tpdo2(self, pdo_map) -> None:
        at = self._tpdo_fields[2]
        with self._lock:
            self.velocity_counts_s = int(pdo_value(pdo_map, at, "Velocity actual value"))
            self.current_permille = int(pdo_value(pdo_map, at, "Current actual value"))
            self.received[2] += 1
        self._on_event("tpdo", self, 2)

    # -- state -------------------------------------------------------------------------
    @property
    def state(self) -> str:
        """The CiA 402 state the last statusword showed."""
        return state_of(self.statusword)

    @property
    def position_rad(self) -> float:
        return self.position_counts / self._cpr

    @property
    def velocity_rad_s(self) -> float:
        return self.velocity_counts_s / self._cpr

    @property
    def current_a(self) -> float:
        return self.current_permille * self.config.rated_current_a / 1000.0

    # -- NMT ---------------------------------------------------------------------------
    def nmt(self, state: str) -> None:
        """Send an NMT command: ``"PRE-OPERATIONAL"``, ``"OPERATIONAL"`` or ``"STOPPED"``."""
        self.node.nmt.state = state

    # -- set-up (SDO; raises canopen's SdoAbortedError / SdoCommunicationError) ----------
    def configure(self, mode: str) -> None:
        """Write the drive's set-up by SDO (the drive must be PRE-OPERATIONAL)."""
        sdo = self.node.sdo
        cfg = self.config
        sdo[OBJ["heartbeat_producer"]].raw = cfg.heartbeat_producer_ms
        lim = int(rad_to_counts(self.limits.motor_position_max_rad, cfg))
        sdo[OBJ["software_limit"]][1].raw = -lim
        sdo[OBJ["software_limit"]][2].raw = lim
        sdo[OBJ["rated_current"]].raw = int(round(cfg.rated_current_a * 1000.0))
        self.set_profile(cfg.profile_velocity_rad_s, cfg.profile_acceleration_rad_s2)
        sdo[OBJ["modes_of_operation"]].raw = MODE_OF[mode]
        self._map_pdos()

    def set_profile(self, velocity_rad_s: float, acceleration_rad_s2: float) -> None:
        """Profile velocity 0x6081 (counts/s) and acceleration 0x6083 (counts/s^2), by SDO."""
        self.node.sdo[OBJ["profile_velocity"]].raw = max(1, int(round(velocity_rad_s * self._cpr)))
        self.node.sdo[OBJ["profile_acceleration"]].raw = max(1, int(round(acceleration_rad_s2 * self._cpr)))

    def read_error_register(self) -> int:
        """The error register 0x1001, by SDO."""
        return int(self.node.sdo[OBJ["error_register"]].raw)

    def _map_pdos(self) -> None:
        """The PDO mapping, written by SDO with canopen's PDO service."""
        nid = self.node_id
        layout = (
            (self.node.rpdo[1], COB_RPDO1, ("Controlword",)),
            (self.node.rpdo[2], COB_RPDO2, ("Target position",)),
            (self.node.tpdo[1], COB_TPDO1, ("Statusword", "Position actual value")),
            (self.node.tpdo[2], COB_TPDO2, ("Velocity actual value", "Current actual value")),
        )
        for pdo_map, base, names in layout:
            pdo_map.clear()
            for name in names:
                pdo_map.add_variable(name)
            pdo_map.cob_id = base + nid
            pdo_map.trans_type = _SYNCHRONOUS
            pdo_map.enabled = True
            pdo_map.save()
        # The TPDOs are decoded by the byte layout just mapped (as canopen decodes
        # them, without its objects per read: two TPDOs per drive every SYNC period).
        self._tpdo_fields = {no: pdo_fields(self.node.tpdo[no]) for no in (1, 2)}
        self.node.tpdo[1].add_callback(self._tpdo1)
        self.node.tpdo[2].add_callback(self._tpdo2)

    # -- cyclic ----------------------------------------------------------------------------
    def send_controlword(self, cw: int) -> None:
        """RPDO1: the controlword, applied by the drive at the next SYNC."""
        self.controlword = int(cw)
        pdo_map = self.node.rpdo[1]
        pdo_map["Controlword"].raw = self.controlword
        pdo_map.transmit()

    def send_target_counts(self, counts: int) -> None:
        """RPDO2: the target position (counts), applied by the drive at the next SYNC.

        Callers validate the target first (:mod:`neckid.hardware.neck`); the drive
        checks it once more against its software limits 0x607D.
        """
        pdo_map = self.node.rpdo[2]
        pdo_map["Target position"].raw = int(counts)
        pdo_map.transmit()
