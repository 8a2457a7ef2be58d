"""Calibration of the twin's dynamics on open-loop steps (data/humasoft/three-necks-step).

The step files of the spring neck (``test_spring_{0,200,...,1000}gr.csv``: 100 Hz,
3 s, one step of the motors from rest to the group's IK of inclination 20 deg at
orientation 90 deg) record the motor targets, the encoders and the IMU. They are
independent of the closed-loop files (spring-closed-loop), which stay the
validation of :mod:`neckid.report.settling`: nothing here reads them.

What is fitted, and against what: the twin (:class:`neckid.twin.VirtualNeck`
with ``dynamics.enabled``) is stepped from rest to each file's motor targets
at its payload and its IMU inclination and encoder 1 are sampled at the file's
instants. The residuals are the *normalised* step responses,
(y(t) - y(0)) / (y_final - y(0)) for the IMU inclination and encoder 1 (y_final:
the mean of the last second), twin minus recording, over the first
``window_s``: the shape of the transient (rise, overshoot, ringing frequency
and decay), not the statics' final value, which :func:`neckid.twin.calibrate.fit_twin`
fits on held poses. ``scipy.optimize.least_squares`` works on the log of the
parameters (:data:`DYNAMICS_KEYS`): the damping ratio and pivot depth of the
head's rocking (:mod:`neckid.twin.dynamics`), the IMU filter's time constant
and the drives' profile velocity and acceleration. Its start for the pivot
depth comes from the ringing frequencies (:func:`pivot_from_frequencies`).

Run without a script (prints the fit, RMS before/after, per file)::

    python -m neckid.twin.step_fit data/humasoft/three-necks-step/test_spring_*gr.csv
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from neckid.errors import ConfigError, InputError
from neckid.twin.config import TwinConfig
from neckid.units import DEG2RAD, RAD2DEG

__all__ = ["DYNAMICS_KEYS", "StepRecord", "fit_step_dynamics", "pivot_from_frequencies", "read_step_records",
           "ringing_frequency_hz", "simulate_step", "step_residuals"]

#: Fit parameter name -> (config section, key, lower bound, upper bound): the bounds keep
#: the parameters physical (a profile velocity above the velocity loop's
#: ``drive.max_velocity_rad_s`` of 40 rad/s, or an acceleration above 1e5 rad/s^2, no
#: longer changes the motion: the velocity loop's pole limits it).
DYNAMICS_KEYS = {
    "damping_ratio": ("dynamics", "damping_ratio", 0.005, 1.0),
    "pivot_depth_m": ("dynamics", "pivot_depth_m", 1e-3, 0.1),
    "imu_time_constant_s": ("imu", "filter_time_constant_s", 1e-3, 1.0),
    "profile_velocity_rad_s": ("drive", "profile_velocity_rad_s", 0.5, 40.0),
    "profile_acceleration_rad_s2": ("drive", "profile_acceleration_rad_s2", 10.0, 1e5),
}


@dataclass(frozen=True)
class StepRecord:
    """One open-loop step: times (n,) s, motor targets (3,) rad, encoders (n, 3) rad,
    IMU inclination (n,) deg, payload kg."""

    name: str
    payload_kg: float
    time_s: np.ndarray
    motor_targets_rad: np.ndarray
    encoders_rad: np.ndarray
    inclination_deg: np.ndarray


def read_step_records(paths: Sequence[str | Path]) -> list[StepRecord]:
    """The step files, read strictly (the readers of :mod:`neckid.twin.calibrate`);
    units as :mod:`neckid.datasets.humasoft_sources` finds them (degrees)."""
    from neckid.twin.calibrate import _read

    out = []
    for p in map(Path, paths):
        grams = p.stem.rsplit("_", 1)[-1].removesuffix("gr")
        try:
            payload = float(grams) / 1000.0
        except ValueError:
            raise ConfigError(f"{p.name}: cannot read the payload from the name") from None
        cols = ("time", "motor_target1", "motor_target2", "motor_target3", "encoder1", "encoder2",
                "encoder3", "inclination_sensor")
        t = _read(p, cols)
        targets = np.array([t[f"motor_target{i}"][0] for i in (1, 2, 3)]) * DEG2RAD
        for i in (1, 2, 3):
            if np.ptp(t[f"motor_target{i}"]) > 1e-9:
                raise InputError(f"{p.name}: motor_target{i} changes: not a single step")
        enc = np.column_stack([t[f"encoder{i}"] for i in (1, 2, 3)]) * DEG2RAD
        out.append(StepRecord(p.name, payload, np.asarray(t["time"], float), targets, enc,
                              np.asarray(t["inclination_sensor"], float)))
    if not out:
        raise InputError("step fit: no step files given")
    return out


def simulate_step(config: TwinConfig, record: StepRecord, *, geometry="spring", seed: int = 0
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The twin's IMU inclination (n,) deg and encoders (n, 3) rad at the record's instants,
    stepped from rest to its motor targets at its payload (command at t = 0)."""
    from neckid.twin.neck import VirtualNeck

    sim = VirtualNeck(geometry, config, seed=seed).simulator(payload_kg=record.payload_kg)
    sim.command(record.motor_targets_rad)
    dt = float(np.median(np.diff(record.time_s)))
    rows = sim.advance_sampled(float(record.time_s[-1] - record.time_s[0]) + dt, dt)
    n = record.time_s.size
    inc = np.array([r[4].inclination_rad for r in rows[:n]]) * RAD2DEG
    enc = np.array([r[1] for r in rows[:n]])
    return inc, enc


