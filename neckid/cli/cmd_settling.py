"""``neckid settling``: the recorded closed-loop settling of the spring neck against the twin's."""

from __future__ import annotations

from pathlib import Path

from neckid.argtypes import payload_list
from neckid.cli.common import add_command, add_output_args, emit_json, finite_float, seed_int
from neckid.errors import InputError

__all__ = ["register", "run"]

DESCRIPTION = """How fast does the outer IMU loop settle (thesis Section 6.4.1, Figure 6.11)?
Measures the settling time of every step of data/humasoft/spring-closed-loop (target
inclination 15 deg at orientations 0, 45, 90; payloads 0..1 kg), runs the twin's spring
neck through neckid's outer loop on the same steps and compares them: per payload and
segment the twin / recorded ratio (acceptance: within 30 %). Settling: the first time
from which the IMU inclination stays within +-BAND deg of the target to the end of the
5 s segment (and lasts at least 1 s); the orientation likewise around its own final
value, with the same tilt displacement (3.8 deg at 15 deg). Definitions and the
evidence for the loop's set-up: neckid/report/settling.py. Writes settling.csv,
settling.md (the table), settling.json (with the recorded IMU's lag behind the encoders,
a first-order fit) and settling.png (recorded vs twin traces).

The loop (--loop): "identified" (default) runs the group's law as the recorded controller
signals show it (neckid/report/loop_id.py: u = C(z) e on the inclination error, a PI with one
more pole, every 20 ms, the target orientation, through the CC IK; the law in
configs/control/spring-group-loop.yaml, written by --identify-loop); "thesis" runs neckid's
outer loop with the thesis gains (kp 2.99, ki 22.744, lambda 0.9) as OuterLoop applies them.
A twin segment under the identified law whose inclination error grows past its first value by
5 deg is stopped and reported as "not settled (diverged at t)".

The twin run takes minutes per segment (a 50 Hz loop for 5 s, each step a statics solve of the
twin): 2 to 5 min for the quasi-static twin on a loaded 2-core machine, longer for the rocking one.

examples:
  neckid settling --data data/humasoft --out reports/settling
  neckid settling --data data/humasoft --out reports/settling-quick --payloads 0,1 --json
  neckid settling --data data/humasoft --out reports/settling-band05 --band-deg 0.5
  neckid settling --data data/humasoft --out reports/settling-imu015 --imu-filter-s 0.15
  neckid settling --data data/humasoft --out reports/settling-thesis --loop thesis
  neckid settling --data data/humasoft --out reports/settling-fk-unit --drive-unit group-fk --payloads 0,0.2
  neckid settling --data data/humasoft --out reports/settling-rocking --twin-config configs/twin/spring-rocking.yaml
  neckid settling --data data/humasoft --out reports/settling-lz --twin-config configs/twin/spring-loaded-zero-rocking.yaml
  neckid settling --data data/humasoft --out reports/settling-delay --twin-config configs/twin/spring-loaded-zero-rocking.yaml --command-delay-s 0.28
  neckid settling --data data/humasoft --out reports/settling-lopo --twin-config configs/twin/spring-loaded-zero-rocking.yaml --lopo-statics
  neckid settling --data data/humasoft --identify-loop configs/control/spring-group-loop.yaml --force
  neckid settling --data data/humasoft --plant-check --twin-config configs/twin/spring-rocking.yaml
"""


