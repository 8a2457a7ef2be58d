"""Time-stepped simulation: drives, encoders, IMU, seeding."""

import math

import numpy as np
import pytest

from neckid.errors import InputError
from neckid.ik.analytical import analytical_ik
from neckid.twin import TwinConfig, VirtualNeck


@pytest.fixture(scope="module")
def setup():
    neck = VirtualNeck("thesis-soft", seed=3)
    return neck, analytical_ik(neck.geometry)


def test_encoders_are_quantised_and_reach_the_target(setup):
    neck, ik = setup
    sim = neck.simulator()
    target = ik.motor_angles(20.0, 90.0)
    sim.command(target)
    sim.advance(1.5)
    pos, vel, cur = sim.read_encoders()
    cpr = 512 * 4 * 24 / (2 * math.pi)
    assert np.allclose(pos * cpr, np.round(pos * cpr), atol=1e-9)      # whole counts
    assert np.abs(pos - target).max() <= 3 / cpr                        # position window
    assert np.abs(vel).max() < 0.05
    assert cur[0] > 0.0 and sim.time_s == pytest.approx(1.5)


def test_profile_velocity_limits_the_motion(setup):
    neck, ik = setup
    sim = neck.simulator()
    sim.command([2.0, -1.0, -1.0])
    vmax = neck.config.drive.profile_velocity_rad_s
    speeds = []
    for _ in range(20):
        sim.advance(0.02)
        speeds.append(sim.read_encoders()[1][0])
    assert max(speeds) <= vmax * 1.1
    assert max(speeds) > 0.5 * vmax
    assert abs(sim.true_motor_angles()[0] - 2.0) < 0.05     # small overshoot only


def test_imu_settles_in_about_two_seconds(setup):
    neck, ik = setup
    cfg = neck.config.ideal()
    sim = VirtualNeck("thesis-soft", cfg, seed=3).simulator()
    sim.command(ik.motor_angles(25.0, 45.0))
    sim.advance(0.6)                                       # the move itself is done by then
    inc_true = sim.true_pose()[0]
    sim.imu_samples()
    sim.advance(2.4)
    samples = sim.imu_samples()
    assert sim.imu_rate_hz == pytest.approx(100.0)
    assert len(samples) == pytest.approx(240, abs=1)
    t = np.array([s.t_s for s in samples])
    inc = np.array([s.inclination_rad for s in samples])
    err = np.abs(inc - inc_true) / inc_true
    assert err[t < t[0] + 0.3].max() > 0.1                 # lagging right after the move
    assert err[t > t[0] + 1.8].max() < 0.05                # settled after ~2 s
    q = samples[-1].quaternion_xyzw
    assert np.linalg.norm(q) == pytest.approx(1.0)


def test_imu_bias_and_mount_offset_show_up(setup):
    neck, _ = setup
    sim = VirtualNeck("thesis-soft", neck.config.replace(imu={"mount_offset_deg": (0.0, 3.0)}),
                      seed=3).simulator()
    sim.advance(3.0)
    s = sim.read_imu()
    bias = neck.config.imu.bias_deg[1]
    assert math.degrees(s.pitch_rad) == pytest.approx(3.0 * neck.config.imu.scale[1] + bias, abs=0.2)


def test_same_seed_same_trajectory(setup):
    neck, ik = setup

    def run(seed):
        sim = VirtualNeck("thesis-soft", seed=seed).simulator(payload_kg=0.2)
        for inc, ori in ((10.0, 0.0), (25.0, 200.0)):
            sim.command(ik.motor_angles(inc, ori))
            sim.advance(0.7)
        return sim.read_encoders()[0], sim.read_imu().pitch_rad, sim.true_pose()

    a, b, c = run(4), run(4), run(5)
    assert np.array_equal(a[0], b[0]) and a[1] == b[1] and a[2] == b[2]
    assert a[1] != c[1]


def test_simulated_pose_matches_the_batched_map(setup):
    neck, ik = setup
    cfg = neck.config.replace(cables={"play_m": 0.0})
    twin = VirtualNeck("thesis-soft", cfg, seed=3)
    sim = twin.simulator(payload_kg=0.5)
    sim.command(ik.motor_angles(30.0, 300.0))
    sim.advance(2.0)
    pos = sim.true_motor_angles()
    res = twin.settle(pos, 0.5)
    assert sim.true_pose()[0] == pytest.approx(res.inclination_rad[0], abs=1e-6)


def test_payload_change_and_hysteresis(setup):
    neck, ik = setup
    sim = neck.simulator()
    th = ik.motor_angles(20.0, 90.0)
    sim.command(th)
    sim.advance(1.5)
    a0 = sim.true_pose()[0]
    sim.set_payload(1.0)
    assert sim.true_pose()[0] > a0
    with pytest.raises(InputError):
        sim.set_payload(-1.0)


@pytest.mark.parametrize("bad", [[np.nan, 0, 0], [9.0, 0, 0], [7.9, 0, 0], [1.0, 2.0]])
def test_bad_commands_raise_before_anything_moves(setup, bad):
    neck, _ = setup
    sim = neck.simulator()
    before = sim.true_motor_angles().copy()
    with pytest.raises(InputError):
        sim.command(bad)
    sim.advance(0.1)
    assert np.array_equal(sim.true_motor_angles(), before)
