"""Many scikit-learn ``MLPRegressor`` fits at once: batched networks in torch.

The thesis's hyper-parameter search (Section 5.4.3, Table 5.3) is scikit-learn's
``GridSearchCV`` over ``MLPRegressor``: 16 configurations x k folds, each a
separate, small, single-threaded numpy training. This module trains all the
networks that share an architecture and a training-set size as *one* stack,
whatever their solver: the weights of G networks are (G, fan_in, fan_out) tensors,
one ``torch.bmm`` runs every network's batch, and one fused update per optimizer
group (the adam networks, the sgd networks) moves all of them. Nothing is shared
between the networks but the arithmetic.

What is reproduced from ``MLPRegressor`` (read from scikit-learn's
``_multilayer_perceptron.py`` and ``_stochastic_optimizers.py``; re-implemented):

* Glorot-uniform init, bound sqrt(6 / (fan_in + fan_out)) (sqrt(2 / ...) for
  ``logistic``), coefficients then intercepts, layer by layer, drawn from
  ``numpy.random.RandomState(random_state)``; the same generator then shuffles the
  sample order each epoch (``sample_idx = sample_idx[rs.shuffle(arange(n))]``), so in
  float64 the fits match scikit-learn's to rounding (tested per configuration and
  fold against ``GridSearchCV``). Where a fit is chaotic, rounding is all it takes
  to part: see "Chaotic fits" below.
* Identity output, squared loss 0.5 * mean((y - p)^2) over samples and outputs, plus
  the L2 term 0.5 * alpha * ||W||^2 / batch_size per batch; gradients
  (a^T delta + alpha W) / batch_size with delta = p - y (as scikit-learn: the gradient
  is that of the per-sample sum over outputs).
* ``batch_size="auto"`` = min(200, n); ``gen_batches`` (last batch smaller).
* adam (beta 0.9/0.999, eps 1e-8, bias correction folded into the step size) and
  sgd with momentum 0.9 and Nesterov's update; ``learning_rate`` ``constant``,
  ``invscaling`` (sgd) and ``adaptive`` (sgd: divide by 5 when the training loss
  stalls, stop below 1e-6). For adam, ``adaptive`` is the same as ``constant``
  (scikit-learn's Adam optimizer ignores the schedule): so it is here.
* Stopping: the epoch's mean training loss must improve by ``tol`` (1e-4) within
  ``n_iter_no_change`` (10) epochs, at most ``max_iter`` (200) epochs. A stopped
  network leaves its stack while the rest keeps training. An sgd ``constant`` fit
  is the ``adaptive`` fit until that rule first fires (:func:`constant_twins`).
* Scores: R^2 averaged uniformly over the outputs (``MLPRegressor.score``).

Chaotic fits: on the Table 5.3 grid (28,800 raw-degree samples, 116 batches an
epoch, KFold without shuffling) the logistic SGD fits are chaotic. In float64 the two
implementations' loss curves agree to 1e-15 for the first epochs, then their relative
difference grows about x100 an epoch until the fits are unrelated; scikit-learn's own
fit on inputs moved by one ulp (``np.nextafter``) parts from it in the same way and at
the same epochs. Measured for ((100,), sgd, alpha 1e-4), constant and adaptive, run
as a grid of their own: the float64 curves part (relative 1e-9) at epochs 8 - 11 on
the five folds, the one-ulp refit's at 8 - 10, float32's at epoch 1 (3e-8, its
rounding); fold 0 of ``constant`` is 4e-16 apart at epoch 5, 2e-9 at 8, 2e-3 at 10.
The mean CV R^2 of ``constant`` is then -0.513 in scikit-learn, -0.655 one ulp
away, -0.729 here in float64 and -0.723 in float32; of ``adaptive``, -0.077,
+0.106, -0.023 and +0.113. These are draws of one chaotic spread, and they move with
anything that rounds otherwise. In the full grid, where other networks share the
stack's batched products, the same float32 fits scored -0.327 and -0.042, and
scikit-learn itself -0.523 and +0.039, on an earlier machine with the same library
versions; on the machine of the figures above scikit-learn gives -0.513 with one BLAS
thread or two, in process and in joblib's workers alike (presumably the BLAS
kernels, which OpenBLAS chooses by CPU). No implementation that
does not repeat numpy's floating-point operations in numpy's order, on the same
kernels, can reproduce such a fit; ``neckid bench train`` names every configuration
that parts, with both loss curves and the one-ulp control. The Adam fits are not
chaotic and agree. Float64 is no cure, so the float32 search keeps every
configuration in float32.

Why this loop is not :mod:`neckid.models.trainer`'s (``torch.optim`` and
``torch.optim.lr_scheduler``): it must repeat scikit-learn's arithmetic, which
differs from torch's Adam (epsilon added to sqrt(v) before the bias correction,
not after) and SGD (the velocity carries the learning rate, so ``adaptive`` and
``invscaling`` change steps differently), and every network of a stack keeps its
own learning rate and stopping epoch, where a torch optimizer and scheduler hold
one rate per parameter group. The torch trainer's networks are stacked with
:class:`neckid.models.model_mlp.StackedMLP` instead.

The arithmetic is scikit-learn's operation for operation except where the result is
the same to rounding: the gradient is written already scaled (see :func:`fit_batched`),
the Adam update is torch's fused kernel held at bias correction 1 with scikit-learn's
step size (:func:`_adam_step`: the same formula, one pass instead of seven), the SGD
update torch's fused momentum kernel with the rates folded into the gradient
(:func:`_sgd_step`: one pass instead of five), and the L2
and error sums are norms squared in float64. The float32 and float64 paths are one
code: float64 still reproduces scikit-learn's loss curves to 1e-9 and weights to 1e-10
(tests/search/test_fast_path.py).

Not reproduced: ``early_stopping=True`` (the validation split), ``lbfgs``,
sample weights. ``dtype=torch.float32`` is the fast default for searches (the
same algorithm in single precision: scores agree with float64 to a few 1e-4);
``float64`` reproduces scikit-learn's numbers.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

if TYPE_CHECKING:
    import torch

from neckid.ik.mlp import mlp_forward

__all__ = [
    "FitJob",
    "FittedMLP",
    "MLPSpec",
    "constant_twins",
    "fit_batched",
    "fit_many",
    "group_key",
    "opt_key",
    "predict_mlp",
    "r2_uniform",
    "stack_plan",
    "stack_seconds",
]

ACTIVATIONS = ("identity", "logistic", "tanh", "relu")
SOLVERS = ("sgd", "adam")
SCHEDULES = ("constant", "invscaling", "adaptive")


@dataclass(frozen=True)
class MLPSpec:
    """The ``MLPRegressor`` parameters this path honours (scikit-learn names and defaults)."""

    hidden_layer_sizes: tuple[int, ...] = (100,)
    activation: str = "relu"
    solver: str = "adam"
    alpha: float = 0.0001
    batch_size: int | str = "auto"
    learning_rate: str = "constant"
    learning_rate_init: float = 0.001
    power_t: float = 0.5
    max_iter: int = 200
    shuffle: bool = True
    random_state: int = 0
    tol: float = 1e-4
    momentum: float = 0.9
    nesterovs_momentum: bool = True
    n_iter_no_change: int = 10
    beta_1: float = 0.9
    beta_2: float = 0.999
    epsilon: float = 1e-8

    def __post_init__(self) -> None:
        hls = self.hidden_layer_sizes
        hls = (int(hls),) if isinstance(hls, (int, np.integer)) else tuple(int(h) for h in hls)
        if not hls or min(hls) <= 0:
            raise ValueError(f"hidden_layer_sizes: positive sizes expected, got {self.hidden_layer_sizes!r}")
        object.__setattr__(self, "hidden_layer_sizes", hls)
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"activation: one of {ACTIVATIONS}, got {self.activation!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"solver: one of {SOLVERS} (lbfgs is not batched), got {self.solver!r}")
        if self.learning_rate not in SCHEDULES:
            raise ValueError(f"learning_rate: one of {SCHEDULES}, got {self.learning_rate!r}")
        if self.random_state is None:
            raise ValueError("random_state: an int is required (searches are seeded)")

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> "MLPSpec":
        """From ``MLPRegressor`` keyword arguments; unknown keys are an error."""
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(params) - known)
        if unknown:
            raise ValueError(f"MLPRegressor parameter(s) not supported by the fast path: {unknown}")
        return cls(**params)

    def to_params(self) -> dict[str, Any]:
        d = asdict(self)
        d["hidden_layer_sizes"] = list(self.hidden_layer_sizes)
        return d


@dataclass
class FittedMLP:
    """One trained network: scikit-learn's ``coefs_``/``intercepts_`` layout (fan_in, fan_out)."""

    spec: MLPSpec
    coefs: list[np.ndarray]
    intercepts: list[np.ndarray]
    loss_curve: list[float]
    n_iter: int
    fit_time_s: float = 0.0

    def predict(self, X: np.ndarray) -> np.ndarray:
        return predict_mlp(self.coefs, self.intercepts, self.spec.activation, X)


