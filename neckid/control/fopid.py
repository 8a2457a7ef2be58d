"""Discrete FOPI and FOPID blocks with anti-windup and bumpless start.

u = kp e + ki s^-lambda e + kd s^mu e (thesis Equation 6.2; with kd = 0 the FOPI
of Equation 6.3). s^-lambda is :class:`neckid.control.fractional.FractionalIntegrator`
(an integer integrator after a fractional derivative of order 1 - lambda, in the
Grünwald-Letnikov or the Oustaloup form); s^mu is a GL or Oustaloup derivative.

Anti-windup: output limits with *conditional integration* (clamping). An
integrator increment that would drive the output past a limit is cut to the part
that just reaches it, and while the output is saturated the integrator holds
(it is never moved back: nothing is un-integrated). For a fractional integrator this is the natural
choice: the fractional memory (a finite filter of the error) is bounded and must
keep the true error history to stay a fractional operator, so only the integer
integrator after it can wind up, and clamping freezes exactly that state.
Back-calculation would need a tracking time constant, and a fractional
integrator has none (ki s^-lambda has no single time constant to scale it by).

Bumpless start: :meth:`FOPID.start` begins the fractional integral at switch-on,
fills the derivative's memory with the current error, and sets the integrator so
that the first output equals the command already applied (for example the drive's current velocity
command when the loop is switched on); :meth:`FOPID.reset` starts from rest.

:class:`PositionFOPI` is the single-axis position loop of thesis Section 6.1
(Figure 6.1): position error in, velocity command out, with Equation 6.4's gains.
"""

from __future__ import annotations

import math
from typing import Any, Literal, Mapping

import numpy as np

from neckid.configio import FieldError, Float, NonNegFloat, PosFloat, schema, validate_config
from neckid.control.fractional import (
    FORMS,
    FractionalIntegrator,
    GLDerivative,
    OustaloupDerivative,
    gl_memory_length,
)
from neckid.control.tuning import THESIS_EQ_6_4
from neckid.errors import ConfigError, InputError
from neckid.necks.limits import Limits

__all__ = ["FOPID", "FOPI", "PositionFOPI", "PositionFOPIConfig", "THESIS_SI_GAIN_FACTOR"]

#: Equation 6.4 maps a position error in deg to a velocity command in rpm; in SI
#: (rad -> rad/s) the same controller has its gains multiplied by
#: (2 pi / 60) / (pi / 180) = 6 (rad/s per rad for each rpm per deg), which is k_enc.
THESIS_SI_GAIN_FACTOR = (2.0 * math.pi / 60.0) / (math.pi / 180.0)


