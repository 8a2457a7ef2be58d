"""The one inverse-kinematics interface and its implementations."""

from neckid.ik.analytical import (
    AnalyticalIK,
    ConstantCurvatureIK,
    RoutedTendonIK,
    SpringIK,
    analytical_ik,
)
from neckid.ik.calibrated import CalibratedAnalyticalIK, CalibrationParams
from neckid.ik.hybrid import HybridIK, ResidualConfig
from neckid.ik.learned import LearnedIK, load_model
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
    "CalibratedAnalyticalIK",
    "CalibrationParams",
    "HybridIK",
    "ResidualConfig",
    "ConstantCurvatureIK",
    "IKDescription",
    "InverseKinematics",
    "LearnedIK",
    "Poses",
    "RoutedTendonIK",
    "SpringIK",
    "analytical_ik",
    "load_model",
    "validate_motor_angles",
    "validate_pose",
    "validate_poses",
]
