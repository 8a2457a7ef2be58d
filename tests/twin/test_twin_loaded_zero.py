"""Cables zeroed on the loaded neck (``cables.zero_under_payload``, neckid/twin/statics.py)."""

import numpy as np
import pytest

from neckid.kinematics.spring import spring_constants
from neckid.necks import get_neck
from neckid.twin import TwinConfig, VirtualNeck
from neckid.twin.statics import loaded_zero_slack_m, platform_mass_kg

PAYLOADS = np.array([0.0, 0.2, 0.5, 1.0])


def _neck(zero_under_payload: bool, **cables) -> VirtualNeck:
    cfg = TwinConfig().replace(cables={"zero_under_payload": zero_under_payload, "stiffness_n_m": 9.7e4,
                                       **cables})
    return VirtualNeck("spring", cfg.ideal(), seed=0)


def test_the_slack_is_the_springs_axial_compression_under_the_weight():
    # Oracle: the straight spring under its weight shortens by W / K, K = 2000 N/m from
    # the wire and coil (thesis Eq. 3.4, Table 3.1); the cables of the ideal spring neck
    # run parallel to its axis, so each loses that much length.
    neck = _neck(True)
    geo = get_neck("spring")
    slack = loaded_zero_slack_m(geo, neck.config, neck.built, neck.rod, PAYLOADS)
    assert slack.shape == (PAYLOADS.size, 3)
    assert np.allclose(slack, slack[:, :1], atol=1e-9)  # the same on every cable of the ideal neck
    k = spring_constants(geo).rate_n_per_m
    g = neck.config.loads.gravity_m_s2
    # per kg of payload, the stiffness of the spring (the rigidities soften a little with compression)
    per_kg = np.diff(slack[:, 0]) / np.diff(PAYLOADS)
    assert per_kg == pytest.approx(np.full(3, g / k), rel=0.03)
    # the platform and wire alone (0 kg) compress it too
    assert slack[0, 0] == pytest.approx(platform_mass_kg(geo, neck.config) * g / k, rel=0.5)


def test_at_zero_motor_angles_the_loaded_neck_stands_straight_with_its_cables_just_taut():
    for p in PAYLOADS:
        r = _neck(True).settle(np.zeros(3), p, check_tension=False)
        assert np.degrees(r.inclination_rad[0]) < 1e-3
        assert np.abs(r.cable_lengths_m - r.free_lengths_m).max() < 1e-7
        # zeroed unloaded, the same neck's cables hang slack by the compression
        r0 = _neck(False).settle(np.zeros(3), p, check_tension=False)
        assert (r0.cable_lengths_m - r0.free_lengths_m).max() < -5e-4


def test_three_taut_stiff_cables_hold_the_pose_whatever_the_payload():
    # Three taut cables fix the platform (inclination, orientation, height): with cables
    # 50 times stiffer than the spring the payload barely moves it. Zeroed unloaded, the
    # payload's compression slackens them and the same command bends the neck less.
    theta = np.array([0.60, -0.10, -0.10]) + 0.13
    zeroed = [np.degrees(_neck(True).settle(theta, p, check_tension=False).inclination_rad[0]) for p in (0.4, 1.0)]
    unloaded = [np.degrees(_neck(False).settle(theta, p, check_tension=False).inclination_rad[0]) for p in (0.4, 1.0)]
    assert abs(zeroed[1] - zeroed[0]) < 0.3
    assert zeroed[0] > 5.0
    assert abs(unloaded[1] - unloaded[0]) > 2.0


def test_the_default_keeps_the_cables_zeroed_on_the_unloaded_neck():
    assert TwinConfig().cables.zero_under_payload is False
    theta = np.array([0.2, -0.1, -0.1])
    a = VirtualNeck("spring", TwinConfig().ideal(), seed=0).settle(theta, 0.5, check_tension=False)
    b = _neck(False, stiffness_n_m=TwinConfig().cables.stiffness_n_m).settle(theta, 0.5, check_tension=False)
    assert np.array_equal(a.free_lengths_m, b.free_lengths_m)


def test_the_simulator_settles_the_same_loaded_zero_as_the_batch_statics():
    neck = VirtualNeck("spring", TwinConfig().replace(cables={"zero_under_payload": True}).ideal(), seed=0)
    theta = np.array([0.25, -0.05, -0.1]) + 0.13
    sim = neck.simulator(payload_kg=0.6)
    sim.command(theta)
    sim.advance(3.0)
    batch = neck.settle(theta, 0.6, check_tension=False)
    assert sim.state.inclination_rad[-1] == pytest.approx(batch.inclination_rad[0], abs=2e-3)


def test_the_fit_recovers_the_bending_and_winch_scales_of_a_loaded_zero_twin():
    from neckid.ik.analytical import ConstantCurvatureIK
    from neckid.twin.calibrate import SteadyStates, fit_twin

    geo = get_neck("spring")
    truth = TwinConfig().replace(cables={"zero_under_payload": True, "stiffness_n_m": 9.7e4},
                                 rod={"bending_scale": 1.2},
                                 imperfections={"winch_radius_scale": 0.97}).ideal()
    ik = ConstantCurvatureIK(geo)
    inc = np.array([10.0, 20.0, 15.0, 25.0, 10.0, 20.0, 15.0, 25.0])
    ori = np.array([0.0, 60.0, 150.0, 270.0, 30.0, 100.0, 200.0, 320.0])
    pay = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0])
    theta = np.asarray(ik.motor_angles(inc, ori), float) + 0.15
    res = VirtualNeck(geo, truth, seed=0).settle(theta, pay, check_tension=False)
    assert res.converged.all()
    data = SteadyStates(theta, pay, np.degrees(res.inclination_rad), np.degrees(res.orientation_rad), "synthetic")
    start = truth.replace(rod={"bending_scale": 1.45}, imperfections={"winch_radius_scale": 1.05})
    fit = fit_twin(geo, data, start, fit=("bending_scale", "winch_radius_scale"), max_nfev=20)
    assert fit.initial_rms_deg > 0.3
    assert fit.params["winch_radius_scale"] == pytest.approx(0.97, rel=0.01)
    assert fit.params["bending_scale"] == pytest.approx(1.2, rel=0.05)
    assert fit.rms_deg < 0.02
