"""Test doubles for the recorder: an ideal neck (CC forward model + first-order IMU lag)."""

from types import SimpleNamespace

import numpy as np
import pytest

from neckid.kinematics.constant_curvature import forward_from_motor_angles
from neckid.kinematics.imu import quaternion_from_pose


class IdealNeck:
    """Motors reach their targets at once; the IMU direction lags with time constant tau_s."""

    def __init__(self, geometry, tau_s=0.3, imu_rate_hz=100.0):
        self.geometry, self.tau_s, self.imu_rate_hz = geometry, tau_s, imu_rate_hz
        self.time_s = 0.0
        self.theta = np.zeros(3)
        self.normal = np.array([0.0, 0.0, 1.0])
        self.payload = 0.0
        self.payload_log = []

    def command(self, motor_targets_rad):
        self.theta = np.asarray(motor_targets_rad, float).copy()

    def set_payload(self, kg):
        self.payload = kg
        self.payload_log.append((self.time_s, kg))

    def _target_normal(self):
        fk = forward_from_motor_angles(self.theta, self.geometry)
        a, b = float(fk.inclination_rad), float(np.nan_to_num(fk.orientation_rad))
        return np.array([np.sin(a) * np.cos(b), np.sin(a) * np.sin(b), np.cos(a)])

    def advance(self, duration_s):
        k = 1.0 - np.exp(-duration_s / self.tau_s)
        n = self.normal + k * (self._target_normal() - self.normal)
        self.normal = n / np.linalg.norm(n)
        self.time_s += duration_s

    def read_encoders(self):
        return self.theta.copy(), np.zeros(3), np.full(3, 0.1)

    def read_imu(self):
        a = np.arctan2(np.hypot(self.normal[0], self.normal[1]), self.normal[2])
        b = np.arctan2(self.normal[1], self.normal[0])
        return SimpleNamespace(t_s=self.time_s, quaternion_xyzw=quaternion_from_pose(a, b))


@pytest.fixture
def ideal_neck():
    from neckid.necks import get_neck

    return IdealNeck(get_neck("thesis-soft"))
