"""NeckMLPRegressor: scikit-learn's estimator checks, GridSearchCV and pipelines."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.model_selection import GridSearchCV, GroupKFold
from sklearn.neural_network import MLPRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import FunctionTransformer
from sklearn.utils.estimator_checks import parametrize_with_checks

from neckid.models.sklearn import NeckMLPRegressor


# Every check applies; none is expected to fail (check_array_api_input skips itself
# unless SCIPY_ARRAY_API is set).
@parametrize_with_checks([NeckMLPRegressor(hidden_layer_sizes=(16,), max_iter=30,
                                           learning_rate_init=0.01)])
def test_sklearn_estimator_checks(estimator, check):
    check(estimator)


def _pose_data(small_dataset):
    f = small_dataset.frame
    X = f[["inclination_deg", "orientation_deg"]].to_numpy()
    Y = f[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()
    return X, Y, f["pose_id"].to_numpy()


def test_init_stores_params_only():
    est = NeckMLPRegressor(hidden_layer_sizes=(5, 5, 5), activation="logistic")
    assert not [k for k in vars(est) if k.endswith("_")]
    assert est.get_params()["hidden_layer_sizes"] == (5, 5, 5)
    assert est.set_params(alpha=0.05).alpha == 0.05


def test_grid_search_table_5_3_style(small_dataset):
    """A tiny Table 5.3 grid (hidden sizes x solver x alpha), grouped folds by pose."""
    X, Y, groups = _pose_data(small_dataset)
    grid = GridSearchCV(
        NeckMLPRegressor(activation="logistic", max_iter=40, batch_size="full",
                         learning_rate_init=0.02, random_state=0),
        {"hidden_layer_sizes": [(5, 5), (10, 10)], "solver": ["adam", "sgd"],
         "alpha": [0.0001, 0.05]},
        cv=GroupKFold(n_splits=2), scoring="neg_mean_squared_error")
    grid.fit(X, Y, groups=groups)
    assert len(grid.cv_results_["params"]) == 8
    assert np.isfinite(grid.cv_results_["mean_test_score"]).all()
    assert grid.best_estimator_.predict(X[:3]).shape == (3, 3)


def test_same_seed_same_model_and_a_pipeline(small_dataset):
    X, Y, _ = _pose_data(small_dataset)
    a = NeckMLPRegressor(hidden_layer_sizes=(12,), max_iter=20, random_state=3).fit(X, Y)
    b = NeckMLPRegressor(hidden_layer_sizes=(12,), max_iter=20, random_state=3).fit(X, Y)
    np.testing.assert_array_equal(a.predict(X), b.predict(X))
    sincos = FunctionTransformer(lambda x: np.c_[x[:, :1], np.sin(np.radians(x[:, 1:])),
                                                 np.cos(np.radians(x[:, 1:]))])
    pipe = make_pipeline(sincos, NeckMLPRegressor(hidden_layer_sizes=(32, 32), max_iter=300,
                                                  batch_size="full", learning_rate_init=0.01,
                                                  random_state=0))
    assert pipe.fit(X, Y).score(X, Y) > 0.98


def test_same_parameter_names_as_mlpregressor():
    ours = set(NeckMLPRegressor().get_params())
    theirs = set(MLPRegressor().get_params())
    assert ours - theirs == {"device"}
    table_5_3 = {"hidden_layer_sizes", "activation", "solver", "alpha", "learning_rate"}
    assert table_5_3 <= ours & theirs


@pytest.mark.parametrize("bad", [{"activation": "swish"}, {"solver": "lbfgs"},
                                 {"hidden_layer_sizes": (0,)}, {"alpha": -1.0},
                                 {"batch_size": 0}])
def test_bad_params_raise_value_error(bad):
    X = np.random.default_rng(0).random((20, 2))
    with pytest.raises(ValueError, match=next(iter(bad))):
        NeckMLPRegressor(**bad).fit(X, X[:, 0])


def test_early_stopping_keeps_the_best(small_dataset):
    X, Y, _ = _pose_data(small_dataset)
    est = NeckMLPRegressor(hidden_layer_sizes=(16,), max_iter=500, early_stopping=True,
                           n_iter_no_change=3, tol=0.0, learning_rate_init=0.05,
                           random_state=0).fit(X, Y)
    assert est.n_iter_ < 500
    assert est.best_epoch_ == int(np.nanargmin(est.validation_loss_curve_)) + 1
