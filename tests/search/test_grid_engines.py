"""Grid search: GridSearchCV semantics, engines agree, Dask equals local, outputs written."""

import json

import numpy as np
import pandas as pd
import pytest
import yaml

from neckid.errors import ConfigError
from neckid.necks.presets import configs_dir
from neckid.search import expand_grid, grid_config_from_dict, load_grid_config, run_grid

TINY = dict(name="tiny", engine="fast-mlp",
            estimator=dict(activation="logistic", max_iter=8, random_state=0),
            grid=dict(hidden_layer_sizes=[[5, 5], [6]], solver=["sgd", "adam"],
                      learning_rate=["constant", "adaptive"]),
            cv=dict(strategy="kfold", n_splits=3), dtype="float64", runner=dict(n_jobs=1))


def _run(ds, **over):
    return run_grid(grid_config_from_dict({**TINY, **over}), ds, progress=False)


def test_fast_engine_equals_sklearn_engine_and_gridsearchcv(small_grid_dataset):
    from sklearn.model_selection import GridSearchCV
    from sklearn.neural_network import MLPRegressor
    import warnings

    fast = _run(small_grid_dataset)
    sk = _run(small_grid_dataset, engine="sklearn-mlp")
    np.testing.assert_allclose(fast.table["mean_test_score"], sk.table["mean_test_score"], atol=1e-8)
    X = small_grid_dataset.frame[["inclination_deg", "orientation_deg"]].to_numpy()
    Y = small_grid_dataset.frame[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gs = GridSearchCV(MLPRegressor(activation="logistic", max_iter=8, random_state=0),
                          {"hidden_layer_sizes": [(5, 5), (6,)], "solver": ["sgd", "adam"],
                           "learning_rate": ["constant", "adaptive"]}, cv=3).fit(X, Y)
    np.testing.assert_allclose(fast.table["mean_test_score"], gs.cv_results_["mean_test_score"], atol=1e-8)
    np.testing.assert_array_equal(fast.table["rank_test_score"], gs.cv_results_["rank_test_score"])
    assert fast.best_index == gs.best_index_


def test_dask_backend_same_results_as_local(small_grid_dataset):
    pytest.importorskip("dask.distributed")
    local = _run(small_grid_dataset)
    dask = _run(small_grid_dataset, runner=dict(backend="dask", processes=False, n_workers=1))
    pd.testing.assert_frame_equal(
        local.table[["label", "mean_test_score", "std_test_score", "rank_test_score", "seed"]],
        dask.table[["label", "mean_test_score", "std_test_score", "rank_test_score", "seed"]])


def test_results_written_with_resolved_config_and_fold_note(small_grid_dataset, tmp_path):
    res = _run(small_grid_dataset)
    res.save(tmp_path)
    table = pd.read_csv(tmp_path / "results.csv")
    assert len(table) == 8 and {"mean_test_score", "mean_fit_time_s", "seed", "rank_test_score",
                                "split0_test_score"} <= set(table.columns)
    data = json.loads((tmp_path / "results.json").read_text())
    assert "extrapolation" in data["folds_note"]
    resolved = yaml.safe_load((tmp_path / "grid.resolved.yaml").read_text())
    again = grid_config_from_dict(resolved)
    assert expand_grid(again) == expand_grid(res.config)


def test_shipped_grid_configs():
    t53 = load_grid_config(configs_dir() / "grid" / "thesis-table-5-3.yaml")
    settings = expand_grid(t53)
    assert len(settings) == 40  # 5 architectures x 2 solvers x 2 alphas x 2 schedules
    assert t53.cv.strategy == "kfold"       # the thesis's (GridSearchCV default) folds, on purpose
    assert {tuple(s["hidden_layer_sizes"]) for s in settings} == {(5, 5), (10, 10), (100,), (50, 50, 50),
                                                                 (50, 100, 50)}
    fam = load_grid_config(configs_dir() / "grid" / "thesis-families.yaml")
    assert len(expand_grid(fam)) == 18 and fam.engine == "train"
    own = load_grid_config(configs_dir() / "grid" / "neckid-mlp.yaml")
    assert own.cv.strategy.startswith("group")


def test_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="cv.strategy"):
        grid_config_from_dict({**TINY, "cv": {"strategy": "loo"}})
    with pytest.raises(ConfigError, match="bogus"):
        grid_config_from_dict({**TINY, "bogus": 1})
    with pytest.raises(ConfigError, match="grid.solver"):
        grid_config_from_dict({**TINY, "grid": {"solver": "adam"}})


def test_train_engine_family_grid(small_grid_dataset):
    base = {"name": "b", "model": {"kind": "mlp", "family": "constant", "depth": 2, "activation": "tanh"},
            "trainer": {"epochs": 2, "seed": 0}}
    cfg = grid_config_from_dict(dict(name="fam", engine="train", base=base,
                                     grid={"model.family": ["constant", "alternating"],
                                           "model.depth": [2]},
                                     cv={"strategy": "split"}, scoring="neg_mean_squared_error",
                                     runner={"n_jobs": 1}))
    res = run_grid(cfg, small_grid_dataset, progress=False)
    assert len(res.table) == 2 and res.table["n_params"].gt(0).all()
    assert len(res.table.loc[0, "histories"][0]) == 2


