"""Identification of a discrete loop law (inverse pairs) and the law's loop with its early stop."""

import math

import numpy as np
import pytest

from neckid.configio import FieldError
from neckid.control.identify import IdentifiedLaw, LawLoop, fit_law, simulate_law
from neckid.errors import ConfigError, InputError
from neckid.kinematics.imu import quaternion_from_pose
from neckid.necks.limits import Limits
from neckid.units import DEG2RAD, RAD2DEG


def _closed_loop(law: IdentifiedLaw, *, gain: float, pole: float, target: float = 15.0, n: int = 250,
                 y0: float = 0.0, rng=None) -> tuple[np.ndarray, np.ndarray]:
    """A synthetic loop: the law on e = target - y, a first-order plant y+ = p y + (1 - p) g u,
    sampled like the recordings (u[k] from e[k]); e is rounded to 0.01 deg as they are."""
    num, den = law.numerator, law.denominator
    e_hist, u_hist = np.zeros(num.size), np.zeros(den.size - 1)
    y, es, us = y0, [], []
    for _ in range(n):
        e = round(target - y + (0.0 if rng is None else rng.normal(0.0, 0.05)), 2)
        e_hist = np.r_[e, e_hist[:-1]]
        u = float(num @ e_hist - den[1:] @ u_hist)
        u_hist = np.r_[u, u_hist[:-1]]
        es.append(e)
        us.append(u)
        y = pole * y + (1.0 - pole) * gain * u
    return np.asarray(es), np.asarray(us)


@pytest.mark.parametrize("law", [
    IdentifiedLaw(structure="pi-filter", b=[0.33, -0.53, 0.21], a=0.75),
    IdentifiedLaw(structure="pi", b=[0.5, -0.45]),
])
def test_the_fit_recovers_the_law_a_synthetic_loop_ran_with(law):
    rng = np.random.default_rng(0)
    runs = [_closed_loop(law, gain=g, pole=p, y0=y0, rng=rng)
            for g, p, y0 in ((1.4, 0.9, 0.0), (1.2, 0.93, 0.3), (1.6, 0.88, 0.1))]
    fit = fit_law([e for e, _ in runs], [u for _, u in runs], structure=law.structure)
    assert np.allclose(fit.law.b, law.b, atol=2e-3), fit.law.b
    assert fit.law.a == pytest.approx(law.a, abs=2e-3)
    # The fitted law reproduces the commands from the errors alone, also on a held-out segment.
    assert fit.rms_deg < 1e-6 and max(fit.held_out_rms_deg) < 1e-6
    assert np.allclose(simulate_law(fit.law, runs[0][0]), runs[0][1], atol=1e-6)


def test_the_wrong_structure_is_told_apart_by_its_residual():
    law = IdentifiedLaw(structure="pi-filter", b=[0.33, -0.53, 0.21], a=0.75)
    runs = [_closed_loop(law, gain=1.4, pole=0.9), _closed_loop(law, gain=1.2, pole=0.93)]
    errs, cmds = [e for e, _ in runs], [u for _, u in runs]
    pi, full = fit_law(errs, cmds, structure="pi"), fit_law(errs, cmds, structure="pi-filter")
    assert pi.rms_deg > 100.0 * full.rms_deg
    # Both have the same integral action at low frequency (the loop settles on it).
    assert pi.law.ki_per_s == pytest.approx(law.ki_per_s, rel=0.05)


def test_the_law_is_what_it_says_in_the_frequency_domain():
    law = IdentifiedLaw(structure="pi", b=[0.5, -0.45], period_s=0.02)
    # u = kp e + ki T sum_{j<k} e: kp = 0.45, ki = 0.05 / 0.02 = 2.5 /s.
    assert law.ki_per_s == pytest.approx(2.5)
    w = 0.01  # far below the sample rate: C ~ kp + ki / (j w)
    c = complex(law.frequency_response(w))
    assert c.imag == pytest.approx(-2.5 / w, rel=1e-3)
    step = simulate_law(law, np.ones(5))
    assert np.allclose(step, 0.5 + 0.05 * np.arange(5))


def test_bad_laws_and_segments_are_refused():
    with pytest.raises((FieldError, ConfigError, ValueError)):
        IdentifiedLaw(structure="pi-filter", b=[0.3, -0.2])
    with pytest.raises((FieldError, ConfigError, ValueError)):
        IdentifiedLaw(structure="pi-filter", b=[0.3, -0.2, 0.1], a=1.0)
    with pytest.raises(InputError, match="structure"):
        fit_law([np.ones(10)], [np.ones(10)], structure="pid")
    with pytest.raises(InputError, match="segment 0"):
        fit_law([np.ones(10)], [np.ones(9)])
    with pytest.raises(InputError, match="segment 0"):
        fit_law([np.r_[np.ones(9), np.nan]], [np.ones(10)])


class _Imu:
    def __init__(self, t, inc_deg):
        self.t_s = t
        self.quaternion_xyzw = quaternion_from_pose(inc_deg * DEG2RAD, 0.0)


class _ToyIK:
    """An IK whose motor angles carry the commanded inclination (rad) in motor 1."""

    class geometry:
        limits = Limits()

    def motor_angles(self, inc_deg, ori_deg, payload_kg=None):
        return np.column_stack([np.asarray(inc_deg) * DEG2RAD, np.zeros(1), np.zeros(1)])


class _ToyPlant:
    """A first-order neck: its inclination follows ``gain`` times the commanded one."""

    def __init__(self, gain: float, tau_s: float = 0.1):
        self.gain, self.tau_s, self.time_s, self.y, self.u = gain, tau_s, 0.0, 0.0, 0.0

    def command(self, theta):
        self.u = float(theta[0]) * RAD2DEG

    def advance(self, dt):
        p = math.exp(-dt / self.tau_s)
        self.y = p * self.y + (1.0 - p) * self.gain * self.u
        self.time_s += dt

    def read_imu(self):
        return _Imu(self.time_s, abs(self.y))


def test_the_law_loop_settles_a_stable_plant_and_stops_a_diverging_one():
    law = IdentifiedLaw(structure="pi-filter", b=[0.33, -0.53, 0.21], a=0.75)
    loop = LawLoop(_ToyIK(), law, diverge_margin_deg=5.0)
    ok = loop.run(_ToyPlant(gain=1.4), 15.0, 0.0, 5.0)
    assert math.isnan(ok.diverged_at_s) and ok.refused == ""
    assert ok.time_s.size == 251 and ok.time_s[-1] == pytest.approx(5.0)
    assert abs(ok.inclination_deg[-1] - 15.0) < 0.2
    # A neck that bends ten times as far as commanded: the loop rings with a growing
    # swing and is stopped once the error exceeds its first value by 5 deg (|e| > 20).
    bad = loop.run(_ToyPlant(gain=40.0, tau_s=0.05), 15.0, 0.0, 5.0)
    assert bad.diverged_at_s < 5.0
    assert abs(15.0 - bad.inclination_deg[-1]) > 20.0
    assert np.all(np.abs(15.0 - bad.inclination_deg[:-1]) <= 20.0)
    assert bad.time_s[-1] == pytest.approx(bad.diverged_at_s)
