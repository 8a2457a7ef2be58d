"""The demo, the thesis's study on the virtual neck, end to end on its quick budgets.

Every step runs: the collection grid through the CAN stack into an MCAP log, the
dataset from the log, training and export, and the evaluation of every model at
every payload, open loop and with the outer IMU loop (thesis Section 6.6,
Figure 6.26), through the same simulated drives.
"""

import itertools
import json
import re

import numpy as np
import pandas as pd
import pytest

from neckid.ik import analytical_ik, load_model
from neckid.ik.checks import check_ik_contract
from neckid.logs import read_log
from neckid.necks import get_neck
from neckid.pipeline.study import ANALYTICAL, LOOPS

LOOP_FILES = ("poses.csv", "trace.csv", "summary.json", "workspace.png", "time.png", "error-per-level.png")


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    from neckid.pipeline import DemoConfig, run_demo

    out = tmp_path_factory.mktemp("demo")
    return out, run_demo(DemoConfig(out=str(out), quick=True))


def _table_rows(report: str) -> list[list[str]]:
    """The comparison table's body rows of report.md, as cells."""
    rows = [ln for ln in report.splitlines() if ln.startswith("| ") and not ln.startswith("| model")]
    return [[c.strip() for c in ln.strip("|").split("|")] for ln in rows if not set(ln) <= set("|- ")]


def test_demo_writes_every_artifact(demo):
    out, _ = demo
    names = ["summary.json", "report.md", "comparison.png", "kinematics.png", "collect.mcap",
             "dataset/samples.parquet", "dataset/manifest.json", "train/loss.png", "train/model/config.json"]
    names += [f"evaluation/{loop.replace(' ', '-')}/{f}" for loop, _ in LOOPS for f in LOOP_FILES]
    names += ["evaluation/reach.csv"]
    for name in names:
        assert (out / name).is_file(), name
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["config"]["quick"] is True
    # the summary names the files where they are, not in the temporary folder it was written in
    assert on_disk["train"]["neckid-best"]["model"] == str(out / "train" / "model")


def test_report_holds_every_model_payload_loop_row(demo):
    out, s = demo
    models = [ANALYTICAL, *s["config"]["models"]]
    payloads = s["config"]["payloads_used_kg"]
    expected = {(m, f"{p:g}", loop) for m, p, (loop, _) in itertools.product(models, payloads, LOOPS)}
    rows = _table_rows((out / "report.md").read_text())
    assert len(rows) == len(expected) == len(s["comparison"])
    assert {(r[0], r[1], r[2]) for r in rows} == expected
    for r in rows:  # every cell is a number (or a count), none missing
        assert re.fullmatch(r"[\d.]+ / [\d.]+", r[3]) and re.fullmatch(r"[\d.]+ / [\d.]+", r[4]), r
        assert re.fullmatch(r"\d+/\d+", r[8]), r
        assert re.fullmatch(r"\d+/\d+", r[9]) and re.fullmatch(r"[\d.]+", r[10]), r
    # reach: one row per model x payload x pose of the outer loop; a target the loop
    # settled on is in reach without a search, and every model here settles on all
    reach = pd.read_csv(out / "evaluation" / "reach.csv")
    assert len(reach) == len(models) * len(payloads) * s["evaluation"]["trajectory"]["n_poses"]
    assert reach["in_reach"].all() and s["reach"]["out_of_reach"] == []
    assert (reach["searched"] == ~(reach["loop_error_deg"] <= s["reach"]["tolerance_deg"])).all()
    # each loop's poses.csv holds every model x payload x pose
    n = s["evaluation"]["trajectory"]["n_poses"]
    for loop, closed in LOOPS:
        poses = pd.read_csv(out / "evaluation" / loop.replace(" ", "-") / "poses.csv")
        assert len(poses) == len(models) * len(payloads) * n
        assert (poses["outer_loop"] == closed).all()
        assert set(poses["model"]) == set(models)


