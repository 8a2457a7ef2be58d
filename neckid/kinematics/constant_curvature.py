"""Constant-curvature kinematics of the soft-link neck (thesis Section 4.2).

All functions are vectorised over arrays of poses and work in SI units: angles
in rad, lengths in m. Poses are (alpha, beta): inclination and orientation.

Two inverse forms, equal to machine precision when a = b (Section 4.2.1):

* Equation 4.11, the general form: L_i = || P_o + R B_i - A_i || with the arc
  offsets s0, t0 of Equations 4.24/4.25. Deviation from the printed thesis: P_o is
  (s0 cos beta, s0 sin beta, t0), not (s0 cos alpha, s0 sin alpha, t0) (Eq. 4.9).
* The chord form, Equations 4.36 to 4.39: L_i = 2 sin(alpha/2) (L0/alpha - a cos(beta - phi_i)).

Motor angles follow Equation 4.26 with the rest length in place of L0:
theta_i = (L_rest - L_i) / r (positive winds cable i in). L_rest = L0 when a = b.

Direct kinematics (Section 4.2.2). Deviation: the printed Equation 4.32 has the
numerator L2 - 2 L1 - L3 (it must be L2 + L3 - 2 L1), loses the quadrant with
arctan, and Equation 4.41 divides by cos(beta), undefined at 90 and 270 deg. Here,
with z = sum_i L_i exp(j phi_i): beta = arg(-z), sin(alpha/2) = |z| / (3 a), valid
everywhere; a != b is solved by Gauss-Newton on Equation 4.11.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from neckid.kinematics.newton import gauss_newton
from neckid.kinematics.rotation import rotation_matrix
from neckid.necks.geometry import NeckGeometry

__all__ = [
    "arc_offsets",
    "anchor_points",
    "rest_cable_length",
    "cable_lengths",
    "cable_lengths_chord",
    "motor_angles",
    "motor_angles_scalar",
    "motor_angles_from_lengths",
    "lengths_from_motor_angles",
    "ForwardResult",
    "forward_kinematics",
    "forward_from_motor_angles",
    "forward_kinematics_newton",
    "forward_newton",
]

# Below this inclination (rad) the arc offsets use their Taylor series: the closed
# forms divide by alpha, and their cancellation error grows as alpha shrinks.
_SERIES_BELOW = 1e-3


def arc_offsets(alpha_rad: ArrayLike, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Arc offsets (s0, t0) of a constant-curvature link (Equations 4.24, 4.25).

    s0 = L0 (1 - cos a) / a and t0 = L0 sin(a) / a, written as
    s0 = 2 L0 sin^2(a/2) / a so the cancellation in 1 - cos a is avoided. Near
    a = 0 both use their series (s0 -> L0 a / 2, t0 -> L0), never dividing by a.

    Args:
        alpha_rad: inclination, rad.
        length: L0, m.

    Returns:
        (s0, t0) in m, each of alpha's shape.
    """
    a = np.asarray(alpha_rad, float)
    a2 = a * a
    small = np.abs(a) < _SERIES_BELOW
    safe = np.where(small, 1.0, a)
    s_closed = 2.0 * np.sin(0.5 * safe) ** 2 / safe
    t_closed = np.sin(safe) / safe
    s_series = a * (0.5 - a2 / 24.0 + a2 * a2 / 720.0)
    t_series = 1.0 - a2 / 6.0 + a2 * a2 / 120.0
    s0 = length * np.where(small, s_series, s_closed)
    t0 = length * np.where(small, t_series, t_closed)
    return s0, t0


def anchor_points(radius: float, cable_angles_rad: ArrayLike) -> np.ndarray:
    """Points on a circle of ``radius`` at ``cable_angles_rad`` (rad): shape (3, 3), rows i.

    With angles 90/210/330 deg these are the columns of Equations 4.1/4.2.
    """
    phi_rad = np.asarray(cable_angles_rad, float)
    return np.stack([radius * np.cos(phi_rad), radius * np.sin(phi_rad), np.zeros_like(phi_rad)],
                    axis=-1)


def rest_cable_length(geometry: NeckGeometry) -> float:
    """Cable length at the rest pose alpha = 0: sqrt(L0^2 + (b - a)^2), m (= L0 if a = b)."""
    return math.hypot(geometry.length_m, geometry.platform_radius_m - geometry.base_radius_m)


