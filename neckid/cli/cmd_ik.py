"""``neckid ik``: poses to motor angles with any model of the IK interface."""

from __future__ import annotations

import argparse
import contextlib
import re

import numpy as np

from neckid.cli.common import add_command, check_payload, check_training_domain, emit_json, finite_float
from neckid.cli.common import resolve_ik as common_resolve_ik
from neckid.errors import InputError
from neckid.ik import AnalyticalIK, EnsembleIK, InverseKinematics
from neckid.necks import get_neck
from neckid.units import wrap_deg

__all__ = ["register", "resolve_ik", "read_poses_csv"]

DESCRIPTION = """Inverse kinematics: platform pose (inclination, orientation; payload) to the
three motor angles in rad, theta_i = (L_rest - L_i) / r (positive winds cable i in).

examples:
  neckid ik --neck thesis-soft --inclination 20 --orientation 90
  neckid ik --neck teo --inclination 15 --orientation 225 --json
  neckid ik --neck spring --inclination 20 --orientation 90 --payload 1.0 --json
  neckid ik --neck thesis-soft --poses poses.csv --json       # columns inclination_deg, orientation_deg[, payload_kg]
  neckid ik --neck thesis-soft --model runs/best/model --inclination 20 --orientation 90
  neckid ik --neck spring --model runs/ens/model --inclination 20 --orientation 90 --payload 0.3 --json --strict

Bad input (NaN, inf, an inclination outside the workspace, an unknown neck, a malformed
CSV, a payload above the neck's limit or given to a model that takes none) exits with
status 2 and one line on stderr; nothing reaches stdout. A learned model warns outside
its training domain; --strict refuses instead. A seed ensemble (neckid train --seeds)
prints each prediction with its spread (spread_rad: the largest per-motor standard
deviation over its members, rad) and also warns, or refuses under --strict, where the
spread exceeds the limit recorded at training."""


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


_INDEX = re.compile(r"\(index (\d+)\)")


@contextlib.contextmanager
def _file_lines(path: str | None):
    """Errors about pose ``(index i)`` of a --poses file name its file line instead
    (1-based, the header is line 1), as the CSV reader's own errors do."""
    try:
        yield
    except InputError as exc:
        if path is None:
            raise
        text = _INDEX.sub(lambda m: f"(line {int(m.group(1)) + 2} of {path})", str(exc))
        raise InputError(text) from None


def _run(args: argparse.Namespace) -> int:
    if args.poses is None and (args.inclination is None or args.orientation is None):
        raise InputError("give --inclination and --orientation, or --poses FILE.csv")
    if args.poses is not None and (args.inclination is not None or args.orientation is not None):
        raise InputError("--poses cannot be combined with --inclination/--orientation")
    ik = resolve_ik(args.neck, args.model)
    check_payload(args.payload, ik.geometry, "--payload", ik=ik)
    if args.poses is not None:
        inc, ori, pay = read_poses_csv(args.poses, ik.geometry.limits)
        with _file_lines(args.poses):
            check_payload(pay, ik.geometry, f"--poses {args.poses} payload_kg", ik=ik)
        if pay is None and args.payload is not None:
            pay = np.full(inc.shape, args.payload)
        batch = True
    else:
        inc, ori = args.inclination, args.orientation
        pay = args.payload
        batch = False
    with _file_lines(args.poses if batch else None):
        # Exact wrap into [0, 360); a magnitude that cannot keep 1e-6 deg is refused
        # (1e20 would give motor angles that contradict the cable lengths).
        ori = wrap_deg(ori, "orientation_deg") if batch else float(wrap_deg(ori, "orientation_deg"))
        check_training_domain(ik, inc, ori, pay, strict=args.strict)
        # A seed ensemble reports its members' spread with every prediction.
        pred = ik.motor_angles_spread(inc, ori, pay) if isinstance(ik, EnsembleIK) else None
        theta = pred.motor_angles_rad if pred is not None else ik.motor_angles(inc, ori, pay)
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
    limit = None if pred is None or ik.spread is None else ik.spread.threshold_rad
    if pred is not None:
        result["spread_rad"] = pred.spread_rad.tolist()
        result["spread_max_rad"] = pred.spread_max_rad.tolist()
        result["spread_limit_rad"] = limit
        result["n_members"] = ik.n_members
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
    spreads = None if pred is None else np.atleast_1d(pred.spread_max_rad)
    if spreads is not None:
        shown = "none" if limit is None else f"{limit:.6f} rad"
        print(f"ensemble of {ik.n_members} members; spread_rad: the largest per-motor standard "
              f"deviation over the members (limit {shown})")
        header += f"  {'spread_rad':>10}"
    print(header)
    for k in range(rows.shape[0]):
        line = f"{incs[k]:9.3f} {oris[k]:10.3f}  " + " ".join(f"{v:11.6f}" for v in rows[k])
        if lens is not None:
            line += "  " + " ".join(f"{v:9.6f}" for v in lens[k])
        if spreads is not None:
            line += f"  {spreads[k]:10.6f}"
        print(line)
    return 0


def register(sub) -> None:
    p = add_command(sub, "ik", help="pose -> motor angles (analytical or learned model)",
                    description=DESCRIPTION)
    p.add_argument("--neck", required=True, help="neck preset name or YAML path (e.g. thesis-soft)")
    p.add_argument("--inclination", type=finite_float("inclination_deg"), metavar="DEG")
    p.add_argument("--orientation", type=finite_float("orientation_deg"), metavar="DEG")
    p.add_argument("--payload", type=finite_float("payload_kg"), metavar="KG",
                   help="payload on the platform, kg, within the neck's limits.payload_max_kg; a model "
                        "that takes no payload refuses one other than 0")
    p.add_argument("--poses", metavar="FILE.csv", help="batch of poses (CSV)")
    p.add_argument("--model", metavar="DIR", help="an exported model folder (default: analytical)")
    p.add_argument("--strict", action="store_true",
                   help="refuse a pose or payload outside a learned model's training domain, or "
                        "whose ensemble spread exceeds its limit (default: a warning on stderr)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_run)