def ringing_frequency_hz(time_s: np.ndarray, value: np.ndarray, start_s: float = 0.3,
                         end_s: float = 2.5) -> float:
    """The frequency of the strongest ringing of a step response, Hz: the peak of the
    Hann-windowed spectrum of the detrended (quadratic) signal between the two times."""
    t, y = np.asarray(time_s, float), np.asarray(value, float)
    s = (t > start_s) & (t < end_s)
    if s.sum() < 16:
        raise InputError(f"ringing frequency: {int(s.sum())} samples in [{start_s}, {end_s}] s, need 16")
    z = y[s] - np.polyval(np.polyfit(t[s], y[s], 2), t[s])
    dt = float(np.median(np.diff(t[s])))
    nfft = 4096
    spec = np.abs(np.fft.rfft(z * np.hanning(z.size), nfft))
    f = np.fft.rfftfreq(nfft, dt)
    lo = np.searchsorted(f, 2.0 / (end_s - start_s))  # at least two periods in the window
    return float(f[lo + int(np.argmax(spec[lo:]))])


def pivot_from_frequencies(config: TwinConfig, records: Sequence[StepRecord], *, geometry="spring",
                           min_payload_kg: float = 0.4) -> dict[str, Any]:
    """The pivot depth c that makes sqrt(K / I(c)) the recorded ringing frequency.

    Per record with a payload of at least ``min_payload_kg`` (lighter heads ring
    too little to time), K is the statics' tilt stiffness at the record's final
    encoder angles (:func:`neckid.twin.dynamics.tilt_stiffness`) and I(c) =
    m_0 (c + h_0)^2 + m (c + h)^2 is solved for c >= 0. Returns the per-record
    frequencies and depths and their median.
    """
    from neckid.twin.dynamics import tilt_stiffness
    from neckid.twin.neck import VirtualNeck
    from neckid.twin.statics import platform_mass_kg

    neck = VirtualNeck(geometry, config, seed=0)
    m0 = platform_mass_kg(neck.geometry, config)
    h0, h = config.loads.platform_com_height_m, config.loads.payload_com_height_m
    rows = []
    for r in records:
        if r.payload_kg < min_payload_kg:
            continue
        f = ringing_frequency_hz(r.time_s, r.inclination_deg)
        theta = r.encoders_rad[-100:].mean(axis=0)
        k = tilt_stiffness(neck, theta, r.payload_kg)
        need = k / (2.0 * math.pi * f) ** 2
        # m0 (c + h0)^2 + m (c + h)^2 = need: a quadratic in c.
        a2, a1, a0 = m0 + r.payload_kg, 2 * (m0 * h0 + r.payload_kg * h), m0 * h0**2 + r.payload_kg * h**2 - need
        disc = a1 * a1 - 4 * a2 * a0
        c = (-a1 + math.sqrt(disc)) / (2 * a2) if disc >= 0 else float("nan")
        rows.append({"file": r.name, "payload_kg": r.payload_kg, "frequency_hz": f, "stiffness_n_m_rad": k,
                     "pivot_depth_m": c})
    depths = [x["pivot_depth_m"] for x in rows if math.isfinite(x["pivot_depth_m"]) and x["pivot_depth_m"] >= 0]
    if not depths:
        raise InputError("pivot from frequencies: no record rings at a frequency the statics can reach")
    return {"rows": rows, "pivot_depth_m": float(np.median(depths))}


