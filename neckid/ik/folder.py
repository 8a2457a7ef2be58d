"""The model folder: a fitted model as ``config.json`` (+ weights in safetensors).

A model folder is all deployment needs: it loads with numpy, safetensors and
pydantic alone, without the source tree, the neck presets or any training
library.

``model.safetensors``
    the weights, float64, ``layers.<i>.weight`` (n_out, n_in) and ``layers.<i>.bias``
    (absent for kinds whose parameters fit in the config, such as ``calibrated-cc``).
``config.json``
    ``format_version`` (:data:`FORMAT_VERSION`); ``model_kind``; ``geometry``: the
    neck's name, the SHA-256 of its canonical ``to_dict()`` JSON and the full
    geometry dict itself (``params``), so the folder serves its neck without a
    preset; ``workspace``; ``training_domain`` (pose and payload ranges and the
    dataset manifest hash, :class:`~neckid.ik.domain.TrainingDomain`); ``metrics``;
    ``weights`` (file name, SHA-256, tensor names); the kind's own keys (an MLP's
    ``architecture``, ``scaling`` and ``train_config``; a calibrated model's
    ``params``; a hybrid's ``base``, ``residual``, ``scaling``; an ensemble's
    ``members`` (path ``members/<k>``, kind, folder checksum, seed of each member
    folder stored under it) and ``spread`` rule, :mod:`neckid.ik.ensemble`); and
    ``checksum``: the SHA-256 over the weights file's bytes followed by the
    canonical config JSON without ``checksum``.

:func:`read_model_folder` checks, in order: a readable JSON object, a known
``format_version``, a known ``model_kind``, the typed schema of that kind (every
key known, every value of its type), the checksum, and the geometry id (the
stored geometry hashes to the stored SHA-256; a neck passed in equals it). Any
failure is a :class:`ModelFolderError` that names the folder and the check.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping, Optional, Union

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError

from neckid.errors import NeckidError

__all__ = [
    "FORMAT_VERSION",
    "CONFIG_FILE",
    "WEIGHTS_FILE",
    "ModelFolderError",
    "ModelFolder",
    "FolderConfig",
    "canonical_json",
    "jsonable",
    "geometry_id",
    "folder_checksum",
    "write_model_folder",
    "read_model_folder",
    "check_geometry",
    "folder_geometry",
    "mlp_layers",
]

#: Version 2 stores the full geometry and the training domain; version 1 folders
#: (geometry name and hash only) are refused: re-export them from their run.
FORMAT_VERSION = 2
CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.safetensors"


class ModelFolderError(NeckidError):
    """A model folder is missing, malformed, tampered with, or for another neck."""


# -- the typed schema of config.json ------------------------------------------------------------
class _Record(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class GeometryRecord(_Record):
    name: str
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$")
    params: dict[str, Any]


class WorkspaceRecord(_Record):
    inclination_min_deg: float
    inclination_max_deg: float


class WeightsRecord(_Record):
    file: str
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$")
    tensors: list[str]


class DomainRecord(_Record):
    inclination_deg: tuple[float, float]
    payload_kg: Optional[tuple[float, float]] = None
    orientation_deg: Optional[tuple[float, float]] = None
    dataset_manifest_hash: Optional[str] = None


class ScalingRecord(_Record):
    x_mean: list[float]
    x_scale: list[float]
    y_mean: list[float]
    y_scale: list[float]


class ArchitectureRecord(_Record):
    direction: Literal["inverse", "forward"]
    inputs: list[str]
    outputs: list[str]
    orientation_encoding: Literal["raw", "sincos", "tilt"]
    encoded_inputs: list[str]
    encoded_outputs: list[str]
    hidden: list[Annotated[int, Field(ge=1)]]
    activation: Literal["tanh", "elu", "logistic", "relu", "identity"]
    family: Optional[str] = None
    depth: Optional[int] = None


class _Common(_Record):
    format_version: Literal[2]
    neckid_version: str
    geometry: GeometryRecord
    workspace: WorkspaceRecord
    training_domain: Optional[DomainRecord]
    metrics: dict[str, Any]
    weights: Optional[WeightsRecord]
    checksum: str = Field(pattern=r"^[0-9a-f]{64}$")


class MlpFolderConfig(_Common):
    model_kind: Literal["mlp"]
    architecture: ArchitectureRecord
    units: dict[str, str]
    scaling: ScalingRecord
    train_config: Optional[dict[str, Any]]


class CalibratedFolderConfig(_Common):
    model_kind: Literal["calibrated-cc"]
    params: dict[str, Any]
    fit: dict[str, Any]


class HybridFolderConfig(_Common):
    model_kind: Literal["hybrid-cc"]
    base: dict[str, Any]
    residual: dict[str, Any]
    scaling: ScalingRecord
    n_layers: Annotated[int, Field(ge=1)]


class MemberRecord(_Record):
    path: str = Field(pattern=r"^members/[0-9]+$")
    model_kind: Literal["mlp", "calibrated-cc", "hybrid-cc"]
    sha256: str = Field(pattern=r"^[0-9a-f]{64}$")
    seed: int | None = None


class SpreadRecord(_Record):
    threshold_rad: Annotated[float, Field(gt=0.0)]
    quantile: Annotated[float, Field(gt=0.0, le=1.0)]
    factor: Annotated[float, Field(gt=0.0)]
    reference_quantile_rad: Annotated[float, Field(ge=0.0)]
    reference_median_rad: Annotated[float, Field(ge=0.0)]
    n_reference: Annotated[int, Field(ge=1)]
    reference: str


class EnsembleFolderConfig(_Common):
    model_kind: Literal["ensemble"]
    members: Annotated[list[MemberRecord], Field(min_length=2)]
    spread: SpreadRecord


FolderConfig = Annotated[Union[MlpFolderConfig, CalibratedFolderConfig, HybridFolderConfig,
                               EnsembleFolderConfig],
                         Field(discriminator="model_kind")]
_ADAPTER: TypeAdapter = TypeAdapter(FolderConfig)
_KINDS = ("mlp", "calibrated-cc", "hybrid-cc", "ensemble")


def _one_line(exc: ValidationError) -> str:
    errs = exc.errors()
    e = errs[0]
    path = ".".join(str(p) for p in e["loc"][1:]) or "(top)"  # loc[0] is the union tag
    more = f" (and {len(errs) - 1} more)" if len(errs) > 1 else ""
    value = e.get("input")
    shown = repr(value) if not isinstance(value, (dict, list)) or len(repr(value)) < 60 else "..."
    return f"{path}: {e['msg']} (got {shown}){more}"


# -- canonical JSON and ids ---------------------------------------------------------------------
def canonical_json(obj: Any) -> bytes:
    """The canonical JSON bytes that checksums are taken over (sorted keys, no spaces)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False).encode("ascii")


