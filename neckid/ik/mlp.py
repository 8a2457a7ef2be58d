"""The numpy forward pass of neckid's multilayer perceptrons (thesis Chapter 5).

One implementation serves every numpy-side prediction: :class:`neckid.ik.learned.LearnedIK`
(single pose and batch), the hybrid model's residual, the scikit-learn wrapper's
``predict`` and the grid search's fast path.

* :data:`ACTIVATIONS`: the hidden-layer activations of thesis Section 5.2.2
  (Equations 5.1-5.3: tanh, ELU with alpha = 1, logistic; plus ReLU and identity,
  scikit-learn's other two), each ``f(z, out=None)``.
* :func:`mlp_forward`: ``x @ W_k + b_k`` per layer (scikit-learn's ``coefs_``
  layout, ``W_k`` of shape (n_in_k, n_out_k)), ``activation`` on every hidden
  layer, a linear output layer.
* :func:`fold_affine` and :class:`CompiledMLP`: the same function, rearranged for
  speed. Input gain, standardisation and output scaling are folded into the first
  and last layers; a logistic net is rewritten as a tanh net (one SIMD ufunc per
  layer, no overflow); a batch runs in cache-sized chunks into preallocated
  buffers; a single pose runs ``np.dot`` into preallocated buffers with the bias
  as an extra weight column. All exact up to rounding (about 1e-15 relative).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, Sequence

import numpy as np

from neckid.errors import ConfigError

__all__ = ["ACTIVATIONS", "mlp_forward", "check_activation", "fold_affine", "CompiledMLP"]

#: Multiply-adds per layer product of a chunk: small enough that the chunk's
#: activations stay in the L2 cache and that OpenBLAS runs each product on the
#: calling thread (measured: its own threads cost more than they give at this size,
#: ten times more on a loaded machine); large batches use threads of our own.
_CHUNK_MACS = 655_360
#: Fewest rows worth a thread of their own.
_ROWS_PER_THREAD = 16384


#: ``np.dot`` without its ``__array_function__`` dispatcher (the single-pose path only
#: ever passes plain float64 ndarrays; the dispatch is a measurable part of a 50-unit
#: layer's cost).
_DOT = getattr(np.dot, "_implementation", np.dot)


def _default_threads() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _tanh(z: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    return np.tanh(z, out=out)


def _logistic(z: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """1 / (1 + exp(-z)) (Equation 5.3); overflow of exp gives the exact limit 0."""
    with np.errstate(over="ignore"):
        out = np.negative(z, out=out)
        np.exp(out, out=out)
    out += 1.0
    return np.reciprocal(out, out=out)


def _elu(z: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """max(z, 0) + expm1(min(z, 0)) (Equation 5.2, alpha = 1)."""
    neg = np.expm1(np.minimum(z, 0.0))
    out = np.maximum(z, 0.0, out=out)
    out += neg
    return out


def _relu(z: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    return np.maximum(z, 0.0, out=out)


def _identity(z: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    if out is None:
        return np.array(z, copy=True)
    if out is not z:
        out[...] = z
    return out


#: Hidden-layer activations ``f(z, out=None) -> array``; ``out=z`` works in place.
ACTIVATIONS: dict[str, Callable[..., np.ndarray]] = {
    "tanh": _tanh,
    "elu": _elu,
    "logistic": _logistic,
    "relu": _relu,
    "identity": _identity,
}


def check_activation(name: str) -> str:
    """``name`` if it is a key of :data:`ACTIVATIONS`, else a ConfigError listing them."""
    if name not in ACTIVATIONS:
        raise ConfigError(f"activation: expected one of {', '.join(ACTIVATIONS)}; got {name!r}")
    return name


def mlp_forward(x: np.ndarray, weights: Sequence[np.ndarray], biases: Sequence[np.ndarray],
                activation: str) -> np.ndarray:
    """The MLP of thesis Equation 5.4 on a batch: features (n, n_in) to outputs (n, n_out).

    Args:
        x: float array (n, n_in) (a 1-D array is one sample).
        weights: per layer, shape (n_in_k, n_out_k) (``x @ W + b``).
        biases: per layer, shape (n_out_k,).
        activation: a key of :data:`ACTIVATIONS`, used on every hidden layer;
            the output layer is linear.

    The arithmetic follows the array's dtype (float32 in, float32 out).
    """
    act = ACTIVATIONS[check_activation(activation)]
    h = np.asarray(x)
    if h.ndim == 1:
        h = h[None, :]
    if not np.issubdtype(h.dtype, np.floating):
        h = h.astype(np.float64)
    last = len(weights) - 1
    for k, (w, b) in enumerate(zip(weights, biases)):
        h = h @ w
        h += b
        if k < last:
            act(h, out=h)
    return h


def fold_affine(weights: Sequence[np.ndarray], biases: Sequence[np.ndarray], *,
                x_mean: np.ndarray | None = None, x_scale: np.ndarray | None = None,
                y_mean: np.ndarray | None = None, y_scale: np.ndarray | None = None,
                input_gain: np.ndarray | None = None) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """An equivalent net on unscaled features ``x`` whose outputs are unscaled.

    The net computes ``mlp((gain * x - x_mean) / x_scale) * y_scale + y_mean``;
    the returned weights (float64, ``x @ W + b`` layout) compute the same with
    :func:`mlp_forward` on ``x`` directly.
    """
    ws = [np.array(w, dtype=np.float64) for w in weights]
    bs = [np.array(b, dtype=np.float64) for b in biases]
    n_in, n_out = ws[0].shape[0], ws[-1].shape[1]
    gain = np.ones(n_in) if input_gain is None else np.asarray(input_gain, float)
    xm = np.zeros(n_in) if x_mean is None else np.asarray(x_mean, float)
    xs = np.ones(n_in) if x_scale is None else np.asarray(x_scale, float)
    ym = np.zeros(n_out) if y_mean is None else np.asarray(y_mean, float)
    ys = np.ones(n_out) if y_scale is None else np.asarray(y_scale, float)
    bs[0] = bs[0] - (xm / xs) @ ws[0]
    ws[0] = ws[0] * (gain / xs)[:, None]
    ws[-1] = ws[-1] * ys[None, :]
    bs[-1] = bs[-1] * ys + ym
    return ws, bs


def _tanh_form(ws: list[np.ndarray], bs: list[np.ndarray]):
    """Rewrite a logistic net as a tanh net: logistic(s) = 0.5 + 0.5 tanh(s / 2).

    Each hidden layer is halved; its consumer takes ``0.5 W`` and ``b + 0.5 (1 @ W)``.
    One SIMD ufunc per layer instead of three (negate-exp, add, reciprocal).
    """
    ws, bs = [w.copy() for w in ws], [b.copy() for b in bs]
    for k in range(len(ws) - 1):
        ws[k] *= 0.5
        bs[k] *= 0.5
        bs[k + 1] = bs[k + 1] + 0.5 * ws[k + 1].sum(axis=0)
        ws[k + 1] = 0.5 * ws[k + 1]
    return ws, bs


class CompiledMLP:
    """:func:`mlp_forward` with fixed weights, arranged for latency and throughput.

    Args:
        weights, biases: ``x @ W + b`` layout (fold scaling in first with :func:`fold_affine`).
        activation: a key of :data:`ACTIVATIONS`.
        batch_dtype: ``"float64"`` or ``"float32"`` (faster, about 1e-6 relative error).
        chunk: rows per batch chunk (None: about 650,000 multiply-adds per layer).
        threads: threads for large batches (None: the CPUs this process may use).

    Single pose: write the features into :attr:`x_one` (``x_one[:n_in]``) and call
    :meth:`forward_one`. Batch: :meth:`forward` on an (n, n_in) array.
    """

    def __init__(self, weights: Sequence[np.ndarray], biases: Sequence[np.ndarray],
                 activation: str, batch_dtype: str = "float64", chunk: int | None = None,
                 threads: int | None = None) -> None:
        check_activation(activation)
        if batch_dtype not in ("float64", "float32"):
            raise ConfigError(f"batch_dtype: expected float64 or float32, got {batch_dtype!r}")
        ws = [np.array(w, dtype=np.float64) for w in weights]
        bs = [np.array(b, dtype=np.float64) for b in biases]
        self.activation = activation
        self.n_in = ws[0].shape[0]
        self.n_out = ws[-1].shape[1]
        widest = max(w.shape[0] * w.shape[1] for w in ws)
        self.chunk = int(chunk) if chunk is not None else int(np.clip(_CHUNK_MACS // widest, 16, 4096))
        self.threads = _default_threads() if threads is None else max(1, int(threads))
        if activation == "logistic":
            ws, bs = _tanh_form(ws, bs)
        self._kind = "tanh" if activation == "logistic" else activation
        # single pose: buffers [units..., 1]; the bias is the last column of W^T
        self.x_one = np.zeros(self.n_in + 1)
        self.x_one[-1] = 1.0
        plan = []
        prev = self.x_one
        for w, b in zip(ws[:-1], bs[:-1]):
            h = np.ones(w.shape[1] + 1)
            plan.append((np.ascontiguousarray(np.vstack([w, b[None, :]]).T), prev, h[:-1]))
            prev = h
        self._plan = plan
        self._last = (np.ascontiguousarray(np.vstack([ws[-1], bs[-1][None, :]]).T), prev)
        self._out_one = np.zeros(self.n_out)
        self._tmp = [np.zeros(w.shape[1]) for w in ws[:-1]]
        self.dtype = np.dtype(batch_dtype)
        self._w = [np.ascontiguousarray(w, dtype=self.dtype) for w in ws]
        self._b = [np.asarray(b, dtype=self.dtype) for b in bs]

    def _hidden(self, z: np.ndarray, tmp: np.ndarray | None) -> None:
        kind = self._kind
        if kind == "tanh":
            np.tanh(z, out=z)
        elif kind == "relu":
            np.maximum(z, 0.0, out=z)
        elif kind == "elu":
            np.minimum(z, 0.0, out=tmp)
            np.expm1(tmp, out=tmp)
            np.maximum(z, 0.0, out=z)
            z += tmp

    def forward_one(self) -> tuple[float, ...]:
        """The outputs for the features in ``x_one[:n_in]``, as floats."""
        dot = _DOT
        if self._kind == "tanh":  # the common case, without a call per layer
            tanh = np.tanh
            for w, inp, h in self._plan:
                dot(w, inp, h)
                tanh(h, h)
        else:
            hidden = self._hidden
            for (w, inp, h), t in zip(self._plan, self._tmp):
                dot(w, inp, h)
                hidden(h, t)
        w, inp = self._last
        dot(w, inp, self._out_one)
        return tuple(self._out_one.tolist())

    def forward(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Features (n, n_in) to outputs (n, n_out), float64 (computed in ``batch_dtype``).

        Large batches are split into one contiguous block per thread (numpy releases
        the GIL in matmul and ufuncs); every row is computed the same way whatever
        the split, up to BLAS rounding (about 1e-16 relative).
        """
        x = np.asarray(x)
        n = x.shape[0]
        dt = self.dtype
        res = np.empty((n, self.n_out), dtype=dt)
        if n:
            workers = min(self.threads, max(1, n // _ROWS_PER_THREAD))
            if workers == 1:
                self._forward_block(x, res)
            else:
                edges = np.linspace(0, n, workers + 1).astype(int)
                jobs = [(x[a:b], res[a:b]) for a, b in zip(edges[:-1], edges[1:])]
                with ThreadPoolExecutor(workers) as pool:
                    list(pool.map(lambda job: self._forward_block(*job), jobs))
        if dt != np.float64:
            res = res.astype(np.float64)
        if out is not None:
            out[...] = res
            return out
        return res

    def _forward_block(self, x: np.ndarray, res: np.ndarray) -> None:
        n = x.shape[0]
        dt = self.dtype
        c = min(self.chunk, n)
        bufs = [np.empty((c, w.shape[1]), dtype=dt) for w in self._w[:-1]]
        tmps = [np.empty((c, w.shape[1]), dtype=dt) if self._kind == "elu" else None
                for w in self._w[:-1]]
        wl, bl = self._w[-1], self._b[-1]
        for s in range(0, n, c):
            e = min(s + c, n)
            m = e - s
            h = x[s:e] if x.dtype == dt else x[s:e].astype(dt)
            for w, b, buf, t in zip(self._w[:-1], self._b[:-1], bufs, tmps):
                z = buf[:m]
                np.matmul(h, w, out=z)
                z += b
                self._hidden(z, None if t is None else t[:m])
                h = z
            o = res[s:e]
            np.matmul(h, wl, out=o)
            o += bl
