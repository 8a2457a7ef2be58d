"""The model folder: a trained model as weights (safetensors) + ``config.json``.

A model folder is the only thing deployment needs (design: "Model folder"):

``model.safetensors``
    the weights, float64, ``layers.<i>.weight`` (n_out, n_in) and ``layers.<i>.bias``.
``config.json``
    ``format_version``; ``model_kind``; the ``architecture`` (direction, input and
    output names, orientation encoding, hidden sizes, activation); ``units``;
    ``scaling`` (mean and scale of the encoded inputs and outputs, fitted on the
    training data); the neck ``geometry`` id (name and SHA-256 of the geometry's
    canonical ``to_dict()`` JSON); ``workspace``; ``dataset_manifest_hash``;
    ``metrics``; the resolved ``train_config``; ``training_range``; ``weights``
    (file name and SHA-256); and ``checksum``, the SHA-256 over the weights
    file's bytes followed by the canonical config JSON without ``checksum``.

:func:`read_model_folder` refuses, with a :class:`~neckid.errors.NeckidError`
naming the reason, a folder of an unknown format version, one missing a
required key (such as the scaling), one whose weights or config changed since
export (checksum), and one trained for another neck geometry.

numpy only: torch is imported only when exporting from a torch model.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from neckid.errors import ConfigError, NeckidError

__all__ = [
    "FORMAT_VERSION",
    "CONFIG_FILE",
    "WEIGHTS_FILE",
    "ModelFolderError",
    "ModelFolder",
    "canonical_json",
    "geometry_id",
    "folder_checksum",
    "write_model_folder",
    "read_model_folder",
    "check_geometry",
    "export_model",
    "load_numpy_model",
    "load_torch_model",
    "MLP_REQUIRED_KEYS",
]

FORMAT_VERSION = 1
CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.safetensors"
#: Keys an ``mlp`` folder must have before anything else is trusted.
MLP_REQUIRED_KEYS = ("architecture", "scaling", "geometry", "weights")
_SCALING_KEYS = ("x_mean", "x_scale", "y_mean", "y_scale")


class ModelFolderError(NeckidError):
    """A model folder is missing, tampered with, or for another neck."""


def canonical_json(obj: Any) -> bytes:
    """The canonical JSON bytes that checksums are taken over (sorted keys, no spaces)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False).encode("ascii")


