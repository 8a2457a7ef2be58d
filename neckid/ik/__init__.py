"""The one inverse-kinematics interface and its implementations: serving, numpy only.

Every model kind is served from here without a training library: the analytical
models, the calibrated and hybrid models, learned MLPs and seed ensembles of them, read from model
folders (:mod:`neckid.ik.folder`) through the static kind table
(:mod:`neckid.ik.registry`). Poses are in degrees both ways at this interface,
motor angles in rad (:mod:`neckid.ik.base`). Training lives in :mod:`neckid.models`.
"""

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
    ForwardPose,
    IKDescription,
    InverseKinematics,
    Poses,
    validate_pose,
    validate_poses,
)
from neckid.ik.calibrated import CalibratedAnalyticalIK, CalibrationParams
from neckid.ik.domain import TrainingDomain
from neckid.ik.encoding import ENCODINGS, encode_pose
from neckid.ik.ensemble import EnsembleIK, EnsemblePrediction
from neckid.ik.folder import ModelFolderError, read_model_folder
from neckid.ik.hybrid import HybridIK, ResidualConfig
from neckid.ik.learned import LearnedIK
from neckid.ik.mlp import ACTIVATIONS, mlp_forward
from neckid.ik.registry import MODEL_KINDS, load_model, model_kinds, resolve_ik

__all__ = [
    "ACTIVATIONS",
    "ENCODINGS",
    "INPUT_NAMES",
    "MODEL_KINDS",
    "OUTPUT_NAMES",
    "AnalyticalIK",
    "CalibratedAnalyticalIK",
    "CalibrationParams",
    "ConstantCurvatureIK",
    "EnsembleIK",
    "EnsemblePrediction",
    "ForwardPose",
    "HybridIK",
    "IKDescription",
    "InverseKinematics",
    "LearnedIK",
    "ModelFolderError",
    "Poses",
    "ResidualConfig",
    "RoutedTendonIK",
    "SpringIK",
    "TrainingDomain",
    "analytical_ik",
    "encode_pose",
    "load_model",
    "mlp_forward",
    "model_kinds",
    "read_model_folder",
    "resolve_ik",
    "validate_pose",
    "validate_poses",
]