def cable_lengths(alpha_rad: ArrayLike, beta_rad: ArrayLike, geometry: NeckGeometry) -> np.ndarray:
    """Cable lengths by Equation 4.11 (corrected P_o), valid for any a and b.

    Args:
        alpha_rad, beta_rad: inclination and orientation, rad, broadcastable shape S.
        geometry: the neck.

    Returns:
        Array of shape S + (3,), m.
    """
    a, b = np.broadcast_arrays(np.asarray(alpha_rad, float), np.asarray(beta_rad, float))
    s0, t0 = arc_offsets(a, geometry.length_m)
    P = np.stack([s0 * np.cos(b), s0 * np.sin(b), t0], axis=-1)  # S + (3,)
    R = rotation_matrix(a, b)  # S + (3, 3)
    phi_rad = np.asarray(geometry.cable_angles_rad)
    A = anchor_points(geometry.base_radius_m, phi_rad)
    B = anchor_points(geometry.platform_radius_m, phi_rad)
    RB = np.einsum("...jk,ik->...ij", R, B)  # S + (3 cables, 3 coords)
    return np.linalg.norm(P[..., None, :] + RB - A, axis=-1)


def cable_lengths_chord(
    alpha_rad: ArrayLike, beta_rad: ArrayLike, length: float, radius: float, cable_angles_rad: ArrayLike
) -> np.ndarray:
    """Cable lengths by the chord form, Equations 4.36 to 4.39 (exact when a = b).

    L_i = 2 sin(alpha/2) (L0/alpha - a cos(beta - phi_i)), written as
    L0 sinc(alpha/2) - 2 a sin(alpha/2) cos(beta - phi_i) so it is finite at 0.

    Returns:
        Array of shape S + (3,), m.
    """
    a, b = np.broadcast_arrays(np.asarray(alpha_rad, float), np.asarray(beta_rad, float))
    phi_rad = np.asarray(cable_angles_rad, float)
    half = 0.5 * a
    sinc = np.sinc(half / np.pi)  # sin(x)/x, equal to 1 at x = 0
    h = np.sin(half)
    return length * sinc[..., None] - 2.0 * radius * h[..., None] * np.cos(b[..., None] - phi_rad)


def motor_angles_from_lengths(lengths: ArrayLike, rest_length: float, winch_radius: float) -> np.ndarray:
    """theta_i = (L_rest - L_i) / r, rad (Equation 4.26)."""
    return (rest_length - np.asarray(lengths, float)) / winch_radius


def lengths_from_motor_angles(theta_rad: ArrayLike, rest_length: float,
                              winch_radius: float) -> np.ndarray:
    """L_i = L_rest - r theta_i, m (inverse of Equation 4.26)."""
    return rest_length - winch_radius * np.asarray(theta_rad, float)


def _chord_coefficients(geometry: NeckGeometry) -> tuple[float, float, np.ndarray, np.ndarray]:
    phi_rad = np.asarray(geometry.cable_angles_rad)
    r = geometry.winch_radius_m
    return geometry.length_m / r, 2.0 * geometry.base_radius_m / r, np.cos(phi_rad), np.sin(phi_rad)


def motor_angles(alpha_rad: ArrayLike, beta_rad: ArrayLike, geometry: NeckGeometry) -> np.ndarray:
    """Motor angles of the CC model for a = b, the fast vectorised path, rad.

    theta_i = [L0 (1 - sinc(alpha/2)) + 2 a sin(alpha/2) cos(beta - phi_i)] / r,
    which is the chord form (4.36) put into Equation 4.26. It computes the
    difference from the rest length directly, so small motor angles keep their
    full relative precision (the DK then round-trips at tiny inclinations).

    Speed: cos(beta - phi_i) = cos(beta) cos(phi_i) + sin(beta) sin(phi_i) leaves
    one sine/cosine pair per pose, and both it and sin(alpha/2) come from
    tangent half-angle identities (numpy vectorises tan but not float64 sin/cos):
    cos b = (1 - t^2)/(1 + t^2), sin b = 2 t/(1 + t^2), t = tan(b/2). The work
    is done in place in a few buffers, and each cable's angles are written to
    a contiguous row, so the result is an (n, 3) view in Fortran order.

    Args:
        alpha_rad, beta_rad: 1-D arrays of equal length n, rad.
        geometry: a neck with a == b.

    Returns:
        Array of shape (n, 3).
    """
    if not geometry.symmetric:
        raise ValueError("motor_angles: needs a == b; use cable_lengths (Eq. 4.11) otherwise")
    a = np.asarray(alpha_rad, float).reshape(-1)
    b = np.asarray(beta_rad, float).reshape(-1)
    k_len, k_rad, cphi, sphi = _chord_coefficients(geometry)
    w = np.multiply(a, 0.25)
    np.tan(w, out=w)                                    # tau = tan(alpha/4)
    d = np.multiply(w, w)
    d += 1.0
    h = np.divide(w, d, out=w)
    h *= 2.0                                            # sin(alpha/2) = 2 tau / (1 + tau^2)
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.divide(h, a, out=d)
    ratio *= 2.0                                        # sinc(alpha/2) = sin(alpha/2) / (alpha/2)
    np.copyto(ratio, 1.0, where=(a == 0.0))             # its limit at alpha = 0
    mean = np.subtract(1.0, ratio, out=ratio)
    mean *= k_len                                       # L0 (1 - sinc(alpha/2)) / r
    t = np.multiply(b, 0.5)
    np.tan(t, out=t)                                    # t = tan(beta/2)
    t2 = np.multiply(t, t)
    den = np.add(t2, 1.0)
    inv = np.multiply(h, k_rad)
    inv /= den                                          # (2a/r) h / (1 + t^2)
    u = np.subtract(1.0, t2, out=t2)
    u *= inv                                            # (2a/r) h cos(beta)
    v = np.multiply(t, 2.0, out=t)
    v *= inv                                            # (2a/r) h sin(beta)
    out = np.empty((3, a.shape[0]))
    for i in range(3):
        row = out[i]
        np.multiply(u, cphi[i], out=row)
        np.multiply(v, sphi[i], out=den)
        row += den
        row += mean
    return out.T