def test_train_engine_refuses_an_ensemble_base(small_grid_dataset):
    """A grid scores one network per setting: an ensemble section would silently be its first seed."""
    base = {"name": "b", "model": {"kind": "mlp", "family": "constant", "depth": 2, "activation": "tanh"},
            "trainer": {"epochs": 1, "seed": 0}, "ensemble": {"seeds": [0, 1]}}
    cfg = grid_config_from_dict(dict(name="fam", engine="train", base=base, grid={"model.depth": [2]},
                                     cv={"strategy": "split"}, scoring="neg_mean_squared_error",
                                     runner={"n_jobs": 1}))
    with pytest.raises(ConfigError, match=r"ensemble.seeds: \[0, 1\]: a grid trains one network"):
        run_grid(cfg, small_grid_dataset, progress=False)


def test_train_engine_stacks_a_depth_and_scores_as_alone(small_grid_dataset):
    """The family grid trains one stack per depth; every row is what train() gives alone."""
    from neckid.datasets.schema import Dataset
    from neckid.models.config_train import train_config_from_dict
    from neckid.models.trainer import train
    from neckid.search.grid import train_config_for

    base = {"name": "b", "model": {"kind": "mlp", "family": "constant", "depth": 2, "activation": "tanh"},
            "trainer": {"epochs": 2, "seed": 0, "batch_size": 64}}
    cfg = grid_config_from_dict(dict(name="fam", engine="train", base=base,
                                     grid={"model.family": ["constant", "alternating"],
                                           "model.depth": [2, 3], "model.activation": ["tanh", "elu"]},
                                     cv={"strategy": "split"}, scoring="neg_mean_squared_error",
                                     runner={"n_jobs": 1}))
    res = run_grid(cfg, small_grid_dataset, progress=False)
    assert len(res.table) == 8
    frame = small_grid_dataset.frame.reset_index(drop=True)
    order = np.r_[np.flatnonzero(frame["split"] == "train"), np.flatnonzero(frame["split"] == "val")]
    ds = Dataset(frame.iloc[order].copy(), {"neck": small_grid_dataset.neck})
    for i, params in enumerate(expand_grid(cfg)):
        alone = train(train_config_from_dict(train_config_for(cfg, params, i)), ds, progress=False)
        assert res.table.loc[i, "mean_mse"] == pytest.approx(alone.metrics["mse"], rel=1e-9)


def _refit_oracle(ds, res):
    """GridSearchCV's best_estimator_: scikit-learn's MLPRegressor of the best setting
    fitted on every row, scored on them."""
    import warnings

    from sklearn.neural_network import MLPRegressor

    X = ds.frame[["inclination_deg", "orientation_deg"]].to_numpy()
    Y = ds.frame[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()
    params = dict(res.extra["refit"]["params"])
    params["hidden_layer_sizes"] = tuple(params["hidden_layer_sizes"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sk = MLPRegressor(**params).fit(X, Y)
    return float(sk.score(X, Y))


def test_refit_is_gridsearchcvs_whether_started_early_or_not(small_grid_dataset):
    """The refit (GridSearchCV's refit=True) trains the best setting on every row. With two
    workers it may start on the core the last stack leaves idle; either way it is
    scikit-learn's fit of that setting (float64, to rounding)."""
    one = _run(small_grid_dataset, refit=True)
    two = _run(small_grid_dataset, refit=True, runner=dict(n_jobs=2))
    assert one.extra["refit"]["started_early"] is False       # one worker: no idle core
    for res in (one, two):
        assert res.extra["refit"]["params"]["solver"] == res.best_params["solver"]
        assert list(res.extra["refit"]["params"]["hidden_layer_sizes"]) == \
            list(res.best_params["hidden_layer_sizes"])
        assert res.extra["refit"]["train_r2"] == pytest.approx(_refit_oracle(small_grid_dataset, res), abs=1e-9)
    assert two.extra["refit"]["train_r2"] == one.extra["refit"]["train_r2"]


def test_an_early_refit_of_another_setting_is_not_kept(small_grid_dataset, monkeypatch):
    """If the setting refitted early is not the grid's best (a later stack beat it), the
    refit runs again on the best: a wrong guess costs time, never the result."""
    from neckid.search import grid

    calls = []

    def wrong_guess(config, X, Y, settings, owners, members, done, n_folds, out):
        calls.append(sorted(done))
        out.update(params={"not": "the best"}, refit={"train_r2": -123.0})

    monkeypatch.setattr(grid, "_early_refit", wrong_guess)
    res = _run(small_grid_dataset, refit=True, runner=dict(n_jobs=2))
    assert len(calls) == 1 and len(calls[0]) == 1              # called once, one stack of two done
    assert res.extra["refit"]["started_early"] is False
    assert res.extra["refit"]["train_r2"] == pytest.approx(_refit_oracle(small_grid_dataset, res), abs=1e-9)


def test_early_refit_picks_the_best_complete_setting(small_grid_dataset):
    """Only settings with every fold in are candidates; among them GridSearchCV's rule."""
    from neckid.search import grid

    cfg = grid_config_from_dict({**TINY, "refit": True})
    settings = expand_grid(cfg)
    X = small_grid_dataset.frame[["inclination_deg", "orientation_deg"]].to_numpy()
    Y = small_grid_dataset.frame[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()
    # two stacks of one job each: setting 0 complete (its 3 folds), setting 1 one fold only
    owners = [[(0, 0), (0, 1), (0, 2)], [(1, 0)]]
    members = [[0], [1]]
    done = {0: {"results": [{"r2": 0.5, "mse": 1.0}]}, 1: {"results": [{"r2": 0.9, "mse": 0.1}]}}
    out: dict = {}
    grid._early_refit(cfg, X, Y, settings, owners, members, done, 3, out)
    assert out["params"] == grid._refit_params(cfg, settings[0])
    out2: dict = {}
    grid._early_refit(cfg, X, Y, settings, owners, members, {1: done[1]}, 3, out2)
    assert out2 == {}                                           # nothing complete: no guess
