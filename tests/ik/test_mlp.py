"""The one numpy forward pass and the orientation encodings, against torch as the oracle."""

from __future__ import annotations

import numpy as np
import pytest

from neckid.errors import ConfigError
from neckid.ik.encoding import (
    ENCODINGS,
    decode_pose_columns,
    encode_columns,
    encode_pose,
    encoded_names,
    feature_gains_rad,
    pose_features_rad,
)
from neckid.ik.mlp import ACTIVATIONS, CompiledMLP, fold_affine, mlp_forward
from neckid.units import DEG2RAD

torch = pytest.importorskip("torch")

TORCH_ACT = {"tanh": torch.nn.Tanh, "elu": torch.nn.ELU, "logistic": torch.nn.Sigmoid,
             "relu": torch.nn.ReLU, "identity": torch.nn.Identity}


def _net(sizes, seed):
    rng = np.random.default_rng(seed)
    ws = [rng.normal(0, 1.5 / np.sqrt(a), (a, b)) for a, b in zip(sizes[:-1], sizes[1:])]
    bs = [rng.normal(0, 0.5, b) for b in sizes[1:]]
    return ws, bs


def _torch_net(ws, bs, activation):
    layers = []
    for k, (w, b) in enumerate(zip(ws, bs)):
        lin = torch.nn.Linear(*w.shape, dtype=torch.float64)
        with torch.no_grad():
            lin.weight.copy_(torch.as_tensor(w.T))
            lin.bias.copy_(torch.as_tensor(b))
        layers.append(lin)
        if k < len(ws) - 1:
            layers.append(TORCH_ACT[activation]())
    return torch.nn.Sequential(*layers)


def _poses(n=2000, seed=1, payload=True):
    rng = np.random.default_rng(seed)
    inc = rng.uniform(0, 40, n)
    inc[:50] = 0.0  # zero inclination, where orientation is undefined
    ori = rng.uniform(-720, 720, n)
    pay = rng.uniform(0, 3, n) if payload else None
    return inc, ori, pay


def test_the_activation_table():
    assert set(ACTIVATIONS) == {"tanh", "elu", "logistic", "relu", "identity"}
    z = np.linspace(-800, 800, 4001)
    for name, f in ACTIVATIONS.items():
        ref = TORCH_ACT[name]()(torch.as_tensor(z)).numpy()
        np.testing.assert_allclose(f(z), ref, rtol=1e-15, atol=1e-300, err_msg=name)
        buf = z.copy()
        assert f(buf, out=buf) is buf  # in place
        np.testing.assert_array_equal(buf, f(z))


