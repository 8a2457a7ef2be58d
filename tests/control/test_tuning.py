"""Monje's FOPI tuning: the three specifications, checked by an independent computation.

The oracle evaluates L(j w) = (kp + ki (j w)^-lambda) num(j w)/den(j w) e^{-j w L}
with numpy alone, reads the phase by unwrapping np.angle on a fine grid, and
differentiates it with a central difference (no closed-form derivative).
"""

import math

import numpy as np
import pytest

from neckid.control import THESIS_EQ_6_4, THESIS_MOTOR_PLANT, LinearPlant, loop_margins, tune_fopi, tune_pi
from neckid.errors import InputError

TOL = 1e-3


def independent_conditions(num, den, delay, kp, ki, lam, wc, pm_deg):
    """(|L(j wc)| - 1, arg L(j wc) + pi - pm, d arg L / dw at wc) by brute force."""

    def loop(w):
        s = 1j * w
        return (kp + ki * np.exp(-lam * np.log(s))) * np.polyval(num, s) / np.polyval(den, s) * np.exp(-s * delay)

    # phase unwrapped from w -> 0+ up, so the branch is the continuous one
    w = np.concatenate([np.geomspace(wc * 1e-3, wc * (1 - 1e-5), 20000), [wc], [wc * (1 + 1e-5)]])
    w = np.sort(np.concatenate([w, [wc * (1 - 1e-5)]]))
    phase = np.unwrap(np.angle(loop(w)))
    i = int(np.flatnonzero(w == wc)[0])
    slope = (phase[i + 1] - phase[i - 1]) / (w[i + 1] - w[i - 1])
    ph = math.remainder(phase[i] + math.pi - math.radians(pm_deg), 2 * math.pi)
    return abs(loop(wc)) - 1.0, ph, slope


def test_thesis_plant_meets_all_three_conditions():
    t = tune_fopi(THESIS_MOTOR_PLANT, 12.0, 60.0)
    mag, ph, slope = independent_conditions([329.34], [1, 54.89, 0], 0.0, t.kp, t.ki, t.lam, 12.0, 60.0)
    print(f"tuned kp={t.kp:.7f} ki={t.ki:.7f} lambda={t.lam:.7f}; residuals {mag:.2e} {ph:.2e} {slope:.2e}")
    assert abs(mag) < TOL and abs(ph) < TOL and abs(slope) < TOL
    # the reported margins are what the loop measures
    assert t.margins.crossover_rad_s == pytest.approx(12.0, rel=1e-6)
    assert t.margins.phase_margin_deg == pytest.approx(60.0, abs=1e-6)
    assert math.isinf(t.margins.gain_margin_db)  # phase above -180 deg at every frequency


def test_thesis_plant_near_equation_6_4():
    """Within 0.5 % of the thesis's gains and 0.004 of its order (it rounds lambda to 0.8)."""
    t = tune_fopi(THESIS_MOTOR_PLANT, 12.0, 60.0)
    assert t.kp == pytest.approx(THESIS_EQ_6_4["kp"], rel=5e-3)
    assert t.ki == pytest.approx(THESIS_EQ_6_4["ki"], rel=5e-3)
    assert t.lam == pytest.approx(THESIS_EQ_6_4["lam"], abs=4e-3)


def test_equation_6_4_as_printed_misses_the_magnitude_condition():
    """C(s) = 1.7595866 + 4.7817906 s^-0.8 crosses at 12.06 rad/s: |L(j 12)| - 1 = 5.5e-3 > 1e-3,
    while its phase (9.3e-4 rad) and slope (-1.4e-4) meet 1e-3. The second set the thesis's text
    gives (kp 1.7807044, ki 4.8890371, order 0.81) misses both magnitude (1.1e-2) and phase (1.8e-3)."""
    e = THESIS_EQ_6_4
    mag, ph, slope = independent_conditions([329.34], [1, 54.89, 0], 0.0, e["kp"], e["ki"], e["lam"], 12.0, 60.0)
    assert 4e-3 < mag < 7e-3
    assert abs(ph) < TOL and abs(slope) < TOL
    m = loop_margins(THESIS_MOTOR_PLANT, e["kp"], e["ki"], e["lam"], 12.0)
    assert 12.0 < m.crossover_rad_s < 12.1
    mag2, ph2, slope2 = independent_conditions([329.34], [1, 54.89, 0], 0.0, 1.7807044, 4.8890371, 0.81, 12.0, 60.0)
    assert mag2 > 1e-2 and ph2 > TOL and abs(slope2) < TOL


