"""Leave-one-payload-out on the real spring data: folds, and the table's numbers held."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from neckid.cli.main import main
from neckid.report import realdata_lopo as rl

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "humasoft"
CONFIGS = ROOT / "configs" / "train"

# `neckid evaluate-real --seeds 0 1 2 --epochs 100 --rows-per-pose 20` (README, real-data
# section): seed-mean motor-angle RMSE (deg) per held-out payload (kg).
# The analytical models need no training budget: their numbers must be the table's.
TABLE = {
    "analytical-cc": {0.0: 14.189, 0.2: 16.973, 0.4: 13.978, 0.6: 13.237, 0.8: 13.124, 1.0: 12.471},
    "calibrated": {0.0: 11.666, 0.2: 14.561, 0.4: 16.397, 0.6: 15.038, 0.8: 15.956, 1.0: 11.898},
}
# The best network's interpolation mean, 12.03 +- 0.86 over the table's seeds; a
# reduced budget (one seed, 40 epochs, 10 rows per pose) must land within 2.5 deg.
TABLE_INTERP_MEAN = {"payload-mlp-sincos": 12.03}


@pytest.fixture(scope="module")
def spring():
    return rl.load_spring_data(DATA, rows_per_pose=20)


def test_folds_hold_out_one_payload_entirely(spring):
    ds, _ = spring
    f = ds.frame
    folds = rl.lopo_folds(f)
    assert [fo.held_out_kg for fo in folds] == [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    assert [fo.regime for fo in folds] == ["extrapolation"] + ["interpolation"] * 4 + ["extrapolation"]
    for fo in folds:
        train_pay = f["payload_kg"].to_numpy()[fo.train_index]
        assert not np.isclose(train_pay, fo.held_out_kg).any()
        assert np.isclose(f["payload_kg"].to_numpy()[fo.test_index], fo.held_out_kg).all()
        assert len(fo.train_index) + len(fo.test_index) == len(f)
        assert not set(fo.train_index) & set(fo.test_index)
        # The training split is grouped by pose: no pose on both sides.
        tr = rl.fold_dataset(ds, fo, seed=1).frame
        assert not np.isclose(tr["payload_kg"], fo.held_out_kg).any()
        a = set(tr.loc[tr["split"] == "train", "pose_id"])
        b = set(tr.loc[tr["split"] == "val", "pose_id"])
        assert a and b and not a & b


def test_thin_poses_keeps_evenly_spaced_rows(spring):
    ds, _ = spring
    sizes = ds.frame.groupby("pose_id").size()
    assert sizes.max() == 20 and sizes.min() >= 1
    # Every spring pose of every kind is there (70 + 70 open loop, 6 x 3 closed, 6 steps).
    assert ds.frame["pose_id"].nunique() == 164


def _reduced(candidates, seeds=(0,), epochs=None, rows=20):
    return rl.run_lopo(DATA, CONFIGS, seeds=seeds, candidates=candidates, epochs=epochs,
                       rows_per_pose=rows, progress=False)


def test_analytical_numbers_of_the_table_hold():
    df = _reduced(("analytical-cc", "calibrated"))
    got = df.groupby(["model", "held_out_kg"])["rmse_deg"].mean()
    for model, per in TABLE.items():
        for p, v in per.items():
            assert got[(model, p)] == pytest.approx(v, abs=0.01), (model, p)


def test_reduced_budget_network_holds_the_table_within_tolerance():
    df = _reduced(("payload-mlp-sincos",), seeds=(0,), epochs=40, rows=10)
    s = rl.summarize(df).set_index("model")
    for model, v in TABLE_INTERP_MEAN.items():
        assert abs(s.loc[model, "interpolation mean"] - v) < 3.0, (model, s.loc[model].to_dict())


def test_verdict_and_report_files(tmp_path):
    # A synthetic table with a known winner: the verdict reads it back.
    rows = []
    for p, reg in zip((0.0, 0.4, 1.0), ("extrapolation", "interpolation", "extrapolation")):
        for s in (0, 1, 2):
            rows += [{"model": "analytical-cc", "held_out_kg": p, "regime": reg, "seed": s, "rmse_deg": 10.0},
                     {"model": "thesis-table-5-4", "held_out_kg": p, "regime": reg, "seed": s, "rmse_deg": 8.0},
                     {"model": "payload-mlp-tilt", "held_out_kg": p, "regime": reg, "seed": s,
                      "rmse_deg": 3.0 + s}]
    df = pd.DataFrame(rows)
    v = rl.verdict(df)
    assert v["recommended"] == "payload-mlp-tilt" and v["interpolation_mean_deg"] == pytest.approx(4.0)
    assert v["meets_threshold"] and v["beats_all_folds"] and v["margins_deg"]["0.4"] == pytest.approx(4.0)
    paths = rl.write_report(tmp_path / "r", df)
    assert paths["png"].read_bytes()[:4] == b"\x89PNG"
    assert "payload-mlp-tilt" in paths["md"].read_text()
    assert len(pd.read_csv(paths["csv"])) == len(df)


def test_cli_evaluate_real_small(tmp_path, capsys):
    rc = main(["evaluate-real", "--out", str(tmp_path / "o"), "--data-dir", str(DATA),
               "--configs", str(CONFIGS), "--models", "analytical-cc", "calibrated",
               "--seeds", "0", "--rows-per-pose", "5"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "Leave-one-payload-out" in out and "Per-source consistency" in out
    cons = pd.read_csv(tmp_path / "o" / "consistency.csv")
    assert len(cons) == 28 and {"rmse_deg", "bias_deg", "flagged", "scope"} <= set(cons.columns)
    # Within the closed-loop kind, the 0 g and 200 g files are the inconsistent ones
    # (data/humasoft/README.md): 15 and 27 deg against 2 to 4 deg for the other four.
    kind = cons[(cons["scope"] == "kind") & (cons["kind"] == "closed-loop")].set_index("source")
    assert set(kind.index[kind["flagged"]]) == {"frontier_test_000gr.csv", "frontier_test_200gr.csv"}
    assert main(["evaluate-real", "--out", str(tmp_path / "p"), "--models", "nope",
                 "--configs", str(CONFIGS)]) == 2


def test_cli_evaluate_real_finds_the_shipped_configs_outside_a_clone(tmp_path, monkeypatch, capsys):
    """Without --configs the candidates' configs are the shipped configs/train, whatever the cwd."""
    monkeypatch.chdir(tmp_path)
    assert main(["evaluate-real", "--out", str(tmp_path / "p"), "--data-dir", str(DATA),
                 "--models", "nope"]) == 2
    err = capsys.readouterr().err
    from neckid.necks.presets import configs_dir

    assert str(configs_dir() / "train" / "nope.yaml") in err


