"""Acceptance: on a virtual-neck dataset the learned IK beats the analytical IK
(motor-angle RMSE on the grouped validation set)."""

import numpy as np
import pytest

from neckid.ik import ConstantCurvatureIK
from neckid.necks import get_neck
from neckid.necks.presets import configs_dir
from neckid.report.compare import evaluate_ik
from neckid.report.realdata import fit_model_from_config
import pandas as pd
from neckid.datasets.schema import Dataset


def virtual_neck_dataset(samples_per_pose: int = 4, seed: int = 0) -> Dataset:
    """Command the thesis grid with the CC IK through the twin; record (reached pose -> motors)."""
    from neckid.twin import VirtualNeck

    g = get_neck("thesis-soft")
    inc = np.repeat(np.arange(5.0, 36.0, 5.0), 36)
    ori = np.tile(np.arange(0.0, 360.0, 10.0), 7)
    theta = ConstantCurvatureIK(g).motor_angles(inc, ori)
    r = VirtualNeck(g, seed=seed).settle(theta, 0.0)
    rng = np.random.default_rng(seed)
    k = samples_per_pose
    idx = np.repeat(np.arange(inc.size), k)
    n = idx.size
    frame = pd.DataFrame({
        "pose_id": idx, "t_s": np.arange(n) * 0.02,
        "inclination_deg": np.rad2deg(r.inclination_rad)[idx] + rng.normal(0, 0.2, n),
        "orientation_deg": np.mod(np.rad2deg(r.orientation_rad)[idx] + rng.normal(0, 0.3, n), 360),
        "payload_kg": 0.0,
        **{f"theta{i + 1}_rad": theta[idx, i] for i in range(3)},
        "cmd_inclination_deg": inc[idx], "cmd_orientation_deg": ori[idx],
        **{f"cmd_theta{i + 1}_rad": theta[idx, i] for i in range(3)},
        "split": "train", "source": "twin",
    })
    from neckid.datasets.schema import grouped_split

    frame["split"] = grouped_split(frame["pose_id"].to_numpy(), 0.7, seed)
    return Dataset(frame, {"neck": "thesis-soft", "kind": "twin"})


def test_learned_ik_beats_analytical_on_virtual_neck():
    pytest.importorskip("neckid.twin")
    ds = virtual_neck_dataset(samples_per_pose=4, seed=0)
    g = get_neck("thesis-soft")
    learned, _ = fit_model_from_config(configs_dir() / "train" / "neckid-best.yaml", ds, g)
    val = ds.subset("val")
    cc = evaluate_ik(ConstantCurvatureIK(g), val)["rmse_deg"]
    nn = evaluate_ik(learned, val)["rmse_deg"]
    assert nn < 0.7 * cc, (nn, cc)
