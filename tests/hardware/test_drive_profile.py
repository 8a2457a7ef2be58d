"""Profile position on the simulated drives takes the profile the host writes by SDO
(0x6081, 0x6083): the host scales it per move, so the three motors arrive (nearly) together."""

import contextlib

import numpy as np
import pytest

from neckid.hardware.config import HardwareConfig
from neckid.hardware.protocol import SW_TARGET_REACHED
from neckid.hardware.virtual import open_virtual_neck
from neckid.ik import analytical_ik
from neckid.necks import get_neck
from neckid.twin import VirtualNeck

GEOMETRY = get_neck("thesis-soft")


def test_the_three_motors_arrive_together_with_the_profile_the_host_wrote():
    cfg = HardwareConfig()
    ik = analytical_ik(GEOMETRY)
    with contextlib.ExitStack() as stack:
        sim = VirtualNeck(GEOMETRY, seed=0).simulator()
        neck, _ = open_virtual_neck(stack, GEOMETRY, sim, config=cfg, ik=ik)
        with neck:
            start = np.array(neck.read_encoders()[0])
            target = ik.motor_angles(np.array([20.0]), np.array([75.0]))[0]
            neck.command(target)
            share = np.abs(target - start) / np.abs(target - start).max()
            arrived = [None] * 3
            for k in range(200):
                neck.advance(cfg.sync_period_s)
                for i, d in enumerate(neck.drives):
                    if arrived[i] is None and k > 3 and d.statusword & SW_TARGET_REACHED:
                        arrived[i] = neck.time_s
            for axis, sh in zip(sim.axes, share):
                assert axis.profile_velocity_rad_s == pytest.approx(sh * cfg.profile_velocity_rad_s, rel=1e-3)
                assert axis.profile_acceleration_rad_s2 == pytest.approx(sh * cfg.profile_acceleration_rad_s2,
                                                                         rel=1e-3)
    # With the drive's own profile for all three, the shortest move would end this much
    # sooner than the longest (trapezoids of velocity v and acceleration a).
    d = np.abs(target - start)
    v, a = cfg.profile_velocity_rad_s, cfg.profile_acceleration_rad_s2
    duration = np.where(d >= v * v / a, d / v + v / a, 2.0 * np.sqrt(d / a))
    assert share.min() < 0.7 and None not in arrived
    assert max(arrived) - min(arrived) < 0.5 * (duration.max() - duration.min())