@dataclass(frozen=True)
class FitJob:
    """One network to train: its spec and the rows of (X, Y) it trains on."""

    spec: MLPSpec
    train_idx: np.ndarray
    tag: Any = None
    test_idx: np.ndarray | None = field(default=None, compare=False)


def group_key(spec: MLPSpec, n_train: int) -> tuple:
    """Jobs with equal keys share one stack: the same shapes and batch schedule.

    The solver is not in the key: adam and sgd networks of one shape share the
    forward and backward passes (one ``bmm`` per layer for all of them), and each
    optimizer group of the stack (:func:`opt_key`) takes its own fused update.
    """
    bs = min(200, n_train) if spec.batch_size == "auto" else int(np.clip(spec.batch_size, 1, n_train))
    return (spec.hidden_layer_sizes, spec.activation, n_train, bs, spec.max_iter, spec.shuffle)


#: the activations one step of a stack may hold (bytes) for the adam and sgd networks of
#: one shape to share it: measured on the Table 5.3 grid (float32, batch 200, one
#: thread), one stack of both solvers took 0.85x the CPU time of two stacks for (5, 5)
#: and about 0.9x for (10, 10) (0.4 MB), but 1.16x for (100,) (1.7 MB) and 1.2x for
#: (50, 100, 50) (3.3 MB): past the core's L2 cache (1.25 MB on the machine measured) a
#: bigger stack loses more to memory traffic than it saves in calls
MERGE_BYTES = 1 << 20


def stack_plan(X_shape: tuple[int, int], jobs: Sequence[FitJob], itemsize: int = 4) -> list[list[int]]:
    """Which jobs train together: indices per stack, one stack per :func:`group_key`,
    split by solver where the stack's activations per step (trained networks x batch x
    units x ``itemsize``) would pass :data:`MERGE_BYTES`. The split changes no number:
    every network's arithmetic is its own (tests/search/test_fast_path.py)."""
    n_features, n_outputs = X_shape
    groups: dict[tuple, list[int]] = {}
    for i, j in enumerate(jobs):
        groups.setdefault(group_key(j.spec, len(j.train_idx)), []).append(i)
    plan = []
    for key, idxs in groups.items():
        hidden, bs = key[0], key[3]
        trained = len(idxs) - len(constant_twins([jobs[i] for i in idxs]))
        units = n_features + sum(hidden) + n_outputs
        by_solver: dict[str, list[int]] = {}
        for i in idxs:
            by_solver.setdefault(jobs[i].spec.solver, []).append(i)
        if len(by_solver) > 1 and trained * bs * units * itemsize > MERGE_BYTES:
            plan.extend(by_solver.values())
        else:
            plan.append(idxs)
    return plan


#: the cost model of one step of a stack (float32, batch 200, one thread), fitted to
#: the Table 5.3 grid's stacks: a fixed cost per step (the ~45 torch calls; all of a
#: (5, 5) stack's time), plus per network a cost per weight (the products) and per
#: hidden unit (the activations and their derivatives over the batch)
STEP_S, WEIGHT_S, UNIT_S = 280e-6, 23e-9, 0.49e-6


