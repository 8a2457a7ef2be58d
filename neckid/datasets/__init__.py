"""Datasets: one schema for recorded logs, the analytical generator and imports."""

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
    "grouped_split",
    "sha256_file",
    "validate_frame",
]
