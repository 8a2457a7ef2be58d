"""The open-loop settle test reads the IMU through its first-order lag (Section 6.2): on the
virtual neck it reports the pose a long hold settles to, within 0.05 deg, and stops sooner
than the model-free window, which stops on a point of the lag's tail."""

import numpy as np
import pytest

from neckid.control.outer_loop import OuterLoop, OuterLoopConfig, tilt_from_pose_deg
from neckid.ik import analytical_ik
from neckid.kinematics.imu import pose_from_quaternion
from neckid.necks import get_neck
from neckid.twin import VirtualNeck
from neckid.units import RAD2DEG

GEOMETRY = get_neck("thesis-soft")
IK = analytical_ik(GEOMETRY)


def _tilt(sim):
    a, b = pose_from_quaternion(sim.read_imu().quaternion_xyzw)
    return tilt_from_pose_deg(float(a) * RAD2DEG, float(b) * RAD2DEG)


def _runs(sequence, payload_kg, method):
    sim = VirtualNeck(GEOMETRY, seed=2).simulator(payload_kg=payload_kg)
    loop = OuterLoop(IK, OuterLoopConfig(enabled=False, settle_method=method))
    return [loop.move_to(sim, float(inc), float(ori)) for inc, ori in sequence], sim


def _long_hold(sequence, payload_kg):
    """The last pose held 6 s after the same sequence: the mean IMU tilt of its last 2 s."""
    _, sim = _runs(sequence[:-1], payload_kg, "fit")
    inc, ori = sequence[-1]
    sim.command(IK.motor_angles(np.array([float(inc)]), np.array([float(ori)]))[0])
    sim.advance(4.0)
    samples = []
    for _ in range(40):
        sim.advance(0.05)
        samples.append(_tilt(sim))
    return np.mean(samples, axis=0)


@pytest.mark.parametrize("sequence,payload_kg", [
    ([(5.0, 0.0), (5.0, 10.0)], 0.0),        # a small step, as along a grid row
    ([(15.0, 280.0), (15.0, 290.0)], 1.0),   # mid workspace, loaded
    ([(20.0, 90.0)], 0.5),                   # a large move from rest
])
def test_fit_reports_the_long_hold_pose_and_stops_sooner(sequence, payload_kg):
    ref = _long_hold(sequence, payload_kg)
    (*_, fit), _ = _runs(sequence, payload_kg, "fit")
    (*_, window), _ = _runs(sequence, payload_kg, "window")
    assert fit.settled and window.settled
    got = tilt_from_pose_deg(fit.reached_inclination_deg, fit.reached_orientation_deg)
    assert np.hypot(*(got - ref)) <= 0.05
    assert fit.time_s[-1] - fit.time_s[0] < window.time_s[-1] - window.time_s[0]
    # The trace keeps one row per loop period, and the settling time lies inside it.
    assert np.allclose(np.diff(fit.time_s), OuterLoopConfig().period_s)
    assert 0.0 < fit.settling_time_s < fit.time_s[-1] - fit.time_s[0] + OuterLoopConfig().period_s


class _Coarse:
    """The virtual neck behind a plant that only steps 50 ms at a time (a 50 ms SYNC)."""

    def __init__(self, sim):
        self.sim = sim

    def __getattr__(self, name):
        return getattr(self.sim, name)

    def advance(self, duration_s):
        self.sim.advance(0.05 * round(duration_s / 0.05))


def test_a_coarse_plant_is_read_at_the_loop_period():
    ref = _long_hold([(15.0, 280.0), (15.0, 290.0)], 1.0)
    sim = VirtualNeck(GEOMETRY, seed=2).simulator(payload_kg=1.0)
    loop = OuterLoop(IK, OuterLoopConfig(enabled=False))
    runs = [loop.move_to(_Coarse(sim), inc, ori) for inc, ori in ((15.0, 280.0), (15.0, 290.0))]
    run = runs[-1]
    assert run.settled and run.settling_time_s > 0.2  # it waited for the neck, not for nothing
    got = tilt_from_pose_deg(run.reached_inclination_deg, run.reached_orientation_deg)
    assert np.hypot(*(got - ref)) <= 0.08  # ten samples a window: noisier than at 100 Hz
