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
from neckid.datasets.builder import assign_split
from neckid.datasets.schema import CMD_MOTOR_COLUMNS, MOTOR_COLUMNS, Dataset, sha256_file
from neckid.errors import ConfigError, InputError

__all__ = ["DEFAULT_SETTLE_S", "payload_from_name", "read_humasoft_csv", "import_humasoft"]

#: Rows kept after a command: the last half of the group's 1 s poses (their README).
DEFAULT_SETTLE_S = 0.5

_PAYLOAD_RE = re.compile(r"_(\d+)gr(?:\.csv)?$", re.IGNORECASE)
_TARGET_NAMES = (("target_motor1", "target_motor2", "target_motor3"),
                 ("motor_target1", "motor_target2", "motor_target3"))
_REQUIRED = ("time", "inclination_target", "orientation_target", "inclination_sensor",
             "orientation_sensor", "encoder1", "encoder2", "encoder3")


def payload_from_name(path: str | os.PathLike) -> float | None:
    """Payload in kg from the ``_<N>gr`` part of a file name (``_1000gr`` -> 1.0), else None."""
    m = _PAYLOAD_RE.search(Path(path).name)
    return None if m is None else int(m.group(1)) / 1000.0


def read_humasoft_csv(path: str | os.PathLike, *, payload_kg: float | None = None) -> tuple[pd.DataFrame, dict[str, Any]]:
    """One group CSV to schema columns (every row, ``pose_id`` local to the file).

    Returns the frame (with an extra ``t_cmd_s`` column: when the row's pose was
    commanded) and a note for the manifest.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"humasoft file {str(path)!r} does not exist")
    try:
        raw = pd.read_csv(path)
    except (pd.errors.ParserError, UnicodeDecodeError, pd.errors.EmptyDataError) as exc:
        raise ConfigError(f"humasoft file {path.name}: not a readable CSV ({exc})") from None
    missing = [c for c in _REQUIRED if c not in raw.columns]
    if missing:
        raise ConfigError(
            f"humasoft file {path.name}: missing columns {missing} (a motor-angle recording needs "
            f"{', '.join(_REQUIRED)}; the mocap-vs-imu file has no motors)")
    if len(raw) == 0:
        raise ConfigError(f"humasoft file {path.name}: has no rows")
    numeric = raw.apply(pd.to_numeric, errors="coerce")
    used = list(_REQUIRED) + [c for names in _TARGET_NAMES for c in names if c in raw.columns]
    bad = numeric[used].isna() | ~np.isfinite(numeric[used].to_numpy(float))
    if bad.to_numpy().any():
        r, c = np.argwhere(bad.to_numpy())[0]
        raise ConfigError(f"humasoft file {path.name}: row {r + 2} column {used[c]} is "
                          f"{raw[used[c]].iloc[r]!r}, expected a number")
    if payload_kg is None:
        payload_kg = payload_from_name(path)
        if payload_kg is None:
            raise InputError(
                f"humasoft file {path.name}: no payload in the name (expected _<N>gr); give --payload KG")
    elif not (math.isfinite(payload_kg) and payload_kg >= 0.0):
        raise InputError(f"payload_kg={payload_kg!r}: must be a finite number >= 0")

    targets = next((names for names in _TARGET_NAMES if all(c in raw.columns for c in names)), None)
    enc = np.radians(numeric[["encoder1", "encoder2", "encoder3"]].to_numpy(float))
    cmd = np.radians(numeric[list(targets)].to_numpy(float)) if targets else enc.copy()

    t_raw = numeric["time"].to_numpy(float)
    steps = np.diff(t_raw)
    positive = steps[steps > 0]
    dt = float(np.median(positive)) if positive.size else 0.01
    t = np.arange(len(raw)) * dt
    inc_t = numeric["inclination_target"].to_numpy(float)
    ori_t = numeric["orientation_target"].to_numpy(float)
    # A new pose starts where the command changes or the run's clock restarts.
    new = np.r_[True, (np.diff(inc_t) != 0) | (np.diff(ori_t) != 0) | (steps <= 0)]
    pose = np.cumsum(new) - 1
    t_cmd = t[new][pose]
    frame = pd.DataFrame({
        "pose_id": pose.astype(np.int64),
        "t_s": t,
        "t_cmd_s": t_cmd,
        "inclination_deg": numeric["inclination_sensor"].to_numpy(float),
        "orientation_deg": np.mod(numeric["orientation_sensor"].to_numpy(float), 360.0),
        "payload_kg": float(payload_kg),
        **{c: enc[:, k] for k, c in enumerate(MOTOR_COLUMNS)},
        "cmd_inclination_deg": inc_t,
        "cmd_orientation_deg": np.mod(ori_t, 360.0),
        **{c: cmd[:, k] for k, c in enumerate(CMD_MOTOR_COLUMNS)},
        "source": path.name,
    })
    note = {
        "path": str(path), "name": path.name, "sha256": sha256_file(path),
        "rows": int(len(raw)), "poses": int(pose.max() + 1), "dt_s": dt,
        "payload_kg": float(payload_kg),
        "cmd_motor_angles": ",".join(targets) if targets else
        "not recorded (IMU closed loop): copied from encoder1..3",
    }
    return frame, note


def import_humasoft(paths: Sequence[str | os.PathLike] | str | os.PathLike, *,
                    payload_kg: float | None = None, settle_s: float = DEFAULT_SETTLE_S,
                    keep_last: int | None = None, train_fraction: float = 0.7,
                    seed: int = 0) -> Dataset:
    """Import group CSVs into one dataset (settled samples, grouped 70/30 split).

    Args:
        paths: CSV files from data/humasoft (open loop, closed loop, step tests).
        payload_kg: overrides the ``_<N>gr`` payload of every file.
        settle_s: rows earlier than this after their pose's command are dropped.
        keep_last: if given, keep the last ``keep_last`` rows of every pose instead.
        train_fraction, seed: the split, grouped by commanded pose.

    Raises:
        InputError / ConfigError: a missing file, a missing column, a non-number
        in a used column, no payload, or a settling window that drops everything.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    if not paths:
        raise InputError("import-humasoft: no CSV files given")
    if not (isinstance(settle_s, (int, float)) and math.isfinite(settle_s) and settle_s >= 0):
        raise InputError(f"settle_s={settle_s!r}: must be a finite number >= 0")
    if keep_last is not None and (isinstance(keep_last, bool) or not isinstance(keep_last, int)
                                  or keep_last < 1):
        raise InputError(f"keep_last={keep_last!r}: must be an integer >= 1")
    frames, notes, offset = [], [], 0
    for p in paths:
        frame, note = read_humasoft_csv(p, payload_kg=payload_kg)
        if keep_last is not None:
            keep = frame.groupby("pose_id").cumcount(ascending=False).to_numpy() < keep_last
        else:
            keep = frame["t_s"].to_numpy() >= frame["t_cmd_s"].to_numpy() + settle_s - 1e-9
        note["kept"], note["dropped_settling"] = int(keep.sum()), int((~keep).sum())
        frame = frame[keep].drop(columns="t_cmd_s")
        frame["pose_id"] += offset
        offset += note["poses"]
        frames.append(frame)
        notes.append(note)
    out = pd.concat(frames, ignore_index=True)
    if out.empty:
        raise InputError(f"settle_s={settle_s!r}: drops every row of the given files")
    out["split"] = assign_split(out, train_fraction, seed)
    manifest = {
        "kind": "imported",
        "generator": "neckid.datasets.humasoft.import_humasoft",
        "neckid_version": neckid.__version__,
        "neck": None,
        "sources": notes,
        "settle_s": None if keep_last is not None else settle_s,
        "keep_last": keep_last,
        "units": {"group": "motor angles deg (motor output shaft), neck angles deg, 100 Hz",
                  "schema": "rad, deg, kg, s"},
        "conventions": "same signs as neckid (theta_i positive winds cable i in, cable 1 at "
                       "90 deg); the group's motor zero differs from neckid's rest length by a "
                       "common-mode offset, kept as recorded",
        "licence": "data from HUMASoft/Data-and-Results, LGPL-2.1 (data/humasoft/LICENSE)",
        "split": {"train_fraction": train_fraction, "seed": seed,
                  "grouped_by": "commanded pose (inclination, orientation, payload)"},
    }
    return Dataset(out, manifest)