def stack_seconds(jobs: Sequence[FitJob], n_features: int, n_outputs: int) -> float:
    """Modelled seconds of one stack (:data:`STEP_S`), every network taken to run
    ``max_iter`` epochs: for packing the stacks onto the cores, largest first."""
    spec = jobs[0].spec
    n = len(jobs[0].train_idx)
    bs = group_key(spec, n)[3]
    units = [n_features, *spec.hidden_layer_sizes, n_outputs]
    weights = sum(a * b for a, b in zip(units[:-1], units[1:]))
    trained = len(jobs) - len(constant_twins(jobs))
    steps = math.ceil(n / bs) * spec.max_iter
    return steps * (STEP_S + trained * (WEIGHT_S * weights + UNIT_S * sum(spec.hidden_layer_sizes)) * bs / 200)


def opt_key(spec: MLPSpec) -> tuple:
    """The optimizer constants one fused update call shares: adam's rate and betas
    (its step size lr sqrt(1 - b2^t) / (1 - b1^t) is one scalar per call), sgd's momentum
    (the sgd rates are per network, folded into the gradient: :func:`_sgd_step`)."""
    if spec.solver == "adam":
        return ("adam", spec.learning_rate_init, spec.beta_1, spec.beta_2, spec.epsilon)
    return ("sgd", spec.momentum, spec.nesterovs_momentum)


def predict_mlp(coefs: Sequence[np.ndarray], intercepts: Sequence[np.ndarray], activation: str,
                X: np.ndarray) -> np.ndarray:
    """Forward pass of a scikit-learn-layout MLP (identity output), float64: the
    project's one numpy forward pass, :func:`neckid.ik.mlp.mlp_forward`."""
    return mlp_forward(np.asarray(X, dtype=np.float64), coefs, intercepts, activation)


def r2_uniform(y_true: np.ndarray, y_pred: np.ndarray) -> float:
    """R^2 averaged uniformly over outputs: ``sklearn.metrics.r2_score`` (``MLPRegressor.score``)."""
    from sklearn.metrics import r2_score

    return float(r2_score(y_true, y_pred, multioutput="uniform_average"))


def _glorot(rs: np.random.RandomState, fan_in: int, fan_out: int, activation: str):
    factor = 2.0 if activation == "logistic" else 6.0
    bound = math.sqrt(factor / (fan_in + fan_out))
    W = rs.uniform(-bound, bound, (fan_in, fan_out))
    b = rs.uniform(-bound, bound, fan_out)
    return W, b


class _Stack:
    """The parameters of G networks as one flat (G, P) tensor: the first layer's biases,
    every layer's weights, then the other layers' biases.

    Layer ``i``'s weights ``W[i]`` (G, fan_in, fan_out) and biases ``B[i]`` (G, 1, fan_out)
    are views of it, and the gradients and optimizer moments are tensors of the same
    layout: an update step is a handful of whole-stack operations, not a few per layer
    (scikit-learn's updates are elementwise, so the layout changes no number), and the
    L2 norm of every network's weights is one row-wise norm reduction over
    ``[:, weights]``. The first layer's biases sit just before its weights, so
    ``W0aug`` (G, 1 + n_in, fan_out) is one contiguous matrix, biases as its row 0: with
    a column of ones before the inputs, one product gives the first layer's output with
    its bias, and one product its weight and bias gradients (the bias gradient, a sum of
    the errors, is the ones column's row). A layer marked ``transposed`` stores its
    weights as (fan_out, fan_in) rows, ``W[i]`` then a transposed view (any layer but
    the first): the updates and the norm read them in any order.
    """

    def __init__(self, units: Sequence[int], transposed: Sequence[bool] | None = None) -> None:
        self.units = list(units)
        shapes = list(zip(self.units[:-1], self.units[1:]))
        self.transposed = [False] * len(shapes) if transposed is None else [bool(t) for t in transposed]
        if self.transposed[0]:
            raise ValueError("the first layer's weights stay (n_in, fan_out): [b0; W0] is one matrix")
        first = shapes[0][1]
        self._b_at, self._w_at, at = [(0, first)], [], first
        for a, b in shapes:
            self._w_at.append((at, a, b))
            at += a * b
        self.weights = slice(first, at)
        for _, b in shapes[1:]:
            self._b_at.append((at, b))
            at += b
        self.size = at

    def order(self, coefs: Sequence[np.ndarray], intercepts: Sequence[np.ndarray]) -> np.ndarray:
        """One network's scikit-learn-layout parameters as a row of this layout."""
        return np.concatenate([intercepts[0], *((w.T if t else w).ravel() for w, t in zip(coefs, self.transposed)),
                               *intercepts[1:]])

    def W0aug(self, t: torch.Tensor) -> torch.Tensor:
        a, b = self.units[0], self.units[1]
        return t[:, :(1 + a) * b].view(-1, 1 + a, b)

    def W(self, t: torch.Tensor) -> list[torch.Tensor]:
        """Each layer's (G, fan_in, fan_out) weights: a view, transposed where stored so."""
        return [t[:, o:o + a * b].view(-1, b, a).mT if tr else t[:, o:o + a * b].view(-1, a, b)
                for (o, a, b), tr in zip(self._w_at, self.transposed)]

    def B(self, t: torch.Tensor) -> list[torch.Tensor]:
        return [t[:, o:o + b].view(-1, 1, b) for o, b in self._b_at]


