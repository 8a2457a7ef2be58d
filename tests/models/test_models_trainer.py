"""The trainer: every family learns the analytical IK, reproducibility, resume,
divergence, early stopping and the schedules."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from neckid.errors import ConfigError, NeckidError
from neckid.models.config_train import train_config_from_dict
from neckid.models.trainer import TrainingDiverged, train


def _cfg(model=None, **trainer):
    t = {"epochs": 40, "batch_size": "full", "learning_rate": 0.01, "weight_decay": 0.0,
         "seed": 0}
    t.update(trainer)
    return train_config_from_dict({"name": "test", "model": model or {"hidden": [16, 16]},
                                   "trainer": t})


# Stated accuracy: 400 full-batch Adam epochs (lr 0.01, cosine) on the 7 x 36 pose grid,
# depth 10, validated on whole held-out poses. Motor angles span about +-140 deg.
# Measured (2 cores): 1.7-4.7 deg RMSE, R^2 > 0.998; the bound leaves margin for
# platform-dependent rounding.
FAMILY_RMSE_BOUND_DEG = 8.0


@pytest.mark.parametrize("family", ["symmetric", "constant", "alternating"])
@pytest.mark.parametrize("activation", ["tanh", "elu"])
def test_every_family_learns_the_ik(small_dataset, family, activation):
    cfg = _cfg({"family": family, "depth": 10, "activation": activation,
                "orientation_encoding": "sincos"}, epochs=400, lr_schedule="cosine")
    res = train(cfg, small_dataset, progress=False)
    m = res.metrics
    y = small_dataset.subset("val")[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()
    baseline_deg = math.degrees(np.sqrt(np.mean((y - y.mean(axis=0)) ** 2)))
    assert m["rmse_deg"] < FAMILY_RMSE_BOUND_DEG, m
    assert m["rmse_deg"] < baseline_deg / 10
    assert m["r2"] > 0.99
    assert m["n_params"] == res.model.n_params
    assert len(res.history) == 400 and res.history[-1]["val_loss"] < res.history[0]["val_loss"]


def test_simple_mlp_raw_degrees_logistic(small_dataset):
    """Table 5.1: (5, 5, 5) logistic on raw degrees, the thesis's own setup."""
    cfg = _cfg({"hidden": [5, 5, 5], "activation": "logistic"}, epochs=300, learning_rate=0.02,
               batch_size=64)
    res = train(cfg, small_dataset, progress=False)
    assert res.metrics["r2"] > 0.9


def test_same_seed_same_metrics_other_seed_differs(small_dataset):
    a = train(_cfg(), small_dataset, progress=False)
    b = train(_cfg(), small_dataset, progress=False)
    c = train(_cfg(seed=1), small_dataset, progress=False)
    drop = ("train_time_s",)
    ma = {k: v for k, v in a.metrics.items() if k not in drop}
    mb = {k: v for k, v in b.metrics.items() if k not in drop}
    assert ma == mb
    for pa, pb in zip(a.model.parameters(), b.model.parameters()):
        assert torch.equal(pa, pb)
    assert a.metrics["mse"] != c.metrics["mse"]
    # the run did not leave global torch state changed
    assert not torch.are_deterministic_algorithms_enabled()


@pytest.mark.parametrize("trainer", [
    {"optimizer": "adam", "lr_schedule": "cosine", "batch_size": 50},
    {"optimizer": "sgd", "lr_schedule": "adaptive", "batch_size": 64, "learning_rate": 0.05,
     "lr_patience": 2, "weight_decay": 0.001},
    {"optimizer": "adam", "batch_size": 100,
     "early_stopping": {"enabled": True, "patience": 3}},
])
def test_resume_gives_the_uninterrupted_result(small_dataset, tmp_path, trainer):
    cfg = _cfg(epochs=24, checkpoint_every=5, **trainer)
    full = train(cfg, small_dataset, progress=False)
    ck = tmp_path / "ck"
    part = train(cfg, small_dataset, progress=False, checkpoint_dir=ck, stop_after=11)
    assert part.metrics["epochs_run"] == 11 and not part.metrics["finished"]
    resumed = train(cfg, small_dataset, progress=False, checkpoint_dir=ck, resume=True)
    assert [h["train_loss"] for h in resumed.history] == [h["train_loss"] for h in full.history]
    assert [h["lr"] for h in resumed.history] == [h["lr"] for h in full.history]
    for pa, pb in zip(full.model.state_dict().values(), resumed.model.state_dict().values()):
        assert torch.equal(pa, pb)
    assert resumed.metrics["mse"] == full.metrics["mse"]


