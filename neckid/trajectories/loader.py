"""Trajectories from YAML configs: ``configs/trajectories/NAME.yaml`` or a path.

Every config has ``name``, ``kind``, ``dwell_s``, ``sample_rate_hz`` and either
``payload_kg`` (one payload for every pose) or ``payload_schedule_kg`` (the whole
pose sequence is repeated once per payload, in order: the thesis runs each
experiment once per payload, Sections 6.3 to 6.4.1). Kinds:

``grid``    inclination levels x orientations (thesis Section 5.3 and reference
            section 7), inclination in the outer loop as the thesis commands it.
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
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from neckid.errors import ConfigError
from neckid.trajectories.trajectory import Trajectory

__all__ = ["KINDS", "trajectories_dir", "list_trajectories", "load_trajectory",
           "trajectory_from_dict"]

KINDS = ("grid", "poses", "steps", "random", "spiral")


def trajectories_dir() -> Path:
    """``configs/trajectories`` of the project (``$NECKID_CONFIGS`` overrides ``configs``)."""
    from neckid.necks.presets import configs_dir

    return configs_dir() / "trajectories"


def list_trajectories() -> list[str]:
    """Names of the trajectory presets, sorted."""
    return sorted(p.stem for p in trajectories_dir().glob("*.yaml"))


def _number(name: str, key: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f"trajectory {name!r}: {key} expected a number, got {value!r}") from None
    if not np.isfinite(v):
        raise ConfigError(f"trajectory {name!r}: {key} must be finite, got {value!r}")
    return v


def _axis(name: str, key: str, spec: Any) -> np.ndarray:
    """A list of values, or ``{start, stop, step}`` with ``stop`` included."""
    if isinstance(spec, Mapping):
        unknown = set(spec) - {"start", "stop", "step"}
        if unknown or not {"start", "stop", "step"} <= set(spec):
            raise ConfigError(
                f"trajectory {name!r}: {key} needs exactly start, stop, step; got {sorted(spec)}")
        start, stop, step = (_number(name, f"{key}.{k}", spec[k]) for k in ("start", "stop", "step"))
        if step <= 0 or stop < start:
            raise ConfigError(
                f"trajectory {name!r}: {key} needs step > 0 and stop >= start, got {dict(spec)}")
        count = int(np.floor((stop - start) / step + 1e-9)) + 1
        # Rounded so that 0.1-kg steps read 0.3, not 0.30000000000000004.
        return np.round(start + step * np.arange(count), 9)
    if isinstance(spec, (list, tuple)) and spec:
        return np.array([_number(name, f"{key}[{i}]", v) for i, v in enumerate(spec)])
    if isinstance(spec, (int, float)):
        return np.array([_number(name, key, spec)])
    raise ConfigError(f"trajectory {name!r}: {key} expected a list or {{start, stop, step}}, got {spec!r}")


def _range(name: str, key: str, spec: Any) -> tuple[float, float]:
    if not isinstance(spec, Mapping) or set(spec) != {"min", "max"}:
        raise ConfigError(f"trajectory {name!r}: {key} expected {{min, max}}, got {spec!r}")
    lo, hi = _number(name, f"{key}.min", spec["min"]), _number(name, f"{key}.max", spec["max"])
    if not 0.0 <= lo <= hi <= 90.0:
        raise ConfigError(f"trajectory {name!r}: {key} needs 0 <= min <= max <= 90, got {dict(spec)}")
    return lo, hi


def _poses(name: str, kind: str, cfg: Mapping[str, Any]) -> np.ndarray:
    if kind == "grid":
        inc = _axis(name, "inclination_deg", cfg.get("inclination_deg"))
        ori = _axis(name, "orientation_deg", cfg.get("orientation_deg"))
        ii, oo = np.meshgrid(inc, ori, indexing="ij")
        return np.column_stack([ii.ravel(), oo.ravel()])
    if kind == "poses":
        raw = cfg.get("poses_deg")
        try:
            arr = np.array(raw, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(f"trajectory {name!r}: poses_deg must be [[inclination, orientation], ...]") from None
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise ConfigError(f"trajectory {name!r}: poses_deg must be [[inclination, orientation], ...], got shape {arr.shape}")
        return arr
    if kind == "steps":
        oris = _axis(name, "orientations_deg", cfg.get("orientations_deg"))
        incs = _axis(name, "inclinations_deg", cfg.get("inclinations_deg"))
        rest = cfg.get("rest_inclination_deg")
        rows = []
        for o in oris:
            for i in incs:
                rows.append((i, o))
                if rest is not None:
                    rows.append((_number(name, "rest_inclination_deg", rest), o))
        return np.array(rows)
    n = cfg.get("n_poses")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise ConfigError(f"trajectory {name!r}: n_poses must be an integer >= 1, got {n!r}")
    lo, hi = _range(name, "inclination_deg", cfg.get("inclination_deg", {"min": 0, "max": 40}))
    if kind == "random":
        seed = cfg.get("seed", 0)
        if not isinstance(seed, int) or isinstance(seed, bool):
            raise ConfigError(f"trajectory {name!r}: seed must be an integer, got {seed!r}")
        rng = np.random.default_rng(seed)
        # Uniform on the cap: cos(alpha) uniform between cos(hi) and cos(lo).
        c = rng.uniform(np.cos(np.radians(hi)), np.cos(np.radians(lo)), n)
        inc = np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
        ori = rng.uniform(0.0, 360.0, n)
        return np.column_stack([inc, ori])
    # spiral
    turns = _number(name, "turns", cfg.get("turns", 3))
    s = np.linspace(0.0, 1.0, n)
    return np.column_stack([lo + (hi - lo) * s, 360.0 * turns * s])


_COMMON = {"name", "description", "kind", "dwell_s", "sample_rate_hz", "payload_kg",
           "payload_schedule_kg"}
_KEYS = {
    "grid": {"inclination_deg", "orientation_deg"},
    "poses": {"poses_deg"},
    "steps": {"orientations_deg", "inclinations_deg", "rest_inclination_deg"},
    "random": {"n_poses", "inclination_deg", "seed"},
    "spiral": {"n_poses", "inclination_deg", "turns"},
}


def trajectory_from_dict(cfg: Mapping[str, Any]) -> Trajectory:
    """Build a :class:`Trajectory` from a config mapping (see the module docstring)."""
    if not isinstance(cfg, Mapping):
        raise ConfigError(f"trajectory config must be a mapping, got {type(cfg).__name__}")
    name = str(cfg.get("name", "unnamed"))
    kind = cfg.get("kind")
    if kind not in KINDS:
        raise ConfigError(f"trajectory {name!r}: kind={kind!r}, expected one of {', '.join(KINDS)}")
    unknown = set(cfg) - _COMMON - _KEYS[kind]
    if unknown:
        raise ConfigError(f"trajectory {name!r}: unknown keys {sorted(unknown)} for kind {kind!r}")
    if "sample_rate_hz" not in cfg or "dwell_s" not in cfg:
        raise ConfigError(f"trajectory {name!r}: dwell_s and sample_rate_hz are required")
    poses = _poses(name, kind, cfg)
    dwell_cfg = cfg["dwell_s"]
    if isinstance(dwell_cfg, (list, tuple)):
        if len(dwell_cfg) != len(poses):
            raise ConfigError(
                f"trajectory {name!r}: dwell_s has {len(dwell_cfg)} values for {len(poses)} poses")
        dwell = np.array([_number(name, f"dwell_s[{i}]", v) for i, v in enumerate(dwell_cfg)])
    else:
        dwell = np.full(len(poses), _number(name, "dwell_s", dwell_cfg))
    if "payload_kg" in cfg and "payload_schedule_kg" in cfg:
        raise ConfigError(f"trajectory {name!r}: give payload_kg or payload_schedule_kg, not both")
    if "payload_schedule_kg" in cfg:
        schedule = _axis(name, "payload_schedule_kg", cfg["payload_schedule_kg"])
    else:
        schedule = np.array([_number(name, "payload_kg", cfg.get("payload_kg", 0.0))])
    k = schedule.size
    return Trajectory(
        name=name,
        poses=np.tile(poses, (k, 1)),
        payload_kg=np.repeat(schedule, len(poses)),
        dwell_s=np.tile(dwell, k),
        sample_rate_hz=_number(name, "sample_rate_hz", cfg["sample_rate_hz"]),
        description=str(cfg.get("description", "")),
        config=copy.deepcopy(dict(cfg)),
    )


def load_trajectory(name_or_path: str | os.PathLike | Trajectory,
                    **overrides: Any) -> Trajectory:
    """A preset by name (``"thesis-grid"``, ``"quick"``), a YAML path, or a Trajectory.

    ``overrides`` replace top-level config keys (e.g. ``payload_kg=0.5``,
    ``dwell_s=1.0``); the resolved config is kept in ``Trajectory.config``.
    """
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
        try:
            cfg = yaml.safe_load(path.read_text())
        except yaml.YAMLError as exc:
            raise ConfigError(f"trajectory file {str(path)!r}: invalid YAML ({exc})") from None
        if not isinstance(cfg, Mapping):
            raise ConfigError(f"trajectory file {str(path)!r}: expected a mapping at the top level")
        cfg = dict(cfg)
        cfg.setdefault("name", path.stem)
    if "payload_kg" in overrides and overrides["payload_kg"] is not None:
        cfg.pop("payload_schedule_kg", None)
    cfg.update({k: v for k, v in overrides.items() if v is not None})
    return trajectory_from_dict(cfg)
