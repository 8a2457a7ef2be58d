"""The platform IMU: what an MPU-9250 with a Mahony filter reports (thesis Section 6.2).

Model, in order:

1. mounting: the board sits on the platform rotated by ``mount_offset_deg``
   (roll about x, then pitch about y, in the platform frame); it senses the
   direction of its own z axis, z = R_platform R_mount e_z;
2. filter: a first-order lag of time constant tau on that direction (the
   attitude filter's gravity correction; tau = 0.5 s settles to 2 % in 2 s, thesis
   Figure 5.4), discretised exactly at the IMU rate, y_k = a y_(k-1) + (1 - a) z_k,
   a = exp(-1 / (rate tau)), renormalised;
3. pitch and roll of the filtered direction (thesis Section 6.2.2:
   roll = -asin(n_y), pitch = atan2(n_x, n_z)), each times a gain ``scale``, plus a
   constant ``bias_deg`` and white noise of ``noise_std_deg``.

Defaults from data/humasoft/mocap-vs-imu: IMU = 0.95 mocap - 0.9 deg (roll),
0.98 mocap - 2.0 deg (pitch), sample-to-sample noise 0.025 deg, and the best lag
fit near 0.5 s (:func:`neckid.twin.calibrate.fit_imu_error`).

The quaternion (x, y, z, w) returned is that of the reported pitch/roll with yaw
removed (:func:`neckid.kinematics.imu.quaternion_from_pose`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from neckid.kinematics.imu import pose_from_pitch_roll, quaternion_from_pose
from neckid.twin.config import ImuConfig
from neckid.units import DEG2RAD

__all__ = ["ImuSample", "ImuModel", "mount_rotation"]



class ImuSample(NamedTuple):
    """One IMU reading. Angles in rad; orientation NaN at exactly zero inclination."""

    t_s: float
    quaternion_xyzw: np.ndarray
    pitch_rad: float
    roll_rad: float
    inclination_rad: float
    orientation_rad: float


def mount_rotation(roll_deg: float, pitch_deg: float) -> np.ndarray:
    """R_mount = Rx(roll) Ry(pitch), the board's rotation in the platform frame."""
    r, p = roll_deg * DEG2RAD, pitch_deg * DEG2RAD
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    return Rx @ Ry


class ImuModel:
    """The IMU's filter state and error model; seeded by the caller's Generator."""

    def __init__(self, config: ImuConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.rng = rng
        self.period_s = 1.0 / config.rate_hz
        tau = config.filter_time_constant_s
        self.a = math.exp(-self.period_s / tau) if tau > 0 else 0.0
        self.mount_z = mount_rotation(*config.mount_offset_deg)[:, 2]
        self.y: np.ndarray | None = None
        self.last: ImuSample | None = None

    def sensed_direction(self, rotations: np.ndarray) -> np.ndarray:
        """(n, 3) the board's z axis in the base frame for platform rotations (n, 3, 3)."""
        return rotations @ self.mount_z

    def sample(self, times_s: np.ndarray, directions: np.ndarray) -> list[ImuSample]:
        """Filter the sensed directions (n, 3) at the IMU instants ``times_s`` (n,)."""
        c = self.config
        out = []
        if self.y is None and len(directions):
            self.y = directions[0].copy()
        a = self.a
        noise = self.rng.standard_normal((len(times_s), 2)) * (c.noise_std_deg * DEG2RAD)
        sr, sp = c.scale
        br, bp = c.bias_deg[0] * DEG2RAD, c.bias_deg[1] * DEG2RAD
        y = self.y
        n = len(times_s)
        Y = np.empty((n, 3))
        for k in range(n):
            y = a * y + (1.0 - a) * directions[k]
            y = y / math.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])
            Y[k] = y
        roll_rad = -np.arcsin(np.clip(Y[:, 1], -1.0, 1.0)) * sr + br + noise[:, 0]
        pitch_rad = np.arctan2(Y[:, 0], Y[:, 2]) * sp + bp + noise[:, 1]
        inc_rad, ori_rad = pose_from_pitch_roll(pitch_rad, roll_rad)
        q = quaternion_from_pose(inc_rad, np.nan_to_num(ori_rad))
        for k in range(n):
            out.append(ImuSample(float(times_s[k]), q[k], float(pitch_rad[k]), float(roll_rad[k]),
                                 float(inc_rad[k]), float(ori_rad[k])))
        self.y = y
        if out:
            self.last = out[-1]
        return out
