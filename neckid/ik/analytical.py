"""The analytical IK models behind the common interface.

* :class:`ConstantCurvatureIK`: the soft-link neck, thesis Section 4.2 (chord
  form when a = b, Equation 4.11 otherwise).
* :class:`RoutedTendonIK`: the soft arm, thesis Section 3.6.
* :class:`SpringIK`: the spring-based neck, Section 4.1, payload-aware (its static
  model is in :mod:`neckid.kinematics.spring`).

:func:`analytical_ik` picks the model that matches a neck's ``kind``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from neckid.errors import InputError
from neckid.ik.base import ForwardPose, InverseKinematics, forward_pose_deg, validate_poses
from neckid.kinematics import constant_curvature as cc
from neckid.kinematics import routed
from neckid.necks.geometry import NeckGeometry, Workspace

__all__ = ["AnalyticalIK", "ConstantCurvatureIK", "RoutedTendonIK", "SpringIK", "analytical_ik"]


class AnalyticalIK(InverseKinematics):
    """An IK from a closed-form or static model, which also knows cable lengths."""

    def cable_lengths(self, inclination_deg: ArrayLike, orientation_deg: ArrayLike,
                      payload_kg: ArrayLike | None = None) -> np.ndarray:
        """Cable lengths for validated poses, m, shape (n, 3) (or (3,) for scalars)."""
        poses = validate_poses(inclination_deg, orientation_deg, payload_kg,
                               self.workspace, self.payload_max_kg)
        out = self._cable_lengths(*poses)
        if np.ndim(inclination_deg) == 0 and np.ndim(orientation_deg) == 0 and np.ndim(payload_kg) == 0:
            return out[0]
        return out

    def _cable_lengths(self, alpha: np.ndarray, beta: np.ndarray, payload: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    @property
    def rest_length_m(self) -> float:
        """L_rest of Equation 4.26: the cable length that reads as motor angle 0."""
        raise NotImplementedError

    def forward(self, theta_rad: ArrayLike, payload_kg: ArrayLike | None = None) -> ForwardPose:
        """Direct kinematics of this model: motor angles (..., 3), rad, to the pose in
        DEGREES (the public convention of :mod:`neckid.ik.base`), orientation NaN at
        zero inclination."""
        return forward_pose_deg(self._forward_rad(np.asarray(theta_rad, float), payload_kg))

    def _forward_rad(self, theta_rad: np.ndarray, payload_kg: ArrayLike | None) -> cc.ForwardResult:
        raise NotImplementedError


class ConstantCurvatureIK(AnalyticalIK):
    """Constant-curvature IK of a soft-link neck (thesis Section 4.2).

    Args:
        geometry: a neck of kind ``soft-link`` (or ``spring``, to command the
            spring neck the way the group's code did, ignoring the spring).
        method: ``"chord"`` (Equations 4.36-4.39 through the fast kernel, a = b
            only) or ``"eq4.11"`` (the general vector form); ``"auto"`` takes the
            chord form whenever a = b.
        workspace: overrides the neck's workspace.
    """

    model_kind = "analytical-cc"
    payload_aware = False

    def __init__(self, geometry: NeckGeometry, method: str = "auto",
                 workspace: Workspace | None = None) -> None:
        super().__init__(geometry, workspace)
        if method not in ("auto", "chord", "eq4.11"):
            raise ValueError(f"method: expected auto, chord or eq4.11, got {method!r}")
        if method == "chord" and not geometry.symmetric:
            raise ValueError(f"method='chord' needs a == b; neck {geometry.name!r} has a != b")
        self.method = "chord" if (method == "auto" and geometry.symmetric) else (
            "eq4.11" if method == "auto" else method)
        self._rest = cc.rest_cable_length(geometry)

    @property
    def rest_length_m(self) -> float:
        return self._rest

    def _motor_angles(self, alpha, beta, payload):
        if self.method == "chord":
            return cc.motor_angles(alpha, beta, self.geometry)
        return cc.motor_angles_from_lengths(cc.cable_lengths(alpha, beta, self.geometry),
                                            self._rest, self.geometry.winch_radius_m)

    def _motor_angles_one(self, alpha, beta, payload):
        if self.method == "chord":
            return cc.motor_angles_scalar(alpha, beta, self.geometry)
        return super()._motor_angles_one(alpha, beta, payload)

    def _cable_lengths(self, alpha, beta, payload):
        if self.method == "chord":
            g = self.geometry
            return cc.cable_lengths_chord(alpha, beta, g.length_m, g.base_radius_m, g.cable_angles_rad)
        return cc.cable_lengths(alpha, beta, self.geometry)

    def _forward_rad(self, theta_rad, payload_kg=None):
        """DK: the closed form from motor angles when a = b, Gauss-Newton otherwise."""
        if self.geometry.symmetric:
            return cc.forward_from_motor_angles(theta_rad, self.geometry)
        L = cc.lengths_from_motor_angles(theta_rad, self._rest, self.geometry.winch_radius_m)
        return cc.forward_kinematics_newton(L, self.geometry)

    def _describe_extra(self) -> dict[str, Any]:
        return {"method": self.method, "rest_length_m": self._rest}


class RoutedTendonIK(AnalyticalIK):
    """Routed-tendon CC IK of the soft arm (thesis Section 3.6)."""

    model_kind = "analytical-routed"
    payload_aware = False

    def __init__(self, geometry: NeckGeometry, workspace: Workspace | None = None) -> None:
        super().__init__(geometry, workspace)
        if geometry.routing_radius_m is None:
            raise ValueError(f"neck {geometry.name!r} has no routing_radius_m")

    @property
    def rest_length_m(self) -> float:
        return self.geometry.length_m

    def _motor_angles(self, alpha, beta, payload):
        return routed.routed_motor_angles(alpha, beta, self.geometry)

    def _motor_angles_one(self, alpha, beta, payload):
        return routed.routed_motor_angles_scalar(alpha, beta, self.geometry)

    def _cable_lengths(self, alpha, beta, payload):
        return routed.routed_lengths(alpha, beta, self.geometry)

    def _forward_rad(self, theta_rad, payload_kg=None):
        """DK in closed form (see :func:`neckid.kinematics.routed.routed_forward`)."""
        return routed.routed_forward(theta_rad, self.geometry)


class SpringIK(AnalyticalIK):
    """Static-model IK of the spring-based neck (thesis Section 4.1), payload-aware.

    The platform pose, the payload and the spring's beam-column equilibrium give
    the arc offsets (s0, t0) and the cable tensions; Equation 4.11 then gives the
    cable lengths. See :mod:`neckid.kinematics.spring` for the model and its
    assumptions.
    """

    model_kind = "analytical-spring"
    payload_aware = True

    def __init__(self, geometry: NeckGeometry, workspace: Workspace | None = None) -> None:
        super().__init__(geometry, workspace)
        if geometry.spring is None:
            raise ValueError(f"neck {geometry.name!r} has no spring parameters")
        from neckid.kinematics import spring

        self._spring = spring
        self._rest = float(spring.spring_static(np.zeros(1), np.zeros(1), np.zeros(1),
                                                geometry).cable_lengths[0, 0])

    @property
    def rest_length_m(self) -> float:
        return self._rest

    def _motor_angles(self, alpha, beta, payload):
        lengths = self._cable_lengths(alpha, beta, payload)
        return cc.motor_angles_from_lengths(lengths, self._rest, self.geometry.winch_radius_m)

    def _state(self, alpha, beta, payload):
        state = self._spring.spring_static(alpha, beta, payload, self.geometry)
        if not state.converged.all():
            # Never turn a pose without a feasible equilibrium into a motor command.
            k = int(np.flatnonzero(~state.converged)[0])
            raise InputError(
                f"pose (inclination {np.degrees(alpha[k]):.6g} deg, orientation "
                f"{np.degrees(beta[k]):.6g} deg, payload {payload[k]:.6g} kg): the spring "
                f"model finds no equilibrium with non-negative tensions"
            )
        return state

    def _cable_lengths(self, alpha, beta, payload):
        return self._state(alpha, beta, payload).cable_lengths

    def tensions(self, inclination_deg: ArrayLike, orientation_deg: ArrayLike,
                 payload_kg: ArrayLike | None = None) -> np.ndarray:
        """Cable tensions at the static equilibrium, N, shape (n, 3) (or (3,) for scalars)."""
        poses = validate_poses(inclination_deg, orientation_deg, payload_kg,
                               self.workspace, self.payload_max_kg)
        out = self._state(*poses).tensions
        if np.ndim(inclination_deg) == 0 and np.ndim(orientation_deg) == 0 and np.ndim(payload_kg) == 0:
            return out[0]
        return out

    def _forward_rad(self, theta_rad, payload_kg=None):
        """DK by Gauss-Newton on the static model's cable lengths at the given payload."""
        th = np.asarray(theta_rad, float)
        flat = th.reshape(-1, 3)
        pay = np.broadcast_to(np.asarray(0.0 if payload_kg is None else payload_kg, float),
                              (flat.shape[0],))
        L = cc.lengths_from_motor_angles(flat, self._rest, self.geometry.winch_radius_m)
        res = cc.forward_newton(
            L, lambda a, b, idx: self._spring.spring_static(a, b, pay[idx], self.geometry).cable_lengths,
            self.geometry)
        shape = th.shape[:-1]
        return cc.ForwardResult(*(x.reshape(shape) for x in res))

    def _describe_extra(self) -> dict[str, Any]:
        return {"rest_length_m": self._rest}


def analytical_ik(geometry: NeckGeometry, **kwargs: Any) -> AnalyticalIK:
    """The analytical IK that matches ``geometry.kind``."""
    if geometry.kind == "soft-link":
        return ConstantCurvatureIK(geometry, **kwargs)
    if geometry.kind == "soft-arm":
        return RoutedTendonIK(geometry, **kwargs)
    if geometry.kind == "spring":
        return SpringIK(geometry, **kwargs)
    raise ValueError(f"no analytical model for kind {geometry.kind!r}")
