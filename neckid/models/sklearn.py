"""The torch MLP as a scikit-learn estimator, for GridSearchCV and pipelines.

:class:`NeckMLPRegressor` takes the parameter names of scikit-learn's
``MLPRegressor`` (the thesis's tool for Table 5.3's grid search), so a grid
written for one runs on the other, and trains with neckid's torch loop
(:func:`neckid.models.trainer.fit_tensors`). Inputs and targets are
standardised inside (the scaling is learned state); prediction is the numpy
forward pass of :func:`neckid.ik.mlp.mlp_forward`.

Differences from MLPRegressor: ``activation`` also accepts ``"elu"``;
``learning_rate`` also accepts ``"cosine"`` and ``"adaptive"`` applies to Adam
too; without early stopping it trains exactly ``max_iter`` epochs (no stop on a
training-loss plateau); the weight initialisation is the same Glorot scheme but
drawn by torch.
"""

from __future__ import annotations

import numbers

import numpy as np
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted

from neckid.ik.mlp import mlp_forward
from neckid.models.features import fit_scaling

try:  # scikit-learn >= 1.6
    from sklearn.utils.validation import validate_data as _validate_data
except ImportError:  # pragma: no cover - older scikit-learn
    def _validate_data(est, X="no_validation", y="no_validation", reset=True, **kw):
        return est._validate_data(X, y, reset=reset, **kw)

__all__ = ["NeckMLPRegressor"]


