"""The fast path against GridSearchCV per configuration, and the one kind of
configuration that does not agree: a chaotic SGD fit, traced on the full Table 5.3 grid.

On the full grid (28,800 samples, 116 batches an epoch) the SGD fits on raw degrees
are chaotic: the fast path's and scikit-learn's loss curves agree to 1e-16 for the
first epochs, then their difference grows about x100 an epoch until it is O(1)
((100,), sgd, constant, alpha 1e-4: mean CV R^2 -0.523 in scikit-learn, -0.961 in
the fast path). scikit-learn's own fit on inputs moved by one ulp departs the same
way (fold 0: R^2 -3.62 vs -4.28). These tests reproduce both halves at CI size.
"""

import warnings

import numpy as np
import pytest
import torch
from sklearn.metrics import r2_score
from sklearn.model_selection import GridSearchCV, KFold
from sklearn.neural_network import MLPRegressor

from neckid.search import grid_config_from_dict, run_grid
from neckid.search.fast import FitJob, MLPSpec, fit_batched

#: the traced kind ((100,) logistic SGD on raw degrees, KFold without shuffling), its
#: adaptive twin, and adam beside them
GRID = {"hidden_layer_sizes": [(100,), (5, 5)], "solver": ["sgd", "adam"],
        "alpha": [0.0001], "learning_rate": ["constant", "adaptive"]}


def _xy(ds):
    X = ds.frame[["inclination_deg", "orientation_deg"]].to_numpy()
    Y = ds.frame[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()
    return X, Y


def test_every_config_equals_gridsearchcv_in_float64(small_grid_dataset):
    cfg = grid_config_from_dict(dict(
        name="t53-small", engine="fast-mlp",
        estimator=dict(activation="logistic", max_iter=25, random_state=0),
        grid={k: [list(v) if isinstance(v, tuple) else v for v in vals] for k, vals in GRID.items()},
        cv=dict(strategy="kfold", n_splits=5), dtype="float64", runner=dict(n_jobs=1)))
    fast = run_grid(cfg, small_grid_dataset, progress=False)
    X, Y = _xy(small_grid_dataset)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gs = GridSearchCV(MLPRegressor(activation="logistic", max_iter=25, random_state=0), GRID,
                          cv=5).fit(X, Y)
    assert list(fast.table["params"].map(lambda p: p["solver"])) == [p["solver"] for p in gs.cv_results_["params"]]
    diff = np.abs(fast.table["mean_test_score"].to_numpy() - gs.cv_results_["mean_test_score"])
    assert diff.max() < 1e-6, dict(zip(fast.table["label"], diff))
    for k in range(5):
        np.testing.assert_allclose(fast.table[f"split{k}_test_score"], gs.cv_results_[f"split{k}_test_score"],
                                   atol=1e-6)


def test_a_chaotic_sgd_fit_departs_from_sklearn_as_sklearn_departs_from_itself(small_grid_dataset):
    """Small batches (many steps) make the traced config chaotic on CI-sized data."""
    X, Y = _xy(small_grid_dataset)
    Xulp = np.nextafter(X, np.inf)
    tr, te = next(iter(KFold(5).split(X)))
    params = dict(activation="logistic", alpha=1e-4, hidden_layer_sizes=(100,), solver="sgd",
                  learning_rate="constant", max_iter=30, random_state=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sk = MLPRegressor(batch_size=16, **params).fit(X[tr], Y[tr])
        sk_ulp = MLPRegressor(batch_size=16, **params).fit(Xulp[tr], Y[tr])
        sk_few = MLPRegressor(**params).fit(X[tr], Y[tr])         # batch "auto": few steps
    fast = fit_batched(X, Y, [FitJob(MLPSpec(batch_size=16, **params), tr)], dtype=torch.float64)[0]
    fast_few = fit_batched(X, Y, [FitJob(MLPSpec(**params), tr)], dtype=torch.float64)[0]
    # the same algorithm: the first epoch agrees to rounding ...
    assert fast.loss_curve[0] == pytest.approx(sk.loss_curve_[0], rel=1e-12)
    # ... and with few steps the scores agree far below 1e-6
    assert abs(r2_score(Y[te], fast_few.predict(X[te])) - sk_few.score(X[te], Y[te])) < 1e-9
    # with many steps rounding is amplified: one ulp of the inputs moves sklearn's own
    # score by as much as the other implementation does
    d_fast = abs(r2_score(Y[te], fast.predict(X[te])) - sk.score(X[te], Y[te]))
    d_ulp = abs(sk_ulp.score(Xulp[te], Y[te]) - sk.score(X[te], Y[te]))
    assert d_fast > 1e-3 and d_ulp > 1e-3
    rel = np.abs(np.asarray(fast.loss_curve[:10]) - sk.loss_curve_[:10]) / np.asarray(sk.loss_curve_[:10])
    assert rel[0] < 1e-12 and rel.max() > 1e3 * max(rel[0], 1e-16)   # exponential growth
