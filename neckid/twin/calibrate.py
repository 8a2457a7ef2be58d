"""Calibration of the virtual neck against the real HumaSoft recordings (data/humasoft).

What is fitted, and against what: the recordings give, per held pose, the motor
angles the encoders measured and the pose the IMU measured. The twin is driven
with those encoder angles (deg -> rad) and its settled inclination is compared
with the IMU's; the free parameters are found by ``scipy.optimize.least_squares``
on log-parameters (so they stay positive) with the residuals in degrees:

* ``rod.bending_scale``: the printed link / the spring is not the ideal section;
* ``cables.stiffness_n_m``: the effective stiffness of the cable path;
* ``imperfections.winch_radius_scale``: the recordings' winch (pulley) radius
  differs from the preset's (the group's rigs used several);
* optionally ``loads.payload_com_height_m``.

Only the inclination is fitted: the IMU orientation of these recordings carries
the group's own heading offsets. The orientation residual is reported as well.
The IMU's own errors are sized separately, from mocap-vs-imu
(:func:`fit_imu_error`).

Steady states: the mean of the last ``tail`` rows of every held pose (the IMU
needs about 2 s to settle, thesis Figure 5.4, so the end of a hold is what a
quasi-static model can be compared with).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from neckid.errors import ConfigError
from neckid.necks.geometry import NeckGeometry
from neckid.twin.config import TwinConfig

__all__ = ["SteadyStates", "CalibrationResult", "steady_states_open_loop",
           "steady_states_step", "fit_twin", "fit_imu_error", "FIT_KEYS"]

#: Fit parameter name -> (config section, key).
FIT_KEYS = {
    "bending_scale": ("rod", "bending_scale"),
    "stiffness_n_m": ("cables", "stiffness_n_m"),
    "winch_radius_scale": ("imperfections", "winch_radius_scale"),
    "payload_com_height_m": ("loads", "payload_com_height_m"),
    "axial_scale": ("rod", "axial_scale"),
}


@dataclass(frozen=True)
class SteadyStates:
    """Held poses of a recording: encoder angles (n, 3) rad, payload (n,) kg, IMU pose (n,) deg."""

    motor_angles_rad: np.ndarray
    payload_kg: np.ndarray
    inclination_deg: np.ndarray
    orientation_deg: np.ndarray
    source: str = ""

    def __add__(self, other: "SteadyStates") -> "SteadyStates":
        return SteadyStates(np.vstack([self.motor_angles_rad, other.motor_angles_rad]),
                            np.r_[self.payload_kg, other.payload_kg],
                            np.r_[self.inclination_deg, other.inclination_deg],
                            np.r_[self.orientation_deg, other.orientation_deg],
                            "+".join(s for s in (self.source, other.source) if s))

    def __len__(self) -> int:
        return len(self.payload_kg)


def _read(path: Path):
    import pandas as pd

    if not path.is_file():
        raise ConfigError(f"recording {str(path)!r} does not exist")
    return pd.read_csv(path)


def steady_states_open_loop(path: str | Path, payload_kg: float, tail: int = 50,
                            every: int = 1) -> SteadyStates:
    """Held poses of a spring-open-loop file (blocks of equal pose targets)."""
    d = _read(Path(path))
    key = d["inclination_target"].astype(str) + "/" + d["orientation_target"].astype(str)
    block = (key != key.shift()).cumsum()
    enc_deg, inc_deg, ori_deg = [], [], []
    for _, g in d.groupby(block, sort=False):
        t = g.tail(tail)
        enc_deg.append(t[["encoder1", "encoder2", "encoder3"]].mean().to_numpy())
        inc_deg.append(t["inclination_sensor"].mean())
        ori_deg.append(t["orientation_sensor"].mean())
    sl = slice(None, None, every)
    n = len(inc_deg[sl])
    return SteadyStates(np.radians(np.array(enc_deg)[sl]), np.full(n, payload_kg),
                        np.array(inc_deg)[sl], np.array(ori_deg)[sl], Path(path).name)


def steady_states_step(paths: Sequence[str | Path], tail: int = 100) -> SteadyStates:
    """Final states of three-necks-step files; the payload is read from ``..._<g>gr.csv``."""
    enc_deg, pay, inc_deg, ori_deg = [], [], [], []
    for p in paths:
        p = Path(p)
        d = _read(p).tail(tail)
        grams = p.stem.rsplit("_", 1)[-1].removesuffix("gr")
        try:
            pay.append(float(grams) / 1000.0)
        except ValueError:
            raise ConfigError(f"{p.name}: cannot read the payload from the name") from None
        enc_deg.append(d[["encoder1", "encoder2", "encoder3"]].mean().to_numpy())
        inc_deg.append(d["inclination_sensor"].mean())
        ori_deg.append(d["orientation_sensor"].mean())
    return SteadyStates(np.radians(np.array(enc_deg)), np.array(pay), np.array(inc_deg),
                        np.array(ori_deg),
                        ",".join(Path(p).name for p in paths))


@dataclass
class CalibrationResult:
    """Fitted parameters and residuals (deg) of :func:`fit_twin`."""

    params: dict[str, float]
    config: TwinConfig
    residuals_deg: np.ndarray
    rms_deg: float
    max_abs_deg: float
    orientation_rms_deg: float
    initial_rms_deg: float
    n_poses: int
    converged: bool
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"params": self.params, "rms_deg": self.rms_deg, "max_abs_deg": self.max_abs_deg,
                "orientation_rms_deg": self.orientation_rms_deg,
                "initial_rms_deg": self.initial_rms_deg, "n_poses": self.n_poses,
                "converged": self.converged, **self.extra}


def _configure(base: TwinConfig, names: Sequence[str], values: np.ndarray) -> TwinConfig:
    changes: dict[str, dict[str, float]] = {}
    for name, v in zip(names, values):
        sec, key = FIT_KEYS[name]
        changes.setdefault(sec, {})[key] = float(v)
    return base.replace(**changes)


def _predict(geometry: NeckGeometry, config: TwinConfig, data: SteadyStates):
    from neckid.twin.neck import VirtualNeck

    neck = VirtualNeck(geometry, config, seed=0)
    res = neck.settle(data.motor_angles_rad, data.payload_kg, check_tension=False)
    return res


def _residuals(geometry, config, data):
    res = _predict(geometry, config, data)
    inc_deg = np.degrees(res.inclination_rad)
    r = inc_deg - data.inclination_deg
    # A solve that failed must not look like a good fit.
    return np.where(res.converged, r, 30.0), res


def fit_twin(geometry: NeckGeometry, data: SteadyStates, config: TwinConfig | None = None,
             fit: Sequence[str] = ("bending_scale", "stiffness_n_m", "winch_radius_scale"),
             bounds: dict[str, tuple[float, float]] | None = None,
             max_nfev: int = 40) -> CalibrationResult:
    """Fit the twin's free parameters to held poses (see the module docstring).

    Args:
        geometry: the neck the recordings are of.
        data: held poses (:func:`steady_states_open_loop`, :func:`steady_states_step`).
        config: the starting config (its random imperfections are switched off:
            the fit is of the mean neck).
        fit: names from :data:`FIT_KEYS`.
        bounds: optional (low, high) per name.
    """
    from scipy.optimize import least_squares

    base = (config or TwinConfig()).ideal()
    names = list(fit)
    for n in names:
        if n not in FIT_KEYS:
            raise ConfigError(f"fit: unknown parameter {n!r} (allowed: {', '.join(FIT_KEYS)})")
    default_bounds = {"bending_scale": (0.02, 20.0), "stiffness_n_m": (100.0, 1e6),
                      "winch_radius_scale": (0.5, 2.0), "payload_com_height_m": (0.0, 0.2),
                      "axial_scale": (0.05, 20.0)}
    default_bounds.update(bounds or {})
    x0 = np.array([max(getattr(getattr(base, FIT_KEYS[n][0]), FIT_KEYS[n][1]), 1e-3)
                   for n in names])
    lo = np.log([default_bounds[n][0] if default_bounds[n][0] > 0 else 1e-3 for n in names])
    hi = np.log([default_bounds[n][1] for n in names])
    z0 = np.clip(np.log(x0), lo + 1e-9, hi - 1e-9)

    def fun(z):
        return _residuals(geometry, _configure(base, names, np.exp(z)), data)[0]

    r0 = fun(z0)
    sol = least_squares(fun, z0, bounds=(lo, hi), diff_step=1e-3, max_nfev=max_nfev,
                        x_scale=1.0)
    values = np.exp(sol.x)
    cfg = _configure(base, names, values)
    r, res = _residuals(geometry, cfg, data)
    dori = (np.degrees(res.orientation_rad) - data.orientation_deg + 180.0) % 360.0 - 180.0
    dori = dori[np.isfinite(dori)]
    return CalibrationResult(
        params={n: float(v) for n, v in zip(names, values)}, config=cfg, residuals_deg=r,
        rms_deg=float(np.sqrt(np.mean(r * r))), max_abs_deg=float(np.abs(r).max()),
        orientation_rms_deg=float(np.sqrt(np.mean(dori**2))) if dori.size else float("nan"),
        initial_rms_deg=float(np.sqrt(np.mean(r0 * r0))), n_poses=len(data),
        converged=bool(sol.success), extra={"source": data.source, "nfev": int(sol.nfev)})


def fit_imu_error(path: str | Path, taus_s: Sequence[float] = (0.0, 0.1, 0.25, 0.5, 0.75, 1.0)
                  ) -> dict[str, Any]:
    """Size the IMU error model from mocap-vs-imu: per axis IMU = scale * lag(mocap) + bias.

    The lag is a first-order filter of time constant tau on the mocap angle
    (picked from ``taus_s`` by least squares); noise is the sample-to-sample
    standard deviation of the IMU signal over sqrt(2) (white noise estimate, the
    motion being smooth at 100 Hz). Returns degrees and seconds.
    """
    d = _read(Path(path))
    t = d["timestamp"].to_numpy()
    dt = float(np.median(np.diff(t)))
    out: dict[str, Any] = {"dt_s": dt}
    for ax in ("roll", "pitch"):
        m = d[f"Mocap-{ax}"].to_numpy()
        i = d[f"Imu-{ax}"].to_numpy()
        best = None
        for tau in taus_s:
            a = math.exp(-dt / tau) if tau > 0 else 0.0
            y = np.empty_like(m)
            y[0] = m[0]
            for k in range(1, len(m)):
                y[k] = a * y[k - 1] + (1.0 - a) * m[k]
            A = np.c_[y, np.ones_like(y)]
            coef = np.linalg.lstsq(A, i, rcond=None)[0]
            rms = float(np.sqrt(np.mean((A @ coef - i) ** 2)))
            if best is None or rms < best[0]:
                best = (rms, tau, coef)
        rms, tau, coef = best
        out[ax] = {"scale": float(coef[0]), "bias_deg": float(coef[1]), "tau_s": tau,
                   "fit_rms_deg": rms,
                   "raw_rms_deg": float(np.sqrt(np.mean((i - m) ** 2))),
                   "noise_std_deg": float(np.std(np.diff(i)) / math.sqrt(2.0))}
    return out