def motor_angles_scalar(alpha_rad: float, beta_rad: float,
                        geometry: NeckGeometry) -> tuple[float, float, float]:
    """The same as :func:`motor_angles` for one pose, with the ``math`` module (low latency)."""
    k_len, k_rad, cphi, sphi = _chord_coefficients_cached(geometry)
    h = math.sin(0.5 * alpha_rad)
    mean = k_len * (1.0 - (h / (0.5 * alpha_rad) if alpha_rad != 0.0 else 1.0))
    u = k_rad * h * math.cos(beta_rad)
    v = k_rad * h * math.sin(beta_rad)
    return (mean + u * cphi[0] + v * sphi[0],
            mean + u * cphi[1] + v * sphi[1],
            mean + u * cphi[2] + v * sphi[2])


@functools.lru_cache(maxsize=64)
def _chord_coefficients_cached(geometry: NeckGeometry):
    # Geometries are frozen (hashable) and few; the scalar IK path calls this per pose.
    k_len, k_rad, cphi, sphi = _chord_coefficients(geometry)
    return (k_len, k_rad, tuple(cphi.tolist()), tuple(sphi.tolist()))


class ForwardResult(NamedTuple):
    """Pose from cable lengths or motor angles.

    Attributes:
        inclination_rad: alpha, rad.
        orientation_rad: beta in [0, 2 pi), rad; NaN where alpha == 0 (undefined).
        residual: how far the input is from any constant-curvature pose, m of
            cable length (the mean-length identity of the closed form for the
            closed form; the RMS fit residual of Equation 4.11 for Newton).
    """

    inclination_rad: np.ndarray
    orientation_rad: np.ndarray
    residual: np.ndarray


def _pose_from_z(zx: np.ndarray, zy: np.ndarray, scale: float) -> tuple[np.ndarray, np.ndarray]:
    mag = np.hypot(zx, zy)
    s = np.minimum(mag * scale, 1.0)
    alpha_rad = 2.0 * np.arcsin(s)
    beta_rad = np.where(mag > 0.0, np.mod(np.arctan2(zy, zx), 2.0 * np.pi), np.nan)
    return alpha_rad, beta_rad


def forward_from_motor_angles(theta_rad: ArrayLike, geometry: NeckGeometry) -> ForwardResult:
    """Direct kinematics from motor angles (rad), a = b, closed form.

    With w = sum_i theta_i exp(j phi_i) = (3 a / r) sin(alpha/2) exp(j beta): the
    constant part of theta_i cancels in the sum, so the pose comes from the
    differences and keeps full precision at small inclinations.

    Args:
        theta_rad: array (..., 3), rad.

    Returns:
        :class:`ForwardResult`; the residual is in m of cable length.
    """
    if not geometry.symmetric:
        raise ValueError("forward_from_motor_angles: needs a == b; use forward_kinematics_newton")
    th = np.asarray(theta_rad, float)
    if th.shape[-1] != 3:
        raise ValueError(f"theta: expected shape (..., 3), got {th.shape}")
    phi_rad = np.asarray(geometry.cable_angles_rad)
    c, s = np.cos(phi_rad), np.sin(phi_rad)
    t1, t2, t3 = th[..., 0], th[..., 1], th[..., 2]
    zx = t1 * c[0] + t2 * c[1] + t3 * c[2]
    zy = t1 * s[0] + t2 * s[1] + t3 * s[2]
    r, a_r, L0 = geometry.winch_radius_m, geometry.base_radius_m, geometry.length_m
    half_sin = np.minimum(np.hypot(zx, zy) * (r / (3.0 * a_r)), 1.0)  # sin(alpha/2)
    half = np.arcsin(half_sin)
    alpha_rad = 2.0 * half
    beta_rad = np.arctan2(zy, zx)
    beta_rad += np.where(beta_rad < 0.0, 2.0 * np.pi, np.where(half_sin > 0.0, 0.0, np.nan))
    # Mean identity: mean(theta) = L0 (1 - sinc(alpha/2)) / r, with sinc(alpha/2) =
    # sin(alpha/2) / (alpha/2) from the values above (no further trigonometry).
    sinc = np.divide(half_sin, half, out=np.ones_like(half), where=half > 0.0)
    residual = r * ((t1 + t2 + t3) * (1.0 / 3.0)) - L0 * (1.0 - sinc)
    return ForwardResult(alpha_rad, beta_rad, residual)


