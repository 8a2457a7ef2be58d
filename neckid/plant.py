"""The plant interface: what a neck offers whoever drives it.

A *plant* is the virtual neck's simulator (:mod:`neckid.twin`), the neck on a
CAN bus (the hardware layer), or a test double. Recording, deployment and
evaluation drive any of them through this protocol alone, so they are one code
path whatever the neck. It lives below the twin, the recorder and the hardware
layer, which all import it and none of which imports the others for it.

Units: motor targets and encoder positions in rad at the winch shaft, velocity
in rad/s, effort in the plant's own unit (A of motor current on the drives),
time in s since the plant started, IMU orientation as a unit quaternion
(x, y, z, w) of the platform in the base frame.
"""

from __future__ import annotations

from typing import Iterable, Protocol, runtime_checkable

import numpy as np

__all__ = ["ImuReading", "Plant", "PayloadSettable", "SampledPlant", "can_set_payload"]


class ImuReading(Protocol):
    """One IMU sample: its own time stamp (s, the IMU's clock, with its lag) and
    the platform orientation as a unit quaternion (x, y, z, w)."""

    t_s: float
    quaternion_xyzw: np.ndarray


@runtime_checkable
class Plant(Protocol):
    """What the recorder, the deployment and the evaluation need of a neck.

    ``command`` takes the three motor targets (rad, shape (3,)), already
    validated by the caller's IK and safety checks; a plant may refuse a target
    again (its own limits) by raising :class:`neckid.errors.InputError`.
    """

    @property
    def time_s(self) -> float: ...

    def command(self, motor_targets_rad: np.ndarray) -> None: ...

    def advance(self, duration_s: float) -> None: ...

    def read_encoders(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position rad, velocity rad/s, effort), each of shape (3,)."""
        ...

    def read_imu(self) -> ImuReading: ...


@runtime_checkable
class PayloadSettable(Protocol):
    """A plant whose payload can be set: a simulator. A real neck cannot change its
    head by software, so setting the payload is not part of :class:`Plant`."""

    def set_payload(self, kg: float) -> None: ...


@runtime_checkable
class SampledPlant(Protocol):
    """A plant that can advance over a whole dwell at once and return every sample
    (the twin batches its statics over a pose this way): one tuple
    ``(time_s, position, velocity, effort, imu)`` per sample instant."""

    def advance_sampled(self, duration_s: float, period_s: float) -> Iterable[tuple]: ...


def can_set_payload(plant: object) -> bool:
    """True when ``plant`` is a simulator whose payload can be set."""
    return isinstance(plant, PayloadSettable)
