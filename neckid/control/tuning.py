"""Monje's tuning of a fractional-order PI for crossover, phase margin and iso-damping.

The thesis (Section 6.1, Equations 6.3 and 6.4) tunes C(s) = kp + ki s^-lambda
with Monje's method (Monje et al., "Tuning and auto-tuning of fractional order
controllers for industry applications", Control Eng. Practice 16, 2008) for three
specifications at the gain crossover frequency w_c:

1. |C(j w_c) G(j w_c)| = 1                   (crossover at w_c),
2. arg C(j w_c) G(j w_c) = -pi + phi_m        (phase margin phi_m),
3. d arg C(j w) G(j w) / d w = 0 at w_c        (flat phase: iso-damping, the
   overshoot does not change with the plant gain).

With C(j w) = kp (1 + x (w_c / w)^lambda e^{-j lambda pi / 2}), x = ki w_c^-lambda / kp,
condition 2 fixes x for each lambda in closed form, condition 3 is then one
equation in lambda (solved by a scan and Brent's method), and condition 1 gives
kp. That solution seeds :func:`scipy.optimize.least_squares` on the three
closed-form residuals, which returns the values reported; the margins actually
met are measured afterwards on a frequency grid (:func:`loop_margins`).

The integer PI tuned "to the same specifications" (:func:`tune_pi`) fixes
lambda = 1 and meets conditions 1 and 2 only: a PI has one parameter too few for
the flat phase.

The discrete controllers live in :mod:`neckid.control.fopid`; their s^-lambda in
:mod:`neckid.control.fractional`. Orders here satisfy 0 < lambda <= 1.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy import optimize

from neckid.control.lti import LinearPlant
from neckid.errors import InputError
from neckid.units import DEG2RAD, RAD2DEG

__all__ = [
    "fopi_response",
    "fopi_phase",
    "fopi_phase_slope",
    "loop_residuals",
    "loop_margins",
    "LoopMargins",
    "FOPITuning",
    "tune_fopi",
    "tune_pi",
    "THESIS_EQ_6_4",
]

#: Equation 6.4 of the thesis, C(s) = 1.7595866 + 4.7817906 s^-0.8 (rpm per deg).
THESIS_EQ_6_4 = {"kp": 1.7595866, "ki": 4.7817906, "lam": 0.8}

# Residual below which a solution is accepted (the acceptance asks 1e-3; the
# solver reaches ~1e-12 when a solution exists).
_ACCEPT = 1e-9
# Frequencies the margins are searched over, relative to w_c.
_SPAN = (1e-4, 1e4)


def fopi_response(omega_rad_s, kp: float, ki: float, lam: float) -> np.ndarray:
    """C(j w) = kp + ki (j w)^-lambda, the continuous FOPI (Equation 6.3), complex."""
    w = np.asarray(omega_rad_s, float)
    return kp + ki * w ** (-lam) * np.exp(-0.5j * lam * math.pi)


def fopi_phase(omega_rad_s, kp: float, ki: float, lam: float) -> np.ndarray:
    """arg C(j w), rad: in (-lambda pi / 2, 0) for positive gains, no unwrapping needed."""
    return np.angle(fopi_response(omega_rad_s, kp, ki, lam))


def fopi_phase_slope(omega_rad_s, kp: float, ki: float, lam: float) -> np.ndarray:
    """d arg C(j w) / d w = Im(C'/C) with C' = -lambda ki w^(-lambda-1) e^{-j lambda pi/2}, rad per rad/s."""
    w = np.asarray(omega_rad_s, float)
    dc = -lam * ki * w ** (-lam - 1.0) * np.exp(-0.5j * lam * math.pi)
    return np.imag(dc / fopi_response(w, kp, ki, lam))


def loop_residuals(plant: LinearPlant, kp: float, ki: float, lam: float, wc_rad_s: float,
                   pm_rad: float) -> np.ndarray:
    """The three specification residuals at w_c: |L| - 1, arg L + pi - phi_m (rad), d arg L / dw."""
    mag = abs(fopi_response(wc_rad_s, kp, ki, lam)) * plant.magnitude(wc_rad_s) - 1.0
    phase = fopi_phase(wc_rad_s, kp, ki, lam) + plant.phase(wc_rad_s) + math.pi - pm_rad
    phase = math.remainder(float(phase), 2.0 * math.pi)  # the margin is read modulo a full turn
    slope = fopi_phase_slope(wc_rad_s, kp, ki, lam) + plant.phase_slope(wc_rad_s)
    return np.array([float(mag), phase, float(slope)])


@dataclass(frozen=True)
class LoopMargins:
    """What an open loop L = C G actually achieves (measured, not assumed).

    Attributes:
        crossover_rad_s: the gain crossover nearest the requested one (|L| = 1).
        phase_margin_deg: 180 + arg L there, deg.
        phase_slope_rad_per_rad_s: d arg L / d w at the crossover.
        gain_margin_db: -20 log10 |L| at the first phase crossover (arg L = -180 deg);
            inf when the phase never reaches -180 deg in the searched band.
        phase_crossover_rad_s: that frequency (inf when none).
    """

    crossover_rad_s: float
    phase_margin_deg: float
    phase_slope_rad_per_rad_s: float
    gain_margin_db: float
    phase_crossover_rad_s: float


def _open_loop(plant: LinearPlant, kp: float, ki: float, lam: float, w):
    mag = np.abs(fopi_response(w, kp, ki, lam)) * plant.magnitude(w)
    phase = fopi_phase(w, kp, ki, lam) + plant.phase(w)
    return mag, phase


def loop_margins(plant: LinearPlant, kp: float, ki: float, lam: float, wc_rad_s: float) -> LoopMargins:
    """Measure crossover, phase margin, phase slope and gain margin of C G around ``wc_rad_s``."""
    w = wc_rad_s * np.logspace(math.log10(_SPAN[0]), math.log10(_SPAN[1]), 4001)
    mag, phase = _open_loop(plant, kp, ki, lam, w)
    logm = np.log(mag)
    crossings = np.flatnonzero(np.sign(logm[:-1]) != np.sign(logm[1:]))
    if crossings.size == 0:
        raise InputError(f"the open loop never crosses 0 dB between {w[0]:.3g} and {w[-1]:.3g} rad/s")

    def logmag(x):
        return float(np.log(_open_loop(plant, kp, ki, lam, x)[0]))

    roots = [optimize.brentq(logmag, w[i], w[i + 1], xtol=1e-14, rtol=1e-14) for i in crossings]
    wx = min(roots, key=lambda r: abs(math.log(r / wc_rad_s)))
    ph = float(_open_loop(plant, kp, ki, lam, wx)[1])
    pm = math.remainder(ph + math.pi, 2.0 * math.pi) * RAD2DEG
    slope = float(fopi_phase_slope(wx, kp, ki, lam) + plant.phase_slope(wx))
    # phase crossovers: the unwrapped phase passing an odd multiple of -pi
    turns = np.floor((phase + math.pi) / (2.0 * math.pi))
    idx = np.flatnonzero(turns[:-1] != turns[1:])
    if idx.size == 0:
        gm, w180 = math.inf, math.inf
    else:
        i = int(idx[0])
        target = -math.pi + 2.0 * math.pi * max(turns[i], turns[i + 1])

        def ph_err(x):
            return float(_open_loop(plant, kp, ki, lam, x)[1]) - target

        w180 = optimize.brentq(ph_err, w[i], w[i + 1], xtol=1e-14, rtol=1e-14)
        gm = -20.0 * math.log10(float(_open_loop(plant, kp, ki, lam, w180)[0]))
    return LoopMargins(float(wx), float(pm), slope, float(gm), float(w180))


@dataclass(frozen=True)
class FOPITuning:
    """A tuned C(s) = kp + ki s^-lam and what it meets.

    Attributes:
        kp, ki, lam: the gains (units of the plant's input per unit of its output,
            ki per s^lam) and the order 0 < lam <= 1.
        wc_rad_s, pm_deg: the specifications.
        residuals: the three specification residuals (|L| - 1, phase in rad,
            phase slope in rad per rad/s) at w_c, from :func:`loop_residuals`.
        margins: the margins measured on the open loop (:func:`loop_margins`).
        flat_phase: whether the flat-phase condition was imposed (False for the PI).
    """

    kp: float
    ki: float
    lam: float
    wc_rad_s: float
    pm_deg: float
    residuals: tuple
    margins: LoopMargins
    flat_phase: bool = True

    def as_dict(self) -> dict:
        """JSON-ready: an infinite gain margin (no phase crossover) becomes None."""
        d = asdict(self)
        for key in ("gain_margin_db", "phase_crossover_rad_s"):
            if math.isinf(d["margins"][key]):
                d["margins"][key] = None
        d["residuals"] = dict(zip(("magnitude", "phase_rad", "phase_slope_rad_per_rad_s"), self.residuals))
        return d


def _check_specs(wc_rad_s: float, pm_deg: float) -> tuple[float, float]:
    wc, pm = float(wc_rad_s), float(pm_deg)
    if not math.isfinite(wc) or wc <= 0.0:
        raise InputError(f"wc_rad_s={wc}: the crossover frequency must be a finite number > 0")
    if not math.isfinite(pm) or not 0.0 < pm < 180.0:
        raise InputError(f"pm_deg={pm}: the phase margin must lie in (0, 180) deg")
    return wc, pm


def _target_phase(plant: LinearPlant, wc: float, pm: float) -> float:
    """The phase arg C(j w_c) the controller must contribute (rad), checked feasible for a FOPI."""
    phi = math.remainder(-math.pi + pm * DEG2RAD - float(plant.phase(wc)), 2.0 * math.pi)
    if not -0.5 * math.pi < phi < 0.0:
        raise InputError(
            f"at wc={wc} rad/s the plant's phase is {float(plant.phase(wc)) * RAD2DEG:.6g} deg: a phase margin "
            f"of {pm} deg needs {phi * RAD2DEG:.6g} deg from the controller, but a PI or FOPI gives "
            "between -90 and 0 deg")
    return phi


def _gains_for_order(plant: LinearPlant, wc: float, phi: float, lam: float):
    """kp, ki meeting conditions 1 and 2 exactly for a given order (closed form); None if none."""
    t = math.tan(-phi)
    s, c = math.sin(0.5 * lam * math.pi), math.cos(0.5 * lam * math.pi)
    den = s - t * c
    if den <= 0.0:
        return None
    x = t / den
    kp = 1.0 / (float(plant.magnitude(wc)) * abs(1.0 + x * complex(c, -s)))
    return kp, x * kp * wc**lam


def _slope_for_order(plant: LinearPlant, wc: float, phi: float, lam: float) -> float:
    gains = _gains_for_order(plant, wc, phi, lam)
    return float(fopi_phase_slope(wc, gains[0], gains[1], lam) + plant.phase_slope(wc))


def _residuals(plant, wc, pm_rad):
    def fun(p):
        return loop_residuals(plant, p[0], p[1], p[2], wc, pm_rad)
    return fun


def tune_fopi(plant: LinearPlant, wc_rad_s: float, pm_deg: float) -> FOPITuning:
    """Solve kp, ki, lambda for crossover ``wc_rad_s``, margin ``pm_deg`` and a flat phase.

    Raises:
        InputError: the specifications are outside their ranges, or no FOPI with
            positive gains and 0 < lambda <= 1 meets them (the message says why).
    """
    wc, pm = _check_specs(wc_rad_s, pm_deg)
    phi = _target_phase(plant, wc, pm)
    lam_min = -2.0 * phi / math.pi  # below it no positive gains reach the phase
    grid = lam_min + (1.0 - lam_min) * np.linspace(1e-6, 1.0, 2001)
    f = np.array([_slope_for_order(plant, wc, phi, lam) for lam in grid])
    roots = [optimize.brentq(lambda lam: _slope_for_order(plant, wc, phi, lam), grid[i], grid[i + 1], xtol=1e-15)
             for i in np.flatnonzero(np.sign(f[:-1]) * np.sign(f[1:]) <= 0)]
    if not roots:
        raise InputError(
            f"no FOPI with 0 < lambda <= 1 gives a flat phase at wc={wc} rad/s with pm={pm} deg "
            f"(the loop's phase slope stays between {f.min():.4g} and {f.max():.4g} rad per rad/s)")
    # Several orders can flatten the phase; the largest is the one closest to an integer PI
    # (the least fractional memory), and the one Monje's tables report.
    lam0 = max(roots)
    kp0, ki0 = _gains_for_order(plant, wc, phi, lam0)
    fun = _residuals(plant, wc, pm * DEG2RAD)
    sol = optimize.least_squares(fun, [kp0, ki0, lam0], bounds=([0.0, 0.0, 1e-9], [np.inf, np.inf, 1.0]),
                                 xtol=1e-15, ftol=1e-15, gtol=1e-15, x_scale="jac")
    kp, ki, lam = (float(v) for v in sol.x)
    res = fun(sol.x)
    if not np.all(np.abs(res) < _ACCEPT):
        raise InputError(f"the tuning did not converge: residuals {np.abs(res).max():.3g} at wc={wc} rad/s, pm={pm} deg")
    return FOPITuning(kp, ki, lam, wc, pm, tuple(float(r) for r in res), loop_margins(plant, kp, ki, lam, wc))


def tune_pi(plant: LinearPlant, wc_rad_s: float, pm_deg: float) -> FOPITuning:
    """The integer PI kp + ki / s meeting crossover and phase margin (closed form, no flat phase)."""
    wc, pm = _check_specs(wc_rad_s, pm_deg)
    phi = _target_phase(plant, wc, pm)
    kp, ki = _gains_for_order(plant, wc, phi, 1.0)
    res = loop_residuals(plant, kp, ki, 1.0, wc, pm * DEG2RAD)
    return FOPITuning(float(kp), float(ki), 1.0, wc, pm, tuple(float(r) for r in res),
                      loop_margins(plant, kp, ki, 1.0, wc), flat_phase=False)