def test_resume_refuses_another_config(small_dataset, tmp_path):
    ck = tmp_path / "ck"
    train(_cfg(epochs=4), small_dataset, progress=False, checkpoint_dir=ck, stop_after=2)
    with pytest.raises(ConfigError, match="different config"):
        train(_cfg(epochs=4, learning_rate=0.5), small_dataset, progress=False,
              checkpoint_dir=ck, resume=True)
    # more epochs than the first run is a continuation, not another run
    res = train(_cfg(epochs=6), small_dataset, progress=False, checkpoint_dir=ck, resume=True)
    assert res.metrics["epochs_run"] == 6


def test_nan_loss_aborts_naming_the_epoch(small_dataset):
    cfg = _cfg({"hidden": [8], "activation": "relu"}, optimizer="sgd", learning_rate=10.0,
               momentum=0.99, batch_size=8, epochs=50)
    with pytest.raises(TrainingDiverged, match=r"at epoch \d+") as info:
        train(cfg, small_dataset, progress=False)
    assert isinstance(info.value, NeckidError)


def test_early_stopping_restores_the_best_epoch(small_dataset):
    cfg = _cfg(epochs=300, learning_rate=0.05, batch_size=32,
               early_stopping={"enabled": True, "patience": 5, "min_delta": 0.0})
    res = train(cfg, small_dataset, progress=False)
    hist = res.history
    assert res.metrics["epochs_run"] == len(hist) <= 300
    best = min(hist, key=lambda h: h["val_loss"])
    assert res.metrics["best_epoch"] == best["epoch"]
    if len(hist) < 300:
        assert len(hist) - res.metrics["best_epoch"] == 5
    # the restored model's validation loss is the best one recorded
    from neckid.models.trainer import dataset_arrays
    arr = dataset_arrays(cfg, small_dataset)
    m = res.model
    x = torch.as_tensor(arr["x_val"])
    z = (m.encode(x) - m.x_mean) / m.x_scale
    t = (torch.as_tensor(arr["y_val"]) - m.y_mean) / m.y_scale
    with torch.no_grad():
        val = float(torch.nn.functional.mse_loss(m.forward_scaled(z), t))
    assert val == pytest.approx(best["val_loss"], rel=1e-12)


def test_cosine_and_adaptive_schedules(small_dataset):
    cos = train(_cfg(epochs=10, lr_schedule="cosine"), small_dataset, progress=False)
    lrs = [h["lr"] for h in cos.history]
    assert lrs[0] == 0.01 and all(a > b for a, b in zip(lrs, lrs[1:]))
    assert lrs[5] == pytest.approx(0.01 * 0.5 * (1 + math.cos(math.pi * 5 / 10)))
    ada = train(_cfg(epochs=60, lr_schedule="adaptive", learning_rate=0.5, lr_patience=1,
                     lr_min_delta=10.0), small_dataset, progress=False)
    lrs = sorted({h["lr"] for h in ada.history}, reverse=True)
    assert lrs[0] == 0.5 and lrs[1] == pytest.approx(0.1)


def test_forward_direction_and_payload_inputs(small_dataset):
    fwd = train(_cfg({"hidden": [32, 32], "direction": "forward",
                      "orientation_encoding": "sincos"}, epochs=200), small_dataset,
                progress=False)
    assert fwd.metrics["rmse_per_output"].keys() == {"inclination_deg", "orientation_deg"}
    assert fwd.metrics["rmse_deg"] < 20
    pay = train(_cfg({"hidden": [8], "inputs": ["inclination_deg", "orientation_deg",
                                                "payload_kg"]}, epochs=3), small_dataset,
                progress=False)
    assert pay.model.architecture["encoded_inputs"][-1] == "payload_kg"


def test_sklearn_backend_same_settings(small_dataset):
    cfg = train_config_from_dict({
        "name": "sk", "backend": "sklearn",
        "model": {"hidden": [20, 20], "activation": "tanh"},
        "trainer": {"epochs": 150, "batch_size": 64, "learning_rate": 0.01}})
    res = train(cfg, small_dataset, progress=False)
    assert res.metrics["r2"] > 0.95
    assert res.history and res.metrics["n_params"] == res.model.n_params


def test_missing_val_split_is_a_clear_error(small_dataset):
    from neckid.datasets import Dataset
    frame = small_dataset.frame.copy()
    frame["split"] = "train"
    with pytest.raises(ConfigError, match="split 'val'"):
        train(_cfg(epochs=1), Dataset(frame, {}), progress=False)
