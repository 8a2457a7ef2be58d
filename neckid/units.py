"""Physical constants and unit conversions: the one place that defines them.

neckid computes in SI units (m, rad, kg, N, s). Degrees appear only at the edges
(CLI, CSV columns, YAML trajectories, plots), always in names ending ``_deg``.
Multiply degrees by :data:`DEG2RAD` to get radians, radians by :data:`RAD2DEG`
to get degrees; never define a local ``_DEG`` whose direction a reader has to
guess.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from neckid.errors import InputError

__all__ = ["DEG2RAD", "MAX_ANGLE_DEG", "RAD2DEG", "STANDARD_GRAVITY", "TWO_PI", "wrap_deg",
           "wrap_deg_scalar"]

#: Radians per degree (pi / 180): ``angle_rad = angle_deg * DEG2RAD``.
DEG2RAD = math.pi / 180.0
#: Degrees per radian (180 / pi): ``angle_deg = angle_rad * RAD2DEG``.
RAD2DEG = 180.0 / math.pi
#: Standard gravity g0, m/s^2 (CGPM 1901, exact by definition).
STANDARD_GRAVITY = 9.80665
#: One full turn, rad.
TWO_PI = 2.0 * math.pi

#: The largest |angle| in degrees accepted at an edge: above it, float64 can no
#: longer keep 1e-6 degree resolution (its spacing at 2**32 is 9.5e-7), so the
#: value cannot mean what the user typed.
MAX_ANGLE_DEG = 2.0**32


def _index(a: np.ndarray, i: int) -> str:
    """Where a bad value sits, for a message: nothing for a single number."""
    return "" if a.ndim == 0 else f" (index {i})"


def wrap_deg(angle_deg: ArrayLike, name: str = "orientation_deg") -> np.ndarray:
    """Angles wrapped exactly into [0, 360) degrees.

    ``np.fmod`` is exact in IEEE arithmetic, so no precision is lost by the wrap
    itself; a negative remainder is shifted by 360, and a result that rounds to
    360.0 (e.g. -1e-20) becomes 0.0.

    Raises:
        InputError: a non-finite value, or |angle| above :data:`MAX_ANGLE_DEG`
            (the first offending value is named, and its index unless the input is
            a single number).
    """
    a = np.asarray(angle_deg, dtype=float)
    if a.size:
        # The common case (every angle already in [0, 360), which NaN fails) costs two
        # reductions instead of the wrap's temporaries: the IK's validated batch path
        # runs through here (neckid bench kinematics).
        lo, hi = a.min(), a.max()
        if lo >= 0.0 and hi < 360.0:
            return a + 0.0  # + 0.0 turns -0.0 into 0.0
    flat = a.reshape(-1)
    bad = ~np.isfinite(flat)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"{name}={float(flat[i])}{_index(a, i)}: must be a finite number")
    big = np.abs(flat) > MAX_ANGLE_DEG
    if big.any():
        i = int(np.flatnonzero(big)[0])
        raise InputError(
            f"{name}={float(flat[i]):g}{_index(a, i)}: magnitude above {MAX_ANGLE_DEG:.0f} deg, "
            "too large to keep 1e-6 deg precision")
    w = np.fmod(a, 360.0)
    w = np.where(w < 0.0, w + 360.0, w)
    return np.where(w >= 360.0, 0.0, w) + 0.0  # + 0.0 turns -0.0 into 0.0


def wrap_deg_scalar(angle_deg: float, name: str = "orientation_deg") -> float:
    """:func:`wrap_deg` of one Python float, as a float: the same value bit for bit.

    The single-pose path of the IK (:func:`neckid.ik.base.validate_pose`) wraps
    here without an array: ``math.fmod`` is the same exact IEEE remainder as
    ``np.fmod``, followed by the same two corrections. A value :func:`wrap_deg`
    refuses goes to it, so the error and its message are its own.

    Raises:
        InputError: as :func:`wrap_deg` (a non-finite value, |angle| above
            :data:`MAX_ANGLE_DEG`).
    """
    if 0.0 <= angle_deg < 360.0:  # NaN fails here and below
        return angle_deg + 0.0
    if not -MAX_ANGLE_DEG <= angle_deg <= MAX_ANGLE_DEG:
        return float(wrap_deg(angle_deg, name))  # raises, with its message
    w = math.fmod(angle_deg, 360.0)
    if w < 0.0:
        w += 360.0
    if w >= 360.0:  # a tiny negative remainder rounds to 360
        w = 0.0
    return w + 0.0
