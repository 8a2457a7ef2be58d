"""Learned models of the neck: config, torch MLP, trainer, model folder, sklearn wrapper.

Names are imported lazily, so importing one module (say the numpy-only
``neckid.models.features``) never pulls in torch. Serving lives in :mod:`neckid.ik`.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS: dict[str, str] = {
    # config
    "ALLOWED": "config_train", "FAMILIES": "config_train", "TrainConfig": "config_train",
    "ModelConfig": "config_train", "TrainerConfig": "config_train", "DataConfig": "config_train",
    "EarlyStoppingConfig": "config_train", "load_train_config": "config_train",
    "train_config_from_dict": "config_train", "HybridModelConfig": "config_train",
    # architectures, encodings, scaling
    "family_hidden_sizes": "features", "fit_scaling": "features",
    "encode_inputs": "features", "decode_outputs": "features",
    # torch model and trainer
    "NeckMLP": "model_mlp", "build_model": "model_mlp", "architecture_from_config": "model_mlp",
    "TrainResult": "trainer", "TrainingDiverged": "trainer", "train": "trainer",
    "evaluate": "trainer", "fit_tensors": "trainer", "dataset_arrays": "trainer",
    "resolve_device": "trainer",
    "save_checkpoint": "checkpoint", "load_checkpoint": "checkpoint",
    # model folder
    "FORMAT_VERSION": "folder", "export_model": "folder", "read_model_folder": "folder",
    "geometry_id": "folder", "ModelFolder": "folder", "write_model_folder": "folder",
    "load_torch_model": "folder", "predict_folder": "folder",
    # hybrid training
    "fit_hybrid": "train_hybrid", "fit_residual_mlp": "train_hybrid",
    "train_hybrid_from_dict": "train_hybrid",
    # scikit-learn
    "NeckMLPRegressor": "sklearn",
    # onnx
    "export_onnx": "onnx_export",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        module = importlib.import_module(f"neckid.models.{_EXPORTS[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'neckid.models' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
