"""Acceptance: on a virtual-neck dataset the learned IK beats the analytical IK
(motor-angle RMSE on the grouped validation set)."""

import pytest

from neckid.ik import ConstantCurvatureIK
from neckid.necks import get_neck
from neckid.necks.presets import configs_dir
from neckid.report.compare import evaluate_ik
from neckid.report.realdata import fit_model_from_config


def virtual_neck_dataset(samples_per_pose: int = 4, seed: int = 0):
    """The thesis grid commanded with the CC IK through the twin (reached pose -> motors)."""
    from neckid.datasets.twin_bulk import twin_grid_dataset

    return twin_grid_dataset("thesis-soft", samples_per_pose=samples_per_pose, seed=seed)


def test_learned_ik_beats_analytical_on_virtual_neck():
    pytest.importorskip("neckid.twin")
    ds = virtual_neck_dataset(samples_per_pose=4, seed=0)
    g = get_neck("thesis-soft")
    learned, _ = fit_model_from_config(configs_dir() / "train" / "neckid-best.yaml", ds, g)
    val = ds.subset("val")
    cc = evaluate_ik(ConstantCurvatureIK(g), val)["rmse_deg"]
    nn = evaluate_ik(learned, val)["rmse_deg"]
    assert nn < 0.7 * cc, (nn, cc)
