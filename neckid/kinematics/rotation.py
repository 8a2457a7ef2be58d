"""Platform rotation R(alpha, beta) (thesis Equations 4.4 to 4.7).

R = Rz(beta) Ry(alpha) Rz(-beta): a tilt by the inclination alpha about the
horizontal axis perpendicular to the bending direction beta, with no twist about
the platform's own axis (psi = 0).

Deviation from the printed thesis: t12 is printed with (cos beta - 1); the
correct entry is (cos alpha - 1) cos beta sin beta. The expanded product (4.6)
has sin^2(theta) where sin^2(phi) belongs. Both are corrected here.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["rotation_matrix", "platform_normal"]


def rotation_matrix(alpha_rad: ArrayLike, beta_rad: ArrayLike) -> np.ndarray:
    """R(alpha, beta) of Equation 4.7, corrected.

    Args:
        alpha_rad: inclination, rad, any shape S.
        beta_rad: orientation, rad, broadcastable with ``alpha_rad``.

    Returns:
        Array of shape S + (3, 3).
    """
    a, b = np.broadcast_arrays(np.asarray(alpha_rad, float), np.asarray(beta_rad, float))
    ca, sa = np.cos(a), np.sin(a)
    cb, sb = np.cos(b), np.sin(b)
    R = np.empty(a.shape + (3, 3))
    R[..., 0, 0] = sb * sb + ca * cb * cb
    R[..., 0, 1] = (ca - 1.0) * cb * sb
    R[..., 0, 2] = sa * cb
    R[..., 1, 0] = R[..., 0, 1]
    R[..., 1, 1] = cb * cb + ca * sb * sb
    R[..., 1, 2] = sa * sb
    R[..., 2, 0] = -sa * cb
    R[..., 2, 1] = -sa * sb
    R[..., 2, 2] = ca
    return R


def platform_normal(alpha_rad: ArrayLike, beta_rad: ArrayLike) -> np.ndarray:
    """Unit normal of the platform in the base frame, the third column of R.

    n = (sin a cos b, sin a sin b, cos a), shape S + (3,).
    """
    a, b = np.broadcast_arrays(np.asarray(alpha_rad, float), np.asarray(beta_rad, float))
    sa = np.sin(a)
    return np.stack([sa * np.cos(b), sa * np.sin(b), np.cos(a)], axis=-1)
