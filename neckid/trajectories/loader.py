"""Trajectories from YAML configs: ``configs/trajectories/NAME.yaml`` or a path.

Every config has ``name``, ``kind``, ``dwell_s``, ``sample_rate_hz`` and either
``payload_kg`` (one payload for every pose) or ``payload_schedule_kg`` (the whole
pose sequence is repeated once per payload, in order: the thesis runs each
experiment once per payload, Sections 6.3 to 6.4.1). Kinds:

``grid``    inclination levels x orientations (thesis Section 5.3), inclination
            in the outer loop as the thesis commands it.
            Each axis is a list or ``{start, stop, step}`` with ``stop`` included.
``poses``   an explicit list ``poses_deg: [[inclination, orientation], ...]``,
            optionally a list of per-pose ``dwell_s``.
``steps``   for each orientation in ``orientations_deg``, the inclinations in
            ``inclinations_deg`` in turn; ``rest_inclination_deg`` (optional)
            inserts a return to rest after each step (Sections 6.4 and 6.4.1).
``random``  ``n_poses`` poses uniform over the workspace's spherical cap (the
            platform normal is uniform on the cap between ``inclination_deg.min``
            and ``.max``), reproducible from ``seed``.
``spiral``  ``n_poses`` poses whose inclination rises linearly from ``min`` to
            ``max`` while the orientation makes ``turns`` turns.

Each kind is one schema (:class:`GridSpec`, :class:`PosesSpec`, ...), a union
discriminated by ``kind``; the whole file is validated when it is loaded and an
error names the file, the key path, the value and the rule.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Mapping, Optional, Union

import numpy as np
from pydantic import Discriminator, Field, Tag, model_validator
from pydantic_core import ArgsKwargs

from neckid.configio import (
    FieldError,
    Float,
    NonNegFloat,
    PosFloat,
    PosInt,
    Str,
    load_yaml,
    schema,
    validate_config,
)
from neckid.errors import ConfigError, InputError
from neckid.trajectories.trajectory import Trajectory
from neckid.units import wrap_deg

__all__ = ["KINDS", "TrajectorySpec", "trajectories_dir", "list_trajectories", "load_trajectory",
           "trajectory_from_dict"]

KINDS = ("grid", "poses", "steps", "random", "spiral")


def trajectories_dir() -> Path:
    """``configs/trajectories`` of the project (``$NECKID_CONFIGS`` overrides ``configs``)."""
    from neckid.necks.presets import configs_dir

    return configs_dir() / "trajectories"


def list_trajectories() -> list[str]:
    """Names of the trajectory presets, sorted."""
    return sorted(p.stem for p in trajectories_dir().glob("*.yaml"))


# -- the schema -------------------------------------------------------------------------------
@schema
class AxisRange:
    """``{start, stop, step}`` with ``stop`` included."""

    start: Float
    stop: Float
    step: PosFloat

    @model_validator(mode="after")
    def _ordered(self) -> "AxisRange":
        if self.stop < self.start:
            raise FieldError("stop", self.stop, f"must be >= start ({self.start})")
        return self

    def values(self) -> np.ndarray:
        count = int(np.floor((self.stop - self.start) / self.step + 1e-9)) + 1
        # Rounded so that 0.1-kg steps read 0.3, not 0.30000000000000004.
        return np.round(self.start + self.step * np.arange(count), 9)


#: One axis of a grid: a list of values, one value, or ``{start, stop, step}``.
Axis = Union[Annotated[list[Float], Field(min_length=1)], Float, AxisRange]


def _axis(spec: Any) -> np.ndarray:
    if isinstance(spec, AxisRange):
        return spec.values()
    return np.atleast_1d(np.asarray(spec, dtype=float))


@schema
class InclinationRange:
    """``{min, max}`` inclination in degrees, 0 <= min <= max <= 90."""

    min: Annotated[Float, Field(ge=0.0, le=90.0)] = 0.0
    max: Annotated[Float, Field(ge=0.0, le=90.0)] = 40.0

    @model_validator(mode="after")
    def _ordered(self) -> "InclinationRange":
        if self.max < self.min:
            raise FieldError("max", self.max, f"must be >= min ({self.min})")
        return self


Dwell = Union[PosFloat, Annotated[list[PosFloat], Field(min_length=1)]]


@schema
class _Common:
    """The keys every kind has; ``_required`` lists the keys a file must give."""

    _required: ClassVar[tuple[str, ...]] = ("dwell_s", "sample_rate_hz")

    name: Str = "unnamed"
    description: Str = ""
    dwell_s: Dwell = 1.0
    sample_rate_hz: PosFloat = 50.0
    payload_kg: Optional[NonNegFloat] = None
    payload_schedule_kg: Optional[Axis] = None

    @model_validator(mode="before")
    @classmethod
    def _present(cls, data: Any) -> Any:
        given = data.kwargs if isinstance(data, ArgsKwargs) else data
        if isinstance(given, Mapping):
            for key in cls._required:
                if key not in given:
                    raise FieldError(key, None, f"a required key for kind {cls.kind!r} is missing")
        return data

    @model_validator(mode="after")
    def _payload(self):
        if self.payload_kg is not None and self.payload_schedule_kg is not None:
            raise FieldError("payload_schedule_kg", "...", "give payload_kg or payload_schedule_kg, not both")
        if self.payload_schedule_kg is not None and (_axis(self.payload_schedule_kg) < 0).any():
            raise FieldError("payload_schedule_kg", _axis(self.payload_schedule_kg).tolist(),
                             "payloads must be >= 0")
        return self


@schema
class GridSpec(_Common):
    """``kind: grid``: inclination levels x orientations."""

    _required = _Common._required + ("inclination_deg", "orientation_deg")
    kind: Literal["grid"] = "grid"
    inclination_deg: Axis = 0.0
    orientation_deg: Axis = 0.0

    def poses(self) -> np.ndarray:
        ii, oo = np.meshgrid(_axis(self.inclination_deg), _axis(self.orientation_deg), indexing="ij")
        return np.column_stack([ii.ravel(), oo.ravel()])


@schema
class PosesSpec(_Common):
    """``kind: poses``: an explicit list of [inclination, orientation], degrees."""

    _required = _Common._required + ("poses_deg",)
    kind: Literal["poses"] = "poses"
    poses_deg: Annotated[list[tuple[Float, Float]], Field(min_length=1)] = ((0.0, 0.0),)

    @model_validator(mode="after")
    def _inclinations(self) -> "PosesSpec":
        for i, (inc, _) in enumerate(self.poses_deg):
            if inc < 0:
                raise FieldError(f"poses_deg[{i}]", list(self.poses_deg[i]), "inclination must be >= 0")
        return self

    def poses(self) -> np.ndarray:
        return np.array(self.poses_deg, dtype=float).reshape(-1, 2)


@schema
class StepsSpec(_Common):
    """``kind: steps``: for each orientation, the inclinations in turn, optionally
    back to ``rest_inclination_deg`` after each step."""

    _required = _Common._required + ("orientations_deg", "inclinations_deg")
    kind: Literal["steps"] = "steps"
    orientations_deg: Axis = 0.0
    inclinations_deg: Axis = 0.0
    rest_inclination_deg: Optional[NonNegFloat] = None

    def poses(self) -> np.ndarray:
        rows = []
        for o in _axis(self.orientations_deg):
            for i in _axis(self.inclinations_deg):
                rows.append((i, o))
                if self.rest_inclination_deg is not None:
                    rows.append((self.rest_inclination_deg, o))
        return np.array(rows)


@schema
class RandomSpec(_Common):
    """``kind: random``: ``n_poses`` uniform on the spherical cap, seeded."""

    _required = _Common._required + ("n_poses",)
    kind: Literal["random"] = "random"
    n_poses: PosInt = 1
    inclination_deg: InclinationRange = InclinationRange()
    seed: Annotated[int, Field(strict=True, ge=0)] = 0

    def poses(self) -> np.ndarray:
        lo, hi, n = self.inclination_deg.min, self.inclination_deg.max, self.n_poses
        rng = np.random.default_rng(self.seed)
        # Uniform on the cap: cos(alpha) uniform between cos(hi) and cos(lo).
        c = rng.uniform(np.cos(np.radians(hi)), np.cos(np.radians(lo)), n)
        inc = np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
        ori = rng.uniform(0.0, 360.0, n)
        return np.column_stack([inc, ori])


@schema
class SpiralSpec(_Common):
    """``kind: spiral``: inclination rising linearly while the orientation turns."""

    _required = _Common._required + ("n_poses",)
    kind: Literal["spiral"] = "spiral"
    n_poses: PosInt = 1
    inclination_deg: InclinationRange = InclinationRange()
    turns: Float = 3.0

    def poses(self) -> np.ndarray:
        lo, hi = self.inclination_deg.min, self.inclination_deg.max
        s = np.linspace(0.0, 1.0, self.n_poses)
        return np.column_stack([lo + (hi - lo) * s, 360.0 * self.turns * s])


def _kind(value: Any) -> Any:
    return value.get("kind") if isinstance(value, dict) else getattr(value, "kind", None)


#: A trajectory config: one schema per kind, told apart by ``kind``.
TrajectorySpec = Annotated[
    Union[Annotated[GridSpec, Tag("grid")], Annotated[PosesSpec, Tag("poses")],
          Annotated[StepsSpec, Tag("steps")], Annotated[RandomSpec, Tag("random")],
          Annotated[SpiralSpec, Tag("spiral")]],
    Discriminator(_kind),
]

def trajectory_from_dict(cfg: Mapping[str, Any]) -> Trajectory:
    """Build a :class:`Trajectory` from a config mapping (see the module docstring)."""
    spec = validate_config(TrajectorySpec, cfg)
    poses = spec.poses()
    # Orientation enters from the user (or from turns of a spiral): the one exact wrap.
    try:
        poses[:, 1] = wrap_deg(poses[:, 1], "orientation_deg")
    except InputError as exc:
        raise ConfigError(str(exc)) from None
    if isinstance(spec.dwell_s, list):
        if len(spec.dwell_s) != len(poses):
            raise ConfigError(f"dwell_s = {len(spec.dwell_s)} values: expected one per pose "
                              f"({len(poses)} poses)")
        dwell = np.array(spec.dwell_s, dtype=float)
    else:
        dwell = np.full(len(poses), spec.dwell_s)
    if spec.payload_schedule_kg is not None:
        schedule = _axis(spec.payload_schedule_kg)
    else:
        schedule = np.array([spec.payload_kg or 0.0])
    k = schedule.size
    return Trajectory(
        name=spec.name,
        poses=np.tile(poses, (k, 1)),
        payload_kg=np.repeat(schedule, len(poses)),
        dwell_s=np.tile(dwell, k),
        sample_rate_hz=spec.sample_rate_hz,
        description=spec.description,
        config=copy.deepcopy(dict(cfg)),
    )


def load_trajectory(name_or_path: str | os.PathLike | Trajectory,
                    **overrides: Any) -> Trajectory:
    """A preset by name (``"thesis-grid"``, ``"quick"``), a YAML path, or a Trajectory.

    ``overrides`` replace top-level config keys (e.g. ``payload_kg=0.5``,
    ``dwell_s=1.0``); the resolved config is kept in ``Trajectory.config``.
    """
    path = None
    if isinstance(name_or_path, Trajectory):
        if not overrides:
            return name_or_path
        cfg = dict(name_or_path.config)
    else:
        text = str(name_or_path)
        if text.endswith((".yaml", ".yml")) or os.sep in text:
            path = Path(text)
            if not path.is_file():
                raise ConfigError(f"trajectory file {text!r} does not exist")
        else:
            path = trajectories_dir() / f"{text}.yaml"
            if not path.is_file():
                raise ConfigError(
                    f"unknown trajectory {text!r}: known trajectories are {', '.join(list_trajectories())}")
        cfg = load_yaml(path)
        if not isinstance(cfg, Mapping):
            raise ConfigError(f"{path}: expected a mapping at the top level, got {type(cfg).__name__}")
        cfg = dict(cfg)
        cfg.setdefault("name", path.stem)
    if "payload_kg" in overrides and overrides["payload_kg"] is not None:
        cfg.pop("payload_schedule_kg", None)
    cfg.update({k: v for k, v in overrides.items() if v is not None})
    try:
        return trajectory_from_dict(cfg)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}" if path is not None else str(exc)) from None
