"""A linear plant G(s) = num(s) / den(s) e^{-L s}, for tuning and simulating controllers.

Coefficients are in descending powers of s, as in scipy.signal and MATLAB: the
thesis's motor plant (Section 6.1, Equation 6.1), 54.89 / (s + 54.89) * 6 / s,
is ``LinearPlant(num=(329.34,), den=(1, 54.89, 0))`` (input rpm, output deg).

The phase is the continuous (unwrapped) one, the sum of the angles of the
factors (j w - r) over the roots r, minus w L: this is the branch that phase
margins are read on, and it is differentiable in w in closed form,
d arg G / dw = Re(N'/N - D'/D)(j w) - L.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import signal

from neckid.errors import InputError

__all__ = ["LinearPlant", "THESIS_MOTOR_PLANT"]


def _coefficients(name: str, values) -> np.ndarray:
    try:
        arr = np.atleast_1d(np.asarray(values, dtype=float))
    except (TypeError, ValueError):
        raise InputError(f"{name}={values!r}: expected numbers") from None
    if arr.ndim != 1 or arr.size == 0:
        raise InputError(f"{name}: expected a non-empty list of coefficients")
    bad = ~np.isfinite(arr)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"{name}[{i}]={float(arr[i])}: must be a finite number")
    nz = np.flatnonzero(arr != 0.0)
    if nz.size == 0:
        raise InputError(f"{name}={arr.tolist()}: must not be all zero")
    return arr[nz[0]:]  # leading zeros carry no degree


@dataclass(frozen=True)
class LinearPlant:
    """G(s) = num(s) / den(s) * exp(-delay_s s), proper (deg num <= deg den).

    Attributes:
        num, den: polynomial coefficients, descending powers of s.
        delay_s: pure time delay L >= 0, s.
    """

    num: tuple
    den: tuple
    delay_s: float = 0.0

    def __post_init__(self):
        num = _coefficients("num", self.num)
        den = _coefficients("den", self.den)
        if num.size > den.size:
            raise InputError(
                f"num has degree {num.size - 1} above the degree {den.size - 1} of den: the plant must be proper")
        delay = float(self.delay_s)
        if not math.isfinite(delay) or delay < 0.0:
            raise InputError(f"delay_s={delay}: must be a finite number >= 0")
        object.__setattr__(self, "num", tuple(float(v) for v in num))
        object.__setattr__(self, "den", tuple(float(v) for v in den))
        object.__setattr__(self, "delay_s", delay)

    def scaled(self, gain: float) -> "LinearPlant":
        """The same plant with its gain multiplied by ``gain`` (a model-gain change)."""
        return LinearPlant(tuple(gain * v for v in self.num), self.den, self.delay_s)

    def response(self, omega_rad_s) -> np.ndarray:
        """G(j w), complex, shaped like omega."""
        s = 1j * np.asarray(omega_rad_s, float)
        return np.polyval(self.num, s) / np.polyval(self.den, s) * np.exp(-s * self.delay_s)

    def magnitude(self, omega_rad_s) -> np.ndarray:
        return np.abs(self.response(omega_rad_s))

    @staticmethod
    def _poly_phase(coef, w) -> np.ndarray:
        roots = np.roots(coef)
        s = 1j * np.asarray(w, float)[..., None]
        return np.angle(coef[0]) + np.sum(np.angle(s - roots), axis=-1)

    def phase(self, omega_rad_s) -> np.ndarray:
        """Unwrapped arg G(j w), rad."""
        w = np.asarray(omega_rad_s, float)
        return self._poly_phase(self.num, w) - self._poly_phase(self.den, w) - w * self.delay_s

    def phase_slope(self, omega_rad_s) -> np.ndarray:
        """d arg G(j w) / d w in closed form, rad per rad/s."""
        s = 1j * np.asarray(omega_rad_s, float)
        n, d = np.asarray(self.num), np.asarray(self.den)
        dn = np.polyder(n) if n.size > 1 else np.zeros(1)
        dd = np.polyder(d) if d.size > 1 else np.zeros(1)
        return np.real(np.polyval(dn, s) / np.polyval(n, s) - np.polyval(dd, s) / np.polyval(d, s)) - self.delay_s

    def state_space(self):
        """(A, B, C, D) of the rational part (the delay is not included)."""
        return signal.tf2ss(self.num, self.den)

    def discrete_state_space(self, dt_s: float):
        """Exact zero-order-hold discretisation (A, B, C, D) of the rational part."""
        a, b, c, d = self.state_space()
        ad, bd, cd, dd, _ = signal.cont2discrete((a, b, c, d), dt_s, method="zoh")
        return ad, bd, cd, dd

    def delay_samples(self, dt_s: float) -> int:
        """The delay as a whole number of samples of ``dt_s`` (refused when it is not one)."""
        n = self.delay_s / dt_s
        k = int(round(n))
        if abs(n - k) > 1e-6 * max(1.0, n):
            raise InputError(f"delay_s={self.delay_s}: must be a whole number of samples of dt_s={dt_s}")
        return k


#: The motor plant of thesis Section 6.1 (Equation 6.1), rpm -> deg.
THESIS_MOTOR_PLANT = LinearPlant(num=(329.34,), den=(1.0, 54.89, 0.0))  # 54.89 * k_enc, k_enc = 6
