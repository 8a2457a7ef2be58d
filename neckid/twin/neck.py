"""The virtual neck: a physics-based digital twin.

:class:`VirtualNeck` holds one as-built neck (geometry, config, seeded
manufacturing offsets) and offers the two ways to run it:

* :meth:`VirtualNeck.settle`: the batched quasi-static forward map, motor
  angles and payload to the settled pose, tensions and shape;
* :meth:`VirtualNeck.simulator`: a time-stepped simulation with drives,
  encoders and IMU (:class:`neckid.twin.simulator.NeckSimulator`).
"""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from neckid.necks.geometry import NeckGeometry
from neckid.necks.limits import validate_motor_angles
from neckid.necks.presets import get_neck
from neckid.twin.config import TwinConfig, load_twin_config
from neckid.twin.imperfections import AsBuilt, as_built
from neckid.twin.statics import SettleResult, loaded_zero_slack_m, rod_params, settle, validate_payload

__all__ = ["VirtualNeck"]


class VirtualNeck:
    """One virtual neck.

    Args:
        geometry: a :class:`NeckGeometry` or a preset name (kinds soft-link, spring).
        config: the twin's config; None loads ``configs/twin/<neck name>.yaml``
            (built-in defaults when there is none).
        seed: seeds the manufacturing offsets and, through :meth:`simulator`,
            the IMU noise. Same seed, same numbers.
    """

    def __init__(self, geometry: NeckGeometry | str, config: TwinConfig | None = None,
                 seed: int = 0) -> None:
        self.geometry = get_neck(geometry)
        self.config = config if config is not None else load_twin_config(self.geometry.name)
        self.config.check_neck(self.geometry.name)
        self.seed = int(seed)
        rng = np.random.default_rng([self.seed, 0])
        self.built: AsBuilt = as_built(self.geometry, self.config.imperfections,
                                       self.config.cables, rng)
        self.rod = rod_params(self.geometry, self.config)
        self._zero_slack: dict[float, np.ndarray] = {}  # payload -> (3,) m, cables.zero_under_payload

    def __repr__(self) -> str:
        return f"VirtualNeck({self.geometry.name!r}, seed={self.seed})"

    def settle(self, motor_angles_rad: ArrayLike, payload_kg: ArrayLike = 0.0, *,
               warm_start: SettleResult | tuple[np.ndarray, np.ndarray] | None = None,
               keep_shape: bool = False, check_tension: bool = True,
               free_length_offsets_m: np.ndarray | None = None,
               tip_moment_n_m: np.ndarray | None = None, within_limits: bool = True) -> SettleResult:
        """Settled pose for motor angles (3,) or (n, 3), rad, and payloads (scalar or (n,)), kg.

        ``within_limits`` False: the angles are where the motors are, not a command
        (the simulator's own motion, which a motor past the drives' software limit
        may leave beyond the position limit until its drive faults); only their
        shape and finiteness are checked then.

        Raises:
            InputError: NaN/inf, an angle beyond the neck's position limit
                (``geometry.limits.motor_position_max_rad``), a command that would
                stretch a cable past ``cables.max_tension_n`` (or wind it in past
                its length), a negative payload or one above
                ``geometry.limits.payload_max_kg``.
        """
        limits = self.geometry.limits
        if not within_limits:
            # The one check with the position limit lifted (the motion is physical); the
            # largest float keeps NaN and inf refused.
            limits = replace(limits, motor_position_max_rad=sys.float_info.max)
        theta_rad = validate_motor_angles(motor_angles_rad, limits)
        pay = validate_payload(payload_kg, theta_rad.shape[0], limits.payload_max_kg)
        ws = None
        if warm_start is not None:
            ws = ((warm_start.base_force_n, warm_start.base_moment_n_m)
                  if isinstance(warm_start, SettleResult) else warm_start)
        slack = self._zero_slack_for(pay) if self.config.cables.zero_under_payload else None
        return settle(self.geometry, self.config, self.built, self.rod, theta_rad, pay,
                      free_length_offsets_m, ws, keep_shape, check_tension, tip_moment_n_m, slack)

    def _zero_slack_for(self, payload_kg: np.ndarray) -> np.ndarray:
        # One straight solve per payload for the neck's lifetime: a simulator settles
        # the same payload at every step.
        new = [p for p in np.unique(payload_kg) if float(p) not in self._zero_slack]
        if new:
            rows = loaded_zero_slack_m(self.geometry, self.config, self.built, self.rod, np.array(new))
            self._zero_slack.update({float(p): r for p, r in zip(new, rows)})
        return np.array([self._zero_slack[float(p)] for p in payload_kg]).reshape(-1, 3)

    def simulator(self, payload_kg: float = 0.0, dt_s: float | None = None):
        """A time-stepped simulation of this neck, seeded from the neck's seed."""
        from neckid.twin.simulator import NeckSimulator

        return NeckSimulator(self, payload_kg=payload_kg, dt_s=dt_s)
