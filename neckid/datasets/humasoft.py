"""The HumaSoft group's real CSV recordings (data/humasoft) to the dataset schema.

The group logged at 100 Hz with their own conventions: motor angles in degrees
of the motor output shaft, neck angles in degrees, time in seconds. The
importer maps

=================================================  =============================
group column                                       schema column
=================================================  =============================
``inclination_sensor``, ``orientation_sensor``     ``inclination_deg``, ``orientation_deg``
``encoder1..3`` (deg)                              ``theta1..3_rad`` (deg -> rad)
``target_motor1..3`` / ``motor_target1..3`` (deg)  ``cmd_theta1..3_rad``
``inclination_target``, ``orientation_target``     ``cmd_inclination_deg``, ``cmd_orientation_deg``
``_<N>gr`` in the file name, or ``payload_kg``     ``payload_kg`` (g -> kg)
=================================================  =============================

The closed-loop files' encoder columns are in another unit (42.78 deg per unit)
and each kind has its own settling window: :mod:`neckid.datasets.humasoft_sources`
finds both from the data, and :func:`import_humasoft` dispatches through it.

Sign convention, checked: the group's motor targets, compared with neckid's
constant-curvature IK on the ``spring`` neck at the same poses
(theta_i = (L_rest - L_i) / r, positive winds cable i in, cable 1 at 90 deg), have
the same signs and the same differential part (gain 1.000, residual < 0.1 deg),
plus a common-mode offset, equal on the three motors, that depends on the pose
(+10.5 to +12.9 deg at 15 deg, -2.4 to +2.7 deg at 25 deg in the open-loop files,
+8.2 deg at 20 deg in the step tests): the group's zero of the motor angles is not
neckid's rest-length zero. No sign flip is needed; the offset is kept as recorded
(the dataset holds what the encoders measured) and noted in the manifest.

A pose is a run of rows with the same commanded (inclination, orientation);
``pose_id`` numbers them in order, across files. Only the settled part of each
pose is kept: the rows at least ``settle_s`` after the pose was commanded, or the
last ``keep_last`` rows of each pose when that is given (data/humasoft/README.md
quotes steady states over the last 50 rows of a 1 s pose and the last 100 rows of
the 3 s step tests).

Every file is read strictly (:mod:`neckid.csvio`: exact field count per row,
numbers only, finite; errors name the file line) and every value is checked for
range where it enters. A commanded value out of range (inclination target
outside [0, 180] deg, an orientation target too large to wrap into [0, 360) deg
exactly, a motor target beyond the neck's position limit) refuses the file,
since it would corrupt the pose structure; a measured value out of range (the
IMU's inclination, orientation, an encoder) drops its row, counted per file and
column. The payload must be in [0, ``limits.payload_max_kg``]. Orientations
are wrapped exactly into [0, 360) deg (:func:`neckid.units.wrap_deg`).

Deviations, named: ``t_s`` is the row index times the sampling step, because the
closed-loop files concatenate three runs whose clocks each restart at 0; the
closed-loop files record no motor targets (the outer IMU loop drives the motors
in velocity), so their ``cmd_theta*_rad`` are the encoder readings, and the
manifest says so.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

import neckid
from neckid.csvio import CsvTable, read_numeric_csv
from neckid.datasets.builder import assign_split
from neckid.datasets.schema import CMD_MOTOR_COLUMNS, MOTOR_COLUMNS, Dataset, sha256_file
from neckid.errors import InputError
from neckid.necks.limits import Limits
from neckid.units import DEG2RAD, MAX_ANGLE_DEG, RAD2DEG, wrap_deg

__all__ = ["DEFAULT_SETTLE_S", "payload_from_name", "read_humasoft_csv", "import_humasoft"]

#: Rows kept after a command: the last half of the group's 1 s poses (their README).
DEFAULT_SETTLE_S = 0.5

_PAYLOAD_RE = re.compile(r"_(\d+)gr(?:\.csv)?$", re.IGNORECASE)
_TARGET_NAMES = (("target_motor1", "target_motor2", "target_motor3"),
                 ("motor_target1", "motor_target2", "motor_target3"))
_REQUIRED = ("time", "inclination_target", "orientation_target", "inclination_sensor",
             "orientation_sensor", "encoder1", "encoder2", "encoder3")
#: The inclination is the angle between the base and platform planes, deg.
_INCLINATION_RANGE_DEG = (0.0, 180.0)


def payload_from_name(path: str | os.PathLike) -> float | None:
    """Payload in kg from the ``_<N>gr`` part of a file name (``_1000gr`` -> 1.0), else None."""
    m = _PAYLOAD_RE.search(Path(path).name)
    return None if m is None else int(m.group(1)) / 1000.0


def _check_payload(name: str, payload_kg: float, limits: Limits) -> float:
    if not (math.isfinite(payload_kg) and 0.0 <= payload_kg <= limits.payload_max_kg):
        raise InputError(f"humasoft file {name}: payload {float(payload_kg):g} kg is out of range "
                         f"[0, {limits.payload_max_kg:g}] kg (the neck's payload limit)")
    return float(payload_kg)


def _measured_out_of_range(table: CsvTable, limits: Limits) -> tuple[np.ndarray, dict[str, int]]:
    """Rows with a measured value out of range, and the count per column."""
    lo, hi = _INCLINATION_RANGE_DEG
    max_deg = limits.motor_position_max_rad * RAD2DEG
    tests = {
        "inclination_sensor": lambda v: (v < lo) | (v > hi),
        "orientation_sensor": lambda v: np.abs(v) > MAX_ANGLE_DEG,
        **{f"encoder{k}": (lambda v: np.abs(v) > max_deg) for k in (1, 2, 3)},
    }
    bad = np.zeros(len(table), dtype=bool)
    counts: dict[str, int] = {}
    for col, test in tests.items():
        b = test(table[col])
        if b.any():
            counts[col] = int(b.sum())
            bad |= b
    return bad, counts


def _check_commanded(table: CsvTable, targets: tuple[str, ...] | None, limits: Limits) -> None:
    """Refuse a commanded value out of range, naming its line (see the module docstring)."""
    table.check_range("inclination_target", *_INCLINATION_RANGE_DEG, "deg")
    table.wrap_angle_deg("orientation_target")
    max_deg = limits.motor_position_max_rad * RAD2DEG
    for col in targets or ():
        v = table[col]
        over = np.abs(v) > max_deg
        if over.any():
            i = int(np.flatnonzero(over)[0])
            raise InputError(f"{table.where(col, i)}: {float(v[i]):g} deg is out of range: beyond the "
                             f"neck's motor position limit of +-{max_deg:g} deg "
                             f"({limits.motor_position_max_rad:g} rad)")


def read_humasoft_csv(path: str | os.PathLike, *, payload_kg: float | None = None,
                      limits: Limits | None = None) -> tuple[pd.DataFrame, dict[str, Any]]:
    """One group CSV to schema columns (``pose_id`` local to the file).

    Rows with a measured value out of range are left out and counted in the
    note (``dropped_out_of_range``, per column). Returns the frame (with an extra
    ``t_cmd_s`` column: when the row's pose was commanded) and a note for the
    manifest.

    Args:
        limits: the neck's limits for the payload and motor angles (default
            :class:`neckid.necks.limits.Limits`).
    """
    path = Path(path)
    limits = limits or Limits()
    optional = tuple(c for names in _TARGET_NAMES for c in names)
    table = read_numeric_csv(
        path, required=_REQUIRED, optional=optional, extra="ignore",
        label=f"humasoft file {path.name}",
        hint="the importer reads motor-angle recordings; the mocap-vs-imu file has no motors")
    if payload_kg is None:
        payload_kg = payload_from_name(path)
        if payload_kg is None:
            raise InputError(
                f"humasoft file {path.name}: no payload in the name (expected _<N>gr); give --payload KG")
    payload_kg = _check_payload(path.name, payload_kg, limits)

    targets = next((names for names in _TARGET_NAMES if all(c in table for c in names)), None)
    _check_commanded(table, targets, limits)
    bad, bad_counts = _measured_out_of_range(table, limits)

    enc = np.column_stack([table[f"encoder{k}"] for k in (1, 2, 3)]) * DEG2RAD
    cmd = np.column_stack([table[c] for c in targets]) * DEG2RAD if targets else enc.copy()

    n = len(table)
    t_raw = table["time"]
    steps = np.diff(t_raw)
    positive = steps[steps > 0]
    dt = float(np.median(positive)) if positive.size else 0.01
    t = np.arange(n) * dt
    inc_t = table["inclination_target"]
    ori_t = table.wrap_angle_deg("orientation_target")
    # A new pose starts where the command changes or the run's clock restarts.
    new = np.r_[True, (np.diff(inc_t) != 0) | (np.diff(ori_t) != 0) | (steps <= 0)]
    pose = np.cumsum(new) - 1
    t_cmd = t[new][pose]
    # A measured orientation beyond MAX_ANGLE_DEG is in a dropped row: wrap the rest.
    ori_s = np.zeros(n)
    ori_s[~bad] = wrap_deg(table["orientation_sensor"][~bad], "orientation_sensor")
    frame = pd.DataFrame({
        "pose_id": pose.astype(np.int64),
        "t_s": t,
        "t_cmd_s": t_cmd,
        "inclination_deg": table["inclination_sensor"],
        "orientation_deg": ori_s,
        "payload_kg": payload_kg,
        **{c: enc[:, k] for k, c in enumerate(MOTOR_COLUMNS)},
        "cmd_inclination_deg": inc_t,
        "cmd_orientation_deg": ori_t,
        **{c: cmd[:, k] for k, c in enumerate(CMD_MOTOR_COLUMNS)},
        "source": path.name,
    })
    frame = frame[~bad].reset_index(drop=True)
    note = {
        "path": str(path), "name": path.name, "sha256": sha256_file(path),
        "rows": int(n), "poses": int(pose.max() + 1), "dt_s": dt,
        "payload_kg": payload_kg,
        "dropped_out_of_range": int(bad.sum()),
        "dropped_out_of_range_by_column": bad_counts,
        "cmd_motor_angles": ",".join(targets) if targets else
        "not recorded (IMU closed loop): copied from encoder1..3",
    }
    return frame, note


def import_humasoft(paths: Sequence[str | os.PathLike] | str | os.PathLike, *,
                    payload_kg: float | None = None, settle_s: float | None = None,
                    keep_last: int | None = None, train_fraction: float = 0.7,
                    seed: int = 0, geometry=None) -> Dataset:
    """Import group CSVs into one dataset (settled samples, grouped 70/30 split).

    Args:
        paths: CSV files from data/humasoft (open loop, closed loop, step tests).
        payload_kg: overrides the ``_<N>gr`` payload of every file.
        settle_s: rows earlier than this after their pose's command are dropped;
            None: each kind's window (:data:`neckid.datasets.humasoft_sources.SETTLE_S`).
        keep_last: if given, keep the last ``keep_last`` rows of every pose instead.
        train_fraction, seed: the split, grouped by commanded pose.
        geometry: the neck the files were recorded on (a
            :class:`neckid.necks.NeckGeometry`): its ``limits`` bound the payload
            and the motor angles, and its name goes into the manifest; None: the
            default :class:`neckid.necks.limits.Limits` and no neck.

    Raises:
        InputError: a missing file or a folder, a malformed CSV (the error names
        the line), a missing column, a non-number in a used column, a commanded
        value or payload out of range, no payload, or no row left.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    if not paths:
        raise InputError("import-humasoft: no CSV files given")
    if settle_s is not None and (isinstance(settle_s, bool) or not (
            isinstance(settle_s, (int, float)) and math.isfinite(settle_s) and settle_s >= 0)):
        raise InputError(f"settle_s={settle_s}: out of range, must be a finite number >= 0")
    if keep_last is not None and (isinstance(keep_last, bool) or not isinstance(keep_last, int)
                                  or keep_last < 1):
        raise InputError(f"keep_last={keep_last}: must be an integer >= 1")
    from neckid.datasets.humasoft_sources import read_source

    limits = geometry.limits if geometry is not None else Limits()
    frames, notes, offset = [], [], 0
    for p in paths:
        # Each kind of recording has its own encoder unit and settling time.
        frame, note = read_source(p, payload_kg=payload_kg, limits=limits)
        window = note["settle_s"] if settle_s is None else settle_s
        if keep_last is not None:
            keep = frame.groupby("pose_id").cumcount(ascending=False).to_numpy() < keep_last
        else:
            keep = frame["t_s"].to_numpy() >= frame["t_cmd_s"].to_numpy() + window - 1e-9
        note["kept"], note["dropped_settling"] = int(keep.sum()), int((~keep).sum())
        frame = frame[keep].drop(columns="t_cmd_s")
        frame["pose_id"] += offset
        offset += note["poses"]
        frames.append(frame)
        notes.append(note)
    out = pd.concat(frames, ignore_index=True)
    if out.empty:
        settled = sum(n["dropped_settling"] for n in notes)
        ranged = sum(n["dropped_out_of_range"] for n in notes)
        raise InputError(f"import-humasoft: no row left of {sum(n['rows'] for n in notes)} "
                         f"({settled} dropped by the settling window, {ranged} out of range)")
    out["split"] = assign_split(out, train_fraction, seed)
    manifest = {
        "kind": "imported",
        "generator": "neckid.datasets.humasoft.import_humasoft",
        "neckid_version": neckid.__version__,
        "neck": getattr(geometry, "name", None),
        "limits": {"payload_max_kg": limits.payload_max_kg,
                   "motor_position_max_rad": limits.motor_position_max_rad},
        "sources": notes,
        "settle_s": None if keep_last is not None else
        (settle_s if settle_s is not None else "per kind (sources[].settle_s)"),
        "keep_last": keep_last,
        "units": {"group": "motor angles deg (motor output shaft; closed loop: sources[].encoder_unit), "
                           "neck angles deg, 100 Hz (closed loop 50 Hz)",
                  "schema": "rad, deg, kg, s"},
        "conventions": "same signs as neckid (theta_i positive winds cable i in, cable 1 at "
                       "90 deg); the group's motor zero differs from neckid's rest length by a "
                       "common-mode offset, kept as recorded",
        "licence": "data from HUMASoft/Data-and-Results, LGPL-2.1 (data/humasoft/LICENSE)",
        "split": {"train_fraction": train_fraction, "seed": seed,
                  "grouped_by": "commanded pose (inclination, orientation, payload)"},
    }
    return Dataset(out, manifest)
