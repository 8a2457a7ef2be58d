"""Bulk data from the virtual neck's batched quasi-static forward map.

The quick way to a virtual-neck dataset, without the time-stepped simulation
and the log: a pose grid commanded with an IK model (the CC model by default, as
in thesis Section 5.3.1), each command settled by :meth:`VirtualNeck.settle`,
and ``samples_per_pose`` noisy readings of the reached pose per command (IMU-like
noise, deg). Rows: reached pose -> commanded motor angles, in the dataset
schema, split 70/30 by pose. For data as a real run records it (IMU lag, encoder
quantisation, settling window), record the trajectory and build from the log.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from neckid.datasets.schema import Dataset, grouped_split

__all__ = ["twin_grid_dataset"]


def twin_grid_dataset(neck: str = "thesis-soft", *, inclinations_deg=None, orientations_deg=None,
                      samples_per_pose: int = 4, noise_inclination_deg: float = 0.2,
                      noise_orientation_deg: float = 0.3, payload_kg: float = 0.0,
                      train_fraction: float = 0.7, seed: int = 0, ik=None) -> Dataset:
    """A virtual-neck dataset over a pose grid (default: the thesis grid, 7 x 36 poses).

    Args:
        neck: the neck preset (the twin's neck, seeded with ``seed``).
        inclinations_deg, orientations_deg: the grid axes (default 5..35 step 5, 0..350 step 10).
        samples_per_pose: readings per commanded pose.
        noise_inclination_deg, noise_orientation_deg: standard deviations of the readings.
        payload_kg: payload for every pose.
        ik: the model that commands the grid (default: the neck's CC IK).
    """
    from neckid.ik import ConstantCurvatureIK
    from neckid.necks import get_neck
    from neckid.twin import VirtualNeck

    g = get_neck(neck)
    levels = np.arange(5.0, 36.0, 5.0) if inclinations_deg is None else np.asarray(inclinations_deg, float)
    steps = np.arange(0.0, 360.0, 10.0) if orientations_deg is None else np.asarray(orientations_deg, float)
    inc = np.repeat(levels, steps.size)
    ori = np.tile(steps, levels.size)
    theta = (ik or ConstantCurvatureIK(g)).motor_angles(inc, ori)
    r = VirtualNeck(g, seed=seed).settle(theta, payload_kg)
    rng = np.random.default_rng(seed)
    idx = np.repeat(np.arange(inc.size), samples_per_pose)
    n = idx.size
    frame = pd.DataFrame({
        "pose_id": idx, "t_s": np.arange(n) * 0.02,
        "inclination_deg": np.rad2deg(r.inclination_rad)[idx] + rng.normal(0, noise_inclination_deg, n),
        "orientation_deg": np.mod(np.rad2deg(r.orientation_rad)[idx]
                                  + rng.normal(0, noise_orientation_deg, n), 360),
        "payload_kg": payload_kg,
        **{f"theta{i + 1}_rad": theta[idx, i] for i in range(3)},
        "cmd_inclination_deg": inc[idx], "cmd_orientation_deg": ori[idx],
        **{f"cmd_theta{i + 1}_rad": theta[idx, i] for i in range(3)},
        "split": "train", "source": "twin",
    })
    frame["split"] = grouped_split(frame["pose_id"].to_numpy(), train_fraction, seed)
    return Dataset(frame, {"neck": g.name, "kind": "twin", "generator": "twin_grid_dataset",
                           "seed": seed, "samples_per_pose": samples_per_pose,
                           "payload_kg": payload_kg})
