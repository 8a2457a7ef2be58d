"""Closed-loop evaluation of an IK model on a neck (thesis Section 6.6).

Command a trajectory with the model's motor angles, let the neck settle, measure
the reached pose with the IMU, and compare it with the target: the workspace
plots and the inclination error in percent of Figures 6.18 to 6.26. The run is
recorded like any other (MCAP, ROS 2 types) and read back through the dataset
builder, so the evaluation sees exactly what a user's log would hold.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from neckid.ik.base import InverseKinematics

__all__ = ["pose_errors", "evaluate_on_twin", "plot_evaluation"]


def pose_errors(frame: pd.DataFrame) -> pd.DataFrame:
    """Per commanded pose: target, mean settled measured pose and the errors.

    Args:
        frame: a dataset table (schema of :mod:`neckid.datasets.schema`).

    Returns:
        One row per pose: ``target_inclination_deg``, ``target_orientation_deg``,
        ``reached_inclination_deg``, ``reached_orientation_deg`` (circular mean),
        ``inclination_error_deg`` (reached - target), ``inclination_error_pct``,
        ``orientation_error_deg`` (wrapped to [-180, 180)), ``samples``.
    """
    rows = []
    for pid, g in frame.groupby("pose_id", sort=True):
        ori = np.radians(g["orientation_deg"].to_numpy())
        reached_ori = np.degrees(np.arctan2(np.sin(ori).mean(), np.cos(ori).mean())) % 360.0
        t_inc = float(g["cmd_inclination_deg"].iloc[0])
        t_ori = float(g["cmd_orientation_deg"].iloc[0]) % 360.0
        r_inc = float(g["inclination_deg"].mean())
        rows.append({
            "pose_id": int(pid),
            "target_inclination_deg": t_inc,
            "target_orientation_deg": t_ori,
            "reached_inclination_deg": r_inc,
            "reached_orientation_deg": reached_ori,
            "inclination_error_deg": r_inc - t_inc,
            "inclination_error_pct": 100.0 * (r_inc - t_inc) / t_inc if t_inc > 0 else np.nan,
            "orientation_error_deg": (reached_ori - t_ori + 180.0) % 360.0 - 180.0,
            "samples": int(len(g)),
        })
    return pd.DataFrame(rows)


def _summary(errors: pd.DataFrame) -> dict[str, float]:
    inc = errors["inclination_error_deg"].to_numpy()
    ori = errors["orientation_error_deg"].to_numpy()
    # Orientation is meaningless near zero inclination: weigh it by where it is defined.
    moving = errors["target_inclination_deg"].to_numpy() >= 5.0
    return {
        "poses": int(len(errors)),
        "inclination_rmse_deg": float(np.sqrt(np.mean(inc ** 2))),
        "inclination_mean_error_deg": float(inc.mean()),
        "inclination_max_abs_error_deg": float(np.abs(inc).max()),
        "inclination_mean_abs_error_pct": float(np.nanmean(np.abs(errors["inclination_error_pct"]))),
        "orientation_rmse_deg": float(np.sqrt(np.mean(ori[moving] ** 2))) if moving.any() else float("nan"),
    }


def evaluate_on_twin(ik: InverseKinematics, trajectory, folder: str | Path, *, seed: int = 0,
                     settle_s: float | None = None, name: str = "model",
                     progress: bool = False, start_ns: int = 1_700_000_000_000_000_000) -> dict[str, Any]:
    """Run ``trajectory`` on the virtual neck (seed ``seed``) with ``ik`` and score it.

    Writes ``<folder>/<name>.mcap`` and ``<folder>/<name>-poses.csv``.

    Returns:
        The summary (RMSE and mean errors in deg and percent) with the paths.
    """
    from neckid.datasets.builder import build_dataset
    from neckid.logs.session import record_run, run_metadata
    from neckid.trajectories import load_trajectory
    from neckid.twin import VirtualNeck

    from dataclasses import replace

    from neckid.errors import NeckidError

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    traj = load_trajectory(trajectory)
    neck = VirtualNeck(ik.geometry, seed=seed)
    # The drives refuse a command that would overload a cable (as real ones must);
    # find those first, score them as refused, and run the rest.
    targets = ik.motor_angles(traj.inclination_deg, traj.orientation_deg, traj.payload_kg)
    refused = np.zeros(traj.n_poses, bool)
    for k in range(traj.n_poses):
        try:
            neck.settle(targets[k], traj.payload_kg[k])
        except NeckidError:
            refused[k] = True
    if refused.all():
        raise NeckidError(f"{name}: the virtual neck refused every one of the "
                          f"{traj.n_poses} commands of {traj.name!r}")
    if refused.any():
        keep = ~refused
        traj = replace(traj, poses=traj.poses[keep], payload_kg=traj.payload_kg[keep],
                       dwell_s=traj.dwell_s[keep],
                       description=f"{traj.description} ({int(refused.sum())} refused poses removed)")
    sim = neck.simulator(payload_kg=float(traj.payload_kg[0]))
    log = folder / f"{name}.mcap"
    meta = run_metadata(ik.geometry, ik, traj, payload_kg=None, seed=seed,
                        plant="neckid.twin.VirtualNeck", extra={"purpose": "evaluation"})
    record_run(sim, ik, traj, log, metadata=meta, start_ns=start_ns, progress=progress)
    dataset, _ = build_dataset([log], settle_s=settle_s, seed=seed)
    errors = pose_errors(dataset.frame)
    errors.to_csv(folder / f"{name}-poses.csv", index=False)
    return {"model": ik.model_id, "log": str(log), "poses_csv": str(folder / f"{name}-poses.csv"),
            "refused_poses": int(refused.sum()), **_summary(errors), "errors": errors}


def plot_evaluation(results: dict[str, pd.DataFrame], path: str | Path, title: str) -> Path:
    """Workspace plot (targets and reached poses) and inclination error, one column per model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(results)
    fig = plt.figure(figsize=(4.6 * n, 8.4))
    for k, (label, e) in enumerate(results.items()):
        ax = fig.add_subplot(2, n, k + 1, projection="polar")
        ax.scatter(np.radians(e["target_orientation_deg"]), e["target_inclination_deg"], s=18,
                   facecolors="none", edgecolors="k", label="target")
        ax.scatter(np.radians(e["reached_orientation_deg"]), e["reached_inclination_deg"], s=10,
                   c="tab:red", label="reached (IMU)")
        ax.set_title(label, fontsize=10)
        ax.set_rlim(0, max(40.0, float(e["reached_inclination_deg"].max()) + 2))
        if k == 0:
            ax.legend(loc="lower left", fontsize=7, bbox_to_anchor=(-0.15, -0.15))
        ax2 = fig.add_subplot(2, n, n + k + 1)
        ax2.scatter(e["target_inclination_deg"], e["inclination_error_pct"], s=10)
        ax2.axhline(0.0, color="k", lw=0.8)
        ax2.set_xlabel("target inclination (deg)")
        ax2.set_ylabel("inclination error (%)")
        ax2.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return Path(path)
