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
  layer, no overflow); the bias is an extra weight column against a constant one
  (one BLAS product per layer, no bias pass); a batch runs feature-major in
  cache-sized blocks of chunks (one numpy call per layer and block), in
  preallocated buffers, on threads that share the blocks; a single pose is one
  ``np.dot`` and one ufunc per layer. All exact up to rounding (about 1e-15
  relative).

What is left is the arithmetic itself: per pose of a (50, 50, 50) net, two
50 x 51 products and 150 float64 tanh, about 0.15 and 0.2 us on one core of
the 2-core Xeon this was measured on; the features, the first and last layers
and the calls add about a fifth (``neckid bench train --part inference``
prints each op).
"""

from __future__ import annotations

import itertools
import os
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from neckid.errors import ConfigError

__all__ = ["ACTIVATIONS", "CompiledMLP", "check_activation", "fold_affine", "mlp_forward"]

#: The largest m * n * k of a product that OpenBLAS (0.3.31, the one numpy wheels
#: bundle) still ran on the calling thread on an Intel Xeon (presumably its SkylakeX kernels):
#: a (50, 51) @ (51, c) product, float64 or float32, stayed on one thread up to
#: c = 385 (m n k = 981,750) and used OpenBLAS's own threads from c = 386 on, which
#: cost more than they give at this size (ten times more wall time on a loaded
#: machine) and fight with our own threads. Large batches use threads of our own
#: instead. The threshold is the kernel's, not the library's: on an AMD EPYC
#: (OpenBLAS's Haswell kernels) the same product threads from c = 208 (530,400) and a
#: (3, 51) @ (51, 32) one already does, so a batch also holds OpenBLAS to one thread
#: while it runs (:class:`_OneBlasThread`); the chunk size below stays what it was.
_BLAS_SINGLE_THREAD_MNK = 983_040
#: A chunk's products stay at two thirds of that: 256 rows for a 50-unit net, whose
#: activations (256 x 51 floats) stay in the L1/L2 caches. Measured on one thread:
#: 192 to 384 rows take the same time (within 5 %), 128 rows 10 % more (per-call
#: overhead).
_CHUNK_MNK = _BLAS_SINGLE_THREAD_MNK * 2 // 3
#: The fewest rows for which a batch limits OpenBLAS's threads: the limit costs about
#: 10 us (threadpoolctl's set and restore), a fifth of the arithmetic of 128 poses.
_LIMIT_ROWS = 128
#: A thread's block buffers (every layer's activations for one block of rows) stay
#: within half of a 2 MiB L2 cache. Measured on one thread of a (50, 50, 50) net: 2
#: to 6 chunks of 256 rows per block take the same time (within 2 %), 1 chunk 3 %
#: more; blocks mainly cut the calls into numpy, each of which takes the GIL, by
#: three for the threads that share a batch.
_BLOCK_BYTES = 1 << 20
#: Fewest rows worth a thread of their own.
_ROWS_PER_THREAD = 16384


#: ``np.dot`` without its ``__array_function__`` dispatcher (the single-pose path only
#: ever passes plain float64 ndarrays; the dispatch is a measurable part of a 50-unit
#: layer's cost).
_DOT = getattr(np.dot, "_implementation", np.dot)


class _OneBlasThread:
    """A context that holds the BLAS libraries of this process (numpy's OpenBLAS, and
    MKL or others where loaded) to one thread each, and restores their own count after.

    A batch runs on threads of its own (:meth:`CompiledMLP.forward_filled`); where
    OpenBLAS also starts its threads for a product, the cores are oversubscribed:
    measured on a 2-core AMD EPYC, a (50, 50, 50) net's 1e6-pose float64 batch ran at
    1.8 - 2.3 M poses/s with OpenBLAS free and 3.3 M with it held to one thread, on
    half the CPU time. The limit is process-wide while any batch runs (BLAS thread
    counts are global), so a product another thread computes meanwhile runs on one
    thread too; nested and concurrent batches share one limit (a count), which is
    lifted when the last ends. Without threadpoolctl (an install without it), nothing
    is limited.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._depth = 0
        self._controller = None      # threadpoolctl's, made at the first batch
        self._limiter = None

    def __enter__(self) -> "_OneBlasThread":
        with self._lock:
            if self._depth == 0:
                if self._controller is None:
                    try:
                        from threadpoolctl import ThreadpoolController
                    except ImportError:  # pragma: no cover - threadpoolctl is a dependency
                        self._controller = False
                    else:
                        self._controller = ThreadpoolController()
                if self._controller:
                    self._limiter = self._controller.limit(limits=1, user_api="blas")
            self._depth += 1
        return self

    def __exit__(self, *exc: object) -> None:
        with self._lock:
            self._depth -= 1
            if self._depth == 0 and self._limiter is not None:
                self._limiter.restore_original_limits()
                self._limiter = None


