"""Grid search from a config: GridSearchCV semantics, three engines, one result table.

A grid config (``configs/grid/*.yaml``) is expanded into a *list of configs*
(:func:`expand_grid`); every config is trained on every fold and scored on the
held-out fold; the result is one row per config with its per-fold scores, mean,
std, rank, time and seed (:class:`GridResult`, written as CSV and JSON with the
resolved grid config beside them).

Engines:

``sklearn-mlp``
    scikit-learn ``MLPRegressor`` per (config, fold), the thesis's own tool
    (Section 5.4.3, Table 5.3); tasks spread over the cores by the runner.
``fast-mlp``
    the same ``MLPRegressor`` semantics, all the networks that share an
    architecture (adam and sgd alike) trained as one batched stack
    (:mod:`neckid.search.fast`); identical specs are trained once (with Adam,
    scikit-learn ignores ``learning_rate``, so ``adaptive`` and ``constant`` are the
    same fit: computed once, reported for both; with sgd, the ``constant`` fit is
    the ``adaptive`` fit up to the epoch where the stopping rule first fires, so it
    is read from it, :func:`neckid.search.fast.constant_twins`). In float64 it reproduces
    ``sklearn-mlp`` to rounding, configuration by configuration, except fits
    that are chaotic: on the full Table 5.3 grid the SGD fits on raw degrees
    amplify rounding about x100 an epoch, so the two implementations (and
    scikit-learn against itself on inputs moved by one ulp) part by up to 0.5
    R^2 there (:mod:`neckid.search.fast`, "Chaotic fits"; ``neckid bench train``
    names them and prints the divergence).
``train``
    :func:`neckid.models.train` on variants of a :class:`~neckid.models.TrainConfig`
    (dotted grid keys such as ``model.family``): the family study of Section 5.4.2
    (Figures 5.10/5.11) and neckid's own searches; histories are kept for the plots.
    Configs that differ only in their architecture at one depth can train as one
    stack per fold (:func:`neckid.models.trainer.train_stacked`; each network's
    result is the one it gets alone, to rounding); which of them share a stack is
    :func:`neckid.models.trainer.plan_stacks`'s choice (padding a narrow network to
    a wide one can cost more than the shared kernel calls save).

The config (its YAML schema and validation) is :mod:`neckid.search.config_grid`.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import pandas as pd
import yaml

from neckid.errors import ConfigError
from neckid.search.config_grid import (
    ENGINES,
    CVConfig,
    GridConfig,
    _label,
    grid_config_from_dict,
    load_grid_config,
    train_config_for,
)
from neckid.units import RAD2DEG
from neckid.search.fast import FitJob, MLPSpec, fit_batched, r2_uniform, stack_plan, stack_seconds
from neckid.search.folds import fold_note, make_folds
from neckid.search.runners import run_tasks

__all__ = [
    "ENGINES",
    "CVConfig",
    "GridConfig",
    "GridResult",
    "load_grid_config",
    "grid_config_from_dict",
    "expand_grid",
    "run_grid",
]

MOTOR_COLUMNS = ("theta1_rad", "theta2_rad", "theta3_rad")


def _plain(v: Any) -> Any:
    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, np.generic):
        return v.item()
    return v


def expand_grid(config: GridConfig) -> list[dict[str, Any]]:
    """The list of parameter settings: ``sklearn.model_selection.ParameterGrid`` order
    (keys sorted, the last key varying fastest), as ``GridSearchCV.cv_results_``."""
    from sklearn.model_selection import ParameterGrid

    return [dict(p) for p in ParameterGrid([dict(g) for g in config.grid])]


# -- data -------------------------------------------------------------------------------------
def _arrays(config: GridConfig, dataset) -> tuple[pd.DataFrame, np.ndarray, np.ndarray]:
    frame = dataset.frame if config.rows == "all" else dataset.subset("train")
    frame = frame.reset_index(drop=True)
    from neckid.models.features import encode_inputs

    X = encode_inputs(frame[list(config.inputs)].to_numpy(float), config.inputs,
                      config.orientation_encoding)
    Y = frame[list(MOTOR_COLUMNS)].to_numpy(float)
    return frame, X, Y


def _scores(y: np.ndarray, p: np.ndarray) -> dict[str, float]:
    err = p - y
    mse = float(np.mean(err ** 2))
    return {"r2": r2_uniform(y, p), "mse": mse, "rmse_deg": math.sqrt(mse) * RAD2DEG}


# -- engine tasks (module level: picklable for joblib and Dask) ---------------------------------
def _task_sklearn(payload: dict[str, Any]) -> dict[str, Any]:
    import warnings

    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor

    X, Y, tr, te, params = (payload[k] for k in ("X", "Y", "train", "test", "params"))
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        est = MLPRegressor(**params).fit(X[tr], Y[tr])
    fit_time = time.perf_counter() - t0
    return {**_scores(Y[te], est.predict(X[te])), "fit_time_s": fit_time,
            "n_iter": int(est.n_iter_), "loss_curve": list(map(float, est.loss_curve_))}


def _task_fast(payload: dict[str, Any]) -> dict[str, Any]:
    import torch

    X, Y, jobs = payload["X"], payload["Y"], payload["jobs"]
    dtype = torch.float64 if payload["dtype"] == "float64" else torch.float32
    fitted = fit_batched(X, Y, jobs, dtype=dtype)
    out = []
    for job, f in zip(jobs, fitted):
        out.append({**_scores(Y[job.test_idx], f.predict(X[job.test_idx])),
                    "fit_time_s": f.fit_time_s, "n_iter": f.n_iter, "loss_curve": f.loss_curve})
    return {"results": out}


def _task_train(payload: dict[str, Any]) -> dict[str, Any]:
    """One fold of one or more train configs; several share a stack
    (:func:`neckid.models.trainer.train_stacked`: each result as if trained alone)."""
    from neckid.datasets.schema import Dataset
    from neckid.models.config_train import train_config_from_dict
    from neckid.models.trainer import train, train_stacked

    frame, tr, te = payload["frame"], payload["train"], payload["test"]
    sub = frame.iloc[np.concatenate([tr, te])].copy()
    sub["split"] = ["train"] * len(tr) + ["val"] * len(te)
    ds = Dataset(sub, {"neck": payload.get("neck")})
    cfgs = [train_config_from_dict(c) for c in payload["configs"]]
    t0 = time.perf_counter()
    results = (train_stacked(cfgs, ds, progress=False) if len(cfgs) > 1
               else [train(cfgs[0], ds, progress=False)])
    wall = time.perf_counter() - t0
    out = []
    for res in results:
        m = res.metrics
        out.append({"r2": float(m["r2"]), "mse": float(m["mse"]), "rmse_deg": float(m["rmse_deg"]),
                    "fit_time_s": wall / len(results), "n_iter": int(m.get("epochs_run", 0)),
                    "n_params": int(m.get("n_params", 0)), "history": res.history,
                    "stacked_with": len(results)})
    return {"results": out}


def _batch_rows(config, n_train: int) -> int:
    bs = config.trainer.batch_size
    return n_train if bs == "full" else min(int(bs), n_train)


def _stack_seconds(configs: list, n_train: int) -> float:
    """Modelled training time of one stack on one fold (for packing tasks onto cores):
    :func:`neckid.models.trainer.stack_cost` per step, times steps and epochs."""
    from neckid.models.trainer import stack_cost

    if len({len(c.model.hidden_sizes) for c in configs}) > 1:   # not a stack: each alone
        return sum(_stack_seconds([c], n_train) for c in configs)
    rows = _batch_rows(configs[0], n_train)
    steps = math.ceil(n_train / rows) * configs[0].trainer.epochs
    return 1e-6 * steps * stack_cost(configs, rows)


def _canonical_spec(spec: MLPSpec) -> MLPSpec:
    """The spec with the settings its solver ignores set to defaults (for de-duplication)."""
    from dataclasses import replace

    if spec.solver == "adam":
        return replace(spec, learning_rate="constant", power_t=0.5, momentum=0.9,
                       nesterovs_momentum=True)
    return replace(spec, beta_1=0.9, beta_2=0.999, epsilon=1e-8)


# -- the result -------------------------------------------------------------------------------
@dataclass
class GridResult:
    """One row per config: params, per-fold scores, mean/std/rank, time, seed."""

    config: GridConfig
    table: pd.DataFrame
    folds_note: str
    wall_time_s: float
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def best_index(self) -> int:
        return int(self.table["rank_test_score"].idxmin())

    @property
    def best_params(self) -> dict[str, Any]:
        return dict(self.table.loc[self.best_index, "params"])

    @property
    def best_score(self) -> float:
        return float(self.table.loc[self.best_index, "mean_test_score"])

    def to_json(self) -> dict[str, Any]:
        rows = []
        for r in self.table.to_dict(orient="records"):
            rows.append({k: _plain(v) for k, v in r.items()})
        return {"name": self.config.name, "engine": self.config.engine,
                "scoring": self.config.scoring, "cv": self.config.to_dict()["cv"],
                "folds_note": self.folds_note, "wall_time_s": self.wall_time_s,
                "best_index": self.best_index, "best_params": _plain(self.best_params),
                "best_score": self.best_score, "rows": rows, **_plain(self.extra)}

    def save(self, out: str | Path) -> Path:
        """Write ``results.csv``, ``results.json``, ``grid.resolved.yaml`` (and histories)."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        flat = self.table.copy()
        flat["params"] = flat["params"].map(lambda p: json.dumps(_plain(p), sort_keys=True))
        flat = flat.drop(columns=[c for c in ("histories",) if c in flat.columns])
        flat.to_csv(out / "results.csv", index=False)
        data = self.to_json()
        histories = {}
        for r in data["rows"]:
            h = r.pop("histories", None)
            if h is not None:
                histories[r["label"]] = h
        (out / "results.json").write_text(json.dumps(data, indent=2, allow_nan=False,
                                                     default=_json_default) + "\n")
        if histories:
            (out / "histories.json").write_text(json.dumps(histories, default=_json_default) + "\n")
        (out / "grid.resolved.yaml").write_text(
            f"# resolved grid config of run {self.config.name!r}; folds: {self.folds_note}\n"
            + yaml.safe_dump(self.config.to_dict(), sort_keys=False))
        return out


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))


