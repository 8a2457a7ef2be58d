"""How a network sees a pose: the orientation encodings, in one place.

Orientation is periodic and meaningless at zero inclination (thesis Section 4.2:
at alpha = 0 every beta is the same pose). Three encodings of (alpha, beta):

``raw``
    inclination and orientation in degrees, orientation wrapped into [0, 360),
    as the thesis fed them (Section 5.3.2). Discontinuous at 0 = 360 deg.
``sincos``
    inclination in degrees, then sin and cos of the orientation: periodic, but
    still a different input for every beta at alpha = 0.
``tilt``
    the tilt vector (alpha cos beta, alpha sin beta), alpha in degrees: the
    projection of the tip direction's tilt on the base plane. Continuous
    everywhere, zero inclination included, where every beta maps to (0, 0).

:func:`encode_columns` encodes named dataset columns (inputs of inverse models,
targets of forward models); :func:`encode_pose` encodes poses given as arrays;
:func:`decode_pose_columns` turns a network's pose outputs back into degrees.
:func:`pose_features_rad` is the serving form of :func:`encode_pose`: the same
features from validated poses in rad, with the degree factor
(:func:`feature_gains_rad`) left to be folded into the network's first layer.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike

from neckid.errors import ConfigError
from neckid.units import RAD2DEG, wrap_deg

__all__ = [
    "ENCODINGS",
    "check_encoding",
    "encoded_names",
    "encode_columns",
    "encode_pose",
    "decode_pose_columns",
    "feature_gains_rad",
    "pose_features_rad",
    "fill_pose_features_rad",
]

ENCODINGS = ("raw", "sincos", "tilt")

_POSE = ("inclination_deg", "orientation_deg")


def check_encoding(encoding: str) -> str:
    if encoding not in ENCODINGS:
        raise ConfigError(f"orientation_encoding: expected one of {', '.join(ENCODINGS)}; "
                          f"got {encoding!r}")
    return encoding


def encoded_names(names: Sequence[str], encoding: str) -> tuple[str, ...]:
    """Column names after encoding (``tilt`` needs both pose columns, next to each other)."""
    check_encoding(encoding)
    names = tuple(names)
    out: list[str] = []
    for name in names:
        if name == "orientation_deg" and encoding == "sincos":
            out += ["sin_orientation", "cos_orientation"]
        elif name == "inclination_deg" and encoding == "tilt":
            _tilt_pair(names)
            out += ["tilt_x_deg", "tilt_y_deg"]
        elif name == "orientation_deg" and encoding == "tilt":
            _tilt_pair(names)
            continue
        else:
            out.append(name)
    return tuple(out)


def _tilt_pair(names: Sequence[str]) -> int:
    names = list(names)
    if "inclination_deg" not in names or "orientation_deg" not in names:
        raise ConfigError(f"orientation_encoding tilt: needs inclination_deg and orientation_deg, "
                          f"got {names}")
    j = names.index("inclination_deg")
    if names.index("orientation_deg") != j + 1:
        raise ConfigError(f"orientation_encoding tilt: orientation_deg must follow inclination_deg, "
                          f"got {names}")
    return j


def encode_columns(x: ArrayLike, names: Sequence[str], encoding: str) -> np.ndarray:
    """Columns ``names`` of ``x`` (n, len(names)) in dataset units to encoded features, float64."""
    check_encoding(encoding)
    names = tuple(names)
    x = np.asarray(x, dtype=np.float64).reshape(-1, len(names))
    cols: list[np.ndarray] = []
    for j, name in enumerate(names):
        c = x[:, j]
        if name == "orientation_deg":
            if encoding == "tilt":
                _tilt_pair(names)
                continue
            w = wrap_deg(c, name)
            if encoding == "sincos":
                r = np.deg2rad(w)
                cols += [np.sin(r), np.cos(r)]
                continue
            c = w
        elif name == "inclination_deg" and encoding == "tilt":
            r = np.deg2rad(wrap_deg(x[:, _tilt_pair(names) + 1], "orientation_deg"))
            cols += [c * np.cos(r), c * np.sin(r)]
            continue
        cols.append(c)
    return np.stack(cols, axis=1) if cols else np.zeros((x.shape[0], 0))


def encode_pose(inclination_deg: ArrayLike, orientation_deg: ArrayLike, payload_kg: ArrayLike | None,
                encoding: str, with_payload: bool) -> np.ndarray:
    """Poses (n,) in degrees (and payloads in kg) to the features (n, k) an IK network takes."""
    inc = np.atleast_1d(np.asarray(inclination_deg, dtype=np.float64))
    ori = np.atleast_1d(np.asarray(orientation_deg, dtype=np.float64))
    n = max(inc.size, ori.size)
    cols = [np.broadcast_to(inc, (n,)), np.broadcast_to(ori, (n,))]
    names = list(_POSE)
    if with_payload:
        pay = np.zeros(n) if payload_kg is None else np.atleast_1d(np.asarray(payload_kg, float))
        cols.append(np.broadcast_to(pay, (n,)))
        names.append("payload_kg")
    return encode_columns(np.stack(cols, axis=1), names, encoding)


def decode_pose_columns(t: np.ndarray, encoding: str) -> np.ndarray:
    """A forward network's encoded pose outputs (n, k) to (inclination_deg, orientation_deg).

    ``sincos``: atan2 of (sin, cos); ``tilt``: the vector's length and angle.
    Orientation is in [0, 360) deg.
    """
    check_encoding(encoding)
    t = np.asarray(t, dtype=np.float64)
    if encoding == "sincos":
        ori = np.mod(np.rad2deg(np.arctan2(t[:, 1], t[:, 2])), 360.0)
        return np.stack([t[:, 0], ori], axis=1)
    if encoding == "tilt":
        inc = np.hypot(t[:, 0], t[:, 1])
        ori = np.mod(np.rad2deg(np.arctan2(t[:, 1], t[:, 0])), 360.0)
        return np.stack([inc, ori], axis=1)
    return t


def feature_gains_rad(names: Sequence[str], encoding: str) -> np.ndarray:
    """Per encoded feature, the factor from the value computed in rad to the network's unit.

    The IK computes features from poses in rad (Poses); a network trained on
    degrees takes ``RAD2DEG`` times them: inclination, raw orientation and both
    tilt components; sin/cos and payload are unit-free or kg.
    """
    out = []
    for name in encoded_names(names, encoding):
        out.append(RAD2DEG if name in ("inclination_deg", "orientation_deg", "tilt_x_deg",
                                       "tilt_y_deg") else 1.0)
    return np.array(out)


def pose_features_rad(inclination_rad: np.ndarray, orientation_rad: np.ndarray,
                      payload_kg: np.ndarray | None, encoding: str, with_payload: bool,
                      dtype=np.float64) -> np.ndarray:
    """:func:`encode_pose` divided by :func:`feature_gains_rad`, from poses in rad.

    ``orientation_rad`` must already be wrapped into [0, 2 pi) (as
    :func:`neckid.ik.base.validate_poses` returns it); the result, of shape (n, k),
    has ``dtype``.
    """
    n = inclination_rad.shape[0]
    k = {"raw": 2, "sincos": 3, "tilt": 2}[check_encoding(encoding)] + int(with_payload)
    x = np.empty((n, k), dtype=dtype)
    fill_pose_features_rad(x.T, inclination_rad, orientation_rad, payload_kg, encoding, with_payload)
    return x


def fill_pose_features_rad(xrows: np.ndarray, inclination_rad: np.ndarray,
                           orientation_rad: np.ndarray, payload_kg: np.ndarray | None,
                           encoding: str, with_payload: bool) -> None:
    """:func:`pose_features_rad` written feature-major into ``xrows`` (k, n), in place.

    The form :meth:`neckid.ik.mlp.CompiledMLP.forward_filled` takes, chunk by chunk,
    with no temporary array (sin and cos are written into their rows, tilt scales
    them there).
    """
    if encoding == "tilt":
        np.cos(orientation_rad, out=xrows[0])
        np.multiply(xrows[0], inclination_rad, out=xrows[0])
        np.sin(orientation_rad, out=xrows[1])
        np.multiply(xrows[1], inclination_rad, out=xrows[1])
    elif encoding == "sincos":
        xrows[0] = inclination_rad
        np.sin(orientation_rad, out=xrows[1])
        np.cos(orientation_rad, out=xrows[2])
    else:
        xrows[0] = inclination_rad
        xrows[1] = orientation_rad
    if with_payload:
        xrows[-1] = 0.0 if payload_kg is None else payload_kg
