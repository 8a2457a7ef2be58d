"""FOPI/FOPID blocks: output limits with conditional integration, and bumpless start (property tests)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from neckid.control import FOPI, FOPID, THESIS_MOTOR_PLANT, overshoot_percent, simulate_discrete_loop
from neckid.errors import InputError

DT = 1e-2  # short memories keep the property tests fast; the response tests use 1 kHz
FORMS = st.sampled_from(["gl", "oustaloup"])
GAINS = dict(kp=st.floats(0.1, 5.0), ki=st.floats(0.1, 10.0), lam=st.floats(0.3, 1.0))


@settings(max_examples=40)
@given(form=FORMS, errors=st.lists(st.floats(-50.0, 50.0), min_size=1, max_size=60),
       limit=st.floats(0.5, 20.0), **GAINS)
def test_output_stays_within_limits(form, errors, limit, kp, ki, lam):
    c = FOPI(kp, ki, lam, DT, form=form, u_min=-limit, u_max=limit)
    for e in errors:
        u = c.update(e)
        assert -limit <= u <= limit


@settings(max_examples=40)
@given(form=FORMS, error=st.floats(0.5, 20.0), **GAINS)
def test_integrator_does_not_wind_up(form, error, kp, ki, lam):
    """A held positive error drives the output to its limit. The integral creeps up to what the
    limit needs and no further: kp e + integral never exceeds the limit (it would grow without
    bound without anti-windup), and the output ends at the limit when kp e alone is below it."""
    limit = 0.5 * kp * error + 0.1
    c = FOPI(kp, ki, lam, DT, form=form, u_min=-limit, u_max=limit)
    unclipped, holds = [], 0
    for _ in range(400):
        c.update(error)
        unclipped.append(kp * error + c.integral)
        holds += c.holding
    assert holds > 100
    assert max(unclipped) <= max(limit, kp * error) + 1e-9
    assert c.output == pytest.approx(limit, rel=1e-9)


@settings(max_examples=40)
@given(form=FORMS, e0=st.floats(-5.0, 5.0), u0=st.floats(-8.0, 8.0), delta=st.floats(-0.01, 0.01), **GAINS)
def test_bumpless_start(form, e0, u0, delta, kp, ki, lam):
    """After start(e0, u0), update(e0) returns u0 exactly, and a small error change moves the
    output by kp delta plus an O(dt) integral increment, not by kp e0."""
    c = FOPI(kp, ki, lam, DT, form=form, u_min=-10.0, u_max=10.0)
    c.start(e0, u0)
    assert c.update(e0) == pytest.approx(u0, abs=1e-9)
    c.start(e0, u0)
    u1 = c.update(e0 + delta)
    v_max = 10.0 * abs(e0 + delta) * DT ** (lam - 1.0) + 1.0  # a bound on the fractional derivative term
    assert abs(u1 - u0 - kp * delta) <= ki * DT * v_max * (1 + abs(e0))


def test_plain_start_kicks_and_bumpless_does_not():
    c = FOPI(1.75, 4.8, 0.8, 1e-3)
    first_plain = c.update(2.0)
    c.start(2.0, 0.3)
    first_bumpless = c.update(2.0)
    assert first_plain == pytest.approx(1.75 * 2.0, rel=1e-2)  # the proportional kick
    assert first_bumpless == pytest.approx(0.3, abs=1e-12)


def test_anti_windup_reduces_the_overshoot_after_saturation():
    """The thesis plant with a command limit of 10 rpm and a 40 deg step: clamping avoids the
    wind-up overshoot that an integrator running on through the saturation produces."""
    kp, ki, lam, dt, limit = 1.7522, 4.7998, 0.8032, 1e-3, 10.0
    clamped = FOPI(kp, ki, lam, dt, u_min=-limit, u_max=limit)
    free = FOPI(kp, ki, lam, dt)

    def windup(e):
        return float(np.clip(free.update(e), -limit, limit))

    r_aw = simulate_discrete_loop(THESIS_MOTOR_PLANT, clamped.update, 12.0, dt, setpoint=40.0)
    r_wu = simulate_discrete_loop(THESIS_MOTOR_PLANT, windup, 12.0, dt, setpoint=40.0)
    ov_aw, ov_wu = overshoot_percent(r_aw.output, 40.0), overshoot_percent(r_wu.output, 40.0)
    print(f"overshoot with clamping {ov_aw:.1f} %, without {ov_wu:.1f} %")
    assert np.abs(r_aw.command).max() <= limit
    assert ov_aw < 0.5 * ov_wu
    assert abs(r_aw.output[-1] - 40.0) < 0.05 * 40.0


def test_start_refuses_what_it_cannot_do():
    c = FOPI(1.0, 2.0, 0.8, DT, u_min=-1.0, u_max=1.0)
    with pytest.raises(InputError, match="output=2.0"):
        c.start(0.0, 2.0)
    p = FOPI(1.0, 0.0, 0.8, DT)
    with pytest.raises(InputError, match="ki=0"):
        p.start(1.0, 5.0)
    p.start(1.0, 1.0)  # consistent with kp e: allowed
    assert p.update(1.0) == pytest.approx(1.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_error_never_becomes_a_command(bad):
    c = FOPI(1.0, 2.0, 0.8, DT)
    with pytest.raises(InputError, match="error="):
        c.update(bad)
    assert math.isfinite(c.update(0.1))  # the memory was not poisoned


@pytest.mark.parametrize("kwargs,fragment", [
    (dict(ki=-1.0), "ki=-1.0"), (dict(kp=math.nan), "kp=nan"), (dict(u_min=1.0, u_max=-1.0), "u_min"),
    (dict(kd=0.1, mu=1.5), "mu=1.5"), (dict(form="x"), "form='x'"),
])
def test_bad_gains_are_refused(kwargs, fragment):
    args = dict(kp=1.0, ki=1.0, lam=0.8, dt_s=DT)
    args.update(kwargs)
    with pytest.raises(InputError, match=fragment):
        FOPID(**args)


def test_fopi_has_no_derivative():
    with pytest.raises(InputError, match="kd"):
        FOPI(1.0, 1.0, 0.8, DT, kd=0.1)