_ONE_BLAS_THREAD = _OneBlasThread()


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


def _unrolled_tanh_one(plan: list, last: tuple, x_one: np.ndarray, lock) -> tuple[Callable, Callable]:
    """:meth:`CompiledMLP.forward_one` and :meth:`CompiledMLP.forward_one_of` of a tanh net
    of two or three hidden layers, unrolled.

    The same calls on the same buffers, without the loop and attribute look-ups
    (measured 0.2 us less of the 3 us a (50, 50, 50) net takes); ``forward_one_of``
    writes its features (two to four) and runs the layers in one call under the lock
    (a call and the features' own function less for the single pose: 0.1 us).
    """
    dot, tanh = _DOT, np.tanh
    wl, il = last
    n = x_one.shape[0] - 1
    x = memoryview(x_one)  # an item write through it costs a third of an ndarray's
    acquire, release = lock.acquire, lock.release  # half the cost of `with lock`
    if len(plan) == 2:
        (w0, i0, h0), (w1, i1, h1) = plan

        def two() -> np.ndarray:
            dot(w0, i0, h0)
            tanh(h0, h0)
            dot(w1, i1, h1)
            tanh(h1, h1)
            return dot(wl, il)

        def two_of(x0: float, x1: float, x2: float | None = None,
                   x3: float | None = None, *_: float) -> np.ndarray:
            acquire()
            try:
                x[0] = x0
                x[1] = x1
                if n > 2:
                    x[2] = x2
                    if n > 3:
                        x[3] = x3
                dot(w0, i0, h0)
                tanh(h0, h0)
                dot(w1, i1, h1)
                tanh(h1, h1)
                return dot(wl, il)
            finally:
                release()
        return two, two_of
    (w0, i0, h0), (w1, i1, h1), (w2, i2, h2) = plan

    def three() -> np.ndarray:
        dot(w0, i0, h0)
        tanh(h0, h0)
        dot(w1, i1, h1)
        tanh(h1, h1)
        dot(w2, i2, h2)
        tanh(h2, h2)
        return dot(wl, il)

    def three_of(x0: float, x1: float, x2: float | None = None,
                 x3: float | None = None, *_: float) -> np.ndarray:
        acquire()
        try:
            x[0] = x0
            x[1] = x1
            if n > 2:
                x[2] = x2
                if n > 3:
                    x[3] = x3
            dot(w0, i0, h0)
            tanh(h0, h0)
            dot(w1, i1, h1)
            tanh(h1, h1)
            dot(w2, i2, h2)
            tanh(h2, h2)
            return dot(wl, il)
        finally:
            release()
    return three, three_of


