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
quasi-static model can be compared with). The files are read strictly
(:mod:`neckid.csvio`). Every kind of spring recording, closed loop included
(whose encoders are in another unit, found in
:mod:`neckid.datasets.humasoft_sources`), enters through the importer's frame:
:func:`steady_states_from_frame` averages the settled rows of each pose of an
imported dataset, so the units and settling windows stay in one place.

Cost, measured on the shared two-core machine (spring neck): one cold
:meth:`VirtualNeck.settle` of the 70 open-loop poses takes 0.4 to 0.5 s on a quiet
machine (Newton from the constant-curvature start, up to 40 iterations); started
from the previous solution (a small parameter step of the fit) it takes 0.06 s
(6 iterations). :func:`fit_twin` therefore warm-starts every evaluation from the
last converged solve of each pose. The 42-pose, three-parameter calibration of
configs/twin/spring.yaml took 98 s cold (load about 2); a per-fold refit
(:data:`FAST_FIT`, at most 6 poses per file, ``max_nfev`` 5, started from the
spring.yaml values, :func:`neckid.report.transfer.calibrate_on`) takes seconds
to tens of seconds. :func:`residual_report` states the residual per payload and
per file.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from neckid.csvio import read_numeric_csv
from neckid.errors import ConfigError, InputError
from neckid.necks.geometry import NeckGeometry
from neckid.twin.config import TwinConfig
from neckid.units import DEG2RAD, RAD2DEG

__all__ = [
    "FAST_FIT",
    "FIT_KEYS",
    "CalibrationResult",
    "SteadyStates",
    "fit_imu_error",
    "fit_twin",
    "residual_report",
    "steady_states_from_frame",
    "steady_states_open_loop",
    "steady_states_step",
]

#: Fit parameter name -> (config section, key).
FIT_KEYS = {
    "bending_scale": ("rod", "bending_scale"),
    "stiffness_n_m": ("cables", "stiffness_n_m"),
    "winch_radius_scale": ("imperfections", "winch_radius_scale"),
    "payload_com_height_m": ("loads", "payload_com_height_m"),
    "axial_scale": ("rod", "axial_scale"),
}

#: The parameters a per-fold calibration refits (the two the inclination is
#: sensitive to; the cable stiffness of configs/twin/spring.yaml, 9.7e4 N/m, is so
#: far above the spring's own 2000 N/m that the inclination barely moves with it).
FAST_FIT = ("bending_scale", "winch_radius_scale")

_ENC = ("encoder1", "encoder2", "encoder3")
_POSE = ("inclination_sensor", "orientation_sensor")
_MOTORS = ("theta1_rad", "theta2_rad", "theta3_rad")


@dataclass(frozen=True)
class SteadyStates:
    """Held poses: encoder angles (n, 3) rad, payload (n,) kg, IMU pose (n,) deg.

    ``files``: the recording each pose comes from, (n,) str (for the residual
    report per file); ``source`` names them all.
    """

    motor_angles_rad: np.ndarray
    payload_kg: np.ndarray
    inclination_deg: np.ndarray
    orientation_deg: np.ndarray
    source: str = ""
    files: np.ndarray | None = None

    def file_names(self) -> np.ndarray:
        """The recording of each pose (``source`` repeated when ``files`` is None)."""
        if self.files is not None:
            return np.asarray(self.files, dtype=object)
        return np.full(len(self), self.source, dtype=object)

    def __add__(self, other: SteadyStates) -> SteadyStates:
        return SteadyStates(np.vstack([self.motor_angles_rad, other.motor_angles_rad]),
                            np.r_[self.payload_kg, other.payload_kg],
                            np.r_[self.inclination_deg, other.inclination_deg],
                            np.r_[self.orientation_deg, other.orientation_deg],
                            "+".join(s for s in (self.source, other.source) if s),
                            np.r_[self.file_names(), other.file_names()])

    def __len__(self) -> int:
        return len(self.payload_kg)

    def subset(self, index: np.ndarray) -> SteadyStates:
        """The poses ``index`` (an integer or boolean array)."""
        files = self.file_names()[index]
        return SteadyStates(self.motor_angles_rad[index], self.payload_kg[index],
                            self.inclination_deg[index], self.orientation_deg[index],
                            ",".join(dict.fromkeys(files)), files)


