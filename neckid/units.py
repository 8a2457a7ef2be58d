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

__all__ = ["DEG2RAD", "MAX_ANGLE_DEG", "RAD2DEG", "STANDARD_GRAVITY", "TWO_PI", "wrap_deg"]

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


def wrap_deg(angle_deg: ArrayLike, name: str = "orientation_deg") -> np.ndarray:
    """Angles wrapped exactly into [0, 360) degrees.

    ``np.fmod`` is exact in IEEE arithmetic, so no precision is lost by the wrap
    itself; a negative remainder is shifted by 360, and a result that rounds to
    360.0 (e.g. -1e-20) becomes 0.0.

    Raises:
        InputError: a non-finite value, or |angle| above :data:`MAX_ANGLE_DEG`
            (the first offending value and its index are named).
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
        raise InputError(f"{name}={float(flat[i])} (index {i}): must be a finite number")
    big = np.abs(flat) > MAX_ANGLE_DEG
    if big.any():
        i = int(np.flatnonzero(big)[0])
        raise InputError(
            f"{name}={float(flat[i]):g} (index {i}): magnitude above {MAX_ANGLE_DEG:.0f} deg, "
            "too large to keep 1e-6 deg precision")
    w = np.fmod(a, 360.0)
    w = np.where(w < 0.0, w + 360.0, w)
    return np.where(w >= 360.0, 0.0, w) + 0.0  # + 0.0 turns -0.0 into 0.0
