"""Recorded MCAP logs to the dataset schema: settling window and grouped split.

Thesis Section 5.3: the IMU needs about 2 s to settle after each move (Figure
5.4), the poses are held 2 s and the samples split 70 % / 30 %. Here:

* each commanded pose (a segment of constant command in the log) keeps only the
  samples taken at least its settling window after the command: the transient
  is dropped;
* the split is grouped by commanded pose (inclination, orientation, payload), so
  the samples of one pose, even when the pose is visited twice, never straddle
  train and validation.

Default settling window, per pose: ``min(2 s, half the pose's dwell)``. A log
recorded with the thesis dwell of 2 s would keep nothing with a 2 s window, and
the thesis keeps 100 samples per 2 s pose; so the 2 s IMU settling is capped so
that every pose keeps its settled second half. Deviation, named: the thesis
samples for 2 s *after* settling; the recorder can do the same with a longer
dwell and ``settle_s=2``.

Damage is handled pose by pose. The reader marks the segments next to lost
command messages (:func:`neckid.logs.reader._command_losses`): a pose whose
start was lost is measured from its first surviving command, which is later than
the true one, so every sample it keeps is settled for at least the window; a pose
whose end was lost (a damaged stretch, the cut tail of a short log) has an
unknown dwell, and its window follows the dwell of its run's intact poses (the
full 2 s when no pose is intact); so does a run's last pose, which no later
command ends. A
damaged pose never changes the window of another pose. A pose left with no
settled sample is dropped alone; the report and the manifest count the poses
dropped and trimmed, and why.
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
           "settle_mask", "pose_windows", "build_dataset"]

#: IMU settling time after a move, s (thesis Section 5.3, Figure 5.4).
IMU_SETTLING_S = 2.0


def default_settle_s(dwell_s: float | np.ndarray) -> float:
    """min(2 s, half the shortest dwell): see the module docstring."""
    shortest = float(np.min(dwell_s))
    return min(IMU_SETTLING_S, 0.5 * shortest)


def pose_groups(cmd_inclination_deg: np.ndarray, cmd_orientation_deg: np.ndarray,
                payload_kg: np.ndarray) -> np.ndarray:
    """An integer group per sample: equal for equal commanded (pose, payload).

    Values are rounded to 1e-6 deg / 1e-6 kg; at inclination 0 the orientation
    is meaningless (the bending direction of a straight neck) and all orientations
    form one pose.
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
                settle_s: float | np.ndarray) -> np.ndarray:
    """True for samples taken at least ``settle_s`` after their segment's command.

    ``settle_s``: one window for all segments, or an array (n_segments,) s.
    """
    seg = np.asarray(segment)
    window = np.broadcast_to(np.asarray(settle_s, dtype=float), np.shape(segment_start_s))
    return np.asarray(t_s) >= np.asarray(segment_start_s)[seg] + window[seg] - 1e-9


def pose_windows(segments: pd.DataFrame, end_known_at_last: dict[str, bool | None],
                 settle_s: float | None) -> pd.DataFrame:
    """The settling window of every segment, and what damage it has.

    Args:
        segments: :attr:`neckid.logs.reader.LogData.segments`.
        end_known_at_last: per source, whether its last segment ended normally:
            True (a complete, undamaged recording), False (a short or damaged
            one: its end is lost), None (a log that does not say: not damage).
        settle_s: one window for every pose, or None for the per-pose default.

    Returns:
        a frame aligned with ``segments``: ``dwell_s`` (NaN where unknown),
        ``window_s``, ``damage`` (a tuple of "start lost", "messages lost inside",
        "end lost"; empty for an intact pose).
    """
    last = segments["last"].to_numpy(bool)
    source = segments["source"].to_numpy()
    end_lost = segments["lost_after"].to_numpy(bool) | (
        last & np.array([end_known_at_last.get(src) is False for src in source], dtype=bool))
    start_lost = segments["lost_before"].to_numpy(bool)
    inside = segments["lost_inside"].to_numpy(bool)
    # No command follows a run's last pose, so even a complete run does not show
    # when that pose ended: its dwell is taken as unknown, as for a damaged one.
    dwell = np.where(start_lost | end_lost | last, np.nan, segments["duration_s"].to_numpy(float))
    damage = [tuple(name for flag, name in ((a, "start lost"), (b, "messages lost inside"), (c, "end lost"))
                    if flag) for a, b, c in zip(start_lost, inside, end_lost)]
    if settle_s is not None:
        window = np.full(len(segments), float(settle_s))
    else:
        # A pose of unknown dwell takes the typical dwell of the intact poses of its
        # run (of all runs, if its run has none); a run's last pose, when the run
        # ended normally, its own span; else the full 2 s IMU settling, since
        # only a window that long is safe without knowing the dwell.
        known = pd.Series(dwell).groupby(source).median()
        fallback = np.array([known.get(src, np.nan) for src in source])
        overall = np.nanmedian(dwell) if np.isfinite(dwell).any() else np.nan
        fallback = np.where(np.isfinite(fallback), fallback, overall)
        own = ~start_lost & ~end_lost
        fallback = np.where(np.isfinite(fallback) | ~own, fallback, segments["duration_s"].to_numpy(float))
        fallback = np.where(np.isfinite(fallback), fallback, 2.0 * IMU_SETTLING_S)
        window = np.minimum(IMU_SETTLING_S, 0.5 * np.where(np.isfinite(dwell), dwell, fallback))
        window = np.round(window, 9)  # log times are integer ns: no finer window is meant
    return pd.DataFrame({"dwell_s": dwell, "window_s": window, "damage": damage})