class NeckMLPRegressor(RegressorMixin, BaseEstimator):
    """A multilayer perceptron regressor trained with torch (thesis Chapter 5).

    Parameters (as scikit-learn's ``MLPRegressor`` unless noted):
        hidden_layer_sizes: tuple of ints, the hidden layer sizes.
        activation: "tanh", "elu" (neckid), "logistic" or "relu".
        solver: "adam" or "sgd" (with ``momentum``).
        alpha: L2 penalty on the weights.
        batch_size: int, "auto" (min(200, n_samples)) or "full".
        learning_rate: "constant", "adaptive" or "cosine" (neckid).
        learning_rate_init: the initial learning rate.
        max_iter: epochs.
        momentum: SGD momentum.
        early_stopping: hold out ``validation_fraction`` of the rows (at random,
            as scikit-learn does) and stop after ``n_iter_no_change`` epochs
            without an improvement of ``tol``; the best weights are kept.
        random_state: None, an int or a RandomState (seeds init and shuffling).
        device: "cpu" (default), "cuda" or "auto".
        verbose: a tqdm progress bar.

    Attributes:
        coefs_, intercepts_: weights (n_in, n_out) and biases per layer, on the
            standardised data (scikit-learn's layout).
        x_mean_, x_scale_, y_mean_, y_scale_: the standardisation.
        loss_curve_, validation_loss_curve_: per-epoch MSE on standardised targets.
        n_iter_, best_epoch_, n_features_in_, n_outputs_.
    """

    #: The one table of allowed values.
    _parameter_constraints: dict = {
        "activation": ("tanh", "elu", "logistic", "relu"),
        "solver": ("adam", "sgd"),
        "learning_rate": ("constant", "adaptive", "cosine"),
        "device": ("cpu", "cuda", "auto"),
    }

    def __init__(self, hidden_layer_sizes=(100,), activation="relu", solver="adam", alpha=0.0001,
                 batch_size="auto", learning_rate="constant", learning_rate_init=0.001,
                 max_iter=200, momentum=0.9, early_stopping=False, validation_fraction=0.1,
                 n_iter_no_change=10, tol=1e-4, random_state=None, device="cpu", verbose=False):
        self.hidden_layer_sizes = hidden_layer_sizes
        self.activation = activation
        self.solver = solver
        self.alpha = alpha
        self.batch_size = batch_size
        self.learning_rate = learning_rate
        self.learning_rate_init = learning_rate_init
        self.max_iter = max_iter
        self.momentum = momentum
        self.early_stopping = early_stopping
        self.validation_fraction = validation_fraction
        self.n_iter_no_change = n_iter_no_change
        self.tol = tol
        self.random_state = random_state
        self.device = device
        self.verbose = verbose

    def __sklearn_tags__(self):
        tags = super().__sklearn_tags__()
        tags.target_tags.multi_output = True
        tags.target_tags.single_output = True
        return tags

    def _more_tags(self):  # scikit-learn < 1.6
        return {"multioutput": True}

    # -- validation ------------------------------------------------------------------------------
    def _check_params(self) -> tuple[int, ...]:
        for key, allowed in self._parameter_constraints.items():
            if getattr(self, key) not in allowed:
                raise ValueError(f"{key}: expected one of {allowed}, got {getattr(self, key)!r}")
        hidden = self.hidden_layer_sizes
        if isinstance(hidden, numbers.Integral):
            hidden = (hidden,)
        hidden = tuple(hidden)
        if not hidden or any(not isinstance(h, numbers.Integral) or h < 1 for h in hidden):
            raise ValueError(f"hidden_layer_sizes: expected positive integers, got {self.hidden_layer_sizes!r}")
        checks = [
            ("alpha", self.alpha, 0.0, False), ("learning_rate_init", self.learning_rate_init, 0.0, True),
            ("momentum", self.momentum, 0.0, False), ("tol", self.tol, 0.0, False),
        ]
        for key, value, lo, strict in checks:
            if not isinstance(value, numbers.Real) or not np.isfinite(value) or (
                    value <= lo if strict else value < lo):
                raise ValueError(f"{key}: expected a finite number {'>' if strict else '>='} {lo}, got {value!r}")
        for key in ("max_iter", "n_iter_no_change"):
            v = getattr(self, key)
            if not isinstance(v, numbers.Integral) or v < 1:
                raise ValueError(f"{key}: expected an integer >= 1, got {v!r}")
        if not (isinstance(self.validation_fraction, numbers.Real) and 0 < self.validation_fraction < 1):
            raise ValueError(f"validation_fraction: expected a number in (0, 1), got {self.validation_fraction!r}")
        bs = self.batch_size
        if bs not in ("auto", "full") and not (isinstance(bs, numbers.Integral) and bs >= 1):
            raise ValueError(f"batch_size: expected 'auto', 'full' or an integer >= 1, got {bs!r}")
        return tuple(int(h) for h in hidden)

    # -- fit / predict --------------------------------------------------------------------------
    def fit(self, X, y):
        """Train on X (n_samples, n_features) and y (n_samples,) or (n_samples, n_outputs)."""
        import torch

        from neckid.models.config_train import EarlyStoppingConfig, TrainerConfig
        from neckid.models.model_mlp import NeckMLP
        from neckid.models.trainer import _auto_threads, _torch_env, fit_tensors, resolve_device

        hidden = self._check_params()
        X, y = _validate_data(self, X, y, multi_output=True, y_numeric=True, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        self._y_1d = y.ndim == 1
        Y = y.reshape(len(y), -1)
        n, k = X.shape[0], Y.shape[1]
        rs = check_random_state(self.random_state)
        seed = int(rs.randint(np.iinfo(np.int32).max))
        idx_train = np.arange(n)
        idx_val = np.arange(0)
        if self.early_stopping:
            n_val = max(1, int(round(self.validation_fraction * n)))
            if n - n_val < 1:
                raise ValueError(f"early_stopping: {n} samples are too few to hold out a validation set")
            perm = rs.permutation(n)
            idx_val, idx_train = np.sort(perm[:n_val]), np.sort(perm[n_val:])
        self.x_mean_, self.x_scale_ = fit_scaling(X[idx_train])
        self.y_mean_, self.y_scale_ = fit_scaling(Y[idx_train])
        z = (X - self.x_mean_) / self.x_scale_
        t = (Y - self.y_mean_) / self.y_scale_
        bs = min(200, len(idx_train)) if self.batch_size == "auto" else self.batch_size
        tc = TrainerConfig(
            optimizer=self.solver, learning_rate=float(self.learning_rate_init),
            lr_schedule=self.learning_rate, momentum=float(self.momentum),
            weight_decay=float(self.alpha), epochs=int(self.max_iter), batch_size=bs,
            early_stopping=EarlyStoppingConfig(enabled=bool(self.early_stopping),
                                               patience=int(self.n_iter_no_change),
                                               min_delta=float(self.tol)),
            seed=seed, deterministic=True, device=self.device, lr_min_delta=float(self.tol),
            lr_patience=int(self.n_iter_no_change))
        arch = {"direction": "regression", "inputs": [f"x{i}" for i in range(X.shape[1])],
                "outputs": [f"y{j}" for j in range(k)], "orientation_encoding": "raw",
                "encoded_inputs": [f"x{i}" for i in range(X.shape[1])],
                "encoded_outputs": [f"y{j}" for j in range(k)], "hidden": list(hidden),
                "activation": self.activation}
        device = resolve_device(self.device)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            model = NeckMLP(arch)
            model.reset_parameters(torch.Generator().manual_seed(seed))
        model = model.to(device)

        def tens(a):
            return torch.as_tensor(np.ascontiguousarray(a)).to(device)

        n_batch = len(idx_train) if bs == "full" else min(int(bs), len(idx_train))
        with _torch_env(_auto_threads(n_batch, model.n_params), True, device):
            loop = fit_tensors(model, tens(z[idx_train]), tens(t[idx_train]),
                               tens(z[idx_val]) if len(idx_val) else None,
                               tens(t[idx_val]) if len(idx_val) else None,
                               tc, name="NeckMLPRegressor", progress=bool(self.verbose))
        ws, bs_ = model.cpu().numpy_layers()
        self.coefs_ = [w.T.copy() for w in ws]
        self.intercepts_ = bs_
        self.loss_curve_ = [h["train_loss"] for h in loop["history"]]
        self.validation_loss_curve_ = [h["val_loss"] for h in loop["history"]]
        self.n_iter_ = int(loop["epochs_run"])
        self.best_epoch_ = int(loop["best_epoch"]) if self.early_stopping else self.n_iter_
        self.n_outputs_ = k
        return self

    def predict(self, X):
        """Predictions, (n_samples,) when fitted on a 1-D y, else (n_samples, n_outputs)."""
        check_is_fitted(self, "coefs_")
        X = _validate_data(self, X, reset=False, dtype=np.float64)
        h = mlp_forward((X - self.x_mean_) / self.x_scale_, self.coefs_, self.intercepts_,
                        self.activation)
        out = h * self.y_scale_ + self.y_mean_
        return out.ravel() if self._y_1d else out
