"""Serial IMU formats on byte streams built from the published layouts, damaged ones included."""

import math
import struct

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from neckid.errors import InputError
from neckid.hardware.imu_serial import (
    ArduinoDecoder, ImuStream, MipDecoder, mip_checksum, mip_fields, pose_from_accel,
)
from neckid.kinematics.imu import pose_from_quaternion
from neckid.kinematics.rotation import rotation_matrix


def _mip(descriptor_set: int, fields: list[tuple[int, bytes]]) -> bytes:
    payload = b"".join(bytes((len(d) + 2, desc)) + d for desc, d in fields)
    head = b"\x75\x65" + bytes((descriptor_set, len(payload))) + payload
    return head + mip_checksum(head)


def test_mip_checksum_known_packet():
    # The 3DM-GX5 "ping" command of the DCP manual: 75 65 01 02 02 01, checksum E0 C6.
    assert mip_checksum(bytes.fromhex("756501020201")) == bytes.fromhex("E0C6")


def test_mip_stream_with_damage():
    accel = struct.pack(">3f", 0.1, -0.2, 0.97)
    gyro = struct.pack(">3f", 0.01, 0.02, 0.03)
    good = _mip(0x80, [(0x04, accel), (0x05, gyro)])
    assert len(good) == 4 + 28 + 2  # the group's 28-byte accelerometer + gyro payload
    bad = bytearray(good)
    bad[10] ^= 0xFF  # a flipped byte: the checksum no longer holds
    stream = b"\x00\x75garbage" + good + bytes(bad) + good[:7]
    dec = MipDecoder()
    packets = dec.feed(stream)
    assert len(packets) == 1 and dec.damaged == 1
    f = mip_fields(packets[0])
    np.testing.assert_allclose(f["accel_g"], [0.1, -0.2, 0.97], rtol=1e-6)
    np.testing.assert_allclose(f["gyro_rad_s"], [0.01, 0.02, 0.03], rtol=1e-6)
    # the cut packet completes with the next bytes
    assert len(dec.feed(good[7:])) == 1


def test_mip_quaternion_field():
    q_wxyz = (math.cos(0.1), math.sin(0.1), 0.0, 0.0)
    pkt = MipDecoder().feed(_mip(0x82, [(0x03, struct.pack(">4f", *q_wxyz))]))[0]
    np.testing.assert_allclose(mip_fields(pkt)["quaternion_xyzw"], [math.sin(0.1), 0, 0, math.cos(0.1)],
                               rtol=1e-6)


@given(st.floats(0.0, 1.2), st.floats(0.0, 2 * math.pi - 1e-6))
def test_pose_from_accel_inverts_gravity(alpha, beta):
    # Specific force at rest: the sensor sees +g along the base z axis, R^T e_z.
    R = rotation_matrix(alpha, beta)
    f = R.T @ np.array([0.0, 0.0, 1.0])
    a, b = pose_from_accel(f * 9.8)
    assert a == pytest.approx(alpha, abs=1e-9)
    if alpha > 1e-6:
        assert math.cos(b - beta) == pytest.approx(1.0, abs=1e-9)


def test_gx5_stream_to_pose():
    R = rotation_matrix(0.3, 2.0)
    f = R.T @ np.array([0.0, 0.0, 1.0])
    s = ImuStream("gx5", clock=lambda: 1.5)
    s.feed(_mip(0x80, [(0x04, struct.pack(">3f", *f)), (0x05, bytes(12))]))
    smp = s.read_imu()
    a, b = pose_from_quaternion(smp.quaternion_xyzw)
    assert smp.t_s == 1.5 and float(a) == pytest.approx(0.3, abs=1e-6) and float(b) == pytest.approx(2.0, abs=1e-6)


def test_arduino_lines_with_damage():
    dec = ArduinoDecoder()
    out = dec.feed(b"120.5,20.25\r\n\xff\xfe,\n90,nan\n45,200\n" + b"x" * 200 + b"\n30.0,1")
    assert out == [(20.25, 120.5)]
    assert dec.damaged == 4  # the bytes line, NaN, inclination 200, and the overlong noise
    assert dec.feed(b"0.5\n") == [(10.5, 30.0)]


def test_arduino_stream_to_pose_and_no_sample_yet():
    s = ImuStream("arduino", clock=lambda: 0.0)
    with pytest.raises(InputError, match="no sample"):
        s.read_imu()
    s.feed(b"60,15\n")
    a, b = pose_from_quaternion(s.read_imu().quaternion_xyzw)
    assert math.degrees(float(a)) == pytest.approx(15.0) and math.degrees(float(b)) == pytest.approx(60.0)
