"""A trained network served through the IK interface, with numpy alone.

:class:`LearnedIK` serves an ``mlp`` model folder (:mod:`neckid.ik.folder`:
weights in safetensors, ``config.json`` with architecture, scaling, geometry and
training domain) with :class:`neckid.ik.mlp.CompiledMLP`, the project's numpy
forward pass arranged for speed (thesis Chapter 5's MLP; Section 6.6 commands
the neck with it). No training library is imported here.

The features come from the pose in rad, as :meth:`InverseKinematics.motor_angles`
validates it: the unit gains (rad to the network's degrees,
:func:`neckid.ik.encoding.feature_gains_rad`), the standardisation and the
output scaling are folded into the first and last layers. The orientation
encodings are those of :mod:`neckid.ik.encoding`. ``batch_dtype="float32"``
trades about 1e-6 rad of accuracy for speed.

Deviation: the network is only as good as its training range; the model accepts
the neck's whole workspace, and :meth:`check_domain` warns (or refuses, strict)
outside the training domain the folder records.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from neckid.errors import ConfigError
from neckid.ik.base import InverseKinematics
from neckid.ik.domain import TrainingDomain
from neckid.ik.encoding import encoded_names, feature_gains_rad, fill_pose_features_rad
from neckid.ik.folder import ModelFolderError, folder_geometry, mlp_layers
from neckid.ik.mlp import CompiledMLP, fold_affine
from neckid.necks.geometry import NeckGeometry

__all__ = ["LearnedIK"]


class LearnedIK(InverseKinematics):
    """An inverse MLP from a model folder, evaluated with numpy.

    Build it with :meth:`load` (or :func:`neckid.ik.load_model`); the
    constructor takes the verified pieces.

    Args:
        architecture: the folder's ``architecture`` (inputs, encoding, hidden, activation).
        weights, biases: per layer, ``x @ W + b`` layout ((n_in, n_out) and (n_out,)).
        scaling: ``x_mean``, ``x_scale``, ``y_mean``, ``y_scale`` of the encoded columns.
        geometry: the neck it serves (already checked against the folder).
        checksum: the folder's checksum (the model id).
        training_domain: what it was trained on, or None.
        batch_dtype: ``"float64"`` (default, equal to the torch model to ~1e-12)
            or ``"float32"`` (faster batches).
    """

    model_kind = "mlp"

    def __init__(self, architecture: dict[str, Any], weights: list[np.ndarray],
                 biases: list[np.ndarray], scaling: dict[str, np.ndarray],
                 geometry: NeckGeometry, checksum: str,
                 training_domain: TrainingDomain | None = None,
                 batch_dtype: str = "float64", path: Path | None = None,
                 info: dict[str, Any] | None = None) -> None:
        if architecture.get("direction") != "inverse":
            raise ModelFolderError(
                f"model folder {path}: a {architecture.get('direction')!r} model (motor angles to "
                f"pose) is not an IK")
        if batch_dtype not in ("float64", "float32"):
            raise ConfigError(f"batch_dtype: expected float64 or float32, got {batch_dtype!r}")
        super().__init__(geometry)
        inputs = tuple(architecture["inputs"])
        if inputs[:2] != ("inclination_deg", "orientation_deg") or not set(inputs[2:]) <= {"payload_kg"}:
            raise ModelFolderError(f"model folder {path}: inputs {list(inputs)}: an IK network takes "
                                   f"inclination_deg, orientation_deg[, payload_kg]")
        self.payload_aware = "payload_kg" in inputs  # per folder: whether payload is an input
        self.training_domain = training_domain
        self.architecture = dict(architecture)
        self.path = path
        self._info = dict(info or {})
        self._checksum = checksum
        self._encoding = architecture["orientation_encoding"]
        ws, bs = fold_affine(weights, biases, **scaling,
                             input_gain=feature_gains_rad(inputs, self._encoding))
        self._net = CompiledMLP(ws, bs, architecture["activation"], batch_dtype=batch_dtype)
        self._n_in = self._net.n_in
        self._batch_dtype = np.dtype(batch_dtype)
        # InverseKinematics.motor_angles calls it for one pose (an instance attribute:
        # no bound method is made per call), unless a subclass brings its own
        if type(self)._motor_angles_one is InverseKinematics._motor_angles_one:
            self._motor_angles_one = self._single_pose()

    # -- loading -------------------------------------------------------------------------------
    @classmethod
    def from_folder(cls, mf, geometry: NeckGeometry | None = None,
                    batch_dtype: str = "float64") -> LearnedIK:
        """From a verified ``mlp`` folder (:func:`neckid.ik.folder.read_model_folder`)."""
        rec = mf.record
        arch = rec.architecture
        n_in = len(encoded_names(arch.inputs, arch.orientation_encoding))
        if list(encoded_names(arch.inputs, arch.orientation_encoding)) != arch.encoded_inputs:
            raise ModelFolderError(f"model folder {mf.path}: encoded_inputs {arch.encoded_inputs} do "
                                   f"not follow from inputs {arch.inputs} and encoding "
                                   f"{arch.orientation_encoding!r}")
        ws, bs, sc = mlp_layers(mf, rec.scaling, n_in, len(arch.encoded_outputs), arch.hidden)
        dom = (None if rec.training_domain is None
               else TrainingDomain.from_dict(rec.training_domain.model_dump()))
        info = {"format_version": rec.format_version, "metrics": rec.metrics,
                "dataset_manifest_hash": None if dom is None else dom.dataset_manifest_hash}
        return cls(arch.model_dump(), ws, bs, sc, folder_geometry(mf, geometry), rec.checksum,
                   dom, batch_dtype=batch_dtype, path=mf.path, info=info)

    # -- the single-pose path ------------------------------------------------------------------
    def _single_pose(self):
        """:meth:`_motor_angles_one` for this folder's encoding and inputs.

        The features of :func:`neckid.ik.encoding.fill_pose_features_rad` computed in
        floats (``math.sin``/``math.cos`` are the C library's functions, as numpy's
        float64 ufuncs are on the platforms tested: the single-pose test compares
        the features with the batch path's bit for bit) and handed to
        :meth:`~neckid.ik.mlp.CompiledMLP.forward_one_of`, which writes them into the
        net's input buffer and runs it under the net's lock. Raw features are the
        pose itself: the net's function is the model's (it ignores a payload past
        its inputs), one call per pose.
        """
        forward = self._net.forward_one_of
        enc, with_payload = self._encoding, self.payload_aware
        cos, sin = math.cos, math.sin
        if enc == "raw":  # the orientation arrives wrapped into [0, 2 pi)
            return forward
        if enc == "sincos":
            if with_payload:
                return lambda a, b, p: forward(a, sin(b), cos(b), p)
            return lambda a, b, p: forward(a, sin(b), cos(b))
        # tilt: the same two products as fill_pose_features_rad, in its order
        if with_payload:
            return lambda a, b, p: forward(cos(b) * a, sin(b) * a, p)
        return lambda a, b, p: forward(cos(b) * a, sin(b) * a)

    # -- the batch path ------------------------------------------------------------------------
    def _motor_angles(self, inclination_rad: np.ndarray, orientation_rad: np.ndarray,
                      payload_kg: np.ndarray) -> np.ndarray:
        enc, with_payload = self._encoding, self.payload_aware

        def fill(s: int, e: int, xrows: np.ndarray) -> None:
            fill_pose_features_rad(xrows, inclination_rad[s:e], orientation_rad[s:e],
                                   None if payload_kg is None else payload_kg[s:e], enc,
                                   with_payload)

        return self._net.forward_filled(inclination_rad.shape[0], fill)

    # -- self-description ----------------------------------------------------------------------
    @property
    def model_id(self) -> str:
        """The folder checksum (SHA-256 over weights and config)."""
        return self._checksum

    def _describe_extra(self) -> dict[str, Any]:
        arch = self.architecture
        return {
            "folder": str(self.path) if self.path is not None else None,
            "hidden": list(arch["hidden"]),
            "activation": arch["activation"],
            "orientation_encoding": arch["orientation_encoding"],
            "batch_dtype": self._batch_dtype.name,
            **self._info,
        }

    def __repr__(self) -> str:
        arch = self.architecture
        return (f"LearnedIK(neck={self.geometry.name!r}, hidden={tuple(arch['hidden'])}, "
                f"activation={arch['activation']!r}, id={self._checksum[:12]})")