def test_collection_went_through_the_can_stack(demo):
    out, s = demo
    log = read_log(out / "collect.mcap")
    assert len(log.frame) == s["collect"]["samples"] == 24 * 100  # 3 x 8 poses, 2 s at 50 Hz
    assert "CanNeck" in json.dumps(log.metadata)
    assert s["collect"]["bus"]["sync_period_s"] == 0.02
    assert s["dataset"]["poses"] == 24
    assert s["dataset"]["train_poses"] + s["dataset"]["val_poses"] == 24
    assert 0 < s["dataset"]["samples"] < s["collect"]["samples"]
    assert max(k["max_roundtrip_error_deg"] for k in s["kinematics"].values()) < 1e-8
    # the evaluation targets are not poses of the collection grid
    grid = np.unique(log.frame["cmd_inclination_deg"])
    assert np.allclose(grid, [10.0, 20.0, 30.0])
    targets = np.asarray(s["evaluation"]["trajectory"]["inclination_deg"])
    assert np.abs(targets[:, None] - grid[None, :]).min() > 1e-6


def test_outer_loop_corrects_every_model_at_1_kg(demo):
    """The physical property of Figure 6.26: with the outer IMU loop every model's
    settled inclination error at 1 kg is below its open-loop one (or below 0.5 deg),
    and the analytical IK alone undershoots there (the loop has an error to remove)."""
    _, s = demo
    by = {(r["model"], r["payload_kg"], r["loop"]): r for r in s["comparison"]}
    for model in [ANALYTICAL, *s["config"]["models"]]:
        open_ = by[(model, 1.0, "open loop")]
        closed = by[(model, 1.0, "outer loop")]
        assert open_["poses_refused"] == closed["poses_refused"] == 0
        e_open, e_closed = open_["inclination_mean_abs_error_deg"], closed["inclination_mean_abs_error_deg"]
        assert e_closed < e_open or e_closed < 0.5, (model, e_open, e_closed)
        assert closed["poses_settled"] == closed["poses"]
    assert by[(ANALYTICAL, 1.0, "open loop")]["inclination_mean_abs_error_deg"] > 0.5


def test_pool_gives_the_numbers_of_one_process(demo):
    """A worker process evaluates exactly what this process does (same seed, same numbers)."""
    from neckid.control.outer_loop import load_outer_loop_config
    from neckid.hardware.config import load_hardware_config
    from neckid.pipeline.evaluate_closed_loop import evaluate_closed_loop
    from neckid.trajectories import Trajectory

    out, s = demo
    ev = s["evaluation"]["trajectory"]
    traj = Trajectory(name="again", poses=np.c_[ev["inclination_deg"], ev["orientation_deg"]],
                      payload_kg=0.0, dwell_s=2.0, sample_rate_hz=50)
    g = get_neck("thesis-soft")
    poses, _ = evaluate_closed_loop(g, {ANALYTICAL: analytical_ik(g)}, traj, payloads_kg=(1.0,), outer_loop=False,
                                    loop_config=load_outer_loop_config(s["evaluation"]["loop_config"]["file"]),
                                    hardware_config=load_hardware_config(s["collect"]["bus"]["config"]), seed=0)
    demo_poses = pd.read_csv(out / "evaluation" / "open-loop" / "poses.csv")
    row = demo_poses[(demo_poses["model"] == ANALYTICAL) & (demo_poses["payload_kg"] == 1.0)]
    assert np.allclose(row["reached_inclination_deg"], poses["reached_inclination_deg"], rtol=1e-12, atol=1e-12)
    assert np.allclose(row["settling_time_s"], poses["settling_time_s"], rtol=1e-12, atol=1e-12)


def test_deployed_model_folder_serves_the_neck(demo):
    out, _ = demo
    ik = load_model(out / "train" / "model", geometry=get_neck("thesis-soft"))
    check_ik_contract(ik)
    with pytest.raises(Exception, match="teo|geometry|neck"):
        load_model(out / "train" / "model", geometry=get_neck("teo"))
