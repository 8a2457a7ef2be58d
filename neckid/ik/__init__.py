"""The one inverse-kinematics interface and its implementations."""

from neckid.ik.analytical import (
    AnalyticalIK,
    ConstantCurvatureIK,
    RoutedTendonIK,
    SpringIK,
    analytical_ik,
)
from neckid.ik.base import (
    INPUT_NAMES,
    OUTPUT_NAMES,
    IKDescription,
    InverseKinematics,
    Poses,
    validate_motor_angles,
    validate_pose,
    validate_poses,
)

__all__ = [
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "AnalyticalIK",
    "ConstantCurvatureIK",
    "IKDescription",
    "InverseKinematics",
    "Poses",
    "RoutedTendonIK",
    "SpringIK",
    "analytical_ik",
    "validate_motor_angles",
    "validate_pose",
    "validate_poses",
]
