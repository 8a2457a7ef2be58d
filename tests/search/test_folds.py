"""Fold strategies, and the KFold pitfall on pose-sorted data."""

import numpy as np
import pytest

from neckid.errors import ConfigError
from neckid.search.folds import make_folds


def test_default_kfold_holds_out_whole_inclination_levels(small_grid_dataset):
    f = small_grid_dataset.frame
    folds = make_folds("kfold", 7, groups=f["pose_id"].to_numpy())
    levels = f["cmd_inclination_deg"].to_numpy()
    for tr, te in folds:
        # each test fold is one inclination level the training folds never saw
        assert np.unique(levels[te]).size == 1
        assert not set(levels[te]) & set(levels[tr])


@pytest.mark.parametrize("strategy", ["group", "group-shuffled"])
def test_grouped_folds_never_split_a_pose(small_grid_dataset, strategy):
    g = small_grid_dataset.frame["pose_id"].to_numpy()
    folds = make_folds(strategy, 5, groups=g, seed=1)
    seen = np.concatenate([te for _, te in folds])
    assert np.array_equal(np.sort(seen), np.arange(g.size))
    for tr, te in folds:
        assert not set(g[tr]) & set(g[te])
    levels = small_grid_dataset.frame["cmd_inclination_deg"].to_numpy()
    if strategy == "group-shuffled":  # interpolation: every level in every training fold
        for tr, _ in folds:
            assert np.unique(levels[tr]).size == 7


def test_split_strategy_uses_the_dataset_split(small_grid_dataset):
    f = small_grid_dataset.frame
    (tr, te), = make_folds("split", 0, groups=f["pose_id"].to_numpy(), split=f["split"].to_numpy())
    assert set(f["split"].iloc[tr]) == {"train"} and set(f["split"].iloc[te]) == {"val"}


def test_bad_strategy():
    with pytest.raises(ConfigError, match="cv.strategy"):
        make_folds("nope", 3, groups=np.arange(10))
