"""The HumaSoft importer reproduces the steady states in data/humasoft/README.md."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from neckid.datasets.humasoft import import_humasoft, payload_from_name
from neckid.datasets.schema import Dataset
from neckid.errors import InputError
from neckid.ik import ConstantCurvatureIK
from neckid.necks import get_neck

DATA = Path(__file__).resolve().parents[2] / "data" / "humasoft"
OPEN_0 = DATA / "spring-open-loop" / "spring_test_0gr.csv"

# data/humasoft/README.md, "three-necks-step": inclination on the IMU, last 100 rows.
THREE_NECKS = {
    "spring": [16.3, 17.9, 19.0, 17.4, 20.4, 25.0],
    "soft25mm": [19.5, 19.6, 20.0, 21.0, 19.6, 20.3],
    "soft35mm": [17.7, 17.2, 17.5, 18.2, 19.3, 19.2],
}
PAYLOADS_G = [0, 200, 400, 600, 800, 1000]


def test_open_loop_steady_state_means_match_the_readme():
    d = import_humasoft([OPEN_0])  # default settling keeps the last 50 of 100 rows
    f = d.frame
    assert f.groupby("pose_id").size().eq(50).all()
    assert f.pose_id.nunique() == 70 and len(f) == 3500
    means = f.groupby("cmd_inclination_deg").inclination_deg.mean()
    assert means[15.0] == pytest.approx(13.9, abs=0.05)
    assert means[25.0] == pytest.approx(21.4, abs=0.05)
    err = (f.orientation_deg - f.cmd_orientation_deg + 180) % 360 - 180
    assert 2.0 < err.std() < 4.0  # "a spread of about 3 deg"


@pytest.mark.parametrize("neck", sorted(THREE_NECKS))
def test_three_necks_table(neck):
    files = [DATA / "three-necks-step" / f"test_{neck}_{g}gr.csv" for g in PAYLOADS_G]
    d = import_humasoft(files, keep_last=100)
    means = d.frame.groupby("payload_kg").inclination_deg.mean()
    np.testing.assert_allclose(means.to_numpy(), THREE_NECKS[neck], atol=0.06)
    assert sorted(means.index) == [g / 1000 for g in PAYLOADS_G]


def test_units_and_signs_against_the_group_columns_and_the_cc_model():
    raw = pd.read_csv(OPEN_0)
    f = import_humasoft([OPEN_0], settle_s=0.0).frame
    np.testing.assert_allclose(f.theta1_rad, np.radians(raw.encoder1))
    np.testing.assert_allclose(f.cmd_theta3_rad, np.radians(raw.target_motor3))
    # Same signs as neckid's CC model: equal up to a common-mode offset per pose.
    cc = ConstantCurvatureIK(get_neck("spring"))
    poses = f.groupby("pose_id").first()
    model = cc.motor_angles(poses.cmd_inclination_deg.to_numpy(), poses.cmd_orientation_deg.to_numpy())
    group = poses[["cmd_theta1_rad", "cmd_theta2_rad", "cmd_theta3_rad"]].to_numpy()
    diff = group - model
    assert np.abs(diff - diff.mean(axis=1, keepdims=True)).max() < np.radians(0.1)
    # ... and that offset is real: the group's motor zero is not neckid's rest length.
    assert np.degrees(np.abs(diff.mean(axis=1))).max() > 5.0


def test_grouped_split_and_save(tmp_path):
    d = import_humasoft(sorted((DATA / "spring-open-loop").glob("*.csv")), seed=4)
    f = d.frame
    assert not set(f.pose_id[f.split == "train"]) & set(f.pose_id[f.split == "val"])
    keys = lambda s: set(map(tuple, f.loc[f.split == s, ["cmd_inclination_deg", "cmd_orientation_deg", "payload_kg"]].to_numpy()))
    assert not keys("train") & keys("val")
    assert sorted(f.payload_kg.unique()) == [0.0, 1.0]
    back = Dataset.load(d.save(tmp_path / "hs"))
    assert back.manifest["sources"][0]["sha256"]


def test_closed_loop_files_have_restarting_clocks_and_no_motor_targets():
    d = import_humasoft([DATA / "spring-closed-loop" / "frontier_test_400gr.csv"])
    f = d.frame
    assert f.pose_id.nunique() == 3 and (np.diff(f.t_s) > 0).all()
    np.testing.assert_array_equal(f.cmd_theta1_rad, f.theta1_rad)
    assert "encoder" in d.manifest["sources"][0]["cmd_motor_angles"]


def test_payload_from_name_and_override(tmp_path):
    assert payload_from_name("x_000gr.csv") == 0.0
    assert payload_from_name("test_soft25mm_1000gr.csv") == 1.0
    assert payload_from_name("run.csv") is None
    raw = pd.read_csv(DATA / "three-necks-step" / "test_spring_0gr.csv")
    p = tmp_path / "run.csv"
    raw.to_csv(p, index=False)
    with pytest.raises(InputError, match="--payload"):
        import_humasoft([p])
    assert (import_humasoft([p], payload_kg=0.25).frame.payload_kg == 0.25).all()


def test_bad_files_are_clear_errors(tmp_path):
    with pytest.raises(InputError, match="line 1 .*missing columns time, .*no motors"):
        import_humasoft([DATA / "mocap-vs-imu" / "00-mocap-imu.csv"], payload_kg=0)
    raw = pd.read_csv(DATA / "three-necks-step" / "test_spring_0gr.csv").astype(object)
    raw.loc[5, "encoder2"] = "oops"
    p = tmp_path / "bad_0gr.csv"
    raw.to_csv(p, index=False)
    with pytest.raises(InputError, match="line 7, column encoder2: 'oops' is not a number"):
        import_humasoft([p])
    with pytest.raises(InputError, match="file not found"):
        import_humasoft([tmp_path / "none_0gr.csv"])