def _check_fraction(train_fraction: float) -> None:
    if not (isinstance(train_fraction, (int, float)) and 0.0 < train_fraction < 1.0):
        raise InputError(f"split: train fraction must be in (0, 1), got {train_fraction}")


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
        raise InputError(f"settle_s={_plain(settle_s)}: out of range, must be a finite number >= 0")

    log = read_logs(paths, progress=progress)
    frame = log.frame
    if frame.empty:
        raise ConfigError("dataset build: the logs hold no IMU samples with a command before them")
    seg = frame["segment"].to_numpy()
    segments = log.segments
    seg_start = segments["t_cmd_s"].to_numpy()
    seg_dur = segments["duration_s"].to_numpy()
    end_known = {p.name: _last_pose_ended(info, segments[segments["source"] == p.name])
                 for p, info in zip(paths, log.files)}
    windows = pose_windows(segments, end_known, settle_s)
    keep = settle_mask(frame["t_s"].to_numpy(), seg, seg_start, windows["window_s"].to_numpy())
    kept = frame[keep]
    if kept.empty:
        raise InputError(
            f"settle_s={_plain(settle_s)}: drops every sample (longest segment {seg_dur.max():.3g} s)")
    poses = _pose_outcomes(segments, windows, seg, keep)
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
    # Orientation is undefined at exactly zero inclination (thesis Section 6.2.2:
    # beta = atan2(n_y, n_x) has no value when the normal is vertical):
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
    short = [{"name": p.name, **{k: v for k, v in info["recording"].items()}}
             for p, info in zip(paths, log.files) if info["recording"]["complete"] is False]
    window = windows["window_s"].to_numpy()
    settle_value = float(window[0]) if np.all(window == window[0]) else None
    manifest = {
        "kind": "recorded",
        "generator": "neckid.datasets.builder.build_dataset",
        "neckid_version": neckid.__version__,
        "neck": log.metadata[0].get("neck") if log.metadata else None,
        "sources": [{"path": str(p), "name": p.name, "sha256": sha256_file(p)} for p in paths],
        "run_metadata": log.metadata,
        "settle_s": settle_value,
        "settle_s_range": [float(window.min()), float(window.max())],
        "settle_rule": "given" if settle_s is not None else "per pose: min(2 s, half its dwell)",
        "split": {"train_fraction": train_fraction, "seed": seed,
                  "grouped_by": "commanded pose (inclination, orientation, payload)"},
        "dropped_undefined_orientation": int(undefined.sum()),
        "poses": poses["counts"],
        "damaged_poses": poses["damaged"],
        "short_logs": short,
    }
    dataset = Dataset(out, manifest)
    report = {"files": per_file, "settle_s": settle_value,
              "settle_s_range": manifest["settle_s_range"], "counts": dataset.counts(),
              "dropped_settling": int((~keep).sum()),
              "dropped_undefined_orientation": int(undefined.sum()),
              "poses": poses["counts"], "damaged_poses": poses["damaged"], "short_logs": short,
              "salvage": [f.get("salvage") for f in log.files if f.get("salvage")]}
    return dataset, report


def _last_pose_ended(info: dict[str, Any], segments: pd.DataFrame) -> bool | None:
    """Whether a run's last pose was held to its end: True for an undamaged log
    that is complete, or whose end record counts that pose among those fully
    recorded; False for a damaged or short one; None for a log that does not say."""
    if "salvage" in info or segments.empty:
        return False
    status = info.get("recording", {})
    if status.get("complete") is None:
        return None
    if status.get("complete") is True:
        return True
    recorded = status.get("poses_recorded")
    return isinstance(recorded, int) and int(segments["pose_index"].iloc[-1]) < recorded


def _plain(value: float | None) -> str:
    return "default" if value is None else f"{float(value):g}"


def _pose_outcomes(segments: pd.DataFrame, windows: pd.DataFrame, seg: np.ndarray,
                   keep: np.ndarray) -> dict[str, Any]:
    """Counts of poses kept, trimmed and dropped (and why), and the list of damaged ones."""
    n_seg = len(segments)
    samples = np.bincount(seg, minlength=n_seg)
    kept = np.bincount(seg[keep], minlength=n_seg)
    damaged = []
    by_reason: dict[str, int] = {}
    dropped = trimmed = 0
    for i in range(n_seg):
        damage = windows["damage"].iat[i]
        if kept[i] == 0:
            dropped += 1
            reason = damage[0] if damage else "no sample after its settling window"
            by_reason[reason] = by_reason.get(reason, 0) + 1
        elif damage:
            trimmed += 1
        if damage:
            damaged.append({"source": str(segments["source"].iat[i]),
                            "pose_index": int(segments["pose_index"].iat[i]),
                            "damage": list(damage), "samples": int(samples[i]), "kept": int(kept[i]),
                            "window_s": float(windows["window_s"].iat[i])})
    # Poses of a run with no surviving command at all (between the first and last found).
    missing = 0
    for _, idx in segments.groupby("source")["pose_index"]:
        found = set(idx.tolist())
        missing += len(set(range(min(found), max(found) + 1)) - found)
    counts = {"segments": int(n_seg), "kept": int(n_seg - dropped), "dropped": int(dropped),
              "trimmed": int(trimmed), "dropped_by_reason": by_reason,
              "lost_entirely": int(missing)}
    return {"counts": counts, "damaged": damaged}