@pytest.mark.parametrize("num,den,delay,wc,pm", [
    ([1.0], [1.0, 1.0, 0.0], 0.0, 0.25, 60.0),            # integrator and a lag
    ([2.0], [1.0, 1.0], 0.02, 5.0, 60.0),                 # first order with a delay (FOPDT)
    ([10.0], [1.0, 1.0], 0.01, 8.0, 50.0),                # another FOPDT
    ([1.0], [0.01, 0.2, 1.0, 0.0], 0.0, 1.0, 60.0),       # integrator and two lags
    ([329.34], [1.0, 54.89, 0.0], 0.0005, 12.0, 60.0),    # the motor with half a millisecond of delay
])
def test_other_plants_meet_the_conditions(num, den, delay, wc, pm):
    t = tune_fopi(LinearPlant(tuple(num), tuple(den), delay), wc, pm)
    assert 0 < t.lam <= 1 and t.kp > 0 and t.ki > 0
    res = independent_conditions(num, den, delay, t.kp, t.ki, t.lam, wc, pm)
    assert np.all(np.abs(res) < TOL), res


def test_delay_gives_a_finite_gain_margin_checked_independently():
    plant = LinearPlant((329.34,), (1.0, 54.89, 0.0), 0.0005)
    t = tune_fopi(plant, 12.0, 60.0)
    w180 = t.margins.phase_crossover_rad_s
    s = 1j * w180
    loop = (t.kp + t.ki * s ** -t.lam) * 329.34 / (s * (s + 54.89)) * np.exp(-s * 0.0005)
    assert math.remainder(np.angle(loop) + math.pi, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert t.margins.gain_margin_db == pytest.approx(-20 * math.log10(abs(loop)), abs=1e-9)
    assert t.margins.gain_margin_db > 0


def test_integer_pi_meets_crossover_and_margin_but_not_the_flat_phase():
    p = tune_pi(THESIS_MOTOR_PLANT, 12.0, 60.0)
    mag, ph, slope = independent_conditions([329.34], [1, 54.89, 0], 0.0, p.kp, p.ki, 1.0, 12.0, 60.0)
    assert abs(mag) < 1e-9 and abs(ph) < 1e-9
    assert slope > 5 * TOL  # a PI cannot also flatten the phase (6.7e-3 here)
    assert not p.flat_phase


@pytest.mark.parametrize("wc,pm,fragment", [
    (0.0, 60.0, "wc_rad_s=0.0"), (-1.0, 60.0, "wc_rad_s=-1.0"), (math.nan, 60.0, "wc_rad_s=nan"),
    (12.0, 0.0, "pm_deg=0.0"), (12.0, 180.0, "pm_deg=180.0"), (12.0, -5.0, "pm_deg=-5.0"),
    (12.0, 100.0, "between -90 and 0 deg"),  # a 100 deg margin needs phase lead
])
def test_bad_specifications_are_refused(wc, pm, fragment):
    with pytest.raises(InputError, match=fragment.replace("(", r"\(")):
        tune_fopi(THESIS_MOTOR_PLANT, wc, pm)


def test_no_flat_phase_solution_is_refused():
    with pytest.raises(InputError, match="no FOPI"):
        tune_fopi(LinearPlant((329.34,), (1.0, 54.89, 0.0), 0.01), 12.0, 60.0)


@pytest.mark.parametrize("num,den,fragment", [
    ((1.0, 2.0, 3.0), (1.0, 2.0), "must be proper"),
    ((1.0,), (0.0, 0.0), "must not be all zero"),
    ((math.inf,), (1.0, 1.0), "num[0]=inf"),
    (("a",), (1.0,), "expected numbers"),
])
def test_bad_plants_are_refused(num, den, fragment):
    with pytest.raises(InputError, match=fragment.replace("[", r"\[")):
        LinearPlant(num, den)


def test_plant_phase_slope_matches_a_central_difference():
    plant = LinearPlant((1.0, 3.0), (1.0, 4.0, 3.0, 0.0), 0.2)
    w, h = 2.0, 1e-6
    fd = (plant.phase(w + h) - plant.phase(w - h)) / (2 * h)
    assert plant.phase_slope(w) == pytest.approx(fd, abs=1e-7)
