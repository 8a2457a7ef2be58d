"""The grid-search config: one typed schema, validated completely when it is loaded.

A grid config (``configs/grid/*.yaml``) names an engine, the parameter grid(s),
the folds, the scoring and where the tasks run. Its YAML schema::

    name: thesis-table-5-3
    description: ...
    engine: fast-mlp              # sklearn-mlp | fast-mlp | train
    estimator: {activation: logistic, random_state: 0}   # MLPRegressor base params
    base: configs/train/x.yaml    # engine train: a train config (path or mapping)
    inputs: [inclination_deg, orientation_deg]           # mlp engines (payload_kg optional)
    orientation_encoding: raw     # raw | sincos | tilt (mlp engines)
    grid: {hidden_layer_sizes: [[5, 5], [100]], solver: [sgd, adam]}   # or a list of such
    cv: {strategy: kfold, n_splits: 5, seed: 0}          # see neckid.search.folds
    rows: all                     # all | train: the rows the folds are made from
    scoring: r2                   # r2 | neg_mean_squared_error (the rank uses it)
    refit: false                  # refit the best config on all rows (mlp engines)
    dtype: float32                # fast-mlp precision
    runner: {backend: local, n_jobs: -1}                  # see neckid.search.runners

Every grid value is validated as the parameter it sets: for the mlp engines
against :class:`MLPParams` (the ``MLPRegressor`` parameters both engines honour,
thesis Section 5.4.3, Table 5.3), so ``alpha: [-1]`` or a misspelt ``alfa`` is
refused with the allowed names; for engine ``train`` each grid point is a full
train config (:mod:`neckid.models.config_train`), validated before any training.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
from dataclasses import field
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping, Optional, Union, get_args

from pydantic import BeforeValidator, Field, model_validator

from neckid.configio import (
    Bool,
    FieldError,
    Float,
    NonNegFloat,
    PosFloat,
    PosInt,
    Str,
    load_yaml,
    load_yaml_config,
    overridable,
    schema,
    validate_config,
)
from neckid.errors import ConfigError
from neckid.search.folds import STRATEGIES

__all__ = [
    "ENGINES",
    "SCORINGS",
    "CVConfig",
    "GridConfig",
    "MLPParams",
    "RunnerConfig",
    "grid_config_from_dict",
    "load_grid_config",
    "train_config_for",
]

Strategy = Literal[STRATEGIES]  # the fold strategies neckid.search.folds implements
Engine = Literal["sklearn-mlp", "fast-mlp", "train"]
Scoring = Literal["r2", "neg_mean_squared_error"]
#: The engines and scorings a grid config may name (from the schema's types).
ENGINES = get_args(Engine)
SCORINGS = get_args(Scoring)


@schema
class CVConfig:
    """``cv:``: the fold strategy (:data:`neckid.search.folds.STRATEGIES`), folds and seed."""

    strategy: Strategy = "group-shuffled"
    n_splits: Annotated[int, Field(strict=True, ge=2)] = 5
    seed: Annotated[int, Field(strict=True, ge=0)] = 0


@schema
class RunnerConfig:
    """``runner:``: where a search's tasks run (:mod:`neckid.search.runners`).

    ``local``: joblib processes, ``n_jobs`` of them (-1: every core). ``dask``: a
    scheduler at ``address``, or a LocalCluster of ``n_workers`` (``processes``,
    ``threads_per_worker``) started for the search.
    """

    backend: Annotated[Literal["local", "dask"],
                       overridable("backend", "where the tasks run")] = "local"
    n_jobs: Annotated[int, overridable("n-jobs", "parallel local workers (-1: all cores)",
                                       strict=True, ge=-1)] = -1
    address: Annotated[Optional[Str], overridable("address", "Dask scheduler address "
                                                  "(with --backend dask)")] = None
    n_workers: PosInt = 2
    processes: Bool = True
    threads_per_worker: PosInt = 1

    @model_validator(mode="after")
    def _jobs(self) -> "RunnerConfig":
        if self.n_jobs == 0:
            raise FieldError("n_jobs", 0, "an integer >= 1, or -1 for all cores")
        return self

    @property
    def workers(self) -> int:
        """The number of local worker processes."""
        from neckid.search.runners import cpu_count

        return cpu_count() if self.n_jobs == -1 else self.n_jobs


@schema
class MLPParams:
    """The ``MLPRegressor`` parameters the mlp engines honour, with scikit-learn's ranges.

    Every key is optional (an unset key takes the estimator's default); both
    ``estimator`` and each grid value are validated against it.
    """

    hidden_layer_sizes: Optional[Annotated[tuple[Annotated[int, Field(strict=True, ge=1)], ...],
                                           Field(min_length=1)]] = None
    activation: Optional[Literal["identity", "logistic", "tanh", "relu"]] = None
    solver: Optional[Literal["sgd", "adam"]] = None
    alpha: Optional[NonNegFloat] = None
    batch_size: Optional[Union[PosInt, Literal["auto"]]] = None
    learning_rate: Optional[Literal["constant", "invscaling", "adaptive"]] = None
    learning_rate_init: Optional[PosFloat] = None
    power_t: Optional[NonNegFloat] = None
    max_iter: Optional[PosInt] = None
    shuffle: Optional[Bool] = None
    random_state: Optional[Annotated[int, Field(strict=True, ge=0)]] = None
    tol: Optional[NonNegFloat] = None
    momentum: Optional[Annotated[Float, Field(ge=0.0, le=1.0)]] = None
    nesterovs_momentum: Optional[Bool] = None
    n_iter_no_change: Optional[PosInt] = None
    beta_1: Optional[Annotated[Float, Field(ge=0.0, lt=1.0)]] = None
    beta_2: Optional[Annotated[Float, Field(ge=0.0, lt=1.0)]] = None
    epsilon: Optional[PosFloat] = None


def _as_grids(value: Any) -> Any:
    """``grid:`` as a tuple of grids: one mapping, or a list of mappings, each of
    parameter -> non-empty list of values."""
    single = isinstance(value, Mapping)
    grids = (value,) if single else value
    if not isinstance(grids, (list, tuple)):
        return value  # the schema's own type error
    for i, g in enumerate(grids):
        where = "" if single else f"[{i}]"
        if not isinstance(g, Mapping) or not g:
            raise FieldError(where, g, "expected a mapping of parameter -> list of values")
        for k, vals in g.items():
            if not isinstance(vals, (list, tuple)) or not vals:
                raise FieldError(f"{where}.{k}".lstrip("."), vals, "expected a non-empty list of values")
    return grids


def _plain(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def _tuples(v: Any) -> Any:
    return tuple(_tuples(x) for x in v) if isinstance(v, (list, tuple)) else v


Grid = Annotated[dict[Str, Annotated[tuple[Any, ...], Field(min_length=1)]], Field(min_length=1)]


@schema
class GridConfig:
    """A validated grid config (see the module docstring for the YAML schema)."""

    name: Annotated[Str, Field(min_length=1)]
    engine: Annotated[Engine, overridable("engine", "the engine that trains the grid")]
    grid: Annotated[tuple[Grid, ...], BeforeValidator(_as_grids), Field(min_length=1)]
    description: Str = ""
    estimator: dict[Str, Any] = field(default_factory=dict)
    base: Optional[dict[Str, Any]] = None
    inputs: tuple[Literal["inclination_deg", "orientation_deg", "payload_kg"], ...] = (
        "inclination_deg", "orientation_deg")
    orientation_encoding: Literal["raw", "sincos", "tilt"] = "raw"
    cv: CVConfig = field(default_factory=CVConfig)
    rows: Literal["all", "train"] = "all"
    scoring: Scoring = "r2"
    refit: Bool = False
    dtype: Literal["float32", "float64"] = "float32"
    runner: RunnerConfig = field(default_factory=RunnerConfig)

    @model_validator(mode="after")
    def _values(self) -> "GridConfig":
        if self.inputs not in (("inclination_deg", "orientation_deg"),
                               ("inclination_deg", "orientation_deg", "payload_kg")):
            raise FieldError("inputs", list(self.inputs),
                             "inclination_deg, orientation_deg, optionally followed by payload_kg")
        grids = tuple({k: tuple(_tuples(v) for v in vals) for k, vals in g.items()}
                      for g in self.grid)
        object.__setattr__(self, "grid", grids)
        if self.engine == "train":
            _check_train_grid(self)
        else:
            _check_mlp_grid(self)
        return self

    def to_dict(self) -> dict[str, Any]:
        """The resolved config in plain YAML types; :func:`grid_config_from_dict` reads it back."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        d["cv"] = dataclasses.asdict(self.cv)
        d["runner"] = dataclasses.asdict(self.runner)
        return _plain(d)


def _where(i: int, n: int) -> str:
    return "grid" if n == 1 else f"grid[{i}]"


def _check_mlp_grid(cfg: GridConfig) -> None:
    if cfg.base is not None:
        raise FieldError("base", "...", f"only engine train takes a base train config, "
                         f"not {cfg.engine}")
    try:
        validate_config(MLPParams, cfg.estimator)
    except ConfigError as exc:
        raise FieldError.nested("estimator", str(exc)) from None
    for i, g in enumerate(cfg.grid):
        where = _where(i, len(cfg.grid))
        allowed = MLPParams.__pydantic_fields__
        for k, vals in g.items():
            if k not in allowed:
                raise FieldError(f"{where}.{k}", list(vals),
                                 f"unknown key (allowed: {', '.join(sorted(allowed))})")
            for j, v in enumerate(vals):
                try:
                    validate_config(MLPParams, {k: v})
                except ConfigError as exc:
                    raise FieldError.nested(where, str(exc).replace(k, f"{k}[{j}]", 1)) from None


def _check_train_grid(cfg: GridConfig) -> None:
    from neckid.models.config_train import train_config_from_dict

    if cfg.base is None:
        raise FieldError("base", None, "engine train needs a base train config (path or mapping)")
    try:
        train_config_from_dict(cfg.base)
    except ConfigError as exc:
        raise FieldError.nested("base", str(exc)) from None
    for i, g in enumerate(cfg.grid):
        where = _where(i, len(cfg.grid))
        for k, vals in g.items():  # each value alone first: the message names its key
            for j, v in enumerate(vals):
                try:
                    train_config_from_dict(train_config_for(cfg, {k: v}, 0))
                except ConfigError as exc:
                    raise FieldError.nested(where, f"{k}[{j}]: {exc}") from None
        keys = sorted(g)
        for n, values in enumerate(itertools.product(*(g[k] for k in keys))):
            point = dict(zip(keys, values))
            try:
                train_config_from_dict(train_config_for(cfg, point, n))
            except ConfigError as exc:
                raise FieldError(where, point, f"not a valid train config ({exc})") from None


def _set_dotted(d: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    cur = d
    for p in parts[:-1]:
        cur = cur.setdefault(p, {})
    cur[parts[-1]] = list(value) if isinstance(value, tuple) else value


def _label(v: Any) -> str:
    if isinstance(v, (list, tuple)):
        return "(" + ",".join(map(str, v)) + ")"
    return str(v)


def train_config_for(config: GridConfig, params: Mapping[str, Any], index: int) -> dict[str, Any]:
    """The train-config mapping of one grid point (engine ``train``): the base with the
    dotted grid keys set; an explicit ``model.hidden`` replaces a family and vice versa."""
    d = copy.deepcopy(dict(config.base or {}))
    for k, v in params.items():
        _set_dotted(d, k, v)
    model = d.get("model", {})
    if "model.hidden" in params:
        model.pop("family", None)
        model.pop("depth", None)
    if any(k in ("model.family", "model.depth") for k in params):
        model.pop("hidden", None)
    label = ",".join(f"{k.split('.')[-1]}={_label(v)}" for k, v in params.items())
    d["name"] = f"{config.name}[{index}]"
    d["description"] = label
    return d


def _resolve_base(data: Any, base_dir: Path | None) -> Any:
    """``base:`` given as a path is read (relative to the grid file, then to the project)."""
    if not isinstance(data, Mapping) or not isinstance(data.get("base"), str):
        return data
    base = data["base"]
    path = Path(base)
    if not path.is_absolute() and base_dir is not None and not path.is_file():
        path = base_dir / base
    if not path.is_file():
        from neckid.necks.presets import configs_dir

        path = configs_dir().parent / base
    if not path.is_file():
        raise ConfigError(f"base = {base!r}: no such train config file")
    return {**data, "base": load_yaml(path)}


def grid_config_from_dict(data: Any, *, base_dir: Path | None = None) -> GridConfig:
    """Validate a parsed grid YAML; ``base`` given as a path is read relative to ``base_dir``."""
    return validate_config(GridConfig, _resolve_base(data, base_dir))


def load_grid_config(path: str | Path) -> GridConfig:
    """Read and validate ``configs/grid/NAME.yaml``; errors name the file, key path, value, rule."""
    path = Path(path)
    return load_yaml_config(path, lambda data: grid_config_from_dict(data, base_dir=path.parent))
