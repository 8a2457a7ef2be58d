"""Configuration of the virtual neck: frozen, validated dataclasses loaded from YAML.

``configs/twin/<neck>.yaml`` holds the calibrated defaults of each neck preset;
every key is documented there. Sections: ``rod`` (discretisation and stiffness
corrections), ``cables`` (stretch, limits, friction), ``loads`` (gravity, platform
and payload masses), ``imperfections`` (manufacturing offsets), ``drive`` (the
identified motor model of thesis Section 6.1), ``imu`` (filter lag, noise,
bias, mounting offset), ``solver``, ``simulation`` and ``dynamics`` (the
head's rocking, opt-in: :mod:`neckid.twin.dynamics`).

Units are SI; the few angles in degrees have names ending in ``_deg``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import field
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping

from pydantic import Field

from neckid.configio import (
    Bool,
    Float,
    NonNegFloat,
    PosFloat,
    PosInt,
    Str,
    load_yaml_config,
    schema,
    validate_config,
)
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
    "DynamicsConfig",
    "TwinConfig",
    "twin_config_from_dict",
    "load_twin_config",
    "default_twin_config",
]

Pair = tuple[Float, Float]


@schema
class RodConfig:
    """The backbone (see :mod:`neckid.twin.rod`).

    ``bending_scale``/``axial_scale`` multiply the rigidities computed from the
    geometry (E I, E A of the link's equivalent section; the spring's beta_0 and
    k L0 of thesis Eq. 3.4): the printed, vertebra-shaped link is not a full tube,
    so these are calibration parameters.
    """

    n_segments: PosInt = 16
    bending_scale: PosFloat = 1.0
    axial_scale: PosFloat = 1.0
    poisson_ratio: Annotated[Float, Field(ge=0.0, le=0.5)] = 0.45


@schema
class CableConfig:
    """Cables as stiff one-sided springs: T = k max(0, length - free length).

    ``stiffness_n_m`` is the effective stiffness of the whole cable path (cable
    stretch, sheath, winch): the cable-stretch imperfection. ``max_tension_n``
    is the limit past which a command is refused. ``play_m`` is the width of the
    friction/hysteresis band of the cable path (a play operator on the paid-out
    length, used by the time-stepped simulator, which has a history).
    ``pretension_m`` shortens every free length at motor angle 0 (assembly
    pretension). ``zero_under_payload``: where the cables are zeroed. False (the
    default): on the straight, unloaded neck, so a payload's weight compresses the
    backbone and leaves every cable slack at motor angle 0 by that compression
    (about 5.6 mm, 0.59 rad of winch, at 1 kg on the spring neck). True: on the
    straight neck carrying its platform and payload, as a session whose motors
    are zeroed with the head mounted (:func:`neckid.twin.statics.loaded_zero_slack_m`).
    """

    stiffness_n_m: PosFloat = 3000.0
    max_tension_n: PosFloat = 80.0
    play_m: NonNegFloat = 2e-4
    pretension_m: NonNegFloat = 0.0
    zero_under_payload: Bool = False


@schema
class LoadConfig:
    """Gravity and masses. Centres of mass are in the platform frame, m.

    The payload limit is the neck's (``NeckGeometry.limits.payload_max_kg``,
    ``configs/necks``), not the twin's.
    """

    gravity_m_s2: NonNegFloat = STANDARD_GRAVITY
    platform_mass_kg: NonNegFloat = 0.05
    platform_com_height_m: Float = 0.01
    payload_com_height_m: Float = 0.03
    payload_com_offset_m: Pair = (0.0, 0.0)


@schema
class ImperfectionConfig:
    """Manufacturing offsets, drawn once per neck from its seed.

    Anchor points A_i and B_i move in their plane by normal offsets of
    ``anchor_offset_std_m`` per axis; each winch radius is scaled by
    ``winch_radius_scale`` * (1 + N(0, ``winch_radius_rel_std``)); the scale is
    the systematic error of the winch (pulley) radius, a calibration parameter.
    """

    anchor_offset_std_m: NonNegFloat = 3e-4
    winch_radius_rel_std: Annotated[Float, Field(ge=0.0, le=0.2)] = 0.01
    winch_radius_scale: Annotated[Float, Field(gt=0.0, le=5.0)] = 1.0


@schema
class DriveConfig:
    """One motor with its drive (thesis Section 6.1, Eq. 6.1).

    Velocity loop ``velocity_pole_rad_s``/(s + pole) (the identified 54.89), an
    integrator, an encoder of ``encoder_lines`` x 4 (quadrature) x
    ``gear_ratio`` counts per output turn, a profile-position generator with
    ``profile_velocity_rad_s``/``profile_acceleration_rad_s2``, a proportional
    position loop, and a current limit. Torques and inertias are at the output
    shaft; ``torque_constant_n_m_a`` is the output torque per ampere. The
    position limit is the neck's (``NeckGeometry.limits.motor_position_max_rad``).

    ``position_controller``: ``profile`` (the drive's profile position, default)
    or ``fopi``, the thesis's fractional-order PI position loop of Equation 6.4
    (:class:`neckid.control.PositionFOPI`, C(s) = 1.7595866 + 4.7817906 s^-0.8 in
    rpm per deg, tuned on this plant) feeding the velocity loop, limited to
    ``max_velocity_rad_s``.
    """

    velocity_pole_rad_s: PosFloat = 54.89
    encoder_lines: PosInt = 512
    gear_ratio: PosFloat = 24.0
    profile_velocity_rad_s: PosFloat = 10.0
    profile_acceleration_rad_s2: PosFloat = 60.0
    max_velocity_rad_s: PosFloat = 40.0
    position_gain_1_s: PosFloat = 25.0
    torque_constant_n_m_a: PosFloat = 0.14
    current_limit_a: PosFloat = 2.0
    inertia_kg_m2: PosFloat = 6e-6
    velocity_window_s: PosFloat = 0.01
    position_window_counts: PosInt = 2
    position_controller: Literal["profile", "fopi"] = "profile"

    @property
    def counts_per_rad(self) -> float:
        """Encoder counts per rad of the output shaft (512 x 4 x 24 / 2 pi for the thesis)."""
        return self.encoder_lines * 4 * self.gear_ratio / (2.0 * math.pi)


@schema
class ImuConfig:
    """The platform IMU (MPU-9250 with a Mahony filter, thesis Section 6.2).

    The filter is a first-order lag of time constant ``filter_time_constant_s``
    on the measured gravity direction (0.5 s settles to 2 % in 2 s, Figure 5.4).
    Pitch and roll get a gain ``scale``, a constant ``bias_deg`` (roll, pitch) and
    white noise ``noise_std_deg``; the board sits on the platform rotated by
    ``mount_offset_deg`` (roll, pitch). Defaults sized from
    data/humasoft/mocap-vs-imu (see :func:`neckid.twin.calibrate.fit_imu_error`).
    """

    rate_hz: Annotated[Float, Field(ge=1.0, le=1000.0)] = 100.0
    filter_time_constant_s: NonNegFloat = 0.5
    noise_std_deg: NonNegFloat = 0.025
    scale: Pair = (0.95, 0.98)
    bias_deg: Pair = (-0.9, -2.0)
    mount_offset_deg: Pair = (0.0, 0.0)


@schema
class SolverConfig:
    """Newton shooting on the base wrench (:func:`neckid.twin.rod.solve_rod`)."""

    tol: PosFloat = 1e-10
    max_iter: PosInt = 40


@schema
class SimulationConfig:
    """Time stepping: drives at ``dt_s``; the quasi-static neck re-solved at
    ``statics_rate_hz`` while a motor moved more than ``resolve_tolerance_rad``."""

    dt_s: Annotated[Float, Field(gt=0.0, le=0.01)] = 1e-3
    statics_rate_hz: Annotated[Float, Field(ge=1.0, le=1000.0)] = 100.0
    resolve_tolerance_rad: NonNegFloat = 1e-4
    chunk_s: PosFloat = 0.5


@schema
class DynamicsConfig:
    """The head's rocking (:mod:`neckid.twin.dynamics`), off by default.

    ``enabled``: false keeps the quasi-static twin exactly. ``damping_ratio``
    zeta of the rocking; ``pivot_depth_m`` the depth of its pivot below the
    platform centre (None: half the neck's length, the constant-curvature
    kinematics); ``probe_moment_n_m`` the moment of the stiffness probe;
    ``update_deg`` how far a command's equilibrium moves before K is probed again.
    """

    enabled: Bool = False
    damping_ratio: Annotated[Float, Field(gt=0.0, le=2.0)] = 0.05
    pivot_depth_m: Annotated[Float, Field(ge=0.0)] | None = None
    probe_moment_n_m: PosFloat = 0.005
    update_deg: PosFloat = 1.0


_SECTIONS = {
    "rod": RodConfig, "cables": CableConfig, "loads": LoadConfig,
    "imperfections": ImperfectionConfig, "drive": DriveConfig, "imu": ImuConfig,
    "solver": SolverConfig, "simulation": SimulationConfig, "dynamics": DynamicsConfig,
}


@schema
class TwinConfig:
    """Everything the virtual neck needs besides the geometry.

    ``neck`` names the neck preset the file was calibrated for; a twin config
    file must name it, and the virtual neck refuses a config of another neck.
    """

    rod: RodConfig = field(default_factory=RodConfig)
    cables: CableConfig = field(default_factory=CableConfig)
    loads: LoadConfig = field(default_factory=LoadConfig)
    imperfections: ImperfectionConfig = field(default_factory=ImperfectionConfig)
    drive: DriveConfig = field(default_factory=DriveConfig)
    imu: ImuConfig = field(default_factory=ImuConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)
    neck: Str = ""

    def to_dict(self) -> dict[str, Any]:
        """Plain YAML/JSON types; :func:`twin_config_from_dict` reads it back."""
        d = dataclasses.asdict(self)
        for sec in d.values():
            if isinstance(sec, dict):
                for k, v in sec.items():
                    if isinstance(v, tuple):
                        sec[k] = list(v)
        return d

    def replace(self, **sections: Mapping[str, Any]) -> "TwinConfig":
        """A copy with some keys of some sections changed: ``cfg.replace(cables={"play_m": 0})``.

        The result is validated as a whole, as a file would be.
        """
        d = self.to_dict()
        for name, changes in sections.items():
            d[name] = {**d[name], **dict(changes)} if name in _SECTIONS else changes
        return twin_config_from_dict(d)

    def ideal(self) -> "TwinConfig":
        """The same neck without the random imperfections and IMU errors (for tests)."""
        return self.replace(
            imperfections={"anchor_offset_std_m": 0.0, "winch_radius_rel_std": 0.0},
            cables={"play_m": 0.0},
            imu={"noise_std_deg": 0.0, "scale": (1.0, 1.0), "bias_deg": (0.0, 0.0),
                 "mount_offset_deg": (0.0, 0.0)},
        )

    def check_neck(self, neck: str) -> None:
        """Refuse this config for a neck other than the one it names (an unnamed one fits any)."""
        if self.neck and self.neck != neck:
            raise ConfigError(f"twin config for neck {self.neck!r} cannot drive neck {neck!r}: "
                              f"use configs/twin/{neck}.yaml or a config that names {neck!r}")


def twin_config_from_dict(data: Mapping[str, Any]) -> TwinConfig:
    """Build and validate a :class:`TwinConfig`; missing sections and keys take defaults."""
    return validate_config(TwinConfig, data)


def load_twin_config(path_or_neck: str | Path, *, neck: str | None = None) -> TwinConfig:
    """Load ``configs/twin/<neck>.yaml`` by neck name, or a YAML file by path.

    A neck name without a twin file gives the built-in defaults. A file must name
    its neck (``neck:``); with ``neck`` given, a file of another neck is refused.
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
        neck = text if neck is None else neck
    cfg = load_yaml_config(path, twin_config_from_dict)
    if not cfg.neck:
        raise ConfigError(f"{path}: neck: a required key is missing (the neck preset it is for)")
    if neck is not None:
        try:
            cfg.check_neck(neck)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from None
    return cfg


def default_twin_config(neck: str) -> TwinConfig:
    """The calibrated defaults of a preset (``configs/twin/<neck>.yaml``) or built-ins."""
    return load_twin_config(neck)
