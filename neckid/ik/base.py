"""The one inverse-kinematics interface every neckid model implements.

In: inclination and orientation in degrees (arrays or scalars), optionally the
payload in kg. Out: the three motor angles in rad, theta_i = (L_rest - L_i) / r
(thesis Equation 4.26; positive winds cable i in).

Every call goes through :meth:`InverseKinematics.motor_angles`, which validates
the poses against the model's workspace *before* any subclass code runs, so no
implementation can turn a bad pose into a motor command. Subclasses implement
``_motor_angles`` (arrays, SI units) and may implement ``_motor_angles_one``
(one pose, plain floats) for low latency.
"""

from __future__ import annotations

import abc
import math
from dataclasses import asdict, dataclass, field
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from neckid.errors import InputError
from neckid.necks.geometry import NeckGeometry, Workspace

__all__ = [
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "IKDescription",
    "Poses",
    "validate_poses",
    "validate_pose",
    "validate_motor_angles",
    "InverseKinematics",
]

#: Names and units of the interface's inputs (payload is optional).
INPUT_NAMES = ("inclination_deg", "orientation_deg", "payload_kg")
#: Names of the interface's outputs, rad.
OUTPUT_NAMES = ("theta1_rad", "theta2_rad", "theta3_rad")

_DEG = math.pi / 180.0


@dataclass(frozen=True)
class IKDescription:
    """What an IK model says about itself (for humans, logs and model folders)."""

    model_kind: str
    model_id: str
    neck: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    units: dict[str, str]
    workspace: dict[str, float]
    payload_aware: bool
    payload_max_kg: float
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["inputs"], d["outputs"] = list(self.inputs), list(self.outputs)
        return d


class Poses(NamedTuple):
    """Validated poses in SI units, 1-D arrays of equal length n."""

    inclination_rad: np.ndarray
    orientation_rad: np.ndarray
    payload_kg: np.ndarray


def _as_1d(name: str, value: ArrayLike) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected numbers, got {value!r}") from None
    if arr.ndim > 1:
        raise InputError(f"{name}: expected a scalar or a 1-D array, got shape {arr.shape}")
    return arr.reshape(-1)


def _check_finite(name: str, arr: np.ndarray) -> None:
    if not np.isfinite(arr).all():
        i = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise InputError(f"{name}={float(arr[i])!r} (index {i}): must be a finite number")


def validate_poses(
    inclination_deg: ArrayLike,
    orientation_deg: ArrayLike,
    payload_kg: ArrayLike | None,
    workspace: Workspace,
    payload_max_kg: float = math.inf,
) -> Poses:
    """Check poses against a workspace and convert them to SI.

    Raises:
        InputError: naming the first bad value, its index and the limit: NaN or
            inf anywhere, inclination outside the workspace, negative payload or
            one above ``payload_max_kg``, or arrays of different lengths.
    """
    inc = _as_1d("inclination_deg", inclination_deg)
    ori = _as_1d("orientation_deg", orientation_deg)
    _check_finite("inclination_deg", inc)
    _check_finite("orientation_deg", ori)
    n = max(inc.size, ori.size)
    if inc.size not in (1, n) or ori.size not in (1, n):
        raise InputError(
            f"inclination_deg has {inc.size} values and orientation_deg {ori.size}: must match"
        )
    lo, hi = workspace.inclination_min_deg, workspace.inclination_max_deg
    if inc.size:
        i_min, i_max = int(np.argmin(inc)), int(np.argmax(inc))
        if inc[i_min] < lo:
            raise InputError(
                f"inclination_deg={float(inc[i_min])!r} (index {i_min}): below the workspace minimum {lo} deg"
            )
        if inc[i_max] > hi:
            raise InputError(
                f"inclination_deg={float(inc[i_max])!r} (index {i_max}): above the workspace maximum {hi} deg"
            )
    if payload_kg is None:
        pay = np.zeros(n)
    else:
        pay = _as_1d("payload_kg", payload_kg)
        _check_finite("payload_kg", pay)
        if pay.size not in (1, n):
            raise InputError(f"payload_kg has {pay.size} values, the poses {n}: must match")
        if pay.size and pay.min() < 0.0:
            i = int(np.argmin(pay))
            raise InputError(f"payload_kg={float(pay[i])!r} (index {i}): must be >= 0")
        if pay.size and pay.max() > payload_max_kg:
            i = int(np.argmax(pay))
            raise InputError(
                f"payload_kg={float(pay[i])!r} (index {i}): above the model's maximum {payload_max_kg} kg"
            )
        pay = np.broadcast_to(pay, (n,))
    inc_rad = np.broadcast_to(inc * _DEG, (n,))
    ori_rad = np.broadcast_to(ori * _DEG, (n,))
    return Poses(inc_rad, ori_rad, pay)


