"""Many runs as one stack: each network's result is the one it gets trained alone."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from neckid.errors import ConfigError
from neckid.models.config_train import train_config_from_dict
from neckid.models.model_mlp import StackedMLP, build_model
from neckid.models.trainer import stack_key, train, train_stacked


def _cfg(hidden, activation, **trainer):
    t = {"epochs": 3, "batch_size": 32, "learning_rate": 0.01, "weight_decay": 1e-3, "seed": 0}
    t.update(trainer)
    return train_config_from_dict({"name": f"{activation}{hidden}", "model": {
        "hidden": hidden, "activation": activation}, "trainer": t})


@pytest.mark.parametrize("trainer", [{}, {"optimizer": "sgd", "lr_schedule": "cosine", "learning_rate": 0.05}])
def test_stacked_equals_single_runs(small_dataset, trainer):
    configs = [_cfg([8, 4], "tanh", **trainer), _cfg([5, 7], "tanh", **trainer),
               _cfg([8, 8], "tanh", **trainer), _cfg([3, 3], "tanh", **trainer)]
    assert len({stack_key(c) for c in configs}) == 1
    stacked = train_stacked(configs, small_dataset, progress=False)
    # a stack of mixed activations (built directly) trains each network as alone too
    mixed = [_cfg([8, 4], "elu", **trainer), _cfg([5, 7], "tanh", **trainer),
             _cfg([3, 3], "relu", **trainer)]
    assert len({stack_key(c) for c in mixed}) == 3
    configs += mixed
    stacked += _train_mixed(mixed, small_dataset)
    for cfg, s in zip(configs, stacked):
        alone = train(cfg, small_dataset, progress=False)
        assert s.config is cfg and s.model.architecture["hidden"] == list(cfg.model.hidden_sizes)
        np.testing.assert_allclose([h["train_loss"] for h in s.history],
                                   [h["train_loss"] for h in alone.history], rtol=1e-10, atol=0)
        np.testing.assert_allclose([h["val_loss"] for h in s.history],
                                   [h["val_loss"] for h in alone.history], rtol=1e-10, atol=0)
        for a, b in zip(alone.model.state_dict().values(), s.model.state_dict().values()):
            np.testing.assert_allclose(b.numpy(), a.numpy(), rtol=0, atol=1e-10)
        assert s.metrics["mse"] == pytest.approx(alone.metrics["mse"], rel=1e-10)
        assert [h["lr"] for h in s.history] == [h["lr"] for h in alone.history]


def _train_mixed(configs, dataset):
    """train_stacked's path for networks the stack key keeps apart (activations)."""
    import neckid.models.trainer as tr

    real = tr.stack_key
    tr.stack_key = lambda c: "one"
    try:
        return tr.train_stacked(configs, dataset, progress=False)
    finally:
        tr.stack_key = real


def test_padded_units_stay_zero(small_dataset):
    cfgs = [_cfg([8, 4], "tanh", epochs=2), _cfg([3, 9], "elu", epochs=2)]
    nets = [build_model(c.model) for c in cfgs]
    stack = StackedMLP(nets)
    z = torch.randn(40, 2, dtype=torch.float64)
    opt = torch.optim.Adam(stack.parameters(), lr=0.1)
    for _ in range(5):
        opt.zero_grad()
        stack.forward_scaled(z).square().mean(dim=(1, 2)).sum().backward()
        opt.step()
    W0 = stack.weights[0]
    row_tanh = stack.order.index(0)       # widths 8, 4 padded to 8, 9
    assert torch.all(stack.weights[1][row_tanh, :, 4:] == 0)
    assert torch.all(W0[stack.order.index(1), :, 3:] == 0)
    assert torch.all(stack.weights[1][stack.order.index(1), 3:, :] == 0)


def test_what_does_not_stack():
    assert stack_key(_cfg([4], "tanh", early_stopping={"enabled": True})) is None
    assert stack_key(_cfg([4], "tanh", lr_schedule="adaptive")) is None
    assert stack_key(_cfg([4, 4], "tanh")) != stack_key(_cfg([4], "tanh"))        # depth
    assert stack_key(_cfg([4], "logistic")) != stack_key(_cfg([5], "logistic"))   # no padding
    assert stack_key(_cfg([4], "tanh")) == stack_key(_cfg([7], "tanh"))
    assert stack_key(_cfg([4], "tanh")) != stack_key(_cfg([4], "elu"))
    with pytest.raises(ConfigError, match="logistic"):
        StackedMLP([build_model(_cfg([4], "logistic").model), build_model(_cfg([5], "tanh").model)])
    with pytest.raises(ConfigError, match="stack key"):
        train_stacked([_cfg([4], "tanh"), _cfg([4], "tanh", seed=1)], None)
