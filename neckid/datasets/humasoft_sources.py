"""The three kinds of HumaSoft recording (data/humasoft), their units found from the data.

:func:`neckid.datasets.humasoft.read_humasoft_csv` reads one group CSV into the
dataset schema; this module tells the kinds apart by their header, supplies each
kind's settling window and converts each kind's encoder unit to the open-loop
files' degrees of the motor output shaft before the schema's radians.

=============  ======================================  ===========================  ==============
kind           files                                   encoder unit (evidence)       settled part
=============  ======================================  ===========================  ==============
open-loop      ``spring-open-loop/spring_test_*gr``     deg (motor targets, below)   last 0.5 s of 1 s
closed-loop    ``spring-closed-loop/frontier_test_*``   42.78 deg per unit (below)   last 3 s of 5 s
step           ``three-necks-step/test_*_*gr``          deg (motor targets, below)   last 1 s of 3 s
=============  ======================================  ===========================  ==============

Evidence, measured on the shared files (tests/datasets/test_humasoft_sources.py
repeats every number):

* open loop and step: the encoders follow the commanded ``target_motor*`` /
  ``motor_target*`` columns, which are the group's IK output in degrees: over the
  settled rows, the least-squares gain from target to encoder is 0.97 to 1.01
  per file (:func:`target_gain`); any other unit would show as a gain far from 1.
* closed loop: there is no ``target_motor*`` column (the outer IMU loop drives
  the motors; its targets, ``control_signal_m*``, are in the unit in question),
  but every row carries ``kinematics_inclination/orientation``, the group's
  forward kinematics *of these encoders*. In the open-loop files that column is a
  smooth function of the encoders in degrees: a quadratic in the differential
  encoder angles reproduces it to 0.05 deg RMS (:func:`fit_group_fk`). Applied to
  the closed-loop encoders times a factor s, it reproduces their own kinematics
  column to 0.005 to 0.02 deg RMS at s = 42.76 to 42.89 (per file), and misses it
  by 11 to 17 deg RMS at s = 1 (degrees) and by 3.8 to 5.9 deg RMS at s = 57.30
  (radians). So the group's kinematics read one closed-loop encoder unit as
  42.78 deg, i.e. 0.7466 rad (s / 57.30): a reading times 0.7466 is radians in
  those kinematics (the values near 2 of data/humasoft/README.md are about
  1.5 rad); :data:`CLOSED_LOOP_DEG_PER_UNIT` is the fit over all six files. The
  two files that fit slightly off (0 g: 42.83, 200 g: 42.89) are also the ones
  the per-source consistency report (:mod:`neckid.report.realdata_lopo`) flags.
  The encoders are in the unit of the controller's ``control_signal_m*``
  targets (they follow them: per motor, encoder = g x signal + o with g 0.95 to
  1.08 over all rows, median difference within 0.002 units), the unit
  :mod:`neckid.report.loop_id` calls a control unit.

What one unit is at the motor shaft the files do not say: 42.78 deg is the unit
of the group's kinematics, and :mod:`neckid.report.loop_id` weighs it against
1 rad by the plant gain (neither reading fits every payload; its identified law
takes 1 rad, ``DRIVE_RAD_PER_UNIT``). This module reads the encoders at 42.78 deg
per unit, the reading under which each row's motor angles and its own
kinematics column agree, as they do in the open-loop files.

The closed-loop files record no pose-by-pose motor targets (the controller's change
every 20 ms), so their ``cmd_theta*_rad`` are the (converted) encoder readings, as
the importer's manifest says.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from neckid.csvio import read_numeric_csv
from neckid.datasets.schema import CMD_MOTOR_COLUMNS, MOTOR_COLUMNS
from neckid.errors import InputError
from neckid.necks.limits import Limits
from neckid.units import DEG2RAD, RAD2DEG

__all__ = ["KINDS", "CLOSED_LOOP_DEG_PER_UNIT", "SETTLE_S", "source_kind", "fit_group_fk",
           "closed_loop_scale", "target_gain", "read_source", "describe_sources"]

#: "other": a CSV with the importer's columns but none of the three signatures
#: (the importer's own rules apply: degrees, 0.5 s window).
KINDS = ("open-loop", "closed-loop", "step", "other")

#: Degrees per closed-loop encoder unit in the group's kinematics (0.7466 rad): the
#: least-squares fit of :func:`closed_loop_scale` over the six closed-loop files; the
#: degrees of motor output shaft neckid reads them as (module docstring: the unit at
#: the shaft itself is not settled by the files).
CLOSED_LOOP_DEG_PER_UNIT = 42.78

#: Rows earlier than this after their pose's command are the transient (seconds):
#: a 1 s open-loop pose settles in 0.5 s (data/humasoft/README.md); the closed-loop
#: IMU loop reaches its target within about 1 s of its 5 s runs; the 3 s step tests
#: quote their steady state over the last 100 rows (1 s).
SETTLE_S = {"open-loop": 0.5, "closed-loop": 2.0, "step": 2.0, "other": 0.5}

_ENC = ("encoder1", "encoder2", "encoder3")
_KIN = ("kinematics_inclination", "kinematics_orientation")


def source_kind(columns: Sequence[str]) -> str:
    """The kind of a group CSV from its header: one of :data:`KINDS`."""
    cols = set(columns)
    if {"target_motor1", "target_motor2", "target_motor3"} <= cols:
        return "open-loop"
    if {"motor_target1", "motor_target2", "motor_target3"} <= cols:
        return "step"
    if {"control_signal_m1", *_ENC, *_KIN} <= cols:
        return "closed-loop"
    return "other"


def _header(path: Path) -> list[str]:
    try:
        with open(path, encoding="utf-8") as f:
            return f.readline().strip().split(",")
    except OSError as exc:
        raise InputError(f"humasoft file {path}: cannot read ({exc.strerror})") from None


def _fk_features(enc_deg: np.ndarray) -> np.ndarray:
    # The group's FK depends on the cable differences only (a common-mode winding
    # moves no cable relative to the others): quadratic in the differential part.
    e = enc_deg - enc_deg.mean(axis=1, keepdims=True)
    return np.column_stack([np.ones(len(e)), e, e ** 2, e[:, 0] * e[:, 1]])


def _kin_tilt(table) -> tuple[np.ndarray, np.ndarray]:
    """The group's FK column as the tilt vector (alpha cos beta, alpha sin beta), deg; rows used."""
    a, b = table[_KIN[0]], table[_KIN[1]] * DEG2RAD
    # Near zero inclination the orientation is meaningless: use bent rows only.
    use = a > 3.0
    return np.column_stack([a * np.cos(b), a * np.sin(b)]), use


