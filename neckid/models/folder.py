"""Writing trained MLPs as model folders (the format and its reader: :mod:`neckid.ik.folder`).

:func:`export_model` turns a training result (or a torch
:class:`~neckid.models.model_mlp.NeckMLP`) into an ``mlp`` model folder with its
architecture, scaling, full neck geometry and training domain;
:func:`load_torch_model` reads one back as a torch module, and
:func:`predict_folder` evaluates any ``mlp`` folder (also a forward model,
motor angles to pose) with the numpy forward pass.

The reader's names (:func:`read_model_folder`, :class:`ModelFolderError`, ...)
are re-exported from :mod:`neckid.ik.folder`, where they are defined.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

import numpy as np

from neckid.errors import ConfigError
from neckid.ik.domain import TrainingDomain
from neckid.ik.folder import (
    CONFIG_FILE,
    FORMAT_VERSION,
    WEIGHTS_FILE,
    ModelFolder,
    ModelFolderError,
    canonical_json,
    check_geometry,
    folder_checksum,
    geometry_id,
    jsonable,
    mlp_layers,
    read_model_folder,
    write_model_folder,
)
from neckid.ik.mlp import mlp_forward

__all__ = [
    "FORMAT_VERSION",
    "CONFIG_FILE",
    "WEIGHTS_FILE",
    "ModelFolderError",
    "ModelFolder",
    "canonical_json",
    "jsonable",
    "geometry_id",
    "folder_checksum",
    "write_model_folder",
    "read_model_folder",
    "check_geometry",
    "export_model",
    "predict_folder",
    "read_mlp_folder",
    "load_torch_model",
    "domain_from_training_range",
]


def read_mlp_folder(folder: str | Path, geometry=None):
    """A verified ``mlp`` folder with its weights (x @ W + b layout), biases and scaling."""
    mf = read_model_folder(folder, geometry)
    if mf.model_kind != "mlp":
        raise ModelFolderError(f"model folder {folder}: model_kind {mf.model_kind!r}, not an mlp")
    arch = mf.record.architecture
    ws, bs, sc = mlp_layers(mf, mf.record.scaling, len(arch.encoded_inputs),
                            len(arch.encoded_outputs), arch.hidden)
    return mf, ws, bs, sc


def predict_folder(folder: str | Path, x: np.ndarray, geometry=None) -> np.ndarray:
    """An ``mlp`` folder's predictions for raw inputs (n, len(inputs)) in dataset units
    (any direction; to command a neck use :class:`neckid.ik.learned.LearnedIK`)."""
    from neckid.models.features import decode_outputs, encode_inputs

    mf, ws, bs, sc = read_mlp_folder(folder, geometry)
    arch = mf.record.architecture
    z = (encode_inputs(x, arch.inputs, arch.orientation_encoding) - sc["x_mean"]) / sc["x_scale"]
    t = mlp_forward(z, ws, bs, arch.activation) * sc["y_scale"] + sc["y_mean"]
    return decode_outputs(t, arch.direction, arch.orientation_encoding)


def load_torch_model(folder: str | Path, geometry=None):
    """A verified ``mlp`` folder as a torch :class:`~neckid.models.model_mlp.NeckMLP` (float64)."""
    from neckid.models.model_mlp import NeckMLP

    mf, ws, bs, sc = read_mlp_folder(folder, geometry)
    return NeckMLP.from_numpy(mf.config["architecture"], [w.T for w in ws], bs, sc)


_UNITS = {"inclination_deg": "deg", "orientation_deg": "deg", "payload_kg": "kg",
          "theta1_rad": "rad", "theta2_rad": "rad", "theta3_rad": "rad"}


def export_model(result_or_model, folder: str | Path, geometry,
                 dataset_manifest_hash: str | None = None,
                 metrics: Mapping[str, Any] | None = None,
                 train_config: Mapping[str, Any] | None = None,
                 training_range: Mapping[str, Any] | None = None) -> Path:
    """Write a trained MLP as a model folder (format: :mod:`neckid.ik.folder`).

    Args:
        result_or_model: a :class:`~neckid.models.trainer.TrainResult` (its config,
            metrics, manifest hash and training range are used unless given) or a
            :class:`~neckid.models.model_mlp.NeckMLP`.
        folder: the folder to write (created; existing files are replaced).
        geometry: the :class:`NeckGeometry` the model was trained for.
        dataset_manifest_hash: the training dataset's ``Dataset.manifest_hash``.
        metrics: validation metrics to record.
        train_config: the resolved train config (default: the result's).
        training_range: per input, [lo, hi] of the training data (default: the
            result's); it becomes the folder's training domain.

    Returns:
        The folder path.
    """
    model = getattr(result_or_model, "model", result_or_model)
    if hasattr(result_or_model, "model"):
        res = result_or_model
        dataset_manifest_hash = dataset_manifest_hash or res.dataset_manifest_hash
        metrics = metrics if metrics is not None else res.metrics
        train_config = train_config if train_config is not None else res.config.to_dict()
        training_range = training_range or res.extra.get("training_range")
        if res.neck is not None and res.neck != geometry.name:
            raise ConfigError(f"export: the dataset is for neck {res.neck!r}, the geometry given "
                              f"is {geometry.name!r}")
    if not hasattr(model, "numpy_layers"):
        raise ConfigError(f"export: expected a TrainResult or a NeckMLP, got {type(model).__name__}")
    arch = dict(model.architecture)
    ws, bs = model.numpy_layers()
    tensors: dict[str, np.ndarray] = {}
    for i, (w, b) in enumerate(zip(ws, bs)):
        tensors[f"layers.{i}.weight"] = w
        tensors[f"layers.{i}.bias"] = b
    body = {
        "architecture": arch,
        "units": {n: _UNITS.get(n, "1") for n in (*arch["inputs"], *arch["outputs"])},
        "scaling": model.scaling(),
        "train_config": dict(train_config) if train_config is not None else None,
    }
    domain = None
    if arch["direction"] == "inverse":
        domain = domain_from_training_range(training_range, arch["inputs"], dataset_manifest_hash)
    return write_model_folder(folder, "mlp", body, tensors, geometry, training_domain=domain,
                              metrics=metrics)


def domain_from_training_range(training_range: Mapping[str, Any] | None, inputs,
                               dataset_manifest_hash: str | None = None) -> TrainingDomain | None:
    """The :class:`TrainingDomain` of an IK network from the trainer's per-input ranges
    (``{"inclination_deg": [lo, hi], ...}``); None when no range was recorded."""
    if not training_range or "inclination_deg" not in training_range:
        return None
    ori = training_range.get("orientation_deg")
    pay = training_range.get("payload_kg") if "payload_kg" in inputs else None
    return TrainingDomain.from_samples(training_range["inclination_deg"], ori, pay,
                                       dataset_manifest_hash)
