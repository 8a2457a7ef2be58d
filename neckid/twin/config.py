"""Configuration of the virtual neck: frozen, validated dataclasses loaded from YAML.

``configs/twin/<neck>.yaml`` holds the calibrated defaults of each neck preset;
every key is documented there. Sections: ``rod`` (discretisation and stiffness
corrections), ``cables`` (stretch, limits, friction), ``loads`` (gravity, platform
and payload masses), ``imperfections`` (manufacturing offsets), ``drive`` (the
identified motor model of thesis Section 6.1), ``imu`` (filter lag, noise,
bias, mounting offset), ``solver`` and ``simulation``.

Units are SI; the few angles in degrees have names ending in ``_deg``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping


from neckid.configio import load_yaml_config
from neckid.errors import ConfigError
from neckid.units import STANDARD_GRAVITY

__all__ = [
    "RodConfig",
    "CableConfig",
    "LoadConfig",
    "ImperfectionConfig",
    "DriveConfig",
    "ImuConfig",
    "SolverConfig",
    "SimulationConfig",
    "TwinConfig",
    "twin_config_from_dict",
    "load_twin_config",
    "default_twin_config",
]


def _num(section: str, key: str, v: Any, lo: float = -math.inf, lo_open: bool = False,
         hi: float = math.inf) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(f"{section}.{key}: expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise ConfigError(f"{section}.{key}: must be finite, got {v!r}")
    if f < lo or (lo_open and f <= lo) or f > hi:
        rng = f"{'(' if lo_open else '['}{lo}, {hi}]"
        raise ConfigError(f"{section}.{key}: must be in {rng}, got {v!r}")
    return f


class _Section:
    _name = "section"
    _limits: dict[str, tuple] = {}

    def __post_init__(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            v = getattr(self, f.name)
            lim = self._limits.get(f.name)
            if lim is None:
                continue
            if lim == "bool":
                if not isinstance(v, bool):
                    raise ConfigError(f"{self._name}.{f.name}: expected true or false, got {v!r}")
            elif lim == "pair":
                if not isinstance(v, (list, tuple)) or len(v) != 2:
                    raise ConfigError(f"{self._name}.{f.name}: expected 2 numbers, got {v!r}")
                object.__setattr__(self, f.name, tuple(_num(self._name, f.name, x) for x in v))
            elif lim == "int":
                if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                    raise ConfigError(f"{self._name}.{f.name}: expected an integer >= 1, got {v!r}")
            else:
                object.__setattr__(self, f.name, _num(self._name, f.name, v, *lim))


@dataclass(frozen=True)
class RodConfig(_Section):
    """The backbone (see :mod:`neckid.twin.rod`).

    ``bending_scale``/``axial_scale`` multiply the rigidities computed from the
    geometry (E I, E A of the link's equivalent section; the spring's beta_0 and
    k L0 of thesis Eq. 3.4): the printed, vertebra-shaped link is not a full tube,
    so these are calibration parameters.
    """

    n_segments: int = 16
    bending_scale: float = 1.0
    axial_scale: float = 1.0
    poisson_ratio: float = 0.45
    _name = "rod"
    _limits = {"n_segments": "int", "bending_scale": (0.0, True), "axial_scale": (0.0, True),
               "poisson_ratio": (0.0, False, 0.5)}


@dataclass(frozen=True)
class CableConfig(_Section):
    """Cables as stiff one-sided springs: T = k max(0, length - free length).

    ``stiffness_n_m`` is the effective stiffness of the whole cable path (cable
    stretch, sheath, winch): the cable-stretch imperfection. ``max_tension_n``
    is the limit past which a command is refused. ``play_m`` is the width of the
    friction/hysteresis band of the cable path (a play operator on the paid-out
    length, used by the time-stepped simulator, which has a history).
    ``pretension_m`` shortens every free length at motor angle 0 (assembly
    pretension).
    """

    stiffness_n_m: float = 3000.0
    max_tension_n: float = 80.0
    play_m: float = 2e-4
    pretension_m: float = 0.0
    _name = "cables"
    _limits = {"stiffness_n_m": (0.0, True), "max_tension_n": (0.0, True),
               "play_m": (0.0,), "pretension_m": (0.0,)}


@dataclass(frozen=True)
class LoadConfig(_Section):
    """Gravity and masses. Centres of mass are in the platform frame, m."""

    gravity_m_s2: float = STANDARD_GRAVITY
    platform_mass_kg: float = 0.05
    platform_com_height_m: float = 0.01
    payload_com_height_m: float = 0.03
    payload_com_offset_m: tuple[float, float] = (0.0, 0.0)
    max_payload_kg: float = 3.0
    _name = "loads"
    _limits = {"gravity_m_s2": (0.0,), "platform_mass_kg": (0.0,), "platform_com_height_m": (),
               "payload_com_height_m": (), "payload_com_offset_m": "pair",
               "max_payload_kg": (0.0, True)}


@dataclass(frozen=True)
class ImperfectionConfig(_Section):
    """Manufacturing offsets, drawn once per neck from its seed.

    Anchor points A_i and B_i move in their plane by normal offsets of
    ``anchor_offset_std_m`` per axis; each winch radius is scaled by
    ``winch_radius_scale`` * (1 + N(0, ``winch_radius_rel_std``)); the scale is
    the systematic error of the winch (pulley) radius, a calibration parameter.
    """

    anchor_offset_std_m: float = 3e-4
    winch_radius_rel_std: float = 0.01
    winch_radius_scale: float = 1.0
    _name = "imperfections"
    _limits = {"anchor_offset_std_m": (0.0,), "winch_radius_rel_std": (0.0, False, 0.2),
               "winch_radius_scale": (0.0, True, 5.0)}


@dataclass(frozen=True)
class DriveConfig(_Section):
    """One motor with its drive (thesis Section 6.1, reference sections 9 and 10).

    Velocity loop ``velocity_pole_rad_s``/(s + pole) (the identified 54.89), an
    integrator, an encoder of ``encoder_lines`` x 4 (quadrature) x
    ``gear_ratio`` counts per output turn, a profile-position generator with
    ``profile_velocity_rad_s``/``profile_acceleration_rad_s2``, a proportional
    position loop, and a current limit. Torques and inertias are at the output
    shaft; ``torque_constant_n_m_a`` is the output torque per ampere.
    """

    velocity_pole_rad_s: float = 54.89
    encoder_lines: int = 512
    gear_ratio: float = 24.0
    profile_velocity_rad_s: float = 10.0
    profile_acceleration_rad_s2: float = 60.0
    max_velocity_rad_s: float = 40.0
    position_gain_1_s: float = 25.0
    torque_constant_n_m_a: float = 0.14
    current_limit_a: float = 2.0
    inertia_kg_m2: float = 6e-6
    position_limit_rad: float = 8.0
    velocity_window_s: float = 0.01
    position_window_counts: int = 2
    _name = "drive"
    _limits = {"velocity_pole_rad_s": (0.0, True), "encoder_lines": "int",
               "gear_ratio": (0.0, True), "profile_velocity_rad_s": (0.0, True),
               "profile_acceleration_rad_s2": (0.0, True), "max_velocity_rad_s": (0.0, True),
               "position_gain_1_s": (0.0, True), "torque_constant_n_m_a": (0.0, True),
               "current_limit_a": (0.0, True), "inertia_kg_m2": (0.0, True),
               "position_limit_rad": (0.0, True), "velocity_window_s": (0.0, True),
               "position_window_counts": "int"}

    @property
    def counts_per_rad(self) -> float:
        """Encoder counts per rad of the output shaft (512 x 4 x 24 / 2 pi for the thesis)."""
        return self.encoder_lines * 4 * self.gear_ratio / (2.0 * math.pi)


@dataclass(frozen=True)
class ImuConfig(_Section):
    """The platform IMU (MPU-9250 with a Mahony filter, thesis Section 6.2).

    The filter is a first-order lag of time constant ``filter_time_constant_s``
    on the measured gravity direction (0.5 s settles to 2 % in 2 s, Figure 5.4).
    Pitch and roll get a gain ``scale``, a constant ``bias_deg`` (roll, pitch) and
    white noise ``noise_std_deg``; the board sits on the platform rotated by
    ``mount_offset_deg`` (roll, pitch). Defaults sized from
    data/humasoft/mocap-vs-imu (see :func:`neckid.twin.calibrate.fit_imu_error`).
    """

    rate_hz: float = 100.0
    filter_time_constant_s: float = 0.5
    noise_std_deg: float = 0.025
    scale: tuple[float, float] = (0.95, 0.98)
    bias_deg: tuple[float, float] = (-0.9, -2.0)
    mount_offset_deg: tuple[float, float] = (0.0, 0.0)
    _name = "imu"
    _limits = {"rate_hz": (1.0, False, 1000.0), "filter_time_constant_s": (0.0,),
               "noise_std_deg": (0.0,), "scale": "pair", "bias_deg": "pair",
               "mount_offset_deg": "pair"}


@dataclass(frozen=True)
class SolverConfig(_Section):
    """Newton shooting on the base wrench (:func:`neckid.twin.rod.solve_rod`)."""

    tol: float = 1e-10
    max_iter: int = 40
    _name = "solver"
    _limits = {"tol": (0.0, True), "max_iter": "int"}


@dataclass(frozen=True)
class SimulationConfig(_Section):
    """Time stepping: drives at ``dt_s``; the quasi-static neck re-solved at
    ``statics_rate_hz`` while a motor moved more than ``resolve_tolerance_rad``."""

    dt_s: float = 1e-3
    statics_rate_hz: float = 100.0
    resolve_tolerance_rad: float = 1e-4
    chunk_s: float = 0.5
    _name = "simulation"
    _limits = {"dt_s": (0.0, True, 0.01), "statics_rate_hz": (1.0, False, 1000.0),
               "resolve_tolerance_rad": (0.0,), "chunk_s": (0.0, True)}


_SECTIONS = {
    "rod": RodConfig, "cables": CableConfig, "loads": LoadConfig,
    "imperfections": ImperfectionConfig, "drive": DriveConfig, "imu": ImuConfig,
    "solver": SolverConfig, "simulation": SimulationConfig,
}


@dataclass(frozen=True)
class TwinConfig:
    """Everything the virtual neck needs besides the geometry."""

    rod: RodConfig = field(default_factory=RodConfig)
    cables: CableConfig = field(default_factory=CableConfig)
    loads: LoadConfig = field(default_factory=LoadConfig)
    imperfections: ImperfectionConfig = field(default_factory=ImperfectionConfig)
    drive: DriveConfig = field(default_factory=DriveConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    neck: str = ""

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        for sec in d.values():
            if isinstance(sec, dict):
                for k, v in sec.items():
                    if isinstance(v, tuple):
                        sec[k] = list(v)
        return d

    def replace(self, **sections: Mapping[str, Any]) -> "TwinConfig":
        """A copy with some keys of some sections changed: ``cfg.replace(cables={"play_m": 0})``."""
        kwargs = {}
        for name, changes in sections.items():
            if name not in _SECTIONS:
                raise ConfigError(f"{name}: unknown section (allowed: {', '.join(_SECTIONS)})")
            kwargs[name] = _build_section(name, {**dataclasses.asdict(getattr(self, name)),
                                                 **dict(changes)})
        return dataclasses.replace(self, **kwargs)

    def ideal(self) -> "TwinConfig":
        """The same neck without the random imperfections and IMU errors (for tests)."""
        return self.replace(
            imperfections={"anchor_offset_std_m": 0.0, "winch_radius_rel_std": 0.0},
            cables={"play_m": 0.0},
            imu={"noise_std_deg": 0.0, "scale": (1.0, 1.0), "bias_deg": (0.0, 0.0),
                 "mount_offset_deg": (0.0, 0.0)},
        )


def _build_section(name: str, data: Any):
    cls = _SECTIONS[name]
    if not isinstance(data, Mapping):
        raise ConfigError(f"{name}: expected a mapping, got {data!r}")
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ConfigError(f"{name}.{unknown[0]}: unknown key (allowed: {', '.join(sorted(known))})")
    clean = {}
    for k, v in data.items():
        if isinstance(v, str):  # YAML 1.1 reads "3e-4" as a string
            try:
                v = float(v)
            except ValueError:
                raise ConfigError(f"{name}.{k}: expected a number, got {v!r}") from None
        clean[k] = v
    return cls(**clean)


def twin_config_from_dict(data: Mapping[str, Any] | None) -> TwinConfig:
    """Build and validate a :class:`TwinConfig`; missing sections and keys take defaults."""
    data = dict(data or {})
    neck = data.pop("neck", "")
    if not isinstance(neck, str):
        raise ConfigError(f"neck: expected a string, got {neck!r}")
    unknown = sorted(set(data) - set(_SECTIONS))
    if unknown:
        raise ConfigError(f"{unknown[0]}: unknown section (allowed: neck, {', '.join(_SECTIONS)})")
    return TwinConfig(neck=neck, **{k: _build_section(k, v or {}) for k, v in data.items()})


def load_twin_config(path_or_neck: str | Path) -> TwinConfig:
    """Load ``configs/twin/<neck>.yaml`` by neck name, or a YAML file by path.

    A neck name without a twin file gives the built-in defaults.
    """
    text = str(path_or_neck)
    if text.endswith((".yaml", ".yml")) or "/" in text:
        path = Path(text)
        if not path.is_file():
            raise ConfigError(f"twin config {text!r} does not exist")
    else:
        from neckid.necks.presets import configs_dir

        path = configs_dir() / "twin" / f"{text}.yaml"
        if not path.is_file():
            return TwinConfig(neck=text)
    return load_yaml_config(path, twin_config_from_dict)


def default_twin_config(neck: str) -> TwinConfig:
    """The calibrated defaults of a preset (``configs/twin/<neck>.yaml``) or built-ins."""
    return load_twin_config(neck)
