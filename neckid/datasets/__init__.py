"""Datasets: one schema for recorded logs, the analytical generator and imports."""

from neckid.datasets.builder import build_dataset
from neckid.datasets.generator import generate_dataset
from neckid.datasets.humasoft import import_humasoft
from neckid.datasets.merge import merge_datasets
from neckid.datasets.schema import (
    CMD_MOTOR_COLUMNS,
    COLUMNS,
    INPUT_COLUMNS,
    MOTOR_COLUMNS,
    SCHEMA_VERSION,
    Dataset,
    grouped_split,
    sha256_file,
    validate_frame,
)

__all__ = [
    "CMD_MOTOR_COLUMNS",
    "COLUMNS",
    "INPUT_COLUMNS",
    "MOTOR_COLUMNS",
    "SCHEMA_VERSION",
    "Dataset",
    "build_dataset",
    "generate_dataset",
    "import_humasoft",
    "merge_datasets",
    "grouped_split",
    "sha256_file",
    "validate_frame",
]
