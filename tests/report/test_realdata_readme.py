"""The README's real-data section: its one command, its evidence and its numbers held.

`neckid evaluate-real --preset readme --out reports/realdata` writes every table of the
section; here it runs at a small budget (one seed, 10 epochs, three candidates) and
its numbers are held against the same budget's run when this test was written.
"""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from neckid.cli.main import main
from neckid.ik.calibrated import CalibrationParams, calibrated_motor_angles
from neckid.necks import get_neck
from neckid.report import realdata_lopo as rl

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "humasoft"
CONFIGS = ROOT / "configs" / "train"


def test_calibrated_forward_inverts_the_calibrated_model():
    # Any fitted geometry, orientation offset and motor offsets: forward(inverse(pose)) = pose.
    p = CalibrationParams(0.13, 0.045, 0.012, 0.3, (0.05, -0.02, 0.11),
                          get_neck("spring").cable_angles_rad)
    rng = np.random.default_rng(3)
    a, b = rng.uniform(0.02, 0.7, 200), rng.uniform(0.0, 2 * np.pi, 200)
    inc, ori = rl.calibrated_forward_deg(p, calibrated_motor_angles(a, b, p))
    assert np.allclose(inc, np.rad2deg(a), atol=1e-9)
    assert np.allclose((ori - np.rad2deg(b) + 180.0) % 360.0 - 180.0, 0.0, atol=1e-9)
    # A common-mode winding moves no cable relative to the others: the same pose.
    inc2, ori2 = rl.calibrated_forward_deg(p, calibrated_motor_angles(a, b, p) + 0.2)
    assert np.allclose(inc2, inc) and np.allclose(ori2, ori)


def test_the_two_disagreeing_closed_loop_sessions_are_a_gain_not_a_zero():
    ev = rl.closed_loop_evidence(DATA).set_index("source")
    bad, good = ev.loc[list(rl.FLAGGED)], ev.drop(index=list(rl.FLAGGED))
    # Every run starts at rest with the encoders at zero: no encoder zero to correct.
    assert (ev["rest_encoder_max_deg"] < 2.0).all()
    # The unit fits alike (within 0.3 %, to 0.02 deg of the files' own FK column; degrees
    # or plain radians would miss it by 11 and 3.8 deg at least): not a unit.
    assert (abs(ev["fk_scale"] / 42.78 - 1.0) < 0.003).all() and (ev["fk_rms_deg"] < 0.025).all()
    assert (ev["fk_rms_if_deg"] > 10.9).all() and (ev["fk_rms_if_rad"] > 3.8).all()
    # The other four agree with each other to ~1 deg and a gain of 1 +- 4 %.
    assert (good["rmse_deg"] < 2.0).all() and (abs(good["gain"] - 1.0) < 0.04).all()
    # The flagged two: 1.3 and 1.6 times the motor angles; the best per-motor offset
    # leaves 9 and 15 deg, more than the one-parameter gain leaves.
    assert bad["gain"].round(2).tolist() == [1.32, 1.59]
    assert (bad["offset_rmse_deg"] > 8.0).all() and (bad["gain_rmse_deg"] < bad["offset_rmse_deg"]).all()
    assert (bad["rmse_deg"] > 10 * good["rmse_deg"].max()).all()


def test_import_table_counts_every_row_of_the_files():
    t = rl.import_table(DATA)
    total = t.iloc[-1]
    # Independent count: the data lines of the 26 motor recordings.
    files = (list((DATA / "spring-open-loop").glob("*.csv")) + list((DATA / "spring-closed-loop").glob("*.csv"))
             + list((DATA / "three-necks-step").glob("test_*.csv")))
    lines = sum(len(f.read_text().strip().splitlines()) - 1 for f in files)
    assert len(files) == 26 and total["rows"] == lines == 23936
    assert total["kept"] + total["dropped (settling)"] + total["dropped (out of range)"] == lines
    assert total["dropped (out of range)"] == 0
    assert set(t["kind"][:-1]) == {"open-loop", "closed-loop", "step"}