def _jsonable(value: Any) -> Any:
    """Plain JSON types; NaN and inf to None (JSON has neither)."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return _jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def geometry_id(geometry) -> dict[str, str]:
    """``{"name": ..., "sha256": ...}`` of a :class:`NeckGeometry` (canonical ``to_dict()`` JSON)."""
    return {"name": geometry.name,
            "sha256": hashlib.sha256(canonical_json(_jsonable(geometry.to_dict()))).hexdigest()}


def folder_checksum(weights_bytes: bytes, config: Mapping[str, Any]) -> str:
    """SHA-256 over the weights bytes and the canonical config without ``checksum``."""
    body = {k: v for k, v in config.items() if k != "checksum"}
    h = hashlib.sha256()
    h.update(weights_bytes)
    h.update(canonical_json(body))
    return h.hexdigest()


@dataclass(frozen=True)
class ModelFolder:
    """A verified model folder: its path, ``config`` (config.json) and ``tensors``."""

    path: Path
    config: dict[str, Any]
    tensors: dict[str, np.ndarray]

    @property
    def checksum(self) -> str:
        return self.config["checksum"]

    @property
    def model_kind(self) -> str:
        return self.config["model_kind"]


def write_model_folder(folder: str | Path, model_kind: str, body: Mapping[str, Any],
                       tensors: Mapping[str, np.ndarray] | None, geometry,
                       dataset_manifest_hash: str | None = None,
                       metrics: Mapping[str, Any] | None = None) -> Path:
    """Write any kind of model folder (weights optional) with its id fields and checksum.

    ``body`` holds the kind's own keys (architecture, scaling, parameters, ...);
    this adds ``format_version``, ``model_kind``, ``geometry``, ``workspace``,
    ``dataset_manifest_hash``, ``metrics``, ``weights`` and ``checksum``. Other
    model kinds (calibrated, hybrid) use it with :func:`read_model_folder`.
    """
    from safetensors.numpy import save as save_tensors

    import neckid

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    ws = geometry.workspace
    config: dict[str, Any] = {
        "format_version": FORMAT_VERSION,
        "model_kind": model_kind,
        "neckid_version": getattr(neckid, "__version__", "unknown"),
        **{k: v for k, v in body.items()},
        "geometry": geometry_id(geometry),
        "workspace": {"inclination_min_deg": ws.inclination_min_deg,
                      "inclination_max_deg": ws.inclination_max_deg},
        "dataset_manifest_hash": dataset_manifest_hash,
        "metrics": dict(metrics or {}),
    }
    weights_bytes = b""
    if tensors is not None:
        arrays = {k: np.ascontiguousarray(v) for k, v in tensors.items()}
        weights_bytes = save_tensors(arrays)
        (folder / WEIGHTS_FILE).write_bytes(weights_bytes)
        config["weights"] = {"file": WEIGHTS_FILE,
                             "sha256": hashlib.sha256(weights_bytes).hexdigest(),
                             "tensors": sorted(arrays)}
    else:
        config["weights"] = None
    config = _jsonable(config)
    config["checksum"] = folder_checksum(weights_bytes, config)
    (folder / CONFIG_FILE).write_text(json.dumps(config, indent=2, sort_keys=True) + "\n")
    return folder


def read_model_folder(folder: str | Path, geometry=None,
                      required_keys: tuple[str, ...] = ()) -> ModelFolder:
    """Read and verify a model folder (any kind).

    Checks, in order: ``config.json`` readable; ``format_version`` known;
    ``required_keys`` present and not null; the checksum over weights and
    config; and, when ``geometry`` is given, that the folder names the same
    neck (name and SHA-256).

    Raises:
        ModelFolderError: naming the folder and the failed check.
    """
    from safetensors.numpy import load as load_tensors

    folder = Path(folder)
    cfg_path = folder / CONFIG_FILE
    if not cfg_path.is_file():
        raise ModelFolderError(f"model folder {folder}: no {CONFIG_FILE} (not a model folder)")
    try:
        config = json.loads(cfg_path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFolderError(f"model folder {folder}: {CONFIG_FILE} is not valid JSON ({exc})") from None
    if not isinstance(config, dict):
        raise ModelFolderError(f"model folder {folder}: {CONFIG_FILE} is not a JSON object")
    version = config.get("format_version")
    if version != FORMAT_VERSION:
        raise ModelFolderError(f"model folder {folder}: unknown format_version {version!r} "
                               f"(this neckid reads format_version {FORMAT_VERSION})")
    for key in ("model_kind", "checksum", "geometry", *required_keys):
        if config.get(key) is None:
            raise ModelFolderError(f"model folder {folder}: {CONFIG_FILE} has no {key!r}; "
                                   f"refusing a folder without it")
    weights_bytes = b""
    winfo = config.get("weights")
    if winfo is not None:
        wpath = folder / str(winfo.get("file", WEIGHTS_FILE))
        if wpath.parent != folder or not wpath.is_file():
            raise ModelFolderError(f"model folder {folder}: weights file {winfo.get('file')!r} missing")
        weights_bytes = wpath.read_bytes()
    if folder_checksum(weights_bytes, config) != config["checksum"]:
        what = "weights" if (winfo is not None and hashlib.sha256(weights_bytes).hexdigest()
                             != winfo.get("sha256")) else "config.json"
        raise ModelFolderError(f"model folder {folder}: checksum mismatch, the {what} changed "
                               f"since export; refusing to load it")
    if geometry is not None:
        check_geometry(config, geometry, folder)
    try:
        tensors = load_tensors(weights_bytes) if winfo is not None else {}
    except Exception as exc:  # safetensors raises its own error types
        raise ModelFolderError(f"model folder {folder}: weights unreadable ({exc})") from None
    return ModelFolder(path=folder, config=config, tensors=dict(tensors))


def check_geometry(config: Mapping[str, Any], geometry, folder: Path | str = "") -> None:
    """Refuse a folder trained for another neck (name) or another geometry (SHA-256)."""
    saved = config.get("geometry") or {}
    given = geometry_id(geometry)
    if saved.get("name") != given["name"]:
        raise ModelFolderError(f"model folder {folder}: trained for neck {saved.get('name')!r}, "
                               f"refusing to serve neck {given['name']!r}")
    if saved.get("sha256") != given["sha256"]:
        raise ModelFolderError(
            f"model folder {folder}: geometry id mismatch for neck {given['name']!r} (folder "
            f"{str(saved.get('sha256'))[:12]}..., this geometry {given['sha256'][:12]}...): "
            f"the neck's parameters changed since training")


def _check_mlp(mf: ModelFolder) -> tuple[list[np.ndarray], list[np.ndarray], dict[str, np.ndarray]]:
    """The weights and scaling of an ``mlp`` folder, checked against its architecture."""
    cfg, folder = mf.config, mf.path
    arch = cfg["architecture"]
    scaling = cfg["scaling"]
    n_in, n_out = len(arch["encoded_inputs"]), len(arch["encoded_outputs"])
    sc: dict[str, np.ndarray] = {}
    for key, n in zip(_SCALING_KEYS, (n_in, n_in, n_out, n_out)):
        value = scaling.get(key) if isinstance(scaling, Mapping) else None
        if value is None:
            raise ModelFolderError(f"model folder {folder}: scaling.{key} missing; refusing a "
                                   f"model without its input/output scaling")
        arr = np.asarray(value, dtype=np.float64)
        if arr.shape != (n,) or not np.isfinite(arr).all() or (key.endswith("scale") and (arr <= 0).any()):
            raise ModelFolderError(f"model folder {folder}: scaling.{key} must be {n} finite "
                                   f"numbers (scales > 0), got {value!r}")
        sc[key] = arr
    sizes = [n_in, *arch["hidden"], n_out]
    ws, bs = [], []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        w, bias = mf.tensors.get(f"layers.{i}.weight"), mf.tensors.get(f"layers.{i}.bias")
        if w is None or bias is None or w.shape != (b, a) or bias.shape != (b,):
            raise ModelFolderError(f"model folder {folder}: layer {i} weights missing or not of "
                                   f"shape ({b}, {a}) as the architecture says")
        ws.append(w.astype(np.float64))
        bs.append(bias.astype(np.float64))
    return ws, bs, sc


def load_numpy_model(folder: str | Path, geometry=None):
    """A verified ``mlp`` folder as a :class:`~neckid.models.features.NumpyMLP`
    (any direction; for the IK interface use :class:`neckid.ik.learned.LearnedIK`)."""
    from neckid.models.features import NumpyMLP

    mf = read_model_folder(folder, geometry, required_keys=MLP_REQUIRED_KEYS)
    ws, bs, sc = _check_mlp(mf)
    arch = mf.config["architecture"]
    return NumpyMLP(ws, bs, arch["activation"], sc, arch["inputs"], arch["direction"],
                    arch["orientation_encoding"])


def load_torch_model(folder: str | Path, geometry=None):
    """A verified ``mlp`` folder as a torch :class:`~neckid.models.model_mlp.NeckMLP` (float64)."""
    from neckid.models.model_mlp import NeckMLP

    mf = read_model_folder(folder, geometry, required_keys=MLP_REQUIRED_KEYS)
    ws, bs, sc = _check_mlp(mf)
    return NeckMLP.from_numpy(mf.config["architecture"], ws, bs, sc)


_UNITS = {"inclination_deg": "deg", "orientation_deg": "deg", "payload_kg": "kg",
          "theta1_rad": "rad", "theta2_rad": "rad", "theta3_rad": "rad"}


def export_model(result_or_model, folder: str | Path, geometry,
                 dataset_manifest_hash: str | None = None,
                 metrics: Mapping[str, Any] | None = None,
                 train_config: Mapping[str, Any] | None = None,
                 training_range: Mapping[str, Any] | None = None) -> Path:
    """Write a trained MLP as a model folder (see the module docstring).

    Args:
        result_or_model: a :class:`~neckid.models.trainer.TrainResult` (its config,
            metrics, manifest hash and training range are used unless given) or a
            :class:`~neckid.models.model_mlp.NeckMLP`.
        folder: the folder to write (created; existing files are replaced).
        geometry: the :class:`NeckGeometry` the model was trained for.
        dataset_manifest_hash: the training dataset's ``Dataset.manifest_hash``.
        metrics: validation metrics to record.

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
        "training_range": dict(training_range) if training_range is not None else None,
    }
    return write_model_folder(folder, "mlp", body, tensors, geometry,
                              dataset_manifest_hash=dataset_manifest_hash, metrics=metrics)
