"""Trajectory presets and the config loader (thesis Section 5.3, reference section 7)."""

import numpy as np
import pytest

from neckid.errors import ConfigError
from neckid.trajectories import Trajectory, list_trajectories, load_trajectory, trajectory_from_dict


def test_thesis_grid_7_levels_gives_252_poses_of_100_samples():
    t = load_trajectory("thesis-grid")
    assert t.n_poses == 7 * 36 == 252
    assert (t.samples_per_pose == 100).all()
    assert t.n_samples == 25_200
    assert np.unique(t.inclination_deg).tolist() == [5, 10, 15, 20, 25, 30, 35]
    assert np.unique(t.orientation_deg).tolist() == list(range(0, 360, 10))
    # Inclination is the outer loop: one full orientation round per level.
    assert (t.inclination_deg[:36] == 5).all() and t.orientation_deg[:36].tolist() == list(range(0, 360, 10))


def test_thesis_grid_8_levels_gives_28800_samples():
    t = load_trajectory("thesis-grid-8")
    assert t.n_poses == 288 and (t.samples_per_pose == 100).all()
    assert t.n_samples == 28_800


def test_grid_levels_steps_dwell_are_configurable():
    t = load_trajectory("thesis-grid", dwell_s=1.0, sample_rate_hz=20)
    assert (t.samples_per_pose == 20).all()
    cfg = dict(load_trajectory("thesis-grid").config, inclination_deg={"start": 10, "stop": 30, "step": 10})
    assert trajectory_from_dict(cfg).n_poses == 3 * 36


def test_quick_is_about_six_poses_and_at_most_ten_seconds():
    t = load_trajectory("quick")
    assert 4 <= t.n_poses <= 8 and t.duration_s <= 10.0


def test_experiments_follow_chapter_6():
    r = load_trajectory("exp-6.3-rounds")
    assert r.n_poses == 2 * 36 * 3 and (r.dwell_s == 1.0).all()
    assert np.unique(r.payload_kg).tolist() == [0.0, 0.5, 1.0]
    s = load_trajectory("exp-6.4.1-imu-loop")
    assert np.unique(s.payload_kg).tolist() == [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]
    steps = s.poses[s.inclination_deg == 15]
    assert np.unique(steps[:, 1]).tolist() == [0, 22.5, 45, 67.5, 90]
    assert (load_trajectory("exp-6.4-steps").orientation_deg == 90).all()


def test_random_is_seeded_and_inside_the_cap_and_spiral_is_monotonic():
    a, b = load_trajectory("random"), load_trajectory("random")
    assert np.array_equal(a.poses, b.poses)
    assert not np.array_equal(a.poses, load_trajectory("random", seed=1).poses)
    assert a.inclination_deg.min() >= 0 and a.inclination_deg.max() <= 40
    sp = load_trajectory("spiral")
    assert (np.diff(sp.inclination_deg) > 0).all()


def test_payload_schedule_repeats_the_sequence_and_override_replaces_it():
    t = load_trajectory("payload-schedule")
    assert t.n_poses == 8 * 6
    assert np.array_equal(t.poses[:8], t.poses[8:16])
    assert (load_trajectory("payload-schedule", payload_kg=0.3).payload_kg == 0.3).all()


@pytest.mark.parametrize("name", list_trajectories())
def test_every_preset_loads(name):
    t = load_trajectory(name)
    assert isinstance(t, Trajectory) and t.n_samples > 0
    assert ((t.orientation_deg >= 0) & (t.orientation_deg < 360)).all()


@pytest.mark.parametrize("bad, words", [
    ({"kind": "grid", "dwell_s": 1, "sample_rate_hz": 10, "inclination_deg": [5],
      "orientation_deg": [0], "colour": "red"}, "unknown key"),
    ({"kind": "circle", "dwell_s": 1, "sample_rate_hz": 10}, "kind"),
    ({"kind": "poses", "poses_deg": [[5, 0]], "dwell_s": -1, "sample_rate_hz": 10}, "dwell_s"),
    ({"kind": "poses", "poses_deg": [[-5, 0]], "dwell_s": 1, "sample_rate_hz": 10}, "inclination"),
    ({"kind": "poses", "poses_deg": [[5, 0]], "dwell_s": 1, "sample_rate_hz": 0}, "sample_rate_hz"),
    ({"kind": "grid", "dwell_s": 1, "sample_rate_hz": 10, "inclination_deg": {"start": 5},
      "orientation_deg": [0]}, r"inclination_deg\.stop: a required key is missing"),
])
def test_bad_configs_name_the_key(bad, words):
    with pytest.raises(ConfigError, match=words):
        trajectory_from_dict(bad)


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(ConfigError, match="quick"):
        load_trajectory("nope")
