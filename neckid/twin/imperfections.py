"""The as-built neck: nominal geometry plus seeded manufacturing offsets.

A real neck differs from its drawing; the constant-curvature model ignores that.
Drawn once per :class:`~neckid.twin.neck.VirtualNeck` from its seed (numpy
``Generator``), so the same seed gives the same neck:

* base and platform anchor points A_i, B_i moved in their planes by
  N(0, ``anchor_offset_std_m``) per axis;
* each winch radius scaled by ``winch_radius_scale`` (1 + N(0, ``winch_radius_rel_std``)).

The cables are assumed zeroed at assembly on the straight neck: the free length
at motor angle 0 is the as-built geometric length |B_i - A_i| of the straight,
unloaded neck (minus ``pretension_m``), so the as-built neck stands straight at
zero motor angles whatever its offsets.
(With ``cables.zero_under_payload`` the statics take up the slack the payload's
weight leaves at zero motor angles: :func:`neckid.twin.statics.loaded_zero_slack_m`.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from neckid.kinematics.constant_curvature import anchor_points
from neckid.necks.geometry import NeckGeometry
from neckid.twin.config import CableConfig, ImperfectionConfig

__all__ = ["AsBuilt", "as_built"]


@dataclass(frozen=True)
class AsBuilt:
    """Anchor points and winch radii of one as-built neck (SI).

    Attributes:
        base_anchors_m: (3, 3) A_i in the base frame (rows i).
        platform_anchors_m: (3, 3) B_i in the platform frame.
        winch_radii_m: (3,) r_i.
        zero_free_lengths_m: (3,) cable free lengths at motor angle 0.
    """

    base_anchors_m: np.ndarray
    platform_anchors_m: np.ndarray
    winch_radii_m: np.ndarray
    zero_free_lengths_m: np.ndarray


def as_built(geometry: NeckGeometry, imperfections: ImperfectionConfig, cables: CableConfig,
             rng: np.random.Generator) -> AsBuilt:
    """Draw the manufacturing offsets of one neck (the draws happen even at std 0,
    so changing one std does not reshuffle the others)."""
    phi_rad = np.asarray(geometry.cable_angles_rad)
    A = anchor_points(geometry.base_radius_m, phi_rad)
    B = anchor_points(geometry.platform_radius_m, phi_rad)
    dA = rng.standard_normal((3, 2)) * imperfections.anchor_offset_std_m
    dB = rng.standard_normal((3, 2)) * imperfections.anchor_offset_std_m
    dr = rng.standard_normal(3) * imperfections.winch_radius_rel_std
    A[:, :2] += dA
    B[:, :2] += dB
    r = geometry.winch_radius_m * imperfections.winch_radius_scale * (1.0 + dr)
    top = B + np.array([0.0, 0.0, geometry.length_m])
    zero = np.linalg.norm(top - A, axis=1) - cables.pretension_m
    return AsBuilt(A, B, r, zero)
