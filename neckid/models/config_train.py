"""The training configuration: one typed schema per model kind, one YAML file per run.

A training run is described entirely by a :class:`TrainConfig` (thesis Chapter 5:
Table 5.1 simple MLP, Section 5.4.2 families, Tables 5.3/5.4 grid settings); its
resolved form (:meth:`TrainConfig.to_dict`) is written next to every run's
outputs, so a run can be repeated from that file alone. A grid search is a list
of configs.

``model`` is a union discriminated by ``model.kind``, declared here statically:
``mlp`` (:class:`ModelConfig`) and ``hybrid`` (:class:`HybridModelConfig`, the
calibrated constant-curvature model plus a residual MLP), so a config is valid
or not whatever was imported before it. A hybrid model has no MLP-only keys
(``hidden``, ``family``, ``depth``, ``activation``): its network is
``model.residual``. The allowed values live in the schema's ``Literal`` types;
:data:`ALLOWED` lists them. Every error is a one-line
:class:`~neckid.errors.ConfigError` naming the file, the key path, the value and
the rule (:mod:`neckid.configio`).

YAML schema (every key except ``name`` and ``model`` has a default)::

    name: thesis-simple-mlp
    description: "Table 5.1: hidden (5,5,5), logistic"
    backend: torch            # torch | sklearn (MLPRegressor, the thesis's own tool)
    model:
      kind: mlp               # mlp | hybrid (see configs/train/neckid-hybrid.yaml)
      direction: inverse      # inverse | forward
      hidden: [5, 5, 5]       # or: family: constant, depth: 10
      activation: logistic    # tanh | elu | logistic | relu
      inputs: [inclination_deg, orientation_deg]   # optionally payload_kg
      orientation_encoding: raw                    # raw | sincos | tilt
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
    ensemble:                 # optional: a seed ensemble (neckid/ik/ensemble.py)
      seeds: []               # e.g. [0, 1, 2]: one member per seed; [] one model
      spread_quantile: 0.99   # the spread threshold is spread_factor x this quantile
      spread_factor: 2.0      #   of the members' spread over the training poses

A hybrid's model section (its trainer section sets only ``seed``)::

    model:
      kind: hybrid
      base: {offsets: common}  # none | common | per-motor
      residual: {hidden: [32, 32], activation: tanh, orientation_encoding: sincos,
                 payload_input: false, weight_decay: 0.001, learning_rate: 0.003,
                 epochs: 300, batch_size: 256, patience: 30, val_fraction: 0.2}

``--epochs``, ``--seed`` and ``--seeds`` of ``neckid train`` are the fields marked
overridable here (:func:`neckid.configio.overridable`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import field
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union, get_args

from pydantic import Discriminator, Field, Tag, model_validator

from neckid.configio import (
    Bool,
    apply_overrides,
    FieldError,
    Float,
    NonNegFloat,
    PosInt,
    Str,
    load_yaml_config,
    overridable,
    schema,
    validate_config,
)
from neckid.errors import ConfigError
from neckid.ik.ensemble import SPREAD_FACTOR, SPREAD_QUANTILE

__all__ = [
    "ALLOWED",
    "FAMILIES",
    "INVERSE_INPUTS",
    "FORWARD_INPUTS",
    "MODEL_KINDS",
    "EarlyStoppingConfig",
    "ModelConfig",
    "HybridBaseConfig",
    "HybridResidualConfig",
    "HybridModelConfig",
    "TrainerConfig",
    "DataConfig",
    "EnsembleConfig",
    "TrainConfig",
    "train_config_from_dict",
    "load_train_config",
]

#: Architecture families of thesis Section 5.4.2 (Figures 5.7 to 5.9).
FAMILIES = ("symmetric", "constant", "alternating")
#: Allowed inputs per direction (the first two/three are required, payload optional).
INVERSE_INPUTS = ("inclination_deg", "orientation_deg", "payload_kg")
FORWARD_INPUTS = ("theta1_rad", "theta2_rad", "theta3_rad", "payload_kg")

Activation = Literal["tanh", "elu", "logistic", "relu"]
#: Orientation encodings (raw degrees as the thesis, Section 5.3.2; sin/cos; the
#: tilt vector (alpha cos beta, alpha sin beta), continuous at zero inclination).
Encoding = Literal["raw", "sincos", "tilt"]
Family = Literal["symmetric", "constant", "alternating"]
LayerSize = Annotated[int, Field(strict=True, ge=1, le=4096)]
Hidden = Annotated[tuple[LayerSize, ...], Field(min_length=1, max_length=100)]
Depth = Annotated[int, Field(strict=True, ge=1, le=100)]


# -- the model kinds --------------------------------------------------------------------------
@schema
class ModelConfig:
    """``model.kind: mlp``: the network: direction, architecture (explicit ``hidden``
    or ``family`` + ``depth``), activation, inputs and the orientation encoding.

    ``orientation_encoding: raw`` feeds orientation in degrees as the thesis did
    (Section 5.3.2); ``sincos`` feeds sin and cos of it, so 0 and 360 deg coincide;
    ``tilt`` feeds (alpha cos beta, alpha sin beta), continuous at alpha = 0.
    ``inputs`` defaults to the direction's required inputs.
    """

    kind: Literal["mlp"] = "mlp"
    direction: Literal["inverse", "forward"] = "inverse"
    hidden: Optional[Hidden] = None
    family: Optional[Family] = None
    depth: Optional[Depth] = None
    activation: Activation = "tanh"
    inputs: Optional[tuple[Str, ...]] = None
    orientation_encoding: Encoding = "raw"

    @model_validator(mode="after")
    def _architecture_and_inputs(self) -> "ModelConfig":
        if self.hidden is not None:
            if self.family is not None or self.depth is not None:
                raise FieldError("hidden", list(self.hidden),
                                 f"give either hidden or family + depth, not both "
                                 f"(family={self.family!r}, depth={self.depth!r})")
        elif self.family is None and self.depth is None:
            raise FieldError("hidden", None, "give hidden (e.g. [5, 5, 5]) or family + depth")
        elif self.family is None or self.depth is None:
            missing = "family" if self.family is None else "depth"
            raise FieldError(missing, None, "family and depth go together")
        allowed = INVERSE_INPUTS if self.direction == "inverse" else FORWARD_INPUTS
        inputs = tuple(self.inputs) if self.inputs is not None else allowed[:-1]
        for name in inputs:
            if name not in allowed:
                raise FieldError("inputs", list(inputs),
                                 f"{name!r} is not an input of direction {self.direction} "
                                 f"(allowed: {', '.join(allowed)})")
        required = allowed[:-1]
        if inputs not in (required, required + ("payload_kg",)):
            raise FieldError("inputs", list(inputs),
                             f"a model of direction {self.direction} takes {', '.join(required)} in this "
                             "order, optionally followed by payload_kg")
        object.__setattr__(self, "inputs", inputs)
        return self

    @property
    def hidden_sizes(self) -> tuple[int, ...]:
        """The hidden layer sizes, from ``hidden`` or from ``family`` and ``depth``."""
        if self.hidden is not None:
            return self.hidden
        from neckid.models.features import family_hidden_sizes

        return family_hidden_sizes(self.family, self.depth)  # type: ignore[arg-type]

    @property
    def payload_input(self) -> bool:
        """True when the network takes the payload (kg) as its last input."""
        return "payload_kg" in (self.inputs or ())

    def to_dict(self) -> dict[str, Any]:
        m: dict[str, Any] = {"kind": self.kind, "direction": self.direction}
        if self.hidden is not None:
            m["hidden"] = list(self.hidden)
        else:
            m["family"], m["depth"] = self.family, self.depth
        m.update(activation=self.activation, inputs=list(self.inputs or ()),
                 orientation_encoding=self.orientation_encoding)
        return m


@schema
class HybridBaseConfig:
    """The analytical part of a hybrid: which motor offsets the calibration fits
    (``none``, one ``common`` offset, or one ``per-motor``)."""

    offsets: Literal["none", "common", "per-motor"] = "common"


@schema
class HybridResidualConfig:
    """The residual MLP of a hybrid and its training (Adam, L2 ``weight_decay``,
    early stopping with ``patience`` on a grouped ``val_fraction`` of the poses).

    Its seed is ``trainer.seed``; ``--epochs`` overrides ``epochs``.
    """

    hidden: Hidden = (32, 32)
    activation: Activation = "tanh"
    orientation_encoding: Encoding = "sincos"
    payload_input: Bool = False
    weight_decay: NonNegFloat = 1e-3
    learning_rate: Annotated[Float, Field(gt=0.0, le=10.0)] = 3e-3
    epochs: Annotated[int, overridable("epochs", "number of training epochs",
                                       strict=True, ge=1, le=10_000_000)] = 300
    batch_size: PosInt = 256
    patience: PosInt = 30
    val_fraction: Annotated[Float, Field(gt=0.0, lt=1.0)] = 0.2


@schema
class HybridModelConfig:
    """``model.kind: hybrid``: the calibrated constant-curvature model plus a residual
    MLP (inverse direction only). Carries no MLP-only keys: the network is ``residual``."""

    kind: Literal["hybrid"] = "hybrid"
    direction: Literal["inverse"] = "inverse"
    base: HybridBaseConfig = field(default_factory=HybridBaseConfig)
    residual: HybridResidualConfig = field(default_factory=HybridResidualConfig)

    @property
    def inputs(self) -> tuple[str, ...]:
        """The residual network's raw inputs."""
        return INVERSE_INPUTS if self.residual.payload_input else INVERSE_INPUTS[:-1]

    @property
    def payload_input(self) -> bool:
        return self.residual.payload_input

    @property
    def orientation_encoding(self) -> str:
        return self.residual.orientation_encoding

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["residual"]["hidden"] = list(self.residual.hidden)
        return d