def _block_buffer(k: int, rows: int, dtype: np.dtype, fill: float) -> np.ndarray:
    """A (k, >= rows) buffer whose rows lie an odd number of 64-byte lines apart.

    A product reads its input's k rows together; rows a multiple of 128 bytes apart
    (768 float64 = 6144 bytes) fall on part of the L1 cache's 64 sets and evict
    each other. Measured: a 50 x 51 by 51 x 768 product (three 256-column ones)
    takes 17 % less time on rows 776 apart than 768.
    """
    lines = -(-rows * dtype.itemsize // 64)
    lines += 1 - lines % 2
    return np.full((k, lines * 64 // dtype.itemsize), fill, dtype=dtype)


class CompiledMLP:
    """:func:`mlp_forward` with fixed weights, arranged for latency and throughput.

    Args:
        weights, biases: ``x @ W + b`` layout (fold scaling in first with :func:`fold_affine`).
        activation: a key of :data:`ACTIVATIONS`.
        batch_dtype: ``"float64"`` or ``"float32"`` (faster, about 1e-6 relative error).
        chunk: columns per batch product (None: every layer product well below
            OpenBLAS's threading threshold, see :data:`_CHUNK_MNK`).
        block_chunks: chunks per block, the rows one numpy call of a layer covers
            (None: the block's buffers fill :data:`_BLOCK_BYTES`).
        threads: threads for large batches (None: the CPUs this process may use).

    Both paths store every layer as ``W^T`` with the bias as an extra column
    (shape (n_out_k, n_in_k + 1)) and every activation buffer with a trailing
    row of ones, so that one BLAS product computes ``W^T h + b`` (no separate
    bias pass). A batch runs feature-major: a block of m poses is the first m
    columns of a buffer (n_k + 1, >= m), the activation runs on its first n_k
    rows (contiguous, padding included).

    Single pose: :meth:`forward_one_of` with the features as numbers (it takes
    :attr:`one_lock` itself), or write them into :attr:`x_one` (``x_one[:n_in]``) and
    call :meth:`forward_one`, both while holding :attr:`one_lock` (the buffers are
    shared, and numpy releases the GIL inside ``np.dot``: two threads would mix their
    poses).
    Batch (buffers of each call's own, thread-safe): :meth:`forward` on an (n, n_in) array, or
    :meth:`forward_filled` with a function that writes the features of each
    block straight into the network's input buffer.
    """

    def __init__(self, weights: Sequence[np.ndarray], biases: Sequence[np.ndarray],
                 activation: str, batch_dtype: str = "float64", chunk: int | None = None,
                 threads: int | None = None, block_chunks: int | None = None) -> None:
        check_activation(activation)
        if batch_dtype not in ("float64", "float32"):
            raise ConfigError(f"batch_dtype: expected float64 or float32, got {batch_dtype!r}")
        ws = [np.array(w, dtype=np.float64) for w in weights]
        bs = [np.array(b, dtype=np.float64) for b in biases]
        self.activation = activation
        self.n_in = ws[0].shape[0]
        self.n_out = ws[-1].shape[1]
        widest = max((w.shape[0] + 1) * w.shape[1] for w in ws)
        self.chunk = (int(chunk) if chunk is not None
                      else int(np.clip(_CHUNK_MNK // widest // 8 * 8, 16, 4096)))
        self.threads = _default_threads() if threads is None else max(1, int(threads))
        if activation == "logistic":
            ws, bs = _tanh_form(ws, bs)
        self._kind = "tanh" if activation == "logistic" else activation
        # [W^T | b], shape (n_out_k, n_in_k + 1), float64 for the single pose
        wt = [np.ascontiguousarray(np.hstack([w.T, b[:, None]])) for w, b in zip(ws, bs)]
        # single pose: buffers [units..., 1]
        self.x_one = np.zeros(self.n_in + 1)
        self.x_one[-1] = 1.0
        self.one_lock = threading.Lock()
        # the single pose's weights in Fortran order: np.dot(W^T, h) then runs OpenBLAS's
        # gemv "N" kernel, measured 40 - 50 ns less per pose of a (50, 50, 50) net than
        # the "T" kernel of C order (the summation order differs: a last-ulp change)
        plan = []
        prev = self.x_one
        for w in wt[:-1]:
            h = np.ones(w.shape[0] + 1)
            plan.append((np.asfortranarray(w), prev, h[:-1]))
            prev = h
        self._plan = plan
        self._last = (np.asfortranarray(wt[-1]), prev)
        if self._kind == "tanh" and len(plan) in (2, 3) and 2 <= self.n_in <= 4:
            self.forward_one, self.forward_one_of = _unrolled_tanh_one(  # type: ignore[method-assign]
                plan, self._last, self.x_one, self.one_lock)
        self._tmp = [np.zeros(w.shape[0]) for w in wt[:-1]]
        self.dtype = np.dtype(batch_dtype)
        # Fortran order: OpenBLAS's small-matrix kernel for W^T h with W^T stored
        # transposed runs 5 - 10 % faster at these shapes (measured, float64 and float32)
        self._wt = [np.asfortranarray(w, dtype=self.dtype) for w in wt[:-1]]
        col_bytes = self.dtype.itemsize * (self.n_in + 1 + sum(
            (w.shape[0] + 1) * (2 if self._kind == "elu" else 1) for w in wt[:-1]))
        self.block_chunks = (int(block_chunks) if block_chunks is not None
                             else max(1, _BLOCK_BYTES // (self.chunk * col_bytes)))
        # the output layer as (n_last + 1, n_out): chunk rows (m, n_last + 1) @ it = (m, n_out)
        self._wl = np.ascontiguousarray(wt[-1], dtype=self.dtype).T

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

    def forward_one(self) -> np.ndarray:
        """The outputs for the features in ``x_one[:n_in]``: a new float64 array (n_out,).

        One ``np.dot`` per layer into the preallocated buffers (the bias is the last
        weight column, the buffers end in a one) and one ufunc per hidden layer; the
        last product allocates the result, which the caller may keep.
        """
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
        return dot(w, inp)

    def forward_one_of(self, *features: float) -> np.ndarray:
        """The outputs for one sample's features, given as numbers: a new float64 array (n_out,).

        Thread-safe (it takes :attr:`one_lock`). At least :attr:`n_in` features; those
        past it are ignored (a payload that a net without one is given). The same
        arithmetic as :meth:`forward_one`. A net of two to four inputs runs it unrolled
        (a missing feature is a TypeError there too: None is no float to the buffer).
        """
        if len(features) < self.n_in:
            raise TypeError(f"forward_one_of: {self.n_in} features expected, got {len(features)}")
        with self.one_lock:
            self.x_one[:self.n_in] = features[:self.n_in]
            return self.forward_one()

    def forward(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Features (n, n_in) to outputs (n, n_out), float64 (computed in ``batch_dtype``)."""
        x = np.asarray(x)

        def fill(s: int, e: int, xrows: np.ndarray) -> None:
            xrows[...] = x[s:e].T

        res = self.forward_filled(x.shape[0], fill)
        if out is not None:
            out[...] = res
            return out
        return res

    def forward_filled(self, n: int, fill: Callable[[int, int, np.ndarray], None]) -> np.ndarray:
        """Outputs (n, n_out), float64, for features that ``fill`` writes block by block.

        ``fill(s, e, xrows)`` writes the features of rows ``s:e`` into ``xrows``, of
        shape (n_in, e - s) and dtype ``batch_dtype`` (feature-major). It runs in the
        worker threads, so the features are made where they are used, in cache.

        The rows are cut into blocks of :attr:`block_chunks` products of :attr:`chunk`
        columns, at fixed multiples of the block; large batches are shared by threads
        (numpy releases the GIL in matmul and ufuncs; the calling thread is one of
        them) that take the next block as they finish one, so that a thread the OS
        holds back on a busy machine does not hold the others up. Each block is
        computed the same way whatever thread takes it: the result does not depend on
        the number of threads.
        """
        res = np.empty((n, self.n_out))
        if n >= _LIMIT_ROWS:
            with _ONE_BLAS_THREAD:
                self._blocks(fill, n, res)
        elif n:
            self._blocks(fill, n, res)
        return res

    def _blocks(self, fill: Callable[[int, int, np.ndarray], None], n: int,
                res: np.ndarray) -> None:
        """:meth:`forward_filled`'s blocks, on this thread and the pool's."""
        c = min(self.chunk, n)
        rows = c * max(1, min(self.block_chunks, -(-n // c)))  # the block grid
        n_blocks = -(-n // rows)
        workers = min(self.threads, max(1, n // _ROWS_PER_THREAD), n_blocks)
        # next() on an itertools.count is atomic under the GIL: each block once
        todo = itertools.count()
        if workers == 1:
            self._work(fill, n, c, rows, res, todo)
        else:
            with ThreadPoolExecutor(workers - 1) as pool:
                futures = [pool.submit(self._work, fill, n, c, rows, res, todo)
                           for _ in range(workers - 1)]
                self._work(fill, n, c, rows, res, todo)
                for f in futures:
                    f.result()

    def _work(self, fill: Callable[[int, int, np.ndarray], None], n: int, c: int, rows: int,
              res: np.ndarray, todo: Iterator[int]) -> None:
        """Blocks ``next(todo)`` of ``res`` until none is left, in buffers of this thread's own.

        A block of ``rows`` = q ``c``-column products runs layer by layer: one
        ``matmul`` per layer, over a (q, k, c) view of the block's buffers (numpy loops
        over the q products inside, without the GIL, and each stays below
        :data:`_CHUNK_MNK`), or over the whole block where even that product stays
        below it (the first and last layers of a narrow input and output); then one
        ufunc over the block. Eight calls into numpy per block of a three-layer net,
        where a call per chunk and layer spent more of a core on Python than on
        arithmetic at 256 columns. A partial last block runs chunk by chunk.
        """
        dt = self.dtype
        n_in, q = self.n_in, rows // c
        # padded buffers: the products use their first `rows` columns, the activations
        # run on whole contiguous rows, padding included (a ufunc over a strided view
        # costs 40 % more than over a contiguous one; the padding stays finite)
        xbuf = _block_buffer(n_in + 1, rows, dt, 1.0)[:, :rows]
        full = [_block_buffer(w.shape[0] + 1, rows, dt, 1.0) for w in self._wt]
        bufs = [b[:, :rows] for b in full]
        elu = self._kind == "elu"
        tfull = [_block_buffer(w.shape[0], rows, dt, 0.0) if elu else None for w in self._wt]
        tmps = [None if t is None else t[:, :rows] for t in tfull]
        wl = self._wl
        # float32 outputs go through a block buffer into the float64 result
        obuf = None if dt == np.float64 else np.empty((rows, self.n_out), dtype=dt)

        def by_chunk(a: np.ndarray, axes=(1, 0, 2)) -> np.ndarray:  # (k, rows) as (q, k, c)
            v = a.reshape(a.shape[0], q, c).transpose(axes)
            if not np.shares_memory(v, a):  # matmul writes into it: never a copy
                raise RuntimeError("CompiledMLP: a block view is not a view")
            return v

        plan = []
        h = xbuf
        for w, buf, bf, t in zip(self._wt, bufs, full, tfull):
            z = buf[:-1]
            whole = w.shape[0] * w.shape[1] * rows <= _CHUNK_MNK
            plan.append((w, h if whole else by_chunk(h), z if whole else by_chunk(z), bf[:-1], t))
            h = buf
        last_whole = h.shape[0] * self.n_out * rows <= _CHUNK_MNK
        h_last = h.T if last_whole else by_chunk(h, (1, 2, 0))
        tanh = self._kind == "tanh"
        matmul = np.matmul
        for i in todo:
            s = i * rows
            if s >= n:
                return
            m = min(rows, n - s)
            if m < rows:
                self._partial(fill, s, m, c, xbuf, bufs, tmps, res)
                continue
            fill(s, s + m, xbuf[:n_in])
            for w, hin, zout, z, t in plan:
                matmul(w, hin, out=zout)
                if tanh:
                    np.tanh(z, out=z)
                else:
                    self._hidden(z, t)
            o = res[s:s + m] if obuf is None else obuf
            matmul(h_last, wl, out=o if last_whole else o.reshape(q, c, self.n_out))
            if obuf is not None:
                res[s:s + m] = o

    def _partial(self, fill, s: int, m: int, c: int, xbuf: np.ndarray, bufs: list[np.ndarray],
                 tmps: list, res: np.ndarray) -> None:
        """Rows ``s:s + m`` of a last block shorter than the grid's, ``c`` columns at a time."""
        dt = self.dtype
        for a in range(0, m, c):
            e = min(a + c, m)
            h = xbuf[:, a:e]
            fill(s + a, s + e, h[:self.n_in])
            for w, buf, t in zip(self._wt, bufs, tmps):
                hn = buf[:, a:e]
                z = hn[:-1]
                np.matmul(w, h, out=z)
                self._hidden(z, None if t is None else t[:, a:e])
                h = hn
            if dt == np.float64:
                np.matmul(h.T, self._wl, out=res[s + a:s + e])
            else:
                res[s + a:s + e] = np.matmul(h.T, self._wl)