def run_grid(config: GridConfig, dataset, *, progress: bool | None = None,
             keep_curves: bool = True, stack: bool = True) -> GridResult:
    """Run every config of a grid on every fold; GridSearchCV's table and ranking.

    Args:
        config: the grid config.
        dataset: a :class:`neckid.datasets.Dataset` (rows in their stored order:
            that order is what ``cv.strategy: kfold`` splits, as GridSearchCV would).
        progress: tqdm bar (None: when stderr is a terminal).
        keep_curves: keep per-fold loss curves / histories in the table.
        stack: engine ``train``: train configs of one stack key together (False:
            one run per config and fold, the benchmark's baseline).
    """
    import sys

    from tqdm.auto import tqdm

    t0 = time.perf_counter()
    frame, X, Y = _arrays(config, dataset)
    folds = make_folds(config.cv.strategy, config.cv.n_splits, groups=frame["pose_id"].to_numpy(),
                       split=frame["split"].to_numpy(), seed=config.cv.seed)
    settings = expand_grid(config)
    n_folds = len(folds)
    show = sys.stderr.isatty() if progress is None else progress
    per: list[list[dict[str, Any]]] = [[{} for _ in range(n_folds)] for _ in settings]
    seeds: list[int] = []

    if config.engine in ("sklearn-mlp", "fast-mlp"):
        base = dict(config.estimator)
        base.setdefault("random_state", 0)
        specs = []
        for s in settings:
            params = {**base, **s}
            if "hidden_layer_sizes" in params:
                params["hidden_layer_sizes"] = tuple(np.atleast_1d(params["hidden_layer_sizes"]).tolist())
            specs.append(params)
        seeds = [int(p["random_state"]) for p in specs]
        if config.engine == "sklearn-mlp":
            payloads, where = [], []
            for i, p in enumerate(specs):
                for k, (tr, te) in enumerate(folds):
                    payloads.append({"X": X, "Y": Y, "train": tr, "test": te, "params": p})
                    where.append((i, k))
            bar = tqdm(total=len(payloads), desc=f"grid {config.name}", disable=not show)
            results = run_tasks(_task_sklearn, payloads, config.runner, progress=bar)
            bar.close()
            for (i, k), r in zip(where, results):
                per[i][k] = r
        else:
            mlp_specs = [MLPSpec.from_params(p) for p in specs]
            unique: dict[tuple, int] = {}
            jobs: list[FitJob] = []
            owners: list[list[tuple[int, int]]] = []
            for i, spec in enumerate(mlp_specs):
                for k, (tr, te) in enumerate(folds):
                    key = (_canonical_spec(spec), k)
                    if key not in unique:
                        unique[key] = len(jobs)
                        jobs.append(FitJob(spec, tr, tag=(i, k), test_idx=te))
                        owners.append([])
                    owners[unique[key]].append((i, k))
            payloads, costs, members = [], [], []
            itemsize = 8 if config.dtype == "float64" else 4
            for idxs in stack_plan((X.shape[1], Y.shape[1]), jobs, itemsize):
                stack = [jobs[j] for j in idxs]
                payloads.append({"X": X, "Y": Y, "jobs": stack, "dtype": config.dtype})
                costs.append(stack_seconds(stack, X.shape[1], Y.shape[1]))
                members.append(idxs)
            # GridSearchCV's refit, started early beside the last stacks: the best of
            # the configurations whose folds are all in (see _early_refit)
            early: dict[str, Any] = {}
            refit_early = None
            if config.refit:
                def refit_early(done: dict[int, dict]) -> bool:
                    _early_refit(config, X, Y, settings, owners, members, done, n_folds, early)
                    return bool(early)
            bar = tqdm(total=len(payloads), desc=f"grid {config.name} (batched)", disable=not show)
            results = run_tasks(_task_fast, payloads, config.runner, costs=costs, progress=bar,
                                when_all_started=refit_early)
            bar.close()
            for idxs, res in zip(members, results):
                for j, r in zip(idxs, res["results"]):
                    for (i, k) in owners[j]:
                        per[i][k] = dict(r, shared_with=len(owners[j]))
    else:
        cfgs = [train_config_for(config, s, i) for i, s in enumerate(settings)]
        from neckid.models.config_train import train_config_from_dict

        from neckid.models.trainer import plan_stacks, stack_key

        typed = [train_config_from_dict(c) for c in cfgs]  # validated before any training starts
        for tcfg in typed:
            if tcfg.ensemble.enabled:  # a grid scores one network per setting, never an ensemble
                raise ConfigError(f"ensemble.seeds: {list(tcfg.ensemble.seeds)}: a grid trains one network "
                                  "per setting; drop the ensemble section (neckid train --seeds trains one)")
        seeds = [int(c.get("trainer", {}).get("seed", 0)) for c in cfgs]
        # configs of one stack key may train together (one stack per fold); plan_stacks
        # splits them where padding to the widest would cost more than sharing saves
        by_key: dict[Any, list[int]] = {}
        for i, tcfg in enumerate(typed):
            key = stack_key(tcfg) if stack else None
            by_key.setdefault(key if key is not None else ("alone", i), []).append(i)
        n_tr = len(folds[0][0])
        stacks: list[list[int]] = []
        for members_i in by_key.values():
            rows = _batch_rows(typed[members_i[0]], n_tr)
            parts = plan_stacks([typed[i] for i in members_i], rows) if len(members_i) > 1 else [[0]]
            stacks.extend([members_i[j] for j in part] for part in parts)
        payloads, where, costs = [], [], []
        for members_i in stacks:
            for k, (tr, te) in enumerate(folds):
                payloads.append({"frame": frame, "train": tr, "test": te,
                                 "configs": [cfgs[i] for i in members_i],
                                 "neck": getattr(dataset, "neck", None)})
                where.append((members_i, k))
                costs.append(_stack_seconds([typed[i] for i in members_i], len(tr)))
        bar = tqdm(total=len(payloads), desc=f"grid {config.name}", disable=not show)
        results = run_tasks(_task_train, payloads, config.runner, costs=costs, progress=bar)
        bar.close()
        for (members_i, k), res in zip(where, results):
            for i, r in zip(members_i, res["results"]):
                per[i][k] = r

    rows = []
    for i, s in enumerate(settings):
        fr = per[i]
        split_scores = [_fold_score(config, r) for r in fr]
        row: dict[str, Any] = {"label": ",".join(f"{k}={_label(v)}" for k, v in s.items()),
                               "params": s}
        for k, sc in enumerate(split_scores):
            row[f"split{k}_test_score"] = sc
        row.update(
            mean_test_score=float(np.mean(split_scores)),
            std_test_score=float(np.std(split_scores)),
            mean_r2=float(np.mean([r["r2"] for r in fr])),
            mean_mse=float(np.mean([r["mse"] for r in fr])),
            mean_rmse_deg=float(np.mean([r["rmse_deg"] for r in fr])),
            mean_fit_time_s=float(np.mean([r["fit_time_s"] for r in fr])),
            mean_n_iter=float(np.mean([r["n_iter"] for r in fr])),
            seed=seeds[i] if seeds else 0,
        )
        if "n_params" in fr[0]:
            row["n_params"] = fr[0]["n_params"]
        if keep_curves:
            if "history" in fr[0]:
                row["histories"] = [r["history"] for r in fr]
            elif "loss_curve" in fr[0]:
                row["histories"] = [[{"epoch": e + 1, "train_loss": v} for e, v in enumerate(r["loss_curve"])]
                                    for r in fr]
        rows.append(row)
    table = pd.DataFrame(rows)
    scores = table["mean_test_score"].to_numpy()
    # GridSearchCV's rank: 1 = best, ties share the smaller rank.
    from scipy.stats import rankdata

    # a failed fit (NaN score) ranks last, as in GridSearchCV
    table["rank_test_score"] = rankdata(-np.where(np.isnan(scores), -np.inf, scores),
                                        method="min").astype(int)
    result = GridResult(config, table, fold_note(config.cv.strategy), time.perf_counter() - t0,
                        extra={"n_samples": int(len(frame)), "n_folds": n_folds,
                               "n_configs": len(settings)})
    if config.refit and config.engine != "train":
        params = _refit_params(config, result.best_params)
        ahead = early if config.engine == "fast-mlp" else {}
        if ahead.get("params") == params:
            result.extra["refit"] = dict(ahead["refit"], started_early=True)
        else:
            result.extra["refit"] = dict(_refit(config, params, X, Y), started_early=False)
    return result


