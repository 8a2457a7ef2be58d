"""Network architectures, feature encodings, scaling and the numpy forward pass.

numpy only (no torch): :mod:`neckid.ik.learned` serves trained models from here.

* :func:`family_hidden_sizes`: the architecture families of thesis Section 5.4.2
  (reference section 8): symmetric 5, 10, ... up to the middle and back down,
  constant 25, alternating 10, 20, ...
* :func:`encode_inputs` / :func:`decode_outputs`: the columns a network sees.
  Orientation is periodic (reference section 7); ``raw`` feeds it in degrees as
  the thesis did, ``sincos`` as its sine and cosine.
* :func:`fit_scaling`: standardisation fitted on the training data, stored in
  the model (a deviation from the thesis, which does not state its scaling;
  MLPs train badly on unscaled degrees).
* :class:`NumpyMLP`: a plain numpy forward pass of a trained network.
"""

from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from neckid.errors import ConfigError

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
    "activation_numpy",
    "fold_layers",
    "NumpyMLP",
]

ACTIVATIONS = ("tanh", "elu", "logistic", "relu")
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
    out: list[str] = []
    for name in inputs:
        if name == "orientation_deg" and encoding == "sincos":
            out += ["sin_orientation", "cos_orientation"]
        else:
            out.append(name)
    return tuple(out)


def encoded_output_names(direction: str, encoding: str) -> tuple[str, ...]:
    return encoded_input_names(output_names(direction), encoding)


def _encode(x: np.ndarray, names: Sequence[str], encoding: str) -> np.ndarray:
    cols = []
    for j, name in enumerate(names):
        c = x[:, j]
        if name == "orientation_deg":
            if encoding == "sincos":
                r = np.deg2rad(c)
                cols += [np.sin(r), np.cos(r)]
                continue
            c = np.mod(c, 360.0)
        cols.append(c)
    return np.stack(cols, axis=1)


def encode_inputs(x: np.ndarray, inputs: Sequence[str], encoding: str) -> np.ndarray:
    """Raw input columns (n, len(inputs)) in dataset units to network features.

    ``raw`` wraps orientation into [0, 360) deg; ``sincos`` replaces it by its
    sine and cosine.
    """
    x = np.asarray(x, dtype=np.float64)
    return _encode(x.reshape(len(x), len(inputs)), inputs, encoding)


def encode_outputs(y: np.ndarray, direction: str, encoding: str) -> np.ndarray:
    """Target columns (n, k) to network targets (forward + sincos: sin/cos of orientation)."""
    y = np.asarray(y, dtype=np.float64)
    names = output_names(direction)
    return _encode(y.reshape(len(y), len(names)), names, encoding)


def decode_outputs(t: np.ndarray, direction: str, encoding: str) -> np.ndarray:
    """Network outputs back to target columns (atan2 for a sin/cos orientation, deg in [0, 360))."""
    if direction == "forward" and encoding == "sincos":
        ori = np.mod(np.rad2deg(np.arctan2(t[:, 1], t[:, 2])), 360.0)
        return np.stack([t[:, 0], ori], axis=1)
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


# -- the numpy forward pass ---------------------------------------------------------------------
def activation_numpy(name: str):
    """In-place numpy activation ``f(x) -> x`` (x float array); Equations 5.1-5.3."""
    if name == "tanh":
        return lambda x: np.tanh(x, out=x)
    if name == "relu":
        return lambda x: np.maximum(x, 0.0, out=x)
    if name == "logistic":
        def logistic(x):
            np.negative(x, out=x)
            np.exp(x, out=x)
            x += 1.0
            return np.reciprocal(x, out=x)
        return logistic
    if name == "elu":
        def elu(x):  # max(x, 0) + min(expm1(x), 0), alpha = 1
            e = np.expm1(np.minimum(x, 0.0))
            np.maximum(x, 0.0, out=x)
            x += e
            return x
        return elu
    raise ConfigError(f"activation: expected one of {', '.join(ACTIVATIONS)}; got {name!r}")


