"""The outer IMU loop (Figure 6.11) on a test-double plant: a neck whose reached pose is a
distorted copy of the commanded one (gain and offset in tilt coordinates), seen through a
first-order IMU lag. The IK is exact for a model neck, so the open loop keeps the distortion
and the loop must remove it; every corrected pose still passes the IK."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from neckid.control.outer_loop import (OuterLoop, OuterLoopConfig, pose_from_tilt_deg, tilt_from_pose_deg)
from neckid.errors import InputError
from neckid.kinematics.imu import quaternion_from_pose
from neckid.necks.limits import Limits
from neckid.units import DEG2RAD


class PoseIK:
    """'Motor angles' that encode the pose (tilt x, tilt y in rad, 0); refuses beyond 30 deg."""

    geometry = SimpleNamespace(limits=Limits())

    def __init__(self):
        self.calls = 0

    def motor_angles(self, inc, ori, payload=None):
        inc, ori = np.asarray(inc, float), np.asarray(ori, float)
        if (inc > 30.0).any():
            raise InputError(f"inclination {float(inc.max())}: beyond the workspace 30 deg")
        self.calls += 1
        t = tilt_from_pose_deg(inc, ori) * DEG2RAD
        return np.column_stack([t, np.zeros(len(t))])


class DistortedNeck:
    """Reached tilt = 0.85 x commanded + (0.7, -0.4) deg, through a 0.5 s IMU lag."""

    def __init__(self, dt=0.01, tau=0.5):
        self.t, self.dt, self.a = 0.0, dt, math.exp(-dt / tau)
        self.cmd = np.zeros(2)
        self.y = np.zeros(2)

    @property
    def time_s(self):
        return self.t

    def command(self, theta):
        self.cmd = np.asarray(theta, float)[:2] / DEG2RAD

    def advance(self, duration):
        for _ in range(int(round(duration / self.dt))):
            self.y = self.a * self.y + (1 - self.a) * (0.85 * self.cmd + np.array([0.7, -0.4]))
            self.t += self.dt

    def read_encoders(self):
        return np.zeros(3), np.zeros(3), np.zeros(3)

    def read_imu(self):
        inc, ori = pose_from_tilt_deg(self.y)
        return SimpleNamespace(t_s=self.t, quaternion_xyzw=quaternion_from_pose(inc * DEG2RAD, ori * DEG2RAD))


def test_tilt_round_trip_and_zero_inclination():
    t = tilt_from_pose_deg(20.0, 300.0)
    assert pose_from_tilt_deg(t) == pytest.approx((20.0, 300.0))
    assert np.array_equal(tilt_from_pose_deg(0.0, np.nan), [0.0, 0.0])


@pytest.mark.parametrize("target", [(15.0, 0.0), (20.0, 135.0), (2.0, 250.0)])
def test_loop_removes_the_distortion_the_open_loop_keeps(target):
    cfg = OuterLoopConfig(kp=1.0, ki=2.0)
    open_run = OuterLoop(PoseIK(), OuterLoopConfig(enabled=False)).move_to(DistortedNeck(), *target)
    closed = OuterLoop(PoseIK(), cfg).move_to(DistortedNeck(), *target)
    want = tilt_from_pose_deg(*target)
    err_open = np.hypot(*(tilt_from_pose_deg(open_run.reached_inclination_deg, open_run.reached_orientation_deg) - want))
    err_closed = np.hypot(*(tilt_from_pose_deg(closed.reached_inclination_deg, closed.reached_orientation_deg) - want))
    assert err_open > 0.5  # the distortion is there without the loop
    # open loop, the settled pose is the plant's static one, not a point on the IMU's lag
    static = 0.85 * want + np.array([0.7, -0.4])
    got = tilt_from_pose_deg(open_run.reached_inclination_deg, open_run.reached_orientation_deg)
    assert np.hypot(*(got - static)) < 0.1
    assert closed.settled and err_closed < cfg.settle_tolerance_deg
    assert closed.settling_time_s > cfg.engage_after_s


def test_thesis_gains_are_the_defaults():
    c = OuterLoopConfig()
    assert (c.kp, c.ki, c.lam, c.crossover_rad_s) == (2.99, 22.744, 0.9, 20.0)


def test_refused_corrections_are_held_not_sent():
    ik = PoseIK()
    # 29 deg commanded reaches less (gain 0.85): the loop asks for more than the 30 deg workspace
    run = OuterLoop(ik, OuterLoopConfig(kp=1.0, ki=2.0, timeout_s=4.0)).move_to(DistortedNeck(), 29.0, 0.0)
    assert run.refused_corrections > 0
    assert np.nanmax(run.commanded_deg[:, 0]) <= 30.0


def test_a_refused_target_moves_nothing():
    neck = DistortedNeck()
    with pytest.raises(InputError, match="30 deg"):
        OuterLoop(PoseIK()).move_to(neck, 35.0, 0.0)
    assert neck.t == 0.0 and not neck.cmd.any()


def test_loop_config_from_yaml(tmp_path):
    from neckid.control.outer_loop import load_outer_loop_config
    from neckid.errors import ConfigError

    (tmp_path / "loop.yaml").write_text("outer_loop:\n  kp: 1.0\n  ki: 2.0\n  timeout_s: 6.0\n")
    cfg = load_outer_loop_config(tmp_path / "loop.yaml")
    assert (cfg.kp, cfg.ki, cfg.lam, cfg.timeout_s) == (1.0, 2.0, 0.9, 6.0)
    (tmp_path / "bad.yaml").write_text("lam: 1.5\n")
    with pytest.raises(ConfigError, match="lam"):
        load_outer_loop_config(tmp_path / "bad.yaml")
    (tmp_path / "typo.yaml").write_text("kpp: 1.0\n")
    with pytest.raises(ConfigError, match="kpp"):
        load_outer_loop_config(tmp_path / "typo.yaml")
