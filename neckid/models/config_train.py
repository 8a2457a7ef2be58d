"""The training configuration: one frozen, validated dataclass per YAML file.

A training run is described entirely by a :class:`TrainConfig` (thesis Chapter 5:
Table 5.1 simple MLP, Section 5.4.2 families, Tables 5.3/5.4 grid settings); its
resolved form (:meth:`TrainConfig.to_dict`) is written next to every run's
outputs, so a run can be repeated from that file alone. A grid search is a list
of configs.

The allowed values of every key live in one table, :data:`ALLOWED`; every error
is a :class:`~neckid.errors.ConfigError` naming the key and the value.

YAML schema (every key except ``name`` and ``model`` has a default)::

    name: thesis-simple-mlp
    description: "Table 5.1: hidden (5,5,5), logistic"
    backend: torch            # torch | sklearn (MLPRegressor, the thesis's own tool)
    model:
      kind: mlp               # mlp (other kinds register themselves)
      direction: inverse      # inverse | forward
      hidden: [5, 5, 5]       # or: family: constant, depth: 10
      activation: logistic    # tanh | elu | logistic | relu
      inputs: [inclination_deg, orientation_deg]   # optionally payload_kg
      orientation_encoding: raw                    # raw | sincos
    trainer:
      optimizer: adam         # adam | sgd
      learning_rate: 0.001
      lr_schedule: constant   # constant | adaptive | cosine
      momentum: 0.9
      weight_decay: 0.0001    # L2, as sklearn's alpha
      epochs: 200
      batch_size: 200         # or "full" (one step per epoch)
      early_stopping: {enabled: true, patience: 20, min_delta: 0.0}
      seed: 0
      deterministic: true
      device: auto            # auto | cpu | cuda
    data:
      pose_source: measured   # measured (IMU) | commanded
      motor_source: measured  # measured (encoders) | commanded
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping


from neckid.configio import load_yaml_config
from neckid.errors import ConfigError

__all__ = [
    "ALLOWED",
    "FAMILIES",
    "INVERSE_INPUTS",
    "FORWARD_INPUTS",
    "EarlyStoppingConfig",
    "ModelConfig",
    "TrainerConfig",
    "DataConfig",
    "TrainConfig",
    "register_config_kind",
    "train_config_from_dict",
    "load_train_config",
]

#: Architecture families of thesis Section 5.4.2 (reference section 8).
FAMILIES = ("symmetric", "constant", "alternating")
#: Allowed inputs per direction (the first two/three are required, payload optional).
INVERSE_INPUTS = ("inclination_deg", "orientation_deg", "payload_kg")
FORWARD_INPUTS = ("theta1_rad", "theta2_rad", "theta3_rad", "payload_kg")

#: The one table of allowed values (scikit-learn's ``_parameter_constraints`` habit).
ALLOWED: dict[str, tuple[Any, ...]] = {
    "backend": ("torch", "sklearn"),
    "model.kind": ("mlp",),
    "model.direction": ("inverse", "forward"),
    "model.family": FAMILIES,
    "model.activation": ("tanh", "elu", "logistic", "relu"),
    "model.orientation_encoding": ("raw", "sincos"),
    "trainer.optimizer": ("adam", "sgd"),
    "trainer.lr_schedule": ("constant", "adaptive", "cosine"),
    "trainer.device": ("auto", "cpu", "cuda"),
    "trainer.dtype": ("float64", "float32"),
    "data.pose_source": ("measured", "commanded"),
    "data.motor_source": ("measured", "commanded"),
}

#: Extra model keys accepted for kinds registered by other modules (kind -> keys).
_KIND_EXTRA_KEYS: dict[str, tuple[str, ...]] = {"mlp": ()}


def register_config_kind(kind: str, extra_keys: tuple[str, ...] = ()) -> None:
    """Allow ``model.kind: KIND`` with extra model keys (kept in ``ModelConfig.extra``)."""
    _KIND_EXTRA_KEYS[kind] = tuple(extra_keys)
    if kind not in ALLOWED["model.kind"]:
        ALLOWED["model.kind"] = ALLOWED["model.kind"] + (kind,)


# -- small validators ------------------------------------------------------------------------
def _choice(key: str, value: Any) -> str:
    if value not in ALLOWED[key]:
        allowed = ", ".join(map(str, ALLOWED[key]))
        raise ConfigError(f"{key}: expected one of {allowed}; got {value!r}")
    return value


def _int(key: str, value: Any, lo: int, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{key}: expected an integer, got {value!r}")
    if value < lo or (hi is not None and value > hi):
        limit = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ConfigError(f"{key}: must be {limit}, got {value!r}")
    return value


def _float(key: str, value: Any, lo: float, lo_open: bool = False,
           hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key}: expected a number, got {value!r}")
    v = float(value)
    bad = (not math.isfinite(v) or (v <= lo if lo_open else v < lo)
           or (hi is not None and v > hi))
    if bad:
        op = ">" if lo_open else ">="
        limit = f"{op} {lo}" + ("" if hi is None else f" and <= {hi}")
        raise ConfigError(f"{key}: must be a finite number {limit}, got {value!r}")
    return v


def _bool(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ConfigError(f"{key}: expected true or false, got {value!r}")
    return value


def _mapping(key: str, value: Any) -> Mapping[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(f"{key}: expected a mapping, got {value!r}")
    return value


def _check_keys(prefix: str, data: Mapping[str, Any], known: set[str]) -> None:
    for k in data:
        if k not in known:
            raise ConfigError(
                f"{prefix}{k}: unknown key (known: {', '.join(sorted(known))})")


# -- the sections ----------------------------------------------------------------------------
@dataclass(frozen=True)
class EarlyStoppingConfig:
    """Stop when the grouped validation loss has not improved by ``min_delta`` for
    ``patience`` epochs; the best weights are restored."""

    enabled: bool = False
    patience: int = 20
    min_delta: float = 0.0

    def __post_init__(self) -> None:
        _bool("trainer.early_stopping.enabled", self.enabled)
        _int("trainer.early_stopping.patience", self.patience, 1)
        _float("trainer.early_stopping.min_delta", self.min_delta, 0.0)


@dataclass(frozen=True)
class ModelConfig:
    """The network: direction, architecture (explicit ``hidden`` or ``family`` +
    ``depth``), activation, inputs and the orientation encoding.

    ``orientation_encoding: raw`` feeds orientation in degrees as the thesis did
    (Section 5.3.2); ``sincos`` feeds sin and cos of it, so 0 and 360 deg coincide
    (reference section 7: "an encoding that respects that is allowed and expected").
    """

    kind: str = "mlp"
    direction: str = "inverse"
    hidden: tuple[int, ...] | None = None
    family: str | None = None
    depth: int | None = None
    activation: str = "tanh"
    inputs: tuple[str, ...] | None = None
    orientation_encoding: str = "raw"
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _choice("model.kind", self.kind)
        _choice("model.direction", self.direction)
        _choice("model.activation", self.activation)
        _choice("model.orientation_encoding", self.orientation_encoding)
        if self.hidden is not None:
            if self.family is not None or self.depth is not None:
                raise ConfigError(
                    f"model.hidden={list(self.hidden)!r}: give either hidden or family + depth, "
                    f"not both (family={self.family!r}, depth={self.depth!r})")
            if not isinstance(self.hidden, (tuple, list)) or not self.hidden:
                raise ConfigError(f"model.hidden: expected a non-empty list of sizes, got {self.hidden!r}")
            hidden = tuple(_int("model.hidden", h, 1, 4096) for h in self.hidden)
            if len(hidden) > 100:
                raise ConfigError(f"model.hidden: at most 100 layers, got {len(hidden)}")
            object.__setattr__(self, "hidden", hidden)
        elif self.family is not None or self.depth is not None:
            if self.family is None or self.depth is None:
                raise ConfigError(
                    f"model: family and depth go together (family={self.family!r}, depth={self.depth!r})")
            _choice("model.family", self.family)
            _int("model.depth", self.depth, 1, 100)
        elif self.kind == "mlp":
            raise ConfigError("model: give hidden (e.g. [5, 5, 5]) or family + depth")
        allowed_inputs = INVERSE_INPUTS if self.direction == "inverse" else FORWARD_INPUTS
        inputs = tuple(self.inputs) if self.inputs is not None else allowed_inputs[:-1]
        for name in inputs:
            if name not in allowed_inputs:
                raise ConfigError(
                    f"model.inputs: {name!r} is not an input of a {self.direction} model "
                    f"(allowed: {', '.join(allowed_inputs)})")
        if len(set(inputs)) != len(inputs):
            raise ConfigError(f"model.inputs: repeated names in {list(inputs)!r}")
        required = allowed_inputs[:-1]
        if tuple(n for n in inputs if n != "payload_kg") != required:
            raise ConfigError(
                f"model.inputs={list(inputs)!r}: a {self.direction} model takes "
                f"{list(required)} in this order, optionally followed by payload_kg")
        if "payload_kg" in inputs and inputs[-1] != "payload_kg":
            raise ConfigError(f"model.inputs={list(inputs)!r}: payload_kg goes last")
        object.__setattr__(self, "inputs", inputs)
        extra_keys = _KIND_EXTRA_KEYS.get(self.kind, ())
        for k in self.extra:
            if k not in extra_keys:
                raise ConfigError(f"model.{k}: unknown key for kind {self.kind!r}")
        object.__setattr__(self, "extra", dict(self.extra))

    @property
    def hidden_sizes(self) -> tuple[int, ...]:
        """The hidden layer sizes, from ``hidden`` or from ``family`` and ``depth``."""
        if self.hidden is not None:
            return self.hidden
        from neckid.models.features import family_hidden_sizes

        return family_hidden_sizes(self.family, self.depth)  # type: ignore[arg-type]

    @property
    def payload_input(self) -> bool:
        return "payload_kg" in (self.inputs or ())


@dataclass(frozen=True)
class TrainerConfig:
    """Optimiser and schedule (torch backend; the sklearn backend maps them onto
    ``MLPRegressor``).

    ``weight_decay`` is scikit-learn's ``alpha``: an L2 term on the weights (not
    the biases) of ``alpha / n_batch * sum(W**2)`` added to the batch MSE (sklearn
    adds half of that to half the MSE: the same gradient direction and optimum).
    ``lr_schedule: adaptive`` is sklearn's: divide the rate by ``1 / lr_factor``
    (5) when the training loss has not improved by ``lr_min_delta`` for
    ``lr_patience`` epochs, down to ``min_lr``. ``batch_size: full`` is one step
    per epoch. ``num_threads: 0`` picks the torch thread count from the problem
    size (1 for small nets, where threads cost more than they give).
    ``checkpoint_every`` (epochs, 0 = never; default 10) applies when a checkpoint folder is given.
    """

    optimizer: str = "adam"
    learning_rate: float = 0.001
    lr_schedule: str = "constant"
    momentum: float = 0.9
    weight_decay: float = 0.0001
    epochs: int = 200
    batch_size: int | str = 200
    early_stopping: EarlyStoppingConfig = field(default_factory=EarlyStoppingConfig)
    seed: int = 0
    deterministic: bool = True
    device: str = "auto"
    dtype: str = "float64"
    num_threads: int = 0
    lr_factor: float = 0.2
    lr_patience: int = 10
    lr_min_delta: float = 1e-4
    min_lr: float = 1e-6
    checkpoint_every: int = 10

    def __post_init__(self) -> None:
        _choice("trainer.optimizer", self.optimizer)
        _choice("trainer.lr_schedule", self.lr_schedule)
        _choice("trainer.device", self.device)
        _choice("trainer.dtype", self.dtype)
        _float("trainer.learning_rate", self.learning_rate, 0.0, lo_open=True, hi=10.0)
        _float("trainer.momentum", self.momentum, 0.0, hi=0.999)
        _float("trainer.weight_decay", self.weight_decay, 0.0)
        _int("trainer.epochs", self.epochs, 1, 10_000_000)
        if self.batch_size != "full":
            _int("trainer.batch_size", self.batch_size, 1)
        _int("trainer.seed", self.seed, 0, 2**63 - 1)
        _bool("trainer.deterministic", self.deterministic)
        _int("trainer.num_threads", self.num_threads, 0, 1024)
        _float("trainer.lr_factor", self.lr_factor, 0.0, lo_open=True, hi=1.0)
        _int("trainer.lr_patience", self.lr_patience, 1)
        _float("trainer.lr_min_delta", self.lr_min_delta, 0.0)
        _float("trainer.min_lr", self.min_lr, 0.0)
        _int("trainer.checkpoint_every", self.checkpoint_every, 0)
        if not isinstance(self.early_stopping, EarlyStoppingConfig):
            raise ConfigError(f"trainer.early_stopping: expected a mapping, got {self.early_stopping!r}")


@dataclass(frozen=True)
class DataConfig:
    """Which dataset columns feed the model: the measured pose (IMU) and motor angles
    (encoders), as the thesis trained (Section 5.3.2), or the commanded ones."""

    pose_source: str = "measured"
    motor_source: str = "measured"

    def __post_init__(self) -> None:
        _choice("data.pose_source", self.pose_source)
        _choice("data.motor_source", self.motor_source)


@dataclass(frozen=True)
class TrainConfig:
    """One training run: name, backend and the model, trainer and data sections."""

    name: str
    model: ModelConfig
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    data: DataConfig = field(default_factory=DataConfig)
    description: str = ""
    backend: str = "torch"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise ConfigError(f"name: expected a non-empty string, got {self.name!r}")
        if not isinstance(self.description, str):
            raise ConfigError(f"description: expected a string, got {self.description!r}")
        _choice("backend", self.backend)
        if self.backend == "sklearn":
            if self.model.activation == "elu":
                raise ConfigError("model.activation: 'elu' is not available with backend: sklearn "
                                  "(MLPRegressor has identity, logistic, tanh, relu)")
            if self.trainer.lr_schedule == "cosine":
                raise ConfigError("trainer.lr_schedule: 'cosine' is not available with backend: sklearn")
            if self.model.kind != "mlp":
                raise ConfigError(f"backend: sklearn trains kind mlp only, got model.kind={self.model.kind!r}")

    def to_dict(self) -> dict[str, Any]:
        """The resolved config, plain JSON/YAML types; ``train_config_from_dict`` inverts it."""
        d = dataclasses.asdict(self)
        mc = self.model
        m: dict[str, Any] = {"kind": mc.kind, "direction": mc.direction}
        if mc.hidden is not None:
            m["hidden"] = list(mc.hidden)
        if mc.family is not None:
            m["family"], m["depth"] = mc.family, mc.depth
        m.update(activation=mc.activation, inputs=list(mc.inputs or ()),
                 orientation_encoding=mc.orientation_encoding)
        m.update(mc.extra)
        d["model"] = m
        return d

    def replace(self, **changes: Any) -> "TrainConfig":
        """A copy with top-level fields replaced, e.g. ``cfg.replace(trainer=...)``."""
        return dataclasses.replace(self, **changes)

    def with_overrides(self, epochs: int | None = None, seed: int | None = None) -> "TrainConfig":
        """A copy with ``trainer.epochs`` and/or ``trainer.seed`` replaced (CLI overrides)."""
        t = self.trainer
        if epochs is not None:
            t = dataclasses.replace(t, epochs=epochs)
        if seed is not None:
            t = dataclasses.replace(t, seed=seed)
        return dataclasses.replace(self, trainer=t)


def _section(cls: type, prefix: str, data: Mapping[str, Any], **fixed: Any) -> Any:
    known = {f.name for f in fields(cls)} - set(fixed) - {"extra"}
    kwargs = dict(fixed)
    for k, v in data.items():
        if k in known:
            kwargs[k] = v
    try:
        return cls(**kwargs)
    except TypeError as exc:  # pragma: no cover - guarded by _check_keys
        raise ConfigError(f"{prefix}: {exc}") from None


def train_config_from_dict(data: Mapping[str, Any]) -> TrainConfig:
    """Build a validated :class:`TrainConfig` from a mapping (a parsed YAML file)."""
    data = _mapping("config", data)
    _check_keys("", data, {"name", "description", "backend", "model", "trainer", "data"})
    if "model" not in data:
        raise ConfigError("model: missing section")
    model = dict(_mapping("model", data["model"]))
    kind = model.get("kind", "mlp")
    _choice("model.kind", kind)
    model_known = {f.name for f in fields(ModelConfig)} - {"extra"}
    _check_keys("model.", model, model_known | set(_KIND_EXTRA_KEYS.get(kind, ())))
    extra = {k: model.pop(k) for k in list(model) if k not in model_known}
    for key in ("hidden", "inputs"):
        if key in model and model[key] is not None:
            if not isinstance(model[key], (list, tuple)):
                raise ConfigError(f"model.{key}: expected a list, got {model[key]!r}")
            model[key] = tuple(model[key])
    model_cfg = ModelConfig(**model, extra=extra)

    trainer = dict(_mapping("trainer", data.get("trainer")))
    _check_keys("trainer.", trainer, {f.name for f in fields(TrainerConfig)})
    es = _mapping("trainer.early_stopping", trainer.pop("early_stopping", None))
    _check_keys("trainer.early_stopping.", es, {f.name for f in fields(EarlyStoppingConfig)})
    trainer_cfg = TrainerConfig(**trainer, early_stopping=EarlyStoppingConfig(**es))

    dcfg = _mapping("data", data.get("data"))
    _check_keys("data.", dcfg, {f.name for f in fields(DataConfig)})
    return TrainConfig(
        name=data.get("name"),  # type: ignore[arg-type]
        description=data.get("description", "") or "",
        backend=data.get("backend", "torch"),
        model=model_cfg,
        trainer=trainer_cfg,
        data=DataConfig(**dcfg),
    )


def load_train_config(path: str | Path) -> TrainConfig:
    """Load and validate a training config YAML; errors name the file, key and value."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config {path}: no such file")
    return load_yaml_config(path, train_config_from_dict)