def validate_pose(
    inclination_deg: float,
    orientation_deg: float,
    payload_kg: float | None,
    workspace: Workspace,
    payload_max_kg: float = math.inf,
) -> tuple[float, float, float]:
    """The one-pose fast path of :func:`validate_poses`: returns SI floats."""
    if not math.isfinite(inclination_deg):
        raise InputError(f"inclination_deg={inclination_deg!r}: must be a finite number")
    if not math.isfinite(orientation_deg):
        raise InputError(f"orientation_deg={orientation_deg!r}: must be a finite number")
    if inclination_deg < workspace.inclination_min_deg:
        raise InputError(
            f"inclination_deg={inclination_deg!r}: below the workspace minimum "
            f"{workspace.inclination_min_deg} deg"
        )
    if inclination_deg > workspace.inclination_max_deg:
        raise InputError(
            f"inclination_deg={inclination_deg!r}: above the workspace maximum "
            f"{workspace.inclination_max_deg} deg"
        )
    if payload_kg is None:
        payload_kg = 0.0
    elif not math.isfinite(payload_kg) or payload_kg < 0.0:
        raise InputError(f"payload_kg={payload_kg!r}: must be a finite number >= 0")
    elif payload_kg > payload_max_kg:
        raise InputError(f"payload_kg={payload_kg!r}: above the model's maximum {payload_max_kg} kg")
    return inclination_deg * _DEG, orientation_deg * _DEG, float(payload_kg)


def validate_motor_angles(theta: np.ndarray, limit_rad: float | None = None) -> np.ndarray:
    """Check a model's output before it can become a command: finite, (n, 3), within limit."""
    if theta.ndim != 2 or theta.shape[1] != 3:
        raise InputError(f"motor angles: expected shape (n, 3), got {theta.shape}")
    _check_finite("motor angle", theta.reshape(-1))
    if limit_rad is not None and theta.size and np.abs(theta).max() > limit_rad:
        i = int(np.argmax(np.abs(theta).max(axis=1)))
        raise InputError(
            f"motor angles {theta[i].tolist()} (pose {i}): beyond the limit of +-{limit_rad} rad"
        )
    return theta