def register(sub) -> None:
    p = add_command(sub, "settling", help="closed-loop settling: recorded spring neck vs the twin",
                    description=DESCRIPTION)
    p.add_argument("--data", default="data/humasoft", help="the HumaSoft data folder (default data/humasoft)")
    add_output_args(p, required=False, help="report folder to write (never around --data); required but with --identify-loop")
    p.add_argument("--payloads", type=payload_list("--payloads"), default=None,
                   help="payloads to compare, kg, separated by commas (default: all six, 0,0.2,...,1)")
    p.add_argument("--band-deg", type=finite_float("--band-deg", 0.0, 15.0, lo_open=True), default=None,
                   help="settling band of the inclination, deg (default 1)")
    p.add_argument("--twin-config", default=None, metavar="FILE.yaml",
                   help="twin config of the spring neck (default: the shipped configs/twin/spring.yaml, "
                        "quasi-static; configs/twin/spring-rocking.yaml adds the head's rocking fitted "
                        "on the open-loop steps, and runs far longer where that twin oscillates; "
                        "configs/twin/spring-loaded-zero[-rocking].yaml zero the cables on the loaded neck, "
                        "neckid/report/settling.py says why)")
    p.add_argument("--imu-filter-s", type=finite_float("--imu-filter-s", 0.0), default=None,
                   help="what-if: the twin IMU's filter time constant, s (default: the twin config's)")
    p.add_argument("--loop", choices=("identified", "thesis"), default="identified",
                   help="identified: the group's law fitted on the recorded controller signals (default); "
                        "thesis: neckid's outer loop at the thesis gains, 20 ms, engaged at once")
    p.add_argument("--loop-config", default=None, metavar="FILE.yaml",
                   help="with --loop identified: a law YAML (default the shipped "
                        "configs/control/spring-group-loop.yaml); with --loop thesis: an outer-loop YAML "
                        "(OuterLoopConfig keys)")
    p.add_argument("--drive-unit", choices=("law", "rad", "group-fk"), default="law",
                   help="with --loop identified: what one recorded control unit is at the motor shaft: the "
                        "law file's (default; the shipped one: rad), rad, or group-fk (42.78 deg, the unit of "
                        "the group's own kinematics columns); neckid/report/loop_id.py weighs the two")
    p.add_argument("--command-delay-s", type=finite_float("--command-delay-s", 0.0, 2.5), default=0.0,
                   help="what-if, with --loop identified: every command reaches the twin's motors this much "
                        "later, s (default 0; the recordings' motors follow the controller 0.28 s late, "
                        "neckid/report/settling.py command_delay_fit)")
    p.add_argument("--lopo-statics", action="store_true",
                   help="per payload, refit the twin's bending and winch scales on the held poses of the "
                        "open-loop, step and the OTHER payloads' closed-loop recordings (read at the drive unit) "
                        "before running it: a leave-one-payload-out prediction (neckid/report/settling.py "
                        "lopo_statics_twin); settling times are never fitted")
    p.add_argument("--plant-check", action="store_true",
                   help="no loop: send each recorded segment's settled motor targets (read at --drive-unit) "
                        "open loop to the twin and print its inclination against the recorded one (the twin's "
                        "plant under the group's own commands); needs no --out")
    p.add_argument("--identify-loop", default=None, metavar="FILE.yaml",
                   help="fit the group's law on the recorded controller signals of --data, write it to "
                        "FILE.yaml (refused if it exists, unless --force) and print the fit; no twin run")
    p.add_argument("--seed", type=seed_int(), default=0, help="seed of the twin (default 0)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from neckid.cli.cmd_twin import load_twin_config_for
    from neckid.necks.presets import configs_dir
    from neckid.outputs import check_output_folder, output_folder
    from neckid.report import settling as st

    if args.identify_loop:
        return _identify(args)
    if args.plant_check:
        return _plant_check(args)
    if args.out is None:
        raise InputError("--out: required for the settling run (only --identify-loop runs without it)")
    if args.twin_config is None:  # the shipped preset, wherever neckid runs from (package data in a wheel)
        args.twin_config = str(configs_dir() / "twin" / "spring.yaml")
    sources = [("--data", args.data), ("--twin-config", args.twin_config), ("--loop-config", args.loop_config)]
    check_output_folder(args.out, command="neckid settling", force=args.force, sources=sources)
    if not Path(args.data).is_dir():
        raise InputError(f"--data {args.data!r}: not a folder (the HumaSoft recordings, data/humasoft "
                         "in a clone of neckid)")
    band = st.INCLINATION_BAND_DEG if args.band_deg is None else args.band_deg
    twin_cfg = load_twin_config_for(args.twin_config, "spring")
    if args.imu_filter_s is not None:
        twin_cfg = twin_cfg.replace(imu={"filter_time_constant_s": args.imu_filter_s})
    loop, law = st.GROUP_LOOP, None
    if args.loop == "identified":
        from neckid.control.identify import load_identified_law

        law = load_identified_law(args.loop_config or configs_dir() / st.GROUP_LAW_CONFIG)
        if args.drive_unit != "law":
            from dataclasses import replace

            from neckid.datasets.humasoft_sources import CLOSED_LOOP_DEG_PER_UNIT
            from neckid.units import DEG2RAD

            law = replace(law, rad_per_unit=1.0 if args.drive_unit == "rad" else CLOSED_LOOP_DEG_PER_UNIT * DEG2RAD)
    elif args.loop_config:
        from neckid.control.outer_loop import load_outer_loop_config

        loop = load_outer_loop_config(args.loop_config)
    recorded = st.recorded_settling(args.data, band_deg=band, payloads_kg=args.payloads)
    rec_segs = [s for f in st.closed_loop_files(args.data) for s in st.read_closed_loop_segments(f)]
    payloads = sorted(set(recorded["payload_kg"]))
    targets = [(float(r.inclination_target_deg), float(r.orientation_target_deg))
               for r in recorded[recorded["payload_kg"] == payloads[0]].itertuples()]
    if args.command_delay_s > 0.0 and law is None:
        raise InputError("--command-delay-s: only with --loop identified (the group's law)")
    run_kw = dict(band_deg=band, targets_deg=targets, geometry="spring", loop_config=loop, seed=args.seed, law=law,
                  command_delay_s=args.command_delay_s)
    folds = None
    if args.lopo_statics:
        import pandas as pd

        parts, twin_segs, folds = [], [], []
        for p in payloads:  # each payload's twin fitted without that payload's closed-loop file
            fold = st.lopo_statics_twin(args.data, p, twin_cfg, rad_per_unit=law.rad_per_unit if law else 1.0)
            cal = fold["calibration"]
            folds.append({"held_out_kg": p, **cal.params, "rms_deg": cal.rms_deg, "max_abs_deg": cal.max_abs_deg,
                          "poses": cal.n_poses, "files": fold["files"]})
            df, segs = st.twin_settling([p], twin_config=fold["config"], **run_kw)
            parts.append(df)
            twin_segs.extend(segs)
        twin = pd.concat(parts, ignore_index=True)
    else:
        twin, twin_segs = st.twin_settling(payloads, progress=True, twin_config=twin_cfg, **run_kw)
    table = st.compare_settling(recorded, twin)
    summary = st.summarise(table)
    info = {"data": str(args.data), "band_deg": band, "payloads_kg": payloads, "seed": args.seed,
            "twin_config": str(args.twin_config), "imu_filter_time_constant_s": twin_cfg.imu.filter_time_constant_s,
            "loop_kind": args.loop,
            "loop": (law.as_dict() if law is not None else {k: getattr(loop, k) for k in loop.__dataclass_fields__}),
            "diverge_margin_deg": st.DIVERGE_MARGIN_DEG if law is not None else None,
            "recorded_imu_lag": st.imu_lag_fit(args.data), "lopo_statics": folds,
            "command_delay_s": args.command_delay_s}
    with output_folder(args.out, command="neckid settling", force=args.force, sources=sources) as work:
        st.write_settling_report(work, table, summary, info, rec_segs, twin_segs)
    out = Path(args.out)
    files = {k: str(out / f"settling.{k}") for k in ("csv", "md", "json", "png")}
    if args.json:
        emit_json({"summary": summary, "info": info, "files": files})
    else:
        print((out / "settling.md").read_text(), end="")
        print(f"wrote {', '.join(files.values())}")
    return 0


def _identify(args) -> int:
    """--identify-loop: fit the group's law and write it (neckid/report/loop_id.py)."""
    from neckid.outputs import output_file
    from neckid.report.loop_id import identify_group_loop, write_identified_law

    dest = Path(args.identify_loop)
    if dest.suffix not in (".yaml", ".yml"):
        raise InputError(f"--identify-loop {str(dest)!r}: expected a .yaml file")
    if not Path(args.data).is_dir():
        raise InputError(f"--data {args.data!r}: not a folder (the HumaSoft recordings, data/humasoft "
                         "in a clone of neckid)")
    # the project's one-file output: an existing file refused unless --force, a missing
    # folder named, the law written to a temporary sibling and renamed (never half a file)
    with output_file(dest, command="neckid settling", force=args.force, option="--identify-loop") as tmp:
        result = identify_group_loop(args.data)
        write_identified_law(tmp, result, f"neckid settling --data {args.data} --identify-loop {dest} --force")
    pooled, thesis = result["pooled"], result["thesis"]
    summary = {"law": result["law"].as_dict(), "rms_deg": pooled["rms_deg"],
               "held_out_rms_deg_max": pooled["held_out_rms_deg_max"],
               "structures_rms_deg": {k: v["rms_deg"] for k, v in result["structures"].items()},
               "gain_at_20_rad_s": pooled["gain_at_20_rad_s"], "thesis_gain_at_20_rad_s": thesis["gain_at_20_rad_s"],
               "file": str(dest)}
    if args.json:
        emit_json(summary)
    else:
        b = ", ".join(f"{x:.5g}" for x in pooled["b"])
        print(f"group law ({result['structure']}, {result['segments']} segments): b = [{b}], a = {pooled['a']:.5g}; "
              f"first command {pooled['first_gain']:.4f} x error, ki {pooled['ki_per_s']:.4f} /s")
        print(f"fit RMS {pooled['rms_deg']:.4f} deg (held-out segment worst {pooled['held_out_rms_deg_max']:.4f}); "
              + "; ".join(f"{k}: {v['rms_deg']:.4f}" for k, v in result["structures"].items()))
        for r in result["per_payload"]:
            print(f"  {r['payload_kg']:g} kg: b0 {r['b'][0]:.4f}, a {r['a']:.4f}, ki {r['ki_per_s']:.4f} /s, "
                  f"RMS {r['rms_deg']:.4f} deg")
        print(f"|C| at 20 rad/s: {pooled['gain_at_20_rad_s']:.3f} (phase {pooled['phase_at_20_rad_s_deg']:.1f} deg); "
              f"thesis FOPI: {thesis['gain_at_20_rad_s']:.3f} (phase {thesis['phase_at_20_rad_s_deg']:.1f} deg)")
        print(f"wrote {dest}")
    return 0


def _plant_check(args) -> int:
    """--plant-check: the twin under the recorded settled motor targets (settling.twin_on_recorded_commands)."""
    from neckid.cli.cmd_twin import load_twin_config_for
    from neckid.datasets.humasoft_sources import CLOSED_LOOP_DEG_PER_UNIT
    from neckid.necks.presets import configs_dir
    from neckid.report import settling as st
    from neckid.units import DEG2RAD

    if not Path(args.data).is_dir():
        raise InputError(f"--data {args.data!r}: not a folder (the HumaSoft recordings, data/humasoft "
                         "in a clone of neckid)")
    twin = args.twin_config or str(configs_dir() / "twin" / "spring.yaml")
    unit = CLOSED_LOOP_DEG_PER_UNIT * DEG2RAD if args.drive_unit == "group-fk" else 1.0
    df = st.twin_on_recorded_commands(args.data, rad_per_unit=unit, twin_config=load_twin_config_for(twin, "spring"),
                                      seed=args.seed, payloads_kg=args.payloads)
    if args.json:
        emit_json({"twin_config": twin, "rad_per_unit": unit, "rows": df.to_dict(orient="records")})
        return 0
    print(f"twin {twin} under the recorded settled motor targets ({unit:.4f} rad per unit):")
    print("| payload kg | orientation deg | recorded deg | twin deg | note |")
    print("| --- | --- | --- | --- | --- |")
    for r in df.itertuples():
        print(f"| {r.payload_kg:g} | {r.orientation_target_deg:g} | {r.recorded_final_inclination_deg:.2f} | "
              f"{r.twin_inclination_deg:.2f} | {r.note} |")
    return 0
