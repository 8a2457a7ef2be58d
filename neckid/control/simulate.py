"""Closed-loop step responses: the discrete loop and a continuous reference.

*Discrete loop* (:func:`simulate_discrete_loop`): what a drive runs. The plant
is discretised exactly with a zero-order hold (the command is held over each
period), its delay is a whole number of samples, and the controller sees the
output sampled at t_k and applies u_k over [t_k, t_{k+1}).

*Continuous reference* (:func:`continuous_step`): C(s) = kp + ki s^-lambda with
s^-lambda = (1/s) * s^(1-lambda), the fractional part a high-order Oustaloup
approximation (order 20, 41 zero/pole pairs over ten decades around the
crossover, far past any frequency the step excites), built as a cascade of
first-order sections (well conditioned, unlike a 41st-degree polynomial) and
simulated with :func:`scipy.signal.lsim`. It does not take a delay.

Overshoot is in percentage points of the setpoint (thesis Figure 6.3 compares
the step responses for plant gains of 0.5x to 2x).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from scipy import signal

from neckid.control.fractional import oustaloup_zpk
from neckid.control.lti import LinearPlant
from neckid.errors import InputError

__all__ = [
    "StepResponse",
    "overshoot_percent",
    "simulate_discrete_loop",
    "continuous_step",
    "fopi_state_space",
    "closed_loop_state_space",
    "PLANT_GAINS",
    "step_family",
]

#: Plant gains of the iso-damping comparison (thesis Figure 6.3: 0.5x to 2x).
PLANT_GAINS = (0.5, 0.75, 1.0, 1.5, 2.0)

_REF_ORDER = 20
_REF_DECADES = 5.0  # either side of the crossover


@dataclass(frozen=True)
class StepResponse:
    """A unit-step response. ``time_s`` (n,), ``output`` (n,), ``command`` (n,) (the plant input)."""

    time_s: np.ndarray
    output: np.ndarray
    command: np.ndarray | None = None

    @property
    def overshoot_percent(self) -> float:
        return overshoot_percent(self.output, 1.0)


def overshoot_percent(output, setpoint: float = 1.0) -> float:
    """100 (max y - r) / r, or 0 when the response never passes the setpoint."""
    y = np.asarray(output, float)
    return float(max(0.0, 100.0 * (y.max() - setpoint) / setpoint))


def simulate_discrete_loop(plant: LinearPlant, controller: Callable[[float], float], t_end_s: float,
                           dt_s: float, setpoint: float = 1.0) -> StepResponse:
    """Unity feedback of ``plant`` with the sampled ``controller(error) -> command`` (a step at t = 0)."""
    if not (math.isfinite(t_end_s) and t_end_s > 0 and math.isfinite(dt_s) and dt_s > 0):
        raise InputError(f"t_end_s={t_end_s}, dt_s={dt_s}: must be finite numbers > 0")
    ad, bd, cd, dd = plant.discrete_state_space(dt_s)
    nd = plant.delay_samples(dt_s)
    if abs(dd).max() > 0.0:
        raise InputError("the discrete loop needs a strictly proper plant (deg num < deg den)")
    n = int(round(t_end_s / dt_s)) + 1
    x = np.zeros(ad.shape[0])
    queue = [0.0] * nd  # commands still in the delay line
    y_out, u_out = np.empty(n), np.empty(n)
    bcol, crow = bd[:, 0], cd[0]
    for k in range(n):
        y = float(crow @ x)
        u = float(controller(setpoint - y))
        queue.append(u)
        u_applied = queue.pop(0)
        y_out[k], u_out[k] = y, u
        x = ad @ x + bcol * u_applied
    return StepResponse(np.arange(n) * dt_s, y_out, u_out)


def _series(first, second):
    """State space of ``second`` driven by ``first`` (SISO, each (A, B, C, D))."""
    a1, b1, c1, d1 = first
    a2, b2, c2, d2 = second
    n1, n2 = a1.shape[0], a2.shape[0]
    a = np.zeros((n1 + n2, n1 + n2))
    a[:n1, :n1] = a1
    a[n1:, n1:] = a2
    a[n1:, :n1] = b2 @ c1
    b = np.vstack([b1, b2 @ d1])
    c = np.hstack([d2 @ c1, c2])
    return a, b, c, d2 @ d1


def fopi_state_space(kp: float, ki: float, lam: float, wc_rad_s: float, order: int = _REF_ORDER,
                     decades: float = _REF_DECADES):
    """(A, B, C, D) of kp + ki (1/s) O(s), O the Oustaloup approximation of s^(1-lam)."""
    mu = 1.0 - lam
    # integrator first: x' = e
    blocks = (np.zeros((1, 1)), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)))
    if mu > 0.0:
        z, p, k = oustaloup_zpk(mu, wc_rad_s * 10.0**-decades, wc_rad_s * 10.0**decades, order)
        for zi, pi in zip(z, p):
            # (s - zi)/(s - pi) = 1 + (pi - zi)/(s - pi)
            sec = (np.array([[pi]]), np.ones((1, 1)), np.array([[pi - zi]]), np.ones((1, 1)))
            blocks = _series(blocks, sec)
        a, b, c, d = blocks
        blocks = (a, b, c * k, d * k)
    a, b, c, d = blocks
    return a, b, ki * c, ki * d + kp


def closed_loop_state_space(controller_ss, plant_ss):
    """Unity negative feedback r -> y of plant(controller(r - y)) (SISO state space)."""
    ac, bc, cc, dc = controller_ss
    ap, bp, cp, dp = (np.atleast_2d(np.asarray(m, float)) for m in plant_ss)
    q = 1.0 / (1.0 + float(dp[0, 0] * dc[0, 0]))
    nc, npl = ac.shape[0], ap.shape[0]
    # y = q (cp xp + dp cc xc + dp dc r); e = r - y; u = cc xc + dc e
    cy_p, cy_c, dy = q * cp, q * dp * cc, q * dp * dc
    ce_p, ce_c, de = -cy_p, -cy_c, 1.0 - dy
    a = np.zeros((nc + npl, nc + npl))
    a[:nc, :nc] = ac + bc @ ce_c
    a[:nc, nc:] = bc @ ce_p
    cu_c, cu_p, du = cc + dc @ ce_c, dc @ ce_p, dc @ de
    a[nc:, :nc] = bp @ cu_c
    a[nc:, nc:] = ap + bp @ cu_p
    b = np.vstack([bc @ de, bp @ du])
    c = np.hstack([cy_c, cy_p])
    return a, b, c, dy


def continuous_step(plant: LinearPlant, kp: float, ki: float, lam: float, wc_rad_s: float,
                    t_end_s: float = 2.0, dt_s: float = 1e-3) -> StepResponse:
    """The continuous closed-loop unit-step response (high-order Oustaloup, :func:`scipy.signal.lsim`)."""
    if plant.delay_s > 0.0:
        raise InputError(f"delay_s={plant.delay_s}: the continuous reference takes no delay; "
                         "use simulate_discrete_loop")
    sys = closed_loop_state_space(fopi_state_space(kp, ki, lam, wc_rad_s), plant.state_space())
    t = np.arange(int(round(t_end_s / dt_s)) + 1) * dt_s
    _, y, _ = signal.lsim(sys, np.ones_like(t), t)
    return StepResponse(t, np.asarray(y, float))


def step_family(responses: Sequence[StepResponse]) -> dict:
    """Overshoot statistics of a family of step responses (e.g. over :data:`PLANT_GAINS`)."""
    ov = np.array([r.overshoot_percent for r in responses])
    return {"overshoot_percent": ov.tolist(), "spread_points": float(ov.max() - ov.min())}
