"""The one inverse-kinematics interface every neckid model implements.

The public convention: poses are in DEGREES both ways, motor angles in rad.
:meth:`InverseKinematics.motor_angles` takes inclination and orientation in
degrees (arrays or scalars), optionally the payload in kg, and returns the three
motor angles in rad, theta_i = (L_rest - L_i) / r (thesis Equation 4.26;
positive winds cable i in). ``forward`` (the analytical models' direct
kinematics) takes motor angles in rad and returns a :class:`ForwardPose` in
degrees. Inside, everything is SI (rad).

Every call goes through :meth:`InverseKinematics.motor_angles`, which validates
the poses against the model's workspace and the neck's payload limit *before*
any subclass code runs, and every output against the neck's motor position
limit (:func:`neckid.necks.limits.validate_motor_angles`), so no implementation
can turn a bad pose into a motor command. Subclasses implement
``_motor_angles`` (arrays, SI units) and may implement ``_motor_angles_one``
(one pose, plain floats) for low latency.
"""

from __future__ import annotations

import abc
import math
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, ClassVar, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from neckid.errors import InputError, OutOfDomainWarning
from neckid.ik.domain import TrainingDomain
from neckid.necks.geometry import NeckGeometry, Workspace
from neckid.necks.limits import validate_motor_angles
from neckid.units import DEG2RAD, MAX_ANGLE_DEG, RAD2DEG, wrap_deg, wrap_deg_scalar

__all__ = [
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "ForwardPose",
    "IKDescription",
    "InverseKinematics",
    "Poses",
    "forward_pose_deg",
    "validate_pose",
    "validate_poses",
]

#: The types :meth:`InverseKinematics.motor_angles` serves on its single-pose path
#: (bool and numpy's float64 are among them, as subclasses).
_NUMBER = (float, int)
_INF = math.inf
_NDARRAY = np.ndarray  # a global load less per pose than np.ndarray

#: Names and units of the interface's inputs (payload is optional).
INPUT_NAMES = ("inclination_deg", "orientation_deg", "payload_kg")
#: Names of the interface's outputs, rad.
OUTPUT_NAMES = ("theta1_rad", "theta2_rad", "theta3_rad")


class ForwardPose(NamedTuple):
    """The pose that motor angles give (an IK's ``forward``), degrees.

    Attributes:
        inclination_deg: alpha, deg.
        orientation_deg: beta in [0, 360) deg; NaN where alpha == 0 (undefined).
        residual: how far the input is from any pose of the model (the
            kinematics' residual, m of cable length).
    """

    inclination_deg: np.ndarray
    orientation_deg: np.ndarray
    residual: np.ndarray


def forward_pose_deg(result) -> ForwardPose:
    """A :class:`neckid.kinematics.ForwardResult` (rad) as a :class:`ForwardPose` (deg)."""
    inc = np.asarray(result.inclination_rad, float) * RAD2DEG
    ori_rad = np.asarray(result.orientation_rad, float)
    ori = np.full(ori_rad.shape, np.nan)
    ok = np.isfinite(ori_rad)
    if ok.any():
        ori[ok] = wrap_deg(ori_rad[ok] * RAD2DEG, "orientation_deg")
    return ForwardPose(inc, ori, np.asarray(result.residual, float))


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
    return arr


def _at(arr: np.ndarray, i: int) -> str:
    """Where a bad value sits, for a message: its index, nothing for a single number."""
    return "" if arr.ndim == 0 else f" (index {i})"


def _check_finite(name: str, arr: np.ndarray) -> None:
    if not np.isfinite(arr).all():
        i = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise InputError(f"{name}={float(arr.flat[i])!r}{_at(arr, i)}: must be a finite number")