def _normalised(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    final = float(np.mean(y[t >= t[-1] - 1.0]))
    span = final - float(y[0])
    if abs(span) < 1e-9:
        raise InputError("step fit: a response that does not move (final value = start)")
    return (y - y[0]) / span


def step_residuals(config: TwinConfig, records: Sequence[StepRecord], *, window_s: float = 2.0,
                   geometry="spring") -> tuple[np.ndarray, list[dict[str, float]]]:
    """Normalised twin-minus-recorded IMU inclination and encoder 1 over the first ``window_s``
    of each record (module docstring); also the RMS of each part per record."""
    parts, per = [], []
    for r in records:
        inc, enc = simulate_step(config, r, geometry=geometry)
        w = r.time_s - r.time_s[0] <= window_s
        e_imu = (_normalised(r.time_s, inc) - _normalised(r.time_s, r.inclination_deg))[w]
        e_enc = (_normalised(r.time_s, enc[:, 0]) - _normalised(r.time_s, r.encoders_rad[:, 0]))[w]
        parts += [e_imu, e_enc]
        per.append({"file": r.name, "payload_kg": r.payload_kg,
                    "imu_rms": float(np.sqrt(np.mean(e_imu**2))), "encoder_rms": float(np.sqrt(np.mean(e_enc**2))),
                    "imu_rms_deg": float(np.sqrt(np.mean(e_imu**2))) * abs(
                        float(np.mean(r.inclination_deg[-100:])) - float(r.inclination_deg[0]))})
    return np.concatenate(parts), per


def _configure(base: TwinConfig, names: Sequence[str], values: Sequence[float]) -> TwinConfig:
    changes: dict[str, dict[str, Any]] = {"dynamics": {"enabled": True}}
    for name, v in zip(names, values):
        sec, key = DYNAMICS_KEYS[name][:2]
        changes.setdefault(sec, {})[key] = float(v)
    return base.replace(**changes)


def fit_step_dynamics(records: Sequence[StepRecord], config: TwinConfig, *,
                      names: Sequence[str] = tuple(DYNAMICS_KEYS), start: dict[str, float] | None = None,
                      window_s: float = 2.0, max_nfev: int = 40, geometry="spring") -> dict[str, Any]:
    """Least squares of :func:`step_residuals` over the parameters ``names`` (log scale,
    within the bounds of :data:`DYNAMICS_KEYS`).

    ``start``: initial values (missing ones: ``config``'s, the pivot depth from
    :func:`pivot_from_frequencies` when the config leaves it at None). Returns the
    fitted parameters, the config, the RMS (normalised units) before and after and the
    per-record RMS after.
    """
    bad = [n for n in names if n not in DYNAMICS_KEYS]
    if bad:
        raise InputError(f"step fit: unknown parameter {bad[0]!r} (known: {', '.join(DYNAMICS_KEYS)})")
    from scipy.optimize import least_squares

    base = config.replace(dynamics={"enabled": True})
    x0 = []
    for n in names:
        sec, key, lo, hi = DYNAMICS_KEYS[n]
        v = (start or {}).get(n, getattr(getattr(base, sec), key))
        if v is None and n == "pivot_depth_m":
            v = pivot_from_frequencies(base, records, geometry=geometry)["pivot_depth_m"]
        x0.append(min(max(float(v), lo * 1.0001), hi / 1.0001))
    x0 = np.log(np.array(x0))
    lower = np.log([DYNAMICS_KEYS[n][2] for n in names])
    upper = np.log([DYNAMICS_KEYS[n][3] for n in names])

    def fun(x):
        return step_residuals(_configure(base, names, np.exp(x)), records, window_s=window_s, geometry=geometry)[0]

    r0 = fun(x0)
    sol = least_squares(fun, x0, bounds=(lower, upper), diff_step=0.05, max_nfev=max_nfev)
    values = np.exp(sol.x)
    cfg = _configure(base, names, values)
    res, per = step_residuals(cfg, records, window_s=window_s, geometry=geometry)
    return {"params": dict(zip(names, map(float, values))), "start": dict(zip(names, map(float, np.exp(x0)))),
            "config": cfg, "rms_before": float(np.sqrt(np.mean(r0**2))), "rms_after": float(np.sqrt(np.mean(res**2))),
            "per_record": per, "nfev": int(sol.nfev)}


def _main(argv: Sequence[str]) -> int:
    from neckid.twin.config import load_twin_config

    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    records = read_step_records(argv)
    base = load_twin_config("spring")
    piv = pivot_from_frequencies(base.replace(dynamics={"enabled": True, "pivot_depth_m": None}), records)
    for row in piv["rows"]:
        print(f"{row['file']}: ringing {row['frequency_hz']:.2f} Hz, K {row['stiffness_n_m_rad']:.3f} N m/rad, "
              f"pivot {row['pivot_depth_m']:.4f} m")
    out = fit_step_dynamics(records, base, start={"pivot_depth_m": piv["pivot_depth_m"]})
    print("start:", {k: round(v, 5) for k, v in out["start"].items()})
    print("fitted:", {k: round(v, 5) for k, v in out["params"].items()})
    print(f"normalised RMS before {out['rms_before']:.4f}, after {out['rms_after']:.4f} ({out['nfev']} evaluations)")
    for row in out["per_record"]:
        print(f"  {row['file']}: IMU {row['imu_rms']:.3f} ({row['imu_rms_deg']:.2f} deg), "
              f"encoder {row['encoder_rms']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