def _fold_score(config: GridConfig, r: dict[str, Any]) -> float:
    """One fold's score as GridSearchCV ranks it: R^2, or minus the MSE."""
    return float(r["r2"]) if config.scoring == "r2" else -float(r["mse"])


def _refit_params(config: GridConfig, best: dict[str, Any]) -> dict[str, Any]:
    """The estimator parameters of a grid setting, as the refit trains them."""
    params = {**dict(config.estimator), **best}
    params.setdefault("random_state", 0)
    params["hidden_layer_sizes"] = tuple(np.atleast_1d(params["hidden_layer_sizes"]).tolist())
    return params


def _early_refit(config: GridConfig, X: np.ndarray, Y: np.ndarray, settings: list[dict[str, Any]],
                 owners: list[list[tuple[int, int]]], members: list[list[int]], done: dict[int, dict],
                 n_folds: int, out: dict[str, Any]) -> None:
    """The refit of the best setting so far, trained while the last stacks run.

    Among the settings whose every fold is in ``done`` (finished stacks), the one
    GridSearchCV would pick among them (highest mean score, the first on ties, NaN
    last) is refitted on all rows into ``out``. :func:`run_grid` keeps it only if that
    setting is also the best of the whole grid, and refits again otherwise: the refit
    is the same fit either way (seeded, one thread), only its start moves.
    """
    scores: dict[int, list[float]] = {}
    for t, res in done.items():
        for j, r in zip(members[t], res["results"]):
            for (i, k) in owners[j]:
                scores.setdefault(i, []).append(_fold_score(config, r))
    complete = [(float(np.mean(v)), i) for i, v in scores.items() if len(v) == n_folds]
    complete = [(m, i) for m, i in complete if not np.isnan(m)]
    if not complete:
        return
    best = max(complete, key=lambda c: (c[0], -c[1]))[1]
    params = _refit_params(config, settings[best])
    out.update(params=params, refit=_refit(config, params, X, Y))


def _refit(config: GridConfig, params: dict[str, Any], X: np.ndarray, Y: np.ndarray) -> dict[str, Any]:
    """GridSearchCV's ``refit=True``: the best config trained on all rows."""
    t0 = time.perf_counter()
    rows = np.arange(len(X))
    if config.engine == "sklearn-mlp":
        r = _task_sklearn({"X": X, "Y": Y, "train": rows, "test": rows, "params": params})
    else:
        from neckid.search.runners import _call

        job = FitJob(MLPSpec.from_params(params), rows, test_idx=rows)
        # one network's small products gain nothing from a second thread, and its
        # threads spin against each other on a loaded machine
        r = _call(_task_fast, {"X": X, "Y": Y, "jobs": [job], "dtype": config.dtype}, 1)["results"][0]
    return {"params": _plain(params), "train_r2": r["r2"], "train_rmse_deg": r["rmse_deg"],
            "n_iter": r["n_iter"], "time_s": time.perf_counter() - t0}