@pytest.mark.parametrize("encoding", ENCODINGS)
@pytest.mark.parametrize("activation", list(ACTIVATIONS))
def test_mlp_forward_equals_torch(activation, encoding):
    """Encoded poses through mlp_forward equal torch's Sequential to 1e-12 (float64)."""
    inc, ori, pay = _poses()
    x = encode_pose(inc, ori, pay, encoding, with_payload=True)
    ws, bs = _net([x.shape[1], 13, 9, 3], seed=list(ACTIVATIONS).index(activation) * 10 + ENCODINGS.index(encoding))
    with torch.no_grad():
        ref = _torch_net(ws, bs, activation)(torch.as_tensor(x)).numpy()
    got = mlp_forward(x, ws, bs, activation)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_encode_pose_equals_the_torch_model_encoding(encoding):
    """The torch model's own encoding hook mirrors encode_pose (training sees the same features)."""
    from neckid.models.model_mlp import NeckMLP

    inputs = ["inclination_deg", "orientation_deg", "payload_kg"]
    arch = {"direction": "inverse", "inputs": inputs, "outputs": ["theta1_rad", "theta2_rad", "theta3_rad"],
            "orientation_encoding": encoding, "encoded_inputs": list(encoded_names(inputs, encoding)),
            "encoded_outputs": ["theta1_rad", "theta2_rad", "theta3_rad"], "hidden": [4],
            "activation": "tanh"}
    inc, ori, pay = _poses()
    x = np.stack([inc, ori, pay], axis=1)
    with torch.no_grad():
        ref = NeckMLP(arch).encode(torch.as_tensor(x)).numpy()
    np.testing.assert_allclose(encode_pose(inc, ori, pay, encoding, True), ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_serving_features_equal_encode_pose(encoding):
    inc, ori, pay = _poses()
    wrapped = np.mod(ori, 360.0)
    x_rad = pose_features_rad(inc * DEG2RAD, wrapped * DEG2RAD, pay, encoding, True)
    np.testing.assert_allclose(x_rad * feature_gains_rad(
        ["inclination_deg", "orientation_deg", "payload_kg"], encoding),
        encode_pose(inc, ori, pay, encoding, True), rtol=1e-14, atol=1e-12)


def test_tilt_is_continuous_at_zero_inclination_and_periodic():
    ori = np.linspace(-360, 720, 109)
    t0 = encode_pose(np.zeros_like(ori), ori, None, "tilt", False)
    np.testing.assert_array_equal(np.abs(t0), 0.0)  # every orientation at alpha = 0 is (0, 0)
    eps = 1e-9
    t = encode_pose(np.full_like(ori, eps), ori, None, "tilt", False)
    assert np.abs(t).max() <= eps * (1 + 1e-15)  # a small tilt is a small vector (continuity)
    np.testing.assert_allclose(encode_pose(20.0, ori, None, "tilt", False),
                               encode_pose(20.0, ori + 360.0, None, "tilt", False), atol=1e-12)
    # raw jumps at 0 = 360 deg, sincos does not
    raw = encode_pose(20.0, [359.999999, 360.0], None, "raw", False)
    assert abs(raw[1, 1] - raw[0, 1]) > 359
    sc = encode_pose(20.0, [359.999999, 360.0], None, "sincos", False)
    assert np.abs(np.diff(sc, axis=0)).max() < 1e-7


@pytest.mark.parametrize("encoding", ["sincos", "tilt"])
def test_pose_outputs_decode_back(encoding):
    inc, ori, _ = _poses(payload=False)
    keep = inc > 0
    t = encode_columns(np.stack([inc, ori], axis=1), ["inclination_deg", "orientation_deg"], encoding)
    back = decode_pose_columns(t, encoding)
    np.testing.assert_allclose(back[:, 0], inc, atol=1e-12)
    np.testing.assert_allclose(np.mod(back[keep, 1] - np.mod(ori[keep], 360) + 180, 360) - 180, 0,
                               atol=1e-9)


def test_bad_names_are_refused():
    with pytest.raises(ConfigError, match="orientation_encoding: expected one of raw, sincos, tilt"):
        encode_pose(1.0, 2.0, None, "polar", False)
    with pytest.raises(ConfigError, match="activation: expected one of"):
        mlp_forward(np.zeros((1, 2)), [np.zeros((2, 1))], [np.zeros(1)], "swish")
    with pytest.raises(ConfigError, match="tilt: needs inclination_deg"):
        encoded_names(["orientation_deg"], "tilt")


@pytest.mark.parametrize("activation", list(ACTIVATIONS))
def test_compiled_and_folded_equal_mlp_forward(activation):
    """The fast variants (folded scaling, exp form, single-pose buffers, chunks) compute
    the same function as mlp_forward."""
    rng = np.random.default_rng(7)
    ws, bs = _net([4, 11, 6, 3], seed=3)
    x = rng.normal(0, 20, (5000, 4))
    gain = np.array([2.0, 1.0, 0.5, 1.0])
    xm, xs = rng.normal(0, 3, 4), rng.uniform(0.5, 9, 4)
    ym, ys = rng.normal(0, 1, 3), rng.uniform(0.1, 2, 3)
    ref = mlp_forward((x * gain - xm) / xs, ws, bs, activation) * ys + ym
    fw, fb = fold_affine(ws, bs, x_mean=xm, x_scale=xs, y_mean=ym, y_scale=ys, input_gain=gain)
    np.testing.assert_allclose(mlp_forward(x, fw, fb, activation), ref, rtol=0, atol=1e-10)
    net = CompiledMLP(fw, fb, activation, chunk=777)
    np.testing.assert_allclose(net.forward(x), ref, rtol=0, atol=1e-10)
    for row, want in zip(x[:50], ref[:50]):
        net.x_one[:4] = row
        np.testing.assert_allclose(net.forward_one(), want, rtol=0, atol=1e-10)
    net32 = CompiledMLP(fw, fb, activation, batch_dtype="float32")
    got32 = net32.forward(x)
    assert got32.dtype == np.float64
    np.testing.assert_allclose(got32, ref, rtol=1e-3, atol=1e-3 * np.abs(ref).max())
    assert net.forward(x[:0]).shape == (0, 3)


@pytest.mark.parametrize("activation", ["elu", "logistic"])
def test_threaded_batches_equal_one_thread(activation):
    """Threads share a fixed chunk grid, so the thread count does not change a bit."""
    ws, bs = _net([3, 20, 20, 3], seed=5)
    x = np.random.default_rng(2).normal(size=(3 * 16384 + 17, 3))
    one = CompiledMLP(ws, bs, activation, threads=1, chunk=1000).forward(x)
    three = CompiledMLP(ws, bs, activation, threads=3, chunk=1000).forward(x)
    np.testing.assert_array_equal(three, one)
    np.testing.assert_allclose(one, mlp_forward(x, ws, bs, activation), rtol=0, atol=1e-12)


def test_a_batch_holds_blas_to_one_thread_and_restores_it():
    """While a batch runs on its own threads, BLAS runs on one (else OpenBLAS's threads
    and ours oversubscribe the cores); after it, BLAS has its own count again, also
    when batches run at once on several threads."""
    import threading

    from threadpoolctl import threadpool_info, threadpool_limits

    def blas_threads() -> list[int]:
        return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]

    ws, bs = _net([2, 30, 30, 3], seed=4)
    x = np.random.default_rng(3).normal(size=(3 * 16384, 2))
    net = CompiledMLP(ws, bs, "tanh", threads=3)
    seen: list[list[int]] = []

    def fill(s, e, xrows):
        seen.append(blas_threads())          # runs in the batch's threads
        xrows[...] = x[s:e].T

    with threadpool_limits(2, user_api="blas"):      # a count that is not 1, even on one core
        before = blas_threads()
        assert before and set(before) == {2}
        out = net.forward_filled(len(x), fill)
        assert blas_threads() == before
        assert seen and all(set(s) == {1} for s in seen)
        np.testing.assert_allclose(out, mlp_forward(x, ws, bs, "tanh"), rtol=0, atol=1e-12)
        # concurrent batches: the limit holds until the last one ends
        results = [None, None]

        def run(k):
            results[k] = net.forward(x)

        threads = [threading.Thread(target=run, args=(k,)) for k in range(2)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert blas_threads() == before
        np.testing.assert_array_equal(results[0], results[1])
        small = net.forward(x[:10])                   # below the rows worth a limit
        np.testing.assert_allclose(small, mlp_forward(x[:10], ws, bs, "tanh"), rtol=0, atol=1e-12)
