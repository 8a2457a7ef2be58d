"""The one dataset schema every source writes and every trainer reads.

A dataset is a folder with ``samples.parquet`` (one row per settled sample) and
``manifest.json`` (sources with their SHA-256, the split, counts, the neck, the
generator and its seed). The same schema comes from recorded MCAP logs, from the
analytical generator and from the HumaSoft importer (thesis Section 5.3: inputs
are the pose measured by the IMU in deg, outputs the motor angles measured by the
encoders in rad).

Columns (units in the names; SI except the poses, which are degrees as in the thesis):

=====================  =====================================================
``pose_id``            int, the commanded pose this sample belongs to (the
                       group key of the split: samples of one pose never
                       straddle train and validation)
``t_s``                time since the start of its source, s
``inclination_deg``    measured inclination (IMU), deg
``orientation_deg``    measured orientation (IMU), deg in [0, 360)
``payload_kg``         payload on the platform, kg
``theta1_rad`` ..3     measured motor angles (encoders), rad
``cmd_inclination_deg``  commanded pose, deg
``cmd_orientation_deg``
``cmd_theta1_rad`` ..3   commanded motor angles, rad
``split``              "train" or "val"
``source``             short name of the source file or generator
=====================  =====================================================
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from neckid.errors import ConfigError

__all__ = [
    "SCHEMA_VERSION",
    "COLUMNS",
    "INPUT_COLUMNS",
    "MOTOR_COLUMNS",
    "CMD_MOTOR_COLUMNS",
    "Dataset",
    "validate_frame",
    "sha256_file",
    "grouped_split",
]

SCHEMA_VERSION = 1
MOTOR_COLUMNS = ("theta1_rad", "theta2_rad", "theta3_rad")
CMD_MOTOR_COLUMNS = ("cmd_theta1_rad", "cmd_theta2_rad", "cmd_theta3_rad")
INPUT_COLUMNS = ("inclination_deg", "orientation_deg", "payload_kg")
COLUMNS: dict[str, str] = {
    "pose_id": "int64",
    "t_s": "float64",
    "inclination_deg": "float64",
    "orientation_deg": "float64",
    "payload_kg": "float64",
    **{c: "float64" for c in MOTOR_COLUMNS},
    "cmd_inclination_deg": "float64",
    "cmd_orientation_deg": "float64",
    **{c: "float64" for c in CMD_MOTOR_COLUMNS},
    "split": "object",
    "source": "object",
}


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def validate_frame(frame: pd.DataFrame) -> pd.DataFrame:
    """Check columns, types and finiteness; return the frame in canonical column order."""
    missing = [c for c in COLUMNS if c not in frame.columns]
    if missing:
        raise ConfigError(f"dataset: missing columns {missing}")
    out = frame[list(COLUMNS)].copy()
    for col, dtype in COLUMNS.items():
        if dtype == "object":
            out[col] = out[col].astype(str)
        else:
            out[col] = out[col].astype(dtype)
    numeric = [c for c, d in COLUMNS.items() if d == "float64"]
    bad = ~np.isfinite(out[numeric].to_numpy())
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise ConfigError(f"dataset: column {numeric[col]}, sample {row} (0-based row of the table) is "
                          f"{float(out[numeric[col]].iloc[row])}, expected a finite number")
    bad_split = ~out["split"].isin(["train", "val"])
    if bad_split.any():
        raise ConfigError(f"dataset: split must be train or val, got {out['split'][bad_split].iloc[0]!r}")
    return out


def grouped_split(pose_ids: np.ndarray, train_fraction: float, seed: int) -> np.ndarray:
    """Assign whole poses to train/val: returns an array of "train"/"val" per sample.

    The poses are shuffled with ``seed`` and the first round(train_fraction * n_poses)
    go to training (thesis Section 5.3: 70 % / 30 %), so no pose straddles the split.
    """
    if not 0.0 < train_fraction < 1.0:
        raise ConfigError(f"split: train fraction must be in (0, 1), got {train_fraction}")
    unique = np.unique(pose_ids)
    rng = np.random.default_rng(seed)
    order = rng.permutation(unique)
    n_train = int(round(train_fraction * unique.size))
    n_train = min(max(n_train, 1), unique.size - 1) if unique.size > 1 else unique.size
    train_ids = set(order[:n_train].tolist())
    return np.where(np.isin(pose_ids, list(train_ids)), "train", "val")


@dataclass
class Dataset:
    """A validated sample table and its manifest."""

    frame: pd.DataFrame
    manifest: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.frame = validate_frame(self.frame)

    @property
    def neck(self) -> str | None:
        return self.manifest.get("neck")

    def subset(self, split: str) -> pd.DataFrame:
        return self.frame[self.frame["split"] == split]

    def counts(self) -> dict[str, int]:
        f = self.frame
        return {
            "samples": int(len(f)),
            "poses": int(f["pose_id"].nunique()),
            "train_samples": int((f["split"] == "train").sum()),
            "val_samples": int((f["split"] == "val").sum()),
            "train_poses": int(f.loc[f["split"] == "train", "pose_id"].nunique()),
            "val_poses": int(f.loc[f["split"] == "val", "pose_id"].nunique()),
        }

    def save(self, folder: str | Path) -> Path:
        """Write ``samples.parquet`` and ``manifest.json``; the manifest records the table's hash."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        table = folder / "samples.parquet"
        self.frame.to_parquet(table, index=False)
        manifest = dict(self.manifest)
        manifest.update(schema_version=SCHEMA_VERSION, counts=self.counts(),
                        samples_sha256=sha256_file(table))
        (folder / "manifest.json").write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
        self.manifest = manifest
        return folder

    @classmethod
    def load(cls, folder: str | Path) -> "Dataset":
        """Read a dataset folder; refuses a table whose hash differs from the manifest."""
        folder = Path(folder)
        table, man = folder / "samples.parquet", folder / "manifest.json"
        for p in (table, man):
            if not p.is_file():
                raise ConfigError(f"dataset {folder}: missing {p.name}")
        manifest = json.loads(man.read_text())
        if manifest.get("schema_version") != SCHEMA_VERSION:
            raise ConfigError(
                f"dataset {folder}: schema_version {manifest.get('schema_version')!r}, "
                f"this neckid reads {SCHEMA_VERSION}"
            )
        digest = sha256_file(table)
        if manifest.get("samples_sha256") != digest:
            raise ConfigError(f"dataset {folder}: samples.parquet does not match its manifest hash")
        return cls(pd.read_parquet(table), manifest)

    @property
    def manifest_hash(self) -> str:
        """SHA-256 of the canonical manifest JSON: the id a model folder records."""
        return hashlib.sha256(json.dumps(self.manifest, sort_keys=True).encode()).hexdigest()
