"""The warm start of :func:`neckid.models.trainer.train` (``init_state``): fine-tuning.

Properties checked: before any step the network is exactly the given one (its
weights and its scaling); the first epoch's full-batch loss is the given
network's loss on the new data (the loop starts from it); training moves the
weights from there; a pretrained start beats a fresh one on related data; a
wrong architecture or backend is refused.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from models_helpers import make_dataset, quick_config

from neckid.errors import ConfigError
from neckid.models.trainer import predict_numpy, train

MODEL = {"hidden": [12, 12], "activation": "tanh",
         "inputs": ["inclination_deg", "orientation_deg", "payload_kg"],
         "orientation_encoding": "tilt"}


@pytest.fixture(scope="module")
def pretrained():
    # "Virtual" data: the analytical model of one neck over two payloads.
    ds = make_dataset(inclinations=range(5, 40, 10), orientation_step=30, payloads=(0.0, 0.5))
    return train(quick_config(MODEL, epochs=40), ds, progress=False), ds


@pytest.fixture(scope="module")
def real():
    # "Real" data: a differently scaled neck, another pose grid and a third payload.
    return make_dataset("spring", inclinations=range(10, 30, 5), orientation_step=45,
                        payloads=(0.2,), noise_deg=0.2, seed=3)


def test_warm_start_is_the_given_network_before_any_step(pretrained, real):
    res0, _ = pretrained
    res = train(quick_config(MODEL, epochs=10, seed=7), real, progress=False, init_state=res0,
                stop_after=0)
    for k, v in res0.model.state_dict().items():
        assert torch.equal(res.model.state_dict()[k], v), k
    x = real.frame[["inclination_deg", "orientation_deg", "payload_kg"]].to_numpy()
    np.testing.assert_array_equal(predict_numpy(res.model, x), predict_numpy(res0.model, x))
    assert res.extra["init_state"] == "warm start"


def test_warm_start_trains_from_the_given_weights(pretrained, real):
    res0, _ = pretrained
    res = train(quick_config(MODEL, epochs=1), real, progress=False, init_state=res0)
    # Full batch: epoch 1's loss is the loss *before* its one step, so it is the
    # given network's MSE on the new data in the given network's scaling.
    sc = res0.model.scaling()
    tr = real.subset("train")
    x = tr[["inclination_deg", "orientation_deg", "payload_kg"]].to_numpy()
    y = tr[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()
    t = (y - np.array(sc["y_mean"])) / np.array(sc["y_scale"])
    p = (predict_numpy(res0.model, x) - np.array(sc["y_mean"])) / np.array(sc["y_scale"])
    assert res.history[0]["train_loss"] == pytest.approx(float(np.mean((p - t) ** 2)), rel=1e-9)
    # One step moved the weights, by a little (a step of Adam, lr 0.01).
    w0 = res0.model.layers[0].weight.detach()
    w1 = res.model.layers[0].weight.detach()
    assert not torch.equal(w0, w1)
    assert float((w1 - w0).abs().max()) < 0.05
    # A fresh run starts elsewhere: its first loss differs.
    fresh = train(quick_config(MODEL, epochs=1), real, progress=False)
    assert fresh.history[0]["train_loss"] != pytest.approx(res.history[0]["train_loss"], rel=1e-3)


def test_pretrained_start_helps_on_related_data(pretrained):
    res0, _ = pretrained
    # Same neck, a payload between the pretraining ones, a few poses only.
    few = make_dataset(inclinations=(10, 25), orientation_step=60, payloads=(0.25,), seed=1)
    warm = train(quick_config(MODEL, epochs=15), few, progress=False, init_state=res0)
    cold = train(quick_config(MODEL, epochs=15), few, progress=False)
    full = make_dataset(inclinations=range(5, 40, 5), orientation_step=20, payloads=(0.25,))
    x = full.frame[["inclination_deg", "orientation_deg", "payload_kg"]].to_numpy()
    y = full.frame[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()
    err = {k: float(np.sqrt(np.mean((predict_numpy(r.model, x) - y) ** 2)))
           for k, r in (("warm", warm), ("cold", cold))}
    assert err["warm"] < err["cold"], err
    # The training domain spans both runs' data.
    assert warm.extra["training_range"]["payload_kg"] == [0.0, 0.5]


def test_warm_start_refuses_another_architecture_or_backend(pretrained, real):
    res0, _ = pretrained
    with pytest.raises(ConfigError, match="hidden"):
        train(quick_config({**MODEL, "hidden": [12, 8]}, epochs=1), real, progress=False,
              init_state=res0)
    with pytest.raises(ConfigError, match="shape"):
        train(quick_config({**MODEL, "hidden": [12, 8]}, epochs=1), real, progress=False,
              init_state=res0.model.state_dict())
    with pytest.raises(ConfigError, match="state_dict"):
        train(quick_config(MODEL, epochs=1), real, progress=False, init_state=[1, 2])
