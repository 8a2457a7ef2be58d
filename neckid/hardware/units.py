"""Drive units to SI at the winch shaft: the one place that converts them.

An iPOS drive counts encoder edges of its motor: lines x 4 (quadrature) per motor
turn, and the gear (24:1 on the final neck) between the motor and the winch. So
one winch-shaft radian is ``lines * 4 * gear / (2 pi)`` counts (49152 counts per
turn on the final neck: 7822.9 counts/rad, 1.28e-4 rad a count). Positions
(0x6064, 0x607A, 0x607D) are in counts, velocities (0x606C, 0x6081) in counts/s,
accelerations (0x6083) in counts/s^2, currents (0x6078) in thousandths of the
rated current (0x6075, mA).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from neckid.errors import InputError
from neckid.hardware.config import HardwareConfig
from neckid.units import TWO_PI

__all__ = ["counts_per_rad", "rad_to_counts", "counts_to_rad", "INT32_MAX"]

#: The largest position a CiA 402 INTEGER32 object holds, counts.
INT32_MAX = 2**31 - 1


def counts_per_rad(config: HardwareConfig) -> float:
    """Encoder counts per radian at the winch shaft."""
    return config.counts_per_turn / TWO_PI


def rad_to_counts(theta_rad: ArrayLike, config: HardwareConfig) -> np.ndarray:
    """Angles at the winch shaft (rad) to whole drive counts (int64, nearest).

    Raises:
        InputError: a non-finite angle or one beyond an INTEGER32 position.
    """
    th = np.asarray(theta_rad, dtype=float)
    if not np.isfinite(th).all():
        raise InputError(f"angle {th.tolist()} rad: must be finite to become drive counts")
    c = np.rint(th * counts_per_rad(config))
    if (np.abs(c) > INT32_MAX).any():
        raise InputError(f"angle {th.tolist()} rad: beyond the drive's INTEGER32 position range")
    return c.astype(np.int64)


def counts_to_rad(counts: ArrayLike, config: HardwareConfig) -> np.ndarray:
    """Drive counts (or counts/s, counts/s^2) to rad (rad/s, rad/s^2) at the winch shaft."""
    return np.asarray(counts, dtype=float) / counts_per_rad(config)