# `neckid evaluate-real --preset readme --seeds 0 --epochs 10 --rows-per-pose 20
# --models analytical-cc calibrated neckid-best`: per held-out payload (kg), motor-angle
# RMSE (deg). The analytical models need no training budget: the README's numbers.
SMALL = {
    "lopo": {
        "analytical-cc": {0: 14.344, 0.2: 11.281, 0.4: 13.978, 0.6: 13.237, 0.8: 13.124, 1: 12.471},
        "calibrated": {0: 11.296, 0.2: 8.488, 0.4: 2.713, 0.6: 5.175, 0.8: 4.009, 1: 11.980},
        "neckid-best": {0: 15.998, 0.2: 0.906, 0.4: 7.019, 0.6: 7.053, 0.8: 6.837, 1: 18.800},
    },
    "lopo-scored": {
        "analytical-cc": {0: 14.189, 0.2: 16.973, 0.4: 13.978, 0.6: 13.237, 0.8: 13.124, 1: 12.471},
        "calibrated": {0: 11.508, 0.2: 24.056, 0.4: 2.713, 0.6: 5.175, 0.8: 4.009, 1: 11.980},
        "neckid-best": {0: 16.105, 0.2: 24.303, 0.4: 7.019, 0.6: 7.053, 0.8: 6.837, 1: 18.800},
    },
}
# A network's numbers move with float sums across machines (seeded training): 0.5 deg.
TOL = {"analytical-cc": 0.01, "calibrated": 0.01, "neckid-best": 0.5}


def test_readme_preset_writes_every_table_and_holds_its_numbers(tmp_path, capsys):
    out = tmp_path / "realdata"
    rc = main(["evaluate-real", "--preset", "readme", "--out", str(out), "--data-dir", str(DATA),
               "--configs", str(CONFIGS), "--seeds", "0", "--epochs", "10", "--rows-per-pose", "20",
               "--models", "analytical-cc", "calibrated", "neckid-best"])
    assert rc == 0
    text = capsys.readouterr().out
    for part in ("Import report", "Closed-loop sessions", "Per-source consistency",
                 "left out (training and scoring)", "scored but never trained on", "Pose error"):
        assert part in text, part
    for name in ("lopo.csv", "lopo-scored.csv", "lopo.png", "evidence.csv", "imports.csv",
                 "consistency.csv", "verdict.json", "readme.md"):
        assert (out / name).is_file(), name
    for table, per_model in SMALL.items():
        df = pd.read_csv(out / f"{table}.csv")
        got = df.groupby(["model", "held_out_kg"])["rmse_deg"].mean()
        for model, per in per_model.items():
            for p, v in per.items():
                assert got[(model, p)] == pytest.approx(v, abs=TOL[model]), (table, model, p)
    main_df, scored = pd.read_csv(out / "lopo.csv"), pd.read_csv(out / "lopo-scored.csv")
    # Left out: the flagged files are in no fold's test rows; scored: their rows (three
    # poses each) are tested too, by a closed-loop model of the other four closed-loop
    # files (three poses each), which the main table then has no reason to train.
    def diff(col):
        return scored.groupby("held_out_kg")[col].first() - main_df.groupby("held_out_kg")[col].first()

    for col, n in (("n_test", 3 * 20), ("n_train", 4 * 3 * 20)):
        d = diff(col)
        assert d[0.0] == d[0.2] == n and (d.drop([0.0, 0.2]) == 0).all(), col
    # The pose the predictions give: never better than zero, a perfect prediction has the floor.
    assert (main_df["pose_tilt_rmse_deg"] >= 0).all() and (main_df["pose_tilt_floor_deg"] > 0).all()
    # The preset fixes the treatment: a flag that changes it is refused.
    assert main(["evaluate-real", "--preset", "readme", "--out", str(tmp_path / "x"),
                 "--pooling", "all"]) == 2


def test_folds_without_a_flagged_file_are_the_same_runs_in_both_treatments():
    # readme_report reuses the left-out table's folds that test no flagged file for the
    # scored table: the training rows, their pose-grouped split and so the trained
    # network must be the same under both treatments.
    kw = {"seeds": (1,), "candidates": ("calibrated", "neckid-best"), "epochs": 5, "rows_per_pose": 5,
          "pooling": "per-kind", "held_out": (0.4,), "progress": False}
    a = rl.run_lopo(DATA, CONFIGS, exclude=rl.FLAGGED, **kw)
    b = rl.run_lopo(DATA, CONFIGS, train_exclude=rl.FLAGGED, **kw)
    assert list(a["held_out_kg"]) == [0.4, 0.4]
    cols = ["rmse_deg", "n_test", "n_train", "pose_tilt_rmse_deg", "same_command_rmse_deg"]
    assert np.allclose(a[cols].to_numpy(float), b[cols].to_numpy(float), rtol=0, atol=1e-12)
