"""What a fitted model was trained on: its training domain.

A learned (or calibrated) model is only as good as the poses and payloads it saw;
outside them it extrapolates (for an MLP without any guarantee, thesis Section
5.5). The model folder records the domain (``config.json``, key
``training_domain``) and :meth:`neckid.ik.base.InverseKinematics.check_domain`
warns, or refuses when strict, outside it. Analytical models have no training
domain: their domain is the neck's workspace.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["TrainingDomain"]


def _range(values: ArrayLike) -> tuple[float, float] | None:
    v = np.asarray(values, dtype=float).reshape(-1)
    v = v[np.isfinite(v)]
    return (float(v.min()), float(v.max())) if v.size else None


@dataclass(frozen=True)
class TrainingDomain:
    """Ranges of the training data.

    Attributes:
        inclination_deg: (lo, hi), deg.
        payload_kg: (lo, hi), kg; None when the model does not take a payload.
        orientation_deg: (lo, hi) of the orientations seen, deg in [0, 360)
            (recorded, not checked: orientation is periodic).
        dataset_manifest_hash: the training dataset's manifest hash.
    """

    inclination_deg: tuple[float, float]
    payload_kg: tuple[float, float] | None = None
    orientation_deg: tuple[float, float] | None = None
    dataset_manifest_hash: str | None = None

    @classmethod
    def from_samples(cls, inclination_deg: ArrayLike, orientation_deg: ArrayLike | None = None,
                     payload_kg: ArrayLike | None = None,
                     dataset_manifest_hash: str | None = None) -> "TrainingDomain":
        """The ranges of training samples (``payload_kg`` None: not a payload model)."""
        inc = _range(inclination_deg)
        if inc is None:
            from neckid.errors import InputError

            raise InputError("training domain: no finite inclination_deg samples")
        ori = None if orientation_deg is None else _range(np.mod(np.asarray(orientation_deg, float), 360.0))
        pay = None if payload_kg is None else _range(payload_kg)
        return cls(inc, pay, ori, dataset_manifest_hash)

    def to_dict(self) -> dict[str, Any]:
        return {"inclination_deg": list(self.inclination_deg),
                "payload_kg": None if self.payload_kg is None else list(self.payload_kg),
                "orientation_deg": None if self.orientation_deg is None else list(self.orientation_deg),
                "dataset_manifest_hash": self.dataset_manifest_hash}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "TrainingDomain":
        def pair(v):
            return None if v is None else (float(v[0]), float(v[1]))

        return cls(pair(d["inclination_deg"]), pair(d.get("payload_kg")),  # type: ignore[arg-type]
                   pair(d.get("orientation_deg")), d.get("dataset_manifest_hash"))

    def outside(self, inclination_deg: np.ndarray, payload_kg: np.ndarray | None) -> str | None:
        """A one-line description of the first value outside the domain, or None."""
        found = _first_outside("inclination_deg", inclination_deg, self.inclination_deg, "deg")
        if found is None and self.payload_kg is not None and payload_kg is not None:
            found = _first_outside("payload_kg", payload_kg, self.payload_kg, "kg")
        return found


def _first_outside(name: str, values, bounds: tuple[float, float], unit: str) -> str | None:
    """The first of ``values`` outside ``bounds`` (with a 1e-9 relative tolerance, so the
    recorded extremes themselves are inside), as a one-line description, or None."""
    lo, hi = bounds
    tol = 1e-9 * max(1.0, abs(hi))
    v = np.asarray(values, float).reshape(-1)
    bad = (v < lo - tol) | (v > hi + tol)
    if not bad.any():
        return None
    i = int(np.flatnonzero(bad)[0])
    return f"{name}={float(v[i])} (index {i}): outside the training domain [{lo}, {hi}] {unit}"
