"""LearnedIK's serving paths (single pose, chunked and threaded batch) against the
plain forward pass of the unfolded net, without torch."""

from __future__ import annotations

import numpy as np
import pytest
from serving_helpers import random_learned

from neckid.errors import InputError
from neckid.ik.encoding import ENCODINGS, encode_pose
from neckid.ik.learned import LearnedIK
from neckid.ik.mlp import mlp_forward
from neckid.necks import get_neck
from neckid.necks.limits import validate_motor_angles

THESIS = get_neck("thesis-soft")


_learned = random_learned


def _oracle(parts, inc, ori, pay):
    """The net as trained: encoded degree features, standardised, mlp_forward, unscaled."""
    ws, bs, sc, arch = parts
    x = encode_pose(inc, ori, pay, arch["orientation_encoding"], "payload_kg" in arch["inputs"])
    z = (x - sc["x_mean"]) / sc["x_scale"]
    return mlp_forward(z, ws, bs, arch["activation"]) * sc["y_scale"] + sc["y_mean"]


def _poses(n, seed=1):
    rng = np.random.default_rng(seed)
    inc = rng.uniform(0, 40, n)
    inc[:5] = 0.0
    ori = rng.uniform(-720, 720, n)
    return inc, ori, rng.uniform(0, 3, n)


@pytest.mark.parametrize("payload", [False, True])
@pytest.mark.parametrize("encoding", ENCODINGS)
def test_single_and_batch_equal_the_unfolded_net(encoding, payload):
    ik, parts = _learned(encoding, payload)
    inc, ori, pay = _poses(3 * 16384 + 11)  # several threads, a partial last chunk
    ref = _oracle(parts, inc, ori, pay if payload else None)
    np.testing.assert_allclose(ik.motor_angles(inc, ori, pay), ref, rtol=0, atol=1e-12)
    for k in range(0, 40, 3):
        one = ik.motor_angles(float(inc[k]), float(ori[k]), float(pay[k]))
        np.testing.assert_allclose(one, ref[k], rtol=0, atol=1e-12)


def test_float32_batches_are_close():
    ik, parts = _learned("tilt", True, batch_dtype="float32")
    inc, ori, pay = _poses(5000)
    got = ik.motor_angles(inc, ori, pay)
    assert got.dtype == np.float64
    np.testing.assert_allclose(got, _oracle(parts, inc, ori, pay), rtol=0, atol=1e-5)


def test_thread_count_and_chunk_do_not_change_results():
    inc, ori, pay = _poses(2 * 16384 + 7)
    ik1, _ = _learned("sincos", True)
    ik1._net.threads = 1
    ik2, _ = _learned("sincos", True)
    ik2._net.threads = 2
    np.testing.assert_array_equal(ik1.motor_angles(inc, ori, pay), ik2.motor_angles(inc, ori, pay))
    ik2._net.chunk = 100  # another chunk grid: equal to rounding
    np.testing.assert_allclose(ik2.motor_angles(inc, ori, pay), ik1.motor_angles(inc, ori, pay),
                               rtol=0, atol=1e-13)
    for q in (1, 7):  # another block grid (chunks per numpy call), a partial last block
        ik2._net.block_chunks = q
        np.testing.assert_allclose(ik2.motor_angles(inc, ori, pay), ik1.motor_angles(inc, ori, pay),
                                   rtol=0, atol=1e-13)


def test_motor_limit_still_checks_the_uncopied_batch():
    """The batch output is checked in place (copy=False), so the check must still refuse it;
    the default check hands back an array of its own."""
    ik, parts = _learned("tilt", False)
    limits = THESIS.limits
    out = ik.motor_angles(*_poses(300)[:2])
    assert validate_motor_angles(out, limits, copy=False) is out
    kept = validate_motor_angles(out, limits)
    assert not np.shares_memory(kept, out)
    np.testing.assert_array_equal(validate_motor_angles(out.tolist(), limits, copy=False), out)
    bad = out.copy()
    bad[123, 2] = np.nan
    for copy in (True, False):
        with pytest.raises(InputError, match=r"motor angle 3 = nan \(command 123\)"):
            validate_motor_angles(bad, limits, copy=copy)
    # the same net shifted so that motor 2 passes the position limit for half the poses
    ws, bs, sc, arch = parts
    inc, ori, _ = _poses(40000)
    shift = limits.motor_position_max_rad - np.median(_oracle(parts, inc, ori, None)[:, 1])
    sc = dict(sc, y_mean=sc["y_mean"] + np.array([0.0, shift, 0.0]))
    over = LearnedIK(arch, ws, bs, sc, THESIS, "0" * 64)
    th = _oracle((ws, bs, sc, arch), inc, ori, None)
    assert 0 < (th[:, 1] > limits.motor_position_max_rad).sum() < len(th)
    with pytest.raises(InputError, match="motor angle 2 .* position limit"):
        over.motor_angles(inc, ori)
    k = int(np.argmax(th[:, 1]))
    with pytest.raises(InputError, match="motor angle 2 .* position limit"):
        over.motor_angles(float(inc[k]), float(ori[k]))


def test_a_returned_pose_is_the_callers():
    ik, _ = _learned("raw", False)
    a = ik.motor_angles(20.0, 90.0)
    want = a.copy()
    a[:] = 99.0
    b = ik.motor_angles(20.0, 90.0)
    assert b is not a
    np.testing.assert_array_equal(b, want)


def test_bad_poses_are_refused_before_the_net():
    ik, _ = _learned("raw", True)
    calls = []
    fill = ik._net.forward_filled
    ik._net.forward_filled = lambda *a: calls.append(1) or fill(*a)
    for bad in [(np.array([10.0, np.nan]), np.zeros(2), None), (np.array([10.0, 41.0]), np.zeros(2), None),
                (np.array([10.0]), np.zeros(1), np.array([-0.1])), (np.array([10.0]), np.array([np.inf]), None)]:
        with pytest.raises(InputError):
            ik.motor_angles(*bad)
    assert not calls
    with pytest.raises(InputError, match="payload_kg=3.5"):
        ik.motor_angles(10.0, 0.0, 3.5)


def test_single_poses_from_two_threads_do_not_mix():
    """The single-pose buffers are shared; numpy releases the GIL in np.dot."""
    import threading

    ik, _ = _learned("tilt", True)
    poses = [(5.0, 30.0, 0.5), (35.0, 250.0, 2.0)]
    ref = [ik.motor_angles(*p) for p in poses]
    wrong = [0, 0]

    def run(k):
        for _ in range(20000):
            wrong[k] += not np.array_equal(ik.motor_angles(*poses[k]), ref[k])

    threads = [threading.Thread(target=run, args=(k,)) for k in (0, 1)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert wrong == [0, 0]
