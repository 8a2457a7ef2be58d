"""Discrete fractional-order operators s^gamma: Grünwald-Letnikov and Oustaloup.

The fractional-order controllers of the thesis (Section 6.1, Equations 6.2 to
6.4; Section 6.4.1, Equation 6.11) need s^-lambda with 0 < lambda <= 1 in a
sampled controller. A truncated Grünwald-Letnikov (GL) sum applied directly to
s^-lambda loses the integral action (its weights decay like j^(lambda-1), so any
finite memory drops most of the integral), so both forms here write

    s^-lambda = (1/s) * s^mu,   mu = 1 - lambda in [0, 1),

an integer integrator (Tustin, exact phase of -90 deg) times a fractional
derivative of order mu. The fractional part is either

(a) a GL sum with a finite memory of ``n`` samples (the short-memory principle,
    Podlubny, *Fractional Differential Equations*, 1999, Section 7.3): with the
    backward-difference generating function, the GL operator of order mu has
    frequency response ((1 - e^{-j w h}) / h)^mu. Its weights w_j (j >= 1) are
    negative and decrease in magnitude, so by summation by parts the dropped tail
    obeys |sum_{j>n} w_j e^{-j w h j}| <= |w_{n+1}| / sin(w h / 2). Relative to
    the untruncated response this is the bound :func:`gl_truncation_bound`, and
    :func:`gl_memory_length` picks the shortest memory that keeps it below a
    stated tolerance at a stated frequency (we accept 1e-3 at the crossover,
    i.e. 0.1 % in magnitude and 0.06 deg in phase). The backward difference also
    lags by mu * w * h / 2 rad (0.07 deg for mu = 0.2 at 12 rad/s and 1 kHz).
(b) an Oustaloup recursive approximation (Oustaloup et al., IEEE Trans. Circuits
    Syst. I 47(1), 2000) of order N (2N + 1 zero/pole pairs) on the band
    [w_b, w_h], discretised with Tustin's bilinear transform
    (:func:`scipy.signal.bilinear_zpk`, optionally pre-warped at one
    frequency) and run as second-order sections.

The integrator is kept outside the fractional part for a second reason: the
fractional memory is a finite filter of the error and cannot wind up; only the
integrator can, so the anti-windup of :mod:`neckid.control.fopid` acts on it
alone.

Coefficients come from pure functions; the classes only hold the state.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal

from neckid.errors import InputError

__all__ = [
    "gl_weights",
    "gl_truncation_bound",
    "gl_memory_length",
    "gl_frequency_response",
    "oustaloup_zpk",
    "oustaloup_sos",
    "tustin_integrator_response",
    "GLDerivative",
    "OustaloupDerivative",
    "FractionalIntegrator",
    "FORMS",
]

#: The two discrete forms of s^gamma this module offers.
FORMS = ("gl", "oustaloup")

# A memory longer than this many samples is refused: it would cost more than a
# millisecond per control period in numpy and means the tolerance asked is unreasonable.
_MAX_MEMORY = 2_000_000


def _check_positive(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise InputError(f"{name}={v}: must be a finite number > 0")
    return v


def _check_order(name: str, value: float, lo: float, hi: float, *, lo_open: bool = True,
                 hi_open: bool = False) -> float:
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        lb, rb = ("(" if lo_open else "["), (")" if hi_open else "]")
        raise InputError(f"{name}={v}: must lie in {lb}{lo}, {hi}{rb}")
    return v


def gl_weights(mu: float, n: int) -> np.ndarray:
    """Grünwald-Letnikov weights w_0..w_n of the order-mu backward difference.

    w_j = (-1)^j binom(mu, j), by the recursion w_j = w_{j-1} (1 - (mu + 1) / j)
    (Podlubny 1999, Equation 7.4), so that D^mu x(t_k) ~ h^-mu sum_j w_j x_{k-j}.

    Returns:
        array of shape (n + 1,), dimensionless.
    """
    if n < 0:
        raise InputError(f"n={n}: must be >= 0")
    j = np.arange(1, n + 1, dtype=float)
    w = np.empty(n + 1)
    w[0] = 1.0
    w[1:] = np.cumprod(1.0 - (mu + 1.0) / j)
    return w


def gl_frequency_response(mu: float, dt_s: float, n: int, omega_rad_s) -> np.ndarray:
    """Exact frequency response of the order-mu GL sum truncated to memory n.

    H(e^{j w h}) = h^-mu sum_{j=0}^{n} w_j e^{-j w h j}; complex array shaped like omega.
    """
    w = gl_weights(mu, n)
    om = np.atleast_1d(np.asarray(omega_rad_s, float))
    flat = om.ravel()
    j = np.arange(n + 1)
    out = np.empty(flat.size, complex)
    for start in range(0, flat.size, 64):  # chunks keep the (frequencies, taps) matrix small
        sl = slice(start, start + 64)
        out[sl] = np.exp(-1j * dt_s * np.outer(flat[sl], j)) @ w
    return (out * dt_s ** (-mu)).reshape(om.shape)


def gl_truncation_bound(mu: float, dt_s: float, omega_rad_s: float, n: int) -> float:
    """Upper bound on the relative frequency-response error of a GL memory of n samples.

    |H_n - H_inf| / |H_inf| <= |w_{n+1}| / (sin(w h / 2) (2 sin(w h / 2))^mu), for
    0 < mu < 1 and 0 < w h < pi (summation by parts: the tail weights are of one
    sign and decrease; see the module docstring). The same number bounds the
    phase error in radians (asin of it, to first order). The bound decreases with
    frequency, so it holds at every frequency from ``omega_rad_s`` up to the
    Nyquist frequency pi / h.
    """
    if mu == 0.0:
        return 0.0
    x = 0.5 * omega_rad_s * dt_s
    if not 0.0 < x < 0.5 * math.pi:
        raise InputError(f"omega_rad_s={omega_rad_s}: must lie between 0 and the Nyquist frequency "
                         f"{math.pi / dt_s:.6g} rad/s")
    # |w_{n+1}| = Gamma(n + 1 - mu) / (|Gamma(-mu)| Gamma(n + 2)), in logs for large n
    log_w = math.lgamma(n + 1 - mu) - math.lgamma(n + 2) - math.log(abs(math.gamma(-mu)))
    return math.exp(log_w) / (math.sin(x) * (2.0 * math.sin(x)) ** mu)


def gl_memory_length(mu: float, dt_s: float, omega_rad_s: float, rel_tol: float = 1e-3) -> int:
    """The shortest GL memory (samples) whose truncation bound at ``omega_rad_s`` is <= ``rel_tol``.

    Uses :func:`gl_truncation_bound`; for 12 rad/s, mu = 0.2, 1 kHz and 1e-3 this is
    about 10 s of memory. mu = 0 (an integer integrator) needs no memory (returns 0).
    """
    mu = _check_order("mu", mu, 0.0, 1.0, lo_open=False, hi_open=True)
    dt_s = _check_positive("dt_s", dt_s)
    omega_rad_s = _check_positive("omega_rad_s", omega_rad_s)
    rel_tol = _check_positive("rel_tol", rel_tol)
    if mu == 0.0:
        return 0
    lo, hi = 1, 1
    while gl_truncation_bound(mu, dt_s, omega_rad_s, hi) > rel_tol:
        lo, hi = hi, hi * 2
        if hi > _MAX_MEMORY:
            raise InputError(
                f"rel_tol={rel_tol}: needs a GL memory above {_MAX_MEMORY} samples at "
                f"omega={omega_rad_s} rad/s and dt={dt_s} s; use a larger tolerance or the Oustaloup form")
    while lo < hi:  # bisection: the bound decreases monotonically in n
        mid = (lo + hi) // 2
        if gl_truncation_bound(mu, dt_s, omega_rad_s, mid) > rel_tol:
            lo = mid + 1
        else:
            hi = mid
    return hi


def oustaloup_zpk(gamma: float, omega_b_rad_s: float, omega_h_rad_s: float, order: int):
    """Oustaloup's recursive approximation of s^gamma on [w_b, w_h] (continuous zpk).

    2N + 1 zeros and poles, k = -N..N (Oustaloup et al. 2000, Equation 15):
    w'_k = w_b (w_h/w_b)^((k + N + (1 - gamma)/2) / (2N + 1)) (zeros),
    w_k  = w_b (w_h/w_b)^((k + N + (1 + gamma)/2) / (2N + 1)) (poles),
    gain w_h^gamma, so that |H(j sqrt(w_b w_h))| = sqrt(w_b w_h)^gamma.

    Returns:
        (zeros, poles, gain) in rad/s, for scipy.signal.
    """
    gamma = _check_order("gamma", gamma, -1.0, 1.0, lo_open=True, hi_open=True)
    wb = _check_positive("omega_b_rad_s", omega_b_rad_s)
    wh = _check_positive("omega_h_rad_s", omega_h_rad_s)
    if wh <= wb:
        raise InputError(f"omega_h_rad_s={wh}: must be above omega_b_rad_s={wb}")
    if int(order) != order or order < 1:
        raise InputError(f"order={order}: must be an integer >= 1")
    n = int(order)
    k = np.arange(-n, n + 1)
    ratio = wh / wb
    zeros = -wb * ratio ** ((k + n + 0.5 * (1.0 - gamma)) / (2 * n + 1))
    poles = -wb * ratio ** ((k + n + 0.5 * (1.0 + gamma)) / (2 * n + 1))
    return zeros, poles, wh**gamma


def oustaloup_sos(gamma: float, omega_b_rad_s: float, omega_h_rad_s: float, order: int,
                  dt_s: float, prewarp_rad_s: float | None = None) -> np.ndarray:
    """The Oustaloup approximation of s^gamma, discretised by Tustin, as second-order sections.

    Tustin (bilinear) maps s = 2/h (z - 1)/(z + 1); with ``prewarp_rad_s`` the
    factor 2/h becomes w0 / tan(w0 h / 2), so the response is exact at w0.
    The band must lie below the Nyquist frequency pi / h.
    """
    dt_s = _check_positive("dt_s", dt_s)
    nyquist = math.pi / dt_s
    if omega_h_rad_s >= nyquist:
        raise InputError(f"omega_h_rad_s={omega_h_rad_s}: must be below the Nyquist frequency {nyquist:.6g} rad/s")
    z, p, k = oustaloup_zpk(gamma, omega_b_rad_s, omega_h_rad_s, order)
    fs = 1.0 / dt_s
    if prewarp_rad_s is not None:
        w0 = _check_positive("prewarp_rad_s", prewarp_rad_s)
        if w0 >= nyquist:
            raise InputError(f"prewarp_rad_s={w0}: must be below the Nyquist frequency {nyquist:.6g} rad/s")
        fs = w0 / (2.0 * math.tan(0.5 * w0 * dt_s))
    zd, pd, kd = signal.bilinear_zpk(z, p, k, fs)
    return signal.zpk2sos(zd, pd, kd)


def tustin_integrator_response(dt_s: float, omega_rad_s) -> np.ndarray:
    """Frequency response of the Tustin integrator h/2 (1 + z^-1)/(1 - z^-1)."""
    zinv = np.exp(-1j * np.asarray(omega_rad_s, float) * dt_s)
    return 0.5 * dt_s * (1.0 + zinv) / (1.0 - zinv)


class GLDerivative:
    """Stateful order-mu Grünwald-Letnikov derivative with a memory of ``n`` samples.

    ``step(x)`` returns h^-mu sum_{j=0}^{n} w_j x_{k-j}. The history lives in a
    doubled ring buffer, so each step is one contiguous dot product (O(n), about 20 us for 10 s at 1 kHz).
    """

    def __init__(self, mu: float, dt_s: float, n_memory: int):
        self.mu = _check_order("mu", mu, 0.0, 1.0, lo_open=False, hi_open=False)
        self.dt_s = _check_positive("dt_s", dt_s)
        if int(n_memory) != n_memory or n_memory < 0 or n_memory > _MAX_MEMORY:
            raise InputError(f"n_memory={n_memory}: must be an integer in [0, {_MAX_MEMORY}]")
        self.n_memory = int(n_memory)
        # reversed weights times h^-mu, so that the newest sample meets w_0
        self._coef = (gl_weights(self.mu, self.n_memory) * self.dt_s ** (-self.mu))[::-1].copy()
        self._m = self.n_memory + 1
        self.reset()

    def reset(self, x0: float = 0.0) -> None:
        """Set the whole memory to ``x0`` (as if the input had held that value forever)."""
        self._buf = np.full(2 * self._m, float(x0))
        self._pos = 0

    def peek(self, x: float) -> float:
        """The output ``step(x)`` would give, without changing the state."""
        m, pos = self._m, self._pos
        window = self._buf[pos + 1:pos + m]  # the n previous samples, oldest first
        return float(np.einsum("i,i->", self._coef[:-1], window) + self._coef[-1] * x)

    def step(self, x: float) -> float:
        m = self._m
        self._pos = (self._pos + 1) % m
        pos = self._pos
        # slot pos + m - 1 ... write the newest sample into both halves of the ring
        idx = (pos + m - 1) % m
        self._buf[idx] = x
        self._buf[idx + m] = x
        # einsum, not np.dot: a threaded BLAS dot on a loaded machine can cost
        # milliseconds per call in thread hand-offs; einsum stays single-threaded
        return float(np.einsum("i,i->", self._coef, self._buf[pos:pos + m]))

    def frequency_response(self, omega_rad_s) -> np.ndarray:
        """The exact response of this truncated sum (complex, shaped like omega)."""
        return gl_frequency_response(self.mu, self.dt_s, self.n_memory, omega_rad_s)


class OustaloupDerivative:
    """Stateful Tustin-discretised Oustaloup approximation of s^gamma (second-order sections)."""

    def __init__(self, gamma: float, dt_s: float, omega_b_rad_s: float, omega_h_rad_s: float,
                 order: int, prewarp_rad_s: float | None = None):
        self.gamma = float(gamma)
        self.dt_s = _check_positive("dt_s", dt_s)
        self.omega_b_rad_s, self.omega_h_rad_s, self.order = float(omega_b_rad_s), float(omega_h_rad_s), int(order)
        self.sos = oustaloup_sos(gamma, omega_b_rad_s, omega_h_rad_s, order, dt_s, prewarp_rad_s)
        self._zi_unit = signal.sosfilt_zi(self.sos)  # steady state for a unit constant input
        self.reset()

    def reset(self, x0: float = 0.0) -> None:
        """The state of a constant input ``x0`` held forever (zero state for x0 = 0)."""
        self._zi = self._zi_unit * float(x0)

    def _run(self, x: float):
        # direct form II transposed, section by section (what sosfilt does, without its call overhead)
        zi = self._zi.copy()
        v = float(x)
        for s, (b0, b1, b2, _, a1, a2) in enumerate(self.sos):
            y = b0 * v + zi[s, 0]
            zi[s, 0] = b1 * v - a1 * y + zi[s, 1]
            zi[s, 1] = b2 * v - a2 * y
            v = y
        return v, zi

    def peek(self, x: float) -> float:
        return self._run(x)[0]

    def step(self, x: float) -> float:
        y, self._zi = self._run(x)
        return y

    def frequency_response(self, omega_rad_s) -> np.ndarray:
        om = np.asarray(omega_rad_s, float)
        _, h = signal.sosfreqz(self.sos, worN=np.atleast_1d(om).ravel() * self.dt_s)
        return h.reshape(om.shape)


class FractionalIntegrator:
    """Discrete s^-lambda = (Tustin integrator) * s^(1 - lambda), 0 < lambda <= 1.

    ``form`` "gl": the fractional part is a :class:`GLDerivative` whose memory is
    ``n_memory`` samples, or, when None, :func:`gl_memory_length` at
    ``omega_rad_s`` and ``rel_tol``. ``form`` "oustaloup": an
    :class:`OustaloupDerivative` of ``order`` on [omega_b, omega_h] (defaults:
    two decades either side of ``omega_rad_s``, capped at 0.3 times Nyquist),
    pre-warped at ``omega_rad_s``.

    The integrator state ``x`` is public to the controller (anti-windup):
    ``derivative(e)`` advances the fractional memory and returns its output v,
    ``increment(v)`` the Tustin increment h/2 (v + v_prev) that ``commit`` adds.
    """

    def __init__(self, lam: float, dt_s: float, form: str = "gl", *, omega_rad_s: float = 12.0,
                 rel_tol: float = 1e-3, n_memory: int | None = None, order: int = 5,
                 omega_b_rad_s: float | None = None, omega_h_rad_s: float | None = None):
        self.lam = _check_order("lambda", lam, 0.0, 1.0)
        self.dt_s = _check_positive("dt_s", dt_s)
        if form not in FORMS:
            raise InputError(f"form={form!r}: must be one of {', '.join(FORMS)}")
        self.form = form
        mu = 1.0 - self.lam
        if form == "gl" or mu == 0.0:
            if n_memory is None:
                n_memory = gl_memory_length(mu, self.dt_s, omega_rad_s, rel_tol)
            self.part = GLDerivative(mu, self.dt_s, n_memory)
        else:
            nyq = math.pi / self.dt_s
            wb = omega_b_rad_s if omega_b_rad_s is not None else omega_rad_s / 100.0
            wh = omega_h_rad_s if omega_h_rad_s is not None else min(100.0 * omega_rad_s, 0.3 * nyq)
            self.part = OustaloupDerivative(mu, self.dt_s, wb, wh, order, prewarp_rad_s=omega_rad_s)
        self.reset()

    def reset(self, e0: float = 0.0, x0: float = 0.0) -> None:
        """Memory as if the input had been ``e0`` forever; integrator output ``x0``."""
        self.part.reset(e0)
        self._v_prev = self.part.peek(e0)
        self.x = float(x0)

    def derivative(self, e: float) -> float:
        return self.part.step(e)

    def increment(self, v: float) -> float:
        return 0.5 * self.dt_s * (v + self._v_prev)

    def commit(self, v: float, integrate: bool = True) -> None:
        if integrate:
            self.x += self.increment(v)
        self._v_prev = v

    def step(self, e: float) -> float:
        """Advance one sample without any limit; returns the new integrator output."""
        v = self.derivative(e)
        self.commit(v)
        return self.x

    def frequency_response(self, omega_rad_s) -> np.ndarray:
        """The exact response of the discrete operator (complex, shaped like omega)."""
        return tustin_integrator_response(self.dt_s, omega_rad_s) * self.part.frequency_response(omega_rad_s)
