"""The head's rocking: a second-order lag of the quasi-static pose (opt-in).

The thesis models the spring neck statically (Section 3.3: the spring as a
beam-column of bending rigidity beta_0, Eq. 3.4, loaded by the cables and the
platform weight m_0 g of Eq. 3.9), and so does the twin's statics
(:mod:`neckid.twin.statics`). The open-loop steps of the spring neck
(data/humasoft/three-necks-step/test_spring_*gr.csv) show more: after a fast
motor step the IMU inclination rings at 11 Hz (0.4 kg), 8.5 Hz (0.6 kg),
7.7 Hz (0.8 kg) and 6.4 Hz (1 kg), lightly damped (log decrement 0.14 to 0.16
per period, damping ratio about 0.025). This module adds that, and no more:

* the head (platform mass m_0 at ``loads.platform_com_height_m``, payload at
  ``loads.payload_com_height_m``, point masses) rocks about a pivot at depth
  ``c`` below the platform centre; under the thesis's constant-curvature
  kinematics (Section 3.3.2) the tip of a link of length L bent by alpha moves
  sideways by L alpha / 2, so the default pivot is c = L / 2, and
  I = m_0 (c + h_0)^2 + m (c + h)^2 (:func:`head_inertia`);
* the rotational stiffness K = dM / d alpha is that of the statics, linearised
  at the current equilibrium: the settled inclination under a small moment
  +-``probe_moment_n_m`` about the axis that tilts the head further
  (:func:`tilt_stiffness`), so it carries the spring, the taut cables and the
  gravity's softening (the loss of stiffness near the fold at 1 kg);
* the tilt vector x = alpha (cos beta, sin beta) of the head follows the
  equilibrium's x_eq through x'' + 2 zeta w x' + w^2 (x - x_eq) = 0,
  w = sqrt(K / I), discretised exactly (zero-order hold) at the IMU rate
  (:class:`HeadDynamics`).

Deviations from a full rigid-body model, stated: (1) the dynamics are a filter
on the equilibrium pose, so the drives' load and the encoders see the
quasi-static neck (the cable tensions do not ring); (2) one stiffness, that of
the tilt direction at the move's target, serves both components of the tilt
vector (the step excites the tilt direction); (3) K and w are updated when a
command moves the target equilibrium by more than ``update_deg`` or the payload
changes, not continuously. With ``dynamics.enabled: false`` (the default) none
of this runs and the twin is the quasi-static one, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from neckid.twin.config import DynamicsConfig

__all__ = ["HeadDynamics", "head_inertia", "natural_frequency_rad_s", "tilt_stiffness"]


def head_inertia(neck, payload_kg: float) -> float:
    """I of the head about its rocking pivot, kg m^2 (module docstring)."""
    from neckid.twin.statics import platform_mass_kg

    cfg = neck.config
    c = cfg.dynamics.pivot_depth_m
    c = 0.5 * neck.geometry.length_m if c is None else c
    m0 = platform_mass_kg(neck.geometry, cfg)
    return (m0 * (c + cfg.loads.platform_com_height_m) ** 2
            + float(payload_kg) * (c + cfg.loads.payload_com_height_m) ** 2)


def tilt_stiffness(neck, theta_rad: np.ndarray, payload_kg: float, state=None, *,
                   offsets_m: np.ndarray | None = None) -> float:
    """K = dM / d alpha of the statics at motor angles (3,) and payload, N m / rad.

    Central difference of the settled inclination under moments +-M about the
    horizontal axis u = (-sin beta, cos beta, 0) (the axis that tilts the head
    towards its orientation beta; beta = 0 at the straight pose), M =
    ``dynamics.probe_moment_n_m``, each solve warm-started from ``state`` (the
    unprobed equilibrium, solved here when None). Never below a thousandth of the
    bare spring's beta_0 / L (a fold: a finite, slow rocking, not a division by 0).
    """
    th = np.asarray(theta_rad, float).reshape(1, 3)
    if state is None:
        state = neck.settle(th, payload_kg, check_tension=False, free_length_offsets_m=offsets_m)
    b = float(np.nan_to_num(state.orientation_rad[-1]))
    m = neck.config.dynamics.probe_moment_n_m
    u = np.array([[-math.sin(b), math.cos(b), 0.0]])
    ws = (state.base_force_n[-1:], state.base_moment_n_m[-1:])
    both = neck.settle(np.repeat(th, 2, axis=0), payload_kg, check_tension=False,
                       warm_start=(np.repeat(ws[0], 2, axis=0), np.repeat(ws[1], 2, axis=0)),
                       free_length_offsets_m=None if offsets_m is None else np.repeat(offsets_m, 2, axis=0),
                       tip_moment_n_m=np.vstack([m * u, -m * u]))
    d_alpha = float(both.inclination_rad[0] - both.inclination_rad[1])
    floor = 1e-3 * neck.rod.bending_n_m2 / neck.rod.length_m
    return max(2.0 * m / d_alpha, floor) if d_alpha > 0 else floor


def natural_frequency_rad_s(stiffness_n_m_rad: float, inertia_kg_m2: float) -> float:
    """w = sqrt(K / I), rad/s."""
    return math.sqrt(stiffness_n_m_rad / inertia_kg_m2)


class HeadDynamics:
    """The head's tilt vector as a damped oscillator around the equilibrium (module docstring).

    Works on the sensed gravity direction d (unit (3,)): the tilt vector is
    x = alpha (d_x, d_y) / |(d_x, d_y)| with alpha = atan2(|(d_x, d_y)|, d_z);
    :meth:`filter` maps the equilibrium directions at the IMU instants to the
    rocking head's. State: x, x' (2,) each, and the discrete system (Phi, Gamma)
    of the current w and zeta at the sample period.
    """

    def __init__(self, config: DynamicsConfig, period_s: float) -> None:
        self.zeta = float(config.damping_ratio)
        self.period_s = float(period_s)
        self.omega: float | None = None
        self.x: np.ndarray | None = None
        self.v = np.zeros(2)
        self._phi = np.eye(2)
        self._gamma = np.zeros(2)

    def set_omega(self, omega_rad_s: float) -> None:
        """A new natural frequency w, rad/s (the state carries on)."""
        w = float(omega_rad_s)
        if w == self.omega:
            return
        self.omega = w
        a = np.array([[0.0, 1.0], [-w * w, -2.0 * self.zeta * w]])
        phi = expm(a * self.period_s)
        self._phi = phi
        # Zero-order hold of the input: Gamma = A^-1 (Phi - I) B, B = (0, w^2).
        self._gamma = np.linalg.solve(a, (phi - np.eye(2)) @ np.array([0.0, w * w]))

    def snapshot(self) -> tuple:
        return (None if self.x is None else self.x.copy(), self.v.copy(), self.omega)

    def restore(self, snap: tuple) -> None:
        x, v, w = snap
        self.x = None if x is None else x.copy()
        self.v = v.copy()
        if w is not None:
            self.set_omega(w)

    def filter(self, directions: np.ndarray) -> np.ndarray:
        """The head's directions (n, 3) for the equilibrium directions (n, 3), one per sample."""
        d = np.asarray(directions, float)
        n = d.shape[0]
        if n == 0 or self.omega is None:
            return d
        hor = np.hypot(d[:, 0], d[:, 1])
        alpha = np.arctan2(hor, d[:, 2])
        scale = np.where(hor > 0.0, alpha / np.where(hor > 0.0, hor, 1.0), 1.0)
        u = d[:, :2] * scale[:, None]
        if self.x is None:
            self.x = u[0].copy()
        (p00, p01), (p10, p11) = self._phi
        g0, g1 = self._gamma
        x0, x1 = self.x
        v0, v1 = self.v
        out = np.empty((n, 2))
        for k in range(n):
            # Each axis: (x, x')_k = Phi (x, x')_(k-1) + Gamma (u_k - x_eq offset 0).
            ux, uy = u[k]
            x0, v0 = p00 * x0 + p01 * v0 + g0 * ux, p10 * x0 + p11 * v0 + g1 * ux
            x1, v1 = p00 * x1 + p01 * v1 + g0 * uy, p10 * x1 + p11 * v1 + g1 * uy
            out[k, 0], out[k, 1] = x0, x1
        self.x = np.array([x0, x1])
        self.v = np.array([v0, v1])
        a = np.hypot(out[:, 0], out[:, 1])
        s = np.where(a > 0.0, np.sin(a) / np.where(a > 0.0, a, 1.0), 1.0)
        return np.column_stack([out * s[:, None], np.cos(a)])