@dataclass
class _StepPlan:
    """What one step of a stack touches, but the batch's inputs and targets: every
    product's output buffer and every product's operands, as views in the layouts of
    :func:`column_major`, built once per stack size and batch size.

    Layer ``i`` maps boundary ``i`` to ``i + 1``. ``Z[i]`` is its output (after the
    activation; in place of the last, the output error), stored in boundary ``i + 1``'s
    layout; ``D[i]`` (``i`` >= 1) the error at its input, in boundary ``i``'s. The
    operand pairs are ``torch.bmm``'s: ``fwd[i]`` gives ``Z[i]`` before its bias
    ``bias[i]``, ``delta[i]`` gives ``D[i]``; ``grad[i]`` is (X, Y, T, Tw): T = X Y is the
    weight gradient or its transpose (:func:`_grad_rows_in`) and ``Tw`` its logical
    (fan_in, fan_out) weight part; in layer 0, X or Y is None: the batch's inputs.
    ``bsum[i]``: the batch dimension of ``Z``/``D`` and the bias gradient's view.
    """

    Z: list
    D: list
    W0f: Any
    fwd: list
    bias: list
    delta: list
    bsum: list
    grad: list
    grad0_bias: Any

    @classmethod
    def build(cls, cm: Sequence[bool], units: Sequence[int], nb: int, G: int, dtype: Any, W0: Any,
              W: Sequence[Any], B: Sequence[Any], GW: Sequence[Any], GB: Sequence[Any]) -> "_StepPlan":
        import torch

        if not cm[0]:
            raise ValueError("the step takes its inputs column-major (column_major)")
        L = len(units) - 1

        def store(j: int) -> torch.Tensor:   # a (nb, units[j]) matrix of each network
            return torch.empty((G, units[j], nb) if cm[j] else (G, nb, units[j]), dtype=dtype)

        def lg(t: torch.Tensor, j: int) -> torch.Tensor:    # its (nb, units[j]) view
            return t.mT if cm[j] else t

        def lgT(t: torch.Tensor, j: int) -> torch.Tensor:   # its (units[j], nb) view
            return t if cm[j] else t.mT

        Z = [store(i + 1) for i in range(L)]
        D: list = [None] + [store(i) for i in range(1, L)]
        err = [Z[L - 1] if i == L - 1 else D[i + 1] for i in range(L)]   # at layer i's output
        fwd: list = [None]
        bias: list = [None]
        delta: list = [None]
        bsum: list = [None]
        for i in range(1, L):
            fwd.append((W[i].mT, lgT(Z[i - 1], i)) if cm[i + 1] else (lg(Z[i - 1], i), W[i]))
            bias.append(B[i].mT if cm[i + 1] else B[i])
            delta.append((W[i], lgT(err[i], i + 1)) if cm[i] else (lg(err[i], i + 1), W[i].mT))
            bsum.append((2, GB[i].mT) if cm[i + 1] else (1, GB[i]))
        grad = []
        grad0_bias = None
        for i in range(L):
            fan_in, fan_out = units[i] + (i == 0), units[i + 1]   # layer 0: the ones' row too
            a = Z[i - 1] if i else None
            if _grad_rows_in(fan_in, fan_out, cm[i], cm[i + 1]):
                T = torch.empty(G, fan_in, fan_out, dtype=dtype)
                X, Y = (lgT(a, i) if i else None), lg(err[i], i + 1)
                Tw, Tb = (T[:, 1:], T[:, :1]) if i == 0 else (T, None)
            else:
                T = torch.empty(G, fan_out, fan_in, dtype=dtype)
                X, Y = lgT(err[i], i + 1), (lg(a, i) if i else None)
                Tw, Tb = (T[:, :, 1:].mT, T[:, :, :1].mT) if i == 0 else (T.mT, None)
            grad.append((X, Y, T, Tw))
            grad0_bias = Tb if i == 0 else grad0_bias
        return cls(Z, D, W0.mT if cm[1] else W0, fwd, bias, delta, bsum, grad, grad0_bias)


#: torch's Adam step count at which its bias corrections 1 - beta^t are exactly 1 in
#: float64 (beta^(2^40) underflows to 0 for every beta < 1 - 1e-10)
NO_CORRECTION = 2.0 ** 40


def column_major(units: Sequence[int]) -> list[bool]:
    """Which of a step's matrices are stored column-major: for each layer boundary ``j``
    (the inputs, every hidden layer, the outputs), whether the batch's (nb, units[j])
    activations and errors live as (G, units[j], nb) tensors rather than (G, nb, units[j]).

    The layout changes no formula, only which dimension a product's kernel runs along:
    a product with its output column-major is computed as its transpose. Measured per
    product on the Table 5.3 grid's shapes (float32, batch 200, stacks of 10, one
    thread, MKL's batched sgemm): a product whose second operand is column-major (a
    transposed view) is the slow one, up to 2x for the weight gradients, and an output
    100 or 50 wide wastes fewer vector lanes as the batch's 200 than as its width. The
    rule that follows: the inputs and the first hidden layer column-major, then the
    hidden layers alternate, so that of every hidden-to-hidden layer's three products
    (forward, error, weight gradient) none has both operands in the slow order, and the
    outputs as the last hidden layer. Per step, the products and the decay's writes
    (with each layer's weights stored as its gradient product writes them, see
    :class:`_Stack`) against all row-major: (50, 100, 50) 1.21 ms against 1.50, (50, 50,
    50) 0.72 against 0.87, (100,) 0.12 against 0.21 (the thin output layer's three
    products run 2 - 4x faster with the batch as their long side).

    It is a rule of the architecture alone, never of timings taken at run time: the
    layout sets the order of float32 sums inside the products, so the same seed must
    give the same layout.
    """
    L = len(units) - 1
    cm = [True] + [j % 2 == 1 for j in range(1, L)]
    return cm + [cm[-1]]


def _grad_rows_in(fan_in: int, fan_out: int, cm_in: bool, cm_out: bool) -> bool:
    """Whether layer's weight gradient is computed as a^T delta, (fan_in, fan_out) (else as
    its transpose delta^T a): the product whose second operand is row-major, and where
    both are alike, the one with the wider output rows (see :func:`column_major`)."""
    if cm_in != cm_out:
        return cm_in
    return fan_out >= fan_in


