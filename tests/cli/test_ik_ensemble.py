"""``neckid train --seeds`` writes a seed ensemble; ``neckid ik`` serves it with its spread."""

from __future__ import annotations

import csv
import json

import numpy as np
import pandas as pd
import pytest
import yaml

from neckid.ik import EnsembleIK, load_model
from neckid.ik.folder import read_model_folder
from neckid.models.config_train import load_train_config

from .conftest import assert_user_error
from .inproc import run_cli

pytest.importorskip("torch")

#: Spring neck, inclinations 5..25 deg, payloads 0..0.6 kg (the analytical spring model).
GRID = {"kind": "grid", "inclination_deg": [5, 10, 15, 20, 25],
        "orientation_deg": {"start": 0, "stop": 330, "step": 30}, "dwell_s": 0.1,
        "sample_rate_hz": 10, "payload_schedule_kg": {"start": 0.0, "stop": 0.6, "step": 0.3}}
#: A limit at the median spread of the training poses: half of them exceed it, so a pose
#: inside the training domain can be refused for its spread alone.
CONFIG = {"name": "ens-cli", "model": {"hidden": [8, 8], "activation": "tanh",
                                       "orientation_encoding": "tilt",
                                       "inputs": ["inclination_deg", "orientation_deg", "payload_kg"]},
          "trainer": {"epochs": 30, "batch_size": "full", "learning_rate": 0.03},
          "ensemble": {"spread_quantile": 0.5, "spread_factor": 1.0}}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from neckid.datasets.generator import generate_dataset
    from neckid.ik import analytical_ik
    from neckid.necks import get_neck
    from neckid.trajectories.loader import trajectory_from_dict

    tmp = tmp_path_factory.mktemp("ens-cli")
    ds = generate_dataset(analytical_ik(get_neck("spring")), trajectory_from_dict(GRID),
                          samples_per_pose=1, seed=0)
    ds.save(tmp / "data")
    (tmp / "cfg.yaml").write_text(yaml.safe_dump(CONFIG))
    res = run_cli("train", "--config", tmp / "cfg.yaml", "--data", tmp / "data", "--out", tmp / "run",
                  "--seeds", "0,1,2", "--no-progress", "--json")
    assert res.rc == 0, res
    return tmp / "run", res.json()


def _ik(*args):
    return run_cli("ik", "--neck", "spring", *args)


def test_train_seeds_writes_an_ensemble_run(run):
    folder, summary = run
    assert summary["seeds"] == [0, 1, 2] and summary["finished"]
    assert summary["metrics"]["n_members"] == 3 and len(summary["members"]) == 3
    mf = read_model_folder(folder / "model")
    assert mf.model_kind == "ensemble" and [m["seed"] for m in mf.config["members"]] == [0, 1, 2]
    hist = pd.read_csv(folder / "history.csv")
    assert list(hist.columns[:2]) == ["seed", "epoch"]
    assert hist.groupby("seed")["epoch"].max().to_dict() == {0: 30, 1: 30, 2: 30}
    assert (folder / "loss.png").stat().st_size > 0 and not (folder / "checkpoint").exists()
    cfg = load_train_config(folder / "config.yaml")  # the run repeats from its config alone
    assert cfg.ensemble.seeds == (0, 1, 2) and cfg.ensemble.spread_quantile == 0.5
    marker = json.loads((folder / ".neckid-output").read_text())
    assert "model/members/2/config.json" in marker["files"]


def test_train_refuses_bad_seeds_and_resume(run, tmp_path):
    folder, _ = run
    src = folder.parent
    for seeds, what in (("3", "at least 2 seeds"), ("1,1", "distinct")):
        res = run_cli("train", "--config", src / "cfg.yaml", "--data", src / "data", "--out",
                      tmp_path / "x", "--seeds", seeds)
        assert_user_error(res, "ensemble.seeds", what)
    res = run_cli("train", "--config", src / "cfg.yaml", "--data", src / "data", "--out",
                  tmp_path / "x", "--seeds", "1,a")
    assert_user_error(res, "--seeds='1,a': wrong type, expected a comma-separated list of integers")
    assert not (tmp_path / "x").exists()
    res = run_cli("train", "--config", src / "cfg.yaml", "--data", src / "data", "--out", folder,
                  "--seeds", "0,1,2", "--resume")
    assert_user_error(res, "--resume", "ensemble")
    assert read_model_folder(folder / "model").model_kind == "ensemble"  # left as it was