def _read(path: Path, columns: Sequence[str]):
    """The numeric ``columns`` of a recording, read strictly (:func:`neckid.csvio.read_numeric_csv`)."""
    return read_numeric_csv(path, required=tuple(columns), extra="ignore",
                            label=f"recording {path.name}")


def _circular_mean_deg(a_deg: np.ndarray) -> float:
    # Orientations of a held pose straddle 0/360 near 0 deg: a plain mean would give 180.
    r = np.asarray(a_deg, float) * DEG2RAD
    return float(np.mod(np.arctan2(np.sin(r).mean(), np.cos(r).mean()) * RAD2DEG, 360.0))


def steady_states_open_loop(path: str | Path, payload_kg: float, tail: int = 50,
                            every: int = 1) -> SteadyStates:
    """Held poses of a spring-open-loop file (blocks of equal pose targets), encoders in deg."""
    path = Path(path)
    t = _read(path, ("inclination_target", "orientation_target", *_ENC, *_POSE))
    key = np.column_stack([t["inclination_target"], t["orientation_target"]])
    start = np.r_[0, np.flatnonzero(np.any(np.diff(key, axis=0) != 0, axis=1)) + 1, len(t)]
    enc = np.column_stack([t[c] for c in _ENC])
    enc_deg, inc_deg, ori_deg = [], [], []
    for a, b in itertools.pairwise(start):
        s = slice(max(a, b - tail), b)
        enc_deg.append(enc[s].mean(axis=0))
        inc_deg.append(t["inclination_sensor"][s].mean())
        ori_deg.append(_circular_mean_deg(t["orientation_sensor"][s]))
    sl = slice(None, None, every)
    n = len(inc_deg[sl])
    return SteadyStates(np.array(enc_deg)[sl] * DEG2RAD, np.full(n, float(payload_kg)),
                        np.array(inc_deg)[sl], np.array(ori_deg)[sl], path.name,
                        np.full(n, path.name, dtype=object))


def steady_states_step(paths: Sequence[str | Path], tail: int = 100) -> SteadyStates:
    """Final states of three-necks-step files; the payload is read from ``..._<g>gr.csv``."""
    enc_deg, pay, inc_deg, ori_deg, names = [], [], [], [], []
    for p in paths:
        p = Path(p)
        grams = p.stem.rsplit("_", 1)[-1].removesuffix("gr")
        try:
            pay.append(float(grams) / 1000.0)
        except ValueError:
            raise ConfigError(f"{p.name}: cannot read the payload from the name") from None
        t = _read(p, (*_ENC, *_POSE))
        s = slice(max(0, len(t) - tail), len(t))
        enc_deg.append(np.column_stack([t[c] for c in _ENC])[s].mean(axis=0))
        inc_deg.append(t["inclination_sensor"][s].mean())
        ori_deg.append(_circular_mean_deg(t["orientation_sensor"][s]))
        names.append(p.name)
    return SteadyStates(np.array(enc_deg) * DEG2RAD, np.array(pay), np.array(inc_deg),
                        np.array(ori_deg), ",".join(names), np.array(names, dtype=object))