def jsonable(value: Any) -> Any:
    """Plain JSON types; NaN and inf to None (JSON has neither)."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if math.isfinite(v) else None
    return value


def _geometry_sha(params: Mapping[str, Any]) -> str:
    return hashlib.sha256(canonical_json(jsonable(params))).hexdigest()


def geometry_id(geometry) -> dict[str, Any]:
    """``{"name", "sha256", "params"}`` of a :class:`NeckGeometry` (``params`` = ``to_dict()``)."""
    params = jsonable(geometry.to_dict())
    return {"name": geometry.name, "sha256": _geometry_sha(params), "params": params}


def folder_checksum(weights_bytes: bytes, config: Mapping[str, Any]) -> str:
    """SHA-256 over the weights bytes and the canonical config without ``checksum``."""
    body = {k: v for k, v in config.items() if k != "checksum"}
    h = hashlib.sha256()
    h.update(weights_bytes)
    h.update(canonical_json(body))
    return h.hexdigest()


@dataclass(frozen=True)
class ModelFolder:
    """A verified model folder: its path, ``config`` (config.json), typed ``record``, ``tensors``."""

    path: Path
    config: dict[str, Any]
    record: Any
    tensors: dict[str, np.ndarray]

    @property
    def checksum(self) -> str:
        return self.config["checksum"]

    @property
    def model_kind(self) -> str:
        return self.config["model_kind"]


def write_model_folder(folder: str | Path, model_kind: str, body: Mapping[str, Any],
                       tensors: Mapping[str, np.ndarray] | None, geometry,
                       training_domain=None, metrics: Mapping[str, Any] | None = None) -> Path:
    """Write a model folder of any kind (weights optional) with its id fields and checksum.

    ``body`` holds the kind's own keys; this adds ``format_version``,
    ``model_kind``, ``neckid_version``, ``geometry``, ``workspace``,
    ``training_domain`` (a :class:`~neckid.ik.domain.TrainingDomain` or None),
    ``metrics``, ``weights`` and ``checksum``. The result is validated against
    the schema before anything is written.
    """
    from safetensors.numpy import save as save_tensors

    import neckid

    folder = Path(folder)
    ws = geometry.workspace
    config: dict[str, Any] = {
        "format_version": FORMAT_VERSION,
        "model_kind": model_kind,
        "neckid_version": getattr(neckid, "__version__", "unknown"),
        **dict(body),
        "geometry": geometry_id(geometry),
        "workspace": {"inclination_min_deg": ws.inclination_min_deg,
                      "inclination_max_deg": ws.inclination_max_deg},
        "training_domain": None if training_domain is None else training_domain.to_dict(),
        "metrics": dict(metrics or {}),
    }
    weights_bytes = b""
    if tensors is not None:
        arrays = {k: np.ascontiguousarray(v) for k, v in tensors.items()}
        weights_bytes = save_tensors(arrays)
        config["weights"] = {"file": WEIGHTS_FILE,
                             "sha256": hashlib.sha256(weights_bytes).hexdigest(),
                             "tensors": sorted(arrays)}
    else:
        config["weights"] = None
    config = jsonable(config)
    config["checksum"] = folder_checksum(weights_bytes, config)
    try:
        _ADAPTER.validate_json(json.dumps(config))
    except ValidationError as exc:  # a bug of the writer, not of the user
        raise ModelFolderError(f"model folder {folder}: refusing to write an invalid config.json: "
                               f"{_one_line(exc)}") from None
    folder.mkdir(parents=True, exist_ok=True)
    if tensors is not None:
        (folder / WEIGHTS_FILE).write_bytes(weights_bytes)
    (folder / CONFIG_FILE).write_text(json.dumps(config, indent=2, sort_keys=True) + "\n")
    return folder


def read_model_folder(folder: str | Path, geometry=None) -> ModelFolder:
    """Read and verify a model folder (any kind); see the module docstring for the checks.

    Args:
        folder: the model folder.
        geometry: the neck it must serve (None: the neck stored in the folder).

    Raises:
        ModelFolderError: naming the folder and the failed check.
    """
    from safetensors.numpy import load as load_tensors

    folder = Path(folder)
    cfg_path = folder / CONFIG_FILE
    if not cfg_path.is_file():
        # a training run's folder holds its model in model/: name it rather than guess
        inner = folder / "model"
        hint = f"; the run's model folder is {inner}" if (inner / CONFIG_FILE).is_file() else ""
        raise ModelFolderError(f"model folder {folder}: no {CONFIG_FILE} (not a model folder{hint})")
    try:
        text = cfg_path.read_text()
        config = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ModelFolderError(f"model folder {folder}: {CONFIG_FILE} is not valid JSON ({exc})") from None
    if not isinstance(config, dict):
        raise ModelFolderError(f"model folder {folder}: {CONFIG_FILE} is not a JSON object")
    version = config.get("format_version")
    if version != FORMAT_VERSION:
        hint = (" (a version 1 folder lacks the full geometry and training domain: "
                "re-export it from its run with `neckid export`)" if version == 1 else "")
        raise ModelFolderError(f"model folder {folder}: unknown format_version {version!r}; this "
                               f"neckid reads format_version {FORMAT_VERSION}{hint}")
    kind = config.get("model_kind")
    if kind not in _KINDS:
        raise ModelFolderError(f"model folder {folder}: unknown model_kind {kind!r} "
                               f"(known: {', '.join(_KINDS)})")
    try:
        record = _ADAPTER.validate_json(text)
    except ValidationError as exc:
        raise ModelFolderError(f"model folder {folder}: {CONFIG_FILE}: {_one_line(exc)}") from None
    weights_bytes = b""
    winfo = record.weights
    if winfo is not None:
        wpath = folder / winfo.file
        if wpath.parent != folder or not wpath.is_file():
            raise ModelFolderError(f"model folder {folder}: weights file {winfo.file!r} missing")
        weights_bytes = wpath.read_bytes()
    if folder_checksum(weights_bytes, config) != record.checksum:
        what = ("weights" if winfo is not None and hashlib.sha256(weights_bytes).hexdigest() != winfo.sha256
                else "config.json")
        raise ModelFolderError(f"model folder {folder}: checksum mismatch, the {what} changed "
                               f"since export; refusing to load it")
    if _geometry_sha(record.geometry.params) != record.geometry.sha256:
        raise ModelFolderError(f"model folder {folder}: the stored geometry does not match its "
                               f"SHA-256; refusing to load it")
    if geometry is not None:
        check_geometry(config, geometry, folder)
    try:
        tensors = load_tensors(weights_bytes) if winfo is not None else {}
    except Exception as exc:  # safetensors raises its own error types
        raise ModelFolderError(f"model folder {folder}: weights unreadable ({exc})") from None
    return ModelFolder(path=folder, config=config, record=record, tensors=dict(tensors))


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


def folder_geometry(mf: ModelFolder, geometry=None):
    """The neck a verified folder serves: ``geometry`` if given (already checked), else
    the geometry stored in the folder (no preset needed)."""
    if geometry is not None:
        return geometry
    from neckid.necks.geometry import geometry_from_dict

    try:
        return geometry_from_dict(mf.record.geometry.params)
    except NeckidError as exc:
        raise ModelFolderError(f"model folder {mf.path}: its stored geometry is not valid "
                               f"here ({exc})") from None


def mlp_layers(mf: ModelFolder, scaling: ScalingRecord, n_in: int, n_out: int,
               hidden: list[int] | tuple[int, ...], prefix: str = "layers"
               ) -> tuple[list[np.ndarray], list[np.ndarray], dict[str, np.ndarray]]:
    """An MLP's weights (x @ W + b layout, (n_in_k, n_out_k)), biases and scaling from a
    verified folder, checked against its architecture."""
    folder = mf.path
    sc: dict[str, np.ndarray] = {}
    for key, n in (("x_mean", n_in), ("x_scale", n_in), ("y_mean", n_out), ("y_scale", n_out)):
        arr = np.asarray(getattr(scaling, key), dtype=np.float64)
        if arr.shape != (n,) or not np.isfinite(arr).all() or (key.endswith("scale") and (arr <= 0).any()):
            raise ModelFolderError(f"model folder {folder}: scaling.{key} must be {n} finite "
                                   f"numbers (scales > 0), got {arr.tolist()}")
        sc[key] = arr
    sizes = [n_in, *hidden, n_out]
    ws, bs = [], []
    for i, (a, b) in enumerate(zip(sizes[:-1], sizes[1:])):
        w, bias = mf.tensors.get(f"{prefix}.{i}.weight"), mf.tensors.get(f"{prefix}.{i}.bias")
        if w is None or bias is None or w.shape != (b, a) or bias.shape != (b,):
            raise ModelFolderError(f"model folder {folder}: layer {i} weights missing or not of "
                                   f"shape ({b}, {a}) as the architecture says")
        ws.append(np.ascontiguousarray(w.astype(np.float64).T))
        bs.append(bias.astype(np.float64))
    return ws, bs, sc
