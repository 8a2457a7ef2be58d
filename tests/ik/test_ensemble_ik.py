"""The seed ensemble IK: its mean, its spread, its folder, its contract, its domain rule."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import warnings

import numpy as np
import pytest
from ensemble_helpers import member_folder, member_folders

from neckid.errors import ConfigError, InputError, OutOfDomainWarning
from neckid.ik import EnsembleIK, LearnedIK, load_model
from neckid.ik.checks import check_ik_contract
from neckid.ik.domain import TrainingDomain
from neckid.ik.ensemble import (
    SpreadRule,
    intersect_domains,
    member_spread,
    spread_rule,
    write_ensemble_folder,
)
from neckid.ik.folder import ModelFolderError, folder_checksum, read_model_folder
from neckid.necks import get_neck


@pytest.fixture(scope="module")
def spring():
    return get_neck("spring")


@pytest.fixture(scope="module")
def sources(tmp_path_factory, spring):
    return member_folders(tmp_path_factory.mktemp("members"), spring)


@pytest.fixture(scope="module")
def folder(tmp_path_factory, sources, spring):
    return write_ensemble_folder(tmp_path_factory.mktemp("ens") / "model", sources, seeds=[0, 1, 2],
                                 geometry=spring)


def _poses(n=200, seed=0, inc=(0.0, 40.0), pay=(0.0, 1.5)):
    rng = np.random.default_rng(seed)
    return rng.uniform(*inc, n), rng.uniform(-720.0, 720.0, n), rng.uniform(*pay, n)


def test_the_prediction_is_the_members_mean(folder, sources):
    ens = load_model(folder)
    assert isinstance(ens, EnsembleIK) and ens.n_members == 3 and ens.payload_aware
    members = [LearnedIK.load(s) for s in sources]  # the member folders, loaded on their own
    inc, ori, pay = _poses()
    each = np.stack([m.motor_angles(inc, ori, pay) for m in members])
    np.testing.assert_allclose(ens.motor_angles(inc, ori, pay), each.mean(axis=0), rtol=0, atol=1e-12)
    pred = ens.motor_angles_spread(inc, ori, pay)
    np.testing.assert_allclose(pred.motor_angles_rad, each.mean(axis=0), rtol=0, atol=1e-12)
    # the spread: the sample standard deviation over the members, per motor, recomputed by hand
    dev = np.sqrt(((each - each.mean(axis=0)) ** 2).sum(axis=0) / (len(members) - 1))
    np.testing.assert_allclose(pred.spread_rad, dev, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(pred.spread_max_rad, dev.max(axis=1), rtol=1e-10, atol=1e-15)
    assert (pred.spread_max_rad > 0).all()  # the members differ
    one = ens.motor_angles_spread(12.0, 30.0, 0.3)
    assert one.motor_angles_rad.shape == (3,) and one.spread_rad.shape == (3,) and one.spread_max_rad.shape == ()
    np.testing.assert_allclose(one.motor_angles_rad, ens.motor_angles(12.0, 30.0, 0.3), atol=1e-12)


def test_member_spread_refuses_a_single_member():
    with pytest.raises(ValueError, match="N >= 2"):
        member_spread(np.zeros((1, 4, 3)))
    mean, spread, smax = member_spread(np.zeros((2, 0, 3)))
    assert mean.shape == spread.shape == (0, 3) and smax.shape == (0,)


@pytest.mark.parametrize("payload", [True, False], ids=["payload", "no-payload"])
def test_contract(tmp_path, spring, payload):
    srcs = member_folders(tmp_path, spring, payload=payload)
    ens = load_model(write_ensemble_folder(tmp_path / "ens", srcs, geometry=spring))
    assert ens.payload_aware is payload
    check_ik_contract(ens)


def test_folder_round_trip(folder, sources, spring):
    mf = read_model_folder(folder)
    assert mf.model_kind == "ensemble" and mf.record.weights is None
    cfg = json.loads((folder / "config.json").read_text())
    assert [m["path"] for m in cfg["members"]] == ["members/0", "members/1", "members/2"]
    assert [m["seed"] for m in cfg["members"]] == [0, 1, 2]
    for k, m in enumerate(cfg["members"]):
        assert m["sha256"] == read_model_folder(folder / "members" / str(k)).checksum
        assert m["sha256"] == read_model_folder(sources[k]).checksum  # copied unchanged
    ens = EnsembleIK.load(folder, geometry=spring)
    assert ens.model_id == mf.checksum
    d = ens.describe().to_dict()
    assert d["model_kind"] == "ensemble" and d["extra"]["n_members"] == 3
    assert d["extra"]["seeds"] == [0, 1, 2]
    assert d["extra"]["training_domain"]["inclination_deg"] == [5.0, 25.0]
    # the rule in the folder is the one the loaded ensemble recomputes over the same poses
    rule = spread_rule(EnsembleIK(ens.members))
    assert rule == ens.spread
    assert rule.reference == "domain grid poses" and rule.threshold_rad == pytest.approx(
        2.0 * rule.reference_quantile_rad)
    assert cfg["metrics"]["members"][2]["rmse_deg"] == 3.0


def _copy(folder, tmp_path):
    dst = tmp_path / "copy"
    shutil.copytree(folder, dst)
    return dst


def test_a_tampered_member_is_refused(folder, tmp_path):
    dst = _copy(folder, tmp_path)
    w = dst / "members" / "1" / "model.safetensors"
    data = bytearray(w.read_bytes())
    data[-3] ^= 0x01
    w.write_bytes(bytes(data))
    with pytest.raises(ModelFolderError, match=r"member 1 refused: .*checksum mismatch, the weights"):
        load_model(dst)


def test_a_replaced_member_is_refused(folder, tmp_path, spring):
    # A valid model folder of its own, but not the member the ensemble recorded.
    dst = _copy(folder, tmp_path)
    shutil.rmtree(dst / "members" / "2")
    member_folder(dst / "members" / "2", spring, seed=7)
    with pytest.raises(ModelFolderError, match=r"member 2 \(members/2\) has checksum .* the ensemble "
                                               r"recorded .* replaced since export"):
        load_model(dst)


def test_a_missing_member_is_refused(folder, tmp_path):
    dst = _copy(folder, tmp_path)
    shutil.rmtree(dst / "members" / "0")
    with pytest.raises(ModelFolderError, match=r"member 0 refused: .*no config.json"):
        load_model(dst)


def test_an_edited_ensemble_config_is_refused(folder, tmp_path):
    dst = _copy(folder, tmp_path)
    cfg = json.loads((dst / "config.json").read_text())
    cfg["spread"]["threshold_rad"] *= 100  # a looser limit, without re-exporting
    (dst / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ModelFolderError, match="checksum mismatch, the config.json changed"):
        load_model(dst)


def test_a_member_path_outside_the_folder_is_refused(folder, tmp_path):
    dst = _copy(folder, tmp_path)
    cfg = json.loads((dst / "config.json").read_text())
    cfg["members"][0]["path"] = "../elsewhere"
    cfg["checksum"] = folder_checksum(b"", cfg)  # even a consistent checksum does not help
    (dst / "config.json").write_text(json.dumps(cfg))
    with pytest.raises(ModelFolderError, match=r"members\.0\.path"):
        load_model(dst)


def test_a_member_for_another_neck_is_refused(tmp_path, spring):
    a = member_folder(tmp_path / "a", spring, 0)
    b = member_folder(tmp_path / "b", get_neck("thesis-soft"), 1)
    with pytest.raises(ConfigError, match="member 1 serves neck 'thesis-soft'"):
        write_ensemble_folder(tmp_path / "ens", [a, b])
    assert not (tmp_path / "ens").exists()
    ens = write_ensemble_folder(tmp_path / "ok", [a, member_folder(tmp_path / "c", spring, 2)])
    with pytest.raises(ModelFolderError, match="trained for neck 'spring'"):
        load_model(ens, geometry=get_neck("thesis-soft"))


def test_members_must_form_an_ensemble(tmp_path, spring):
    a = LearnedIK.load(member_folder(tmp_path / "a", spring, 0))
    blind = LearnedIK.load(member_folder(tmp_path / "b", spring, 1, payload=False))
    with pytest.raises(ConfigError, match="at least 2 members"):
        EnsembleIK([a])
    with pytest.raises(ConfigError, match="payload"):
        EnsembleIK([a, blind])
    from neckid.ik import analytical_ik

    with pytest.raises(ConfigError, match="different kinds"):
        EnsembleIK([a, analytical_ik(spring)])
    pair = EnsembleIK([a, LearnedIK.load(member_folder(tmp_path / "c", spring, 2))])
    with pytest.raises(ConfigError, match="may not itself be an ensemble"):
        EnsembleIK([pair, pair])


def test_the_training_domain_is_the_intersection():
    a = TrainingDomain((5.0, 25.0), (0.0, 0.6), (0.0, 350.0), "h")
    b = TrainingDomain((0.0, 20.0), (0.2, 1.0), (10.0, 340.0), "h")
    d = intersect_domains([a, b, None])  # None: an analytical member, the workspace
    assert d == TrainingDomain((5.0, 20.0), (0.2, 0.6), (10.0, 340.0), "h")
    assert intersect_domains([a, TrainingDomain((5.0, 25.0))]).dataset_manifest_hash is None
    assert intersect_domains([None, None]) is None
    with pytest.raises(ConfigError, match=r"inclination_deg ranges do not overlap"):
        intersect_domains([a, TrainingDomain((30.0, 40.0))])


def test_check_domain_uses_the_domain_and_the_spread(folder):
    ens = load_model(folder)
    inc, ori, pay = _poses(400, inc=(5.0, 25.0), pay=(0.0, 0.6))
    smax = ens.motor_angles_spread(inc, ori, pay).spread_max_rad
    # a limit that some poses of the domain exceed: the spread alone makes them out of domain
    limit = float(np.quantile(smax, 0.5))
    tight = EnsembleIK(ens.members, SpreadRule(limit, 0.5, 1.0, limit, limit, 10, "test poses"))
    k_hi, k_lo = int(np.argmax(smax)), int(np.argmin(smax))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert tight.check_domain(inc[k_lo], ori[k_lo], pay[k_lo]) is True
        assert ens.check_domain(inc, ori, pay) is True  # the folder's own limit: 2 x its q99
    with pytest.warns(OutOfDomainWarning, match=r"spread_max_rad=[0-9.e-]+ \(index 0\): the members "
                                                r"disagree more than the limit"):
        assert tight.check_domain(inc[k_hi], ori[k_hi], pay[k_hi]) is False
    msg = rf"spread_max_rad={smax[k_hi]:.6g} \(index 0\).*limit {limit:.6g} rad \(1 x the 0.5 quantile"
    with pytest.raises(InputError, match=msg):
        tight.check_domain(inc[k_hi], ori[k_hi], pay[k_hi], strict=True)
    # outside the training domain: named, with the spread too when it is also above the limit
    with pytest.raises(InputError, match=r"ensemble model: payload_kg=1.2 \(index 0\): outside the "
                                         r"training domain \[0.0, 0.6\] kg"):
        ens.check_domain(10.0, 0.0, 1.2, strict=True)
    with pytest.raises(InputError, match=r"inclination_deg=35.0 .* deg; spread_max_rad="):
        tight.check_domain(35.0, float(ori[k_hi]), 0.3, strict=True)
    # no rule: the training domain alone
    free = EnsembleIK(ens.members)
    assert free.check_domain(inc[k_hi], ori[k_hi], pay[k_hi]) is True


def test_spread_rule_validates_its_parameters(folder):
    ens = load_model(folder)
    for q in (0.0, 1.5):
        with pytest.raises(InputError, match="quantile"):
            spread_rule(ens, quantile=q)
    with pytest.raises(InputError, match="factor"):
        spread_rule(ens, factor=-1.0)
    with pytest.raises(InputError, match="no reference poses"):
        spread_rule(ens, np.array([]), np.array([]), np.array([]))


def test_loading_an_ensemble_imports_no_training_library(folder):
    code = (
        "import sys\n"
        "from neckid.ik import load_model\n"
        f"ik = load_model({str(folder)!r})\n"
        "p = ik.motor_angles_spread([10.0, 20.0], [0.0, 90.0], [0.1, 0.5])\n"
        "ik.check_domain(10.0, 0.0, 0.1, strict=True)\n"
        "bad = sorted({'torch', 'sklearn', 'matplotlib'} & set(sys.modules))\n"
        "assert not bad, bad\n"
        "print(p.spread_max_rad.tolist())\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                          check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    here = load_model(folder).motor_angles_spread([10.0, 20.0], [0.0, 90.0], [0.1, 0.5])
    np.testing.assert_allclose(json.loads(proc.stdout), here.spread_max_rad, rtol=0, atol=1e-15)


def test_a_domain_past_the_workspace_edge_still_gives_a_rule(tmp_path, spring):
    # Measured training inclinations may pass the workspace's 40 deg by the IMU noise.
    srcs = member_folders(tmp_path, spring, seeds=(0, 1), inclination_deg=(0.0, 40.3))
    ens = load_model(write_ensemble_folder(tmp_path / "ens", srcs))
    assert ens.training_domain.inclination_deg == (0.0, 40.3)
    assert ens.spread.n_reference > 0 and ens.check_domain(40.0, 0.0, 0.1)


def test_writing_never_replaces_a_folder_there(tmp_path, spring):
    srcs = member_folders(tmp_path, spring, seeds=(0, 1))
    keep = tmp_path / "ens" / "members" / "1" / "notes.txt"
    keep.parent.mkdir(parents=True)
    keep.write_text("mine")
    with pytest.raises(ModelFolderError, match="members/1 exists already"):
        write_ensemble_folder(tmp_path / "ens", srcs)
    assert keep.read_text() == "mine"
    assert not (tmp_path / "ens" / "members" / "0").exists()  # nothing copied before the refusal
