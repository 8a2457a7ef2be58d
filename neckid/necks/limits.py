"""The neck's safety limits, and the one check of motor angles against them.

The limits belong to the neck (``configs/necks/NAME.yaml``, key ``limits``): the
IK, the virtual neck and the hardware layer all read them from the geometry,
so a target the IK accepts is one the drives accept too.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from neckid.configio import PosFloat, schema
from neckid.errors import InputError

__all__ = ["Limits", "validate_motor_angles"]


@schema
class Limits:
    """Safety limits of one neck.

    Attributes:
        motor_position_max_rad: |theta_i| at the winch shaft, rad. The drives'
            software position limits (CiA 402 object 0x607D) are set from it.
        payload_max_kg: the largest payload the neck is rated for, kg.
        motor_velocity_max_rad_s: the largest winch speed a target sequence may
            ask for, rad/s (the rate limit of streamed set-points).
    """

    motor_position_max_rad: PosFloat = 8.0
    payload_max_kg: PosFloat = 3.0
    motor_velocity_max_rad_s: PosFloat = 20.0


def validate_motor_angles(theta_rad: ArrayLike, limits: Limits, *, copy: bool = True) -> np.ndarray:
    """Motor angles as an (n, 3) float array, finite and within the neck's limits.

    This is the one check every motor target passes before it can be sent
    (IK output, twin command, CAN set-point).

    Args:
        theta_rad: (3,) or (n, 3), rad.
        limits: the neck's limits.
        copy: True (default): the result is an array of its own, which later changes
            to ``theta_rad`` do not reach (a set-point a driver keeps). False: a
            float64 ndarray is checked and returned as it is, for a caller that owns
            it (the IK's fresh batch output: a copy of a 1e6-pose batch costs more
            than the check, most of it in page faults of the new memory).

    Raises:
        InputError: naming the motor (1..3), the command index, the value and the
            limit: non-numbers, a wrong shape, NaN/inf, or |theta| above
            ``limits.motor_position_max_rad``.
    """
    try:
        th = np.array(theta_rad, dtype=float, copy=True if copy else None)
    except (TypeError, ValueError):
        raise InputError(f"motor angles: expected numbers, got {theta_rad!r}") from None
    if th.ndim == 1:
        th = th[None, :]
    if th.ndim != 2 or th.shape[1] != 3:
        raise InputError(f"motor angles: expected shape (3,) or (n, 3), got {np.shape(theta_rad)}")
    limit = limits.motor_position_max_rad
    # One pass each for max and min and no temporary array: NaN propagates through both and
    # fails the comparison, so only a bad batch pays for the naming checks below.
    if th.size == 0 or (th.max() <= limit and th.min() >= -limit):
        return th
    bad = ~np.isfinite(th)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise InputError(f"motor angle {j + 1} = {float(th[i, j])} (command {i}): must be a finite number")
    over = np.abs(th) > limit
    if over.any():
        i, j = np.argwhere(over)[0]
        raise InputError(
            f"motor angle {j + 1} = {float(th[i, j])} rad (command {i}): beyond the neck's "
            f"position limit of +-{limit} rad"
        )
    return th
