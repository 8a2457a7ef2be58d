"""The sim-to-real transfer study on the real spring data, at a tiny budget.

Checked: the training payloads of the study (nearest one, two nearest, all); the
table has every (model, n_train_payloads) cell with finite errors; the fold twin
is calibrated on the training payloads only (its residual report has a row per
training payload and none for the held-out one); the candidates plug into
realdata_lopo.fit_candidate; the markdown and the PNG are written.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from neckid.errors import InputError
from neckid.report.transfer import (
    STUDY_MODELS,
    run_transfer_study,
    split_name,
    training_payloads,
    transfer_markdown,
    write_transfer,
)

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data" / "humasoft"
CONFIGS = ROOT / "configs" / "train"
TINY = {"poses_per_file": 2, "max_nfev": 1, "payloads_kg": (0.0, 0.4),
        "inclinations_deg": (12.0, 20.0), "orientations_deg": (0.0, 90.0, 180.0, 270.0)}


def test_training_payloads_nearest_one_two_and_all():
    levels = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    assert training_payloads(levels, 0.4) == {"1": (0.2,), "2": (0.2, 0.6),
                                              "all": (0.0, 0.2, 0.6, 0.8, 1.0)}
    # A tie goes to the lighter payload.
    assert training_payloads(levels, 0.2)["1"] == (0.0,)
    assert training_payloads(levels, 1.0)["2"] == (0.6, 0.8)
    with pytest.raises(InputError):
        training_payloads([0.4], 0.4)
    assert split_name("twin-only-payload-mlp-tilt") == ("twin-only", "payload-mlp-tilt")
    with pytest.raises(InputError):
        split_name("payload-mlp-tilt")


@pytest.fixture(scope="module")
def study():
    return run_transfer_study(DATA, CONFIGS, seeds=(0,), epochs=2, rows_per_pose=2, progress=False,
                              held_out_kg=(0.6,), twin_options=TINY, calibrate_all=False)


def test_study_has_every_cell(study):
    cells = set(zip(study["model"], study["n_train_payloads"]))
    assert cells == {(m, k) for m in STUDY_MODELS for k in ("1", "2", "all")}
    assert np.isfinite(study["rmse_deg"]).all() and (study["rmse_deg"] > 0).all()
    # More training payloads, more real rows; the held-out payload is never trained on.
    n = study.groupby("n_train_payloads")["n_train"].first()
    assert n["1"] < n["2"] < n["all"]
    assert not study["train_payloads_kg"].str.contains("0.6").any()
    assert (study["held_out_kg"] == 0.6).all()


def test_fold_twin_is_calibrated_on_the_training_payloads_only(study):
    cal = study.attrs["calibration"]
    for k, pays in (("1", [0.4]), ("2", [0.4, 0.8]), ("all", [0.0, 0.2, 0.4, 0.8, 1.0])):
        rows = cal[(cal["n_train_payloads"] == k) & (cal["scope"] == "payload")]
        assert rows["payload_kg"].tolist() == pays
        assert (rows["poses"] > 0).all() and np.isfinite(rows["rms_deg"]).all()


def test_report_files(study, tmp_path):
    text = transfer_markdown(study)
    for m in STUDY_MODELS:
        assert f"| {m} |" in text
    assert "Gain of pretraining" in text
    paths = write_transfer(tmp_path, study)
    assert paths["transfer_png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    back = pd.read_csv(paths["transfer_csv"])
    assert len(back) == len(study)
    assert len(pd.read_csv(paths["transfer_calibration"])) == len(study.attrs["calibration"])


def test_transfer_candidates_plug_into_lopo(monkeypatch):
    import neckid.report.transfer as tr
    from neckid.report.realdata_lopo import Fold, fit_candidate, fold_dataset, load_spring_data

    ds, g = load_spring_data(DATA, rows_per_pose=2)
    pay = np.round(ds.frame["payload_kg"].to_numpy(), 6)
    fold = Fold(0.6, "interpolation", np.flatnonzero(np.isin(pay, [0.4, 0.8])),
                np.flatnonzero(pay == 0.6))
    train_ds = fold_dataset(ds, fold, 0)
    # The tiny twin of this fold, as the default grid takes minutes.
    tiny = tr.fold_twin(train_ds.frame, g, **TINY)
    monkeypatch.setattr(tr, "fold_twin", lambda frame, geometry, **kw: tiny)
    ik = fit_candidate("transfer-payload-mlp-tilt", train_ds, g, seed=0, configs_dir=CONFIGS,
                       epochs=2)
    ik0 = fit_candidate("twin-only-payload-mlp-tilt", train_ds, g, seed=0, configs_dir=CONFIGS,
                        epochs=2)
    assert ik.payload_aware and ik0.payload_aware
    th, th0 = (np.asarray(m.motor_angles(15.0, 45.0, 0.6)).reshape(-1, 3) for m in (ik, ik0))
    assert np.isfinite(th).all()
    assert not np.allclose(th, th0)   # fine-tuning changed the pretrained net


def test_cli_transfer_flag_writes_the_study_into_out(tmp_path, monkeypatch, capsys):
    import functools

    import neckid.report.transfer as tr
    from neckid.cli.main import main

    # The CLI's study at the tiny budget: one held-out payload, the nearest payload only.
    monkeypatch.setattr(tr, "run_transfer_study", functools.partial(
        tr.run_transfer_study, held_out_kg=(0.6,), n_train=("1",), twin_options=TINY,
        calibrate_all=False))
    out = tmp_path / "o"
    rc = main(["evaluate-real", "--out", str(out), "--data-dir", str(DATA), "--configs", str(CONFIGS),
               "--models", "analytical-cc", "--no-consistency", "--seeds", "0", "--epochs", "2",
               "--rows-per-pose", "2", "--transfer"])
    assert rc == 0
    for name in ("transfer.csv", "transfer.md", "transfer.png", "transfer_calibration.csv",
                 "lopo.csv"):
        assert (out / name).is_file(), name
    df = pd.read_csv(out / "transfer.csv")
    assert sorted(df["model"]) == sorted(STUDY_MODELS)
    printed = capsys.readouterr().out
    assert "Sim-to-real transfer" in printed and "transfer.md" in printed
    # A transfer candidate of a config that does not exist is refused in one line.
    assert main(["evaluate-real", "--out", str(tmp_path / "p"), "--data-dir", str(DATA),
                 "--configs", str(CONFIGS), "--models", "transfer-nope"]) == 2
    assert "transfer-nope" in capsys.readouterr().err