def forward_kinematics(lengths: ArrayLike, geometry: NeckGeometry) -> ForwardResult:
    """Direct kinematics from cable lengths (m), any a and b.

    For a = b the closed form of the module docstring (beta = arg(-z),
    sin(alpha/2) = |z|/(3a)); otherwise :func:`forward_kinematics_newton`.
    """
    L = np.asarray(lengths, float)
    if L.shape[-1] != 3:
        raise ValueError(f"lengths: expected shape (..., 3), got {L.shape}")
    if not geometry.symmetric:
        return forward_kinematics_newton(L, geometry)
    theta_rad = motor_angles_from_lengths(L, rest_cable_length(geometry), geometry.winch_radius_m)
    return forward_from_motor_angles(theta_rad, geometry)


def forward_kinematics_newton(
    lengths: ArrayLike, geometry: NeckGeometry, tol: float = 1e-15, max_iter: int = 50
) -> ForwardResult:
    """Direct kinematics by Gauss-Newton on Equation 4.11 (any a, b).

    Three equations, two unknowns: the least-squares pose. See
    :func:`forward_newton` for the method.

    Returns:
        :class:`ForwardResult`; the residual is the RMS length misfit, m.
    """
    return forward_newton(lengths, lambda a, b, idx: cable_lengths(a, b, geometry), geometry,
                          tol=tol, max_iter=max_iter)


def forward_newton(
    lengths: ArrayLike,
    lengths_fn,
    geometry: NeckGeometry,
    tol: float = 1e-15,
    max_iter: int = 50,
) -> ForwardResult:
    """Invert any smooth cable-length model by Gauss-Newton.

    ``lengths_fn(alpha, beta, index) -> (m, 3)`` gives the model's lengths for the
    poses of rows ``index`` of the input (so per-pose parameters such as the
    payload can be looked up).

    The unknowns are the tilt vector (u, v) = alpha (cos beta, sin beta), which is
    smooth through alpha = 0 where (alpha, beta) is singular. The start is the
    closed form of the CC model with the mean anchor radius; the iteration is the
    shared :func:`neckid.kinematics.newton.gauss_newton` (central-difference
    Jacobian, per-pose steps, a rank-deficient pose takes its minimum-norm step).
    Used for a != b (Eq. 4.11) and for the spring neck, whose lengths come from
    its static model. ``lengths_fn`` is called with all the difference
    directions stacked into one batch, so its rows must not depend on each other.

    Returns:
        :class:`ForwardResult`; the residual is the RMS length misfit, m.
    """
    L = np.asarray(lengths, float)
    shape = L.shape[:-1]
    L = L.reshape(-1, 3)
    mean_r = 0.5 * (geometry.base_radius_m + geometry.platform_radius_m)
    phi_rad = np.asarray(geometry.cable_angles_rad)
    zx = -(L @ np.cos(phi_rad))
    zy = -(L @ np.sin(phi_rad))
    a0, b0 = _pose_from_z(zx, zy, 1.0 / (3.0 * mean_r))
    b0 = np.nan_to_num(b0)
    uv = np.stack([a0 * np.cos(b0), a0 * np.sin(b0)], axis=-1)

    def lengths_of(uv_: np.ndarray, idx: np.ndarray) -> np.ndarray:
        al = np.hypot(uv_[:, 0], uv_[:, 1])
        be = np.arctan2(uv_[:, 1], uv_[:, 0])
        return np.asarray(lengths_fn(al, be, idx), float)

    sol = gauss_newton(lambda idx, x: lengths_of(x, idx) - L[idx], uv, np.full(2, 1e-7),
                       tol=tol, max_iter=max_iter, stacked=False)
    uv = sol.x
    alpha_rad = np.hypot(uv[:, 0], uv[:, 1])
    beta_rad = np.where(alpha_rad > 0, np.mod(np.arctan2(uv[:, 1], uv[:, 0]), 2 * np.pi), np.nan)
    res = sol.residual
    rms = np.sqrt(np.mean(res * res, axis=-1))
    return ForwardResult(alpha_rad.reshape(shape), beta_rad.reshape(shape), rms.reshape(shape))