def fit_group_fk(open_loop_paths: Sequence[str | os.PathLike]) -> np.ndarray:
    """Least-squares map from open-loop encoders (deg) to the group's FK tilt vector.

    Returns the (8, 2) coefficients of :func:`_fk_features`.
    """
    feats, ys = [], []
    for p in open_loop_paths:
        t = read_numeric_csv(p, required=(*_ENC, *_KIN), extra="ignore", label=f"humasoft file {p}")
        y, use = _kin_tilt(t)
        feats.append(_fk_features(np.column_stack([t[c] for c in _ENC]))[use])
        ys.append(y[use])
    w, *_ = np.linalg.lstsq(np.vstack(feats), np.vstack(ys), rcond=None)
    return w


def _fk_rms(w: np.ndarray, enc: np.ndarray, y: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((_fk_features(enc) @ w - y) ** 2, axis=1))))


def closed_loop_scale(path: str | os.PathLike, fk: np.ndarray,
                      grid: np.ndarray | None = None) -> dict[str, float]:
    """The factor s (deg per recorded unit) that makes ``fk`` reproduce a file's FK column.

    Returns ``scale`` (the best s on ``grid``, default 10 to 120 in steps of
    0.005), ``rms_deg`` there, and the RMS at s = 1 (``rms_if_deg``) and at
    s = 180/pi (``rms_if_rad``).
    """
    t = read_numeric_csv(path, required=(*_ENC, *_KIN), extra="ignore", label=f"humasoft file {path}")
    enc = np.column_stack([t[c] for c in _ENC])
    y, use = _kin_tilt(t)
    enc, y = enc[use], y[use]
    grid = np.arange(10.0, 120.0, 0.005) if grid is None else np.asarray(grid, float)
    coarse = grid[::100] if grid.size > 1000 else grid
    r = np.array([_fk_rms(fk, enc * s, y) for s in coarse])
    k = int(np.argmin(r))
    lo, hi = coarse[max(k - 1, 0)], coarse[min(k + 1, coarse.size - 1)]
    fine = grid[(grid >= lo) & (grid <= hi)]
    rf = np.array([_fk_rms(fk, enc * s, y) for s in fine])
    j = int(np.argmin(rf))
    return {"scale": float(fine[j]), "rms_deg": float(rf[j]),
            "rms_if_deg": _fk_rms(fk, enc, y), "rms_if_rad": _fk_rms(fk, enc * RAD2DEG, y)}


