"""Closed-loop evaluation of IK models through the CAN stack (thesis Section 6.6, Figure 6.26).

Each model runs at each payload on the virtual neck behind three simulated iPOS
drives on python-can's virtual bus, in lock-step with SYNC
(:class:`neckid.hardware.CanNeck` over :class:`neckid.hardware.simulated.VirtualRig`),
the same host code that ``neckid deploy`` runs. Every target pose goes through
:class:`neckid.control.outer_loop.OuterLoop`: open loop (the IK's motor angles,
then wait for the IMU to settle) or with the outer IMU loop of Figure 6.11. The
settled IMU pose is compared with the target: mean and max absolute inclination
error in deg and in percent of the target (Figure 6.26), the circular
orientation error, the settling time and the poses refused.

Plots (matplotlib Agg): the workspace, target against reached with the pairs
joined (Figures 6.18, 6.20, 6.21, 6.24); inclination and orientation over time
(Figures 6.19, 6.22, 6.23, 6.25); the error per inclination level for each model
(Figure 6.26). Compared panels share their scales; each shows its RMSE.
"""

from __future__ import annotations

import contextlib
import itertools
import json
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from neckid.control.outer_loop import OuterLoop, OuterLoopConfig
from neckid.errors import InputError

__all__ = [
    "evaluate_closed_loop",
    "plot_closed_loop",
    "summarise",
    "virtual_can_neck",
    "write_results",
]

_channels = itertools.count()


@contextlib.contextmanager
def virtual_can_neck(geometry, ik, *, payload_kg: float = 0.0, seed: int = 0, mode: str = "pp",
                     config=None, twin_config=None, faults=(), strict_domain: bool = False,
                     lockstep: bool = True) -> Iterator[Any]:
    """The virtual neck behind simulated iPOS drives on a fresh virtual CAN channel, started.

    Yields the running :class:`neckid.hardware.CanNeck` (a :class:`neckid.plant.Plant`);
    on leaving, the drives are shut down and every bus is closed. The set-up is
    ``neckid deploy``'s (:func:`neckid.hardware.virtual.open_virtual_neck`);
    ``lockstep`` False runs it with a receiving thread per bus (the same run, slower).
    """
    from neckid.hardware.virtual import open_virtual_neck
    from neckid.twin import VirtualNeck

    with contextlib.ExitStack() as stack:
        sim = VirtualNeck(geometry, config=twin_config, seed=seed).simulator(payload_kg=float(payload_kg))
        neck, _ = open_virtual_neck(stack, geometry, sim, channel=f"neckid-evaluate-{next(_channels)}",
                                    config=config, mode=mode, ik=ik, strict_domain=strict_domain,
                                    faults=faults, lockstep=lockstep)
        with neck:
            yield neck


def _circular_error_deg(reached, target) -> np.ndarray:
    return (np.asarray(reached, float) - np.asarray(target, float) + 180.0) % 360.0 - 180.0