def validate_poses(
    inclination_deg: ArrayLike,
    orientation_deg: ArrayLike,
    payload_kg: ArrayLike | None,
    workspace: Workspace,
    payload_max_kg: float = math.inf,
) -> Poses:
    """Check poses against a workspace and convert them to SI.

    Orientation is wrapped into [0, 360) deg by :func:`neckid.units.wrap_deg`
    (which refuses magnitudes above 2**32 deg) before it becomes rad.

    Raises:
        InputError: naming the first bad value, its index (for arrays) and the
            limit: NaN or inf anywhere, inclination outside the workspace, negative
            payload or one above ``payload_max_kg``, or arrays of different lengths.
    """
    inc0 = _as_1d("inclination_deg", inclination_deg)
    ori0 = _as_1d("orientation_deg", orientation_deg)
    _check_finite("inclination_deg", inc0)
    _check_finite("orientation_deg", ori0)
    inc, ori = inc0.reshape(-1), ori0.reshape(-1)
    n = max(inc.size, ori.size)
    if inc.size not in (1, n) or ori.size not in (1, n):
        raise InputError(
            f"inclination_deg has {inc.size} values and orientation_deg {ori.size}: must match"
        )
    lo, hi = workspace.inclination_min_deg, workspace.inclination_max_deg
    if inc.size:
        i_min, i_max = int(np.argmin(inc)), int(np.argmax(inc))
        if inc[i_min] < lo:
            raise InputError(f"inclination_deg={float(inc[i_min])!r}{_at(inc0, i_min)}: below the "
                             f"workspace minimum {lo} deg")
        if inc[i_max] > hi:
            raise InputError(f"inclination_deg={float(inc[i_max])!r}{_at(inc0, i_max)}: above the "
                             f"workspace maximum {hi} deg")
    if payload_kg is None:
        pay = np.zeros(n)
    else:
        pay0 = _as_1d("payload_kg", payload_kg)
        _check_finite("payload_kg", pay0)
        pay = pay0.reshape(-1)
        if pay.size not in (1, n):
            raise InputError(f"payload_kg has {pay.size} values, the poses {n}: must match")
        if pay.size and pay.min() < 0.0:
            i = int(np.argmin(pay))
            raise InputError(f"payload_kg={float(pay[i])!r}{_at(pay0, i)}: must be >= 0")
        if pay.size and pay.max() > payload_max_kg:
            i = int(np.argmax(pay))
            raise InputError(f"payload_kg={float(pay[i])!r}{_at(pay0, i)}: above the neck's maximum "
                             f"{payload_max_kg} kg")
        pay = np.broadcast_to(pay, (n,))
    inc_rad = np.broadcast_to(inc * DEG2RAD, (n,))
    # the product on wrap_deg's fresh result, reshaped after: numpy then multiplies in
    # place (temporary elision), a 8 MB array less per 1e6 poses (2 ns per pose)
    ori_rad = np.broadcast_to((wrap_deg(ori0, "orientation_deg") * DEG2RAD).reshape(-1), (n,))
    return Poses(inc_rad, ori_rad, pay)


def validate_pose(
    inclination_deg: float,
    orientation_deg: float,
    payload_kg: float | None,
    workspace: Workspace,
    payload_max_kg: float = math.inf,
) -> tuple[float, float, float]:
    """:func:`validate_poses` of one pose of plain numbers, as three SI floats.

    The same checks and, bit for bit, the same numbers (an IEEE product and the
    exact wrap of :func:`neckid.units.wrap_deg_scalar` give in floats what the
    arrays give), without the arrays: the single-pose latency of
    :meth:`InverseKinematics.motor_angles`. A pose that the float comparisons do
    not accept at once goes through :func:`validate_poses`, which refuses it with
    its own message (or, should it accept, returns the same numbers), so both
    paths refuse the same poses with the same words.
    """
    try:
        a, b = float(inclination_deg), float(orientation_deg)
        p = 0.0 if payload_kg is None else float(payload_kg)
    except (TypeError, ValueError, OverflowError):
        a = b = p = math.nan  # not numbers: validate_poses says why
    # NaN fails every comparison, inf the bounds; the payload bound may be inf
    if (workspace.inclination_min_deg <= a <= workspace.inclination_max_deg
            and -MAX_ANGLE_DEG <= b <= MAX_ANGLE_DEG and 0.0 <= p <= payload_max_kg
            and p < _INF):
        if not 0.0 <= b < 360.0:
            b = wrap_deg_scalar(b)
        return a * DEG2RAD, (b + 0.0) * DEG2RAD, p  # + 0.0 turns -0.0 into 0.0, as wrap_deg
    poses = validate_poses(inclination_deg, orientation_deg, payload_kg, workspace, payload_max_kg)
    return (float(poses.inclination_rad[0]), float(poses.orientation_rad[0]),
            float(poses.payload_kg[0]))


