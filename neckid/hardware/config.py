"""The hardware layer's configuration: one frozen dataclass per neck on a bus.

The values a real neck needs beyond its geometry (encoder resolution, node ids,
the bus timing) live here, validated where they are built by the project's one
config schema (:func:`neckid.configio.schema`: strict numbers, unknown keys
refused, one-line errors naming the key, the value and the rule); the position
and velocity limits are not repeated: they are the neck's own
(:class:`neckid.necks.limits.Limits`, key ``limits`` of the neck's YAML).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Annotated, Any

from pydantic import Field

from neckid.configio import FieldError, Int, PosFloat, PosInt, schema, validate_config
from neckid.errors import ConfigError

__all__ = ["HardwareConfig", "hardware_config_from_dict", "load_hardware_config"]

#: A CANopen node id (CiA 301: 1..127).
NodeId = Annotated[Int, Field(ge=1, le=127)]


@schema
class HardwareConfig:
    """How the neck's three iPOS drives sit on the CAN bus.

    Attributes:
        encoder_lines: lines of the motor's incremental encoder (512 on the
            final neck); the drive counts 4 edges per line (quadrature).
        gear_ratio: motor turns per winch-shaft turn (24 on the final neck).
        node_ids: CANopen node ids of the drives of motors 1, 2, 3 (the group
            used 1..3 and 31..33).
        sync_period_s: SYNC period, s: the CSP set-point rate and the sample
            clock of every PDO (100 Hz).
        heartbeat_producer_ms: the drives' heartbeat period, written to 0x1017.
        heartbeat_timeout_s: a drive whose last heartbeat is older than this is
            lost (a fault); it must stay below 100 ms so that the quick stop
            follows a silent drive within 100 ms.
        missed_pdo_limit: consecutive SYNC periods without a drive's TPDOs that
            make it lost (a fault); 1 by default: CAN retransmits lost frames, so a
            missing TPDO means a silent drive, and no set-point may follow it.
        imu_timeout_s: an IMU whose newest sample is older than this is silent.
        profile_velocity_rad_s, profile_acceleration_rad_s2: profile position
            mode's 0x6081 and 0x6083 at the winch shaft; the velocity is also the
            speed of the CSP interpolation between poses. Both must stay below
            the neck's ``motor_velocity_max_rad_s``.
        rated_current_a: the motor's rated current (0x6075); current actual
            (0x6078) is reported in thousandths of it.
        sdo_timeout_s: how long an SDO request may wait for its answer.
        pdo_timeout_s: wall-clock wait for a drive's TPDOs after a SYNC in lock-step,
            long enough that a busy machine never passes for a silent drive (on the
            wall clock the wait is at most ``heartbeat_timeout_s``).
    """

    encoder_lines: PosInt = 512
    gear_ratio: PosFloat = 24.0
    node_ids: tuple[NodeId, NodeId, NodeId] = (1, 2, 3)
    sync_period_s: PosFloat = 0.01
    heartbeat_producer_ms: PosInt = 20
    heartbeat_timeout_s: PosFloat = 0.05
    missed_pdo_limit: PosInt = 1
    imu_timeout_s: PosFloat = 0.05
    profile_velocity_rad_s: PosFloat = 10.0
    profile_acceleration_rad_s2: PosFloat = 60.0
    rated_current_a: PosFloat = 2.0
    sdo_timeout_s: PosFloat = 0.3
    pdo_timeout_s: PosFloat = 2.0

    def __post_init__(self) -> None:
        if len(set(self.node_ids)) != 3:
            raise FieldError("node_ids", list(self.node_ids), "expected 3 distinct CANopen node ids in 1..127")
        if self.heartbeat_timeout_s * 1000.0 <= self.heartbeat_producer_ms:
            raise FieldError("heartbeat_timeout_s", self.heartbeat_timeout_s,
                             f"must exceed the heartbeat period of {self.heartbeat_producer_ms} ms")

    @property
    def counts_per_turn(self) -> float:
        """Encoder counts per winch-shaft turn: lines x 4 (quadrature) x gear."""
        return self.encoder_lines * 4 * self.gear_ratio


def hardware_config_from_dict(cfg: Mapping[str, Any]) -> HardwareConfig:
    """A :class:`HardwareConfig` from a mapping (a YAML file's ``hardware`` keys); unknown
    keys are refused, missing ones take the defaults (errors: one line, key path ``hardware.KEY``)."""
    if not isinstance(cfg, Mapping):
        raise ConfigError(f"hardware: expected a mapping of hardware keys, got {type(cfg).__name__}")
    try:
        return validate_config(HardwareConfig, dict(cfg))
    except ConfigError as exc:
        raise ConfigError(f"hardware.{exc}") from None


def load_hardware_config(path: str | os.PathLike) -> HardwareConfig:
    """A :class:`HardwareConfig` from a YAML file (its top level, or its ``hardware`` key),
    read by the project's one YAML reader (:func:`neckid.configio.load_yaml_config`:
    numbers such as ``1e-3`` are numbers, an empty file is an error)."""
    from neckid.configio import load_yaml_config

    def build(data: Any) -> HardwareConfig:
        if isinstance(data, Mapping) and "hardware" in data:
            data = data["hardware"]
        return hardware_config_from_dict(data)

    return load_yaml_config(path, build)