def _adam_step(P: Sequence[torch.Tensor], GR: Sequence[torch.Tensor], M: Sequence[torch.Tensor],
               V: Sequence[torch.Tensor], count: torch.Tensor, step: float, b1: float, b2: float,
               eps: float) -> None:
    """scikit-learn's Adam update of the whole stack, in one fused pass (``AdamOptimizer``):

        m = b1 m + (1 - b1) g,  v = b2 v + (1 - b2) g^2,
        p -= step * m / (sqrt(v) + eps),  step = lr sqrt(1 - b2^t) / (1 - b1^t).

    ``torch._fused_adam_`` computes p -= (lr / bc1) m / (sqrt(v) / sqrt(bc2) + eps) with
    bc = 1 - beta^t from its step counter. The two differ only in where epsilon meets the
    bias correction: scikit-learn's step equals torch's with eps_t = eps / sqrt(bc2),
    since lr sqrt(bc2) / bc1 * m / (sqrt(v) + eps) = (lr / bc1) m / (sqrt(v) / sqrt(bc2)
    + eps / sqrt(bc2)). Simpler and exact: hold torch's counter at
    :data:`NO_CORRECTION`, where bc1 = bc2 = 1 exactly, and pass scikit-learn's step
    size as the rate (``count`` holds the constant, a float32 scalar tensor, as torch's
    optimizers keep their step counts): the kernel then computes scikit-learn's formula term for term
    (its first moment as a lerp, m + (1 - b1) (g - m): the same value to rounding).
    One pass instead of the seven of mul_/add_/mul_/addcmul_/sqrt/add_/addcdiv_.

    The arguments are lists of tensors, one network's row each (:func:`_rows`): the
    kernel's vector body and scalar tail round differently, and which elements fall in
    the tail depends on the tensor's length, so a row per network keeps every network's
    update independent of the stack it is in (the constant twins of
    :func:`constant_twins` are read bit for bit; a whole (G, P) tensor gave 1-ulp
    differences between a network stacked and alone).
    """
    import torch

    torch._fused_adam_(list(P), list(GR), list(M), list(V), [], [count] * len(P), lr=step, beta1=b1,
                       beta2=b2, weight_decay=0.0, eps=eps, amsgrad=False, maximize=False)


def _rows(*tensors: torch.Tensor) -> list[tuple[torch.Tensor, ...]]:
    """Each (G, P) tensor as its G rows (views), for the fused updates."""
    return [t.unbind(0) for t in tensors]


def _sgd_step(P: Sequence[torch.Tensor], GR: Sequence[torch.Tensor], VEL: Sequence[torch.Tensor],
              momentum: float, nesterov: bool) -> None:
    """scikit-learn's momentum update of the whole stack in one fused pass
    (``SGDOptimizer``): v = momentum v - lr g, then p += momentum v - lr g (Nesterov) or
    p += v, with ``GR`` holding lr * g (each network's own rate, folded into the gradient).

    ``torch._fused_sgd_`` at rate 1 and no dampening keeps b = momentum b + GR and does
    p -= GR + momentum b (Nesterov) or p -= b: with b = -v that is the same update, term
    for term (a negation is exact). torch's rate cannot hold a rate per network, so it is 1
    and the rates live in ``GR``; ``VEL`` holds b = -v. Lists of rows as in :func:`_adam_step`.
    """
    import torch

    torch._fused_sgd_(list(P), list(GR), list(VEL), weight_decay=0.0, momentum=momentum, lr=1.0, dampening=0.0,
                      nesterov=nesterov, maximize=False, is_first_step=False)


def constant_twins(jobs: Sequence[FitJob]) -> dict[int, int]:
    """``{j: a}``: sgd job ``j`` with ``learning_rate="constant"`` whose fit is a prefix of
    job ``a``'s, the same spec and rows with ``learning_rate="adaptive"``.

    In ``MLPRegressor`` the two schedules keep the same rate and take the same steps
    until the stopping rule first fires (``n_iter_no_change`` epochs without a ``tol``
    improvement): there ``constant`` stops and ``adaptive`` divides its rate by 5 and
    goes on (``SGDOptimizer.trigger_stopping``). So the constant fit is the adaptive
    fit's state at the end of that epoch (or at ``max_iter`` if the rule never fires),
    operation for operation: it is read from the adaptive network, not trained twice.
    """
    adaptive: dict[tuple, int] = {}
    for a, job in enumerate(jobs):
        if job.spec.solver == "sgd" and job.spec.learning_rate == "adaptive":
            adaptive.setdefault((job.spec, np.asarray(job.train_idx).tobytes()), a)
    twins = {}
    for j, job in enumerate(jobs):
        if job.spec.solver == "sgd" and job.spec.learning_rate == "constant":
            a = adaptive.get((replace(job.spec, learning_rate="adaptive"), np.asarray(job.train_idx).tobytes()))
            if a is not None:
                twins[j] = a
    return twins


def _streams(states: Sequence[np.random.RandomState]) -> tuple[list[np.random.RandomState], np.ndarray]:
    """The distinct generator states among ``states``: one generator per state, and the
    index of each network's. Equal states draw equal shuffles from then on."""
    reps: dict[tuple, int] = {}
    streams, of = [], []
    for rs in states:
        _, keys, pos, has_gauss, gauss = rs.get_state()
        k = reps.setdefault((keys.tobytes(), pos, has_gauss, gauss), len(streams))
        if k == len(streams):
            streams.append(rs)
        of.append(k)
    return streams, np.asarray(of, dtype=np.int64)


def _epoch_order(train_idx: np.ndarray, sample_idx: np.ndarray, stream_of: np.ndarray) -> np.ndarray:
    """Each network's training rows in its epoch's order: ``train_idx[g][sample_idx[s]]``
    with ``s`` its stream; one gather per stream."""
    if len(sample_idx) == 1:
        return np.take(train_idx, sample_idx[0], axis=1)
    order = np.empty_like(train_idx)
    for k in np.unique(stream_of):
        rows = np.flatnonzero(stream_of == k)
        order[rows] = np.take(train_idx[rows], sample_idx[k], axis=1)
    return order


