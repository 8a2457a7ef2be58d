"""``neckid train`` trains a hybrid config and ``neckid ik --model`` serves it."""

import json

import numpy as np

from neckid.ik import analytical_ik, load_model
from neckid.ik.checks import check_ik_contract
from neckid.necks import configs_dir, get_neck

from .conftest import assert_user_error

DATA = configs_dir().parent / "data" / "humasoft" / "spring-open-loop" / "spring_test_0gr.csv"


def test_train_hybrid_then_serve(neckid_cli, tmp_path):
    ds = tmp_path / "h0"
    assert neckid_cli("dataset", "import-humasoft", DATA, "--out", ds).rc == 0
    res = neckid_cli("train", "--config", configs_dir() / "train" / "neckid-hybrid.yaml",
                     "--data", ds, "--out", tmp_path / "run", "--neck", "spring", "--epochs", 40,
                     "--json")
    assert res.rc == 0, res.err
    summary = json.loads(res.out)
    assert summary["finished"] and summary["metrics"]["rmse_deg"] > 0
    model = tmp_path / "run" / "model"
    ik = load_model(model, geometry=get_neck("spring"))
    assert ik.model_kind == "hybrid-cc"
    check_ik_contract(ik)
    out = neckid_cli("ik", "--neck", "spring", "--model", model, "--inclination", 15,
                     "--orientation", 100, "--json").json()
    np.testing.assert_allclose(out["motor_angles_rad"], ik.motor_angles(15.0, 100.0), rtol=1e-12)
    # the hybrid corrects the analytical model; it is not the analytical model
    assert np.abs(np.subtract(out["motor_angles_rad"],
                              analytical_ik(get_neck("spring")).motor_angles(15.0, 100.0))).max() > 1e-3
    assert_user_error(neckid_cli("ik", "--neck", "teo", "--model", model, "--inclination", 15,
                                 "--orientation", 100), "spring")


def test_record_refuses_a_model_of_another_neck(neckid_cli, tmp_path):
    """A model folder made for the spring neck must not drive another neck."""
    ds = tmp_path / "h0"
    assert neckid_cli("dataset", "import-humasoft", DATA, "--out", ds).rc == 0
    cfg = configs_dir() / "train" / "thesis-simple-mlp.yaml"
    assert neckid_cli("train", "--config", cfg, "--data", ds, "--out", tmp_path / "run",
                      "--neck", "spring", "--epochs", 2).rc == 0
    res = neckid_cli("record", "--neck", "thesis-soft", "--trajectory", "quick", "--ik",
                     tmp_path / "run" / "model", "--out", tmp_path / "x.mcap", "--json")
    assert_user_error(res, "spring")
    assert not (tmp_path / "x.mcap").exists()
