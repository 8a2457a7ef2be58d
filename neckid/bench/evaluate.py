"""``neckid bench evaluate``: wall time of one model's closed-loop evaluation through the CAN stack."""

from __future__ import annotations

import time

from neckid.argtypes import finite_float, payload_list, positive_int

__all__ = ["DESCRIPTION", "add_arguments", "run"]

DESCRIPTION = """Closed-loop evaluation speed: one model over the thesis's evaluation trajectory
(the Section 5.3 grid it was trained on, commanded again on the neck as in Section
6.6: 252 poses) at 3 payloads, through the virtual CAN stack in lock-step (three
simulated iPOS drives on python-can's virtual bus moving the virtual neck), each
pose held until the IMU settles (neckid.control.outer_loop, open loop).

Figures: the wall time, against the target of 60 s, and against a baseline run in
the same process: the same poses on the virtual neck directly (no bus), which
shows what the CAN stack costs. --poses N runs the first N poses of the
trajectory at each payload and extrapolates the whole run's wall time from them.

The virtual bus delivers in lock-step (neckid.hardware.bus.LockstepBus: each
frame handled in the thread that sent it); --threaded runs the same evaluation
with a receiving thread per bus, as python-can's virtual bus does (the same frames
and results, slower). --sync-period sets the SYNC period of drives and host (the
hardware config's 10 ms by default, the real neck's); a longer one is fewer SYNC
periods per pose, but pp's set-point handshake then takes longer in neck time, so
settling times and, through the IMU noise, reached poses shift slightly.

examples:
  neckid bench evaluate
  neckid bench evaluate --poses 6 --json
  neckid bench evaluate --poses 6 --threaded
  neckid bench evaluate --poses 6 --sync-period 0.05
  neckid bench evaluate --ik models/elu-constant --payload 0,0.5,1 --outer-loop
"""

TARGET_S = 60.0


def add_arguments(parser) -> None:
    parser.add_argument("--neck", default="thesis-soft", help="neck preset (default thesis-soft)")
    parser.add_argument("--ik", default="analytical", help="'analytical' (default) or a model folder")
    parser.add_argument("--trajectory", default="thesis-grid", help="trajectory (default thesis-grid, 252 poses)")
    parser.add_argument("--payload", type=payload_list("--payload"), default=[0.0, 0.5, 1.0],
                        help="payloads in kg (default 0,0.5,1)")
    parser.add_argument("--poses", type=positive_int("--poses"), default=None,
                        help="only the first N poses at each payload (the total is extrapolated)")
    parser.add_argument("--outer-loop", action="store_true", help="with the outer IMU loop")
    parser.add_argument("--threaded", action="store_true",
                        help="a receiving thread per bus instead of lock-step delivery")
    parser.add_argument("--sync-period", type=finite_float("--sync-period", 0.001, 0.1), default=None,
                        help="SYNC period in s (default the hardware config's, 0.01)")


def run(args) -> dict:
    from dataclasses import replace

    from neckid.control.outer_loop import OuterLoop, OuterLoopConfig
    from neckid.errors import InputError
    from neckid.hardware.config import HardwareConfig
    from neckid.ik import resolve_ik
    from neckid.necks import get_neck
    from neckid.pipeline.evaluate_closed_loop import evaluate_closed_loop
    from neckid.trajectories import load_trajectory
    from neckid.twin import VirtualNeck

    geometry = get_neck(args.neck)
    ik = resolve_ik(args.ik, geometry)
    payloads = list(args.payload)
    full = load_trajectory(args.trajectory)
    n = full.n_poses if args.poses is None else max(1, min(int(args.poses), full.n_poses))
    traj = replace(full, poses=full.poses[:n], payload_kg=full.payload_kg[:n], dwell_s=full.dwell_s[:n])

    t0 = time.perf_counter()
    hardware = HardwareConfig() if args.sync_period is None else HardwareConfig(sync_period_s=args.sync_period)
    poses, trace = evaluate_closed_loop(geometry, {"model": ik}, traj, payloads_kg=payloads,
                                        outer_loop=args.outer_loop, hardware_config=hardware,
                                        lockstep=not args.threaded)
    wall = time.perf_counter() - t0
    neck_s = float(trace.groupby(["payload_kg"])["time_s"].max().sum()) if len(trace) else 0.0

    # Baseline: the same sequence on the virtual neck's simulator, no bus.
    cfg = replace(OuterLoopConfig(), enabled=bool(args.outer_loop))
    t0 = time.perf_counter()
    for p in payloads:
        sim = VirtualNeck(geometry, seed=0).simulator(payload_kg=p)
        loop = OuterLoop(ik, cfg)
        for inc, ori in zip(traj.inclination_deg, traj.orientation_deg):
            try:
                loop.move_to(sim, float(inc), float(ori), p if getattr(ik, "payload_aware", False) else None)
            except InputError:
                pass
    direct = time.perf_counter() - t0

    scale = full.n_poses / n
    figures = {
        "neck": geometry.name, "ik": args.ik, "trajectory": full.name, "payloads_kg": payloads,
        "outer_loop": bool(args.outer_loop), "poses_run_per_payload": n, "poses_per_payload": full.n_poses,
        "delivery": "threaded" if args.threaded else "lockstep", "sync_period_s": hardware.sync_period_s,
        "wall_s": wall, "neck_time_s": neck_s, "real_time_factor": neck_s / wall if wall > 0 else float("nan"),
        "wall_s_per_pose": wall / (n * len(payloads)),
        "direct_twin_wall_s": direct, "can_stack_vs_direct_twin": wall / direct if direct > 0 else float("nan"),
        "whole_run_wall_s_estimate": wall * scale,
        "whole_run_vs_target_60s": wall * scale / TARGET_S,
        "poses_refused": int(poses["refused"].sum()),
    }
    print(f"evaluate {full.name} ({n}/{full.n_poses} poses x {len(payloads)} payloads) through the "
          f"virtual CAN stack: {wall:.1f} s wall for {neck_s:.1f} s of neck time "
          f"({figures['real_time_factor']:.2f}x real time, {figures['wall_s_per_pose']:.2f} s/pose)")
    print(f"  baseline, the virtual neck without the bus: {direct:.1f} s; CAN stack / direct = "
          f"{figures['can_stack_vs_direct_twin']:.2f}")
    print(f"  whole run (estimated from {n} poses): {figures['whole_run_wall_s_estimate']:.0f} s = "
          f"{figures['whole_run_vs_target_60s']:.2f} x the 60 s target")
    return figures