def fit_batched(X: np.ndarray, Y: np.ndarray, jobs: Sequence[FitJob], *, dtype: Any = None,
                progress: Any = None) -> list[FittedMLP]:
    """Train jobs that share :func:`group_key` as one stack of networks.

    An sgd job with ``learning_rate="constant"`` whose ``"adaptive"`` twin (same spec
    otherwise, same rows) is among the jobs is not trained: its fit is the twin's
    state when the stopping rule first fires (:func:`constant_twins`).

    Networks that stop (the ``tol``/``n_iter_no_change`` rule) leave the stack, so
    the work done is the sum of the epochs each network runs, as in scikit-learn.

    One step is, for the whole stack: per layer one ``bmm``, the bias add (none in
    the first layer, whose bias is the weight row of a ones column before the inputs,
    :class:`_Stack`) and the in-place activation forward; the output error scaled once
    by c (1 / batch for adam, lr / batch for sgd: the gradient is linear in it, so the
    backward pass writes c * gradient and no pass over the parameters rescales it);
    per layer one ``bmm`` and one ``addcmul`` writing c * (a^T delta + alpha W) into
    the flat gradient, one sum (bias gradients; the first layer's come out of its
    product) and one ``bmm`` plus the in-place derivative backward; then the update on
    the flat tensors: adam in one fused pass (:func:`_adam_step`), sgd too
    (:func:`_sgd_step`). Every product writes into buffers allocated once per stack
    size and batch size: the same memory each step, warm in the caches (a fresh
    tensor per product lands elsewhere on the heap), and every activation and error is
    stored in the layout of :func:`column_major` (some as (units, batch), the inputs
    too), which picks each product's faster kernel (:class:`_StepPlan`).
    No value leaves the stack during an epoch (the error and weight norms accumulate
    per batch and are squared and summed in float64 once per epoch).

    The products are most of the time: on the Table 5.3 grid's (50, 100, 50) stack of
    10 networks the ``bmm`` calls take about two thirds of the CPU time of a fit; the
    small stacks ((5, 5), (10, 10)) are bound by the ~30 torch calls of a step, hence
    the views built once per change of the stack (:class:`_StepPlan`).
    float32 and float64 run the same code: the fused update keeps float64 within the
    tests' 1e-9 of scikit-learn's loss curves.

    Args:
        X: inputs, shape (n, n_features); Y: targets, shape (n, n_outputs).
        jobs: networks to train; all must have the same :func:`group_key`.
        dtype: torch dtype (default float32).
        progress: optional callable ``progress(n_epochs)`` called once per epoch.

    Returns:
        One :class:`FittedMLP` per job, in order.
    """
    import time

    t0 = time.perf_counter()
    if not jobs:
        return []
    twins = constant_twins(jobs)
    trained = [j for j in range(len(jobs)) if j not in twins]
    at = {j: i for i, j in enumerate(trained)}
    fitted, first = _fit_stack(X, Y, [jobs[j] for j in trained], dtype, progress,
                               {at[a] for a in twins.values()})
    per = (time.perf_counter() - t0) / len(jobs)
    out = []
    for j, job in enumerate(jobs):
        f = first[at[twins[j]]] if j in twins else fitted[at[j]]
        out.append(replace(f, spec=job.spec, fit_time_s=per))
    return out


