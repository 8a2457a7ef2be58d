"""How well an IK reproduces measured motor angles (thesis Section 5.3).

The thesis scores its networks by the error between the motor angles a model
gives for the measured pose and the motor angles measured with it: MSE (rad^2),
R^2 (mean over the three motors) and here also the RMSE in degrees. Used by the
trainers (validation metrics) and the reports (comparison tables) alike.
"""

from __future__ import annotations

import math

import numpy as np

from neckid.units import RAD2DEG

__all__ = ["MOTOR_COLUMNS", "evaluate_ik"]

MOTOR_COLUMNS = ("theta1_rad", "theta2_rad", "theta3_rad")


def evaluate_ik(ik, frame) -> dict[str, float]:
    """Errors of ``ik`` on the rows of a dataset frame (measured pose -> measured motors).

    The payload column is passed to payload-aware models only (``ik.payload_aware``).
    """
    payload = frame["payload_kg"].to_numpy() if ik.payload_aware else None
    p = np.asarray(ik.motor_angles(frame["inclination_deg"].to_numpy(),
                                   frame["orientation_deg"].to_numpy(), payload), float).reshape(-1, 3)
    y = frame[list(MOTOR_COLUMNS)].to_numpy()
    err = p - y
    ss_res = (err ** 2).sum(axis=0)
    ss_tot = ((y - y.mean(axis=0)) ** 2).sum(axis=0)
    r2 = float(np.mean(1.0 - ss_res / np.where(ss_tot > 0, ss_tot, 1.0)))
    mse = float(np.mean(err ** 2))
    return {"mse": mse, "r2": r2, "rmse_deg": math.sqrt(mse) * RAD2DEG, "n": int(len(frame))}
