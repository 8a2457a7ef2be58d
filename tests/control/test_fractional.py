"""Discrete s^gamma: GL weights and memory bound, Oustaloup, and the frequency response at
the crossover measured in time (a sine through the controller, fitted by least squares)."""

import math

import numpy as np
import pytest
from scipy import signal, special

from neckid.control import (FOPI, FOPID, FractionalIntegrator, GLDerivative, OustaloupDerivative,
                            THESIS_MOTOR_PLANT, fopi_response, gl_memory_length, gl_truncation_bound,
                            gl_weights, oustaloup_zpk, tune_fopi)
from neckid.errors import InputError

WC = 12.0


@pytest.mark.parametrize("mu", [0.2, 0.5, 0.9])
def test_gl_weights_are_signed_binomials(mu):
    j = np.arange(30)
    assert np.allclose(gl_weights(mu, 29), (-1.0) ** j * special.binom(mu, j), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("mu,dt,omega", [(0.2, 1e-3, 12.0), (0.5, 1e-2, 3.0), (0.9, 1e-3, 100.0)])
@pytest.mark.parametrize("n", [10, 200, 3000])
def test_truncation_bound_holds(mu, dt, omega, n):
    j = np.arange(n + 1)
    truncated = np.sum(gl_weights(mu, n) * np.exp(-1j * omega * dt * j))
    full = (1 - np.exp(-1j * omega * dt)) ** mu  # the untruncated generating function
    err = abs(truncated / full - 1)
    assert err <= gl_truncation_bound(mu, dt, omega, n) * (1 + 1e-9)
    # and at a higher frequency too (the bound holds at and above omega)
    truncated2 = np.sum(gl_weights(mu, n) * np.exp(-2j * omega * dt * j))
    assert abs(truncated2 / (1 - np.exp(-2j * omega * dt)) ** mu - 1) <= gl_truncation_bound(mu, dt, omega, n)


def test_memory_length_is_the_shortest_meeting_the_tolerance():
    n = gl_memory_length(0.2, 1e-3, WC, 1e-3)
    assert gl_truncation_bound(0.2, 1e-3, WC, n) <= 1e-3 < gl_truncation_bound(0.2, 1e-3, WC, n - 1)
    assert 5_000 < n < 20_000  # about 10 s of memory at 1 kHz
    assert gl_memory_length(0.0, 1e-3, WC) == 0


def test_gl_step_is_the_convolution():
    x = np.random.default_rng(1).normal(size=400)
    op = GLDerivative(0.3, 0.01, 50)
    y = np.array([op.step(v) for v in x])
    ref = np.convolve(x, gl_weights(0.3, 50))[:400] * 0.01 ** -0.3
    assert np.allclose(y, ref, atol=1e-12)


def test_oustaloup_step_is_sosfilt_and_starts_in_steady_state():
    op = OustaloupDerivative(0.2, 1e-3, 0.12, 900.0, 5, prewarp_rad_s=WC)
    x = np.random.default_rng(2).normal(size=300)
    assert np.allclose([op.step(v) for v in x], signal.sosfilt(op.sos, x), atol=1e-12)
    op.reset(2.0)
    dc = 2.0 * np.prod(op.sos[:, :3].sum(axis=1) / op.sos[:, 3:].sum(axis=1))
    assert [op.step(2.0) for _ in range(3)] == pytest.approx([dc] * 3, rel=1e-9)


@pytest.mark.parametrize("gamma", [-0.8, 0.2, 0.5])
def test_oustaloup_approximates_the_power_in_its_band(gamma):
    z, p, k = oustaloup_zpk(gamma, 1e-2, 1e4, 6)
    w = np.geomspace(1.0, 1e2, 9)  # well inside the band
    h = k * np.prod(1j * w[:, None] - z, axis=1) / np.prod(1j * w[:, None] - p, axis=1)
    ideal = (1j * w) ** gamma
    assert np.abs(np.abs(h / ideal) - 1).max() < 5e-3
    assert np.degrees(np.abs(np.angle(h / ideal))).max() < 0.5  # the ripple of 2.2 pairs a decade


def measured_response(block_step, dt, omega, t_total, t_fit):
    """Complex gain at omega from the sampled response to sin(omega t), fitted with a slow drift."""
    t = np.arange(int(round(t_total / dt))) * dt
    y = np.array([block_step(math.sin(omega * tk)) for tk in t])
    keep = t >= t_total - t_fit
    tt = t[keep] - t[keep][0]
    basis = np.column_stack([np.sin(omega * t[keep]), np.cos(omega * t[keep]), np.ones_like(tt), tt, tt**2])
    coef, *_ = np.linalg.lstsq(basis, y[keep], rcond=None)
    return complex(coef[0], coef[1])


@pytest.mark.parametrize("form", ["gl", "oustaloup"])
@pytest.mark.parametrize("dt", [1e-3, 1e-2])
def test_discrete_fopi_matches_the_continuous_one_at_the_crossover(form, dt):
    """At 12 rad/s, 1 kHz and 100 Hz: within 1 % and 1 deg of kp + ki (j w)^-lambda."""
    tun = tune_fopi(THESIS_MOTOR_PLANT, WC, 60.0)
    ctrl = FOPI(tun.kp, tun.ki, tun.lam, dt, form=form, omega_rad_s=WC)
    memory_s = ctrl.integrator.part.n_memory * dt if form == "gl" else 0.0
    measured = measured_response(ctrl.update, dt, WC, memory_s + 4.0, 2.0)
    ideal = fopi_response(WC, tun.kp, tun.ki, tun.lam)
    ratio = measured / ideal
    print(f"{form} at {1 / dt:g} Hz: magnitude {100 * (abs(ratio) - 1):+.3f} %, "
          f"phase {math.degrees(np.angle(ratio)):+.3f} deg")
    assert abs(abs(ratio) - 1) < 0.01
    assert abs(math.degrees(np.angle(ratio))) < 1.0
    # the block's own exact response agrees with the measurement
    assert abs(ctrl.frequency_response(WC) / measured - 1) < 2e-3


@pytest.mark.parametrize("form", ["gl", "oustaloup"])
def test_discrete_fopid_matches_the_continuous_one_at_the_crossover(form):
    kp, ki, lam, kd, mu, dt = 1.5, 4.0, 0.7, 0.05, 0.6, 1e-3
    ctrl = FOPID(kp, ki, lam, dt, kd=kd, mu=mu, form=form, omega_rad_s=WC)
    n_mem = max(ctrl.integrator.part.n_memory if form == "gl" else 0,
                ctrl.derivative.n_memory if form == "gl" else 0)
    measured = measured_response(ctrl.update, dt, WC, n_mem * dt + 4.0, 2.0)
    ideal = kp + ki * (1j * WC) ** -lam + kd * (1j * WC) ** mu
    ratio = measured / ideal
    assert abs(abs(ratio) - 1) < 0.01 and abs(math.degrees(np.angle(ratio))) < 1.0


@pytest.mark.parametrize("form", ["gl", "oustaloup"])
def test_integral_action_is_kept(form):
    """A held error makes s^-0.8 grow without bound, at an asymptotically steady rate (the integrator
    is outside the finite fractional memory)."""
    integ = FractionalIntegrator(0.8, 1e-2, form, omega_rad_s=WC)
    x = np.array([integ.step(1.0) for _ in range(6000)])  # 60 s
    slope = np.diff(x)
    assert np.all(slope > 0)
    assert slope[-1000:].min() > 0.5 * slope[-1000:].max()  # still rising steadily at the end


@pytest.mark.parametrize("kwargs,fragment", [
    (dict(lam=0.0), "lambda=0.0"), (dict(lam=1.2), "lambda=1.2"), (dict(dt_s=0.0), "dt_s=0.0"),
    (dict(form="euler"), "form='euler'"), (dict(lam=0.8, dt_s=1e-3, rel_tol=1e-12), "rel_tol"),
])
def test_bad_parameters_are_refused(kwargs, fragment):
    args = dict(lam=0.8, dt_s=1e-3)
    args.update(kwargs)
    with pytest.raises(InputError, match=fragment):
        FractionalIntegrator(**args)


def test_oustaloup_band_above_nyquist_is_refused():
    with pytest.raises(InputError, match="Nyquist"):
        OustaloupDerivative(0.2, 1e-2, 0.1, 400.0, 4)
