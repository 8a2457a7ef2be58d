"""Helpers of the model tests: small datasets made from the analytical IK, quick configs.

(A plain module, not conftest.py: several test folders have a conftest, and
importing helpers from "conftest" picks whichever was imported first.)
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from neckid.datasets import Dataset, grouped_split
from neckid.ik.analytical import analytical_ik
from neckid.necks import get_neck


def make_dataset(neck: str = "thesis-soft", inclinations=range(5, 40, 5), orientation_step=10,
                 samples_per_pose: int = 2, noise_deg: float = 0.0, payloads=(0.0,),
                 seed: int = 0) -> Dataset:
    """A pose grid commanded with the analytical IK (thesis Section 5.3.1), a few
    samples per pose with optional IMU-like noise, split 70/30 by pose."""
    geometry = get_neck(neck)
    ik = analytical_ik(geometry)
    rng = np.random.default_rng(seed)
    rows = []
    pose_id = 0
    for pay in payloads:
        for inc in inclinations:
            for ori in range(0, 360, orientation_step):
                theta = ik.motor_angles(float(inc), float(ori))
                for k in range(samples_per_pose):
                    m_inc = inc + noise_deg * rng.standard_normal()
                    m_ori = (ori + noise_deg * rng.standard_normal()) % 360.0
                    th = ik.motor_angles(float(max(m_inc, 0.0)), float(m_ori))
                    rows.append(dict(pose_id=pose_id, t_s=float(k), inclination_deg=max(m_inc, 0.0),
                                     orientation_deg=m_ori, payload_kg=pay,
                                     theta1_rad=th[0], theta2_rad=th[1], theta3_rad=th[2],
                                     cmd_inclination_deg=float(inc), cmd_orientation_deg=float(ori),
                                     cmd_theta1_rad=theta[0], cmd_theta2_rad=theta[1],
                                     cmd_theta3_rad=theta[2], split="train", source="fixture"))
                pose_id += 1
    frame = pd.DataFrame(rows)
    frame["split"] = grouped_split(frame["pose_id"].to_numpy(), 0.7, seed)
    return Dataset(frame, {"neck": geometry.name, "generator": "tests.models.conftest",
                           "seed": seed})


def quick_config(model: dict | None = None, **trainer):
    """A small, fast training config (full batch)."""
    from neckid.models.config_train import train_config_from_dict

    t = {"epochs": 30, "batch_size": "full", "learning_rate": 0.01, "weight_decay": 0.0, "seed": 0}
    t.update(trainer)
    return train_config_from_dict({"name": "quick", "model": model or {"hidden": [16, 16]},
                                   "trainer": t})
