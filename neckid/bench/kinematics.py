"""IK and DK throughput (1e6 poses, vectorised) and single-call latency.

Baseline: the straightforward numpy chord form (Equations 4.36-4.39 and 4.26),
one cosine per cable, which is what a first implementation writes. neckid's
kernel (:func:`neckid.kinematics.motor_angles`) removes the per-cable trigonometry
with the angle-difference identity and takes sin/cos from tangent half-angle
identities, because numpy vectorises tan but not float64 sin/cos. Everything
runs on one core (numpy elementwise kernels are single-threaded).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from neckid.ik import ConstantCurvatureIK
from neckid.kinematics import forward_from_motor_angles, motor_angles
from neckid.necks import get_neck

__all__ = ["DESCRIPTION", "add_arguments", "run", "baseline_ik", "baseline_dk"]

DESCRIPTION = """IK/DK throughput for 1e6 poses and single-call latency, vs a plain numpy chord form.

Targets: >= 15 million poses/s vectorised IK on one core; a single IK call <= 10 us.

example:
  neckid bench kinematics --poses 1000000 --repeat 7
"""


def baseline_ik(inc_deg: np.ndarray, ori_deg: np.ndarray, L0: float, a_r: float, r: float,
                phi_rad: np.ndarray) -> np.ndarray:
    """The straightforward chord-form IK: theta_i = (L0 - 2 sin(a/2)(L0/a - a_r cos(b - phi_i)))/r."""
    a = np.radians(inc_deg)[:, None]
    b = np.radians(ori_deg)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        L = np.where(a > 0, 2.0 * np.sin(a / 2.0) * (L0 / a - a_r * np.cos(b - phi_rad)), L0)
    return (L0 - L) / r


def baseline_dk(theta: np.ndarray, L0: float, a_r: float, r: float, phi_rad: np.ndarray):
    """The straightforward DK: lengths, then beta = arg(-sum L_i e^{j phi_i}), alpha by asin."""
    L = L0 - r * theta
    z = (L * np.exp(1j * phi_rad)).sum(axis=1)
    return 2.0 * np.arcsin(np.abs(z) / (3.0 * a_r)), np.mod(np.angle(-z), 2 * np.pi)


def _best_time(fn, repeat: int) -> float:
    fn()  # warm up
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _latency_us(fn, n_calls: int) -> float:
    fn()
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(n_calls):
            fn()
        best = min(best, (time.perf_counter() - t0) / n_calls)
    return best * 1e6


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--poses", type=int, default=1_000_000, help="batch size (default 1e6)")
    p.add_argument("--repeat", type=int, default=7, help="timed repetitions, best kept")
    p.add_argument("--neck", default="thesis-soft")
    p.add_argument("--seed", type=int, default=0)


def run(args: argparse.Namespace) -> dict:
    from neckid.errors import InputError

    if args.poses < 1 or args.repeat < 1:
        raise InputError(f"--poses {args.poses} / --repeat {args.repeat}: must be >= 1")
    g = get_neck(args.neck)
    ik = ConstantCurvatureIK(g)
    rng = np.random.default_rng(args.seed)
    n = args.poses
    inc_deg = rng.uniform(0.0, g.workspace.inclination_max_deg, n)
    ori_deg = rng.uniform(0.0, 360.0, n)
    phi_rad = np.asarray(g.cable_angles_rad)
    L0, a_r, r = g.length_m, g.base_radius_m, g.winch_radius_m

    # Same answers first: a benchmark of wrong results is worthless.
    ref = baseline_ik(inc_deg, ori_deg, L0, a_r, r, phi_rad)
    got = ik.motor_angles(inc_deg, ori_deg)
    err = float(np.abs(ref - got).max())
    if err > 1e-9:
        raise RuntimeError(f"neckid IK differs from the baseline by {err} rad")

    a_rad, b_rad = np.radians(inc_deg), np.radians(ori_deg)
    t_base = _best_time(lambda: baseline_ik(inc_deg, ori_deg, L0, a_r, r, phi_rad), args.repeat)
    t_api = _best_time(lambda: ik.motor_angles(inc_deg, ori_deg), args.repeat)
    t_kernel = _best_time(lambda: motor_angles(a_rad, b_rad, g), args.repeat)
    t_dk_base = _best_time(lambda: baseline_dk(got, L0, a_r, r, phi_rad), args.repeat)
    t_dk = _best_time(lambda: forward_from_motor_angles(got, g), args.repeat)

    one_inc, one_ori = float(inc_deg[0]), float(ori_deg[0])
    lat_api = _latency_us(lambda: ik.motor_angles(one_inc, one_ori), 20_000)
    a1, b1 = np.array([one_inc]), np.array([one_ori])
    lat_base = _latency_us(lambda: baseline_ik(a1, b1, L0, a_r, r, phi_rad), 5_000)

    figures = {
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "neck": g.name,
        "poses": n,
        "ik_baseline_poses_per_s": n / t_base,
        "ik_api_poses_per_s": n / t_api,
        "ik_kernel_poses_per_s": n / t_kernel,
        "ik_api_speedup": t_base / t_api,
        "ik_kernel_speedup": t_base / t_kernel,
        "dk_baseline_poses_per_s": n / t_dk_base,
        "dk_poses_per_s": n / t_dk,
        "dk_speedup": t_dk_base / t_dk,
        "single_call_us": lat_api,
        "single_call_baseline_us": lat_base,
        "single_call_speedup": lat_base / lat_api,
        "max_abs_diff_rad": err,
    }
    if not getattr(args, "json", False):
        print(f"neckid bench kinematics: {n:,} poses, neck {g.name}, best of {args.repeat}, one core")
        print(f"{'':34}{'poses/s':>14}{'vs baseline':>13}")
        rows = [
            ("IK baseline (plain chord form)", n / t_base, 1.0),
            ("IK neckid API (validated)", n / t_api, t_base / t_api),
            ("IK neckid kernel", n / t_kernel, t_base / t_kernel),
            ("DK baseline (complex sum)", n / t_dk_base, 1.0),
            ("DK neckid", n / t_dk, t_dk_base / t_dk),
        ]
        for name, rate, ratio in rows:
            print(f"{name:34}{rate / 1e6:11.2f} M {ratio:11.2f}x")
        print(f"single IK call: neckid {lat_api:.2f} us, baseline {lat_base:.2f} us "
              f"({lat_base / lat_api:.1f}x); targets >= 15 M poses/s, <= 10 us")
        print(f"max |neckid - baseline| = {err:.2e} rad")
    return figures