def steady_states_from_frame(frame, *, poses_per_file: int | None = None) -> SteadyStates:
    """Held poses of an imported dataset frame: the mean of each pose's rows.

    ``frame`` has the dataset schema's columns (``pose_id``, ``source``,
    ``payload_kg``, ``theta1..3_rad``, ``inclination_deg``, ``orientation_deg``),
    e.g. :func:`neckid.datasets.humasoft.import_humasoft`'s, which keeps only the
    settled rows of each pose with each recording kind's window and encoder unit
    (:mod:`neckid.datasets.humasoft_sources`: the closed-loop encoders are
    42.78 deg per unit). ``poses_per_file``: keep at most this many evenly spaced
    poses of each file (a cheaper fit: the 70-pose open-loop files shrink, the
    3-pose closed-loop and 1-pose step files stay whole); None keeps all. Poses
    keep the frame's order.
    """
    need = ("pose_id", "source", "payload_kg", *_MOTORS, "inclination_deg", "orientation_deg")
    missing = [c for c in need if c not in frame.columns]
    if missing:
        raise InputError(f"steady states: the frame lacks column {missing[0]!r}")
    if len(frame) == 0:
        raise InputError("steady states: the frame has no rows")
    if poses_per_file is not None and (isinstance(poses_per_file, bool) or not isinstance(
            poses_per_file, (int, np.integer)) or poses_per_file < 1):
        raise InputError(f"poses_per_file={poses_per_file!r}: must be an integer >= 1 or None")
    g = frame.groupby(["source", "pose_id"], sort=False)
    mean = g[[*_MOTORS, "inclination_deg", "payload_kg"]].mean()
    ori = g["orientation_deg"].agg(_circular_mean_deg)
    if poses_per_file is not None:
        keep = np.zeros(len(mean), dtype=bool)
        for idx in mean.groupby(level=0, sort=False).indices.values():
            pick = np.linspace(0, len(idx) - 1, min(poses_per_file, len(idx))).round().astype(int)
            keep[idx[np.unique(pick)]] = True
        mean, ori = mean[keep], ori[keep]
    files = mean.index.get_level_values(0).to_numpy(dtype=object)
    return SteadyStates(mean[list(_MOTORS)].to_numpy(float), mean["payload_kg"].to_numpy(float),
                        mean["inclination_deg"].to_numpy(float), ori.to_numpy(float),
                        ",".join(dict.fromkeys(files)), files)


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


def _predict(geometry: NeckGeometry, config: TwinConfig, data: SteadyStates, warm_start=None):
    from neckid.twin.neck import VirtualNeck

    neck = VirtualNeck(geometry, config, seed=0)
    return neck.settle(data.motor_angles_rad, data.payload_kg, check_tension=False,
                       warm_start=warm_start)


def _residuals(geometry, config, data, warm_start=None):
    res = _predict(geometry, config, data, warm_start)
    inc_deg = np.degrees(res.inclination_rad)
    r = inc_deg - data.inclination_deg
    # A solve that failed must not look like a good fit.
    return np.where(res.converged, r, 30.0), res


def fit_twin(geometry: NeckGeometry, data: SteadyStates, config: TwinConfig | None = None,
             fit: Sequence[str] = ("bending_scale", "stiffness_n_m", "winch_radius_scale"),
             bounds: dict[str, tuple[float, float]] | None = None,
             max_nfev: int = 40) -> CalibrationResult:
    """Fit the twin's free parameters to held poses (see the module docstring).

    Every evaluation after the first warm-starts the statics from the last
    converged solution (the fit's steps are small; the module docstring has the
    cost), so the result equals a cold-started fit to the solver's tolerance.

    Args:
        geometry: the neck the recordings are of.
        data: held poses (:func:`steady_states_open_loop`, :func:`steady_states_step`,
            :func:`steady_states_from_frame`).
        config: the starting config (its random imperfections are switched off:
            the fit is of the mean neck); its values are the fit's start, e.g.
            configs/twin/spring.yaml's calibrated ones for a per-fold refit.
        fit: names from :data:`FIT_KEYS` (:data:`FAST_FIT` for a quick refit).
        bounds: optional (low, high) per name.
        max_nfev: the most residual evaluations of ``least_squares`` (the finite-
            difference Jacobian's are counted apart by scipy: one per parameter).
    """
    from scipy.optimize import least_squares

    if len(data) == 0:
        raise InputError("fit_twin: no held poses to fit")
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
    # Per pose, the base wrench of its last converged solve (a pose that has not
    # converged yet keeps its latest iterate; the statics retry it from wider starts).
    last: dict[str, Any] = {"ws": None, "n_eval": 0}

    def fun(z):
        r, res = _residuals(geometry, _configure(base, names, np.exp(z)), data, last["ws"])
        last["n_eval"] += 1
        if last["ws"] is None:
            last["ws"] = (res.base_force_n.copy(), res.base_moment_n_m.copy())
        else:
            ok = res.converged
            last["ws"][0][ok], last["ws"][1][ok] = res.base_force_n[ok], res.base_moment_n_m[ok]
        return r

    r0 = fun(z0)
    sol = least_squares(fun, z0, bounds=(lo, hi), diff_step=1e-3, max_nfev=max_nfev,
                        x_scale=1.0)
    values = np.exp(sol.x)
    cfg = _configure(base, names, values)
    r, res = _residuals(geometry, cfg, data, last["ws"])
    dori = (np.degrees(res.orientation_rad) - data.orientation_deg + 180.0) % 360.0 - 180.0
    dori = dori[np.isfinite(dori)]
    return CalibrationResult(
        params={n: float(v) for n, v in zip(names, values)}, config=cfg, residuals_deg=r,
        rms_deg=float(np.sqrt(np.mean(r * r))), max_abs_deg=float(np.abs(r).max()),
        orientation_rms_deg=float(np.sqrt(np.mean(dori**2))) if dori.size else float("nan"),
        initial_rms_deg=float(np.sqrt(np.mean(r0 * r0))), n_poses=len(data),
        converged=bool(sol.success),
        extra={"source": data.source, "nfev": int(sol.nfev), "n_settle": last["n_eval"] + 1})


