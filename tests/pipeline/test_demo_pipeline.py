"""The demo pipeline end to end (quick budgets), through the CLI as a user runs it."""

import json

import numpy as np
import pytest

from neckid.ik import load_model
from neckid.ik.checks import check_ik_contract
from neckid.logs import read_log
from neckid.necks import get_neck


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    from neckid.pipeline import DemoConfig, run_demo

    out = tmp_path_factory.mktemp("demo")
    return out, run_demo(DemoConfig(out=str(out), quick=True, eval_poses=8))


def test_demo_writes_every_artifact(demo):
    out, summary = demo
    for name in ("summary.json", "report.md", "kinematics.png", "evaluation.png", "collect.mcap",
                 "dataset/samples.parquet", "dataset/manifest.json", "train/loss.png",
                 "train/model/config.json", "evaluation/learned.mcap", "evaluation/analytical-poses.csv"):
        assert (out / name).is_file(), name
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["config"]["quick"] is True


def test_demo_steps_are_consistent(demo):
    out, s = demo
    # collection: every commanded sample was recorded and read back
    log = read_log(out / "collect.mcap")
    assert len(log.frame) == s["collect"]["samples"] == 48 * 100
    # the dataset keeps the settled samples of every pose, split by whole poses
    assert s["dataset"]["poses"] == 48
    assert s["dataset"]["train_poses"] + s["dataset"]["val_poses"] == 48
    assert 0 < s["dataset"]["samples"] < s["collect"]["samples"]
    # kinematics round trip
    assert max(k["max_roundtrip_error_deg"] for k in s["kinematics"].values()) < 1e-8
    for name in ("analytical", "learned"):
        e = s["evaluation"][name]
        assert e["poses"] + e["refused_poses"] == 8
        assert np.isfinite(e["inclination_rmse_deg"]) and e["inclination_rmse_deg"] < 10.0


def test_deployed_model_folder_serves_the_neck(demo):
    out, s = demo
    ik = load_model(out / "train" / "model", geometry=get_neck("thesis-soft"))
    check_ik_contract(ik)
    with pytest.raises(Exception, match="teo|geometry|neck"):
        load_model(out / "train" / "model", geometry=get_neck("teo"))
