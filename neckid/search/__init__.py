"""Hyper-parameter searches: grid configs, fold strategies, runners, the batched fast path.

* :mod:`neckid.search.config_grid`: the grid config schema (validated when loaded).
* :mod:`neckid.search.grid`: ``run_grid(load_grid_config(path), dataset)``.
* :mod:`neckid.search.folds`: KFold (the thesis's default, and its pitfall), grouped folds.
* :mod:`neckid.search.runners`: local processes (joblib) or Dask.
* :mod:`neckid.search.fast`: many ``MLPRegressor`` fits as one batched torch stack.

Names are imported lazily, so reading a grid config (the CLI builds its flags
from the schema at start-up) does not import pandas or the engines.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS: dict[str, str] = {
    "FitJob": "fast", "FittedMLP": "fast", "MLPSpec": "fast", "fit_batched": "fast",
    "fit_many": "fast",
    "STRATEGIES": "folds", "fold_note": "folds", "make_folds": "folds",
    "ENGINES": "config_grid", "CVConfig": "config_grid", "GridConfig": "config_grid",
    "RunnerConfig": "config_grid", "grid_config_from_dict": "config_grid",
    "load_grid_config": "config_grid",
    "GridResult": "grid", "expand_grid": "grid", "run_grid": "grid",
    "run_tasks": "runners",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        module = importlib.import_module(f"neckid.search.{_EXPORTS[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'neckid.search' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
