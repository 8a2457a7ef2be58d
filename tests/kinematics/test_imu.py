"""IMU angle conversions (thesis Section 6.2.2)."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from neckid.kinematics import (
    pitch_roll_from_pose,
    platform_normal,
    pose_from_pitch_roll,
    pose_from_quaternion,
    quaternion_from_pose,
    rotation_matrix,
)

pose = st.tuples(st.floats(1e-4, 80.0), st.floats(0.0, 360.0, exclude_max=True))


def _wrap(d):
    return (d + 180.0) % 360.0 - 180.0


@given(p=pose)
def test_pitch_roll_round_trip(p):
    a, b = np.radians(p)
    pitch, roll = pitch_roll_from_pose(a, b)
    a2, b2 = pose_from_pitch_roll(pitch, roll)
    assert abs(np.degrees(a2) - p[0]) < 1e-9
    assert abs(_wrap(np.degrees(b2) - p[1])) < 1e-9 * max(1.0, 1.0 / np.sin(a))


@given(p=pose)
def test_pitch_roll_normal_matches_rotation(p):
    """The normal an IMU with these pitch/roll angles sees is R(a, b) e_z."""
    a, b = np.radians(p)
    th, ph = pitch_roll_from_pose(a, b)
    n_imu = np.array([np.sin(th) * np.cos(ph), -np.sin(ph), np.cos(th) * np.cos(ph)])
    np.testing.assert_allclose(n_imu, rotation_matrix(a, b)[:, 2], atol=1e-12)


@given(p=pose)
def test_quaternion_round_trip_and_rotation(p):
    a, b = np.radians(p)
    q = quaternion_from_pose(a, b)
    assert abs(np.linalg.norm(q) - 1.0) < 1e-12
    x, y, z, w = q
    Rq = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    np.testing.assert_allclose(Rq, rotation_matrix(a, b), atol=1e-12)
    a2, b2 = pose_from_quaternion(q)
    assert abs(np.degrees(a2) - p[0]) < 1e-9
    assert abs(_wrap(np.degrees(b2) - p[1])) < 1e-9 * max(1.0, 1.0 / np.sin(a))


def test_yaw_does_not_change_the_pose():
    """A rotation about the platform's own axis (yaw) leaves inclination/orientation alone."""
    a, b = np.radians(20.0), np.radians(130.0)
    q = quaternion_from_pose(a, b)
    yaw = np.array([0.0, 0.0, np.sin(0.4), np.cos(0.4)])  # about the platform z axis
    x1, y1, z1, w1 = q
    x2, y2, z2, w2 = yaw
    qq = np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                   w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])
    a2, b2 = pose_from_quaternion(qq)
    assert abs(a2 - a) < 1e-12 and abs(b2 - b) < 1e-12


def test_thesis_eq_6_10_loses_the_sign_of_beta():
    """Eq. 6.10 recovers beta from cos(beta) only: beta and -beta read the same.
    The atan2 form tells them apart."""
    a = np.radians(25.0)
    for b_deg in (40.0, 135.0):
        th1, ph1 = pitch_roll_from_pose(a, np.radians(b_deg))
        th2, ph2 = pitch_roll_from_pose(a, np.radians(-b_deg))
        cos_only = []
        for th, ph in ((th1, ph1), (th2, ph2)):
            n = platform_normal(*pose_from_pitch_roll(th, ph))
            cos_only.append(np.degrees(np.arccos(n[0] / np.hypot(n[0], n[1]))))
        assert abs(cos_only[0] - cos_only[1]) < 1e-9  # the thesis form cannot tell
        b1 = np.degrees(pose_from_pitch_roll(th1, ph1)[1])
        b2 = np.degrees(pose_from_pitch_roll(th2, ph2)[1])
        assert abs(_wrap(b1 - b_deg)) < 1e-9 and abs(_wrap(b2 + b_deg)) < 1e-9


def test_zero_inclination_orientation_is_undefined():
    a, b = pose_from_pitch_roll(0.0, 0.0)
    assert a == 0.0 and np.isnan(b)
    a, b = pose_from_quaternion(np.array([0.0, 0.0, 0.0, 1.0]))
    assert a == 0.0 and np.isnan(b)
