"""TrainConfig: YAML loading, validation naming key and value, round trip."""

from __future__ import annotations

import pytest
import yaml

from neckid.errors import ConfigError
from neckid.models.config_train import (
    ALLOWED,
    TrainConfig,
    load_train_config,
    train_config_from_dict,
)
from neckid.models.features import family_hidden_sizes

EXAMPLE = """
name: thesis-simple-mlp
description: "Table 5.1: hidden (5,5,5), logistic"
backend: torch
model:
  kind: mlp
  direction: inverse
  hidden: [5, 5, 5]
  activation: logistic
  inputs: [inclination_deg, orientation_deg]
  orientation_encoding: raw
trainer:
  optimizer: adam
  learning_rate: 0.001
  lr_schedule: constant
  momentum: 0.9
  weight_decay: 0.0001
  epochs: 200
  batch_size: 200
  early_stopping: {enabled: true, patience: 20, min_delta: 0.0}
  seed: 0
  deterministic: true
  device: auto
"""


def test_example_schema_loads(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text(EXAMPLE)
    cfg = load_train_config(p)
    assert isinstance(cfg, TrainConfig)
    assert cfg.model.hidden_sizes == (5, 5, 5)
    assert cfg.trainer.early_stopping.patience == 20
    assert cfg.trainer.batch_size == 200


def test_round_trip_through_to_dict():
    cfg = train_config_from_dict(yaml.safe_load(EXAMPLE))
    again = train_config_from_dict(yaml.safe_load(yaml.safe_dump(cfg.to_dict())))
    assert again == cfg
    fam = train_config_from_dict({"name": "f", "model": {"family": "constant", "depth": 10}})
    assert train_config_from_dict(fam.to_dict()) == fam
    assert fam.to_dict()["model"]["family"] == "constant"


@pytest.mark.parametrize("family,depth,expected", [
    ("symmetric", 10, (5, 10, 15, 20, 25, 25, 20, 15, 10, 5)),
    ("constant", 10, (25,) * 10),
    ("alternating", 10, (10, 20) * 5),
    ("symmetric", 5, (5, 10, 15, 10, 5)),
])
def test_families(family, depth, expected):
    assert family_hidden_sizes(family, depth) == expected


@pytest.mark.parametrize("depth", [10, 20, 30])
def test_family_depths_thesis(depth):
    sym = family_hidden_sizes("symmetric", depth)
    assert len(sym) == depth and sym == sym[::-1] and max(sym) == 5 * depth // 2
    assert all(b - a == 5 for a, b in zip(sym[: depth // 2 - 1], sym[1: depth // 2]))
    assert family_hidden_sizes("alternating", depth)[-2:] == (10, 20)


@pytest.mark.parametrize("patch,needle", [
    ({"backend": "keras"}, "backend"),
    ({"model": {"hidden": [5, 0]}}, "model.hidden"),
    ({"model": {"hidden": [5], "family": "constant", "depth": 3}}, "model.hidden"),
    ({"model": {"family": "pyramid", "depth": 3}}, "model.family"),
    ({"model": {"hidden": [5], "activation": "swish"}}, "model.activation"),
    ({"model": {"hidden": [5], "inputs": ["orientation_deg", "inclination_deg"]}}, "model.inputs"),
    ({"model": {"hidden": [5], "inputs": ["inclination_deg", "orientation_deg", "theta1_rad"]}},
     "theta1_rad"),
    ({"model": {"hidden": [5], "colour": "red"}}, "model.colour"),
    ({"trainer": {"learning_rate": -1}}, "trainer.learning_rate"),
    ({"trainer": {"epochs": 0}}, "trainer.epochs"),
    ({"trainer": {"batch_size": "huge"}}, "trainer.batch_size"),
    ({"trainer": {"early_stopping": {"patience": 0}}}, "trainer.early_stopping.patience"),
    ({"trainer": {"early_stopping": {"enable": True}}}, "trainer.early_stopping.enable"),
    ({"trainer": {"optimizer": "lbfgs"}}, "trainer.optimizer"),
    ({"data": {"pose_source": "dreamed"}}, "data.pose_source"),
    ({"backend": "sklearn", "model": {"hidden": [5], "activation": "elu"}}, "elu"),
    ({"extra_section": 1}, "extra_section"),
])
def test_bad_values_name_key_and_value(patch, needle):
    data = {"name": "x", "model": {"hidden": [5]}}
    data.update(patch)
    with pytest.raises(ConfigError, match=needle.replace(".", r"\.")):
        train_config_from_dict(data)


def test_file_errors_name_the_file(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        load_train_config(tmp_path / "missing.yaml")
    p = tmp_path / "bad.yaml"
    p.write_text("name: x\nmodel: {hidden: [5]}\ntrainer: {epochs: -3}\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml.*trainer\.epochs.*-3"):
        load_train_config(p)


def test_allowed_table_is_the_one_source():
    assert ALLOWED["model.activation"] == ("tanh", "elu", "logistic", "relu")
    assert set(ALLOWED["trainer.lr_schedule"]) == {"constant", "adaptive", "cosine"}


def test_overrides():
    cfg = train_config_from_dict(yaml.safe_load(EXAMPLE)).with_overrides(epochs=3, seed=7)
    assert (cfg.trainer.epochs, cfg.trainer.seed) == (3, 7)


def test_model_kinds_are_a_static_union():
    # no import of neckid.ik here: the hybrid kind is part of the schema itself
    from neckid.models.config_train import MODEL_KINDS, HybridModelConfig, ModelConfig

    assert MODEL_KINDS == ALLOWED["model.kind"] == ("mlp", "hybrid")
    h = train_config_from_dict({"name": "h", "model": {"kind": "hybrid"}})
    assert isinstance(h.model, HybridModelConfig) and h.model.residual.hidden == (32, 32)
    assert h.model.inputs == ("inclination_deg", "orientation_deg") and not h.model.payload_input
    assert isinstance(train_config_from_dict({"name": "m", "model": {"hidden": [3]}}).model, ModelConfig)
    assert train_config_from_dict(yaml.safe_load(yaml.safe_dump(h.to_dict()))) == h


@pytest.mark.parametrize("model, needle", [
    ({"kind": "hybrid", "hidden": [5]}, "model.hidden = [5]: unknown key"),
    ({"kind": "hybrid", "family": "constant", "depth": 10}, "model.family = 'constant': unknown key"),
    ({"kind": "hybrid", "activation": "tanh"}, "model.activation = 'tanh': unknown key"),
    ({"kind": "hybrid", "direction": "forward"}, "model.direction = 'forward': must be 'inverse'"),
    ({"kind": "hybrid", "residual": {"epochs": 0}}, "model.residual.epochs = 0"),
    ({"kind": "hybrid", "residual": {"seed": 1}}, "model.residual.seed = 1: unknown key"),
    ({"kind": "hybrid", "base": {"offsets": "all"}}, "model.base.offsets = 'all'"),
])
def test_hybrid_configs_carry_no_mlp_fields(model, needle):
    with pytest.raises(ConfigError) as exc:
        train_config_from_dict({"name": "h", "model": model})
    assert str(exc.value).startswith(needle), str(exc.value)


def test_hybrid_overrides_reach_the_residual():
    h = train_config_from_dict({"name": "h", "model": {"kind": "hybrid"}}).with_overrides(epochs=4, seed=9)
    assert (h.model.residual.epochs, h.trainer.seed) == (4, 9)
    with pytest.raises(ConfigError, match=r"trainer\.epochs = 0"):
        train_config_from_dict(yaml.safe_load(EXAMPLE)).with_overrides(epochs=0)
