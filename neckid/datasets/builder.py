"""Recorded MCAP logs to the dataset schema: settling window and grouped split.

Thesis Section 5.3: the IMU needs about 2 s to settle after each move (Figure
5.4), the poses are held 2 s and the samples split 70 % / 30 %. Here:

* each commanded pose (a segment of constant command in the log) keeps only the
  samples taken at least ``settle_s`` after the command: the transient is dropped;
* the split is grouped by commanded pose (inclination, orientation, payload), so
  the samples of one pose, even when the pose is visited twice, never straddle
  train and validation.

Default settling window: a log recorded with the thesis dwell of 2 s would keep
nothing with a 2 s window, and the thesis keeps 100 samples per 2 s pose; so the
default is ``min(2 s, half of the shortest dwell)``, the 2 s IMU settling capped
so that every pose keeps its settled second half. Deviation, named: the thesis
samples for 2 s *after* settling; the recorder can do the same with a longer
dwell and ``settle_s=2``.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

import neckid
from neckid.datasets.schema import CMD_MOTOR_COLUMNS, MOTOR_COLUMNS, Dataset, grouped_split, sha256_file
from neckid.errors import ConfigError, InputError

__all__ = ["IMU_SETTLING_S", "default_settle_s", "pose_groups", "assign_split",
           "settle_mask", "build_dataset"]

#: IMU settling time after a move, s (thesis Figure 5.4, reference section 6).
IMU_SETTLING_S = 2.0


def default_settle_s(dwell_s: float | np.ndarray) -> float:
    """min(2 s, half the shortest dwell): see the module docstring."""
    shortest = float(np.min(dwell_s))
    return min(IMU_SETTLING_S, 0.5 * shortest)


def pose_groups(cmd_inclination_deg: np.ndarray, cmd_orientation_deg: np.ndarray,
                payload_kg: np.ndarray) -> np.ndarray:
    """An integer group per sample: equal for equal commanded (pose, payload).

    Values are rounded to 1e-6 deg / 1e-6 kg; at inclination 0 the orientation
    is meaningless (reference section 3) and all orientations form one pose.
    """
    inc = np.round(np.asarray(cmd_inclination_deg, float), 6)
    ori = np.where(inc == 0.0, 0.0, np.round(np.mod(np.asarray(cmd_orientation_deg, float), 360.0), 6))
    pay = np.round(np.asarray(payload_kg, float), 6)
    keys = np.stack([inc, ori, pay], axis=1)
    _, inverse = np.unique(keys, axis=0, return_inverse=True)
    return inverse.reshape(-1).astype(np.int64)


def assign_split(frame: pd.DataFrame, train_fraction: float, seed: int) -> np.ndarray:
    """"train"/"val" per row, grouped by commanded pose (see :func:`pose_groups`)."""
    groups = pose_groups(frame["cmd_inclination_deg"].to_numpy(),
                         frame["cmd_orientation_deg"].to_numpy(),
                         frame["payload_kg"].to_numpy())
    return grouped_split(groups, train_fraction, seed)


def settle_mask(t_s: np.ndarray, segment: np.ndarray, segment_start_s: np.ndarray,
                settle_s: float) -> np.ndarray:
    """True for samples taken at least ``settle_s`` after their segment's command."""
    return np.asarray(t_s) >= np.asarray(segment_start_s)[np.asarray(segment)] + settle_s - 1e-9


def _check_fraction(train_fraction: float) -> None:
    if not (isinstance(train_fraction, (int, float)) and 0.0 < train_fraction < 1.0):
        raise InputError(f"split: train fraction must be in (0, 1), got {train_fraction!r}")


