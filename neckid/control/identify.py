"""Identify a discrete outer-loop law from recorded controller signals, and run it.

The outer IMU loop of thesis Figure 6.11 maps the pose error to a commanded pose.
Given a recording of both (the error ``e[k]`` the controller saw and the pose
``u[k]`` it commanded, one row per loop period), the law is a discrete transfer
function from ``e`` to ``u``, fitted here by linear least squares on its
difference equation (an ARX fit in the controller's own signals, which are
noise-free up to the recording's rounding):

* ``structure="pi"``: ``u = (b0 + b1 z^-1) / (1 - z^-1) e``, a discrete PI;
  ``kp`` and ``ki`` follow as ``kp = -b1`` and ``ki = (b0 + b1) / T`` (the
  integral of the samples before k, forward Euler, so ``u[0] = b0 e[0]``);
* ``structure="pi-filter"``: ``u = (b0 + b1 z^-1 + b2 z^-2) / ((1 - z^-1)(1 - a z^-1)) e``,
  a PI with one more real pole ``a`` (a first-order filter or lead-lag in
  series: the form a fractional integrator ``s^-lambda`` takes when it is
  realised as an integer integrator after a first-order Oustaloup stage,
  :mod:`neckid.control.fractional`).

Each segment starts with the controller at rest (zero state before its first
sample), which the recordings show (the first command is ``b0 e[0]``).

:class:`LawLoop` runs such a law on a :class:`neckid.plant.Plant`: every
``period_s`` it reads the IMU, takes the inclination error, steps the law and
sends the pose (law output, target orientation) through the IK and the
controller's own unit map (:meth:`IdentifiedLaw.motor_targets_rad`), so every
motor target passes :func:`neckid.necks.limits.validate_motor_angles`. A run that
clearly diverges is stopped early (:attr:`LawLoopRun.diverged_at_s`): the error
past its initial size plus ``diverge_margin_deg``, or a non-finite reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from scipy.signal import lfilter

from neckid.configio import Float, NonNegFloat, PosFloat, schema, validate_config
from neckid.errors import InputError
from neckid.kinematics.imu import pose_from_quaternion
from neckid.necks.limits import validate_motor_angles
from neckid.units import RAD2DEG

__all__ = [
    "STRUCTURES",
    "IdentifiedLaw",
    "LawFit",
    "LawLoop",
    "LawLoopRun",
    "fit_law",
    "load_identified_law",
    "simulate_law",
]

#: The law structures :func:`fit_law` knows (module docstring).
STRUCTURES = ("pi", "pi-filter")


@schema
class IdentifiedLaw:
    """A discrete law u = C(z) e (module docstring), deg of commanded inclination per deg of error.

    ``b`` holds the numerator b0, b1[, b2]; ``a`` the filter pole (0 for ``pi``);
    ``period_s`` the sample period the law was identified at.

    The map from the commanded pose to the motor targets, as the controller's
    software computed it: the IK's angles in degrees divided by ``deg_per_unit``,
    plus ``motor_offset_units`` on every motor (a common-mode pretension), in the
    controller's unit; a unit is ``rad_per_unit`` rad of the motor shaft. The
    defaults (degrees per rad, no offset, 1) send the IK's angles unchanged.
    """

    structure: Literal["pi", "pi-filter"]
    b: list[Float]
    a: Float = 0.0
    period_s: PosFloat = 0.02
    inclination_max_deg: NonNegFloat = 40.0
    deg_per_unit: PosFloat = RAD2DEG
    motor_offset_units: Float = 0.0
    rad_per_unit: PosFloat = 1.0

    def __post_init__(self) -> None:
        from neckid.configio import FieldError

        want = 2 if self.structure == "pi" else 3
        if len(self.b) != want:
            raise FieldError("b", self.b, f"needs {want} coefficients for structure {self.structure!r}")
        if not abs(self.a) < 1.0:
            raise FieldError("a", self.a, "the filter pole must lie inside the unit circle (|a| < 1)")

    @property
    def numerator(self) -> np.ndarray:
        return np.asarray(self.b, float)

    @property
    def denominator(self) -> np.ndarray:
        """(1 - z^-1)(1 - a z^-1) as a polynomial in z^-1."""
        return np.convolve([1.0, -1.0], [1.0, -float(self.a)])

    @property
    def kp_high_frequency(self) -> float:
        """The first output per unit error from rest, b0."""
        return float(self.b[0])

    @property
    def ki_per_s(self) -> float:
        """The integral gain: the slope of the step response, per s (C(z) (1 - z^-1) at z = 1, / T)."""
        return float(np.sum(self.b) / (1.0 - self.a) / self.period_s)

    def frequency_response(self, omega_rad_s) -> np.ndarray:
        """C(e^{j omega T}), complex, for omega in rad/s."""
        zinv = np.exp(-1j * np.asarray(omega_rad_s, float) * self.period_s)
        num = np.polyval(self.numerator[::-1], zinv)
        den = np.polyval(self.denominator[::-1], zinv)
        return num / den

    def motor_targets_rad(self, ik_angles_rad) -> np.ndarray:
        """The motor targets (rad) the controller's software sends for the IK's angles (rad)."""
        units = np.asarray(ik_angles_rad, float) * RAD2DEG / self.deg_per_unit + self.motor_offset_units
        return units * self.rad_per_unit

    def as_dict(self) -> dict[str, Any]:
        return {"structure": self.structure, "b": [float(x) for x in self.b], "a": float(self.a),
                "period_s": float(self.period_s), "inclination_max_deg": float(self.inclination_max_deg),
                "deg_per_unit": float(self.deg_per_unit), "motor_offset_units": float(self.motor_offset_units),
                "rad_per_unit": float(self.rad_per_unit)}


def load_identified_law(path) -> IdentifiedLaw:
    """An :class:`IdentifiedLaw` from YAML (its keys at the top level or under ``law:``;
    other top-level keys, such as the fit's figures, are ignored)."""
    from neckid.configio import load_yaml_config

    def build(data):
        if isinstance(data, dict) and "law" in data:
            data = data["law"]
        return validate_config(IdentifiedLaw, data)

    return load_yaml_config(path, build)


def simulate_law(law: IdentifiedLaw, error) -> np.ndarray:
    """The law's output for an error sequence (n,), from rest: u = C(z) e."""
    e = np.asarray(error, float)
    return lfilter(law.numerator, law.denominator, e)


def _design(e: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The regression rows of one segment from rest: du[k] = a du[k-1] + b0 e[k] + b1 e[k-1] + b2 e[k-2]
    (equation error: the recorded commands are exact to their rounding, so the
    pole's regressor is as clean as the errors')."""
    E = np.r_[0.0, 0.0, e]
    du = np.diff(np.r_[0.0, u])  # du[0] = u[0]: the controller starts at rest
    du_prev = np.r_[0.0, du[:-1]]
    return np.column_stack([du_prev, E[2:], E[1:-1], E[:-2]]), du


@dataclass
class LawFit:
    """A fitted law and how well it reproduces the recorded commands.

    ``rms_deg``: RMS of the simulated law's output (from the errors alone, not a
    one-step prediction) against the recorded command over the fitted segments;
    ``held_out_rms_deg``: the same for each segment with the law fitted on the others.
    """

    law: IdentifiedLaw
    rms_deg: float
    held_out_rms_deg: list[float] = field(default_factory=list)
    segments: int = 0


def _lstsq(errors, commands, structure: str, period_s: float) -> IdentifiedLaw:
    if structure == "pi":
        # Without a pole the law is linear in its output too: u[k] = b0 e[k] + (b0 + b1)
        # sum_{j<k} e[j], so fit the simulated output (output error) rather than its steps.
        X = np.vstack([np.column_stack([e, np.cumsum(e) - e]) for e in errors])
        (b0, s), *_ = np.linalg.lstsq(X, np.concatenate(commands), rcond=None)
        return IdentifiedLaw(structure="pi", b=[float(b0), float(s - b0)], a=0.0, period_s=period_s)
    rows = [_design(np.asarray(e, float), np.asarray(u, float)) for e, u in zip(errors, commands)]
    X = np.vstack([r[0] for r in rows])
    y = np.concatenate([r[1] for r in rows])
    p, *_ = np.linalg.lstsq(X, y, rcond=None)
    return IdentifiedLaw(structure="pi-filter", b=[float(x) for x in p[1:]], a=float(p[0]), period_s=period_s)


def _rms(law: IdentifiedLaw, errors, commands) -> float:
    r = np.concatenate([simulate_law(law, e) - np.asarray(u, float) for e, u in zip(errors, commands)])
    return float(np.sqrt(np.mean(r ** 2)))


def fit_law(errors: list, commands: list, *, structure: str = "pi-filter", period_s: float = 0.02,
            held_out: bool = True) -> LawFit:
    """Least-squares fit of a law (module docstring) to segments of (error, command).

    Args:
        errors, commands: one 1-D array per segment, the same length each, deg;
            each segment starts with the controller at rest.
        structure: one of :data:`STRUCTURES`.
        held_out: also fit with each segment left out and score it (needs >= 2 segments).

    Raises:
        InputError: unknown structure, mismatched or too short segments.
    """
    if structure not in STRUCTURES:
        raise InputError(f"structure {structure!r}: expected one of {', '.join(STRUCTURES)}")
    errors = [np.asarray(e, float) for e in errors]
    commands = [np.asarray(u, float) for u in commands]
    if not errors or len(errors) != len(commands):
        raise InputError(f"fit_law: {len(errors)} error and {len(commands)} command segments: need the same "
                         "number, at least 1")
    for k, (e, u) in enumerate(zip(errors, commands)):
        if e.ndim != 1 or e.shape != u.shape or e.size < 4 or not (np.isfinite(e).all() and np.isfinite(u).all()):
            raise InputError(f"fit_law: segment {k}: error and command must be finite 1-D arrays of the same "
                             f"length >= 4, got shapes {e.shape} and {u.shape}")
    law = _lstsq(errors, commands, structure, period_s)
    held: list[float] = []
    if held_out and len(errors) >= 2:
        for k in range(len(errors)):
            rest = [i for i in range(len(errors)) if i != k]
            lk = _lstsq([errors[i] for i in rest], [commands[i] for i in rest], structure, period_s)
            held.append(_rms(lk, [errors[k]], [commands[k]]))
    return LawFit(law=law, rms_deg=_rms(law, errors, commands), held_out_rms_deg=held, segments=len(errors))


@dataclass
class LawLoopRun:
    """One target's run under :class:`LawLoop`: per loop period the time since the
    first command (s), the IMU's inclination and orientation and the commanded
    inclination (deg). ``diverged_at_s`` is the time of the early stop (NaN when
    the run lasted its whole duration); ``refused`` says why the plant or the IK
    refused a command (empty when none was)."""

    time_s: np.ndarray
    inclination_deg: np.ndarray
    orientation_deg: np.ndarray
    commanded_inclination_deg: np.ndarray
    diverged_at_s: float = float("nan")
    refused: str = ""


class LawLoop:
    """Run an :class:`IdentifiedLaw` on the inclination error of a plant's IMU.

    Args:
        ik: an IK with ``motor_angles(inclination_deg, orientation_deg, payload_kg)``
            and ``geometry.limits`` (the one the law's commands were recorded through).
        law: the law; its ``period_s`` is the loop period.
        diverge_margin_deg: the early stop (module docstring).
    """

    def __init__(self, ik, law: IdentifiedLaw, *, diverge_margin_deg: float = 5.0) -> None:
        if not (math.isfinite(diverge_margin_deg) and diverge_margin_deg > 0):
            raise InputError(f"diverge_margin_deg = {diverge_margin_deg:g}: must be a finite number > 0")
        self.ik = ik
        self.law = law
        self.diverge_margin_deg = float(diverge_margin_deg)

    def run(self, plant, inclination_deg: float, orientation_deg: float, duration_s: float,
            payload_kg: float | None = None) -> LawLoopRun:
        """Step the law every period from rest for ``duration_s`` (or until the early stop).

        The command of sample k uses the IMU reading of sample k (the recordings'
        rows: ``u[0] = b0 e[0]``). The commanded inclination is clipped to [0,
        ``inclination_max_deg``] (the workspace), the law's state holding the
        unclipped output, as a recorded controller without anti-windup would.
        """
        law = self.law
        T = law.period_s
        n = round(duration_s / T) + 1
        num, den = law.numerator, law.denominator
        e_hist = np.zeros(num.size)
        u_hist = np.zeros(den.size - 1)
        t0 = float(plant.time_s)
        ts, incs, oris, cmds = [], [], [], []
        e0 = None
        diverged = float("nan")
        refused = ""
        pay = None if payload_kg is None else np.array([payload_kg])
        for k in range(n):
            if k:
                plant.advance(T)
            a, b = pose_from_quaternion(plant.read_imu().quaternion_xyzw)
            m_inc, m_ori = float(a) * RAD2DEG, float(b) * RAD2DEG
            e = float(inclination_deg) - m_inc
            e0 = abs(e) if e0 is None else e0
            ts.append(float(plant.time_s) - t0)
            incs.append(m_inc)
            oris.append(m_ori)
            if not math.isfinite(e) or abs(e) > e0 + self.diverge_margin_deg:
                diverged = ts[-1]
                cmds.append(float("nan"))
                break
            e_hist = np.r_[e, e_hist[:-1]]
            u = float(num @ e_hist - den[1:] @ u_hist)
            u_hist = np.r_[u, u_hist[:-1]]
            u_cmd = min(max(u, 0.0), law.inclination_max_deg)
            cmds.append(u_cmd)
            try:
                theta = law.motor_targets_rad(self.ik.motor_angles(np.array([u_cmd]),
                                                                   np.array([float(orientation_deg)]), pay))
                plant.command(validate_motor_angles(theta, self.ik.geometry.limits)[0])
            except InputError as exc:
                refused = f"refused at {ts[-1]:.2f} s: {exc}"
                break
        return LawLoopRun(time_s=np.round(np.asarray(ts), 9), inclination_deg=np.asarray(incs),
                          orientation_deg=np.asarray(oris), commanded_inclination_deg=np.asarray(cmds),
                          diverged_at_s=diverged, refused=refused)
