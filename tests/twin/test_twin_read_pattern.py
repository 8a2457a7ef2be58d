"""The time-stepped neck solves its statics when they are read: how often a caller reads
(every SYNC period, every few, only every 0.1 s) changes no number it gets."""

import numpy as np

from neckid.ik import analytical_ik
from neckid.necks import get_neck
from neckid.twin import VirtualNeck

GEOMETRY = get_neck("thesis-soft")
POSES = [(8.0, 30.0), (20.0, 200.0), (0.0, 0.0)]


def _run(step_s: float, read_every: int, payload_kg: float = 0.5):
    """The poses in turn, 0.4 s each, advanced ``step_s`` at a time; returns the IMU and the
    encoders at every 0.1 s (read there whatever ``read_every`` says) and the samples read between."""
    ik = analytical_ik(GEOMETRY)
    sim = VirtualNeck(GEOMETRY, seed=4).simulator(payload_kg=payload_kg)
    marks, extra, stamps = [], [], []
    per_mark = round(0.1 / step_s)
    for inc, ori in POSES:
        sim.command(ik.motor_angles(np.array([inc]), np.array([ori]))[0])
        for k in range(4 * per_mark):
            sim.advance(step_s)
            stamps.append((sim.imu_time_s(), sim.time_s))
            if (k + 1) % per_mark == 0:
                s = sim.read_imu()
                stamps[-1] += (s.t_s,)
                marks.append(np.r_[s.t_s, s.quaternion_xyzw, s.pitch_rad, s.roll_rad,
                                   np.concatenate(sim.read_encoders()), sim.true_pose()])
            elif read_every and k % read_every == 0:
                extra.append(sim.read_imu().t_s)
    return np.array(marks), extra, stamps, sim.imu_samples()


def test_reading_often_or_rarely_gives_the_same_numbers():
    rare, none, _, _ = _run(0.01, 0)
    per_sync, extra, _, _ = _run(0.01, 1)
    some, _, _, _ = _run(0.01, 3)
    assert not none and len(extra) > 90
    # The same arithmetic in other batches (equal here; a vectorised ufunc may round a
    # batch's tail otherwise on another CPU, hence round-off and no more).
    np.testing.assert_allclose(rare, per_sync, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rare, some, rtol=0, atol=1e-12)
    # The neck moved: the marks are not one repeated reading.
    assert np.ptp(rare[:, 5]) > 0.1


def test_the_imu_time_stamp_is_known_without_solving_and_no_sample_is_lost():
    marks, _, stamps, samples = _run(0.01, 0)
    for stamp in stamps:
        assert stamp[0] <= stamp[1] + 1e-12
        if len(stamp) == 3:  # where the sample was read, the stamp is that sample's
            assert stamp[0] == stamp[2]
    times = np.array([s.t_s for s in samples])
    # Every IMU instant of the run, once, in order (100 Hz), up to the last read.
    np.testing.assert_allclose(np.diff(times), 0.01, atol=1e-9)
    assert times[-1] == marks[-1, 0]


def test_sampled_advance_matches_stepping():
    ik = analytical_ik(GEOMETRY)
    a = VirtualNeck(GEOMETRY, seed=1).simulator()
    b = VirtualNeck(GEOMETRY, seed=1).simulator()
    target = ik.motor_angles(np.array([15.0]), np.array([100.0]))[0]
    a.command(target)
    b.command(target)
    rec = a.advance_sampled(1.0, 0.05)
    for t_s, pos, vel, cur, imu in rec:
        for _ in range(5):
            b.advance(0.01)
        assert b.time_s == t_s
        np.testing.assert_array_equal(np.concatenate(b.read_encoders()), np.concatenate([pos, vel, cur]))
        got = b.read_imu()
        # The same instants, solved in other batches: equal up to round-off.
        assert got.t_s == imu.t_s
        np.testing.assert_allclose([got.pitch_rad, got.roll_rad], [imu.pitch_rad, imu.roll_rad], atol=1e-12)


def test_work_done_ahead_changes_no_number(monkeypatch):
    """Statics solved ahead of a move and IMU samples drawn ahead of a held pose, against
    the same run with both switched off (each instant solved, each sample drawn, when due)."""
    from neckid.twin.simulator import NeckSimulator

    ahead, _, _, samples_ahead = _run(0.01, 1)

    def plain_held(self, k_end, period):
        d = self.imu.sensed_direction(self._state.rotation)[-1]
        ks = np.arange(self._imu_k, k_end + 1)
        self._keep_imu(self.imu.sample(ks * period, np.ascontiguousarray(np.broadcast_to(d, (ks.size, 3)))),
                       k_end)

    monkeypatch.setattr(NeckSimulator, "_ahead_rows", lambda self: [])
    monkeypatch.setattr(NeckSimulator, "_emit_held", plain_held)
    plain, _, _, samples_plain = _run(0.01, 1)
    np.testing.assert_allclose(ahead, plain, rtol=0, atol=1e-12)
    assert [s.t_s for s in samples_ahead] == [s.t_s for s in samples_plain]
    np.testing.assert_allclose([s.pitch_rad for s in samples_ahead], [s.pitch_rad for s in samples_plain],
                               rtol=0, atol=1e-12)