def evaluate_closed_loop(geometry, models: Mapping[str, Any], trajectory, *,
                         payloads_kg: Sequence[float] = (0.0, 0.5, 1.0), outer_loop: bool = False,
                         loop_config: OuterLoopConfig | None = None, seed: int = 0, twin_config=None,
                         hardware_config=None, mode: str = "pp", progress: bool = False,
                         lockstep: bool = True) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Run every model at every payload over ``trajectory`` through the virtual CAN stack.

    Args:
        geometry: the neck.
        models: label -> IK.
        trajectory: a trajectory name, YAML path or :class:`neckid.trajectories.Trajectory`;
            its poses are used, its payloads replaced by each of ``payloads_kg``.
        outer_loop: close the IMU loop (Figure 6.11) on every pose.
        loop_config: gains, settle criterion and timeout (``enabled`` is set from ``outer_loop``).
        hardware_config: the drives' :class:`neckid.hardware.config.HardwareConfig` (SYNC period ...).
        lockstep: synchronous delivery on the virtual bus (the same run as with a
            receiving thread per bus, False, without the thread hand-offs).

    Returns:
        (poses, trace): one row per model, payload and pose (target, reached, errors,
        settling time, ``refused``), and one row per loop period (time, measured and
        commanded pose).
    """
    from dataclasses import replace

    from neckid.trajectories import load_trajectory

    traj = load_trajectory(trajectory)
    cfg = replace(loop_config or OuterLoopConfig(), enabled=bool(outer_loop))
    rows, traces = [], []
    jobs = [(label, ik, float(p)) for label, ik in models.items() for p in payloads_kg]
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs) * traj.n_poses, desc="evaluate", unit="pose")
    for label, ik, payload in jobs:
        payload_arg = payload if getattr(ik, "payload_aware", False) else None
        loop = OuterLoop(ik, cfg)
        with virtual_can_neck(geometry, ik, payload_kg=payload, seed=seed, mode=mode,
                              config=hardware_config, twin_config=twin_config, lockstep=lockstep) as neck:
            for k, (inc, ori) in enumerate(zip(traj.inclination_deg, traj.orientation_deg)):
                row = {"model": label, "payload_kg": payload, "outer_loop": cfg.enabled, "pose_id": k,
                       "target_inclination_deg": float(inc), "target_orientation_deg": float(ori) % 360.0}
                t_before = float(neck.time_s)
                try:
                    run = loop.move_to(neck, float(inc), float(ori), payload_arg)
                except InputError as exc:
                    if float(neck.time_s) != t_before:
                        raise  # raised during the run (the neck moved): a fault, not a refused target
                    # the IK refused the target: nothing was sent
                    row.update(refused=True, reason=str(exc), reached_inclination_deg=np.nan,
                               reached_orientation_deg=np.nan, settled=False, settling_time_s=np.nan,
                               refused_corrections=0)
                else:
                    row.update(refused=False, reason="", reached_inclination_deg=run.reached_inclination_deg,
                               reached_orientation_deg=run.reached_orientation_deg, settled=run.settled,
                               settling_time_s=run.settling_time_s,
                               refused_corrections=run.refused_corrections)
                    traces.append(pd.DataFrame({
                        "model": label, "payload_kg": payload, "pose_id": k, "time_s": run.time_s,
                        "target_inclination_deg": float(inc), "target_orientation_deg": float(ori) % 360.0,
                        "inclination_deg": run.measured_deg[:, 0], "orientation_deg": run.measured_deg[:, 1],
                        "commanded_inclination_deg": run.commanded_deg[:, 0],
                        "commanded_orientation_deg": run.commanded_deg[:, 1]}))
                rows.append(row)
                if bar is not None:
                    bar.update(1)
    if bar is not None:
        bar.close()
    poses = pd.DataFrame(rows)
    poses["inclination_error_deg"] = poses["reached_inclination_deg"] - poses["target_inclination_deg"]
    t = poses["target_inclination_deg"].to_numpy()
    with np.errstate(divide="ignore", invalid="ignore"):
        poses["inclination_error_pct"] = np.where(t > 0, 100.0 * poses["inclination_error_deg"] / t, np.nan)
    poses["orientation_error_deg"] = _circular_error_deg(poses["reached_orientation_deg"],
                                                         poses["target_orientation_deg"])
    trace = pd.concat(traces, ignore_index=True) if traces else pd.DataFrame()
    return poses, trace


def summarise(poses: pd.DataFrame) -> list[dict[str, Any]]:
    """Per model and payload: inclination errors (deg, % of target), orientation error, settling, refusals.

    The orientation error is circular (wrapped to [-180, 180)) and counted only
    where the target inclination is at least 5 deg (below, the orientation is
    barely defined, as the thesis's workspace plots show).
    """
    out = []
    for (label, payload), g in poses.groupby(["model", "payload_kg"], sort=False):
        ok = g[~g["refused"]]
        inc = ok["inclination_error_deg"].to_numpy()
        pct = ok["inclination_error_pct"].to_numpy()
        ori = ok.loc[ok["target_inclination_deg"] >= 5.0, "orientation_error_deg"].to_numpy()
        st = ok["settling_time_s"].to_numpy()

        def stat(f, a):
            a = a[np.isfinite(a)]
            return float(f(a)) if a.size else float("nan")

        out.append({
            "model": label, "payload_kg": float(payload), "outer_loop": bool(g["outer_loop"].iloc[0]),
            "poses": len(g), "poses_refused": int(g["refused"].sum()),
            "poses_settled": int(ok["settled"].sum()),
            "inclination_mean_abs_error_deg": stat(np.mean, np.abs(inc)),
            "inclination_max_abs_error_deg": stat(np.max, np.abs(inc)),
            "inclination_rmse_deg": stat(lambda a: np.sqrt(np.mean(a ** 2)), inc),
            "inclination_mean_abs_error_pct": stat(np.mean, np.abs(pct)),
            "inclination_max_abs_error_pct": stat(np.max, np.abs(pct)),
            "orientation_mean_abs_error_deg": stat(np.mean, np.abs(ori)),
            "orientation_max_abs_error_deg": stat(np.max, np.abs(ori)),
            "settling_time_mean_s": stat(np.mean, st),
            "settling_time_max_s": stat(np.max, st),
            "corrections_refused": int(ok["refused_corrections"].sum()),
        })
    return out


def plot_closed_loop(poses: pd.DataFrame, trace: pd.DataFrame, folder: str | Path) -> list[Path]:
    """The three figures of the evaluation, as PNG files in ``folder``; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    models = list(dict.fromkeys(poses["model"]))
    payloads = sorted(set(poses["payload_kg"]))
    ok = poses[~poses["refused"]]
    r_max = float(np.nanmax(np.r_[ok["reached_inclination_deg"], poses["target_inclination_deg"]])) + 2.0
    paths = []

    # Workspace: target and reached, joined (Figures 6.18, 6.20, 6.21, 6.24); shared radial scale.
    fig, axes = plt.subplots(len(payloads), len(models), subplot_kw={"projection": "polar"},
                             figsize=(max(4.2, 3.6 * len(models)), 3.6 * len(payloads) + 0.5), squeeze=False)
    for (i, p), (j, m) in itertools.product(enumerate(payloads), enumerate(models)):
        ax, g = axes[i][j], ok[(ok["model"] == m) & (ok["payload_kg"] == p)]
        for _, row in g.iterrows():
            ax.plot(np.radians([row["target_orientation_deg"], row["reached_orientation_deg"]]),
                    [row["target_inclination_deg"], row["reached_inclination_deg"]], color="0.6", lw=0.8)
        ax.scatter(np.radians(g["target_orientation_deg"]), g["target_inclination_deg"], s=16,
                   facecolors="none", edgecolors="k", label="target")
        ax.scatter(np.radians(g["reached_orientation_deg"]), g["reached_inclination_deg"], s=9,
                   c="tab:red", label="reached (IMU)")
        rmse = float(np.sqrt(np.nanmean(g["inclination_error_deg"] ** 2))) if len(g) else float("nan")
        ax.set_rlim(0, r_max)
        ax.set_title(f"{m}, {p:g} kg\ninclination RMSE {rmse:.2f} deg", fontsize=8)
        ax.tick_params(labelsize=6)
        ax.set_rticks(np.arange(10.0, r_max, 10.0))
        if i == 0 and j == 0:
            ax.legend(loc="lower left", fontsize=6, bbox_to_anchor=(-0.2, -0.2))
    fig.suptitle("workspace, target vs reached\n(radius: inclination, deg; angle: orientation, deg)", fontsize=8)
    fig.tight_layout()
    paths.append(folder / "workspace.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    # Inclination and orientation over time (Figures 6.19, 6.22, 6.23, 6.25), one row per model.
    fig, axes = plt.subplots(len(models), 2, figsize=(11, 2.6 * len(models)), squeeze=False,
                             sharex=True, sharey="col")
    for j, m in enumerate(models):
        for c, p in enumerate(payloads):
            g = trace[(trace["model"] == m) & (trace["payload_kg"] == p)] if len(trace) else trace
            if not len(g):
                continue
            # one clock per run: poses follow each other on the neck's time; each run's
            # targets are drawn on its own clock (runs at other payloads settle at other times)
            col = f"C{c}"
            axes[j][0].plot(g["time_s"], g["inclination_deg"], lw=0.9, color=col, label=f"{p:g} kg")
            axes[j][0].step(g["time_s"], g["target_inclination_deg"], "--", color=col, lw=0.7, where="pre")
            axes[j][1].plot(g["time_s"], g["orientation_deg"], ".", ms=1.5, color=col, label=f"{p:g} kg")
            axes[j][1].step(g["time_s"], g["target_orientation_deg"], "--", color=col, lw=0.7, where="pre")
        sm = summarise(poses[poses["model"] == m])
        rmse = ", ".join(f"{s['payload_kg']:g} kg {s['inclination_rmse_deg']:.2f}" for s in sm)
        axes[j][0].set_title(f"{m}: inclination (RMSE deg: {rmse})", fontsize=8)
        axes[j][1].set_title(f"{m}: orientation", fontsize=8)
        axes[j][0].set_ylabel("inclination (deg)")
        axes[j][1].set_ylabel("orientation (deg)")
        axes[j][0].legend(fontsize=6, loc="upper right", title="dashed: target", title_fontsize=6)
        for ax in axes[j]:
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("neck time (s)")
    fig.tight_layout()
    paths.append(folder / "time.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)

    # Error per inclination level, per model (Figure 6.26); one shared y scale.
    fig, axes = plt.subplots(1, len(payloads), figsize=(4.4 * len(payloads), 3.6), squeeze=False, sharey=True)
    levels = sorted(set(ok["target_inclination_deg"]))
    width = 0.8 / max(1, len(models))
    for i, p in enumerate(payloads):
        ax = axes[0][i]
        for j, m in enumerate(models):
            g = ok[(ok["model"] == m) & (ok["payload_kg"] == p)]
            mean = [float(np.nanmean(np.abs(g.loc[g["target_inclination_deg"] == lv, "inclination_error_pct"])))
                    if (g["target_inclination_deg"] == lv).any() else np.nan for lv in levels]
            rmse = float(np.sqrt(np.nanmean(g["inclination_error_deg"] ** 2))) if len(g) else float("nan")
            ax.bar(np.arange(len(levels)) + (j - (len(models) - 1) / 2) * width, mean, width,
                   label=f"{m} (RMSE {rmse:.2f} deg)")
        ax.set_xticks(np.arange(len(levels)), [f"{lv:g}" for lv in levels])
        ax.set_xlabel("target inclination (deg)")
        ax.set_title(f"payload {p:g} kg", fontsize=9)
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=6)
    axes[0][0].set_ylabel("mean |inclination error| (% of target)")
    fig.tight_layout()
    paths.append(folder / "error-per-level.png")
    fig.savefig(paths[-1], dpi=90)
    plt.close(fig)
    return paths


def write_results(poses: pd.DataFrame, trace: pd.DataFrame, summary: list[dict], folder: Path,
                  meta: Mapping[str, Any], *, final: Path | None = None) -> dict[str, Any]:
    """poses.csv, trace.csv, summary.json and the plots into ``folder``, a folder
    prepared by :func:`neckid.outputs.output_folder`; the paths in the summary name
    ``final``, the folder the results are renamed into (default ``folder``)."""
    final = Path(folder if final is None else final)
    poses.to_csv(folder / "poses.csv", index=False)
    trace.to_csv(folder / "trace.csv", index=False)
    plots = plot_closed_loop(poses, trace, folder)
    doc = {**meta, "summary": summary, "files": {"poses": str(final / "poses.csv"),
                                                 "trace": str(final / "trace.csv"),
                                                 "plots": [str(final / Path(p).name) for p in plots]}}
    (folder / "summary.json").write_text(json.dumps(doc, indent=2, default=float) + "\n")
    return doc

