"""Hybrid IK (calibrated + residual MLP): beats its base on a virtual neck, exports, loads."""

import numpy as np
import pandas as pd
import pytest

from neckid.datasets.schema import Dataset
from neckid.ik import ConstantCurvatureIK
from neckid.ik.hybrid import HybridIK, ResidualConfig
from neckid.necks import get_neck
from neckid.report.compare import evaluate_ik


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


@pytest.fixture(scope="module")
def twin_ds():
    pytest.importorskip("neckid.twin")
    return virtual_neck_dataset()


@pytest.fixture(scope="module")
def hybrid(twin_ds):
    return HybridIK.fit_dataset(get_neck("thesis-soft"), twin_ds,
                                config=ResidualConfig(hidden=(16, 16), epochs=60, patience=15))


def test_hybrid_beats_calibrated_beats_analytical_on_grouped_val(twin_ds, hybrid):
    val = twin_ds.subset("val")
    cc = evaluate_ik(ConstantCurvatureIK(get_neck("thesis-soft")), val)["rmse_deg"]
    cal = evaluate_ik(hybrid.base, val)["rmse_deg"]
    hyb = evaluate_ik(hybrid, val)["rmse_deg"]
    assert hyb < cal <= cc
    assert hyb < 0.8 * cc


def test_export_load_round_trip(hybrid, tmp_path):
    from neckid.models.registry import load_model

    folder = hybrid.export(tmp_path / "hyb")
    back = load_model(folder, geometry=get_neck("thesis-soft"))
    assert isinstance(back, HybridIK)
    inc, ori = np.linspace(0, 40, 11), np.linspace(0, 359, 11)
    np.testing.assert_allclose(back.motor_angles(inc, ori), hybrid.motor_angles(inc, ori), atol=1e-12)
    assert back.motor_angles(20.0, 90.0).shape == (3,)


def test_payload_aware_variant_takes_payload(twin_ds):
    h = HybridIK.fit_dataset(get_neck("thesis-soft"), twin_ds,
                             config=ResidualConfig(hidden=(4,), epochs=3, payload_input=True))
    assert h.payload_aware and "payload_kg" in h.input_names
    assert h.motor_angles([10.0], [0.0], [0.5]).shape == (1, 3)