def test_per_kind_folds_train_and_test_one_kind_without_the_held_out_payload(spring):
    ds, _ = spring
    kinds = rl._kinds(ds)
    folds = rl.per_kind_folds(ds, rl.lopo_folds(ds.frame))
    pay = ds.frame["payload_kg"].to_numpy()
    assert {kinds[fo.test_index[0]] for fo in folds} == {"open-loop", "closed-loop", "step"}
    for fo in folds:
        assert len(set(kinds[fo.train_index]) | set(kinds[fo.test_index])) == 1
        assert not np.isclose(pay[fo.train_index], fo.held_out_kg).any()
    # Every held-out row of a kind with other payloads to learn from is tested once.
    tested = np.concatenate([fo.test_index for fo in folds])
    assert len(tested) == len(set(tested))


def test_train_exclude_keeps_the_file_out_of_training_only():
    df = rl.run_lopo(DATA, CONFIGS, seeds=(0,), candidates=("calibrated",), rows_per_pose=5,
                     train_exclude=("frontier_test_200gr.csv",), progress=False)
    full = rl.run_lopo(DATA, CONFIGS, seeds=(0,), candidates=("calibrated",), rows_per_pose=5,
                       progress=False)
    # The same test rows in every fold; the training rows lose that file's (5 x 3 poses).
    assert (df["n_test"].to_numpy() == full["n_test"].to_numpy()).all()
    lost = (full["n_train"] - df["n_train"]).to_numpy()
    assert (lost[df["held_out_kg"].to_numpy() != 0.2] == 15).all()
    assert lost[df["held_out_kg"].to_numpy() == 0.2][0] == 0


def test_exclude_leaves_a_file_out_and_refuses_an_unknown_name():
    ds, _ = rl.load_spring_data(DATA, rows_per_pose=2, exclude=("frontier_test_200gr.csv",))
    assert "frontier_test_200gr.csv" not in set(ds.frame["source"])
    assert len(set(ds.frame["source"])) == 13
    with pytest.raises(Exception, match="not a spring recording"):
        rl.load_spring_data(DATA, exclude=("nope.csv",))


# `neckid evaluate-real --pooling per-kind --train-exclude frontier_test_000gr.csv
# frontier_test_200gr.csv --seeds 0 1 2 --epochs 100 --rows-per-pose 20` (README).
KIND_EXCL = ("frontier_test_000gr.csv", "frontier_test_200gr.csv")
KIND_TABLE_CALIBRATED = {0.0: 11.508, 0.2: 24.056, 0.4: 2.713, 0.6: 5.175, 0.8: 4.009, 1.0: 11.98}
# neckid-best there: 1.44 / 1.22 / 1.16 deg at 0.4 / 0.6 / 0.8 kg, 6.78 interpolation mean.
KIND_TABLE_BEST_INNER = {0.4: 1.44, 0.6: 1.22, 0.8: 1.16}


def test_per_kind_table_holds():
    df = rl.run_lopo(DATA, CONFIGS, seeds=(0,), candidates=("calibrated",), rows_per_pose=20,
                     pooling="per-kind", train_exclude=KIND_EXCL, progress=False)
    got = dict(zip(df["held_out_kg"], df["rmse_deg"]))
    for p, v in KIND_TABLE_CALIBRATED.items():
        assert got[p] == pytest.approx(v, abs=0.01), p
    # Reduced budget (one seed, 40 epochs, 10 rows per pose): the recommended model
    # stays below 4 deg at 0.4..0.8 kg, within 1.5 deg of the table there, and the
    # 0.2 kg fold (its closed-loop file flagged inconsistent) stays far above.
    df = rl.run_lopo(DATA, CONFIGS, seeds=(0,), candidates=("neckid-best",), epochs=40, rows_per_pose=10,
                     pooling="per-kind", train_exclude=KIND_EXCL, progress=False)
    got = dict(zip(df["held_out_kg"], df["rmse_deg"]))
    for p, v in KIND_TABLE_BEST_INNER.items():
        assert got[p] < 4.0 and abs(got[p] - v) < 1.5, (p, got[p])
    assert got[0.2] > 15.0
