"""IMU pitch/roll to and from inclination/orientation (thesis Section 6.2.2).

The IMU reports pitch theta and roll phi (Tait-Bryan, yaw removed). The platform
normal in the base frame is n = (sin th cos ph, -sin ph, cos th cos ph), so

    alpha = atan2(sqrt(n_x^2 + n_y^2), n_z),   beta = atan2(n_y, n_x).

Deviation from the thesis: Equation 6.10 recovers beta from cos(beta) alone,
which loses its sign (beta and -beta read the same); the atan2 form keeps it.
At alpha = 0 the orientation is undefined and is returned as NaN.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["pose_from_pitch_roll", "pitch_roll_from_pose", "pose_from_quaternion",
           "quaternion_from_pose"]


def pose_from_pitch_roll(pitch_rad: ArrayLike, roll_rad: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(inclination, orientation) in rad from IMU pitch and roll in rad.

    Orientation is in [0, 2 pi), NaN where the inclination is exactly zero.
    """
    th, ph = np.broadcast_arrays(np.asarray(pitch_rad, float), np.asarray(roll_rad, float))
    cph = np.cos(ph)
    nx, ny, nz = np.sin(th) * cph, -np.sin(ph), np.cos(th) * cph
    horizontal = np.hypot(nx, ny)
    alpha_rad = np.arctan2(horizontal, nz)
    beta_rad = np.where(horizontal > 0.0, np.mod(np.arctan2(ny, nx), 2.0 * np.pi), np.nan)
    return alpha_rad, beta_rad


def pitch_roll_from_pose(alpha_rad: ArrayLike, beta_rad: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """IMU (pitch, roll) in rad that an ideal IMU reads at pose (alpha, beta) in rad.

    n = (sin a cos b, sin a sin b, cos a); roll = -asin(n_y), pitch = atan2(n_x, n_z).
    """
    a, b = np.broadcast_arrays(np.asarray(alpha_rad, float), np.asarray(beta_rad, float))
    sa = np.sin(a)
    nx, ny, nz = sa * np.cos(b), sa * np.sin(b), np.cos(a)
    roll_rad = -np.arcsin(np.clip(ny, -1.0, 1.0))
    pitch_rad = np.arctan2(nx, nz)
    return pitch_rad, roll_rad


def pose_from_quaternion(q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(inclination, orientation) in rad from unit quaternions (..., 4) as (x, y, z, w).

    The platform normal is the rotated z axis, n = R(q) e_z, which ignores yaw
    (rotation about the platform's own axis), as the thesis does.
    """
    q = np.asarray(q, float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    norm2 = x * x + y * y + z * z + w * w
    nx = 2.0 * (x * z + w * y) / norm2
    ny = 2.0 * (y * z - w * x) / norm2
    nz = 1.0 - 2.0 * (x * x + y * y) / norm2
    horizontal = np.hypot(nx, ny)
    alpha_rad = np.arctan2(horizontal, nz)
    beta_rad = np.where(horizontal > 0.0, np.mod(np.arctan2(ny, nx), 2.0 * np.pi), np.nan)
    return alpha_rad, beta_rad


def quaternion_from_pose(alpha_rad: ArrayLike, beta_rad: ArrayLike) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of R(alpha, beta) = Rz(b) Ry(a) Rz(-b).

    That rotation is a turn by alpha about the horizontal axis (-sin b, cos b, 0).
    """
    a, b = np.broadcast_arrays(np.asarray(alpha_rad, float), np.asarray(beta_rad, float))
    s = np.sin(0.5 * a)
    return np.stack([-s * np.sin(b), s * np.cos(b), np.zeros_like(s), np.cos(0.5 * a)], axis=-1)