def fold_layers(
    weights: Sequence[np.ndarray],
    biases: Sequence[np.ndarray],
    activation: str,
    x_mean: np.ndarray,
    x_scale: np.ndarray,
    y_mean: np.ndarray,
    y_scale: np.ndarray,
    input_gain: np.ndarray | None = None,
) -> tuple[list[np.ndarray], list[np.ndarray], str]:
    """Fold input gain and standardisation into the first layer and the output
    de-standardisation into the last, and turn a logistic net into a tanh net.

    Returns ``(weights, biases, activation)`` of an equivalent network on the
    unscaled features ``x / input_gain`` (float64). With logistic hidden units,
    ``sigmoid(z) = 0.5 + 0.5 tanh(z / 2)``: each hidden layer is halved and its
    consumer takes ``0.5 W`` and ``b + 0.5 W 1``, so the returned activation is
    ``tanh``, one ufunc per layer (exact up to rounding).
    """
    Ws = [np.array(w, dtype=np.float64) for w in weights]
    bs = [np.array(b, dtype=np.float64) for b in biases]
    gain = np.ones_like(x_scale) if input_gain is None else np.asarray(input_gain, float)
    # first layer: W (gain * x - mean) / scale + b
    Ws[0] = Ws[0] * (gain / x_scale)[None, :]
    bs[0] = bs[0] - (np.array(weights[0], dtype=np.float64) @ (x_mean / x_scale))
    # last layer: y = (W h + b) * y_scale + y_mean
    Ws[-1] = Ws[-1] * y_scale[:, None]
    bs[-1] = bs[-1] * y_scale + y_mean
    if activation == "logistic":
        for layer in range(len(Ws) - 1):
            Ws[layer] *= 0.5
            bs[layer] *= 0.5
            bs[layer + 1] = bs[layer + 1] + 0.5 * Ws[layer + 1].sum(axis=1)
            Ws[layer + 1] = 0.5 * Ws[layer + 1]
        activation = "tanh"
    return Ws, bs, activation


class NumpyMLP:
    """A trained network as numpy arrays: raw inputs in, raw outputs out.

    Args:
        weights: per layer, shape (n_out, n_in) (torch's ``Linear.weight`` layout).
        biases: per layer, shape (n_out,).
        activation: hidden-layer activation; the output layer is linear.
        scaling: ``x_mean``, ``x_scale``, ``y_mean``, ``y_scale`` of the encoded columns.
        inputs: raw input names; direction and orientation_encoding as in the config.
    """

    def __init__(self, weights: Sequence[np.ndarray], biases: Sequence[np.ndarray],
                 activation: str, scaling: Mapping[str, Any], inputs: Sequence[str],
                 direction: str, orientation_encoding: str) -> None:
        self.inputs = tuple(inputs)
        self.direction = direction
        self.orientation_encoding = orientation_encoding
        self.activation = activation
        self.scaling = {k: np.asarray(scaling[k], dtype=np.float64)
                        for k in ("x_mean", "x_scale", "y_mean", "y_scale")}
        self.weights, self.biases, act = fold_layers(
            weights, biases, activation, **self.scaling)
        self._act = activation_numpy(act)

    @property
    def n_params(self) -> int:
        return int(sum(w.size + b.size for w, b in zip(self.weights, self.biases)))

    def forward_features(self, z: np.ndarray) -> np.ndarray:
        """Encoded (unscaled) features (n, k) to encoded (unscaled) outputs, float64."""
        h = np.asarray(z, dtype=np.float64)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            h = h @ w.T
            h += b
            if i < last:
                self._act(h)
        return h

    def predict(self, x: np.ndarray, chunk: int = 8192) -> np.ndarray:
        """Raw inputs (n, len(inputs)) in dataset units to raw outputs (n, k)."""
        x = np.asarray(x, dtype=np.float64)
        x = x.reshape(len(x), -1) if x.size else x.reshape(0, len(self.inputs))
        out = []
        for s in range(0, max(len(x), 1), chunk):
            z = encode_inputs(x[s:s + chunk], self.inputs, self.orientation_encoding)
            t = self.forward_features(z)
            out.append(decode_outputs(t, self.direction, self.orientation_encoding))
        return np.concatenate(out, axis=0) if out else np.zeros((0, 0))

