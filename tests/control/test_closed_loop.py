"""Closed loop on the thesis motor plant: discrete against continuous overshoot, iso-damping.

Continuous reference: a high-order Oustaloup approximation (order 20 over ten
decades) of the fractional part, simulated with scipy.signal.lsim; its own
frequency response is first checked against kp + ki (j w)^-lambda.
"""

import numpy as np
import pytest
from scipy import signal

from neckid.control import (FOPI, PLANT_GAINS, THESIS_MOTOR_PLANT, continuous_step, fopi_response,
                            simulate_discrete_loop, tune_fopi, tune_pi)
from neckid.control.simulate import fopi_state_space

WC, PM = 12.0, 60.0


@pytest.fixture(scope="module")
def tunings():
    return tune_fopi(THESIS_MOTOR_PLANT, WC, PM), tune_pi(THESIS_MOTOR_PLANT, WC, PM)


def test_continuous_reference_is_the_fractional_controller(tunings):
    t, _ = tunings
    w = np.geomspace(0.1, 1000.0, 13)
    _, h = signal.freqresp(fopi_state_space(t.kp, t.ki, t.lam, WC), w)
    assert np.abs(h / fopi_response(w, t.kp, t.ki, t.lam) - 1).max() < 1e-3


def test_continuous_reference_of_a_pi_is_the_exact_rational_loop(tunings):
    """For lambda = 1 the reference has no approximation: compare with the closed loop as a polynomial ratio."""
    _, p = tunings
    ref = continuous_step(THESIS_MOTOR_PLANT, p.kp, p.ki, 1.0, WC, t_end_s=2.0)
    num = np.polymul([p.kp, p.ki], [329.34])
    den = np.polyadd(np.polymul([1.0, 0.0], [1.0, 54.89, 0.0]), num)
    _, y = signal.step((num, den), T=ref.time_s)
    assert np.abs(ref.output - y).max() < 1e-6


@pytest.mark.parametrize("form", ["gl", "oustaloup"])
def test_discrete_overshoot_within_one_point_of_continuous(tunings, form):
    t, _ = tunings
    dt = 1e-3
    ref = continuous_step(THESIS_MOTOR_PLANT, t.kp, t.ki, t.lam, WC, t_end_s=2.5, dt_s=dt)
    ctrl = FOPI(t.kp, t.ki, t.lam, dt, form=form, omega_rad_s=WC)
    dis = simulate_discrete_loop(THESIS_MOTOR_PLANT, ctrl.update, 2.5, dt)
    print(f"{form} at 1 kHz: overshoot {dis.overshoot_percent:.2f} % against {ref.overshoot_percent:.2f} % continuous")
    assert abs(dis.overshoot_percent - ref.overshoot_percent) < 1.0
    assert np.abs(dis.output - ref.output).max() < 0.01  # the whole response, not just its peak
    assert dis.output[-1] == pytest.approx(1.0, abs=0.01)


def test_iso_damping_fopi_spreads_less_than_pi(tunings):
    t, p = tunings
    spreads = {}
    for name, tun in (("FOPI", t), ("PI", p)):
        ov = [continuous_step(THESIS_MOTOR_PLANT.scaled(g), tun.kp, tun.ki, tun.lam, WC, t_end_s=3.0).overshoot_percent
              for g in PLANT_GAINS]
        spreads[name] = max(ov) - min(ov)
        print(f"{name}: overshoot {', '.join(f'{o:.2f}' for o in ov)} % for gains {PLANT_GAINS}: "
              f"spread {spreads[name]:.2f} points")
    assert spreads["FOPI"] < spreads["PI"]
    assert spreads["FOPI"] < 0.6 * spreads["PI"]


def test_discrete_loop_matches_an_exact_discretisation_for_a_p_controller():
    """Oracle for the loop simulator: a P controller on the ZOH plant is a closed-form discrete system."""
    kp, dt = 0.8, 1e-3
    dis = simulate_discrete_loop(THESIS_MOTOR_PLANT, lambda e: kp * e, 1.0, dt)
    ad, bd, cd, dd, _ = signal.cont2discrete(signal.tf2ss([329.34], [1.0, 54.89, 0.0]), dt, method="zoh")
    acl = ad - kp * bd @ cd
    _, y, _ = signal.dlsim((acl, kp * bd, cd, dd, dt), np.ones(dis.time_s.size))
    assert np.abs(dis.output - y[:, 0]).max() < 1e-9
