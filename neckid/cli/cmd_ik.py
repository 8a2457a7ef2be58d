"""``neckid ik``: poses to motor angles with any model of the IK interface."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from neckid.cli.common import add_command, emit_json, finite_float
from neckid.cli.common import resolve_ik as common_resolve_ik
from neckid.errors import InputError
from neckid.ik import AnalyticalIK, InverseKinematics
from neckid.necks import get_neck

__all__ = ["register", "resolve_ik", "read_poses_csv"]

DESCRIPTION = """Inverse kinematics: platform pose (inclination, orientation; payload) to the
three motor angles in rad, theta_i = (L_rest - L_i) / r (positive winds cable i in).

examples:
  neckid ik --neck thesis-soft --inclination 20 --orientation 90
  neckid ik --neck teo --inclination 15 --orientation 225 --json
  neckid ik --neck spring --inclination 20 --orientation 90 --payload 1.0 --json
  neckid ik --neck thesis-soft --poses poses.csv --json       # columns inclination_deg, orientation_deg[, payload_kg]
  neckid ik --neck thesis-soft --model runs/best/model --inclination 20 --orientation 90

Bad input (NaN, inf, an inclination outside the workspace, an unknown neck, a malformed
CSV) exits with status 2 and one line on stderr; nothing reaches stdout."""


def resolve_ik(neck: str, model: str | None) -> InverseKinematics:
    """The analytical IK of ``neck``, or the model folder ``model`` checked against that neck."""
    return common_resolve_ik(get_neck(neck), model)


def read_poses_csv(path: str, limits=None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Read ``inclination_deg, orientation_deg[, payload_kg]`` strictly (:mod:`neckid.csvio`).

    Orientations are wrapped into [0, 360) deg; payloads, with ``limits`` (a
    :class:`neckid.necks.limits.Limits`), are checked against ``payload_max_kg``.
    Errors name the file line, the column and the value; the pose ranges are the IK's.
    """
    from neckid.csvio import read_numeric_csv

    table = read_numeric_csv(path, required=("inclination_deg", "orientation_deg"),
                             optional=("payload_kg",), label=f"--poses {path!r}")
    pay = None
    if "payload_kg" in table:
        hi = limits.payload_max_kg if limits is not None else np.inf
        pay = table.check_range("payload_kg", 0.0, hi, "kg")
    return table["inclination_deg"], table.wrap_angle_deg("orientation_deg"), pay


def _run(args: argparse.Namespace) -> int:
    if args.poses is None and (args.inclination is None or args.orientation is None):
        raise InputError("give --inclination and --orientation, or --poses FILE.csv")
    if args.poses is not None and (args.inclination is not None or args.orientation is not None):
        raise InputError("--poses cannot be combined with --inclination/--orientation")
    ik = resolve_ik(args.neck, args.model)
    if args.poses is not None:
        inc, ori, pay = read_poses_csv(args.poses, ik.geometry.limits)
        if pay is None and args.payload is not None:
            pay = np.full(inc.shape, args.payload)
        batch = True
    else:
        inc, ori = args.inclination, args.orientation
        pay = args.payload
        batch = False
    theta = ik.motor_angles(inc, ori, pay)
    lengths = ik.cable_lengths(inc, ori, pay) if isinstance(ik, AnalyticalIK) else None
    result = {
        "neck": ik.geometry.name,
        "model": ik.model_id,
        "inclination_deg": inc.tolist() if batch else inc,
        "orientation_deg": ori.tolist() if batch else ori,
        "payload_kg": (pay.tolist() if batch and pay is not None else pay),
        "motor_angles_rad": theta.tolist(),
    }
    if lengths is not None:
        result["cable_lengths_m"] = lengths.tolist()
    if args.json:
        emit_json(result)
        return 0
    rows = theta.reshape(-1, 3)
    lens = None if lengths is None else lengths.reshape(-1, 3)
    incs, oris = np.atleast_1d(inc), np.atleast_1d(ori)
    print(f"model {ik.model_id} (neck {ik.geometry.name})")
    header = f"{'incl_deg':>9} {'orient_deg':>10}  {'theta1_rad':>11} {'theta2_rad':>11} {'theta3_rad':>11}"
    if lens is not None:
        header += f"  {'L1_m':>9} {'L2_m':>9} {'L3_m':>9}"
    print(header)
    for k in range(rows.shape[0]):
        line = f"{incs[k]:9.3f} {oris[k]:10.3f}  " + " ".join(f"{v:11.6f}" for v in rows[k])
        if lens is not None:
            line += "  " + " ".join(f"{v:9.6f}" for v in lens[k])
        print(line)
    return 0


def register(sub) -> None:
    p = add_command(sub, "ik", help="pose -> motor angles (analytical or learned model)",
                    description=DESCRIPTION)
    p.add_argument("--neck", required=True, help="neck preset name or YAML path (e.g. thesis-soft)")
    p.add_argument("--inclination", type=finite_float("inclination_deg"), metavar="DEG")
    p.add_argument("--orientation", type=finite_float("orientation_deg"), metavar="DEG")
    p.add_argument("--payload", type=finite_float("payload_kg"), metavar="KG",
                   help="payload on the platform, kg (payload-aware models use it)")
    p.add_argument("--poses", metavar="FILE.csv", help="batch of poses (CSV)")
    p.add_argument("--model", metavar="DIR", help="an exported model folder (default: analytical)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_run)
