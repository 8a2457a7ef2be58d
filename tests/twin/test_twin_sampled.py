"""advance_sampled() is the same integration as advance() read at each sample."""

import numpy as np

from neckid.ik import analytical_ik
from neckid.necks import get_neck
from neckid.twin import VirtualNeck


def _per_call(sim, targets, n, period):
    out = []
    for th in targets:
        sim.command(th)
        for _ in range(n):
            sim.advance(period)
            pos, vel, cur = sim.read_encoders()
            imu = sim.read_imu()
            out.append((sim.time_s, pos, vel, cur, imu))
    return out


def _sampled(sim, targets, n, period):
    out = []
    for th in targets:
        sim.command(th)
        out.extend(sim.advance_sampled(n * period, period))
    return out


def test_advance_sampled_equals_advance_per_sample():
    g = get_neck("thesis-soft")
    ik = analytical_ik(g)
    targets = ik.motor_angles(np.array([15.0, 25.0, 5.0]), np.array([30.0, 200.0, 90.0]))
    a = _per_call(VirtualNeck(g, seed=3).simulator(), targets, 40, 0.02)
    b = _sampled(VirtualNeck(g, seed=3).simulator(), targets, 40, 0.02)
    assert len(a) == len(b) == 120
    for ra, rb in zip(a, b):
        assert abs(ra[0] - rb[0]) < 1e-12
        np.testing.assert_array_equal(ra[1], rb[1])  # encoder counts: the same drive run
        np.testing.assert_array_equal(ra[2], rb[2])  # velocity from counts
        # current = J acc + load; the load comes from statics solved to the solver's
        # tolerance, batched differently in the two modes
        np.testing.assert_allclose(ra[3], rb[3], rtol=1e-9, atol=1e-12)
        assert ra[4].t_s == rb[4].t_s
        # The statics are batched differently (one solve per chunk instead of per
        # call), so the pose agrees to the solver's tolerance, not bit for bit.
        np.testing.assert_allclose(ra[4].quaternion_xyzw, rb[4].quaternion_xyzw, atol=1e-7)
