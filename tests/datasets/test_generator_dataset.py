"""The analytical-model generator writes the dataset schema from any IK model."""

import numpy as np
import pytest

from neckid.datasets.generator import generate_dataset
from neckid.datasets.schema import CMD_MOTOR_COLUMNS, MOTOR_COLUMNS, Dataset
from neckid.errors import InputError
from neckid.ik import analytical_ik
from neckid.necks import get_neck
from neckid.trajectories import load_trajectory


@pytest.fixture(scope="module")
def ik():
    return analytical_ik(get_neck("thesis-soft"))


def test_thesis_grid_counts_and_the_model_map(ik):
    d = generate_dataset(ik, "thesis-grid")
    c = d.counts()
    assert c["samples"] == 25_200 and c["poses"] == 252
    assert d.frame.groupby("pose_id").size().eq(100).all()
    # Without noise every sample is the model's own map.
    f = d.frame
    expected = ik.motor_angles(f["inclination_deg"].to_numpy(), f["orientation_deg"].to_numpy())
    np.testing.assert_allclose(f[list(MOTOR_COLUMNS)].to_numpy(), expected, atol=1e-12)
    np.testing.assert_allclose(f[list(CMD_MOTOR_COLUMNS)].to_numpy(), expected, atol=1e-12)
    assert c["train_poses"] == round(0.7 * 252)


def test_eight_level_grid_gives_28800(ik):
    assert generate_dataset(ik, "thesis-grid-8").counts()["samples"] == 28_800


def test_grouped_split_no_pose_in_both_sets(ik):
    d = generate_dataset(ik, "thesis-grid", noise_pose_deg=0.5, seed=3)
    f = d.frame
    train = set(map(tuple, f.loc[f.split == "train", ["cmd_inclination_deg", "cmd_orientation_deg"]].to_numpy()))
    val = set(map(tuple, f.loc[f.split == "val", ["cmd_inclination_deg", "cmd_orientation_deg"]].to_numpy()))
    assert train and val and not (train & val)
    assert not set(f.pose_id[f.split == "train"]) & set(f.pose_id[f.split == "val"])


def test_noise_is_seeded_and_has_the_asked_size(ik):
    a = generate_dataset(ik, "quick", noise_pose_deg=0.5, noise_motor_rad=0.01, seed=1)
    b = generate_dataset(ik, "quick", noise_pose_deg=0.5, noise_motor_rad=0.01, seed=1)
    assert a.frame.equals(b.frame)
    f = a.frame
    err = f[list(MOTOR_COLUMNS)].to_numpy() - f[list(CMD_MOTOR_COLUMNS)].to_numpy()
    assert 0.007 < err.std() < 0.013
    assert 0.35 < (f.inclination_deg - f.cmd_inclination_deg).std() < 0.65


def test_saves_and_loads_with_manifest(ik, tmp_path):
    d = generate_dataset(ik, "quick", samples_per_pose=7)
    assert d.counts()["samples"] == 7 * load_trajectory("quick").n_poses
    d.save(tmp_path / "ds")
    back = Dataset.load(tmp_path / "ds")
    assert back.manifest["ik"]["model_id"] == ik.model_id
    assert back.frame.equals(d.frame)


def test_bad_arguments_raise_input_error(ik):
    with pytest.raises(InputError, match="noise_pose_deg"):
        generate_dataset(ik, "quick", noise_pose_deg=-1)
    with pytest.raises(InputError, match="samples_per_pose"):
        generate_dataset(ik, "quick", samples_per_pose=0)
    with pytest.raises(InputError, match="workspace"):
        generate_dataset(ik, load_trajectory("quick", poses_deg=[[80, 0]]))
