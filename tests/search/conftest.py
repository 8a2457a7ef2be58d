import pytest

from neckid.datasets.generator import generate_dataset
from neckid.ik import ConstantCurvatureIK
from neckid.necks import get_neck


@pytest.fixture(scope="session")
def small_grid_dataset():
    """The 7-level thesis grid, 3 samples per pose, stored pose by pose (inclination outer)."""
    ik = ConstantCurvatureIK(get_neck("thesis-soft"))
    return generate_dataset(ik, "thesis-grid", samples_per_pose=3, noise_pose_deg=0.3, seed=0)
