"""PositionFOPI, the single-axis loop of thesis Section 6.1, on the Section 6.1 motor plant
in SI units (54.89 / (s (s + 54.89)), rad/s -> rad), simulated with scipy's exact ZOH."""

import math

import numpy as np
import pytest
from scipy import signal

from neckid.control import (FOPI, THESIS_EQ_6_4, THESIS_MOTOR_PLANT, THESIS_SI_GAIN_FACTOR, PositionFOPI,
                            continuous_step, simulate_discrete_loop)
from neckid.errors import InputError
from neckid.necks.limits import Limits
from neckid.units import RAD2DEG

DT = 1e-3


class MotorAxis:
    """The Section 6.1 motor in SI: velocity command (rad/s) held over each period -> position (rad)."""

    def __init__(self, dt_s, position_rad=0.0, velocity_rad_s=0.0):
        a, b, c, d = signal.tf2ss([54.89], [1.0, 54.89, 0.0])
        self.ad, self.bd, self.cd, _, _ = signal.cont2discrete((a, b, c, d), dt_s, method="zoh")
        # the state with output y = position and dy/dt = c a x = velocity (relative degree 2: c b = 0)
        self.x = np.linalg.solve(np.vstack([c, c @ a]), [position_rad, velocity_rad_s])

    @property
    def position_rad(self):
        return float(self.cd[0] @ self.x)

    def advance(self, command_rad_s):
        self.x = self.ad @ self.x + self.bd[:, 0] * command_rad_s


def run(ctrl, target_rad, seconds, axis=None):
    axis = axis or MotorAxis(DT)
    pos, cmd = [], []
    for _ in range(int(round(seconds / DT))):
        u = ctrl.update(target_rad, axis.position_rad, DT)
        pos.append(axis.position_rad)
        cmd.append(u)
        axis.advance(u)
    return np.array(pos), np.array(cmd)


def test_defaults_are_equation_6_4_in_si():
    c = PositionFOPI()
    assert THESIS_SI_GAIN_FACTOR == pytest.approx(6.0)
    assert c.kp == pytest.approx(6 * 1.7595866) and c.ki == pytest.approx(6 * 4.7817906) and c.lam == 0.8
    assert c.velocity_max_rad_s == Limits().motor_velocity_max_rad_s


def test_si_loop_is_the_thesis_loop_in_other_units():
    """Unsaturated, the SI position loop (rad) and Equation 6.4 on the rpm -> deg plant (deg) agree."""
    target_rad = 0.2
    pos, cmd = run(PositionFOPI(), target_rad, 1.5)
    e = THESIS_EQ_6_4
    thesis = FOPI(e["kp"], e["ki"], e["lam"], DT)
    ref = simulate_discrete_loop(THESIS_MOTOR_PLANT, thesis.update, 1.5 - DT, DT, setpoint=target_rad * RAD2DEG)
    assert np.abs(cmd).max() < 20.0  # never saturated
    assert np.allclose(pos * RAD2DEG, ref.output, rtol=1e-9, atol=1e-9)


def test_step_settles_with_the_designed_overshoot():
    target = 0.2
    pos, _ = run(PositionFOPI(), target, 3.0)
    e = THESIS_EQ_6_4
    cont = continuous_step(THESIS_MOTOR_PLANT, e["kp"], e["ki"], e["lam"], 12.0, t_end_s=3.0)
    overshoot = 100 * (pos.max() - target) / target
    assert abs(overshoot - cont.overshoot_percent) < 1.0
    # the fractional integral's slow tail: 0.12 % left at 3 s in the continuous loop too
    assert abs(pos[-1] - target) < 3e-3 * target


def test_large_step_is_limited_and_does_not_wind_up():
    target = 4.0  # 20 rad/s for 0.2 s: the command saturates
    pos, cmd = run(PositionFOPI(), target, 8.0)
    assert np.abs(cmd).max() <= 20.0
    assert (np.abs(cmd) == 20.0).sum() > 50
    overshoot = 100 * (pos.max() - target) / target
    assert overshoot < 1.0  # the unsaturated loop overshoots ~18 %: the integrator did not wind up
    # it approaches from below on the fractional integral's slow tail (0.65 % left at 8 s)
    assert abs(pos[-1] - target) < 1e-2 * target


