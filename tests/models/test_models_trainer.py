"""The trainer: every family learns the analytical IK, reproducibility, resume,
divergence, early stopping and the schedules."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from neckid.errors import ConfigError, InputError, NeckidError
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
    with pytest.raises(InputError, match=r"different config \(trainer.learning_rate: saved 0.01, now 0.5\)"):
        train(_cfg(epochs=4, learning_rate=0.5), small_dataset, progress=False,
              checkpoint_dir=ck, resume=True)
    # more epochs than the first run is a continuation, not another run
    res = train(_cfg(epochs=6), small_dataset, progress=False, checkpoint_dir=ck, resume=True)
    assert res.metrics["epochs_run"] == 6
    assert res.extra["resumed_from_epoch"] == 2


def test_resume_refuses_another_dataset_and_no_checkpoint(small_dataset, tmp_path):
    from neckid.datasets.schema import Dataset

    ck = tmp_path / "ck"
    with pytest.raises(InputError, match="no checkpoint"):
        train(_cfg(epochs=4), small_dataset, progress=False, checkpoint_dir=ck, resume=True)
    assert not ck.exists()
    train(_cfg(epochs=4), small_dataset, progress=False, checkpoint_dir=ck, stop_after=2)
    changed = Dataset(small_dataset.frame.copy(), dict(small_dataset.manifest, samples_sha256="0" * 64))
    assert changed.manifest_hash != small_dataset.manifest_hash
    with pytest.raises(InputError, match="another dataset"):
        train(_cfg(epochs=4), changed, progress=False, checkpoint_dir=ck, resume=True)


class _Interrupt:
    """Raises KeyboardInterrupt from the per-epoch callback at a given epoch."""

    def __init__(self, at: int) -> None:
        self.at = at

    def __call__(self, record) -> None:
        if record["epoch"] == self.at:
            raise KeyboardInterrupt


def _fit(cfg, dataset, **kw):
    """fit_tensors on a dataset as train() would run it (for the on_epoch hook)."""
    from neckid.models.features import encode_inputs, encode_outputs, fit_scaling
    from neckid.models.model_mlp import build_model
    from neckid.models.trainer import dataset_arrays, fit_tensors, resume_meta

    arr = dataset_arrays(cfg, dataset)
    m = cfg.model
    zx = encode_inputs(arr["x_train"], m.inputs, m.orientation_encoding)
    ty = encode_outputs(arr["y_train"], m.direction, m.orientation_encoding)
    (xm, xs), (ym, ys) = fit_scaling(zx), fit_scaling(ty)
    model = build_model(m, generator=torch.Generator().manual_seed(cfg.trainer.seed))
    rec = fit_tensors(model, torch.as_tensor((zx - xm) / xs), torch.as_tensor((ty - ym) / ys),
                      None, None, cfg.trainer, progress=False,
                      checkpoint_meta=resume_meta(cfg, dataset.manifest_hash), **kw)
    return model, rec


def test_keyboard_interrupt_writes_a_checkpoint_and_resume_continues(small_dataset, tmp_path):
    from neckid.models.checkpoint import load_checkpoint

    cfg = _cfg(epochs=9, batch_size=64, lr_schedule="cosine", checkpoint_every=100)
    full_model, full = _fit(cfg, small_dataset)
    ck = tmp_path / "ck"
    with pytest.raises(KeyboardInterrupt):
        _fit(cfg, small_dataset, checkpoint_dir=ck, on_epoch=_Interrupt(4))
    assert load_checkpoint(ck)["state"]["epoch"] == 4     # written on the interrupt, not periodically
    model, rec = _fit(cfg, small_dataset, checkpoint_dir=ck, resume=True)
    assert rec["resumed_from_epoch"] == 4
    assert [h["train_loss"] for h in rec["history"]] == [h["train_loss"] for h in full["history"]]
    for a, b in zip(full_model.state_dict().values(), model.state_dict().values()):
        assert torch.equal(a, b)


def test_ctrl_c_mid_epoch_finishes_the_epoch_then_checkpoints(small_dataset, tmp_path, monkeypatch):
    """A real SIGINT during a batch is held to the end of the epoch, so the checkpoint
    is an epoch boundary and the resumed run is bitwise the uninterrupted one."""
    import os
    import signal

    import neckid.models.trainer as trainer_mod
    from neckid.models.checkpoint import load_checkpoint

    if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        pytest.skip("SIGINT has a non-default handler in this process")
    cfg = _cfg(epochs=6, batch_size=64, checkpoint_every=100)
    full_model, full = _fit(cfg, small_dataset)
    real_step, calls = trainer_mod.train_step, []

    def step(*a, **kw):
        calls.append(1)
        if len(calls) == 7:             # inside epoch 2 (the train split is a few batches)
            os.kill(os.getpid(), signal.SIGINT)
        return real_step(*a, **kw)

    monkeypatch.setattr(trainer_mod, "train_step", step)
    ck = tmp_path / "ck"
    with pytest.raises(KeyboardInterrupt):
        _fit(cfg, small_dataset, checkpoint_dir=ck)
    monkeypatch.setattr(trainer_mod, "train_step", real_step)
    n_batches = math.ceil(len(small_dataset.subset("train")) / 64)
    epoch = load_checkpoint(ck)["state"]["epoch"]
    assert epoch == math.ceil(7 / n_batches) and len(calls) == epoch * n_batches
    model, rec = _fit(cfg, small_dataset, checkpoint_dir=ck, resume=True)
    assert rec["resumed_from_epoch"] == epoch
    for a, b in zip(full_model.state_dict().values(), model.state_dict().values()):
        assert torch.equal(a, b)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_schedules_are_torch_lr_schedulers():
    from torch.optim import lr_scheduler

    from neckid.models.trainer import make_scheduler

    opt = torch.optim.SGD([torch.nn.Parameter(torch.zeros(1))], lr=0.1)
    assert make_scheduler(opt, _cfg(lr_schedule="constant").trainer) is None
    assert isinstance(make_scheduler(opt, _cfg(lr_schedule="cosine").trainer), lr_scheduler.CosineAnnealingLR)
    assert isinstance(make_scheduler(opt, _cfg(lr_schedule="adaptive").trainer), lr_scheduler.ReduceLROnPlateau)


def test_checkpoints_by_default():
    from neckid.models.config_train import load_train_config
    from neckid.necks.presets import configs_dir

    assert _cfg().trainer.checkpoint_every > 0
    for path in sorted((configs_dir() / "train").glob("*.yaml")):
        cfg = load_train_config(path)
        if cfg.model.kind == "mlp" and cfg.backend == "torch":
            assert 0 < cfg.trainer.checkpoint_every <= cfg.trainer.epochs, path.name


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
