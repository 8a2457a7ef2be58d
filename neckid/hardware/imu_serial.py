"""IMU sources on a serial port: the group's Arduino MPU-9250 stream and the LORD 3DM-GX5 (MIP).

Two byte formats, decoded here from their published layouts (the decoders are
pure Python and take bytes, so they are tested on built and damaged streams);
the port itself is read with pyserial, an optional dependency imported only by
:class:`SerialImu`.

**Arduino MPU-9250 stream** (the group's sketches in ``HUMASoft/ArduinoSensors``,
read by ``SerialArduino.cpp`` in ``HUMASoft/sensor-integration``): ASCII lines
``"<orientation>,<inclination>\\n"``, both in degrees, at 9600 baud; the sketch
fuses the MPU-9250 on board. A line that is not two finite numbers, or whose
inclination is outside [0, 180] degrees, is counted as damaged and skipped.

**LORD MicroStrain 3DM-GX5 MIP packets** (the 3DM-GX5 DCP manual; read by
``imu3dmgx510.cpp``), at 115200 baud::

    0x75 0x65  descriptor-set  payload-length  fields...  checksum-MSB checksum-LSB
    field:     field-length (incl. these 2 bytes)  field-descriptor  data (big-endian)

The checksum is Fletcher's 8-bit pair over every byte from 0x75 to the end of
the payload: ``sum1 += b; sum2 += sum1`` (mod 256), sent as ``sum1, sum2``.
In the sensor data set (0x80) the fields used are 0x04 scaled accelerometer
(3 float32, g) and 0x05 scaled gyro (3 float32, rad/s); in the filter data set
(0x82), 0x03 orientation quaternion (4 float32, q0 = w first). A packet with a
bad checksum is skipped by re-synchronising on the next 0x75 0x65.

Orientation. The neck's pose needs the platform normal n in the base frame. A
quaternion field gives it directly; from the accelerometer alone (the group's
GX5 stream carries accelerometer and gyro only) the gravity direction in the
sensor frame u = f / |f| gives it for a platform without twist (the thesis
neglects twist, Section 6.2.2): R = Rz(b) Ry(a) Rz(-b) maps e_z to n and
R^T e_z = u, so a = atan2(|u_xy|, u_z), b = atan2(-u_y, -u_x). Valid at rest or
slow motion; the gyro is decoded but not fused here.
"""

from __future__ import annotations

import math
import struct
import threading
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from neckid.errors import ConfigError, InputError
from neckid.kinematics.imu import quaternion_from_pose
from neckid.units import DEG2RAD

__all__ = [
    "SerialImuSample", "ArduinoDecoder", "MipPacket", "MipDecoder", "mip_checksum", "mip_fields",
    "MIP_SYNC", "MIP_SENSOR_SET", "MIP_FILTER_SET", "pose_from_accel", "ImuStream", "SerialImu",
]

MIP_SYNC = b"\x75\x65"
MIP_SENSOR_SET, MIP_FILTER_SET = 0x80, 0x82
_SCALED_ACCEL, _SCALED_GYRO, _QUATERNION = 0x04, 0x05, 0x03
_MAX_LINE = 128  # bytes: longer than any "orientation,inclination" line


@dataclass(frozen=True)
class SerialImuSample:
    """One IMU sample: its host time stamp (s) and the platform orientation (x, y, z, w)."""

    t_s: float
    quaternion_xyzw: np.ndarray


class ArduinoDecoder:
    """Decodes the Arduino's ``orientation,inclination`` lines from a byte stream.

    ``feed(data)`` returns the (inclination_deg, orientation_deg) of every complete
    valid line; ``damaged`` counts the lines skipped.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.damaged = 0

    def feed(self, data: bytes) -> list[tuple[float, float]]:
        self._buf.extend(data)
        out = []
        while True:
            k = self._buf.find(b"\n")
            if k < 0:
                if len(self._buf) > _MAX_LINE:  # no end of line in sight: noise
                    self._buf.clear()
                    self.damaged += 1
                break
            line = bytes(self._buf[:k]).strip(b"\r \t")
            del self._buf[:k + 1]
            if not line:
                continue
            pose = self._parse(line)
            if pose is None:
                self.damaged += 1
            else:
                out.append(pose)
        return out

    @staticmethod
    def _parse(line: bytes) -> tuple[float, float] | None:
        parts = line.split(b",")
        if len(parts) != 2:
            return None
        try:
            ori, inc = float(parts[0]), float(parts[1])
        except ValueError:
            return None
        if not (math.isfinite(ori) and math.isfinite(inc) and 0.0 <= inc <= 180.0):
            return None
        return inc, ori


def mip_checksum(data: bytes) -> bytes:
    """Fletcher's 8-bit checksum pair of MIP (sum1, sum2) over ``data``."""
    s1 = s2 = 0
    for b in data:
        s1 = (s1 + b) & 0xFF
        s2 = (s2 + s1) & 0xFF
    return bytes((s1, s2))


@dataclass(frozen=True)
class MipPacket:
    descriptor_set: int
    payload: bytes