def residual_report(result: CalibrationResult, data: SteadyStates, *,
                    initial: CalibrationResult | None = None):
    """The inclination residual of a calibration per payload and per file (deg).

    Returns a ``pandas.DataFrame``, one row per payload (``scope`` "payload",
    ``file`` "all") then one per file (``scope`` "file"): ``payload_kg``,
    ``poses``, ``rms_deg``, ``mean_deg`` (the signed mean: the twin over (+) or
    under (-) the IMU), ``max_abs_deg``. ``data`` are the poses ``result`` was
    computed on, in the same order.
    """
    import pandas as pd

    r = np.asarray(result.residuals_deg, float)
    if r.shape != (len(data),):
        raise InputError(f"residual_report: {r.size} residuals for {len(data)} poses")
    pay = np.round(np.asarray(data.payload_kg, float), 6)
    files = data.file_names()
    rows = []

    def row(scope, payload, name, m):
        v = r[m]
        rows.append({"scope": scope, "payload_kg": float(payload), "file": name,
                     "poses": int(m.sum()), "rms_deg": float(np.sqrt(np.mean(v * v))),
                     "mean_deg": float(v.mean()), "max_abs_deg": float(np.abs(v).max())})

    for p in np.unique(pay):
        row("payload", p, "all", pay == p)
    for name in dict.fromkeys(files):
        m = files == name
        row("file", pay[m][0], str(name), m)
    return pd.DataFrame(rows)


def fit_imu_error(path: str | Path, taus_s: Sequence[float] = (0.0, 0.1, 0.25, 0.5, 0.75, 1.0)
                  ) -> dict[str, Any]:
    """Size the IMU error model from mocap-vs-imu: per axis IMU = scale * lag(mocap) + bias.

    The lag is a first-order filter of time constant tau on the mocap angle
    (picked from ``taus_s`` by least squares); noise is the sample-to-sample
    standard deviation of the IMU signal over sqrt(2) (white noise estimate, the
    motion being smooth at 100 Hz). Returns degrees and seconds.
    """
    d = _read(Path(path), ("timestamp", "Mocap-roll", "Mocap-pitch", "Imu-roll", "Imu-pitch"))
    t = d["timestamp"]
    dt = float(np.median(np.diff(t)))
    out: dict[str, Any] = {"dt_s": dt}
    for ax in ("roll", "pitch"):
        m = d[f"Mocap-{ax}"]
        i = d[f"Imu-{ax}"]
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
