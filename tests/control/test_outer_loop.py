"""The outer IMU loop (Figure 6.11) on a test-double plant: a neck whose reached pose is a
distorted copy of the commanded one (gain and offset in tilt coordinates), seen through a
first-order IMU lag. The IK is exact for a model neck, so the open loop keeps the distortion
and the loop must remove it; every corrected pose still passes the IK."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from neckid.control.outer_loop import (
    OuterLoop,
    OuterLoopConfig,
    pose_from_tilt_deg,
    tilt_from_pose_deg,
)
from neckid.errors import InputError
from neckid.kinematics.imu import quaternion_from_pose
from neckid.necks.geometry import Workspace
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
    """Reached tilt = gain x (commanded turned by ``turn_deg``) + offset (0.85, 0, (0.7, -0.4) deg),
    through a 0.5 s IMU lag."""

    def __init__(self, dt=0.01, tau=0.5, gain=0.85, offset=(0.7, -0.4), turn_deg=0.0):
        self.t, self.dt, self.a = 0.0, dt, math.exp(-dt / tau)
        self.gain, self.offset = gain, np.asarray(offset, float)
        c, s = math.cos(turn_deg * DEG2RAD), math.sin(turn_deg * DEG2RAD)
        self.turn = np.array([[c, -s], [s, c]])
        self.cmd = np.zeros(2)
        self.y = np.zeros(2)

    @property
    def time_s(self):
        return self.t

    def command(self, theta):
        self.cmd = np.asarray(theta, float)[:2] / DEG2RAD

    def advance(self, duration):
        for _ in range(round(duration / self.dt)):
            self.y = self.a * self.y + (1 - self.a) * (self.gain * self.turn @ self.cmd + self.offset)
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


class WorkspaceIK(PoseIK):
    """PoseIK on a neck whose workspace (like every NeckGeometry's) says where it refuses: 30 deg."""

    geometry = SimpleNamespace(limits=Limits(), workspace=Workspace(inclination_max_deg=30.0))


def _tilt_error(run, target):
    got = tilt_from_pose_deg(run.reached_inclination_deg, run.reached_orientation_deg)
    return float(np.hypot(*(got - tilt_from_pose_deg(*target))))


def test_an_open_loop_error_beyond_a_fixed_limit_is_still_corrected():
    # gain 0.6: a 16 deg target at 20 deg orientation reaches 9.6 deg open loop, and the
    # pose that reaches it (26.7 deg) is 10.7 deg away, 10.0 deg of it in x: more than a fixed 8 deg per
    # component allows, well inside the 30 deg workspace.
    target, neck_gain = (16.0, 20.0), 0.6
    open_run = OuterLoop(WorkspaceIK(), OuterLoopConfig(enabled=False)).move_to(
        DistortedNeck(gain=neck_gain, offset=(0, 0)), *target)
    assert _tilt_error(open_run, target) > 6.0
    cfg = OuterLoopConfig(kp=1.0, ki=2.0, timeout_s=20.0)
    assert cfg.correction_max_deg is None  # the workspace bounds the correction by default
    closed = OuterLoop(WorkspaceIK(), cfg).move_to(DistortedNeck(gain=neck_gain, offset=(0, 0)), *target)
    assert closed.settled and _tilt_error(closed, target) < cfg.settle_tolerance_deg
    assert closed.refused_corrections == 0
    assert np.max(closed.commanded_deg[:, 0]) == pytest.approx(target[0] / neck_gain, abs=1.0)
    # a fixed limit below the needed correction leaves the pose short, however long it runs
    fixed = OuterLoop(WorkspaceIK(), OuterLoopConfig(kp=1.0, ki=2.0, timeout_s=20.0, correction_max_deg=8.0)).move_to(
        DistortedNeck(gain=neck_gain, offset=(0, 0)), *target)
    assert not fixed.settled and _tilt_error(fixed, target) > 1.0


def test_an_unreachable_target_holds_the_workspace_edge_without_refusals():
    # gain 0.7: 25 deg needs 35.7 deg, beyond the 30 deg workspace. The loop commands the
    # edge (the closest reachable pose, 21 deg), never a pose the IK refuses, and does
    # not wind up: a reachable target afterwards settles as fast as from a fresh start.
    ik, cfg = WorkspaceIK(), OuterLoopConfig(kp=1.0, ki=2.0, timeout_s=8.0)
    neck = DistortedNeck(gain=0.7, offset=(0, 0))
    far = OuterLoop(ik, cfg).move_to(neck, 25.0, 200.0)
    assert not far.settled and far.refused_corrections == 0
    assert np.max(far.commanded_deg[:, 0]) <= 30.0
    assert far.commanded_deg[-1, 0] == pytest.approx(30.0, abs=1e-6)
    assert far.reached_inclination_deg == pytest.approx(0.7 * 30.0, abs=0.2)
    assert far.reached_orientation_deg == pytest.approx(200.0, abs=0.5)


def test_an_unreachable_target_slides_along_the_edge():
    # The neck turns every pose by -20 deg and reaches 0.7 of it: 25 deg at 200 deg is out of
    # reach. The command hits the 30 deg edge with the error pointing outward in both tilt
    # components (a box limit per component would hold it there) and slides along the edge
    # until the error is normal to it: the loop's rest point there, a pose closer to the target.
    cfg = OuterLoopConfig(kp=1.0, ki=2.0, timeout_s=15.0)
    far = OuterLoop(WorkspaceIK(), cfg).move_to(DistortedNeck(gain=0.7, offset=(0, 0), turn_deg=-20.0), 25.0, 200.0)
    assert not far.settled and far.refused_corrections == 0
    on_edge = np.flatnonzero(far.commanded_deg[:, 0] > 30.0 - 1e-6)
    assert on_edge.size and far.commanded_deg[-1, 0] == pytest.approx(30.0, abs=1e-6)
    first, last = far.commanded_deg[on_edge[0], 1], far.commanded_deg[-1, 1]
    assert last > first + 2.0
    error = tilt_from_pose_deg(25.0, 200.0) - tilt_from_pose_deg(*far.measured_deg[-1])
    assert math.degrees(math.atan2(error[1], error[0])) % 360.0 == pytest.approx(last, abs=1.0)
    assert abs(far.reached_orientation_deg - 200.0) < abs(far.measured_deg[on_edge[0], 1] - 200.0)


class StiffeningNeck(DistortedNeck):
    """Gain 0.7 until ``t_switch`` s, then 1.0 (a payload taken off): the pose first needs a
    command beyond the IK's 30 deg, then only the target itself."""

    def __init__(self, t_switch=5.0):
        super().__init__(gain=0.7, offset=(0, 0))
        self.t_switch = t_switch

    def advance(self, duration):
        super().advance(duration)
        if self.t >= self.t_switch:
            self.gain = 1.0


def test_a_refused_correction_is_not_integrated():
    # PoseIK names no workspace: the loop finds its bound only by the IK's refusals. A
    # refused step is not integrated, so while the target is out of reach the correction
    # stays near the last pose sent (30 deg) instead of winding up to the 50 deg limit; once
    # the neck can reach the target the loop settles from there within a few seconds.
    cfg = OuterLoopConfig(kp=1.0, ki=2.0, timeout_s=12.0, correction_max_deg=50.0)
    run = OuterLoop(PoseIK(), cfg).move_to(StiffeningNeck(), 25.0, 0.0)
    assert run.refused_corrections > 0
    assert np.max(run.commanded_deg[:, 0]) <= 30.0
    assert run.settled and abs(run.reached_inclination_deg - 25.0) < cfg.settle_tolerance_deg