class MipDecoder:
    """Finds MIP packets in a byte stream, checksum-verified.

    ``feed(data)`` returns the complete valid packets; ``damaged`` counts the
    packets dropped for a bad checksum or a malformed field list.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.damaged = 0

    def feed(self, data: bytes) -> list[MipPacket]:
        self._buf.extend(data)
        out = []
        while True:
            k = self._buf.find(MIP_SYNC)
            if k < 0:
                # keep a trailing 0x75: it may be the first half of the next sync
                del self._buf[:max(0, len(self._buf) - 1)]
                break
            del self._buf[:k]
            if len(self._buf) < 4:
                break
            n = self._buf[3]
            total = 4 + n + 2
            if len(self._buf) < total:
                break
            packet = bytes(self._buf[:total])
            if mip_checksum(packet[:-2]) != packet[-2:] or not _fields_ok(packet[4:-2]):
                self.damaged += 1
                del self._buf[:1]  # re-synchronise after this sync
                continue
            del self._buf[:total]
            out.append(MipPacket(packet[2], packet[4:-2]))
        return out


def _fields_ok(payload: bytes) -> bool:
    i = 0
    while i < len(payload):
        n = payload[i]
        if n < 2 or i + n > len(payload):
            return False
        i += n
    return True


def mip_fields(packet: MipPacket) -> dict[str, np.ndarray]:
    """The fields neckid uses: ``accel_g`` (3,), ``gyro_rad_s`` (3,), ``quaternion_xyzw`` (4,)."""
    out: dict[str, np.ndarray] = {}
    p = packet.payload
    i = 0
    while i < len(p):
        n, desc = p[i], p[i + 1]
        data = p[i + 2:i + n]
        if packet.descriptor_set == MIP_SENSOR_SET and desc == _SCALED_ACCEL and len(data) == 12:
            out["accel_g"] = np.array(struct.unpack(">3f", data), float)
        elif packet.descriptor_set == MIP_SENSOR_SET and desc == _SCALED_GYRO and len(data) == 12:
            out["gyro_rad_s"] = np.array(struct.unpack(">3f", data), float)
        elif packet.descriptor_set == MIP_FILTER_SET and desc == _QUATERNION and len(data) >= 16:
            w, x, y, z = struct.unpack(">4f", data[:16])
            out["quaternion_xyzw"] = np.array([x, y, z, w], float)
        i += n
    return out


def pose_from_accel(accel: np.ndarray) -> tuple[float, float]:
    """(inclination rad, orientation rad) of a twist-free platform from its accelerometer
    (specific force in the sensor frame, any unit): see the module docstring."""
    f = np.asarray(accel, float)
    norm = float(np.linalg.norm(f))
    if not math.isfinite(norm) or norm == 0.0:
        raise InputError(f"accelerometer {f.tolist()}: no gravity direction")
    u = f / norm
    a = math.atan2(math.hypot(u[0], u[1]), u[2])
    b = math.atan2(-u[1], -u[0]) % (2 * math.pi) if math.hypot(u[0], u[1]) > 0 else 0.0
    return a, b


class ImuStream:
    """Decodes one IMU's byte stream into its newest sample (the part of
    :class:`SerialImu` that needs no port).

    Args:
        kind: ``"arduino"`` or ``"gx5"``.
        clock: the host clock that stamps each sample on arrival.
    """

    def __init__(self, kind: str, clock: Callable[[], float] = time.perf_counter) -> None:
        if kind not in ("arduino", "gx5"):
            raise InputError(f"IMU kind {kind!r}: expected 'arduino' or 'gx5'")
        self.kind = kind
        self.clock = clock
        self._decoder = ArduinoDecoder() if kind == "arduino" else MipDecoder()
        self._lock = threading.Lock()
        self._sample: SerialImuSample | None = None
        self.samples = 0

    def feed(self, data: bytes) -> None:
        """Decode bytes and keep the newest sample."""
        t = self.clock()
        q = None
        n = 0
        if self.kind == "arduino":
            for inc_deg, ori_deg in self._decoder.feed(data):
                q = quaternion_from_pose(inc_deg * DEG2RAD, ori_deg * DEG2RAD)
                n += 1
        else:
            for packet in self._decoder.feed(data):
                f = mip_fields(packet)
                if "quaternion_xyzw" in f:
                    q = f["quaternion_xyzw"]
                elif "accel_g" in f:
                    q = quaternion_from_pose(*pose_from_accel(f["accel_g"]))
                else:
                    continue
                n += 1
        if q is not None:
            with self._lock:
                self._sample = SerialImuSample(t, np.asarray(q, float))
                self.samples += n

    @property
    def damaged(self) -> int:
        """Lines or packets skipped as damaged."""
        return self._decoder.damaged

    def read_imu(self) -> SerialImuSample:
        with self._lock:
            sample = self._sample
        if sample is None:
            raise InputError(f"no sample from the {self.kind} IMU yet")
        return sample


class SerialImu(ImuStream):
    """An IMU on a serial port as the neck's IMU source (``read_imu()``).

    Args:
        port: the serial device (``/dev/ttyACM0``).
        kind: ``"arduino"`` (MPU-9250 line stream, 9600 baud) or ``"gx5"``
            (3DM-GX5 MIP packets, 115200 baud; the device must already stream).
        clock: the host clock stamping the samples (``time.perf_counter``).

    A background thread reads the port.
    """

    BAUD = {"arduino": 9600, "gx5": 115200}

    def __init__(self, port: str, kind: str, *, clock: Callable[[], float] = time.perf_counter,
                 baudrate: int | None = None) -> None:
        super().__init__(kind, clock)
        try:
            import serial  # pyserial, an optional dependency
        except ImportError:
            raise ConfigError("a serial IMU needs pyserial (pip install pyserial)") from None
        self._serial = serial.Serial(port, baudrate or self.BAUD[kind], timeout=0.05)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"neckid-imu-{kind}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            data = self._serial.read(256)
            if data:
                self.feed(data)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1.0)
        self._serial.close()
