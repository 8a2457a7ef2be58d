"""Fixtures of the model tests: small datasets made from the analytical IK."""

from __future__ import annotations

import pytest
from models_helpers import make_dataset, quick_config  # noqa: F401

from neckid.datasets import Dataset
from neckid.necks import get_neck


@pytest.fixture(scope="session")
def small_dataset() -> Dataset:
    return make_dataset()


@pytest.fixture(scope="session")
def exported_folder(tmp_path_factory, small_dataset):
    """A trained thesis-soft (8, 8) tanh model exported as a model folder."""
    from neckid.models.folder import export_model
    from neckid.models.trainer import train

    res = train(quick_config({"hidden": [8, 8], "activation": "tanh"}), small_dataset,
                progress=False)
    folder = tmp_path_factory.mktemp("model") / "m"
    export_model(res, folder, get_neck("thesis-soft"))
    return folder
