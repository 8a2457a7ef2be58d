"""Training a seed ensemble: one network per seed, written as one ``ensemble`` model folder.

The members are the run's config with ``trainer.seed`` set to each of
``ensemble.seeds`` (:class:`~neckid.models.config_train.EnsembleConfig`), trained
by :func:`neckid.models.trainer.train` on the same dataset split, so they differ
only in their initial weights and batch order. The folder format, the mean and the
spread rule are :mod:`neckid.ik.ensemble`'s; the spread threshold is taken over
the training split's poses (the poses the members were fitted on, in the
pose columns the config trains from).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from neckid.errors import ConfigError
from neckid.ik.ensemble import MEMBERS_DIR, write_ensemble_folder
from neckid.models.config_train import TrainConfig

__all__ = ["export_ensemble", "member_configs", "train_ensemble", "training_poses"]


def member_configs(config: TrainConfig) -> list[TrainConfig]:
    """The run config of each member: ``trainer.seed`` set to each of ``ensemble.seeds``."""
    if not config.ensemble.enabled:
        raise ConfigError("ensemble.seeds: empty; give two or more seeds to train an ensemble")
    return [config.with_overrides(seed=s) for s in config.ensemble.seeds]


def train_ensemble(config: TrainConfig, dataset, *, progress: bool | None = None) -> list:
    """Train one member per seed; returns their :class:`~neckid.models.trainer.TrainResult`."""
    from tqdm.auto import tqdm

    from neckid.models.trainer import train

    configs = member_configs(config)
    results = []
    for cfg in tqdm(configs, desc=f"{config.name}: ensemble", unit="member",
                    disable=None if progress is None else not progress, leave=False):
        results.append(train(cfg, dataset, progress=progress))
    return results


def training_poses(config: TrainConfig, dataset, workspace=None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """The training split's poses as the members saw them: inclination and orientation
    (deg; measured or commanded as ``data.pose_source`` says) and the payload (kg, or
    None for a model without a payload input). Poses outside ``workspace`` (measurement
    noise beyond its edge) are left out: the ensemble refuses them."""
    from neckid.models.trainer import dataset_arrays

    x = dataset_arrays(config, dataset)["x_train"]
    inc, ori = x[:, 0], x[:, 1]
    pay = x[:, 2] if config.model.payload_input else None
    if workspace is not None:
        keep = (inc >= workspace.inclination_min_deg) & (inc <= workspace.inclination_max_deg)
        inc, ori = inc[keep], ori[keep]
        pay = None if pay is None else pay[keep]
    return inc, ori, pay


def export_ensemble(results: list, folder: str | Path, geometry, config: TrainConfig,
                    dataset) -> dict[str, Any]:
    """Write trained members as an ensemble folder: ``members/<k>/`` model folders
    (:func:`neckid.models.folder.export_model`) and the ensemble's ``config.json`` with
    the spread threshold over the training poses (:func:`write_ensemble_folder`).

    Returns the ensemble's metrics (also in the folder): the mean's errors on the
    grouped validation split (:func:`neckid.ik.metrics.evaluate_ik`), ``n_members``,
    the members' summed ``train_time_s`` and ``n_params``, their largest
    ``epochs_run``, and the threshold and median of the spread (rad).
    """
    from neckid.ik.ensemble import EnsembleIK
    from neckid.ik.metrics import evaluate_ik
    from neckid.ik.registry import load_model
    from neckid.models.folder import export_model

    folder = Path(folder)
    members = [export_model(res, folder / MEMBERS_DIR / str(k), geometry)
               for k, res in enumerate(results)]
    mean_ik = EnsembleIK([load_model(m, geometry) for m in members])
    metrics: dict[str, Any] = {**evaluate_ik(mean_ik, dataset.subset("val")),
                               "n_members": len(results)}
    for key, how in (("train_time_s", sum), ("n_params", sum), ("epochs_run", max)):
        vals = [r.metrics.get(key) for r in results]
        if all(isinstance(v, (int, float)) for v in vals):
            metrics[key] = how(vals)
    ens = config.ensemble
    write_ensemble_folder(folder, members,
                          reference_poses=training_poses(config, dataset, geometry.workspace),
                          quantile=ens.spread_quantile, factor=ens.spread_factor,
                          seeds=list(ens.seeds), metrics=metrics, geometry=geometry)
    from neckid.ik.folder import read_model_folder

    rec = read_model_folder(folder, geometry)
    spread = rec.record.spread
    metrics.update(spread_threshold_rad=spread.threshold_rad,
                   spread_median_rad=spread.reference_median_rad)
    return metrics