def target_gain(path: str | os.PathLike) -> float:
    """Least-squares gain from the motor targets (deg) to the encoders over settled rows.

    Near 1 when the encoders are in the targets' unit (open-loop and step files).
    """
    path = Path(path)
    kind = source_kind(_header(path))
    if kind not in ("open-loop", "step"):
        raise InputError(f"humasoft file {path.name}: a {kind} file has no motor targets")
    tcols = [f"target_motor{k}" if kind == "open-loop" else f"motor_target{k}" for k in (1, 2, 3)]
    t = read_numeric_csv(path, required=(*_ENC, *tcols, "time"), extra="ignore",
                         label=f"humasoft file {path.name}")
    enc = np.column_stack([t[c] for c in _ENC])
    tgt = np.column_stack([t[c] for c in tcols])
    # Settled rows: the target has not changed for SETTLE_S of this kind.
    change = np.r_[True, np.any(np.diff(tgt, axis=0) != 0, axis=1)]
    start = np.maximum.accumulate(np.where(change, np.arange(len(tgt)), 0))
    dt = float(np.median(np.diff(t["time"])))
    keep = (np.arange(len(tgt)) - start) * dt >= SETTLE_S[kind] - 1e-9
    x, y = tgt[keep].ravel(), enc[keep].ravel()
    return float(x @ y / (x @ x))


def read_source(path: str | os.PathLike, *, payload_kg: float | None = None,
                limits: Limits | None = None):
    """One group CSV of any kind to schema columns, encoders in the open-loop unit.

    Same return as :func:`neckid.datasets.humasoft.read_humasoft_csv`; the note
    also holds ``kind``, ``encoder_unit``, ``deg_per_encoder_unit`` and
    ``settle_s`` (this kind's default window, :data:`SETTLE_S`).
    """
    from neckid.datasets.humasoft import read_humasoft_csv

    path = Path(path)
    limits = limits or Limits()
    # The strict read first: its errors name the file line.
    frame, note = read_humasoft_csv(path, payload_kg=payload_kg, limits=limits)
    kind = source_kind(_header(path))
    scale = CLOSED_LOOP_DEG_PER_UNIT if kind == "closed-loop" else 1.0
    note.update(kind=kind, settle_s=SETTLE_S[kind], deg_per_encoder_unit=scale,
                encoder_unit=("deg of the motor output shaft (gain from the motor targets ~1)"
                              if kind in ("open-loop", "step") else
                              "deg (assumed: no signature of a known kind)" if kind == "other" else
                              f"{scale:g} deg ({scale * DEG2RAD:.4f} rad) per unit, the group's "
                              "kinematics' reading, fitted against the file's own kinematics_* columns"))
    if scale != 1.0:
        cols = [*MOTOR_COLUMNS, *CMD_MOTOR_COLUMNS]
        frame[cols] = frame[cols] * scale
        # The importer's range check ran on the recorded unit: repeat it in the true one.
        over = (frame[list(MOTOR_COLUMNS)].abs() > limits.motor_position_max_rad).any(axis=1).to_numpy()
        if over.any():
            note["dropped_out_of_range"] += int(over.sum())
            by = note["dropped_out_of_range_by_column"]
            by["encoder (converted)"] = by.get("encoder (converted)", 0) + int(over.sum())
            frame = frame[~over].reset_index(drop=True)
    return frame, note


def describe_sources(notes: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per file: kind, payload, unit, rows, kept, dropped (settling, out of range)."""
    return [{"file": n["name"], "kind": n.get("kind"), "payload_kg": n["payload_kg"],
             "units": n.get("encoder_unit"), "rows": n["rows"], "kept": n.get("kept"),
             "dropped_settling": n.get("dropped_settling"),
             "dropped_out_of_range": n["dropped_out_of_range"]} for n in notes]

