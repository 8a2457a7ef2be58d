"""The analytical-model generator: a dataset straight from any IK model.

For every pose of a trajectory the generator takes ``samples_per_pose`` settled
samples as an ideal neck would give them: the commanded motor angles are the
model's, the encoders read them back and the IMU reads the commanded pose, each
with optional Gaussian noise (``noise_pose_deg`` on inclination and orientation,
``noise_motor_rad`` on the encoders). With no noise every sample of a pose is the
same: the model's own (pose -> motor angles) map, in the schema every trainer
reads (thesis Section 5.3: inputs the IMU pose in deg, outputs the encoder angles
in rad). Times are those of the settled tail of each dwell.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

import neckid
from neckid.datasets.builder import assign_split
from neckid.datasets.schema import CMD_MOTOR_COLUMNS, MOTOR_COLUMNS, Dataset
from neckid.errors import InputError
from neckid.trajectories import Trajectory, load_trajectory

__all__ = ["generate_dataset"]


def _non_negative(name: str, value: float) -> float:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0.0:
        raise InputError(f"{name}={value!r}: must be a finite number >= 0")
    return float(value)


def generate_dataset(ik, trajectory: Trajectory | str, *, samples_per_pose: int | None = None,
                     noise_pose_deg: float = 0.0, noise_motor_rad: float = 0.0,
                     train_fraction: float = 0.7, seed: int = 0) -> Dataset:
    """Dataset of ``trajectory`` commanded through ``ik`` (any InverseKinematics).

    Args:
        ik: a model of the IK interface (``ik.motor_angles(inc, ori, payload)``).
        trajectory: a Trajectory or a preset name / YAML path.
        samples_per_pose: samples per pose; None: ``dwell_s * sample_rate_hz`` of
            each pose (100 for the thesis grid).
        noise_pose_deg: standard deviation of the IMU noise on inclination and
            orientation, deg (the inclination is kept >= 0).
        noise_motor_rad: standard deviation of the encoder noise, rad.
        train_fraction, seed: the grouped split and the noise.

    Raises:
        InputError: a negative noise or sample count, or a pose the model refuses.
    """
    traj = load_trajectory(trajectory)
    noise_pose_deg = _non_negative("noise_pose_deg", noise_pose_deg)
    noise_motor_rad = _non_negative("noise_motor_rad", noise_motor_rad)
    if samples_per_pose is None:
        counts = traj.samples_per_pose
    else:
        if isinstance(samples_per_pose, bool) or not isinstance(samples_per_pose, (int, np.integer)) \
                or samples_per_pose < 1:
            raise InputError(f"samples_per_pose={samples_per_pose!r}: must be an integer >= 1")
        counts = np.full(traj.n_poses, int(samples_per_pose))
    if (counts < 1).any():
        i = int(np.argmin(counts))
        raise InputError(
            f"trajectory {traj.name!r}: pose {i} holds {traj.dwell_s[i]} s at "
            f"{traj.sample_rate_hz} Hz, less than one sample")
    inc, ori, pay = traj.inclination_deg, traj.orientation_deg, traj.payload_kg
    cmd = np.asarray(ik.motor_angles(inc, ori, pay), dtype=float).reshape(-1, 3)

    n = int(counts.sum())
    idx = np.repeat(np.arange(traj.n_poses), counts)
    # j-th of the last k samples of a dwell: t = start + dwell - (k - j) / rate.
    j = np.arange(n) - np.repeat(np.cumsum(counts) - counts, counts)
    t = traj.start_s[idx] + traj.dwell_s[idx] - (counts[idx] - j) / traj.sample_rate_hz
    rng = np.random.default_rng(seed)
    meas_inc = inc[idx] + (rng.normal(0.0, noise_pose_deg, n) if noise_pose_deg else 0.0)
    meas_ori = ori[idx] + (rng.normal(0.0, noise_pose_deg, n) if noise_pose_deg else 0.0)
    # A noisy normal that crosses the vertical comes out on the other side.
    flip = meas_inc < 0.0
    meas_inc = np.abs(meas_inc)
    meas_ori = np.mod(np.where(flip, meas_ori + 180.0, meas_ori), 360.0)
    theta = cmd[idx] + (rng.normal(0.0, noise_motor_rad, (n, 3)) if noise_motor_rad else 0.0)

    frame = pd.DataFrame({
        "pose_id": idx.astype(np.int64),
        "t_s": t,
        "inclination_deg": meas_inc,
        "orientation_deg": meas_ori,
        "payload_kg": pay[idx],
        **{c: theta[:, k] for k, c in enumerate(MOTOR_COLUMNS)},
        "cmd_inclination_deg": inc[idx],
        "cmd_orientation_deg": ori[idx],
        **{c: cmd[idx, k] for k, c in enumerate(CMD_MOTOR_COLUMNS)},
        "source": f"generator:{ik.model_id}",
    })
    frame["split"] = assign_split(frame, train_fraction, seed)
    geometry = getattr(ik, "geometry", None)
    manifest = {
        "kind": "generated",
        "generator": "neckid.datasets.generator.generate_dataset",
        "neckid_version": neckid.__version__,
        "neck": getattr(geometry, "name", None),
        "ik": {"model_id": ik.model_id, "model_kind": getattr(ik, "model_kind", None)},
        "trajectory": traj.to_dict(),
        "samples_per_pose": None if samples_per_pose is None else int(samples_per_pose),
        "noise": {"pose_deg": noise_pose_deg, "motor_rad": noise_motor_rad},
        "seed": seed,
        "sources": [{"name": f"generator:{ik.model_id}", "sha256": None}],
        "split": {"train_fraction": train_fraction, "seed": seed,
                  "grouped_by": "commanded pose (inclination, orientation, payload)"},
    }
    return Dataset(frame, manifest)
