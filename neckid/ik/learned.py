"""A trained network served through the IK interface, with numpy alone.

:class:`LearnedIK` loads a model folder (:mod:`neckid.models.folder`: weights in
safetensors, ``config.json`` with architecture, scaling, geometry id and
checksum), verifies it, and computes the motor angles with a plain numpy
forward pass (thesis Chapter 5's MLP; Section 6.6 commands the neck with it).
torch is never imported here.

Speed: the input gain (rad to the network's degrees), the standardisation and
the output scaling are folded into the first and last layers. One pose
(:meth:`_motor_angles_one`) runs one ``np.dot`` into a preallocated buffer and
one in-place activation per layer, with the bias folded into an augmented
weight matrix. Batches run in chunks that fit the cache; tanh and logistic
layers are computed there as ``1 / (1 + exp(z))`` with the factors folded into
the weights (numpy's float64 ``exp`` is vectorised, its ``tanh`` is not), which
is exact up to rounding. ``batch_dtype="float32"`` trades about 1e-6 rad of
accuracy for speed.

Deviation: the network is only as good as its training range; the model accepts
the neck's whole workspace, and ``describe().extra["training_range"]`` says what
it saw.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from neckid.errors import ConfigError
from neckid.ik.base import InverseKinematics
from neckid.models.features import fold_layers
from neckid.models.folder import (
    MLP_REQUIRED_KEYS,
    ModelFolderError,
    _check_mlp,
    read_model_folder,
)
from neckid.models.registry import load_model
from neckid.necks.geometry import NeckGeometry

__all__ = ["LearnedIK", "load_model"]

_TWO_PI = 2.0 * math.pi
_DEG = 180.0 / math.pi
_CHUNK = 2048


def _sigmoid_form(ws: list[np.ndarray], bs: list[np.ndarray], activation: str):
    """Rewrite a tanh net (logistic nets arrive as tanh nets) so every hidden unit is
    ``u = 1 / (1 + exp(z))``: tanh(s) = 1 - 2 / (1 + exp(2 s)); the 2 goes into the
    layer, the ``1 - 2 u`` into its consumer."""
    if activation != "tanh":
        return ws, bs
    ws, bs = [w.copy() for w in ws], [b.copy() for b in bs]
    for layer in range(len(ws) - 1):
        ws[layer] *= 2.0
        bs[layer] *= 2.0
        bs[layer + 1] = bs[layer + 1] + ws[layer + 1].sum(axis=1)
        ws[layer + 1] = -2.0 * ws[layer + 1]
    return ws, bs


class LearnedIK(InverseKinematics):
    """An inverse MLP from a model folder, evaluated with numpy.

    Build it with :meth:`load`; the constructor takes the verified pieces.

    Args:
        folder_config: the verified ``config.json``.
        weights, biases: per layer (n_out, n_in) and (n_out,), float64.
        scaling: ``x_mean``, ``x_scale``, ``y_mean``, ``y_scale`` arrays.
        geometry: the neck it serves (already checked against the folder).
        batch_dtype: ``"float64"`` (default, equal to the torch model to ~1e-12)
            or ``"float32"`` (faster batches).
    """

    model_kind = "mlp"
    payload_aware = False

    def __init__(self, folder_config: dict[str, Any], weights: list[np.ndarray],
                 biases: list[np.ndarray], scaling: dict[str, np.ndarray],
                 geometry: NeckGeometry, batch_dtype: str = "float64",
                 path: Path | None = None) -> None:
        arch = folder_config["architecture"]
        if arch.get("direction") != "inverse":
            raise ModelFolderError(
                f"model folder {path}: a {arch.get('direction')!r} model (motor angles to pose) "
                f"is not an IK; load it with neckid.models.folder.load_numpy_model")
        if batch_dtype not in ("float64", "float32"):
            raise ConfigError(f"batch_dtype: expected float64 or float32, got {batch_dtype!r}")
        inputs = tuple(arch["inputs"])
        pay_aware = "payload_kg" in inputs
        rng = folder_config.get("training_range") or {}
        pay_max = 5.0
        if pay_aware and rng.get("payload_kg") and rng["payload_kg"][1] > 0:
            pay_max = float(rng["payload_kg"][1])
        super().__init__(geometry, payload_max_kg=pay_max)
        self.payload_aware = pay_aware  # per model: the folder says whether payload is an input
        self.config = folder_config
        self.path = path
        self.architecture = arch
        self._checksum = folder_config["checksum"]
        self._encoding = arch["orientation_encoding"]
        # encoded input columns as functions of (inclination rad, orientation rad, payload kg)
        gain = []
        for name in arch["encoded_inputs"]:
            gain.append(_DEG if name in ("inclination_deg", "orientation_deg") else 1.0)
        ws, bs, act = fold_layers(weights, biases, arch["activation"], scaling["x_mean"],
                                  scaling["x_scale"], scaling["y_mean"], scaling["y_scale"],
                                  input_gain=np.array(gain))
        self._act_name = act
        self._n_in = ws[0].shape[1]
        self._build_single(ws, bs, act)
        self._batch_dtype = np.dtype(batch_dtype)
        if self._batch_dtype == np.float64:
            bw, bb = _sigmoid_form(ws, bs, act)
            self._batch_act = "sigmoid-exp" if act == "tanh" else act
        else:
            bw, bb = ws, bs
            self._batch_act = act
        self._batch_wt = [np.ascontiguousarray(w.T, dtype=self._batch_dtype) for w in bw]
        self._batch_b = [np.asarray(b, dtype=self._batch_dtype) for b in bb]

    # -- loading -------------------------------------------------------------------------------
    @classmethod
    def load(cls, folder: str | Path, geometry: NeckGeometry | None = None,
             batch_dtype: str = "float64") -> "LearnedIK":
        """Load and verify a model folder.

        Args:
            folder: a folder written by :func:`neckid.models.folder.export_model`.
            geometry: the neck to serve; None takes the preset the folder names.
                Either way the geometry's SHA-256 must equal the folder's.

        Raises:
            ModelFolderError: unknown format version, missing scaling, changed
                weights or config (checksum), or another neck or geometry.
        """
        folder = Path(folder)
        if geometry is None:
            mf = read_model_folder(folder, None, required_keys=MLP_REQUIRED_KEYS)
            from neckid.necks import get_neck

            name = mf.config["geometry"].get("name")
            try:
                geometry = get_neck(name)
            except Exception as exc:  # the preset is gone or broken
                raise ModelFolderError(f"model folder {folder}: trained for neck {name!r}, which "
                                       f"cannot be loaded here ({exc}); pass geometry=") from None
        mf = read_model_folder(folder, geometry, required_keys=MLP_REQUIRED_KEYS)
        if mf.model_kind != cls.model_kind:
            raise ModelFolderError(f"model folder {folder}: model_kind {mf.model_kind!r}, "
                                   f"LearnedIK serves {cls.model_kind!r} (use load_model)")
        ws, bs, sc = _check_mlp(mf)
        return cls(mf.config, ws, bs, sc, geometry, batch_dtype=batch_dtype, path=folder)

    # -- the single-pose path ------------------------------------------------------------------
    def _build_single(self, ws: list[np.ndarray], bs: list[np.ndarray], act: str) -> None:
        # x = [features..., 1]; each hidden buffer = [units..., 1]: the bias is a column of W.
        self._x = np.zeros(self._n_in + 1)
        self._x[-1] = 1.0
        plan = []
        prev = self._x
        for w, b in zip(ws[:-1], bs[:-1]):
            h = np.ones(w.shape[0] + 1)
            plan.append((np.ascontiguousarray(np.hstack([w, b[:, None]])), prev, h[:-1]))
            prev = h
        self._plan = plan
        self._last = (np.ascontiguousarray(np.hstack([ws[-1], bs[-1][:, None]])), prev)
        self._out = np.zeros(ws[-1].shape[0])
        self._tmp = [np.zeros(w.shape[0]) for w in ws[:-1]]

    def _motor_angles_one(self, inclination_rad: float, orientation_rad: float,
                          payload_kg: float) -> tuple[float, float, float]:
        x = self._x
        x[0] = inclination_rad
        if self._encoding == "sincos":
            x[1] = math.sin(orientation_rad)
            x[2] = math.cos(orientation_rad)
            if self.payload_aware:
                x[3] = payload_kg
        else:
            x[1] = orientation_rad % _TWO_PI
            if self.payload_aware:
                x[2] = payload_kg
        dot = np.dot
        act = self._act_name
        if act == "tanh":
            tanh = np.tanh
            for w, inp, h in self._plan:
                dot(w, inp, out=h)
                tanh(h, out=h)
        elif act == "relu":
            for w, inp, h in self._plan:
                dot(w, inp, out=h)
                np.maximum(h, 0.0, out=h)
        else:  # elu = max(h, 0) + expm1(min(h, 0))
            for (w, inp, h), t in zip(self._plan, self._tmp):
                dot(w, inp, out=h)
                np.minimum(h, 0.0, out=t)
                np.expm1(t, out=t)
                np.maximum(h, 0.0, out=h)
                h += t
        w, inp = self._last
        dot(w, inp, out=self._out)
        return tuple(self._out.tolist())  # type: ignore[return-value]

    # -- the batch path ------------------------------------------------------------------------
    def _motor_angles(self, inclination_rad: np.ndarray, orientation_rad: np.ndarray,
                      payload_kg: np.ndarray) -> np.ndarray:
        n = inclination_rad.shape[0]
        dt = self._batch_dtype
        out = np.empty((n, 3), dtype=dt)
        if n == 0:
            return out.astype(np.float64)
        c = min(_CHUNK, n)
        x = np.empty((c, self._n_in), dtype=dt)
        bufs = [np.empty((c, w.shape[1]), dtype=dt) for w in self._batch_wt[:-1]]
        tmp = np.empty((c, max((w.shape[1] for w in self._batch_wt[:-1]), default=1)), dtype=dt)
        sincos = self._encoding == "sincos"
        pay_col = (3 if sincos else 2) if self.payload_aware else None
        act = self._batch_act
        wts, bss = self._batch_wt, self._batch_b
        with np.errstate(over="ignore"):
            for s in range(0, n, c):
                e = min(s + c, n)
                m = e - s
                xm = x[:m]
                xm[:, 0] = inclination_rad[s:e]
                ori = orientation_rad[s:e]
                if sincos:
                    xm[:, 1] = np.sin(ori)
                    xm[:, 2] = np.cos(ori)
                else:
                    xm[:, 1] = np.mod(ori, _TWO_PI)
                if pay_col is not None:
                    xm[:, pay_col] = payload_kg[s:e]
                h = xm
                for w, b, buf in zip(wts[:-1], bss[:-1], bufs):
                    z = buf[:m]
                    np.matmul(h, w, out=z)
                    z += b
                    if act == "sigmoid-exp":
                        np.exp(z, out=z)
                        z += 1.0
                        np.reciprocal(z, out=z)
                    elif act == "tanh":
                        np.tanh(z, out=z)
                    elif act == "relu":
                        np.maximum(z, 0.0, out=z)
                    else:
                        t = tmp[:m, : z.shape[1]]
                        np.minimum(z, 0.0, out=t)
                        np.expm1(t, out=t)
                        np.maximum(z, 0.0, out=z)
                        z += t
                    h = z
                o = out[s:e]
                np.matmul(h, wts[-1], out=o)
                o += bss[-1]
        return out if dt == np.float64 else out.astype(np.float64)

    # -- self-description ----------------------------------------------------------------------
    @property
    def model_id(self) -> str:
        """The folder checksum (SHA-256 over weights and config)."""
        return self._checksum

    def _describe_extra(self) -> dict[str, Any]:
        arch = self.architecture
        return {
            "folder": str(self.path) if self.path is not None else None,
            "format_version": self.config.get("format_version"),
            "hidden": list(arch["hidden"]),
            "activation": arch["activation"],
            "orientation_encoding": arch["orientation_encoding"],
            "dataset_manifest_hash": self.config.get("dataset_manifest_hash"),
            "metrics": self.config.get("metrics"),
            "training_range": self.config.get("training_range"),
            "batch_dtype": self._batch_dtype.name,
        }

    def __repr__(self) -> str:
        arch = self.architecture
        return (f"LearnedIK(neck={self.geometry.name!r}, hidden={tuple(arch['hidden'])}, "
                f"activation={arch['activation']!r}, id={self._checksum[:12]})")
