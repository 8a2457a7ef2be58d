"""Loads on the platform: three one-sided cables and gravity (thesis Section 4.1, Eq. 4.11).

Cable i runs straight from A_i (base) to B_i (platform). It is a stiff
one-sided spring, T_i = k max(0, l_i - l_free_i), l_i = |A_i - (p + R B_i)|, so a
slack cable carries exactly zero tension and a taut one stretches (the cable
stretch imperfection); the complementarity T_i >= 0, T_i (l_i - l_free_i) >= 0 is
then built in. Its force on the platform is T_i (A_i - B_i) / l_i.

Gravity acts on the platform (mass m_p at height h_p above the platform's
centre, along its axis) and on the payload (mass m at the platform-frame point
(x, y, h)), both in the platform frame; the link's own weight is a distributed
load of the rod (see :mod:`neckid.twin.rod`).

All functions are vectorised over a batch of n platforms.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["CableState", "cable_state", "platform_wrench"]


class CableState(NamedTuple):
    """Cable geometry and tension for a batch of platform poses.

    Attributes:
        lengths_m: (n, 3) geometric lengths |A_i - B_i|.
        tensions_n: (n, 3), >= 0.
        forces_n: (n, 3, 3) force of cable i on the platform, rows i.
        attach_m: (n, 3, 3) the points B_i in the base frame.
    """

    lengths_m: np.ndarray
    tensions_n: np.ndarray
    forces_n: np.ndarray
    attach_m: np.ndarray


def cable_state(position: np.ndarray, rotation: np.ndarray, base_anchors: np.ndarray,
                platform_anchors: np.ndarray, free_lengths: np.ndarray,
                stiffness_n_m: float) -> CableState:
    """Cable lengths, tensions and forces (see the module docstring).

    Args:
        position: (n, 3) platform centre p, m.
        rotation: (n, 3, 3) platform rotation R.
        base_anchors: (3, 3) A_i, rows i, m.
        platform_anchors: (3, 3) B_i in the platform frame, m.
        free_lengths: (n, 3) unstretched cable lengths, m.
        stiffness_n_m: k, N/m.
    """
    arm = np.einsum("nij,kj->nki", rotation, platform_anchors)  # R B_k, (n, 3, 3)
    attach = position[:, None, :] + arm
    d = base_anchors[None, :, :] - attach
    length = np.sqrt(np.einsum("nki,nki->nk", d, d))
    tension = stiffness_n_m * np.maximum(length - free_lengths, 0.0)
    forces = d * (tension / length)[..., None]
    return CableState(length, tension, forces, attach)


def platform_wrench(position: np.ndarray, rotation: np.ndarray, cables: CableState,
                    gravity: np.ndarray, platform_mass_kg: float, platform_com_m: np.ndarray,
                    payload_kg: np.ndarray, payload_com_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Total external force and moment (about the platform centre) on the platform.

    Args:
        position, rotation: platform pose, (n, 3) and (n, 3, 3).
        cables: from :func:`cable_state` at the same pose.
        gravity: (3,) gravity vector, m/s^2.
        platform_mass_kg: m_p; platform_com_m: (3,) its centre of mass, platform frame.
        payload_kg: (n,) payload; payload_com_m: (3,) its centre of mass, platform frame.

    Returns:
        (force (n, 3), moment (n, 3)), N and N m.
    """
    arm = cables.attach_m - position[:, None, :]
    F = cables.forces_n.sum(axis=1)
    M = np.cross(arm, cables.forces_n).sum(axis=1)
    wp = platform_mass_kg * gravity
    wl = payload_kg[:, None] * gravity[None, :]
    cp = rotation @ platform_com_m
    cl = rotation @ payload_com_m
    F = F + wp + wl
    M = M + np.cross(cp, wp) + np.cross(cl, wl)
    return F, M
