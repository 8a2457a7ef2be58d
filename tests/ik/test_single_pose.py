"""The single-pose path of InverseKinematics.motor_angles against its batch path.

A pose of plain numbers is validated in floats (validate_pose) and a LearnedIK runs
it through CompiledMLP.forward_one_of; arrays go through validate_poses and the
blocked batch net. Where the arithmetic is the same (the validation, the wrap, the
features) the two must agree bit for bit, and every bad pose must be refused with
the same message on both paths.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from serving_helpers import random_learned

from neckid.errors import InputError
from neckid.ik import ConstantCurvatureIK
from neckid.ik.base import validate_pose, validate_poses
from neckid.ik.encoding import ENCODINGS, pose_features_rad
from neckid.ik.learned import LearnedIK
from neckid.ik.mlp import CompiledMLP, mlp_forward
from neckid.necks import get_neck
from neckid.units import MAX_ANGLE_DEG

THESIS = get_neck("thesis-soft")
WS = THESIS.workspace
PMAX = THESIS.limits.payload_max_kg


def _learned(encoding: str, payload: bool, seed: int = 0) -> LearnedIK:
    """A LearnedIK of random weights (serving needs no trained net), logistic (50, 50, 50)."""
    return random_learned(encoding, payload, seed=seed)[0]


def _edge_poses(n: int, seed: int = 3) -> list[tuple]:
    """Random poses and the edges: workspace bounds, -0.0, 360, tiny negatives, 2**32."""
    rng = np.random.default_rng(seed)
    lo, hi = WS.inclination_min_deg, WS.inclination_max_deg
    inc = [lo, hi, -0.0, 0.5 * (lo + hi), *rng.uniform(lo, hi, n)]
    ori = [0.0, -0.0, 360.0, -360.0, -1e-20, 1e-300, 359.99999999999994, 720.0 - 1e-13,
           MAX_ANGLE_DEG, -MAX_ANGLE_DEG, -90.0, 3600.0 + 10.0, *rng.uniform(0, 360, n),
           *rng.uniform(-1e9, 1e9, n), *rng.uniform(-720, 720, n)]
    pay = [0.0, -0.0, PMAX, *rng.uniform(0, PMAX, 4)]
    out = [(inc[k % len(inc)], ori[k], p) for k in range(len(ori))
           for p in (None, pay[k % len(pay)])]  # None: motor_angles's inline case
    out += [(20, 90, None), (True, 45, 1), (np.float64(12.5), np.float64(-30.0), np.float64(0.5))]
    return out


def _bits(x: float) -> bytes:
    return np.float64(x).tobytes()  # tells -0.0 from 0.0


def test_scalar_validation_is_the_batch_validation_bit_for_bit():
    for inc, ori, pay in _edge_poses(300):
        one = validate_pose(inc, ori, pay, WS, PMAX)
        assert all(type(v) is float for v in one), one
        arr = validate_poses(np.array([inc], float), np.array([ori], float),
                             None if pay is None else np.array([pay], float), WS, PMAX)
        want = (arr.inclination_rad[0], arr.orientation_rad[0], arr.payload_kg[0])
        assert [_bits(v) for v in one] == [_bits(v) for v in want], (inc, ori, pay, one, want)
        assert 0.0 <= one[1] < 2 * math.pi and not math.copysign(1.0, one[1]) < 0


@pytest.mark.parametrize("payload", [False, True])
@pytest.mark.parametrize("encoding", ENCODINGS)
def test_single_pose_equals_the_batch_path(encoding, payload):
    """The features are the batch path's bit for bit; the net's motor angles agree to
    rounding only: one pose is a BLAS matrix-vector product per layer, a batch a
    matrix-matrix product, whose sums run in another order (a few ulp)."""
    ik = _learned(encoding, payload)
    poses = _edge_poses(200, seed=5)
    inc = np.array([p[0] for p in poses], float)
    ori = np.array([p[1] for p in poses], float)
    pay = np.array([0.0 if p[2] is None else p[2] for p in poses], float)
    batch = ik.motor_angles(inc, ori, pay)
    valid = validate_poses(inc, ori, pay, ik.workspace, ik.payload_max_kg)
    feats = pose_features_rad(*valid, encoding, payload)
    n_in = feats.shape[1]
    x_one = ik._net.x_one  # the single-pose input buffer the call writes
    scale = np.abs(batch).max()
    for k, (a, b, p) in enumerate(poses):
        one = ik.motor_angles(a, b, p)
        assert one.shape == (3,) and one.dtype == np.float64
        assert x_one[:n_in].tobytes() == feats[k].tobytes(), (k, x_one[:n_in], feats[k])  # -0.0 too
        assert x_one[n_in] == 1.0  # the bias input is untouched
        np.testing.assert_allclose(one, batch[k], rtol=0, atol=8 * np.finfo(float).eps * scale,
                                   err_msg=f"pose {a}, {b}, {p}")
        assert not np.shares_memory(one, batch)


def _bad_poses() -> list[tuple]:
    lo, hi = WS.inclination_min_deg, WS.inclination_max_deg
    return [
        (math.nan, 0.0, None), (math.inf, 0.0, None), (-math.inf, 10.0, None),
        (10.0, math.nan, None), (10.0, -math.inf, None), (hi + 1e-9, 0.0, None),
        (lo - 1.0, 0.0, None), (hi + 1.0, math.nan, None),  # the first check to fail names it
        (10.0, 0.0, -0.1), (10.0, 0.0, math.nan), (10.0, 0.0, math.inf), (10.0, 0.0, PMAX + 0.5),
        (10.0, 1e20, None), (10.0, -MAX_ANGLE_DEG * 1.5, None), (10.0, 1e20, -1.0),
        (10.0, math.nan, -1.0), (hi + 1, 0.0, -1.0), (50, 0, None), (10, 0, 4),
    ]


@pytest.mark.parametrize("ik", [ConstantCurvatureIK(THESIS), _learned("raw", True)],
                         ids=["analytical", "learned"])
def test_bad_single_poses_are_refused_with_the_batch_message(ik):
    """A number and the same value as a 0-d array (which takes the batch path) are
    refused with the same words; a 1-element array names index 0 as well."""
    calls = []
    one = ik._motor_angles_one
    ik._motor_angles_one = lambda *a: calls.append(a) or one(*a)
    for inc, ori, pay in _bad_poses():
        with pytest.raises(InputError) as scalar:
            ik.motor_angles(inc, ori, pay)
        with pytest.raises(InputError) as batch:
            ik.motor_angles(np.array(inc, float), np.array(ori, float),
                            None if pay is None else np.array(pay, float))
        assert str(scalar.value) == str(batch.value), (inc, ori, pay)
        assert "np.float64" not in str(scalar.value)
        with pytest.raises(InputError) as arrays:
            ik.motor_angles([inc], [ori], None if pay is None else [pay])
        assert str(arrays.value).replace(" (index 0)", "") == str(scalar.value)
    assert not calls  # nothing bad reached the model
    with pytest.raises(InputError, match=r"^inclination_deg: expected numbers, got 'abc'$"):
        ik.motor_angles("abc", 0.0)


def test_a_motor_angle_past_the_limit_is_refused_alike():
    import dataclasses

    from neckid.necks.limits import Limits

    theta = ConstantCurvatureIK(THESIS).motor_angles(40.0, 90.0)
    tight = dataclasses.replace(THESIS, limits=Limits(
        motor_position_max_rad=0.5 * float(np.abs(theta).max())))
    ik = ConstantCurvatureIK(tight)
    with pytest.raises(InputError) as scalar:
        ik.motor_angles(40.0, 90.0)
    with pytest.raises(InputError) as batch:
        ik.motor_angles(np.array([40.0]), np.array([90.0]))
    assert str(scalar.value) == str(batch.value)
    assert "position limit" in str(scalar.value)
    nan = _learned("tilt", False)
    nan._net.forward_one_of = lambda *x: np.full(3, np.nan)  # a broken model
    nan._motor_angles_one = nan._single_pose()
    with pytest.raises(InputError, match=r"motor angle 1 = nan \(command 0\): must be a finite"):
        nan.motor_angles(10.0, 20.0)


def test_numbers_of_other_types_give_the_same_angles():
    ik = _learned("sincos", True)
    want = ik.motor_angles(12.0, 300.0, 1.0)
    for args in [(12, 300, 1), (np.float64(12.0), np.float64(300.0), np.float64(1.0)),
                 (12.0, -60.0, 1.0), (12.0, 300.0 + 360.0 * 7, True)]:
        np.testing.assert_array_equal(ik.motor_angles(*args), want, err_msg=str(args))
    np.testing.assert_array_equal(ik.motor_angles(12.0, 300.0), ik.motor_angles(12.0, 300.0, 0.0))


@pytest.mark.parametrize(("activation", "hidden"), [("logistic", [20, 20, 20]), ("tanh", [20, 20]),
                                                    ("elu", [20, 20]), ("logistic", [20])])
@pytest.mark.parametrize("n_in", [2, 3, 4, 5])
def test_forward_one_of_is_forward_one(activation, hidden, n_in):
    """The features as numbers (unrolled for tanh-form nets of 2 to 4 inputs and two or
    three layers, the loop otherwise) give forward_one's outputs bit for bit."""
    rng = np.random.default_rng(n_in)
    sizes = [n_in, *hidden, 3]
    ws = [rng.normal(0, 1.0, (a, b)) for a, b in itertools.pairwise(sizes)]
    bs = [rng.normal(0, 0.5, b) for b in sizes[1:]]
    net = CompiledMLP(ws, bs, activation)
    x = rng.normal(0, 2, (20, n_in))
    for row in x:
        got = net.forward_one_of(*row.tolist(), 7.0)  # one past n_in: ignored
        net.x_one[:n_in] = row
        want = net.forward_one()
        assert got.tobytes() == want.tobytes()
        assert not np.shares_memory(got, want)
    np.testing.assert_allclose(np.array([net.forward_one_of(*r) for r in x.tolist()]),
                               mlp_forward(x, ws, bs, activation), rtol=0, atol=1e-12)
    with pytest.raises(TypeError):
        net.forward_one_of(*x[0, :-1].tolist())
