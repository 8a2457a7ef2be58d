"""``neckid bench twin``: speed of the virtual neck against named baselines."""

from __future__ import annotations

import time

import numpy as np

__all__ = ["DESCRIPTION", "add_arguments", "run"]

DESCRIPTION = """Virtual neck speed: batched settled poses/s and simulation real-time factor.

Two figures, each as a ratio to a baseline run in the same process:
  * batched quasi-static forward map (VirtualNeck.settle, one batch) against the
    same statics solved pose by pose with scipy.optimize.root (hybr, same shooting
    residual), and against the target of 2000 poses/s;
  * the time-stepped simulation of the thesis data-collection trajectory
    (inclination 5..35 deg x orientation 0..350 deg = 252 poses, 2 s each) against
    real time and the target of 20x real time.

examples:
  neckid bench twin
  neckid bench twin --poses 4000 --sim-poses 252 --json
"""


def add_arguments(parser) -> None:
    parser.add_argument("--neck", default="thesis-soft", help="neck preset (default thesis-soft)")
    parser.add_argument("--poses", type=int, default=2000, help="batch size of the forward map")
    parser.add_argument("--scipy-poses", type=int, default=20,
                        help="poses for the scipy per-pose baseline (default 20)")
    parser.add_argument("--sim-poses", type=int, default=252,
                        help="poses of the trajectory to simulate (default all 252)")
    parser.add_argument("--dwell", type=float, default=2.0, help="seconds per pose (default 2)")


def _scipy_baseline(neck, theta_rad: np.ndarray) -> float:
    """Per-pose statics with scipy.optimize.root on the same scaled shooting residual."""
    from scipy.optimize import root

    from neckid.twin.loads import cable_state, platform_wrench
    from neckid.twin.rod import integrate_rod
    from neckid.twin.statics import platform_mass_kg

    cfg, built, rod = neck.config, neck.built, neck.rod
    g = np.array([0.0, 0.0, -cfg.loads.gravity_m_s2])
    mp = platform_mass_kg(neck.geometry, cfg)
    cp = np.array([0.0, 0.0, cfg.loads.platform_com_height_m])
    off = cfg.loads.payload_com_offset_m
    cl = np.array([off[0], off[1], cfg.loads.payload_com_height_m])
    fs, ms = rod.force_scale_n, rod.moment_scale_n_m
    t0 = time.perf_counter()
    for th in theta_rad:
        free = (built.zero_free_lengths_m - th * built.winch_radii_m)[None, :]

        def fun(x):
            sh = integrate_rod(rod, x[None, :3] * fs, x[None, 3:] * ms, g)
            cs = cable_state(sh.tip_position_m, sh.tip_rotation, built.base_anchors_m,
                             built.platform_anchors_m, free, cfg.cables.stiffness_n_m)
            F, M = platform_wrench(sh.tip_position_m, sh.tip_rotation, cs, g, mp, cp,
                                   np.zeros(1), cl)
            return np.r_[(sh.tip_force_n - F)[0] / fs, (sh.tip_moment_n_m - M)[0] / ms]

        weight_n = (mp + rod.mass_per_length_kg_m * rod.length_m) * cfg.loads.gravity_m_s2
        x0 = np.r_[0.0, 0.0, -weight_n / fs,
                   0.0, 0.0, 0.0]
        root(fun, x0, method="hybr", tol=1e-10)
    return len(theta_rad) / (time.perf_counter() - t0)


def run(args) -> dict:
    from neckid.ik.analytical import analytical_ik
    from neckid.twin import VirtualNeck

    neck = VirtualNeck(args.neck, seed=0)
    ik = analytical_ik(neck.geometry)
    rng = np.random.default_rng(0)
    n = max(1, args.poses)
    inc_deg = rng.uniform(0.0, 35.0, n)
    ori_deg = rng.uniform(0.0, 360.0, n)
    theta_rad = ik.motor_angles(inc_deg, ori_deg)
    pay = rng.uniform(0.0, 1.0, n)
    neck.settle(theta_rad[:10], pay[:10])                          # warm-up
    t0 = time.perf_counter()
    res = neck.settle(theta_rad, pay, check_tension=False)
    batched = n / (time.perf_counter() - t0)
    conv = float(res.converged.mean())
    m = max(1, min(args.scipy_poses, n))
    per_pose = _scipy_baseline(neck, theta_rad[:m])

    levels = np.arange(5.0, 36.0, 5.0)
    oris = np.arange(0.0, 360.0, 10.0)
    grid = [(a, b) for a in levels for b in oris][: max(1, args.sim_poses)]
    sim = neck.simulator()
    t0 = time.perf_counter()
    for a, b in grid:
        sim.command(ik.motor_angles(float(a), float(b)))
        sim.advance(args.dwell)
    wall = time.perf_counter() - t0
    sim_s = len(grid) * args.dwell
    rtf = sim_s / wall

    figures = {
        "neck": neck.geometry.name,
        "batched_poses_per_s": batched,
        "batched_converged_fraction": conv,
        "scipy_per_pose_poses_per_s": per_pose,
        "batched_vs_scipy": batched / per_pose,
        "batched_vs_target_2000": batched / 2000.0,
        "sim_poses": len(grid),
        "sim_simulated_s": sim_s,
        "sim_wall_s": wall,
        "sim_real_time_factor": rtf,
        "sim_vs_target_20x": rtf / 20.0,
    }
    print(f"virtual neck {neck.geometry.name} (single process; shared machines make these noisy)")
    print(f"  batched settle     {batched:10.0f} poses/s   x{batched / per_pose:7.1f} vs scipy.root "
          f"per pose ({per_pose:.0f}/s), x{batched / 2000:5.2f} vs target 2000/s "
          f"(converged {conv:.1%})")
    print(f"  simulation         {rtf:10.1f} x real time ({len(grid)} poses x {args.dwell} s in "
          f"{wall:.1f} s), x{rtf / 20:5.2f} vs target 20x")
    return figures