def _model_kind(value: Any) -> str:
    """The tag of a ``model`` section: its ``kind``, ``mlp`` when not given."""
    if isinstance(value, dict):
        return value.get("kind", "mlp")
    return getattr(value, "kind", "mlp")


Model = Annotated[
    Union[Annotated[ModelConfig, Tag("mlp")], Annotated[HybridModelConfig, Tag("hybrid")]],
    Discriminator(_model_kind),
]
#: The model kinds a train config can describe (the tags of :data:`Model`).
MODEL_KINDS = ("mlp", "hybrid")


# -- the other sections -----------------------------------------------------------------------
@schema
class EarlyStoppingConfig:
    """Stop when the grouped validation loss has not improved by ``min_delta`` for
    ``patience`` epochs; the best weights are restored."""

    enabled: Bool = False
    patience: PosInt = 20
    min_delta: NonNegFloat = 0.0


@schema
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
    For ``model.kind: hybrid`` only ``seed`` applies (the residual trains with
    ``model.residual``).
    """

    optimizer: Literal["adam", "sgd"] = "adam"
    learning_rate: Annotated[Float, Field(gt=0.0, le=10.0)] = 0.001
    lr_schedule: Literal["constant", "adaptive", "cosine"] = "constant"
    momentum: Annotated[Float, Field(ge=0.0, le=0.999)] = 0.9
    weight_decay: NonNegFloat = 0.0001
    epochs: Annotated[int, overridable("epochs", "number of training epochs",
                                       strict=True, ge=1, le=10_000_000)] = 200
    batch_size: Union[PosInt, Literal["full"]] = 200
    early_stopping: EarlyStoppingConfig = field(default_factory=EarlyStoppingConfig)
    seed: Annotated[int, overridable("seed", "random seed (same seed, same result)",
                                     strict=True, ge=0, le=2**63 - 1)] = 0
    deterministic: Bool = True
    device: Literal["auto", "cpu", "cuda"] = "auto"
    dtype: Literal["float64", "float32"] = "float64"
    num_threads: Annotated[int, Field(strict=True, ge=0, le=1024)] = 0
    lr_factor: Annotated[Float, Field(gt=0.0, le=1.0)] = 0.2
    lr_patience: PosInt = 10
    lr_min_delta: NonNegFloat = 1e-4
    min_lr: NonNegFloat = 1e-6
    checkpoint_every: Annotated[int, Field(strict=True, ge=0)] = 10


@schema
class DataConfig:
    """Which dataset columns feed the model: the measured pose (IMU) and motor angles
    (encoders), as the thesis trained (Section 5.3.2), or the commanded ones."""

    pose_source: Literal["measured", "commanded"] = "measured"
    motor_source: Literal["measured", "commanded"] = "measured"


Seed = Annotated[int, Field(strict=True, ge=0, le=2**63 - 1)]


@schema
class EnsembleConfig:
    """``ensemble``: train one member per seed and serve them as one model, their mean,
    with their spread (:mod:`neckid.ik.ensemble`).

    ``seeds`` empty (the default): one model, seeded by ``trainer.seed``. Two or more
    distinct seeds: one member per seed (each run is the config with ``trainer.seed``
    set to it; ``trainer.seed`` itself is then not used), written as an ``ensemble``
    model folder whose spread threshold is ``spread_factor`` x the ``spread_quantile``
    quantile of the members' spread over the training poses.
    """

    seeds: Annotated[tuple[Seed, ...], overridable(
        "seeds", "train a seed ensemble, one member per seed, comma-separated (e.g. 0,1,2)",
        max_length=64)] = ()
    spread_quantile: Annotated[Float, Field(gt=0.0, le=1.0)] = SPREAD_QUANTILE
    spread_factor: Annotated[Float, Field(gt=0.0, le=1000.0)] = SPREAD_FACTOR

    @model_validator(mode="after")
    def _seeds(self) -> EnsembleConfig:
        if len(self.seeds) == 1:
            raise FieldError("seeds", list(self.seeds), "an ensemble needs at least 2 seeds "
                             "(leave it empty for one model)")
        if len(set(self.seeds)) != len(self.seeds):
            raise FieldError("seeds", list(self.seeds), "the seeds must be distinct (equal seeds "
                             "train equal members, which have no spread)")
        return self

    @property
    def enabled(self) -> bool:
        return bool(self.seeds)


@schema
class TrainConfig:
    """One training run: name, backend and the model, trainer, data and ensemble sections."""

    name: Annotated[Str, Field(min_length=1, pattern=r"\S")]
    model: Model
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    data: DataConfig = field(default_factory=DataConfig)
    ensemble: EnsembleConfig = field(default_factory=EnsembleConfig)
    description: Str = ""
    backend: Literal["torch", "sklearn"] = "torch"

    @model_validator(mode="after")
    def _backend_rules(self) -> "TrainConfig":
        if self.ensemble.enabled and (self.model.kind != "mlp" or self.model.direction != "inverse"):
            what = self.model.kind if self.model.kind != "mlp" else f"direction {self.model.direction}"
            raise FieldError("ensemble.seeds", list(self.ensemble.seeds),
                             f"an ensemble is of inverse mlp models, not of {what}")
        if self.backend == "sklearn":
            if self.model.kind != "mlp":
                raise FieldError("backend", self.backend,
                                 f"sklearn trains kind mlp only, not {self.model.kind!r}")
            if self.model.activation == "elu":
                raise FieldError("model.activation", "elu", "not available with backend: sklearn "
                                 "(MLPRegressor has identity, logistic, tanh, relu)")
            if self.trainer.lr_schedule == "cosine":
                raise FieldError("trainer.lr_schedule", "cosine",
                                 "not available with backend: sklearn")
        return self

    def to_dict(self) -> dict[str, Any]:
        """The resolved config, plain JSON/YAML types; ``train_config_from_dict`` inverts it."""
        d = dataclasses.asdict(self)
        d["model"] = self.model.to_dict()
        d["ensemble"]["seeds"] = list(self.ensemble.seeds)
        return d

    def replace(self, **changes: Any) -> "TrainConfig":
        """A validated copy with top-level fields replaced, e.g. ``cfg.replace(trainer=...)``."""
        return dataclasses.replace(self, **changes)

    def with_overrides(self, epochs: int | None = None, seed: int | None = None) -> "TrainConfig":
        """A validated copy with the CLI-overridable fields named ``epochs``/``seed`` replaced.

        For a hybrid model ``epochs`` sets the residual's epochs too.
        """
        return apply_overrides(self, {"epochs": epochs, "seed": seed})


def _allowed() -> dict[str, tuple[Any, ...]]:
    """The allowed values of every choice key, read from the schema's Literal types."""
    out: dict[str, tuple[Any, ...]] = {"model.kind": MODEL_KINDS}
    for prefix, cls in (("", TrainConfig), ("model.", ModelConfig), ("trainer.", TrainerConfig),
                        ("data.", DataConfig)):
        for name, info in cls.__pydantic_fields__.items():
            ann = info.annotation
            args = get_args(ann)
            if getattr(ann, "__origin__", None) is Literal or (args and all(isinstance(a, str) for a in args)):
                out.setdefault(prefix + name, args)
            elif args and getattr(args[0], "__origin__", None) is Literal:  # Optional[Literal]
                out.setdefault(prefix + name, get_args(args[0]))
    return out


#: The allowed values of every choice key (read from the schema; scikit-learn's
#: ``_parameter_constraints`` habit): e.g. ``ALLOWED["model.activation"]``.
ALLOWED: dict[str, tuple[Any, ...]] = _allowed()


def train_config_from_dict(data: Any) -> TrainConfig:
    """Build a validated :class:`TrainConfig` from a mapping (a parsed YAML file)."""
    return validate_config(TrainConfig, data)


def load_train_config(path: str | Path) -> TrainConfig:
    """Load and validate a training config YAML; errors name the file, key path, value and rule."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config {path}: no such file")
    return load_yaml_config(path, train_config_from_dict)
