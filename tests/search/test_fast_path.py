"""The batched fast path against scikit-learn's MLPRegressor (the oracle)."""

import warnings

import numpy as np
import pytest
import torch
from sklearn.exceptions import ConvergenceWarning
from sklearn.neural_network import MLPRegressor

from neckid.search.fast import FitJob, MLPSpec, fit_batched, fit_many, r2_uniform


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(0)
    X = rng.uniform(0, 40, (300, 2))
    Y = np.c_[np.sin(X[:, 0] / 20), np.cos(X[:, 1] / 30), X[:, 0] * X[:, 1] / 1600]
    return X, Y


CASES = [
    dict(hidden_layer_sizes=(6, 4), activation="logistic", solver="adam", alpha=1e-4, max_iter=12),
    dict(hidden_layer_sizes=(5,), activation="logistic", solver="sgd", alpha=0.05,
         learning_rate="adaptive", max_iter=60),
    dict(hidden_layer_sizes=(7,), activation="tanh", solver="sgd", alpha=0.05, max_iter=200),
    dict(hidden_layer_sizes=(8,), activation="relu", solver="adam", alpha=0.05, max_iter=15, batch_size=64),
    # deeper nets: the step's layouts alternate (neckid.search.fast.column_major), some
    # layers keep transposed weights, and a first layer narrower than its inputs and
    # the ones' row takes the transposed gradient product
    dict(hidden_layer_sizes=(6, 9, 5), activation="logistic", solver="adam", alpha=1e-4, max_iter=10),
    dict(hidden_layer_sizes=(4, 7, 3, 5), activation="tanh", solver="sgd", alpha=1e-4,
         learning_rate="adaptive", max_iter=30),
    dict(hidden_layer_sizes=(2, 6), activation="relu", solver="adam", alpha=1e-4, max_iter=10, batch_size=64),
]


@pytest.mark.parametrize("params", CASES)
def test_float64_reproduces_sklearn(data, params):
    X, Y = data
    tr = np.arange(220)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        sk = MLPRegressor(random_state=3, **params).fit(X[tr], Y[tr])
    f = fit_many(X, Y, [FitJob(MLPSpec(random_state=3, **params), tr)], dtype=torch.float64)[0]
    assert f.n_iter == sk.n_iter_
    np.testing.assert_allclose(f.loss_curve, sk.loss_curve_, rtol=1e-9, atol=1e-12)
    for a, b in zip(f.coefs, sk.coefs_):
        np.testing.assert_allclose(a, b, atol=1e-10)
    assert r2_uniform(Y[220:], f.predict(X[220:])) == pytest.approx(sk.score(X[220:], Y[220:]), abs=1e-9)


def test_stack_equals_separate_fits(data):
    """Training in one stack changes nothing: each network as if alone (and stops alone)."""
    X, Y = data
    specs = [MLPSpec(hidden_layer_sizes=(5,), activation="logistic", solver="sgd", alpha=a,
                     learning_rate=lr, max_iter=40, random_state=s)
             for a in (1e-4, 0.05) for lr in ("constant", "adaptive") for s in (0, 1)]
    jobs = [FitJob(s, np.arange(k, 200 + k)) for k, s in enumerate(specs)]
    together = fit_batched(X, Y, jobs, dtype=torch.float64)
    for job, t in zip(jobs, together):
        alone = fit_batched(X, Y, [job], dtype=torch.float64)[0]
        assert alone.n_iter == t.n_iter
        np.testing.assert_allclose(alone.coefs[0], t.coefs[0], atol=1e-12)


def test_mixed_solver_stack_reproduces_sklearn(data):
    """Adam and sgd networks of one shape share a stack (one forward and backward pass),
    each optimizer group with its own fused update: two adam rates, three sgd schedules
    (the constant one read from its adaptive twin), every network stopping on its own.
    Each equals scikit-learn's fit of it alone, and the stack is one stack."""
    from neckid.search.fast import group_key

    X, Y = data
    tr = np.arange(230)
    base = {"hidden_layer_sizes": (6, 5), "activation": "logistic", "max_iter": 60, "tol": 3e-3,
            "n_iter_no_change": 4}
    params = [dict(solver="adam", learning_rate_init=1e-3, alpha=1e-4, random_state=1),
              dict(solver="adam", learning_rate_init=3e-3, alpha=0.05, random_state=2),
              dict(solver="sgd", learning_rate="adaptive", alpha=1e-4, random_state=3),
              dict(solver="sgd", learning_rate="constant", alpha=1e-4, random_state=3),
              dict(solver="sgd", learning_rate="invscaling", learning_rate_init=0.05, alpha=0.05,
                   random_state=4),
              dict(solver="adam", learning_rate_init=1e-3, alpha=0.05, random_state=5)]
    jobs = [FitJob(MLPSpec(**base, **p), tr) for p in params]
    assert len({group_key(j.spec, len(tr)) for j in jobs}) == 1
    together = fit_batched(X, Y, jobs, dtype=torch.float64)
    assert len({f.n_iter for f in together}) > 4        # they leave the stack at different epochs
    for p, f in zip(params, together):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            sk = MLPRegressor(**base, **p).fit(X[tr], Y[tr])
        assert f.n_iter == sk.n_iter_, p
        np.testing.assert_allclose(f.loss_curve, sk.loss_curve_, rtol=1e-9, atol=1e-12)
        for a, b in zip(f.coefs + f.intercepts, sk.coefs_ + sk.intercepts_):
            np.testing.assert_allclose(a, b, atol=1e-10)


