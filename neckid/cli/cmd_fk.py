"""``neckid fk``: cable lengths or motor angles to the platform pose (analytical DK)."""

from __future__ import annotations

import argparse
import math

import numpy as np

from neckid.cli.common import add_command, check_payload, emit_json, finite_float, printable_pose_deg
from neckid.errors import InputError
from neckid.ik import analytical_ik
from neckid.kinematics import lengths_from_motor_angles, motor_angles_from_lengths
from neckid.necks import get_neck

__all__ = ["register", "forward_pose"]

DESCRIPTION = """Direct kinematics: the three cable lengths (m) or motor angles (rad) to the
platform pose, inclination_deg and orientation_deg (orientation is null at zero
inclination, where it is undefined). Conventions: cable i at 90/210/330 deg,
orientation from X towards Y, theta_i = (L_rest - L_i) / r.

examples:
  neckid fk --neck thesis-soft --motor-angles 2.3876 -1.0853 -1.0853
  neckid fk --neck thesis-soft --cable-lengths 0.08909 0.11514 0.11514 --json
  neckid fk --neck spring --motor-angles 1.5 -0.5 -0.5 --payload 1.0 --json

Bad input (NaN, inf, a non-positive length, a pose outside the workspace, a wrong
number of values) exits with status 2 and one line on stderr."""

# Lengths are accepted when their pose lies within the workspace up to this slack
# (deg): values read back from encoders carry quantisation noise.
_SLACK_DEG = 1e-6


def forward_pose(neck: str, lengths=None, motor_angles=None, payload: float | None = None) -> dict:
    """DK for one set of values; validated. Returns the JSON-ready result."""
    ik = analytical_ik(get_neck(neck))
    g = ik.geometry
    values = lengths if lengths is not None else motor_angles
    name = "cable_lengths_m" if lengths is not None else "motor_angles_rad"
    arr = np.asarray(values, float)
    if arr.shape != (3,):
        raise InputError(f"{name}: expected 3 values, got {arr.size}")
    for k, v in enumerate(arr):
        if not math.isfinite(v):
            raise InputError(f"{name}[{k}]={float(v)!r}: must be a finite number")
    check_payload(payload, g, "payload_kg", ik=ik)
    if lengths is not None:
        if arr.min() <= 0:
            k = int(np.argmin(arr))
            raise InputError(f"cable_lengths_m[{k}]={float(arr[k])!r}: must be > 0")
        theta = motor_angles_from_lengths(arr, ik.rest_length_m, g.winch_radius_m)
    else:
        theta = arr
        lengths_m = lengths_from_motor_angles(arr, ik.rest_length_m, g.winch_radius_m)
        if lengths_m.min() <= 0:
            k = int(np.argmin(lengths_m))
            raise InputError(
                f"motor_angles_rad[{k}]={float(arr[k])!r}: winds in more than the whole cable "
                f"(limit {ik.rest_length_m / g.winch_radius_m:.4g} rad)"
            )
    res = ik.forward(theta[None, :], None if payload is None else np.array([payload]))
    inc = float(res.inclination_deg[0])  # the IK's forward() speaks degrees
    hi = g.workspace.inclination_max_deg
    if not math.isfinite(inc) or inc > hi + _SLACK_DEG:
        raise InputError(
            f"{name}={arr.tolist()}: gives inclination {inc:.6g} deg, above the workspace maximum {hi} deg"
        )
    ori = float(res.orientation_deg[0])
    inc, ori = printable_pose_deg(inc, ori)
    return {
        "neck": g.name,
        "inclination_deg": inc,
        "orientation_deg": ori,
        "cc_residual_m": float(res.residual[0]),
        "motor_angles_rad": theta.tolist(),
        "cable_lengths_m": lengths_from_motor_angles(theta, ik.rest_length_m, g.winch_radius_m).tolist(),
    }


def _run(args: argparse.Namespace) -> int:
    if (args.cable_lengths is None) == (args.motor_angles is None):
        raise InputError("give exactly one of --cable-lengths L1 L2 L3 or --motor-angles T1 T2 T3")
    out = forward_pose(args.neck, args.cable_lengths, args.motor_angles, args.payload)
    if args.json:
        emit_json(out)
    else:
        ori = "undefined (zero inclination)" if out["orientation_deg"] is None else f"{out['orientation_deg']:.6f} deg"
        print(f"neck {out['neck']}: inclination {out['inclination_deg']:.6f} deg, orientation {ori}")
        print(f"  constant-curvature residual {out['cc_residual_m']:.3g} m")
    return 0


def register(sub) -> None:
    p = add_command(sub, "fk", help="cable lengths / motor angles -> pose", description=DESCRIPTION)
    p.add_argument("--neck", required=True, help="neck preset name or YAML path")
    p.add_argument("--cable-lengths", nargs=3, type=finite_float("cable_length_m"),
                   metavar=("L1", "L2", "L3"), help="cable lengths, m")
    p.add_argument("--motor-angles", nargs=3, type=finite_float("motor_angle_rad"),
                   metavar=("T1", "T2", "T3"), help="motor angles, rad")
    p.add_argument("--payload", type=finite_float("payload_kg"), metavar="KG",
                   help="payload, kg, within the neck's limits.payload_max_kg (the spring neck's DK "
                        "depends on it; necks whose model takes no payload refuse one other than 0)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_run)
