"""Many runs as one stack: each network's result is the one it gets trained alone."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from neckid.errors import ConfigError
from neckid.models.config_train import train_config_from_dict
from neckid.models.model_mlp import StackedMLP, build_model
from neckid.models.trainer import plan_stacks, stack_cost, stack_key, train, train_stacked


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
    # a stack of mixed activations trains each network as alone too
    mixed = [_cfg([8, 4], "elu", **trainer), _cfg([5, 7], "tanh", **trainer),
             _cfg([3, 3], "relu", **trainer)]
    assert len({stack_key(c) for c in mixed}) == 1
    configs += mixed
    stacked += train_stacked(mixed, small_dataset, progress=False)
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
    assert stack_key(_cfg([4], "tanh")) == stack_key(_cfg([5], "elu"))   # activations mix
    with pytest.raises(ConfigError, match="logistic"):
        StackedMLP([build_model(_cfg([4], "logistic").model), build_model(_cfg([5], "tanh").model)])
    with pytest.raises(ConfigError, match="stack key"):
        train_stacked([_cfg([4], "tanh"), _cfg([4], "tanh", seed=1)], None)


def test_hand_written_gradient_is_autograds():
    """StackedMLP.loss_and_grad against autograd on the same loss (the oracle)."""
    cfgs = [_cfg([6, 4], "tanh"), _cfg([3, 5], "elu"), _cfg([6, 5], "relu"), _cfg([2, 2], "tanh")]
    stack = StackedMLP([build_model(c.model) for c in cfgs])
    g = torch.Generator().manual_seed(0)
    z = torch.randn(30, 2, dtype=torch.float64, generator=g)
    t = torch.randn(30, 3, dtype=torch.float64, generator=g)
    wd = 0.01
    mse = stack.loss_and_grad(z, t, wd)
    hand = stack.flat.grad.clone()
    stack.flat.grad = None
    pred = stack.forward_scaled(z)
    ref = (pred - t).square().mean(dim=(1, 2))
    (ref + wd / 30 * sum(w.square().sum(dim=(1, 2)) for w in stack.weights)).sum().backward()
    np.testing.assert_allclose(mse.numpy(), ref.detach().numpy(), rtol=1e-13)
    np.testing.assert_allclose(hand.numpy(), stack.flat.grad.numpy(), rtol=1e-11, atol=1e-14)
    assert np.abs(hand.numpy()).max() > 1e-3          # not a zero gradient
    np.testing.assert_array_equal(stack.predict_scaled(z).numpy(), pred.detach().numpy())


def test_plan_stacks_shares_equal_widths_and_keeps_wide_nets_apart():
    fam = [train_config_from_dict({"name": f"{f}-{a}", "model": {"family": f, "depth": 30, "activation": a},
                                   "trainer": {"epochs": 1}})
           for f in ("symmetric", "constant", "alternating") for a in ("tanh", "elu")]
    plan = plan_stacks(fam, rows=200)
    assert sorted(i for p in plan for i in p) == list(range(6))      # a partition
    assert [0, 1] in plan                          # the two symmetric nets (up to 75 wide) together
    assert all(not ({0, 1} & set(p)) for p in plan if p != [0, 1])   # and no narrow net padded to them
    whole = stack_cost(fam, 200)
    assert sum(stack_cost([fam[i] for i in p], 200) for p in plan) < whole
    # equal widths always share; one network costs less than two
    assert plan_stacks(fam[2:4], rows=200) == [[0, 1]]
    assert stack_cost(fam[2:3], 200) < stack_cost(fam[2:4], 200) < 2 * stack_cost(fam[2:3], 200)
    with pytest.raises(ConfigError, match="stack key"):
        plan_stacks([fam[0], _cfg([4], "tanh")], rows=200)
