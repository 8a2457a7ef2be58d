"""Hyper-parameter searches: grid configs, fold strategies, runners, the batched fast path.

* :mod:`neckid.search.grid`: ``run_grid(load_grid_config(path), dataset)``.
* :mod:`neckid.search.folds`: KFold (the thesis's default, and its pitfall), grouped folds.
* :mod:`neckid.search.runners`: local processes (joblib) or Dask.
* :mod:`neckid.search.fast`: many ``MLPRegressor`` fits as one batched torch stack.

"""

from neckid.search.fast import FitJob, FittedMLP, MLPSpec, fit_batched, fit_many
from neckid.search.folds import STRATEGIES, fold_note, make_folds
from neckid.search.grid import (
    ENGINES,
    CVConfig,
    GridConfig,
    GridResult,
    expand_grid,
    grid_config_from_dict,
    load_grid_config,
    run_grid,
)
from neckid.search.runners import RunnerConfig, run_tasks

__all__ = [
    "ENGINES",
    "STRATEGIES",
    "CVConfig",
    "FitJob",
    "FittedMLP",
    "GridConfig",
    "GridResult",
    "MLPSpec",
    "RunnerConfig",
    "expand_grid",
    "fit_batched",
    "fit_many",
    "fold_note",
    "grid_config_from_dict",
    "load_grid_config",
    "make_folds",
    "run_grid",
    "run_tasks",
]
