"""The twin's drive with the thesis's FOPI position loop (Equation 6.4, Section 6.1).

The drive axis's motor is the plant of Equation 6.1 in SI (54.89 / (s (s + 54.89)),
rad per rad/s), and PositionFOPI is Equation 6.4 times the rpm-per-deg factor 6, so
the loop is the thesis's loop: its step response must match the discrete closed loop
of :func:`neckid.control.simulate_discrete_loop` on the thesis plant (the independent
oracle), up to the encoder's quantisation.
"""

import numpy as np
import pytest

from neckid.control import FOPI, THESIS_EQ_6_4, THESIS_MOTOR_PLANT, overshoot_percent, simulate_discrete_loop
from neckid.errors import ConfigError
from neckid.twin.config import DriveConfig, twin_config_from_dict
from neckid.twin.drive import EXTERNAL_POSITION, PROFILE_POSITION, DriveAxis

STEP_RAD = 0.2


def _step(config, t_end=1.5):
    ax = DriveAxis(config, dt_s=1e-3)
    ax.set_target(STEP_RAD)
    y = []
    for _ in range(int(round(t_end / 1e-3))):
        ax.step()
        y.append(ax.true_position_rad)
    return ax, np.asarray(y) / STEP_RAD


def test_config_selects_the_fopi_position_loop():
    assert DriveAxis(DriveConfig()).mode == PROFILE_POSITION
    cfg = twin_config_from_dict({"drive": {"position_controller": "fopi"}})
    assert DriveAxis(cfg.drive).mode == EXTERNAL_POSITION
    with pytest.raises(ConfigError):
        twin_config_from_dict({"drive": {"position_controller": "pid"}})


def test_fopi_drive_step_matches_the_thesis_loop():
    ax, y = _step(DriveConfig(position_controller="fopi"))
    ref = simulate_discrete_loop(THESIS_MOTOR_PLANT,
                                 FOPI(THESIS_EQ_6_4["kp"], THESIS_EQ_6_4["ki"], THESIS_EQ_6_4["lam"], 1e-3,
                                      omega_rad_s=12.0).update, 1.5, 1e-3)
    n = min(len(y), len(ref.output))
    ov = overshoot_percent(y)
    print(f"FOPI drive: overshoot {ov:.2f} % against {ref.overshoot_percent:.2f} % of the thesis loop")
    assert abs(ov - ref.overshoot_percent) < 1.0
    # one step of lag between the two sampling conventions, and the 1/7823 rad encoder
    assert np.abs(y[1:n] - ref.output[:n - 1]).max() < 0.03
    assert y[-1] == pytest.approx(ref.output[n - 2], abs=3e-3)  # the same slow fractional tail
    assert abs(ax.following_error_rad) < 0.01 * STEP_RAD


def test_profile_position_is_unchanged_and_differs():
    _, y_pp = _step(DriveConfig())
    _, y_fopi = _step(DriveConfig(position_controller="fopi"))
    assert y_pp[-1] == pytest.approx(1.0, abs=1e-3)
    assert np.abs(y_pp - y_fopi).max() > 0.05  # a different controller, a different transient


def test_reset_restarts_the_fopi_from_rest():
    ax, y1 = _step(DriveConfig(position_controller="fopi"))
    ax.reset()
    ax.set_target(STEP_RAD)
    y2 = []
    for _ in range(len(y1)):
        ax.step()
        y2.append(ax.true_position_rad)
    assert np.allclose(np.asarray(y2) / STEP_RAD, y1)
