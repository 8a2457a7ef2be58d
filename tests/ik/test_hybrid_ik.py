"""Hybrid IK (calibrated + residual MLP): beats its base on a virtual neck, exports, loads."""

import numpy as np
import pytest

from neckid.ik import ConstantCurvatureIK
from neckid.ik.hybrid import HybridIK, ResidualConfig
from neckid.models.train_hybrid import fit_hybrid
from neckid.necks import get_neck
from neckid.ik.metrics import evaluate_ik


def virtual_neck_dataset(samples_per_pose: int = 4, seed: int = 0):
    """The thesis grid commanded with the CC IK through the twin (reached pose -> motors)."""
    from neckid.datasets.twin_bulk import twin_grid_dataset

    return twin_grid_dataset("thesis-soft", samples_per_pose=samples_per_pose, seed=seed)


@pytest.fixture(scope="module")
def twin_ds():
    pytest.importorskip("neckid.twin")
    return virtual_neck_dataset()


@pytest.fixture(scope="module")
def hybrid(twin_ds):
    return fit_hybrid(get_neck("thesis-soft"), twin_ds,
                                config=ResidualConfig(hidden=(16, 16), epochs=60, patience=15))


def test_hybrid_beats_calibrated_beats_analytical_on_grouped_val(twin_ds, hybrid):
    val = twin_ds.subset("val")
    cc = evaluate_ik(ConstantCurvatureIK(get_neck("thesis-soft")), val)["rmse_deg"]
    cal = evaluate_ik(hybrid.base, val)["rmse_deg"]
    hyb = evaluate_ik(hybrid, val)["rmse_deg"]
    assert hyb < cal <= cc
    assert hyb < 0.8 * cc


def test_export_load_round_trip(hybrid, tmp_path):
    from neckid.ik import load_model

    folder = hybrid.export(tmp_path / "hyb")
    back = load_model(folder, geometry=get_neck("thesis-soft"))
    assert isinstance(back, HybridIK)
    inc, ori = np.linspace(0, 40, 11), np.linspace(0, 359, 11)
    np.testing.assert_allclose(back.motor_angles(inc, ori), hybrid.motor_angles(inc, ori), atol=1e-12)
    assert back.motor_angles(20.0, 90.0).shape == (3,)


def test_payload_aware_variant_takes_payload(twin_ds):
    h = fit_hybrid(get_neck("thesis-soft"), twin_ds,
                             config=ResidualConfig(hidden=(4,), epochs=3, payload_input=True))
    assert h.payload_aware and "payload_kg" in h.input_names
    assert h.motor_angles([10.0], [0.0], [0.5]).shape == (1, 3)