def _finite(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{name}={v}: must be a finite number")
    return v


class FOPID:
    """A discrete fractional-order PID: u = kp e + ki s^-lam e + kd s^mu e, output-limited.

    Args:
        kp, ki, lam: proportional gain, integral gain (ki >= 0) and order 0 < lam <= 1.
        dt_s: the sample period, s.
        kd, mu: derivative gain and order 0 < mu <= 1 (kd = 0: a FOPI).
        form: "gl" or "oustaloup" (:mod:`neckid.control.fractional`).

    After each :meth:`update`, ``saturated`` says whether the output was clipped and
    ``holding`` whether the integrator was held (conditional integration).
        u_min, u_max: output limits (anti-windup by conditional integration).
        omega_rad_s: the frequency the discretisation is accurate at (the crossover):
            the GL memory is :func:`gl_memory_length` there at ``rel_tol``; the
            Oustaloup band is centred and pre-warped there.
        n_memory, order, omega_b_rad_s, omega_h_rad_s: override the GL memory
            (samples) or the Oustaloup order and band.
    """

    def __init__(self, kp: float, ki: float, lam: float, dt_s: float, *, kd: float = 0.0, mu: float = 0.5,
                 form: str = "gl", u_min: float = -math.inf, u_max: float = math.inf,
                 omega_rad_s: float = 12.0, rel_tol: float = 1e-3, n_memory: int | None = None,
                 order: int = 5, omega_b_rad_s: float | None = None, omega_h_rad_s: float | None = None):
        self.kp, self.ki, self.kd = _finite("kp", kp), _finite("ki", ki), _finite("kd", kd)
        if self.ki < 0.0:
            raise InputError(f"ki={self.ki}: must be >= 0")
        if math.isnan(u_min) or math.isnan(u_max) or not u_min < u_max:
            raise InputError(f"u_min={u_min}, u_max={u_max}: need u_min < u_max")
        self.u_min, self.u_max = float(u_min), float(u_max)
        if form not in FORMS:
            raise InputError(f"form={form!r}: must be one of {', '.join(FORMS)}")
        self.form, self.dt_s = form, float(dt_s)
        self.integrator = FractionalIntegrator(lam, dt_s, form, omega_rad_s=omega_rad_s, rel_tol=rel_tol,
                                               n_memory=n_memory, order=order, omega_b_rad_s=omega_b_rad_s,
                                               omega_h_rad_s=omega_h_rad_s)
        self.lam = self.integrator.lam
        self.mu = float(mu)
        self.derivative = None
        if self.kd != 0.0:
            if not (math.isfinite(self.mu) and 0.0 < self.mu <= 1.0):
                raise InputError(f"mu={self.mu}: must lie in (0, 1]")
            if form == "gl" or self.mu == 1.0:
                n = n_memory if n_memory is not None else (
                    1 if self.mu == 1.0 else gl_memory_length(self.mu, self.dt_s, omega_rad_s, rel_tol))
                self.derivative = GLDerivative(self.mu, self.dt_s, n)
            else:
                nyq = math.pi / self.dt_s
                wb = omega_b_rad_s if omega_b_rad_s is not None else omega_rad_s / 100.0
                wh = omega_h_rad_s if omega_h_rad_s is not None else min(100.0 * omega_rad_s, 0.3 * nyq)
                self.derivative = OustaloupDerivative(self.mu, self.dt_s, wb, wh, order, prewarp_rad_s=omega_rad_s)
        self.saturated = self.holding = False
        self.reset()

    def reset(self) -> None:
        """Start from rest: zero error history, zero integral."""
        self.integrator.reset(0.0, 0.0)
        if self.derivative is not None:
            self.derivative.reset(0.0)
        self.output = 0.0
        self.saturated = self.holding = False

    def start(self, error: float, output: float) -> None:
        """Bumpless start: the next ``update(error)`` returns ``output``.

        The fractional integral starts at switch-on (its memory is empty, the
        lower terminal of the integral is now: a memory filled with the current
        error would stand for an integral over a past the controller never saw, and
        unwinding it would take the whole memory length). The derivative's memory
        is filled with the current error (no rate of change assumed, so no
        derivative kick). The integrator state takes up the difference between
        ``output`` and the proportional, derivative and first integral terms. With
        ki = 0 there is no integrator to take it up, and a difference is refused.
        """
        e, u = _finite("error", error), _finite("output", output)
        if not self.u_min <= u <= self.u_max:
            raise InputError(f"output={u}: outside the limits [{self.u_min}, {self.u_max}]")
        integ = self.integrator
        integ.reset(0.0, 0.0)
        d0 = 0.0
        if self.derivative is not None:
            self.derivative.reset(e)
            d0 = self.derivative.peek(e)
        rest = u - self.kp * e - self.kd * d0
        if self.ki == 0.0:
            if abs(rest) > 1e-12 * max(1.0, abs(u)):
                raise InputError(f"output={u}: a controller with ki=0 cannot start bumplessly at error={e}")
        else:
            # the next update adds the Tustin increment of the first fractional-derivative sample
            integ.x = rest / self.ki - integ.increment(integ.part.peek(e))
        self.output = u
        self.saturated = self.holding = False

    def update(self, error: float) -> float:
        """One sample: the limited output for this error (conditional integration)."""
        e = _finite("error", error)
        integ = self.integrator
        v = integ.derivative(e)
        dx = integ.increment(v)
        p = self.kp * e
        if self.derivative is not None:
            p += self.kd * self.derivative.step(e)
        x_old = integ.x
        trial = p + self.ki * (x_old + dx)
        push = self.ki * dx
        integ.commit(v)
        hold = False
        # conditional integration: an increment that drives the output past a limit is cut to
        # the part that reaches the limit (never below the old state: nothing is un-integrated)
        if trial > self.u_max and push > 0.0:
            integ.x, hold = max(x_old, (self.u_max - p) / self.ki), True
        elif trial < self.u_min and push < 0.0:
            integ.x, hold = min(x_old, (self.u_min - p) / self.ki), True
        self.holding = hold
        u = p + self.ki * integ.x
        self.saturated = not self.u_min <= u <= self.u_max
        self.output = float(min(max(u, self.u_min), self.u_max))
        return self.output

    @property
    def integral(self) -> float:
        """The integral term ki x (output units)."""
        return self.ki * self.integrator.x

    def frequency_response(self, omega_rad_s) -> np.ndarray:
        """The unsaturated discrete controller's exact frequency response (complex)."""
        h = self.kp + self.ki * self.integrator.frequency_response(omega_rad_s)
        if self.derivative is not None:
            h = h + self.kd * self.derivative.frequency_response(omega_rad_s)
        return h


class FOPI(FOPID):
    """A discrete FOPI, u = kp e + ki s^-lam e (thesis Equation 6.3): a :class:`FOPID` with kd = 0."""

    def __init__(self, kp: float, ki: float, lam: float, dt_s: float, **kwargs):
        if kwargs.get("kd", 0.0) != 0.0:
            raise InputError(f"kd={kwargs['kd']}: a FOPI has no derivative term; use FOPID")
        super().__init__(kp, ki, lam, dt_s, **kwargs)


@schema
class PositionFOPIConfig:
    """The settings of a :class:`PositionFOPI` (e.g. a ``fopi:`` block of a twin config).

    Defaults: thesis Equation 6.4 in SI (see :class:`PositionFOPI`); ``velocity_max_rad_s``
    None means the neck's :class:`neckid.necks.limits.Limits` value. Validated by the
    project's config schema (:func:`neckid.configio.schema`): strict numbers, unknown
    keys refused, one-line errors naming the key, the value and the rule.
    """

    kp: Float = THESIS_EQ_6_4["kp"] * THESIS_SI_GAIN_FACTOR
    ki: NonNegFloat = THESIS_EQ_6_4["ki"] * THESIS_SI_GAIN_FACTOR
    lam: PosFloat = THESIS_EQ_6_4["lam"]
    velocity_max_rad_s: PosFloat | None = None
    form: Literal[FORMS] = "gl"  # type: ignore[valid-type]
    crossover_rad_s: PosFloat = 12.0

    def __post_init__(self) -> None:
        if not self.lam <= 1.0:
            raise FieldError("lam", self.lam, "must lie in (0, 1]")

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any] | None) -> PositionFOPIConfig:
        """Build from a parsed YAML mapping (None: the defaults); errors read ``fopi.KEY = value: rule``."""
        data = {} if data is None else data
        if not isinstance(data, Mapping):
            raise ConfigError(f"fopi: expected a mapping, got {type(data).__name__}")
        try:
            return validate_config(cls, dict(data))
        except ConfigError as exc:
            raise ConfigError(f"fopi.{exc}") from None


