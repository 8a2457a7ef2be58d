"""The model folder: contents, checksum, typed schema, self-containedness, and refusal
of tampered, malformed, outdated or foreign folders."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil

import pytest

from neckid.errors import NeckidError
from neckid.ik.learned import LearnedIK
from neckid.models.folder import (
    FORMAT_VERSION,
    ModelFolderError,
    canonical_json,
    folder_checksum,
    geometry_id,
    read_model_folder,
)
from neckid.necks import get_neck


def _copy(src, tmp_path):
    dst = tmp_path / "copy"
    shutil.copytree(src, dst)
    return dst


def _edit(folder, change, resign=True):
    """Edit config.json; with ``resign`` recompute the checksum, so only the edit is tested."""
    path = folder / "config.json"
    cfg = json.loads(path.read_text())
    change(cfg)
    if resign:
        cfg["checksum"] = folder_checksum((folder / "model.safetensors").read_bytes(), cfg)
    path.write_text(json.dumps(cfg))


def test_folder_contents(exported_folder, small_dataset):
    assert sorted(p.name for p in exported_folder.iterdir()) == ["config.json", "model.safetensors"]
    cfg = json.loads((exported_folder / "config.json").read_text())
    assert cfg["format_version"] == FORMAT_VERSION and cfg["model_kind"] == "mlp"
    assert cfg["architecture"]["inputs"] == ["inclination_deg", "orientation_deg"]
    assert cfg["architecture"]["outputs"] == ["theta1_rad", "theta2_rad", "theta3_rad"]
    assert cfg["units"]["inclination_deg"] == "deg" and cfg["units"]["theta1_rad"] == "rad"
    assert set(cfg["scaling"]) == {"x_mean", "x_scale", "y_mean", "y_scale"}
    dom = cfg["training_domain"]
    assert dom["dataset_manifest_hash"] == small_dataset.manifest_hash
    train_rows = small_dataset.subset("train")
    assert dom["inclination_deg"] == [train_rows["inclination_deg"].min(),
                                      train_rows["inclination_deg"].max()]
    assert dom["payload_kg"] is None  # not a payload model
    assert cfg["metrics"]["n_params"] == 8 * 2 + 8 + 8 * 8 + 8 + 3 * 8 + 3
    assert cfg["train_config"]["model"]["hidden"] == [8, 8]
    # geometry id: an independent recomputation of SHA-256 over the canonical to_dict() JSON
    g = get_neck("thesis-soft")
    text = json.dumps(g.to_dict(), sort_keys=True, separators=(",", ":"))
    assert cfg["geometry"]["name"] == "thesis-soft"
    assert cfg["geometry"]["sha256"] == hashlib.sha256(text.encode()).hexdigest()
    assert cfg["geometry"]["params"] == json.loads(text)  # the full geometry, not only its id
    assert geometry_id(g) == cfg["geometry"]
    # checksum: SHA-256 over the weights bytes and the canonical config without it
    body = {k: v for k, v in cfg.items() if k != "checksum"}
    h = hashlib.sha256((exported_folder / "model.safetensors").read_bytes() + canonical_json(body))
    assert cfg["checksum"] == h.hexdigest()
    assert LearnedIK.load(exported_folder).model_id == cfg["checksum"]


def test_changed_weights_are_refused(exported_folder, tmp_path):
    f = _copy(exported_folder, tmp_path)
    data = bytearray((f / "model.safetensors").read_bytes())
    data[-5] ^= 0x01  # one bit of one weight
    (f / "model.safetensors").write_bytes(bytes(data))
    with pytest.raises(ModelFolderError, match="checksum mismatch, the weights changed"):
        LearnedIK.load(f)


def test_changed_config_is_refused(exported_folder, tmp_path):
    f = _copy(exported_folder, tmp_path)
    _edit(f, lambda c: c["scaling"]["y_scale"].__setitem__(0, 2.0), resign=False)
    with pytest.raises(ModelFolderError, match="checksum mismatch, the config.json changed"):
        LearnedIK.load(f)


def test_wrong_geometry_id_is_refused(exported_folder, tmp_path):
    f = _copy(exported_folder, tmp_path)
    _edit(f, lambda c: c["geometry"].__setitem__("sha256", "0" * 64))
    with pytest.raises(ModelFolderError, match="stored geometry does not match its SHA-256"):
        LearnedIK.load(f)
    # the same name with other parameters: the geometry changed since training
    moved = dataclasses.replace(get_neck("thesis-soft"), length_m=0.2)
    with pytest.raises(ModelFolderError, match="geometry id mismatch"):
        LearnedIK.load(exported_folder, geometry=moved)


def test_missing_scaling_is_refused(exported_folder, tmp_path):
    f = _copy(exported_folder, tmp_path)
    _edit(f, lambda c: c.pop("scaling"))
    with pytest.raises(ModelFolderError, match="config.json: scaling: Field required"):
        LearnedIK.load(f)
    g = _copy(exported_folder, tmp_path / "b")
    _edit(g, lambda c: c["scaling"].pop("x_scale"))
    with pytest.raises(ModelFolderError, match="scaling.x_scale: Field required"):
        LearnedIK.load(g)


@pytest.mark.parametrize("change, message", [
    (lambda c: c.__setitem__("colour", "blue"), r"colour: Extra inputs are not permitted"),
    (lambda c: c["architecture"].__setitem__("hidden", ["8", 8]), r"architecture.hidden.0: Input should be a valid integer"),
    (lambda c: c["architecture"].__setitem__("activation", "swish"), r"architecture.activation: Input should be"),
    (lambda c: c["scaling"]["x_mean"].__setitem__(0, "1e-3"), r"scaling.x_mean.0: Input should be a valid number"),
    (lambda c: c["training_domain"].__setitem__("inclination_deg", [0.0]), r"training_domain.inclination_deg"),
    (lambda c: c["geometry"].pop("params"), r"geometry.params: Field required"),
])
def test_schema_violations_are_refused_in_one_line(exported_folder, tmp_path, change, message):
    f = _copy(exported_folder, tmp_path)
    _edit(f, change)
    with pytest.raises(ModelFolderError, match=message) as info:
        LearnedIK.load(f)
    assert "\n" not in str(info.value)


def test_the_folder_serves_without_the_preset(exported_folder, tmp_path, monkeypatch):
    # The geometry is stored in full: with no preset folder at all it still loads.
    preset = get_neck("thesis-soft")
    monkeypatch.setenv("NECKID_CONFIGS", str(tmp_path / "nowhere"))
    with pytest.raises(NeckidError):
        get_neck("thesis-soft")
    ik = LearnedIK.load(exported_folder)
    assert ik.geometry == preset
    assert ik.geometry.limits == preset.limits and ik.payload_max_kg == preset.limits.payload_max_kg


def test_stored_geometry_must_match_its_hash(exported_folder, tmp_path):
    f = _copy(exported_folder, tmp_path)
    _edit(f, lambda c: c["geometry"]["params"].__setitem__("length_m", 0.3))
    with pytest.raises(ModelFolderError, match="stored geometry does not match its SHA-256"):
        LearnedIK.load(f)


def test_version_1_folders_are_refused_with_a_hint(exported_folder, tmp_path):
    f = _copy(exported_folder, tmp_path)
    _edit(f, lambda c: c.__setitem__("format_version", 1))
    with pytest.raises(ModelFolderError, match="unknown format_version 1; .*re-export"):
        LearnedIK.load(f)


@pytest.mark.parametrize("version", [0, 1, 3, "2", None])
def test_unknown_format_version_is_refused(exported_folder, tmp_path, version):
    f = _copy(exported_folder, tmp_path)
    _edit(f, lambda c: c.__setitem__("format_version", version))
    with pytest.raises(ModelFolderError, match="unknown format_version"):
        LearnedIK.load(f)


def test_a_model_for_one_neck_refuses_another(exported_folder):
    with pytest.raises(ModelFolderError, match="trained for neck 'thesis-soft', refusing to serve neck 'teo'"):
        LearnedIK.load(exported_folder, geometry=get_neck("teo"))
    assert LearnedIK.load(exported_folder, geometry=get_neck("thesis-soft")).geometry.name == "thesis-soft"


def test_not_a_folder_and_missing_weights(exported_folder, tmp_path):
    with pytest.raises(NeckidError, match="no config.json"):
        LearnedIK.load(tmp_path)
    f = _copy(exported_folder, tmp_path)
    (f / "model.safetensors").unlink()
    with pytest.raises(ModelFolderError, match="weights file"):
        LearnedIK.load(f)


def test_a_run_folder_names_the_model_folder_inside_it(exported_folder, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(exported_folder, run / "model")
    with pytest.raises(ModelFolderError,
                       match=r"no config.json \(not a model folder; the run's model folder is .*run/model\)"):
        LearnedIK.load(run)
    assert LearnedIK.load(run / "model").geometry.name == "thesis-soft"


def test_shape_mismatch_is_refused(exported_folder, tmp_path):
    f = _copy(exported_folder, tmp_path)
    _edit(f, lambda c: c["architecture"].__setitem__("hidden", [8, 9]))
    with pytest.raises(ModelFolderError, match="layer 1 weights"):
        LearnedIK.load(f)


def test_read_model_folder_generic(exported_folder):
    mf = read_model_folder(exported_folder, get_neck("thesis-soft"))
    assert mf.model_kind == "mlp" and "layers.0.weight" in mf.tensors
    assert mf.record.architecture.hidden == [8, 8]


def test_reader_lives_in_serving():
    import neckid.ik.folder as serving
    import neckid.models.folder as training

    assert training.read_model_folder is serving.read_model_folder  # re-exported, not copied
    assert training.ModelFolderError is serving.ModelFolderError
