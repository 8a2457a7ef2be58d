"""Behaviour of the default virtual neck commanded by the CC IK."""

import numpy as np
import pytest

from neckid.ik.analytical import analytical_ik
from neckid.twin import VirtualNeck


@pytest.fixture(scope="module")
def neck():
    return VirtualNeck("thesis-soft", seed=0)


@pytest.fixture(scope="module")
def ik(neck):
    return analytical_ik(neck.geometry)


def test_small_inclinations_land_near_target_and_deviation_grows(neck, ik):
    inc = np.array([5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0])
    ori = np.array([0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0])
    I, O = np.meshgrid(inc, ori, indexing="ij")
    res = neck.settle(ik.motor_angles(I.ravel(), O.ravel()))
    assert res.converged.all()
    reached = np.degrees(res.inclination_rad).reshape(I.shape)
    dev = I - reached
    assert np.abs(dev[:2]).max() < 2.0                      # 5 and 10 deg within ~2 deg
    mean_dev = dev.mean(axis=1)
    assert (np.diff(mean_dev) > 0).all()                    # deviation grows with inclination
    assert mean_dev[-1] > mean_dev[0] + 1.0
    err = (np.degrees(res.orientation_rad).reshape(I.shape) - O + 180.0) % 360.0 - 180.0
    assert np.abs(err).max() < 3.0


def test_payload_raises_the_inclination(neck, ik):
    th = ik.motor_angles(20.0, 90.0)
    res = neck.settle(np.stack([th, th, th]), [0.0, 0.5, 1.0])
    inc = np.degrees(res.inclination_rad)
    assert res.converged.all()
    assert inc[1] > inc[0] and inc[2] > inc[1]
    assert inc[2] - inc[0] > 0.3                            # measurably higher at 1 kg
    assert inc[2] - inc[0] < 10.0


def test_same_seed_same_numbers_and_seeds_differ(ik):
    th = ik.motor_angles([12.0, 30.0], [40.0, 200.0])
    a = VirtualNeck("thesis-soft", seed=7).settle(th, 0.3)
    b = VirtualNeck("thesis-soft", seed=7).settle(th, 0.3)
    c = VirtualNeck("thesis-soft", seed=8).settle(th, 0.3)
    assert np.array_equal(a.inclination_rad, b.inclination_rad)
    assert np.array_equal(a.tensions_n, b.tensions_n)
    assert not np.array_equal(a.orientation_rad, c.orientation_rad)


def test_spring_neck_solves_over_its_workspace(ik):
    spring = VirtualNeck("spring")
    th = ik.motor_angles([10.0, 25.0, 35.0], [0.0, 120.0, 250.0])
    res = spring.settle(th, [0.0, 0.3, 0.0])
    assert res.converged.all()
    assert (np.degrees(res.inclination_rad) > 3.0).all()


def test_batched_equals_one_by_one(neck, ik):
    th = ik.motor_angles([8.0, 22.0, 33.0], [10.0, 100.0, 300.0])
    batch = neck.settle(th, [0.0, 0.4, 0.9])
    for k in range(3):
        one = neck.settle(th[k], [0.0, 0.4, 0.9][k])
        assert one.inclination_rad[0] == pytest.approx(batch.inclination_rad[k], abs=1e-8)