class PositionFOPI:
    """The single-axis position loop of thesis Section 6.1 (Figure 6.1) in SI units.

    ``update(target_rad, measured_rad, dt_s)`` returns the motor velocity command
    in rad/s. The defaults are Equation 6.4, C(s) = 1.7595866 + 4.7817906 s^-0.8,
    converted from rpm per deg to (rad/s) per rad (times
    :data:`THESIS_SI_GAIN_FACTOR` = 6), for the plant of Equation 6.1 in SI:
    G(s) = 54.89 / (s (s + 54.89)) rad per (rad/s). The command is limited to
    +-``velocity_max_rad_s`` (default :class:`neckid.necks.limits.Limits`'s
    ``motor_velocity_max_rad_s``), with conditional integration.

    The control period is fixed by the first call (the fractional memory is
    sampled at it); a later call with another ``dt_s`` is refused. :meth:`switch_on`
    hands over bumplessly from another loop (e.g. profile position) that was
    commanding ``command_rad_s``.
    """

    def __init__(self, kp: float = THESIS_EQ_6_4["kp"] * THESIS_SI_GAIN_FACTOR,
                 ki: float = THESIS_EQ_6_4["ki"] * THESIS_SI_GAIN_FACTOR, lam: float = THESIS_EQ_6_4["lam"],
                 *, velocity_max_rad_s: float | None = None, form: str = "gl", crossover_rad_s: float = 12.0):
        self.kp, self.ki, self.lam = float(kp), float(ki), float(lam)
        vmax = Limits().motor_velocity_max_rad_s if velocity_max_rad_s is None else float(velocity_max_rad_s)
        if not math.isfinite(vmax) or vmax <= 0.0:
            raise InputError(f"velocity_max_rad_s={vmax}: must be a finite number > 0")
        self.velocity_max_rad_s = vmax
        self.form, self.crossover_rad_s = form, float(crossover_rad_s)
        self._ctrl: FOPID | None = None

    @classmethod
    def from_config(cls, config: PositionFOPIConfig) -> PositionFOPI:
        return cls(config.kp, config.ki, config.lam, velocity_max_rad_s=config.velocity_max_rad_s,
                   form=config.form, crossover_rad_s=config.crossover_rad_s)

    def _controller(self, dt_s: float) -> FOPID:
        dt = _finite("dt_s", dt_s)
        if dt <= 0.0:
            raise InputError(f"dt_s={dt}: must be > 0")
        if self._ctrl is None:
            self._ctrl = FOPI(self.kp, self.ki, self.lam, dt, form=self.form, u_min=-self.velocity_max_rad_s,
                              u_max=self.velocity_max_rad_s, omega_rad_s=self.crossover_rad_s)
        elif abs(dt - self._ctrl.dt_s) > 1e-9 * self._ctrl.dt_s:
            raise InputError(f"dt_s={dt}: differs from the control period {self._ctrl.dt_s} s this loop runs at; "
                             "call reset() to change it")
        return self._ctrl

    def reset(self) -> None:
        """Forget the state and the control period: the next call starts from rest."""
        self._ctrl = None

    def switch_on(self, target_rad: float, measured_rad: float, dt_s: float, command_rad_s: float = 0.0) -> None:
        """Bumpless hand-over: the next update at this error returns ``command_rad_s``."""
        ctrl = self._controller(dt_s)
        ctrl.start(_finite("target_rad", target_rad) - _finite("measured_rad", measured_rad), command_rad_s)

    def update(self, target_rad: float, measured_rad: float, dt_s: float) -> float:
        """The velocity command (rad/s) for this control period."""
        ctrl = self._controller(dt_s)
        return ctrl.update(_finite("target_rad", target_rad) - _finite("measured_rad", measured_rad))
