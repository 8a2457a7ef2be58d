"""A trajectory: a sequence of (commanded pose, payload, dwell) at one sample rate.

Design card: "Trajectory: a sequence of (pose, payload, dwell), from a config".
A pose is (inclination, orientation) in degrees, the inputs of the IK interface;
the payload in kg; the dwell is how long the pose is held, s. The sample rate is
the rate at which the settled pose is sampled (thesis Section 5.3: 2 s at 50 Hz
gives 100 samples per pose).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from neckid.errors import ConfigError

__all__ = ["Trajectory"]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """An immutable, validated sequence of held poses.

    Attributes:
        name: the id recorded in logs and datasets (e.g. ``"thesis-grid"``).
        poses: array (n, 2), deg: inclination in column 0, orientation in column 1
            (orientation in [0, 360)).
        payload_kg: array (n,), kg, >= 0.
        dwell_s: array (n,), s, > 0: how long each pose is held.
        sample_rate_hz: rate of the samples taken while a pose is held, Hz.
        description: one line for humans.
        config: the resolved config this trajectory was built from (written into
            every log and dataset that uses it, so a run can be repeated).
    """

    name: str
    poses: np.ndarray
    payload_kg: np.ndarray
    dwell_s: np.ndarray
    sample_rate_hz: float
    description: str = ""
    config: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        poses = np.array(self.poses, dtype=float).reshape(-1, 2) if np.size(self.poses) else np.zeros((0, 2))
        n = poses.shape[0]
        if n == 0:
            raise ConfigError(f"trajectory {self.name!r}: has no poses")
        payload = np.broadcast_to(np.asarray(self.payload_kg, dtype=float), (n,)).copy()
        dwell = np.broadcast_to(np.asarray(self.dwell_s, dtype=float), (n,)).copy()
        for key, arr in (("poses", poses), ("payload_kg", payload), ("dwell_s", dwell)):
            if not np.isfinite(arr).all():
                raise ConfigError(f"trajectory {self.name!r}: {key} has non-finite values")
        if poses[:, 0].min() < 0.0:
            i = int(np.argmin(poses[:, 0]))
            raise ConfigError(
                f"trajectory {self.name!r}: inclination_deg={poses[i, 0]!r} (pose {i}) must be >= 0")
        if payload.min() < 0.0:
            i = int(np.argmin(payload))
            raise ConfigError(
                f"trajectory {self.name!r}: payload_kg={payload[i]!r} (pose {i}) must be >= 0")
        if dwell.min() <= 0.0:
            i = int(np.argmin(dwell))
            raise ConfigError(
                f"trajectory {self.name!r}: dwell_s={dwell[i]!r} (pose {i}) must be > 0")
        rate = float(self.sample_rate_hz)
        if not math.isfinite(rate) or rate <= 0.0:
            raise ConfigError(
                f"trajectory {self.name!r}: sample_rate_hz={self.sample_rate_hz!r} must be > 0")
        poses[:, 1] = np.mod(poses[:, 1], 360.0)
        for arr in (poses, payload, dwell):
            arr.setflags(write=False)
        object.__setattr__(self, "poses", poses)
        object.__setattr__(self, "payload_kg", payload)
        object.__setattr__(self, "dwell_s", dwell)
        object.__setattr__(self, "sample_rate_hz", rate)

    # -- derived quantities -------------------------------------------------------------
    @property
    def n_poses(self) -> int:
        return int(self.poses.shape[0])

    @property
    def inclination_deg(self) -> np.ndarray:
        return self.poses[:, 0]

    @property
    def orientation_deg(self) -> np.ndarray:
        return self.poses[:, 1]

    @property
    def samples_per_pose(self) -> np.ndarray:
        """Samples taken while each pose is held, round(dwell * rate), array (n,) int."""
        return np.rint(self.dwell_s * self.sample_rate_hz).astype(np.int64)

    @property
    def n_samples(self) -> int:
        return int(self.samples_per_pose.sum())

    @property
    def start_s(self) -> np.ndarray:
        """Time each pose is commanded, from the start of the run, s, array (n,)."""
        return np.concatenate([[0.0], np.cumsum(self.dwell_s)[:-1]])

    @property
    def duration_s(self) -> float:
        return float(self.dwell_s.sum())

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able summary: name, config, counts (for log and dataset metadata)."""
        return {
            "name": self.name,
            "description": self.description,
            "n_poses": self.n_poses,
            "n_samples": self.n_samples,
            "duration_s": self.duration_s,
            "sample_rate_hz": self.sample_rate_hz,
            "config": self.config,
        }

    def __repr__(self) -> str:
        return (f"Trajectory({self.name!r}, {self.n_poses} poses, {self.duration_s:g} s, "
                f"{self.sample_rate_hz:g} Hz)")
