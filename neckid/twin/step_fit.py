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
and the drives' profile velocity and acceleration, in stages
(:func:`fit_step_dynamics`); the pivot depth comes in closed form from the
ringing frequencies (:func:`pivot_from_frequencies`), the damping ratio from the
ringing's envelope decay (:func:`damping_from_decay`).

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

__all__ = ["DYNAMICS_KEYS", "StepRecord", "damping_from_decay", "fit_step_dynamics", "pivot_from_frequencies", "read_step_records",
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


def damping_from_decay(time_s: np.ndarray, value: np.ndarray, frequency_hz: float, start_s: float = 0.4,
                       end_s: float = 2.3) -> float:
    """The damping ratio of a ringing from the decay of its envelope (log decrement).

    The signal is band-passed around the ringing (0.6 to 1.4 times ``frequency_hz``,
    2nd-order Butterworth, forward and backward), its envelope is the magnitude of
    the analytic signal, and a line through log(envelope) between the two times
    gives the decay rate sigma = zeta w_n; zeta = sigma / (2 pi f) (light damping:
    w_n = 2 pi f to 0.1 % at zeta 0.05).
    """
    from scipy.signal import butter, hilbert, sosfiltfilt

    t, y = np.asarray(time_s, float), np.asarray(value, float)
    fs = 1.0 / float(np.median(np.diff(t)))
    if not 0.0 < 1.4 * frequency_hz < 0.5 * fs:
        raise InputError(f"damping from decay: frequency {frequency_hz:g} Hz: must be below {0.5 * fs / 1.4:g} Hz")
    z = sosfiltfilt(butter(2, [0.6 * frequency_hz, 1.4 * frequency_hz], btype="band", fs=fs, output="sos"), y)
    env = np.abs(hilbert(z))
    k = (t > start_s) & (t < end_s)
    slope = np.polyfit(t[k], np.log(env[k]), 1)[0]
    return float(-slope / (2.0 * math.pi * frequency_hz))


def _normalised(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    final = float(np.mean(y[t >= t[-1] - 1.0]))
    span = final - float(y[0])
    if abs(span) < 1e-9:
        raise InputError("step fit: a response that does not move (final value = start)")
    return (y - y[0]) / span


def step_residuals(config: TwinConfig, records: Sequence[StepRecord], *, window_s: float = 2.0,
                   geometry="spring", parts: Sequence[str] = ("imu", "encoder")
                   ) -> tuple[np.ndarray, list[dict[str, float]]]:
    """Normalised twin-minus-recorded IMU inclination and encoder 1 over the first ``window_s``
    of each record (module docstring); ``parts`` picks which enter the residual vector.
    Also, per record, the RMS of each part (``imu_rms_deg``: the IMU's in degrees, times the
    recorded step)."""
    res, per = [], []
    for r in records:
        inc, enc = simulate_step(config, r, geometry=geometry)
        w = r.time_s - r.time_s[0] <= window_s
        e = {"imu": (_normalised(r.time_s, inc) - _normalised(r.time_s, r.inclination_deg))[w],
             "encoder": (_normalised(r.time_s, enc[:, 0]) - _normalised(r.time_s, r.encoders_rad[:, 0]))[w]}
        res += [e[p] for p in parts]
        span = abs(float(np.mean(r.inclination_deg[-100:])) - float(r.inclination_deg[0]))
        per.append({"file": r.name, "payload_kg": r.payload_kg, "imu_rms": _rms(e["imu"]),
                    "encoder_rms": _rms(e["encoder"]), "imu_rms_deg": _rms(e["imu"]) * span})
    return np.concatenate(res), per


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def _configure(base: TwinConfig, names: Sequence[str], values: Sequence[float]) -> TwinConfig:
    changes: dict[str, dict[str, Any]] = {"dynamics": {"enabled": True}}
    for name, v in zip(names, values):
        sec, key = DYNAMICS_KEYS[name][:2]
        changes.setdefault(sec, {})[key] = float(v)
    return base.replace(**changes)


def _least_squares(records, base: TwinConfig, names: Sequence[str], start: dict[str, float], parts,
                   window_s: float, max_nfev: int, geometry) -> dict[str, float]:
    from scipy.optimize import least_squares

    x0 = []
    for n in names:
        sec, key, lo, hi = DYNAMICS_KEYS[n]
        v = start.get(n, getattr(getattr(base, sec), key))
        x0.append(min(max(float(v), lo * 1.0001), hi / 1.0001))
    lower = np.log([DYNAMICS_KEYS[n][2] for n in names])
    upper = np.log([DYNAMICS_KEYS[n][3] for n in names])

    def fun(x):
        return step_residuals(_configure(base, names, np.exp(x)), records, window_s=window_s,
                              geometry=geometry, parts=parts)[0]

    sol = least_squares(fun, np.log(x0), bounds=(lower, upper), diff_step=0.05, max_nfev=max_nfev)
    return dict(zip(names, map(float, np.exp(sol.x))))


def fit_step_dynamics(records: Sequence[StepRecord], config: TwinConfig, *,
                      start: dict[str, float] | None = None, fit_drive: bool = True, min_payload_kg: float = 0.4,
                      window_s: float = 2.0, max_nfev: int = 12, geometry="spring") -> dict[str, Any]:
    """Fit the dynamics on step records in stages, each on what it alone moves.

    1. the drives (``fit_drive``): profile velocity and acceleration by least squares
       on the normalised encoder 1 (the encoders do not see the head's rocking);
    2. the pivot depth in closed form from the ringing frequencies
       (:func:`pivot_from_frequencies`), unless ``start`` gives it;
    3. the damping ratio from the envelope decay of the recorded ringing
       (:func:`damping_from_decay`, median over the records of at least
       ``min_payload_kg``), unless ``start`` gives it;
    4. the IMU filter's time constant by least squares on the normalised IMU
       inclination, frequency and damping held. (A least squares over those as
       well does not find them: a ringing out of phase costs more than none, so it
       settles on a heavily damped head: zeta 0.36 on the spring files.)

    The least squares work on the log of the parameters within the bounds of
    :data:`DYNAMICS_KEYS`, started from ``start`` or ``config``'s values. Returns the
    parameters, the fitted config, the normalised RMS (IMU and encoder parts) of
    ``config`` as given and after, the per-record RMS after, and the per-record
    frequencies and damping ratios.
    """
    start = dict(start or {})
    bad = [n for n in start if n not in DYNAMICS_KEYS]
    if bad:
        raise InputError(f"step fit: unknown parameter {bad[0]!r} (known: {', '.join(DYNAMICS_KEYS)})")
    r0, _ = step_residuals(config, records, window_s=window_s, geometry=geometry)
    base = config.replace(dynamics={"enabled": True})
    params: dict[str, float] = {}
    if fit_drive:
        params.update(_least_squares(records, base, ("profile_velocity_rad_s", "profile_acceleration_rad_s2"),
                                     start, ("encoder",), window_s, max_nfev, geometry))
    pivot = start.get("pivot_depth_m")
    freq = None
    if pivot is None:
        freq = pivot_from_frequencies(_configure(base, list(params), list(params.values())), records,
                                      geometry=geometry, min_payload_kg=min_payload_kg)
        pivot = freq["pivot_depth_m"]
    params["pivot_depth_m"] = float(pivot)
    zetas = []
    for r in records:
        if r.payload_kg >= min_payload_kg:
            f = ringing_frequency_hz(r.time_s, r.inclination_deg)
            zetas.append({"file": r.name, "frequency_hz": f,
                          "damping_ratio": damping_from_decay(r.time_s, r.inclination_deg, f)})
    zeta = start.get("damping_ratio")
    if zeta is None:
        if not zetas:
            raise InputError(f"step fit: no record of at least {min_payload_kg:g} kg to time the ringing on")
        zeta = float(np.median([z["damping_ratio"] for z in zetas]))
    params["damping_ratio"] = float(zeta)
    base = _configure(base, list(params), list(params.values()))
    params.update(_least_squares(records, base, ("imu_time_constant_s",), start, ("imu",),
                                 window_s, max_nfev, geometry))
    cfg = _configure(base, list(params), list(params.values()))
    res, per = step_residuals(cfg, records, window_s=window_s, geometry=geometry)
    return {"params": params, "config": cfg, "rms_before": _rms(r0), "rms_after": _rms(res),
            "per_record": per, "frequencies": None if freq is None else freq["rows"], "decays": zetas}


def _main(argv: Sequence[str]) -> int:
    from neckid.twin.config import load_twin_config

    if not argv or argv[0] in ("-h", "--help"):
        print(__doc__)
        return 0
    from neckid.errors import NeckidError

    try:
        records = read_step_records(argv)
    except NeckidError as exc:  # one line, exit 2, as the neckid CLI does
        print(f"neckid: error: {exc}", file=sys.stderr)
        return 2
    # The quasi-static spring twin (configs/twin/spring.yaml) is the fit's start; its
    # result is configs/twin/spring-rocking.yaml.
    base = load_twin_config("spring")
    _, before = step_residuals(base, records)
    out = fit_step_dynamics(records, base.replace(dynamics={"enabled": True, "pivot_depth_m": None}))
    for row in out["frequencies"] or []:
        print(f"{row['file']}: ringing {row['frequency_hz']:.2f} Hz, K {row['stiffness_n_m_rad']:.3f} N m/rad, "
              f"pivot {row['pivot_depth_m']:.4f} m")
    for row in out["decays"]:
        print(f"{row['file']}: ringing {row['frequency_hz']:.2f} Hz, damping ratio {row['damping_ratio']:.4f}")
    print("fitted:", {k: round(v, 5) for k, v in out["params"].items()})
    print(f"normalised RMS before {out['rms_before']:.4f}, after {out['rms_after']:.4f}")
    for b, row in zip(before, out["per_record"]):
        print(f"  {row['file']}: IMU {b['imu_rms']:.3f} -> {row['imu_rms']:.3f} "
              f"({b['imu_rms_deg']:.2f} -> {row['imu_rms_deg']:.2f} deg), "
              f"encoder {b['encoder_rms']:.3f} -> {row['encoder_rms']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
