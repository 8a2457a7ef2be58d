"""Real HumaSoft spring recordings: train on one payload's file, test on the other.

The figures measured when this test was written (motor-angle RMSE, deg, all
settled rows of the test file; seed 0; 2 cores):

    model                              0 g -> 1000 g   1000 g -> 0 g
    analytical-cc (nominal spring)         12.25           14.35
    calibrated                             11.93           11.10
    thesis-simple-mlp (Table 5.1)          31.87           31.97
    thesis-table-5-2 constant tanh          6.43            9.73
    thesis-table-5-2 constant elu           8.53            9.44
    thesis-table-5-4                       13.97           11.14
    neckid-hybrid                          12.24           10.12
    neckid-best                             7.47            8.88

The assertions hold the honest ordering with stated tolerances (training is
seeded but float sums differ across machines; seeds move the networks by about
1-2 deg).
"""

import pytest

from neckid.necks.presets import configs_dir
from neckid.report.realdata import real_data_comparison

DATA = configs_dir().parent / "data" / "humasoft" / "spring-open-loop"


@pytest.fixture(scope="module", params=[("0", "1000"), ("1000", "0")], ids=["0g->1000g", "1000g->0g"])
def table(request):
    a, b = request.param
    if not (DATA / f"spring_test_{a}gr.csv").is_file():
        pytest.skip("HumaSoft recordings not in this checkout")
    df = real_data_comparison(DATA / f"spring_test_{a}gr.csv", DATA / f"spring_test_{b}gr.csv",
                              configs_dir=configs_dir() / "train",
                              extra_configs=("neckid-best",))
    return df.set_index("model")["test_rmse_deg"], df.set_index("model")


def test_calibration_helps_across_payload(table):
    rmse, _ = table
    assert rmse["calibrated"] <= rmse["analytical-cc"] + 0.5


def test_neckid_best_beats_the_analytical_models_and_table_5_4(table):
    rmse, _ = table
    assert rmse["neckid-best"] < rmse["calibrated"] - 1.5
    assert rmse["neckid-best"] < rmse["thesis-table-5-4"] - 1.0
    assert rmse["neckid-best"] < 10.5


def test_thesis_simple_mlp_generalises_worst(table):
    rmse, _ = table
    others = rmse.drop("thesis-simple-mlp")
    assert rmse["thesis-simple-mlp"] > others.max() + 10.0


def test_within_file_networks_fit_better_than_across_payload(table):
    _, df = table
    # the payload's effect: every learned model is worse on the other payload than on its own val poses
    for name in ("thesis-table-5-4", "neckid-best"):
        assert df.loc[name, "test_rmse_deg"] > df.loc[name, "val_rmse_deg"]