def test_switch_on_is_bumpless():
    """Handing over from a loop that commanded 5 rad/s: the first FOPI command is 5 rad/s."""
    axis = MotorAxis(DT, position_rad=1.0, velocity_rad_s=5.0)
    c = PositionFOPI()
    c.switch_on(1.3, axis.position_rad, DT, command_rad_s=5.0)
    first = c.update(1.3, axis.position_rad, DT)
    assert first == pytest.approx(5.0, abs=1e-9)
    pos, cmd = run(c, 1.3, 6.0, axis)
    assert np.abs(np.diff(cmd)).max() < 1.0  # no kick anywhere (a plain start jumps by kp e = 3.2)
    assert abs(pos[-1] - 1.3) < 1e-2


def test_the_control_period_is_fixed_until_reset():
    c = PositionFOPI()
    c.update(0.1, 0.0, DT)
    with pytest.raises(InputError, match="dt_s=0.002"):
        c.update(0.1, 0.0, 2e-3)
    c.reset()
    assert math.isfinite(c.update(0.1, 0.0, 2e-3))


@pytest.mark.parametrize("args,fragment", [
    ((math.nan, 0.0, DT), "target_rad=nan"), ((0.0, math.inf, DT), "measured_rad=inf"),
    ((0.0, 0.0, 0.0), "dt_s=0.0"), ((0.0, 0.0, -1e-3), "dt_s=-0.001"),
])
def test_bad_input_never_becomes_a_command(args, fragment):
    c = PositionFOPI()
    with pytest.raises(InputError, match=fragment):
        c.update(*args)


def test_bad_velocity_limit_is_refused():
    with pytest.raises(InputError, match="velocity_max_rad_s=0.0"):
        PositionFOPI(velocity_max_rad_s=0.0)


def test_config_defaults_build_the_default_loop_and_yaml_round_trips(tmp_path):
    from neckid.configio import load_yaml_config
    from neckid.control import PositionFOPIConfig

    default = PositionFOPI()
    built = PositionFOPI.from_config(PositionFOPIConfig())
    assert (built.kp, built.ki, built.lam, built.velocity_max_rad_s) == (
        default.kp, default.ki, default.lam, default.velocity_max_rad_s)
    path = tmp_path / "fopi.yaml"
    path.write_text("kp: 9.0\nki: 20.0\nlam: 0.9\nform: oustaloup\nvelocity_max_rad_s: 5.0\n")
    cfg = load_yaml_config(path, PositionFOPIConfig.from_mapping)
    loop = PositionFOPI.from_config(cfg)
    assert (loop.kp, loop.ki, loop.lam, loop.form, loop.velocity_max_rad_s) == (9.0, 20.0, 0.9, "oustaloup", 5.0)
    assert abs(loop.update(1.0, 0.0, DT)) <= 5.0


@pytest.mark.parametrize("data,fragment", [
    ({"kp": "fast"}, "fopi.kp = 'fast': expected a number"),
    ({"lam": 1.5}, "fopi.lam = 1.5: must lie in (0, 1]"),
    ({"ki": -1.0}, "fopi.ki = -1.0: must be greater than or equal to 0"),
    ({"form": "euler"}, "fopi.form = 'euler': must be 'gl' or 'oustaloup'"),
    ({"velocity_max_rad_s": 0}, "fopi.velocity_max_rad_s = 0: must be greater than 0"),
    ({"gain": 1.0}, "fopi.gain = 1.0: unknown key"), ([1, 2], "fopi: expected a mapping"),
])
def test_bad_config_is_refused(data, fragment):
    from neckid.control import PositionFOPIConfig
    from neckid.errors import ConfigError

    with pytest.raises(ConfigError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        PositionFOPIConfig.from_mapping(data)
