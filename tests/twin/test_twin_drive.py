"""One drive axis (neckid/twin/drive.py) against the identified model of thesis Section 6.1."""

import math

import numpy as np
import pytest

from neckid.errors import InputError
from neckid.plant import PayloadSettable, Plant, SampledPlant, can_set_payload
from neckid.twin import TwinConfig, VirtualNeck
from neckid.twin.drive import EXTERNAL_POSITION, PROFILE_POSITION, DriveAxis


@pytest.fixture()
def cfg():
    return TwinConfig().drive


def test_profile_respects_velocity_and_acceleration_and_reaches_the_target(cfg):
    ax = DriveAxis(cfg, seed=0)
    ax.set_target(3.0)
    refs, vels = [], []
    for _ in range(1500):
        ax.step(0.0)
        refs.append(ax.ref)
        vels.append(ax.ref_v)
    v = np.array(vels)
    assert v.max() <= cfg.profile_velocity_rad_s * (1 + 1e-12)
    land = int(np.flatnonzero(np.array(refs) == 3.0)[0])     # the reference lands on the target
    acc = np.abs(np.diff(np.r_[0.0, v[:land]])) / ax.dt_s
    assert acc.max() <= cfg.profile_acceleration_rad_s2 * (1 + 1e-9)
    # The landing step snaps the reference onto the target, dropping what is left of
    # the braking speed (under 1 rad/s at 1 ms: the discrete braking curve lags).
    assert 0.0 < v[land - 1] < 1.0
    assert ax.target_reached
    assert abs(ax.encoder_counts - 3.0 * ax.cpr) <= cfg.position_window_counts
    assert ax.position_rad == ax.encoder_counts / ax.cpr          # whole counts
    # The reported velocity is whole counts over the window: at most one count here.
    assert abs(ax.velocity_rad_s) <= 1.0 / (ax.cpr * cfg.velocity_window_s) * (1 + 1e-12)
    assert abs(ax.following_error_rad) <= 3 / ax.cpr


def test_velocity_loop_is_the_identified_first_order_lag(cfg):
    """A constant velocity command w: omega(t) = w (1 - exp(-54.89 t)) (Eq. 6.1),
    to the O(dt) error of explicit Euler."""
    ax = DriveAxis(cfg, dt_s=1e-4)
    ax.set_position_controller(lambda target, measured, dt: 1.0)
    assert ax.mode == EXTERNAL_POSITION
    t, w = [], []
    for k in range(1, 801):
        ax.step(0.0)
        t.append(k * ax.dt_s)
        w.append(ax.true_velocity_rad_s)
    expect = 1.0 - np.exp(-cfg.velocity_pole_rad_s * np.array(t))
    # Euler on a first-order lag: the global error stays below p dt / 2.
    assert np.abs(np.array(w) - expect).max() < 0.5 * cfg.velocity_pole_rad_s * ax.dt_s
    # The integrator: theta is the integral of omega.
    assert ax.true_position_rad == pytest.approx(np.sum(w) * ax.dt_s, rel=1e-12)


def test_current_limit_stalls_an_overloaded_motor(cfg):
    ax = DriveAxis(cfg)
    tmax = cfg.torque_constant_n_m_a * cfg.current_limit_a
    ax.set_target(1.0)
    ax.advance(0.5, load_torque_n_m=1.5 * tmax)        # the cable pulls harder than the motor
    assert ax.current_a == pytest.approx(cfg.current_limit_a)
    assert ax.true_position_rad < 0.0                  # paid out, not wound in
    ax.reset()
    ax.set_target(1.0)
    ax.advance(0.5, load_torque_n_m=0.5 * tmax)
    assert abs(ax.true_position_rad - 1.0) < 3 / ax.cpr
    assert ax.current_a == pytest.approx(0.5 * cfg.current_limit_a, rel=1e-3)


def test_external_pi_controller_replaces_profile_position(cfg):
    """A position controller plugged in through the hook (a plain PI here, the FOPI of
    Eq. 6.4 later) drives the velocity loop: it reaches and holds the target under
    load, and its trajectory is its own, not the profile's."""
    load = 0.2 * cfg.torque_constant_n_m_a * cfg.current_limit_a

    class PI:
        def __init__(self):
            self.i = 0.0

        def __call__(self, target, measured, dt):
            e = target - measured
            self.i += e * dt
            return 20.0 * e + 100.0 * self.i

    ax = DriveAxis(cfg)
    ax.set_position_controller(PI())
    ax.set_target(0.5)
    ax.advance(0.05, load)
    profile = DriveAxis(cfg)
    profile.set_target(0.5)
    profile.advance(0.05, load)
    # 50 ms in: the profile is bound by a_p (0.5 a_p t^2 = 0.075 rad), the PI is not.
    assert ax.true_position_rad > 2 * profile.true_position_rad
    ax.advance(3.0, load)
    assert abs(ax.encoder_counts - 0.5 * ax.cpr) <= 1
    assert abs(ax.following_error_rad) <= 1 / ax.cpr
    ax.set_position_controller(None)
    assert ax.mode == PROFILE_POSITION
    ax.set_target(0.0)
    ax.advance(2.0, load)
    assert abs(ax.position_rad) < 0.05


def test_reset_and_bad_input(cfg):
    ax = DriveAxis(cfg)
    ax.set_target(2.0)
    ax.advance(0.3)
    ax.reset()
    assert (ax.true_position_rad, ax.encoder_counts, ax.velocity_rad_s, ax.current_a) == (0, 0, 0, 0)
    with pytest.raises(InputError, match="target_rad=nan"):
        ax.set_target(math.nan)
    with pytest.raises(InputError, match="duration_s"):
        ax.advance(-1.0)


def test_the_simulator_is_a_plant_with_three_axes():
    sim = VirtualNeck("thesis-soft", seed=1).simulator()
    assert isinstance(sim, Plant) and isinstance(sim, PayloadSettable)
    assert isinstance(sim, SampledPlant) and can_set_payload(sim)
    assert len(sim.axes) == 3 and all(isinstance(a, DriveAxis) for a in sim.axes)
    sim.command([1.0, -0.5, -0.5])
    sim.advance(1.0)
    pos, vel, cur = sim.read_encoders()
    assert np.array_equal(pos, [a.position_rad for a in sim.axes])
    assert np.array_equal(cur, [a.current_a for a in sim.axes])


def test_the_neck_limits_come_from_the_geometry():
    neck = VirtualNeck("thesis-soft")
    lim = neck.geometry.limits
    with pytest.raises(InputError, match=f"position limit of \\+-{lim.motor_position_max_rad} rad"):
        neck.settle([lim.motor_position_max_rad + 0.1, 0.0, 0.0])
    with pytest.raises(InputError, match=f"payload limit of {lim.payload_max_kg} kg"):
        neck.simulator(payload_kg=lim.payload_max_kg + 0.5)
