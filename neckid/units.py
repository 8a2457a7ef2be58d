"""Physical constants and unit conversions: the one place that defines them.

neckid computes in SI units (m, rad, kg, N, s). Degrees appear only at the edges
(CLI, CSV columns, YAML trajectories, plots), always in names ending ``_deg``.
Multiply degrees by :data:`DEG2RAD` to get radians, radians by :data:`RAD2DEG`
to get degrees; never define a local ``_DEG`` whose direction a reader has to
guess.
"""

from __future__ import annotations

import math

__all__ = ["DEG2RAD", "RAD2DEG", "STANDARD_GRAVITY", "TWO_PI"]

#: Radians per degree (pi / 180): ``angle_rad = angle_deg * DEG2RAD``.
DEG2RAD = math.pi / 180.0
#: Degrees per radian (180 / pi): ``angle_deg = angle_rad * RAD2DEG``.
RAD2DEG = 180.0 / math.pi
#: Standard gravity g0, m/s^2 (CGPM 1901, exact by definition).
STANDARD_GRAVITY = 9.80665
#: One full turn, rad.
TWO_PI = 2.0 * math.pi