class InverseKinematics(abc.ABC):
    """Poses to the three motor angles, for one neck geometry.

    Subclasses set :attr:`model_kind` and implement :meth:`_motor_angles`.
    Implementations hold no mutable state that a call can change: two calls
    with the same input give the same output.

    Attributes:
        geometry: the neck this model is for.
        workspace: the inclination range it accepts (by default the neck's).
        payload_aware: whether the payload input changes the output.
        payload_max_kg: the largest payload accepted.
    """

    model_kind: ClassVar[str] = "abstract"
    payload_aware: ClassVar[bool] = False

    def __init__(self, geometry: NeckGeometry, workspace: Workspace | None = None,
                 payload_max_kg: float = 5.0) -> None:
        self.geometry = geometry
        self.workspace = workspace if workspace is not None else geometry.workspace
        self.payload_max_kg = float(payload_max_kg)

    # -- the public, validated entry point -------------------------------------------
    def motor_angles(
        self,
        inclination_deg: ArrayLike,
        orientation_deg: ArrayLike,
        payload_kg: ArrayLike | None = None,
    ) -> np.ndarray:
        """Motor angles for poses, rad.

        Args:
            inclination_deg: scalar or array (n,), deg, within :attr:`workspace`.
            orientation_deg: scalar or array (n,), deg (any value; periodic).
            payload_kg: None (0 kg), a scalar, or an array (n,), kg, >= 0.

        Returns:
            Array of shape (3,) for scalar inputs, (n, 3) for arrays.

        Raises:
            InputError: for any pose outside the workspace, NaN, inf or a bad payload.
        """
        scalar = (isinstance(inclination_deg, (int, float))
                  and isinstance(orientation_deg, (int, float))
                  and (payload_kg is None or isinstance(payload_kg, (int, float))))
        if scalar:
            a, b, p = validate_pose(float(inclination_deg), float(orientation_deg),
                                    None if payload_kg is None else float(payload_kg),
                                    self.workspace, self.payload_max_kg)
            t1, t2, t3 = self._motor_angles_one(a, b, p)
            if not (math.isfinite(t1) and math.isfinite(t2) and math.isfinite(t3)):
                raise InputError(f"{self.model_kind}: non-finite motor angles {[t1, t2, t3]}")
            return np.array((t1, t2, t3))
        poses = validate_poses(inclination_deg, orientation_deg, payload_kg,
                               self.workspace, self.payload_max_kg)
        out = self._motor_angles(*poses)
        validate_motor_angles(out)
        if np.ndim(inclination_deg) == 0 and np.ndim(orientation_deg) == 0 and np.ndim(payload_kg) == 0:
            return out[0]
        return out

    __call__ = motor_angles

    # -- what subclasses implement ----------------------------------------------------------
    @abc.abstractmethod
    def _motor_angles(self, inclination_rad: np.ndarray, orientation_rad: np.ndarray,
                      payload_kg: np.ndarray) -> np.ndarray:
        """Validated 1-D arrays (rad, rad, kg) to an (n, 3) array of motor angles, rad."""

    def _motor_angles_one(self, inclination_rad: float, orientation_rad: float,
                          payload_kg: float) -> tuple[float, float, float]:
        """One validated pose (floats) to three motor angles; override for latency."""
        out = self._motor_angles(np.array([inclination_rad]), np.array([orientation_rad]),
                                 np.array([payload_kg]))
        return tuple(out[0].tolist())  # type: ignore[return-value]

    # -- self-description ---------------------------------------------------------------------
    @property
    def model_id(self) -> str:
        """A stable id of this model (e.g. a checksum for learned models)."""
        return f"{self.model_kind}:{self.geometry.name}"

    @property
    def input_names(self) -> tuple[str, ...]:
        return INPUT_NAMES if self.payload_aware else INPUT_NAMES[:2]

    @property
    def output_names(self) -> tuple[str, ...]:
        return OUTPUT_NAMES

    def describe(self) -> IKDescription:
        """Neck name, inputs and outputs with units, workspace and model id."""
        units = {"inclination_deg": "deg", "orientation_deg": "deg", "payload_kg": "kg"}
        units.update({name: "rad" for name in OUTPUT_NAMES})
        return IKDescription(
            model_kind=self.model_kind,
            model_id=self.model_id,
            neck=self.geometry.name,
            inputs=self.input_names,
            outputs=self.output_names,
            units={k: v for k, v in units.items() if k in self.input_names + self.output_names},
            workspace={
                "inclination_min_deg": self.workspace.inclination_min_deg,
                "inclination_max_deg": self.workspace.inclination_max_deg,
            },
            payload_aware=self.payload_aware,
            payload_max_kg=self.payload_max_kg,
            extra=self._describe_extra(),
        )

    def _describe_extra(self) -> dict[str, Any]:
        return {}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(neck={self.geometry.name!r})"
