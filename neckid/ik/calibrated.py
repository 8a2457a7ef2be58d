"""Calibrated analytical IK: the constant-curvature model with its geometry fitted to data.

The chord form of the CC model (thesis Equations 4.36-4.39 in Equation 4.26,
see :mod:`neckid.kinematics.constant_curvature`), with an orientation offset and motor offsets:

    theta_i = [L0 (1 - sinc(alpha/2)) + 2 a sin(alpha/2) cos(beta + delta - phi_i)] / r + c_i

fitted to measured (pose -> motor angle) samples by
``scipy.optimize.least_squares`` (robust ``soft_l1`` loss, so a few bad IMU
samples do not pull the fit). Parameters: L0 (link length), a (anchor radius,
a = b assumed), r (winch radius), delta (orientation offset: the IMU's or the
cables' yaw relative to the model frame) and the motor offsets c (``common``:
one common-mode offset, which the real recordings show; ``per-motor``: three;
``none``).

Identifiability (a deviation a careful reader should know about): the motor
angles depend on L0 / r and a / r only. r is held near its nominal value by a
weak prior residual ``prior_weight * log(r / r_nominal)``; the fitted L0 and a are
therefore "in units of the nominal winch". Not payload-aware: one payload per
recording cannot identify a payload term.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from neckid.errors import ConfigError, InputError
from neckid.ik.base import InverseKinematics
from neckid.ik.domain import TrainingDomain
from neckid.necks.geometry import NeckGeometry, Workspace

__all__ = [
    "OFFSET_MODES",
    "CalibrationParams",
    "calibrated_motor_angles",
    "fit_calibration",
    "CalibratedAnalyticalIK",
    "MODEL_KIND",
]

MODEL_KIND = "calibrated-cc"
OFFSET_MODES = ("none", "common", "per-motor")


@dataclass(frozen=True)
class CalibrationParams:
    """Fitted geometry: metres, rad; ``offsets_rad`` has three entries (equal when common)."""

    length_m: float
    anchor_radius_m: float
    winch_radius_m: float
    orientation_offset_rad: float = 0.0
    offsets_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cable_angles_rad: tuple[float, float, float] = (math.pi / 2, 7 * math.pi / 6, 11 * math.pi / 6)

    @classmethod
    def nominal(cls, geometry: NeckGeometry) -> "CalibrationParams":
        return cls(geometry.length_m, geometry.base_radius_m, geometry.winch_radius_m,
                   cable_angles_rad=tuple(geometry.cable_angles_rad))

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["offsets_rad"] = list(self.offsets_rad)
        d["cable_angles_rad"] = list(self.cable_angles_rad)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "CalibrationParams":
        try:
            return cls(float(d["length_m"]), float(d["anchor_radius_m"]), float(d["winch_radius_m"]),
                       float(d.get("orientation_offset_rad", 0.0)),
                       tuple(float(x) for x in d.get("offsets_rad", (0.0, 0.0, 0.0))),  # type: ignore[arg-type]
                       tuple(float(x) for x in d["cable_angles_rad"]))  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(f"calibration parameters: bad or missing {exc}") from None


def calibrated_motor_angles(alpha: np.ndarray, beta: np.ndarray, p: CalibrationParams) -> np.ndarray:
    """Motor angles of the calibrated model, rad, shape (n, 3); alpha, beta in rad."""
    a = np.asarray(alpha, float).reshape(-1)
    b = np.asarray(beta, float).reshape(-1) + p.orientation_offset_rad
    half = 0.5 * a
    h = np.sin(half)
    mean = p.length_m * (1.0 - np.sinc(half / np.pi))
    phi = np.asarray(p.cable_angles_rad)
    out = (mean[:, None] + 2.0 * p.anchor_radius_m * h[:, None] * np.cos(b[:, None] - phi)) / p.winch_radius_m
    return out + np.asarray(p.offsets_rad)


def fit_calibration(alpha: np.ndarray, beta: np.ndarray, theta: np.ndarray, nominal: CalibrationParams,
                    *, offsets: str = "common", prior_weight: float = 1e-3,
                    loss: str = "soft_l1", f_scale_rad: float = 0.05) -> tuple[CalibrationParams, dict[str, Any]]:
    """Least-squares fit of :class:`CalibrationParams` to (pose, motor angles) samples.

    Args:
        alpha, beta: measured poses, rad, shape (n,).
        theta: measured motor angles, rad, shape (n, 3).
        nominal: starting point and the prior's winch radius.
        offsets: ``none`` | ``common`` | ``per-motor``.
        prior_weight: weight of log(r / r_nominal) (see the module docstring).
        loss, f_scale_rad: ``least_squares`` robust loss and its scale.

    Returns:
        The fitted parameters and a dict of fit diagnostics (rmse_deg, cost, status).
    """
    from scipy.optimize import least_squares

    if offsets not in OFFSET_MODES:
        raise ConfigError(f"offsets: expected one of {', '.join(OFFSET_MODES)}, got {offsets!r}")
    alpha = np.asarray(alpha, float).reshape(-1)
    beta = np.asarray(beta, float).reshape(-1)
    theta = np.asarray(theta, float).reshape(-1, 3)
    if not (alpha.size == beta.size == theta.shape[0]) or alpha.size < 6:
        raise InputError(f"fit_calibration: need >= 6 matching samples, got {alpha.size}, {beta.size}, "
                         f"{theta.shape}")
    n_off = {"none": 0, "common": 1, "per-motor": 3}[offsets]
    r0 = nominal.winch_radius_m

    def unpack(x: np.ndarray) -> CalibrationParams:
        off = (0.0,) * 3 if n_off == 0 else ((float(x[4]),) * 3 if n_off == 1 else tuple(map(float, x[4:7])))
        return CalibrationParams(float(np.exp(x[0])), float(np.exp(x[1])), float(np.exp(x[2])),
                                 float(x[3]), off, nominal.cable_angles_rad)  # type: ignore[arg-type]

    def residuals(x: np.ndarray) -> np.ndarray:
        p = unpack(x)
        res = (calibrated_motor_angles(alpha, beta, p) - theta).reshape(-1)
        return np.concatenate([res, [prior_weight * math.sqrt(res.size) * (x[2] - math.log(r0))]])

    x0 = np.concatenate([[math.log(nominal.length_m), math.log(nominal.anchor_radius_m), math.log(r0),
                          nominal.orientation_offset_rad], np.zeros(n_off)])
    if n_off:
        x0[4:] = np.median(theta - calibrated_motor_angles(alpha, beta, unpack(x0)), axis=0).mean() \
            if n_off == 1 else np.median(theta - calibrated_motor_angles(alpha, beta, unpack(x0)), axis=0)
    sol = least_squares(residuals, x0, loss=loss, f_scale=f_scale_rad, x_scale="jac", max_nfev=2000)
    p = unpack(sol.x)
    err = calibrated_motor_angles(alpha, beta, p) - theta
    info = {"rmse_deg": float(np.sqrt(np.mean(err ** 2)) * 180 / math.pi), "cost": float(sol.cost),
            "status": int(sol.status), "nfev": int(sol.nfev), "n_samples": int(alpha.size),
            "offsets": offsets, "prior_weight": prior_weight, "loss": loss}
    return p, info


class CalibratedAnalyticalIK(InverseKinematics):
    """The CC IK with fitted geometry, orientation offset and motor offsets (module docstring).

    Args:
        geometry: the neck served (workspace, id); its values are the nominal start.
        params: fitted parameters (None: the nominal geometry, no offsets).
        workspace: overrides the neck's workspace.
        fit_info: diagnostics of the fit (kept for ``describe`` and the folder).
    """

    model_kind = MODEL_KIND
    payload_aware = False

    def __init__(self, geometry: NeckGeometry, params: CalibrationParams | None = None,
                 workspace: Workspace | None = None, fit_info: Mapping[str, Any] | None = None) -> None:
        super().__init__(geometry, workspace)
        self.params = params if params is not None else CalibrationParams.nominal(geometry)
        self.fit_info = dict(fit_info or {})

    @classmethod
    def fit(cls, geometry: NeckGeometry, inclination_deg: np.ndarray, orientation_deg: np.ndarray,
            theta_rad: np.ndarray, **kwargs: Any) -> "CalibratedAnalyticalIK":
        """Fit to measured poses (deg) and motor angles (rad, (n, 3)); kwargs to :func:`fit_calibration`."""
        params, info = fit_calibration(np.deg2rad(inclination_deg), np.deg2rad(orientation_deg),
                                       theta_rad, CalibrationParams.nominal(geometry), **kwargs)
        return cls(geometry, params, fit_info=info)

    @classmethod
    def fit_dataset(cls, geometry: NeckGeometry, dataset, split: str | None = "train",
                    **kwargs: Any) -> "CalibratedAnalyticalIK":
        """Fit on a dataset's rows (``split``: train, val or None for all)."""
        frame = dataset.frame if split is None else dataset.subset(split)
        ik = cls.fit(geometry, frame["inclination_deg"].to_numpy(), frame["orientation_deg"].to_numpy(),
                     frame[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy(), **kwargs)
        ik.training_domain = TrainingDomain.from_samples(
            frame["inclination_deg"].to_numpy(), frame["orientation_deg"].to_numpy(), None,
            getattr(dataset, "manifest_hash", None))
        return ik

    def _motor_angles(self, alpha, beta, payload):
        return calibrated_motor_angles(alpha, beta, self.params)

    def _describe_extra(self) -> dict[str, Any]:
        return {"params": self.params.to_dict(), "fit": self.fit_info}

    # -- model folder -----------------------------------------------------------------------
    def export(self, folder: str | Path, metrics: Mapping[str, Any] | None = None) -> Path:
        """Write a model folder (config.json only: the parameters are the model)."""
        from neckid.ik.folder import write_model_folder

        return write_model_folder(folder, MODEL_KIND, {"params": self.params.to_dict(),
                                                       "fit": self.fit_info},
                                  None, self.geometry, training_domain=self.training_domain,
                                  metrics=metrics)

    @classmethod
    def from_folder(cls, mf, geometry: NeckGeometry | None = None, **kwargs: Any) -> "CalibratedAnalyticalIK":
        from neckid.ik.folder import folder_geometry

        rec = mf.record
        ik = cls(folder_geometry(mf, geometry), CalibrationParams.from_dict(rec.params),
                 fit_info=rec.fit)
        if rec.training_domain is not None:
            ik.training_domain = TrainingDomain.from_dict(rec.training_domain.model_dump())
        return ik

    @property
    def model_id(self) -> str:
        import hashlib
        import json

        h = hashlib.sha256(json.dumps(self.params.to_dict(), sort_keys=True).encode()).hexdigest()
        return f"{MODEL_KIND}:{self.geometry.name}:{h[:12]}"