def _fit_stack(X: np.ndarray, Y: np.ndarray, jobs: Sequence[FitJob], dtype: Any, progress: Any,
               snap: set[int]) -> tuple[list[FittedMLP], dict[int, FittedMLP]]:
    """:func:`fit_batched` without the twins: the fitted jobs, and for the jobs ``snap``
    their state at the end of the epoch where the stopping rule first fired (or at
    their last epoch)."""
    import torch

    dtype = torch.float32 if dtype is None else dtype
    n_train = len(jobs[0].train_idx)
    key = group_key(jobs[0].spec, n_train)
    for j in jobs:
        if group_key(j.spec, len(j.train_idx)) != key:
            raise ValueError("fit_batched: jobs differ in architecture/size/batches; use fit_many")
    hidden, activation, n, bs, max_iter, do_shuffle = key
    X = np.asarray(X, float)
    Y = np.asarray(Y, float)
    if Y.ndim == 1:
        Y = Y[:, None]
    G = len(jobs)
    units = [X.shape[1], *hidden, Y.shape[1]]
    L = len(units) - 1
    n_out = units[-1]
    flush = torch.set_flush_denormal(True)  # denormals in saturated units slow the CPU 10x

    # Init exactly as MLPRegressor: one RandomState per network, init then shuffles.
    states = [np.random.RandomState(j.spec.random_state) for j in jobs]
    cm = column_major(units)
    # a layer's weights stored as its gradient product writes them, so that the decay's
    # addcmul runs over three alike tensors (a transposed operand costs it 2 - 5x)
    layout = _Stack(units, [i > 0 and not _grad_rows_in(units[i], units[i + 1], cm[i], cm[i + 1])
                            for i in range(L)])
    init = np.empty((G, layout.size))
    for g, rs in enumerate(states):
        drawn = [_glorot(rs, units[i], units[i + 1], activation) for i in range(L)]
        init[g] = layout.order([w for w, _ in drawn], [b for _, b in drawn])
    P = torch.tensor(init, dtype=dtype)           # parameters (G, size)
    GR = torch.zeros_like(P)                       # gradients, same layout
    # rounded as torch rounds, after a column of ones (the first layer's bias, _Stack)
    Xn = torch.tensor(np.hstack([np.ones((len(X), 1)), X]), dtype=dtype).numpy()
    Yn = torch.tensor(Y, dtype=dtype).numpy()
    XnT, YnT = np.ascontiguousarray(Xn.T), np.ascontiguousarray(Yn.T)
    train_idx = np.stack([np.asarray(j.train_idx, dtype=np.int64) for j in jobs])  # (G, n)
    # After the init the generators only shuffle, n samples an epoch, so networks whose
    # generators are in one state now shuffle alike every epoch: one shuffle per stream
    # (a grid with one random_state has one), not one per network
    streams, stream_of = _streams(states)
    sample_idx = np.tile(np.arange(n, dtype=np.int64), (len(streams), 1))

    alive = np.arange(G)                        # job index of each row of the stack
    adam = np.array([j.spec.solver == "adam" for j in jobs])
    opts = [opt_key(j.spec) for j in jobs]
    alpha = np.array([j.spec.alpha for j in jobs], float)
    lr_init = np.array([j.spec.learning_rate_init for j in jobs], float)
    lr = lr_init.copy()
    schedule = [j.spec.learning_rate for j in jobs]
    tol = np.array([j.spec.tol for j in jobs])
    patience = np.array([j.spec.n_iter_no_change for j in jobs])
    best_loss = np.full(G, np.inf)
    no_improve = np.zeros(G, int)
    n_iter = np.zeros(G, int)
    curves: list[list[float]] = [[] for _ in range(G)]
    result_W: list[list[np.ndarray] | None] = [None] * G
    result_B: list[list[np.ndarray] | None] = [None] * G
    # the optimizer state, rows as P's: adam's two moments, sgd's velocity (a row of the
    # state another solver keeps is zeros, never read)
    na = 2 if adam.any() else 0                 # moments[:na] adam's, moments[na:] sgd's
    moments = [torch.zeros_like(P) for _ in range(na + (0 if adam.all() else 1))]
    step_t = 0                                  # adam's t: every network steps every batch
    step_count = torch.tensor(NO_CORRECTION)
    batches = [(s, min(s + bs, n)) for s in range(0, (n // bs) * bs, bs)]
    if (n // bs) * bs < n:
        batches.append(((n // bs) * bs, n))
    t_samples = 0
    act_ = {"logistic": torch.Tensor.sigmoid_, "tanh": torch.Tensor.tanh_,
            "relu": torch.Tensor.relu_, "identity": None}[activation]

    sizes = sorted({e - s for s, e in batches})

    def scales() -> None:
        """Per network and batch size: the factor c on the output error and c * alpha on
        the weights, so that the backward pass writes c * gradient (the gradient is
        linear in the output error): c = 1 / batch for adam, c = lr / batch for sgd,
        whose update needs lr * gradient (its velocity carries the rate)."""
        nonlocal scale, decay
        rate = np.where(adam[alive], 1.0, lr[alive])
        scale = {nb: torch.tensor(rate / nb, dtype=dtype).view(-1, 1, 1) for nb in sizes}
        decay = {nb: torch.tensor(rate * alpha[alive] / nb, dtype=dtype).view(-1, 1, 1) for nb in sizes}

    def settle() -> None:
        """Views and per-network columns of the rows alive now (built once here, not per
        step: a view costs about as much Python time as a small layer's arithmetic), and
        the rows of each optimizer group, one fused update call each."""
        nonlocal W, B, GW, GB, Pw, W0, updates
        W, B, GW, GB = layout.W(P), layout.B(P), layout.W(GR), layout.B(GR)
        W0 = layout.W0aug(P)
        plans.clear()
        Pw = P[:, layout.weights]
        p_rows, g_rows, m_rows = P.unbind(0), GR.unbind(0), _rows(*moments)
        groups: dict[tuple, list[int]] = {}
        for r, g in enumerate(alive):
            groups.setdefault(opts[g], []).append(r)
        updates = [(c, [p_rows[r] for r in rs], [g_rows[r] for r in rs],
                    [[m[r] for r in rs] for m in (m_rows[:na] if c[0] == "adam" else m_rows[na:])])
                   for c, rs in groups.items()]
        scales()

    plans: dict[int, _StepPlan] = {}

    def plan(nb: int) -> _StepPlan:
        """Every product's output for a batch of nb rows, allocated once per stack size
        (the same memory each step stays in the core's caches; a fresh tensor per product
        lands at another heap address), and every product's operands as views in the
        layouts of :func:`column_major`, built once with them."""
        got = plans.get(nb)
        if got is None:
            got = plans[nb] = _StepPlan.build(cm, units, nb, P.shape[0], dtype, W0, W, B, GW, GB)
        return got

    W = B = GW = GB = []  # type: ignore[var-annotated]
    Pw = W0 = P
    updates: list[tuple[tuple, list, list, list]] = []
    scale: dict[int, torch.Tensor] = {}
    decay: dict[int, torch.Tensor] = {}
    settle()

    first: dict[int, FittedMLP] = {}

    def params(r: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
        return ([W[i][r].double().numpy().copy() for i in range(L)],
                [B[i][r, 0].double().numpy().copy() for i in range(L)])

    def harvest(rows: np.ndarray) -> None:
        for r in rows:
            g = alive[r]
            result_W[g], result_B[g] = params(r)

    try:
        with torch.no_grad():
            for epoch in range(max_iter):
                if do_shuffle:
                    for k in np.unique(stream_of[alive]):
                        perm = np.arange(n)
                        streams[k].shuffle(perm)
                        sample_idx[k] = sample_idx[k][perm]
                order = _epoch_order(train_idx[alive], sample_idx, stream_of[alive])
                # the epoch's rows in each network's order, gathered once (a gather per
                # batch costs more than the small networks' arithmetic; numpy's take is
                # the fastest gather of short rows)
                Ga = len(alive)
                # the inputs column-major (column_major), as (1 + n_in, n) views of one
                # (1 + n_in, Ga, n) gather; the targets in the outputs' layout
                XE = torch.from_numpy(np.take(XnT, order, axis=1)).transpose(0, 1)
                YE = (torch.from_numpy(np.take(YnT, order, axis=1)).transpose(0, 1) if cm[L]
                      else torch.from_numpy(np.take(Yn, order, axis=0)))
                # per-batch norms of the errors and of the weights, squared and summed
                # in float64 once per epoch (a norm is one reduction pass, where vecdot
                # costs a product pass and a sum)
                ssq = torch.empty(len(batches), Ga, dtype=dtype)
                l2acc = torch.empty(len(batches), Ga, dtype=dtype)
                # the epoch's views made in four calls, not four per step
                xs, ys = XE.split(bs, dim=2), YE.split(bs, dim=2 if cm[L] else 1)   # gen_batches' batches
                ssq_b, l2_b = ssq.unbind(0), l2acc.unbind(0)
                for b, (s, e) in enumerate(batches):
                    nb = e - s
                    x = xs[b]                          # the inputs after a row of ones, (1 + n_in, nb)
                    pl = plan(nb)
                    Z = pl.Z
                    # forward; the first layer's bias is the ones' weight row (_Stack)
                    a = torch.bmm(pl.W0f, x, out=Z[0]) if cm[1] else torch.bmm(x.mT, pl.W0f, out=Z[0])
                    for i in range(L):
                        if i:
                            # bmm then the bias: torch's baddbmm with a broadcast bias takes
                            # a per-network loop on CPU, several times slower for small layers
                            a = torch.bmm(*pl.fwd[i], out=Z[i]).add_(pl.bias[i])
                        if i != L - 1 and act_ is not None:
                            act_(a)
                    delta = a.sub_(ys[b])              # the output is not needed any more
                    torch.linalg.vector_norm(delta, dim=(1, 2), out=ssq_b[b])
                    torch.linalg.vector_norm(Pw, dim=1, out=l2_b[b])
                    delta.mul_(scale[nb])              # c * error: the pass below writes c * gradient
                    # c * (a^T delta + alpha W) and c * sum(delta), into GR
                    dec = decay[nb]
                    for i in range(L - 1, -1, -1):
                        X_, Y_, T, Tw = pl.grad[i]
                        if i == 0:   # the batch's inputs are one operand
                            X_, Y_ = (x, Y_) if X_ is None else (X_, x.mT)
                        # c a^T delta + (c alpha) W in one pass into the strided gradient
                        # view (an in-place baddbmm_ there loops per network); the ones'
                        # row of the first layer's is its bias gradient (no weight decay)
                        torch.bmm(X_, Y_, out=T)
                        torch.addcmul(Tw, W[i], dec, out=GW[i])
                        if i == 0:
                            GB[0].copy_(pl.grad0_bias)
                        else:
                            torch.sum(delta, dim=pl.bsum[i][0], keepdim=True, out=pl.bsum[i][1])
                            delta = torch.bmm(*pl.delta[i], out=pl.D[i])
                            z = Z[i - 1]
                            # delta *= f'(x) from the output z, in place, in one pass
                            # (torch's own derivative kernels, as autograd runs them)
                            if activation == "logistic":
                                torch.ops.aten.sigmoid_backward.grad_input(delta, z, grad_input=delta)
                            elif activation == "tanh":
                                torch.ops.aten.tanh_backward.grad_input(delta, z, grad_input=delta)
                            elif activation == "relu":
                                torch.ops.aten.threshold_backward.grad_input(delta, z, 0, grad_input=delta)
                    step_t += 1
                    for c, p_r, g_r, m_r in updates:
                        if c[0] == "adam":
                            _, lr0, b1, b2, eps = c
                            step = lr0 * math.sqrt(1.0 - b2 ** step_t) / (1.0 - b1 ** step_t)
                            # one fused pass: m, v, then p -= step * m / (sqrt(v) + eps);
                            # torch's bias corrections are 1 at the step count
                            # NO_CORRECTION, so this is scikit-learn's formula with its step
                            # size (see _adam_step)
                            _adam_step(p_r, g_r, *m_r, step_count, step, b1, b2, eps)
                        else:
                            _sgd_step(p_r, g_r, *m_r, c[1], c[2])
                t_samples += n
                ssq_e = (ssq.double() ** 2).sum(0)
                l2_e = (l2acc.double() ** 2).sum(0)
                loss = ((0.5 / n_out) * ssq_e + 0.5 * torch.from_numpy(alpha[alive]) * l2_e).numpy() / n
                stop_rows = []
                lr_changed = False
                for r, g in enumerate(alive):
                    curves[g].append(float(loss[r]))
                    n_iter[g] += 1
                    if loss[r] > best_loss[g] - tol[g]:
                        no_improve[g] += 1
                    else:
                        no_improve[g] = 0
                    if loss[r] < best_loss[g]:
                        best_loss[g] = loss[r]
                    if not adam[g] and schedule[g] == "invscaling":
                        lr[g] = lr_init[g] / (t_samples + 1) ** jobs[g].spec.power_t
                        lr_changed = True
                    if no_improve[g] > patience[g]:
                        if g in snap and g not in first:   # where a constant twin stops
                            first[g] = FittedMLP(jobs[g].spec, *params(r), list(curves[g]), int(n_iter[g]))
                        if not adam[g] and schedule[g] == "adaptive" and lr[g] > 1e-6:
                            lr[g] /= 5.0
                            no_improve[g] = 0
                            lr_changed = True
                        else:
                            stop_rows.append(r)
                if progress is not None:
                    progress(1)
                if epoch == max_iter - 1:
                    break
                if stop_rows:
                    harvest(np.array(stop_rows))
                    keep = np.setdiff1d(np.arange(len(alive)), stop_rows)
                    if keep.size == 0:
                        alive = alive[:0]
                        break
                    kt = torch.from_numpy(keep)
                    P, GR = P[kt].contiguous(), GR[kt].contiguous()
                    moments = [m[kt].contiguous() for m in moments]
                    alive = alive[keep]
                    settle()
                elif lr_changed:
                    scales()
            harvest(np.arange(len(alive)))
    finally:
        torch.set_flush_denormal(False) if flush else None
    fitted = [FittedMLP(spec=job.spec, coefs=result_W[g], intercepts=result_B[g],  # type: ignore[arg-type]
                        loss_curve=curves[g], n_iter=int(n_iter[g])) for g, job in enumerate(jobs)]
    for g in snap - set(first):   # the rule never fired: the constant twin ran every epoch too
        first[g] = fitted[g]
    return fitted, first


def fit_many(X: np.ndarray, Y: np.ndarray, jobs: Sequence[FitJob], *, dtype: Any = None,
             progress: Any = None) -> list[FittedMLP]:
    """Train any jobs: in the stacks of :func:`stack_plan`, one after the other here.

    Parallelism across stacks is the runner's job (:mod:`neckid.search.runners`).
    """
    X = np.asarray(X)
    Y2 = np.asarray(Y).reshape(len(Y), -1)
    out: list[FittedMLP | None] = [None] * len(jobs)
    for idxs in stack_plan((X.shape[1], Y2.shape[1]), jobs, 4 if dtype is None else dtype.itemsize):
        for i, fitted in zip(idxs, fit_batched(X, Y, [jobs[i] for i in idxs], dtype=dtype,
                                               progress=progress)):
            out[i] = fitted
    return out  # type: ignore[return-value]


def spec_with(spec: MLPSpec, **changes: Any) -> MLPSpec:
    return replace(spec, **changes)