def build_dataset(mcap_paths: Sequence[str | os.PathLike] | str | os.PathLike, *,
                  settle_s: float | None = None, train_fraction: float = 0.7,
                  seed: int = 0, progress: bool = False) -> tuple[Dataset, dict[str, Any]]:
    """Read recorded runs and build one dataset.

    Args:
        mcap_paths: one or many MCAP files written by :mod:`neckid.logs.recorder`
            (or any log with the same topics and ROS 2 types).
        settle_s: seconds dropped after each command; None: :func:`default_settle_s`
            of the shortest segment in the logs.
        train_fraction: share of the commanded poses that go to training.
        seed: seed of the grouped split.

    Returns:
        ``(dataset, report)``: the report has per-file counts (messages, samples,
        kept, dropped by settling) and the salvage report of any damaged file.
    """
    from neckid.logs.reader import read_logs

    if isinstance(mcap_paths, (str, os.PathLike)):
        mcap_paths = [mcap_paths]
    paths = [Path(p) for p in mcap_paths]
    if not paths:
        raise InputError("dataset build: no MCAP files given")
    _check_fraction(train_fraction)
    if settle_s is not None and not (math.isfinite(settle_s) and settle_s >= 0.0):
        raise InputError(f"settle_s={settle_s!r}: must be a finite number >= 0")

    log = read_logs(paths, progress=progress)
    frame = log.frame
    if frame.empty:
        raise ConfigError("dataset build: the logs hold no IMU samples with a command before them")
    # A segment is one commanded pose of one run: it starts at the command's time.
    seg = frame["segment"].to_numpy()
    seg_start = log.segments["t_cmd_s"].to_numpy()
    seg_dur = log.segments["duration_s"].to_numpy()
    if settle_s is None:
        # A run's last segment may be cut short (a crash, a damaged tail): the
        # default follows the full segments when there are any.
        last = log.segments.groupby("source")["segment"].transform("max").to_numpy()
        full = seg_dur[log.segments["segment"].to_numpy() != last]
        settle_s = default_settle_s(full if full.size else seg_dur) if seg_dur.size else 0.0
    keep = settle_mask(frame["t_s"].to_numpy(), seg, seg_start, settle_s)
    kept = frame[keep]
    if kept.empty:
        raise InputError(
            f"settle_s={settle_s!r}: drops every sample (longest segment {seg_dur.max():.3g} s)")
    out = pd.DataFrame({
        "pose_id": kept["segment"].to_numpy(np.int64),
        "t_s": kept["t_s"].to_numpy(),
        "inclination_deg": kept["inclination_deg"].to_numpy(),
        "orientation_deg": kept["orientation_deg"].to_numpy(),
        "payload_kg": kept["payload_kg"].to_numpy(),
        **{c: kept[c].to_numpy() for c in MOTOR_COLUMNS},
        "cmd_inclination_deg": kept["cmd_inclination_deg"].to_numpy(),
        "cmd_orientation_deg": kept["cmd_orientation_deg"].to_numpy(),
        **{c: kept[c].to_numpy() for c in CMD_MOTOR_COLUMNS},
        "source": kept["source"].to_numpy(),
    })
    # Orientation is undefined at exactly zero inclination (reference section 6):
    # such samples carry no usable label.
    undefined = ~np.isfinite(out["orientation_deg"].to_numpy())
    if undefined.any():
        out = out[~undefined].reset_index(drop=True)
    out["split"] = assign_split(out, train_fraction, seed)
    per_file = []
    for p, info in zip(paths, log.files):
        name = p.name
        n_rows = int((frame["source"] == name).sum())
        n_kept = int((kept["source"] == name).sum())
        per_file.append({"path": str(p), "name": name, **info,
                         "imu_samples": n_rows, "kept": n_kept, "dropped_settling": n_rows - n_kept})
    manifest = {
        "kind": "recorded",
        "generator": "neckid.datasets.builder.build_dataset",
        "neckid_version": neckid.__version__,
        "neck": log.metadata[0].get("neck") if log.metadata else None,
        "sources": [{"path": str(p), "name": p.name, "sha256": sha256_file(p)} for p in paths],
        "run_metadata": log.metadata,
        "settle_s": settle_s,
        "split": {"train_fraction": train_fraction, "seed": seed,
                  "grouped_by": "commanded pose (inclination, orientation, payload)"},
        "dropped_undefined_orientation": int(undefined.sum()),
    }
    dataset = Dataset(out, manifest)
    report = {"files": per_file, "settle_s": settle_s, "counts": dataset.counts(),
              "dropped_settling": int((~keep).sum()),
              "dropped_undefined_orientation": int(undefined.sum()),
              "salvage": [f.get("salvage") for f in log.files if f.get("salvage")]}
    return dataset, report
