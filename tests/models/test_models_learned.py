"""LearnedIK: the numpy forward pass equals the torch model for every encoding, passes
the IK contract, loads without torch, dispatches through the static kind table, and
knows its training domain."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import torch
from models_helpers import quick_config

from neckid.errors import InputError, NeckidError, OutOfDomainWarning
from neckid.ik import MODEL_KINDS, LearnedIK, load_model, model_kinds
from neckid.ik.base import InverseKinematics
from neckid.ik.checks import check_ik_contract
from neckid.models.folder import ModelFolderError, export_model, load_torch_model, predict_folder
from neckid.models.trainer import train
from neckid.necks import get_neck

THESIS = get_neck("thesis-soft")

MODELS = {
    "simple-logistic-raw": {"hidden": [5, 5, 5], "activation": "logistic"},
    "constant-tanh-sincos": {"family": "constant", "depth": 10, "activation": "tanh",
                             "orientation_encoding": "sincos"},
    "grid-best-logistic": {"hidden": [50, 50, 50], "activation": "logistic"},
    "elu-payload": {"hidden": [8, 8], "activation": "elu",
                    "inputs": ["inclination_deg", "orientation_deg", "payload_kg"]},
    "relu-sincos-payload": {"hidden": [6], "activation": "relu", "orientation_encoding": "sincos",
                            "inputs": ["inclination_deg", "orientation_deg", "payload_kg"]},
    "tanh-tilt": {"hidden": [12, 12], "activation": "tanh", "orientation_encoding": "tilt"},
    "logistic-tilt-payload": {"hidden": [7, 5], "activation": "logistic",
                              "orientation_encoding": "tilt",
                              "inputs": ["inclination_deg", "orientation_deg", "payload_kg"]},
}


@pytest.fixture(scope="module")
def folders(tmp_path_factory, small_dataset):
    out = {}
    for name, model in MODELS.items():
        res = train(quick_config(model, epochs=15), small_dataset, progress=False)
        out[name] = (res, export_model(res, tmp_path_factory.mktemp(name) / "m", THESIS))
    return out


def _poses(n=3000, seed=0, payload=False):
    rng = np.random.default_rng(seed)
    inc = rng.uniform(0, 40, n)
    ori = rng.uniform(0, 360, n)
    pay = rng.uniform(0, 1.0, n) if payload else None
    return inc, ori, pay


@pytest.mark.parametrize("name", list(MODELS))
def test_numpy_equals_torch(folders, name):
    res, folder = folders[name]
    ik = LearnedIK.load(folder)
    inc, ori, pay = _poses(payload=ik.payload_aware)
    x = np.stack([inc, ori] + ([pay] if pay is not None else []), axis=1)
    with torch.no_grad():
        ref = res.model(torch.as_tensor(x)).numpy()
        reloaded = load_torch_model(folder)(torch.as_tensor(x)).numpy()
    np.testing.assert_array_equal(reloaded, ref)
    np.testing.assert_allclose(ik.motor_angles(inc, ori, pay), ref, rtol=0, atol=1e-6)
    one = np.array([ik.motor_angles(float(a), float(b), None if pay is None else float(p))
                    for a, b, p in zip(inc[:100], ori[:100], pay[:100] if pay is not None else [0] * 100)])
    np.testing.assert_allclose(one, ref[:100], rtol=0, atol=1e-6)
    np.testing.assert_allclose(predict_folder(folder, x), ref, rtol=0, atol=1e-6)
    # float32 batches are documented as ~1e-6 rad
    ik32 = LearnedIK.load(folder, batch_dtype="float32")
    np.testing.assert_allclose(ik32.motor_angles(inc, ori, pay), ref, rtol=0, atol=2e-5)


def test_chunking_does_not_change_results(folders):
    ik = LearnedIK.load(folders["constant-tanh-sincos"][1])
    inc, ori, _ = _poses(n=5000)
    whole = ik.motor_angles(inc, ori)
    parts = np.concatenate([ik.motor_angles(inc[i:i + 777], ori[i:i + 777]) for i in range(0, 5000, 777)])
    # BLAS may round differently for other row counts: equal to rounding, not bitwise
    np.testing.assert_allclose(whole, parts, rtol=0, atol=1e-12)


@pytest.mark.parametrize("name", list(MODELS))
def test_contract_suite(folders, name):
    ik = LearnedIK.load(folders[name][1])
    assert isinstance(ik, InverseKinematics)
    check_ik_contract(ik)
    assert ik.payload_aware == ("payload_kg" in MODELS[name].get("inputs", []))


def test_describe(folders):
    res, folder = folders["simple-logistic-raw"]
    d = LearnedIK.load(folder).describe()
    cfg = json.loads((folder / "config.json").read_text())
    assert d.model_kind == "mlp" and d.model_id == cfg["checksum"] and d.neck == "thesis-soft"
    assert d.extra["hidden"] == [5, 5, 5] and d.extra["metrics"]["r2"] == res.metrics["r2"]
    assert d.inputs == ("inclination_deg", "orientation_deg")


def test_learned_ik_needs_no_torch(folders):
    folder = folders["grid-best-logistic"][1]
    code = (
        "import sys\n"
        "from neckid.ik import load_model\n"
        f"ik = load_model({str(folder)!r})\n"
        "print(ik.motor_angles(20.0, 90.0).tolist())\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    expected = LearnedIK.load(folder).motor_angles(20.0, 90.0)
    np.testing.assert_allclose(json.loads(out.stdout), expected, atol=1e-12)


def test_load_model_dispatch_and_static_kinds(folders, tmp_path):
    folder = folders["simple-logistic-raw"][1]
    assert isinstance(load_model(folder), LearnedIK)
    assert model_kinds() == ("calibrated-cc", "ensemble", "hybrid-cc", "mlp")
    assert all(cls.model_kind == kind for kind, cls in MODEL_KINDS.items())
    import neckid.ik.registry as registry

    assert not [n for n in dir(registry) if n.startswith("register")]  # no plug-in by side effect
    cfg = json.loads((folder / "config.json").read_text())
    (tmp_path / "config.json").write_text(json.dumps(dict(cfg, model_kind="no-such-kind")))
    with pytest.raises(NeckidError, match="unknown model_kind 'no-such-kind'"):
        load_model(tmp_path)


def test_training_domain_and_check_domain(folders, small_dataset):
    ik = LearnedIK.load(folders["simple-logistic-raw"][1])
    train_rows = small_dataset.subset("train")
    lo, hi = ik.training_domain.inclination_deg
    assert (lo, hi) == (train_rows["inclination_deg"].min(), train_rows["inclination_deg"].max())
    assert ik.training_domain.dataset_manifest_hash == small_dataset.manifest_hash
    assert ik.check_domain([lo, 0.5 * (lo + hi), hi], [0.0, 100.0, 359.0])
    with pytest.warns(OutOfDomainWarning, match=r"inclination_deg=1.0 \(index 1\): outside the training domain"):
        assert not ik.check_domain([10.0, 1.0], [0.0, 0.0])
    with pytest.raises(InputError, match="outside the training domain"):
        ik.check_domain(1.0, 0.0, strict=True)
    # the payload model: trained at 0 kg only
    pk = LearnedIK.load(folders["elu-payload"][1])
    assert pk.training_domain.payload_kg == (0.0, 0.0)
    with pytest.raises(InputError, match=r"payload_kg=0.5 \(index 0\): outside"):
        pk.check_domain(10.0, 0.0, 0.5, strict=True)
    assert ik.check_domain(10.0, 0.0, 0.5)  # a model without payload ignores it
    assert ik.describe().extra["training_domain"]["inclination_deg"] == [lo, hi]


def test_tilt_encoding_is_continuous_at_zero_inclination(folders):
    # every orientation is the same pose at alpha = 0: a tilt model gives one answer
    ik = LearnedIK.load(folders["tanh-tilt"][1])
    ori = np.linspace(0, 360, 37)
    out = ik.motor_angles(np.zeros_like(ori), ori)
    np.testing.assert_allclose(out, np.broadcast_to(out[0], out.shape), atol=1e-12)
    raw = LearnedIK.load(folders["simple-logistic-raw"][1]).motor_angles(np.zeros_like(ori), ori)
    assert np.ptp(raw, axis=0).max() > 1e-6  # the raw encoding does not have this property


def test_limits_come_from_the_geometry(folders):
    ik = LearnedIK.load(folders["elu-payload"][1])
    assert ik.payload_max_kg == THESIS.limits.payload_max_kg
    with pytest.raises(InputError, match="above the neck's maximum"):
        ik.motor_angles(10.0, 0.0, THESIS.limits.payload_max_kg + 0.1)


@pytest.mark.parametrize("encoding", ["raw", "sincos", "tilt"])
def test_forward_models_are_not_ik(small_dataset, tmp_path, encoding):
    res = train(quick_config({"hidden": [8], "direction": "forward",
                              "orientation_encoding": encoding}, epochs=5), small_dataset,
                progress=False)
    folder = export_model(res, tmp_path / "fwd", THESIS)
    with pytest.raises(ModelFolderError, match="not an IK"):
        LearnedIK.load(folder)
    x = small_dataset.subset("val")[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()
    with torch.no_grad():
        ref = res.model(torch.as_tensor(x)).numpy()
    got = predict_folder(folder, x)
    np.testing.assert_allclose(got[:, 0], ref[:, 0], atol=1e-9)
    dori = np.mod(got[:, 1] - ref[:, 1] + 180, 360) - 180
    np.testing.assert_allclose(dori, 0, atol=1e-7)


def test_well_trained_model_agrees_with_the_analytical_oracle(small_dataset, tmp_path):
    from neckid.ik.analytical import analytical_ik

    res = train(quick_config({"hidden": [32, 32], "activation": "tanh",
                              "orientation_encoding": "sincos"}, epochs=500,
                             lr_schedule="cosine"), small_dataset, progress=False)
    ik = LearnedIK.load(export_model(res, tmp_path / "m", THESIS))
    inc, ori, _ = _poses(n=500, seed=3)
    inc = 5 + inc * 30 / 40  # inside the training range 5..35 deg
    err = np.degrees(ik.motor_angles(inc, ori) - analytical_ik(THESIS).motor_angles(inc, ori))
    assert np.sqrt(np.mean(err ** 2)) < 3.0
