"""Network architectures, feature columns and scaling for training.

numpy only. The encodings themselves live in :mod:`neckid.ik.encoding` and the
numpy forward pass in :mod:`neckid.ik.mlp` (serving needs both); this module
adds what only training needs.

* :func:`family_hidden_sizes`: the architecture families of thesis Section 5.4.2:
  symmetric 5, 10, ... up to the middle and back down, constant 25,
  alternating 10, 20, ...
* :func:`encode_inputs` / :func:`encode_outputs` / :func:`decode_outputs`: the
  columns a network sees, by dataset column name, through
  :func:`neckid.ik.encoding.encode_columns` (``raw`` feeds orientation in
  degrees as the thesis did, ``sincos`` its sine and cosine, ``tilt`` the tilt
  vector).
* :func:`fit_scaling`: standardisation fitted on the training data, stored in
  the model (a deviation from the thesis, which does not state its scaling;
  MLPs train badly on unscaled degrees).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from neckid.errors import ConfigError
from neckid.ik.encoding import decode_pose_columns, encode_columns, encoded_names
from neckid.ik.mlp import ACTIVATIONS as _MLP_ACTIVATIONS

__all__ = [
    "ACTIVATIONS",
    "POSE_COLUMNS",
    "MOTOR_COLUMNS",
    "family_hidden_sizes",
    "output_names",
    "encoded_input_names",
    "encoded_output_names",
    "encode_inputs",
    "encode_outputs",
    "decode_outputs",
    "fit_scaling",
]

#: The hidden-layer activations a network trains with: the keys of
#: :data:`neckid.ik.mlp.ACTIVATIONS` but the identity.
ACTIVATIONS = tuple(name for name in _MLP_ACTIVATIONS if name != "identity")
POSE_COLUMNS = ("inclination_deg", "orientation_deg")
MOTOR_COLUMNS = ("theta1_rad", "theta2_rad", "theta3_rad")
_FAMILY_WIDTH = {"constant": 25, "alternating": (10, 20), "symmetric_step": 5}


def family_hidden_sizes(family: str, depth: int) -> tuple[int, ...]:
    """Hidden layer sizes of an architecture family (thesis Section 5.4.2, Figs. 5.7-5.9).

    symmetric: 5, 10, ... rising by 5 to the middle, then falling by 5 (depth 10:
    5, 10, 15, 20, 25, 25, 20, 15, 10, 5; an odd depth has one middle layer);
    constant: 25 in every layer; alternating: 10, 20, 10, 20, ...
    """
    if isinstance(depth, bool) or not isinstance(depth, int) or depth < 1:
        raise ConfigError(f"model.depth: expected an integer >= 1, got {depth!r}")
    if family == "constant":
        return (25,) * depth
    if family == "alternating":
        return tuple(10 if i % 2 == 0 else 20 for i in range(depth))
    if family == "symmetric":
        up = [5 * (i + 1) for i in range((depth + 1) // 2)]
        return tuple(up + up[: depth // 2][::-1])
    raise ConfigError(f"model.family: expected symmetric, constant or alternating; got {family!r}")


# -- columns and encodings ----------------------------------------------------------------------
def output_names(direction: str) -> tuple[str, ...]:
    """The dataset columns a model predicts: motor angles (inverse) or the pose (forward)."""
    return MOTOR_COLUMNS if direction == "inverse" else POSE_COLUMNS


def encoded_input_names(inputs: Sequence[str], encoding: str) -> tuple[str, ...]:
    """The encoded column names (:func:`neckid.ik.encoding.encoded_names`)."""
    return encoded_names(inputs, encoding)


def encoded_output_names(direction: str, encoding: str) -> tuple[str, ...]:
    return encoded_names(output_names(direction), encoding)


def encode_inputs(x: np.ndarray, inputs: Sequence[str], encoding: str) -> np.ndarray:
    """Raw input columns (n, len(inputs)) in dataset units to network features."""
    return encode_columns(x, inputs, encoding)


def encode_outputs(y: np.ndarray, direction: str, encoding: str) -> np.ndarray:
    """Target columns (n, k) to network targets (a forward model's pose is encoded too)."""
    return encode_columns(y, output_names(direction), encoding)


def decode_outputs(t: np.ndarray, direction: str, encoding: str) -> np.ndarray:
    """Network outputs back to target columns (a forward model's pose in degrees)."""
    if direction == "forward":
        return decode_pose_columns(t, encoding)
    return t


def fit_scaling(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation per column (a constant column gets scale 1)."""
    z = np.asarray(z, dtype=np.float64)
    if z.shape[0] == 0:
        raise ConfigError("scaling: no training samples to fit the scaling on")
    mean = z.mean(axis=0)
    scale = z.std(axis=0)
    scale = np.where(scale > 1e-12 * np.maximum(1.0, np.abs(mean)), scale, 1.0)
    return mean, scale
