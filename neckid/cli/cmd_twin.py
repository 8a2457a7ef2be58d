"""``neckid twin``: the virtual neck's settled pose for three motor angles."""

from __future__ import annotations

import math

from neckid.cli.common import add_command, emit_json, finite_float

__all__ = ["register"]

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
    p.add_argument("--payload", type=finite_float("--payload"), default=0.0,
                   help="payload on the platform, kg (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the manufacturing offsets")
    p.add_argument("--config", default=None,
                   help="twin config YAML (default configs/twin/<neck>.yaml)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_run)


def _run(args) -> int:
    from neckid.twin import VirtualNeck, load_twin_config

    config = load_twin_config(args.config) if args.config else None
    neck = VirtualNeck(args.neck, config, seed=args.seed)
    res = neck.settle(list(args.motor_angles), args.payload)
    ori = float(res.orientation_rad[0])
    out = {
        "neck": neck.geometry.name,
        "seed": args.seed,
        "motor_angles_rad": list(args.motor_angles),
        "payload_kg": args.payload,
        "inclination_deg": math.degrees(float(res.inclination_rad[0])),
        "orientation_deg": None if math.isnan(ori) else math.degrees(ori),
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