def test_float32_close_to_float64(data):
    X, Y = data
    job = FitJob(MLPSpec(hidden_layer_sizes=(10, 10), activation="logistic", max_iter=20, tol=0.0,
                         n_iter_no_change=100), np.arange(250))
    a = fit_batched(X, Y, [job], dtype=torch.float32)[0]
    b = fit_batched(X, Y, [job], dtype=torch.float64)[0]
    np.testing.assert_allclose(a.loss_curve, b.loss_curve, rtol=1e-3)


def test_adam_ignores_the_schedule_like_sklearn(data):
    X, Y = data
    tr = np.arange(250)
    runs = [fit_many(X, Y, [FitJob(MLPSpec(hidden_layer_sizes=(4,), learning_rate=lr, max_iter=30), tr)],
                     dtype=torch.float64)[0] for lr in ("constant", "adaptive")]
    np.testing.assert_array_equal(runs[0].coefs[0], runs[1].coefs[0])


def test_bad_spec_is_refused():
    with pytest.raises(ValueError, match="lbfgs"):
        MLPSpec(solver="lbfgs")
    with pytest.raises(ValueError, match="not supported"):
        MLPSpec.from_params({"early_stopping": True})


def test_constant_sgd_is_read_from_its_adaptive_twin(data):
    """A constant-rate sgd fit is the adaptive fit up to the epoch where the stopping
    rule first fires: read from the twin, it equals the fit trained alone, bit for bit,
    and equals scikit-learn's."""
    X, Y = data
    tr = np.arange(240)
    base = {"hidden_layer_sizes": (6,), "activation": "logistic", "solver": "sgd", "alpha": 1e-4,
            "max_iter": 60, "tol": 3e-3, "n_iter_no_change": 3, "random_state": 2}
    const, adapt = (MLPSpec(learning_rate=lr, **base) for lr in ("constant", "adaptive"))
    other = MLPSpec(learning_rate="constant", **{**base, "random_state": 5})   # no twin: trained
    both = fit_batched(X, Y, [FitJob(adapt, tr), FitJob(const, tr), FitJob(other, tr)], dtype=torch.float64)
    alone = fit_batched(X, Y, [FitJob(const, tr)], dtype=torch.float64)[0]
    assert both[1].spec == const and both[1].n_iter == alone.n_iter < both[0].n_iter
    assert both[1].loss_curve == alone.loss_curve == both[0].loss_curve[:alone.n_iter]
    for a, b in zip(both[1].coefs + both[1].intercepts, alone.coefs + alone.intercepts):
        np.testing.assert_array_equal(a, b)
    assert both[2].n_iter == fit_batched(X, Y, [FitJob(other, tr)], dtype=torch.float64)[0].n_iter
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        sk = MLPRegressor(learning_rate="constant", **base).fit(X[tr], Y[tr])
    assert both[1].n_iter == sk.n_iter_
    np.testing.assert_allclose(both[1].coefs[0], sk.coefs_[0], atol=1e-10)


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_fused_adam_step_is_sklearns_formula(dtype):
    """The one-pass update (torch's fused kernel at bias correction 1) against scikit-learn's
    AdamOptimizer formula in float64 numpy (the oracle): m, v and p agree to the rounding
    of ``dtype``, the same budget the seven-pass torch update (the one it replaces) meets.
    With torch's own step counter the corrections would apply twice: far outside it."""
    import math

    from neckid.search.fast import NO_CORRECTION, _adam_step, _rows

    rng = np.random.default_rng(0)
    G, S, T = 3, 257, 12
    b1, b2, eps, lr = 0.9, 0.999, 1e-8, 1e-3
    P0 = rng.uniform(-0.3, 0.3, (G, S))
    grads = rng.normal(0, 1e-2, (T, G, S)) * rng.uniform(0, 1, (1, G, S))
    P = torch.tensor(P0, dtype=dtype)
    moments = [torch.zeros_like(P), torch.zeros_like(P)]
    Pu, Mu, Vu = P.clone(), torch.zeros_like(P), torch.zeros_like(P)      # seven passes
    Pt, mt = P.clone(), [torch.zeros_like(P), torch.zeros_like(P)]         # torch's counter
    Po, Mo, Vo = P0.copy(), np.zeros_like(P0), np.zeros_like(P0)
    count = torch.tensor(NO_CORRECTION)
    for t in range(1, T + 1):
        g = torch.tensor(grads[t - 1], dtype=dtype)
        step = lr * math.sqrt(1 - b2 ** t) / (1 - b1 ** t)
        _adam_step(*_rows(P, g, *moments), count, step, b1, b2, eps)
        _adam_step(*_rows(Pt, g, *mt), torch.tensor(float(t)), step, b1, b2, eps)
        Mu.mul_(b1).add_(g, alpha=1 - b1)
        Vu.mul_(b2).addcmul_(g, g, value=1 - b2)
        Pu.addcdiv_(Mu, Vu.sqrt().add_(eps), value=-step)
        gd = g.double().numpy()
        Mo = b1 * Mo + (1 - b1) * gd
        Vo = b2 * Vo + (1 - b2) * gd ** 2
        Po = Po - step * Mo / (np.sqrt(Vo) + eps)
    assert float(count) == NO_CORRECTION           # the kernel does not advance the counter
    budget = 2 * T * torch.finfo(dtype).eps        # a few roundings per step, relative to the scale
    for fused, unfused, oracle in ((P, Pu, Po), (moments[0], Mu, Mo), (moments[1], Vu, Vo)):
        scale = np.abs(oracle).max()
        assert np.abs(fused.double().numpy() - oracle).max() <= budget * scale
        assert np.abs(unfused.double().numpy() - oracle).max() <= budget * scale
    assert np.abs(Pt.double().numpy() - Po).max() > 1e3 * budget * np.abs(Po).max()
