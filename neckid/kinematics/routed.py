"""Routed-tendon constant-curvature model of the soft arm (thesis Section 3.6).

The tendons run through the link at distance d from its axis, so each follows
an arc parallel to the backbone (not a straight chord as in the neck). The thesis
gives the actuation (Eq. 3.25, Omega = (L_o - L_i) / R) but no model; this is the
standard constant-curvature model for routed tendons:

    L_i = L0 - d alpha cos(beta - phi_i),   theta_i = (L0 - L_i) / r.

Its inverse is closed form: with w = sum_i theta_i exp(j phi_i) = (3 d alpha / 2 r)
exp(j beta), alpha = 2 r |w| / (3 d) and beta = arg(w). The sum of the three
theta_i is zero for every pose, which is the model's consistency residual.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from neckid.kinematics.constant_curvature import ForwardResult
from neckid.necks.geometry import NeckGeometry

__all__ = ["routed_lengths", "routed_motor_angles", "routed_motor_angles_scalar", "routed_forward"]


def _routing(geometry: NeckGeometry) -> float:
    if geometry.routing_radius_m is None:
        raise ValueError(f"neck {geometry.name!r} has no routing_radius_m (not a routed-tendon neck)")
    return geometry.routing_radius_m


def routed_lengths(alpha_rad: ArrayLike, beta_rad: ArrayLike, geometry: NeckGeometry) -> np.ndarray:
    """Tendon lengths L_i = L0 - d alpha cos(beta - phi_i), shape S + (3,), m."""
    a, b = np.broadcast_arrays(np.asarray(alpha_rad, float), np.asarray(beta_rad, float))
    phi_rad = np.asarray(geometry.cable_angles_rad)
    d = _routing(geometry)
    return geometry.length_m - d * a[..., None] * np.cos(b[..., None] - phi_rad)


def routed_motor_angles(alpha_rad: ArrayLike, beta_rad: ArrayLike, geometry: NeckGeometry) -> np.ndarray:
    """theta_i = d alpha cos(beta - phi_i) / r, shape S + (3,), rad."""
    a, b = np.broadcast_arrays(np.asarray(alpha_rad, float), np.asarray(beta_rad, float))
    phi_rad = np.asarray(geometry.cable_angles_rad)
    k = _routing(geometry) / geometry.winch_radius_m
    c, s = np.cos(b), np.sin(b)
    return k * a[..., None] * (c[..., None] * np.cos(phi_rad) + s[..., None] * np.sin(phi_rad))


def routed_motor_angles_scalar(alpha_rad: float, beta_rad: float,
                               geometry: NeckGeometry) -> tuple[float, float, float]:
    """One pose of :func:`routed_motor_angles`, with the ``math`` module."""
    k = _routing(geometry) / geometry.winch_radius_m * alpha_rad
    return tuple(k * math.cos(beta_rad - p_rad)  # type: ignore[return-value]
                 for p_rad in geometry.cable_angles_rad)


def routed_forward(theta_rad: ArrayLike, geometry: NeckGeometry) -> ForwardResult:
    """Pose from motor angles (rad, shape (..., 3)); residual = r * mean(theta), m."""
    th = np.asarray(theta_rad, float)
    if th.shape[-1] != 3:
        raise ValueError(f"theta: expected shape (..., 3), got {th.shape}")
    phi_rad = np.asarray(geometry.cable_angles_rad)
    wx, wy = th @ np.cos(phi_rad), th @ np.sin(phi_rad)
    mag = np.hypot(wx, wy)
    r = geometry.winch_radius_m
    alpha_rad = 2.0 * r * mag / (3.0 * _routing(geometry))
    beta_rad = np.where(mag > 0.0, np.mod(np.arctan2(wy, wx), 2.0 * np.pi), np.nan)
    return ForwardResult(alpha_rad, beta_rad, r * th.mean(axis=-1))
