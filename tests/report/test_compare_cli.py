"""``neckid compare`` and ``neckid grid`` end to end on tiny inputs."""

import json

import pandas as pd
import pytest

from neckid.cli.main import main
from neckid.datasets.generator import generate_dataset
from neckid.ik import ConstantCurvatureIK
from neckid.ik.calibrated import CalibratedAnalyticalIK
from neckid.necks import get_neck


@pytest.fixture(scope="module")
def ds_folder(tmp_path_factory):
    ds = generate_dataset(ConstantCurvatureIK(get_neck("thesis-soft")), "thesis-grid",
                          samples_per_pose=2, noise_pose_deg=0.3, seed=0)
    return ds, ds.save(tmp_path_factory.mktemp("ds") / "d")


def test_grid_then_compare(ds_folder, tmp_path, capsys):
    ds, folder = ds_folder
    cfg = tmp_path / "g.yaml"
    cfg.write_text("""
name: cli-tiny
engine: train
base: {name: b, model: {kind: mlp, family: constant, depth: 2, activation: tanh}, trainer: {epochs: 2}}
grid: {model.family: [constant, alternating], model.depth: [2], model.activation: [tanh, elu]}
cv: {strategy: split}
scoring: neg_mean_squared_error
runner: {n_jobs: 1}
""")
    assert main(["grid", "--config", str(cfg), "--data", str(folder), "--out", str(tmp_path / "run"),
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["n_configs"] == 4
    cal = CalibratedAnalyticalIK.fit_dataset(get_neck("thesis-soft"), ds).export(tmp_path / "cal")
    assert main(["compare", str(tmp_path / "run"), str(cal), "--data", str(folder),
                 "--out", str(tmp_path / "rep")]) == 0
    table = pd.read_csv(tmp_path / "rep" / "comparison.csv")
    assert {"mse", "r2", "rmse_deg", "train_time_s", "n_params"} <= set(table.columns)
    assert len(table) == 5
    pngs = sorted(p.name for p in (tmp_path / "rep").glob("*.png"))
    assert "motor_angles_over_grid.png" in pngs
    assert {"loss_constant_tanh.png", "loss_alternating_elu.png"} <= set(pngs)
    for p in (tmp_path / "rep").glob("*.png"):
        assert p.read_bytes()[:4] == b"\x89PNG"
    # the calibrated model on CC data (0.3 deg pose noise) fits closely
    row = table[table["name"] == "cal"].iloc[0]
    assert row["rmse_deg"] < 2.0


def test_bad_inputs_exit_2(tmp_path, capsys):
    assert main(["compare", str(tmp_path / "missing"), "--out", str(tmp_path / "o")]) == 2
    assert main(["grid", "--config", str(tmp_path / "none.yaml"), "--data", str(tmp_path),
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "error" in err
