"""CANopen protocol values the hardware layer uses, named once (CiA 301, CiA 402, Technosoft).

The CiA 402 controlword commands and statusword masks are python-canopen's own
(:class:`canopen.profiles.p402.State402`, :class:`~canopen.profiles.p402.OperationMode`);
this module adds the bits and codes canopen does not name: the profile position
handshake bits, the COB-ID bases of the predefined connection set, the EMCY
codes of the faults the drives report (CiA 301 Table 21 and the Technosoft iPOS
EMCY table, as the group's C++ layer ``roboticslab-uc3m/yarp-devices``,
``TechnosoftIpos`` decodes them) and the object indices.
"""

from __future__ import annotations

from pathlib import Path

from canopen.profiles.p402 import OperationMode, State402

__all__ = [
    "State402", "OperationMode", "EDS_PATH", "OBJ", "CW_NEW_SET_POINT", "CW_CHANGE_SET_IMMEDIATELY",
    "CW_FAULT_RESET", "SW_SET_POINT_ACK", "SW_TARGET_REACHED", "SW_REMOTE", "SW_WARNING",
    "COB_SYNC", "COB_EMCY", "COB_TPDO1", "COB_TPDO2", "COB_RPDO1", "COB_RPDO2", "COB_SDO_TX",
    "COB_SDO_RX", "COB_HEARTBEAT", "NMT_START", "NMT_STOP", "NMT_PRE_OPERATIONAL",
    "EMCY_OVER_CURRENT", "EMCY_FOLLOWING_ERROR", "EMCY_SOFT_LIMIT_POSITIVE",
    "EMCY_SOFT_LIMIT_NEGATIVE", "EMCY_TEXT", "SDO_ABORT_CANNOT_TRANSFER",
    "ERR_REG_GENERIC", "ERR_REG_CURRENT", "ERR_REG_PROFILE", "state_of", "MODE_OF",
    "pdo_fields", "pdo_value",
]

#: The minimal EDS of the iPOS drive, shipped with the package (master and slaves load it).
EDS_PATH = str(Path(__file__).with_name("ipos.eds"))

#: Object indices (CiA 301 communication area, CiA 402 drive profile).
OBJ = {
    "device_type": 0x1000, "error_register": 0x1001, "heartbeat_producer": 0x1017,
    "error_code": 0x603F, "controlword": 0x6040, "statusword": 0x6041,
    "modes_of_operation": 0x6060, "modes_display": 0x6061, "position_actual": 0x6064,
    "velocity_actual": 0x606C, "rated_current": 0x6075, "current_actual": 0x6078,
    "target_position": 0x607A, "software_limit": 0x607D, "profile_velocity": 0x6081,
    "profile_acceleration": 0x6083,
}

# Controlword bits beyond the state commands (CiA 402, profile position mode).
CW_NEW_SET_POINT = 0x0010          #: bit 4: a rising edge hands the drive a new target
CW_CHANGE_SET_IMMEDIATELY = 0x0020  #: bit 5: the new target replaces the running one
CW_FAULT_RESET = 0x0080            #: bit 7: a rising edge resets a fault (only when asked)

# Statusword bits beyond the state pattern.
SW_WARNING = 0x0080
SW_REMOTE = 0x0200
SW_TARGET_REACHED = 0x0400         #: bit 10
SW_SET_POINT_ACK = 0x1000          #: bit 12: pp set-point acknowledged; csp: following the target

# COB-ID bases of the predefined connection set (CiA 301 Table 46): base + node id.
COB_SYNC = 0x080
COB_EMCY = 0x080
COB_TPDO1, COB_RPDO1 = 0x180, 0x200
COB_TPDO2, COB_RPDO2 = 0x280, 0x300
COB_SDO_TX, COB_SDO_RX = 0x580, 0x600
COB_HEARTBEAT = 0x700

# NMT command specifiers (CiA 301 Section 7.2.8.3.1).
NMT_START, NMT_STOP, NMT_PRE_OPERATIONAL = 0x01, 0x02, 0x80

# EMCY error codes (CiA 301 Table 21; 0xFF00.. manufacturer specific, Technosoft iPOS).
EMCY_OVER_CURRENT = 0x2310          #: continuous over-current (i2t) on the motor output
EMCY_FOLLOWING_ERROR = 0x8611       #: control: following error beyond its window
EMCY_SOFT_LIMIT_POSITIVE = 0xFF06   #: iPOS: positive software position limit reached
EMCY_SOFT_LIMIT_NEGATIVE = 0xFF07   #: iPOS: negative software position limit reached
EMCY_TEXT = {
    EMCY_OVER_CURRENT: "over-current",
    EMCY_FOLLOWING_ERROR: "following error",
    EMCY_SOFT_LIMIT_POSITIVE: "positive software limit",
    EMCY_SOFT_LIMIT_NEGATIVE: "negative software limit",
}

# Error register 0x1001 bits (CiA 301 Section 7.5.2.2).
ERR_REG_GENERIC, ERR_REG_CURRENT, ERR_REG_PROFILE = 0x01, 0x02, 0x20

#: SDO abort code "data cannot be transferred or stored" (CiA 301 Table 22).
SDO_ABORT_CANNOT_TRANSFER = 0x08000020

#: neckid's mode names to CiA 402 modes of operation (0x6060).
MODE_OF = {"pp": OperationMode.PROFILED_POSITION, "csp": OperationMode.CYCLIC_SYNCHRONOUS_POSITION}


def state_of(statusword: int) -> str:
    """The CiA 402 state a statusword shows (canopen's masks), or ``"UNKNOWN"``."""
    for name, (mask, value) in State402.SW_MASK.items():
        if statusword & mask == value:
            return name
    return "UNKNOWN"


def pdo_fields(pdo_map) -> dict:
    """Where the variables of a canopen ``PdoMap`` sit in its data: name -> (byte
    offset, :class:`struct.Struct`) of every variable mapped at a whole byte with a
    fixed-size type (the layout canopen's ``PdoMap`` gives them, CiA 301 Section
    7.4.7.2; its ``od.STRUCT_TYPES`` codec). A variable at a bit offset, or of
    another length, is left out: :func:`pdo_value` reads it through canopen."""
    out = {}
    for var in pdo_map.map:
        byte, bit = divmod(var.offset, 8)
        fmt = var.od.STRUCT_TYPES.get(var.od.data_type)
        if not bit and not var.length % 8 and fmt is not None and fmt.size * 8 == var.length:
            out[var.name] = (byte, fmt)
    return out


def pdo_value(pdo_map, fields: dict, name: str) -> int:
    """The value of ``name`` in the PDO's last data, by :mod:`struct` where
    :func:`pdo_fields` placed it (the value canopen's ``pdo_map[name].raw`` decodes,
    without its object per read), else through canopen."""
    at = fields.get(name)
    if at is None:
        return int(pdo_map[name].raw)
    return at[1].unpack_from(pdo_map.data, at[0])[0]
