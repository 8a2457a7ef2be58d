"""``neckid twin``: the virtual neck's settled pose for three motor angles."""

from __future__ import annotations

import math

import numpy as np

from neckid.cli.common import (
    add_command,
    check_payload,
    emit_json,
    finite_float,
    printable_pose_deg,
    seed_int,
)
from neckid.errors import InputError

__all__ = ["register", "load_twin_config_for"]

DESCRIPTION = """Settle the virtual neck (rod statics, cables, gravity) at three motor angles.

Motor angles are in rad (positive winds the cable in), the payload in kg. The
pose printed is the settled platform pose of the physics-based twin, not the
constant-curvature model's.

examples:
  neckid twin --neck thesis-soft --motor-angles 2.3876 -1.0853 -1.0853 --json
  neckid twin --neck thesis-soft --motor-angles 2.3876 -1.0853 -1.0853 --payload 1.0
  neckid twin --neck spring --motor-angles 1.9 -0.7 -0.7 --seed 3 --config configs/twin/spring.yaml
"""


def register(sub) -> None:
    p = add_command(sub, "twin", help="settled pose of the virtual neck for motor angles",
                    description=DESCRIPTION)
    p.add_argument("--neck", required=True, help="neck preset name or YAML path")
    p.add_argument("--motor-angles", nargs=3, required=True, metavar=("T1", "T2", "T3"),
                   type=finite_float("--motor-angles"), help="motor angles, rad")
    p.add_argument("--payload", type=finite_float("--payload", 0.0), default=0.0,
                   help="payload on the platform, kg (default 0), within the neck's limits.payload_max_kg")
    p.add_argument("--seed", type=seed_int(), default=0,
                   help="seed of the manufacturing offsets, 0 .. 2**32-1 (default 0)")
    p.add_argument("--config", default=None,
                   help="twin config YAML of this neck (default configs/twin/<neck>.yaml); "
                        "an empty file or one naming another neck is refused")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_run)


def load_twin_config_for(path: str, neck: str):
    """The twin config ``path``, refused when it names another neck than ``neck``.

    The loader (:func:`neckid.twin.load_twin_config`) already refuses an empty file
    (or one holding only comments) and a file without its ``neck:``, each in one
    line naming the file; a config of another neck (its stiffness, play,
    pretension) would simulate the wrong neck, so it is refused here."""
    from neckid.twin import load_twin_config

    config = load_twin_config(path)
    if config.neck and config.neck != neck:
        raise InputError(f"--config {path!r} is the twin config of neck {config.neck!r}, "
                         f"not of --neck {neck!r}")
    return config


def _run(args) -> int:
    from neckid.necks import get_neck
    from neckid.twin import VirtualNeck

    geometry = get_neck(args.neck)
    check_payload(args.payload, geometry)
    config = load_twin_config_for(args.config, geometry.name) if args.config else None
    neck = VirtualNeck(geometry, config, seed=args.seed)
    res = neck.settle(list(args.motor_angles), args.payload)
    if not (np.all(np.isfinite(res.inclination_rad)) and np.all(np.isfinite(res.position_m))):
        # A NaN pose is no answer: it comes from a config whose values overflow the
        # statics (e.g. gravity 1e308), never from a pose the neck can take.
        raise InputError(f"the virtual neck gave no finite pose for motor angles "
                         f"{[float(t) for t in args.motor_angles]} rad"
                         + (f" with --config {args.config!r} (check its values)" if args.config else ""))
    inc_deg, ori_deg = printable_pose_deg(math.degrees(float(res.inclination_rad[0])),
                                          math.degrees(float(res.orientation_rad[0])))
    out = {
        "neck": neck.geometry.name,
        "seed": args.seed,
        "motor_angles_rad": list(args.motor_angles),
        "payload_kg": args.payload,
        "inclination_deg": inc_deg,
        "orientation_deg": ori_deg,
        "tensions_n": res.tensions_n[0],
        "position_m": res.position_m[0],
        "converged": bool(res.converged[0]),
    }
    if args.json:
        emit_json(out)
    else:
        o = "undefined" if out["orientation_deg"] is None else f"{out['orientation_deg']:.3f}"
        print(f"inclination {out['inclination_deg']:.3f} deg, orientation {o} deg")
        print("tensions " + " ".join(f"{t:.3f}" for t in res.tensions_n[0]) + " N")
        print("position " + " ".join(f"{x:.5f}" for x in res.position_m[0]) + " m")
        if not out["converged"]:
            print("warning: the statics did not converge")
    return 0
