"""Hybrid IK: the calibrated analytical model plus a learned residual (inference).

    theta(pose) = theta_calibrated(pose) + MLP(pose)

The analytical part carries the physics (and extrapolates like it); a small MLP
adds what is left, the residual motor angles theta_measured - theta_calibrated,
on standardised features (:mod:`neckid.ik.encoding`; sin/cos of the orientation
by default; payload as an input when ``payload_input``). Not in the thesis: a
neckid model kind that builds on its Section 4.2 model and Chapter 5 networks.

This module serves the model with numpy alone (:func:`neckid.ik.mlp.mlp_forward`);
the residual is trained by :mod:`neckid.models.train_hybrid`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Annotated, Any, Literal, Mapping, Sequence

import numpy as np
from pydantic import Field

from neckid.configio import Bool, Float, Int, NonNegFloat, PosInt, schema
from neckid.errors import ConfigError
from neckid.ik.base import InverseKinematics
from neckid.ik.calibrated import CalibratedAnalyticalIK, CalibrationParams, calibrated_motor_angles
from neckid.ik.domain import TrainingDomain
from neckid.ik.encoding import ENCODINGS, encoded_names, feature_gains_rad, pose_features_rad
from neckid.ik.mlp import ACTIVATIONS, fold_affine, mlp_forward
from neckid.necks.geometry import Workspace

__all__ = ["MODEL_KIND", "RESIDUAL_ACTIVATIONS", "ResidualConfig", "ResidualNet", "HybridIK"]

MODEL_KIND = "hybrid-cc"


#: The hidden layers' activations of a residual network (the output layer is linear).
RESIDUAL_ACTIVATIONS = tuple(k for k in ACTIVATIONS if k != "identity")


@schema
class ResidualConfig:
    """The residual network and its training (a small MLP; Adam; grouped early stopping).

    Validated by the project's config schema (:func:`neckid.configio.schema`): strict
    types, unknown keys refused, one-line errors naming the key, the value and the rule.
    """

    hidden: Annotated[tuple[Annotated[Int, Field(ge=1, le=4096)], ...],
                      Field(min_length=1, max_length=100)] = (32, 32)
    activation: Literal[RESIDUAL_ACTIVATIONS] = "tanh"  # type: ignore[valid-type]
    orientation_encoding: Literal[ENCODINGS] = "sincos"  # type: ignore[valid-type]
    payload_input: Bool = False
    weight_decay: NonNegFloat = 1e-3
    learning_rate: Annotated[Float, Field(gt=0.0, le=10.0)] = 3e-3
    epochs: PosInt = 300
    batch_size: PosInt = 256
    patience: PosInt = 30
    val_fraction: Annotated[Float, Field(gt=0.0, lt=1.0)] = 0.2
    seed: Annotated[Int, Field(ge=0, le=2**32 - 1)] = 0

    @property
    def inputs(self) -> tuple[str, ...]:
        base = ("inclination_deg", "orientation_deg")
        return base + (("payload_kg",) if self.payload_input else ())

    @property
    def encoded_inputs(self) -> tuple[str, ...]:
        return encoded_names(self.inputs, self.orientation_encoding)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d


@dataclass(frozen=True)
class ResidualNet:
    """The residual MLP's parameters: ``x @ W + b`` layout on the standardised features."""

    weights: Sequence[np.ndarray]
    biases: Sequence[np.ndarray]
    scaling: Mapping[str, np.ndarray]

    @property
    def n_params(self) -> int:
        return int(sum(np.size(w) + np.size(b) for w, b in zip(self.weights, self.biases)))