class InverseKinematics(abc.ABC):
    """Poses to the three motor angles, for one neck geometry.

    Subclasses set :attr:`model_kind` and implement :meth:`_motor_angles`.
    Implementations hold no mutable state that a call can change: two calls
    with the same input give the same output.

    Attributes:
        geometry: the neck this model is for; its ``limits`` bound the payload
            accepted and the motor angles returned.
        workspace: the inclination range it accepts (by default the neck's).
        payload_aware: whether the payload input changes the output (the one
            definition: a class attribute, which a model kind whose folders
            differ, such as ``mlp``, sets per instance from its folder).
        payload_max_kg: the largest payload accepted (``geometry.limits``).
        training_domain: what a fitted model was trained on (None for
            analytical models, whose domain is the workspace).
    """

    model_kind: ClassVar[str] = "abstract"
    payload_aware: bool = False
    training_domain: TrainingDomain | None = None

    def __init__(self, geometry: NeckGeometry, workspace: Workspace | None = None) -> None:
        self.geometry = geometry
        self.workspace = workspace if workspace is not None else geometry.workspace
        self.payload_max_kg = float(geometry.limits.payload_max_kg)
        self._position_max_rad = float(geometry.limits.motor_position_max_rad)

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
            orientation_deg: scalar or array (n,), deg (any value up to 2**32 deg; periodic).
            payload_kg: None (0 kg), a scalar, or an array (n,), kg, in
                [0, ``geometry.limits.payload_max_kg``]; ignored by models that
                are not :attr:`payload_aware`.

        Returns:
            Array of shape (3,) for scalar inputs, (n, 3) for arrays, rad.

        Raises:
            InputError: for any pose outside the workspace, NaN, inf, a bad
                payload, or motor angles beyond the neck's position limit.
        """
        ws = self.workspace
        if (type(inclination_deg) is float and type(orientation_deg) is float and payload_kg is None
                and ws.inclination_min_deg <= inclination_deg <= ws.inclination_max_deg
                and 0.0 <= orientation_deg < 360.0):
            # validate_pose's common case written out (a call less: 0.1 us of the 3 us a
            # learned model's pose takes): floats in range, no wrap, no payload
            th = self._motor_angles_one(inclination_deg * DEG2RAD,
                                        (orientation_deg + 0.0) * DEG2RAD, 0.0)
        elif (isinstance(inclination_deg, _NUMBER) and isinstance(orientation_deg, _NUMBER)
              and (payload_kg is None or isinstance(payload_kg, _NUMBER))):
            th = self._motor_angles_one(*validate_pose(inclination_deg, orientation_deg, payload_kg,
                                                       ws, self.payload_max_kg))
        else:
            return self._motor_angles_batch(inclination_deg, orientation_deg, payload_kg)
        # one pose: the motor-limit check of validate_motor_angles in floats
        if type(th) is not _NDARRAY:
            th = np.array(th, dtype=float)
        t1, t2, t3 = th.tolist()
        lim = self._position_max_rad
        if not (-lim <= t1 <= lim and -lim <= t2 <= lim and -lim <= t3 <= lim):  # NaN fails too
            validate_motor_angles(th, self.geometry.limits)  # raises, naming the motor
        return th

    def _motor_angles_batch(self, inclination_deg: ArrayLike, orientation_deg: ArrayLike,
                            payload_kg: ArrayLike | None) -> np.ndarray:
        """:meth:`motor_angles` for arrays (and numbers of other types): validated, checked."""
        poses = validate_poses(inclination_deg, orientation_deg, payload_kg,
                               self.workspace, self.payload_max_kg)
        out = self._motor_angles(*poses)
        if out.ndim != 2 or out.shape[1] != 3:  # a bug of the model, not of the input
            raise RuntimeError(f"{self.model_kind}: motor angles of shape {out.shape}, not (n, 3)")
        validate_motor_angles(out, self.geometry.limits, copy=False)  # out is the model's own
        if np.ndim(inclination_deg) == 0 and np.ndim(orientation_deg) == 0 and np.ndim(payload_kg) == 0:
            return out[0]
        return out

    def check_domain(self, inclination_deg: ArrayLike, orientation_deg: ArrayLike,
                     payload_kg: ArrayLike | None = None, *, strict: bool = False) -> bool:
        """Whether poses lie in the model's training domain.

        Outside it, warns with :class:`~neckid.errors.OutOfDomainWarning` naming the
        first value and the range, or raises :class:`~neckid.errors.InputError` when
        ``strict``. Models without a training domain (analytical) always return True.
        The poses themselves are validated as by :meth:`motor_angles`. What counts as
        outside is :meth:`_outside_domain` (a seed ensemble adds its members' spread).
        """
        poses = validate_poses(inclination_deg, orientation_deg, payload_kg,
                               self.workspace, self.payload_max_kg)
        msg = self._outside_domain(poses, payload_kg is not None)
        if msg is None:
            return True
        msg = f"{self.model_kind} model: {msg}"
        if strict:
            raise InputError(msg)
        warnings.warn(msg, OutOfDomainWarning, stacklevel=2)
        return False

    def _outside_domain(self, poses: Poses, payload_given: bool) -> str | None:
        """Why validated ``poses`` lie outside what the model knows (one line), or None.

        Here: outside the recorded training domain. A kind that knows more about its
        own reliability (an ensemble's spread, :mod:`neckid.ik.ensemble`) extends it.
        """
        dom = self.training_domain
        if dom is None:
            return None
        pay = poses.payload_kg if (self.payload_aware and payload_given) else None
        return dom.outside(poses.inclination_rad * RAD2DEG, pay)

    __call__ = motor_angles

    # -- what subclasses implement ----------------------------------------------------------
    @abc.abstractmethod
    def _motor_angles(self, inclination_rad: np.ndarray, orientation_rad: np.ndarray,
                      payload_kg: np.ndarray) -> np.ndarray:
        """Validated 1-D arrays (rad, rad, kg) to an (n, 3) array of motor angles, rad."""

    def _motor_angles_one(self, inclination_rad: float, orientation_rad: float,
                          payload_kg: float) -> tuple[float, float, float] | np.ndarray:
        """One validated pose (floats) to three motor angles; override for latency.

        Returns three floats, or a new float64 array of shape (3,) that the caller
        then owns (it is returned to the user as it is).
        """
        out = self._motor_angles(np.array([inclination_rad]), np.array([orientation_rad]),
                                 np.array([payload_kg]))
        return tuple(out[0].tolist())  # type: ignore[return-value]

    # -- model folders ------------------------------------------------------------------------
    @classmethod
    def load(cls, folder: str | Path, geometry: NeckGeometry | None = None, **kwargs: Any):
        """Load a model folder of this class's kind (any kind: :func:`neckid.ik.load_model`).

        Raises:
            ModelFolderError: see :func:`neckid.ik.folder.read_model_folder`, or a
                folder of another kind.
        """
        from neckid.ik.folder import ModelFolderError, read_model_folder

        mf = read_model_folder(folder, geometry)
        if mf.model_kind != cls.model_kind:
            raise ModelFolderError(f"model folder {folder}: model_kind {mf.model_kind!r}, "
                                   f"{cls.__name__} serves {cls.model_kind!r} (use load_model)")
        return cls.from_folder(mf, geometry, **kwargs)

    @classmethod
    def from_folder(cls, mf, geometry: NeckGeometry | None = None, **kwargs: Any):
        """Build the model from a verified :class:`~neckid.ik.folder.ModelFolder`."""
        raise NotImplementedError(f"{cls.__name__} is not stored in model folders")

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
            extra={**self._describe_extra(),
                   "training_domain": (None if self.training_domain is None
                                       else self.training_domain.to_dict())},
        )

    def _describe_extra(self) -> dict[str, Any]:
        return {}

    def __repr__(self) -> str:
        return f"{type(self).__name__}(neck={self.geometry.name!r})"