def test_ik_json_carries_the_spread(run):
    folder, _ = run
    ens = load_model(folder / "model")
    assert isinstance(ens, EnsembleIK)
    res = _ik("--model", folder / "model", "--inclination", 15, "--orientation", 40,
              "--payload", 0.3, "--json")
    assert res.rc == 0, res
    out = res.json()
    pred = ens.motor_angles_spread(15.0, 40.0, 0.3)
    np.testing.assert_allclose(out["motor_angles_rad"], pred.motor_angles_rad, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["motor_angles_rad"], ens.motor_angles(15.0, 40.0, 0.3), atol=1e-12)
    np.testing.assert_allclose(out["spread_rad"], pred.spread_rad, rtol=0, atol=1e-15)
    assert out["spread_max_rad"] == pytest.approx(max(out["spread_rad"]), rel=0, abs=0)
    assert out["spread_limit_rad"] == ens.spread.threshold_rad and out["n_members"] == 3
    assert out["model"] == ens.model_id
    # the plain output shows it too
    plain = _ik("--model", folder / "model", "--inclination", 15, "--orientation", 40, "--payload", 0.3)
    assert plain.rc == 0 and "spread_rad" in plain.out
    assert f"{out['spread_max_rad']:10.6f}" in plain.out.splitlines()[-1]


def test_ik_batch_json_carries_a_spread_per_pose(run, tmp_path):
    folder, _ = run
    poses = tmp_path / "poses.csv"
    with poses.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["inclination_deg", "orientation_deg", "payload_kg"])
        w.writerows([[10, 0, 0.0], [20, 200, 0.3], [12.5, 359, 0.6]])
    res = _ik("--model", folder / "model", "--poses", poses, "--json")
    assert res.rc == 0, res
    out = res.json()
    assert np.shape(out["spread_rad"]) == (3, 3) and np.shape(out["spread_max_rad"]) == (3,)
    pred = load_model(folder / "model").motor_angles_spread([10, 20, 12.5], [0, 200, 359], [0, 0.3, 0.6])
    np.testing.assert_allclose(out["spread_max_rad"], pred.spread_max_rad, rtol=0, atol=1e-15)


def _high_spread_pose(ens):
    """The pose of a grid inside the training domain whose members disagree most."""
    I, O, P = np.meshgrid(np.linspace(5, 25, 9), np.arange(0, 360, 15.0), [0.0, 0.3, 0.6], indexing="ij")
    inc, ori, pay = I.ravel(), O.ravel(), P.ravel()
    smax = ens.motor_angles_spread(inc, ori, pay).spread_max_rad
    k = int(np.argmax(smax))
    assert smax[k] > ens.spread.threshold_rad  # the limit is the median: the worst pose is above it
    return float(inc[k]), float(ori[k]), float(pay[k]), float(smax[k])


def test_strict_refuses_a_high_spread_pose(run):
    folder, _ = run
    ens = load_model(folder / "model")
    inc, ori, pay, smax = _high_spread_pose(ens)
    args = ("--model", folder / "model", "--inclination", inc, "--orientation", ori, "--payload", pay)
    res = _ik(*args, "--json", "--strict")
    assert_user_error(res, f"spread_max_rad={smax:.6g}", f"the limit {ens.spread.threshold_rad:.6g} rad",
                      "1 x the 0.5 quantile")
    assert "training domain" not in res.err  # the pose itself is inside the domain
    # without --strict: the prediction, and one warning line
    warn = _ik(*args, "--json")
    assert warn.rc == 0, warn
    lines = [ln for ln in warn.err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("neckid: warning: ensemble model: spread_max_rad=")
    assert warn.json()["spread_max_rad"] == pytest.approx(smax, rel=1e-12)


def test_strict_refuses_a_payload_outside_the_domain(run):
    folder, _ = run
    res = _ik("--model", folder / "model", "--inclination", 15, "--orientation", 40, "--payload", 1.2,
              "--strict")
    assert_user_error(res, "payload_kg=1.2", "outside the training domain [0.0, 0.6] kg")


def test_export_copies_the_ensemble_and_refuses_a_tampered_member(run, tmp_path):
    import shutil

    folder, _ = run
    res = run_cli("export", "--run", folder, "--out", tmp_path / "out", "--json")
    assert res.rc == 0, res
    back = load_model(tmp_path / "out")
    assert back.model_id == load_model(folder / "model").model_id and back.n_members == 3
    copy = tmp_path / "run"
    shutil.copytree(folder, copy)
    w = copy / "model" / "members" / "1" / "model.safetensors"
    data = bytearray(w.read_bytes())
    data[-2] ^= 0x01
    w.write_bytes(bytes(data))
    res = run_cli("export", "--run", copy, "--out", tmp_path / "out2")
    assert_user_error(res, "member 1 refused", "checksum mismatch")
    assert not (tmp_path / "out2").exists()