class HybridIK(InverseKinematics):
    """Calibrated analytical IK + learned residual (see the module docstring).

    Args:
        base: the fitted :class:`CalibratedAnalyticalIK`.
        residual: the trained :class:`ResidualNet` (None: zero residual).
        config: the residual's :class:`ResidualConfig`.
        history: the training's loss history (kept for reports).
        training_domain: what it was trained on (None: unknown).
    """

    model_kind = MODEL_KIND

    def __init__(self, base: CalibratedAnalyticalIK, residual: ResidualNet | None,
                 config: ResidualConfig, history: list[dict[str, float]] | None = None,
                 workspace: Workspace | None = None,
                 training_domain: TrainingDomain | None = None) -> None:
        super().__init__(base.geometry, workspace if workspace is not None else base.workspace)
        self.base = base
        self.residual = residual
        self.config = config
        self.payload_aware = config.payload_input
        self.history = history or []
        self.training_domain = training_domain if training_domain is not None else base.training_domain
        self._folded = None
        if residual is not None:
            self._folded = fold_affine(
                residual.weights, residual.biases, **{k: np.asarray(v, float) for k, v in residual.scaling.items()},
                input_gain=feature_gains_rad(config.inputs, config.orientation_encoding))

    def _motor_angles(self, alpha, beta, payload):
        out = calibrated_motor_angles(alpha, beta, self.base.params)
        if self._folded is not None:
            x = pose_features_rad(alpha, beta, payload, self.config.orientation_encoding,
                                  self.config.payload_input)
            out = out + mlp_forward(x, *self._folded, self.config.activation)
        return out

    def _describe_extra(self) -> dict[str, Any]:
        return {"base": self.base.params.to_dict(), "residual": self.config.to_dict()}

    @property
    def model_id(self) -> str:
        """Kind, neck and a SHA-256 over the calibration and the residual's weights."""
        import hashlib
        import json

        h = hashlib.sha256(json.dumps(self.base.params.to_dict(), sort_keys=True).encode())
        if self.residual is not None:
            for w, b in zip(self.residual.weights, self.residual.biases):
                h.update(np.ascontiguousarray(w, float).tobytes())
                h.update(np.ascontiguousarray(b, float).tobytes())
        return f"{MODEL_KIND}:{self.geometry.name}:{h.hexdigest()[:12]}"

    @property
    def n_params(self) -> int:
        return (0 if self.residual is None else self.residual.n_params) + 7

    # -- model folder -----------------------------------------------------------------------
    def export(self, folder: str | Path, metrics: Mapping[str, Any] | None = None) -> Path:
        """Write a model folder (the residual's weights in safetensors, torch layout)."""
        from neckid.ik.folder import write_model_folder

        if self.residual is None:
            raise ConfigError("HybridIK.export: no residual network to export")
        tensors = {}
        for i, (w, b) in enumerate(zip(self.residual.weights, self.residual.biases)):
            tensors[f"layers.{i}.weight"] = np.ascontiguousarray(np.asarray(w, float).T)
            tensors[f"layers.{i}.bias"] = np.asarray(b, float)
        body = {"base": {"params": self.base.params.to_dict(), "fit": self.base.fit_info},
                "residual": self.config.to_dict(),
                "scaling": {k: np.asarray(v, float).tolist() for k, v in self.residual.scaling.items()},
                "n_layers": len(self.residual.weights)}
        return write_model_folder(folder, MODEL_KIND, body, tensors, self.geometry,
                                  training_domain=self.training_domain, metrics=metrics)

    @classmethod
    def from_folder(cls, mf, geometry=None, **kwargs: Any) -> "HybridIK":
        from neckid.ik.folder import ModelFolderError, folder_geometry, mlp_layers

        rec = mf.record
        geometry = folder_geometry(mf, geometry)
        try:
            cfg = ResidualConfig(**rec.residual)
        except (TypeError, ConfigError) as exc:
            raise ModelFolderError(f"model folder {mf.path}: residual: {exc}") from None
        if rec.n_layers != len(cfg.hidden) + 1:
            raise ModelFolderError(f"model folder {mf.path}: n_layers {rec.n_layers} does not match "
                                   f"residual.hidden {list(cfg.hidden)}")
        ws, bs, sc = mlp_layers(mf, rec.scaling, len(cfg.encoded_inputs), 3, cfg.hidden)
        if "params" not in rec.base:
            raise ModelFolderError(f"model folder {mf.path}: base.params missing")
        dom = (None if rec.training_domain is None
               else TrainingDomain.from_dict(rec.training_domain.model_dump()))
        base = CalibratedAnalyticalIK(geometry, CalibrationParams.from_dict(rec.base["params"]),
                                      fit_info=rec.base.get("fit"))
        base.training_domain = dom
        return cls(base, ResidualNet(ws, bs, sc), cfg, training_domain=dom)
