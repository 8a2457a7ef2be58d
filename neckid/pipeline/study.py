"""The thesis's study on the virtual neck, through the CAN stack (Sections 5.3 and 6.6, Figure 6.26).

The pieces ``neckid demo`` joins (:mod:`neckid.pipeline.demo`):

- :func:`collect_through_can`: the data-collection grid (Section 5.3) commanded
  with the analytical IK on the neck behind its three simulated iPOS drives
  (:func:`neckid.pipeline.evaluate_closed_loop.virtual_can_neck`, the host code of
  ``neckid deploy``) and recorded as an MCAP log by :func:`neckid.logs.session.record_run`;
- :func:`evaluate_study`: every model at every payload, open loop and with the
  outer IMU loop (Figure 6.11), through
  :func:`neckid.pipeline.evaluate_closed_loop.evaluate_closed_loop`, one run per
  (model, payload, loop) in a pool of worker processes. Each run builds its own
  seeded virtual neck, so the numbers are those of one process whatever the
  number of workers;
- :func:`reach`: for every target, the closest pose the virtual neck's IMU reads
  when any pose of the workspace is commanded through a model: a target farther
  than :data:`REACH_TOLERANCE_DEG` from every such pose is outside the model's
  image, where no outer loop can take the neck (it only chooses which pose to
  ask the model for);
- :func:`comparison_rows`, :func:`comparison_markdown`, :func:`plot_comparison`:
  the comparison table (model x payload x loop: mean and max inclination error
  in deg and in % of the target, orientation error, settling time, refused
  poses, targets out of the model's reach) as Markdown and as a PNG (the form
  of Figure 6.26).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

__all__ = [
    "ANALYTICAL",
    "LOOPS",
    "REACH_TOLERANCE_DEG",
    "collect_through_can",
    "comparison_markdown",
    "comparison_rows",
    "evaluate_study",
    "loop_config_dict",
    "plot_comparison",
    "reach",
    "reach_outcomes",
]

#: The label of the analytical constant-curvature IK in the study's tables.
ANALYTICAL = "analytical CC"
#: The two evaluations of every model: (label, outer loop closed).
LOOPS = (("open loop", False), ("outer loop", True))
#: A target is outside a model's reach when every pose the neck reaches through
#: the model is farther from it than this (deg, angle between the platform
#: normals): the bound the demo's outer loop is asked to settle within.
REACH_TOLERANCE_DEG = 0.5


def collect_through_can(geometry, trajectory, log_path: Path, *, seed: int, hardware_config=None,
                        start_ns: int = 1_700_000_000_000_000_000, progress: bool = False) -> dict[str, Any]:
    """Record ``trajectory`` commanded with the analytical IK through the virtual CAN stack.

    The recorder drives the :class:`neckid.hardware.CanNeck` as a plant: the motor
    targets go out as CANopen set-points, the encoders come back in the drives'
    TPDOs and the IMU from the virtual neck, every sample period. Returns the
    recorder's summary (poses, samples, neck time).
    """
    from neckid.ik import analytical_ik
    from neckid.logs.session import record_run, run_metadata
    from neckid.pipeline.evaluate_closed_loop import virtual_can_neck

    ik = analytical_ik(geometry)
    sync = getattr(hardware_config, "sync_period_s", None)
    meta = run_metadata(geometry, ik, trajectory, payload_kg=None, seed=seed,
                        plant="neckid.hardware.CanNeck(virtual, pp)",
                        extra={"purpose": "demo collection", "sync_period_s": sync})
    with virtual_can_neck(geometry, ik, seed=seed, config=hardware_config) as neck:
        return record_run(neck, ik, trajectory, log_path, metadata=meta, start_ns=start_ns,
                          progress=progress)


def _load_ik(geometry, model):
    """None: the analytical IK; an IK object as it is; else an exported model folder."""
    from neckid.ik import analytical_ik, load_model
    from neckid.ik.base import InverseKinematics

    if model is None:
        return analytical_ik(geometry)
    return model if isinstance(model, InverseKinematics) else load_model(model, geometry=geometry)


def _run_job(neck: str, label: str, model_dir: str | None, trajectory, payload_kg: float, outer_loop: bool,
             loop_config, hardware_config, seed: int) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One (model, payload, loop) run; a worker loads the model from its exported folder."""
    import warnings

    from neckid.necks import get_neck
    from neckid.pipeline.evaluate_closed_loop import evaluate_closed_loop

    geometry = get_neck(neck)
    ik = _load_ik(geometry, model_dir)
    with warnings.catch_warnings():
        # A correction of the outer loop may ask a learned IK for a pose just outside
        # its training grid; the target itself is inside (the evaluation poses are).
        from neckid.errors import NeckidError, OutOfDomainWarning

        warnings.simplefilter("ignore", OutOfDomainWarning)
        try:
            return evaluate_closed_loop(geometry, {label: ik}, trajectory, payloads_kg=(payload_kg,),
                                        outer_loop=outer_loop, loop_config=loop_config, seed=seed,
                                        hardware_config=hardware_config)
        except NeckidError as exc:
            # Re-raised as a plain NeckidError: it crosses the process boundary with its
            # message whole (a HardwareFault rebuilt there from its message would not).
            loop = "outer loop" if outer_loop else "open loop"
            raise NeckidError(f"{label} at {payload_kg:g} kg, {loop}: {exc}") from None


def evaluate_study(neck: str, models: Mapping[str, str | None], trajectory, *, payloads_kg: Sequence[float],
                   loop_config, hardware_config=None, seed: int = 0, workers: int = 1,
                   progress: bool = False) -> dict[str, tuple[pd.DataFrame, pd.DataFrame]]:
    """Every model at every payload, open loop and with the outer loop, through the CAN stack.

    Args:
        neck: the neck preset (each worker builds its geometry from it).
        models: label -> exported model folder, or None for the analytical IK.
        trajectory: a :class:`neckid.trajectories.Trajectory` (its poses are the targets).
        loop_config: the :class:`neckid.control.outer_loop.OuterLoopConfig` of both loops
            (``enabled`` is set per loop).
        workers: processes side by side (1: in this process).

    Returns:
        loop label (:data:`LOOPS`) -> (poses, trace) of
        :func:`neckid.pipeline.evaluate_closed_loop.evaluate_closed_loop`, rows in the
        order model, payload, pose.
    """
    jobs = [(loop, ol, label, path, float(p)) for loop, ol in LOOPS for label, path in models.items()
            for p in payloads_kg]
    results: dict[int, tuple[pd.DataFrame, pd.DataFrame]] = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs) * trajectory.n_poses, desc="evaluate (model x payload x loop)", unit="pose")

    def args(job):
        _, ol, label, path, p = job
        return (neck, label, None if path is None else str(path), trajectory, p, ol, loop_config,
                hardware_config, seed)

    if workers <= 1:
        for i, job in enumerate(jobs):
            results[i] = _run_job(*args(job))
            if bar is not None:
                bar.update(trajectory.n_poses)
    else:
        import multiprocessing

        # spawn: a fresh interpreter per worker (no forked torch or tqdm threads).
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            # The outer-loop runs take longest: submitted first, the pool ends evenly.
            order = sorted(range(len(jobs)), key=lambda i: not jobs[i][1])
            futures = {pool.submit(_run_job, *args(jobs[i])): i for i in order}
            for fut in as_completed(futures):
                results[futures[fut]] = fut.result()
                if bar is not None:
                    bar.update(trajectory.n_poses)
    if bar is not None:
        bar.close()
    out = {}
    for loop, _ in LOOPS:
        idx = [i for i, job in enumerate(jobs) if job[0] == loop]
        poses = pd.concat([results[i][0] for i in idx], ignore_index=True)
        traces = [results[i][1] for i in idx if len(results[i][1])]
        out[loop] = (poses, pd.concat(traces, ignore_index=True) if traces else pd.DataFrame())
    return out


class _ImagePoints:
    """The settled, noise-free IMU pose of a quasi-static virtual neck commanded through a model.

    :meth:`__call__` maps commanded poses (deg) to the pose the IMU settles to
    (inclination, orientation, rad; NaN where the model refuses the command, the
    neck would refuse it as a cable past its tension limit, or the statics do not
    converge). The IMU is the neck's own error model
    (:class:`neckid.twin.imu.ImuModel`: mounting, gain and bias) with its noise and
    filter lag taken out.
    """

    def __init__(self, geometry, ik, payload_kg: float, seed: int, twin_config) -> None:
        from neckid.twin import VirtualNeck
        from neckid.twin.imu import ImuModel

        self.neck = VirtualNeck(geometry, config=twin_config, seed=seed)
        self.ik, self.payload_kg = ik, float(payload_kg)
        cfg = self.neck.config.replace(imu={"noise_std_deg": 0.0, "filter_time_constant_s": 0.0})
        self.imu = ImuModel(cfg.imu, np.random.default_rng(0))
        self.max_tension_n = self.neck.config.cables.max_tension_n

    def commands(self, inclination_deg: np.ndarray, orientation_deg: np.ndarray) -> np.ndarray:
        """The model's motor angles (n, 3); NaN rows where it refuses a pose (motor
        angles past the neck's limit): such a command never reaches the neck."""
        import warnings

        from neckid.errors import InputError, OutOfDomainWarning

        with warnings.catch_warnings():
            # the search covers the whole workspace, as the outer loop may
            warnings.simplefilter("ignore", OutOfDomainWarning)
            try:
                return np.atleast_2d(self.ik.motor_angles(inclination_deg, orientation_deg, self.payload_kg))
            except InputError:
                out = np.full((len(inclination_deg), 3), np.nan)
                for i, (a, b) in enumerate(zip(inclination_deg, orientation_deg)):
                    try:
                        out[i] = self.ik.motor_angles(float(a), float(b), self.payload_kg)
                    except InputError:
                        pass
                return out

    def __call__(self, inclination_deg: np.ndarray, orientation_deg: np.ndarray) -> np.ndarray:
        theta = self.commands(inclination_deg, orientation_deg)
        out = np.full((len(theta), 2), np.nan)
        ok = np.isfinite(theta).all(axis=1)
        if not ok.any():
            return out
        res = self.neck.settle(theta[ok], self.payload_kg, check_tension=False)
        good = res.converged & (res.tensions_n.max(axis=1) <= self.max_tension_n)
        if good.any():
            samples = self.imu.sample(np.zeros(int(good.sum())), self.imu.sensed_direction(res.rotation[good]))
            idx = np.flatnonzero(ok)[good]
            out[idx] = [(s.inclination_rad, s.orientation_rad) for s in samples]
        return out


def reach(geometry, ik, inclination_deg, orientation_deg, payload_kg: float = 0.0, *, seed: int = 0,
          twin_config=None, inclination_step_deg: float = 2.0, orientation_step_deg: float = 4.0,
          refinements: int = 8) -> pd.DataFrame:
    """How close the virtual neck's IMU pose gets to each target when ``ik`` commands it.

    Every pose the outer loop can ask the model for (Figure 6.11: it corrects the
    commanded pose, the model turns it into motor angles) lies in the model's
    workspace, so the poses the neck can reach through the model are the image of
    that workspace: model, then the neck's quasi-static equilibrium
    (:meth:`neckid.twin.VirtualNeck.settle`, the neck of the evaluation with the
    same ``seed`` and ``twin_config``), then its settled IMU reading. The image
    is sampled on a grid of commanded poses (``inclination_step_deg`` over the
    workspace, ``orientation_step_deg`` around); around each target's best command
    a 5 x 5 grid of half the spacing is searched ``refinements`` times, every
    target in one batch of statics.

    Args:
        geometry: the neck (a :class:`neckid.necks.NeckGeometry`).
        ik: an :class:`neckid.ik.base.InverseKinematics` (a loaded model folder).
        inclination_deg, orientation_deg: the targets (n,), deg, IMU pose.
        payload_kg: the payload on the neck and given to the model.

    Returns:
        One row per target: ``target_inclination_deg``, ``target_orientation_deg``,
        ``payload_kg``, ``reach_error_deg`` (angle between the target's platform
        normal and the closest reached one, deg; inf if no command reaches the
        neck), ``reached_inclination_deg``, ``reached_orientation_deg``,
        ``command_inclination_deg``, ``command_orientation_deg`` (the commanded
        pose that gets closest) and ``in_reach`` (``reach_error_deg <=
        REACH_TOLERANCE_DEG``).
    """
    from neckid.errors import InputError
    from neckid.kinematics.rotation import platform_normal
    from neckid.units import DEG2RAD, RAD2DEG, wrap_deg

    tgt_a = np.atleast_1d(np.asarray(inclination_deg, float))
    tgt_b = wrap_deg(np.atleast_1d(np.asarray(orientation_deg, float)), "orientation_deg")
    if tgt_a.shape != tgt_b.shape or tgt_a.ndim != 1:
        raise InputError(f"reach: {tgt_a.size} inclinations and {tgt_b.size} orientations: expected one of each per target")
    if not (inclination_step_deg > 0 and orientation_step_deg > 0):
        raise InputError(f"reach: steps {inclination_step_deg:g} and {orientation_step_deg:g} deg must be > 0")
    image = _ImagePoints(geometry, ik, payload_kg, seed, twin_config)
    lo, hi = ik.workspace.inclination_min_deg, ik.workspace.inclination_max_deg
    targets_n = platform_normal(tgt_a * DEG2RAD, tgt_b * DEG2RAD)  # (n, 3)

    def errors_deg(poses: np.ndarray, normals: np.ndarray) -> np.ndarray:
        n = platform_normal(poses[..., 0], np.nan_to_num(poses[..., 1]))
        cos = np.clip(np.sum(n * normals, axis=-1), -1.0, 1.0)
        return np.where(np.isfinite(poses[..., 0]), np.degrees(np.arccos(cos)), np.inf)

    n_a = max(2, math.ceil((hi - lo) / inclination_step_deg) + 1)
    ga, gb = np.meshgrid(np.linspace(lo, hi, n_a), np.arange(0.0, 360.0, orientation_step_deg), indexing="ij")
    cmd = np.column_stack([ga.ravel(), gb.ravel()])
    poses = image(cmd[:, 0], cmd[:, 1])
    err = errors_deg(poses[None, :, :], targets_n[:, None, :])  # (targets, candidates)
    k = np.argmin(err, axis=1)
    best_err, best_cmd, best_pose = err[np.arange(len(k)), k], cmd[k], poses[k]
    # Zoom in around every target's best command, all targets in one batch.
    steps = np.array([(hi - lo) / (n_a - 1), orientation_step_deg])
    offsets = np.stack(np.meshgrid(np.arange(-2, 3), np.arange(-2, 3), indexing="ij"), -1).reshape(-1, 2)
    live = np.isfinite(best_err)
    for _ in range(refinements):
        steps = steps / 2.0
        if not live.any():
            break
        local = best_cmd[live][:, None, :] + offsets[None, :, :] * steps  # (m, 25, 2)
        local[..., 0] = np.clip(local[..., 0], lo, hi)
        local[..., 1] %= 360.0
        flat = local.reshape(-1, 2)
        p = image(flat[:, 0], flat[:, 1]).reshape(local.shape)
        e = errors_deg(p, targets_n[live][:, None, :])
        j = np.argmin(e, axis=1)
        rows = np.arange(len(j))
        better = e[rows, j] < best_err[live]
        idx = np.flatnonzero(live)[better]
        best_err[idx] = e[rows, j][better]
        best_cmd[idx] = local[rows, j][better]
        best_pose[idx] = p[rows, j][better]
    return pd.DataFrame({
        "target_inclination_deg": tgt_a, "target_orientation_deg": tgt_b,
        "payload_kg": float(payload_kg), "reach_error_deg": best_err,
        "reached_inclination_deg": best_pose[:, 0] * RAD2DEG, "reached_orientation_deg": best_pose[:, 1] * RAD2DEG,
        "command_inclination_deg": best_cmd[:, 0], "command_orientation_deg": best_cmd[:, 1],
        "in_reach": best_err <= REACH_TOLERANCE_DEG})


def reach_outcomes(neck: str, models: Mapping[str, Any], poses: pd.DataFrame, *, seed: int = 0,
                   twin_config=None) -> pd.DataFrame:
    """Which targets of an outer-loop evaluation lie outside each model's reach.

    A target the outer loop settled within :data:`REACH_TOLERANCE_DEG` (angle
    between the platform normals) is in reach, the run being the witness; for
    every other one (refused, or settled farther) :func:`reach` searches the
    model's whole image.

    Args:
        neck: the neck preset.
        models: label -> exported model folder, or None for the analytical IK (as
            :func:`evaluate_study`), or an IK object.
        poses: the outer loop's poses (one row per model, payload and pose, as
            :func:`evaluate_study` returns them).

    Returns:
        One row per row of ``poses``: ``model``, ``payload_kg``, ``pose_id``,
        ``target_inclination_deg``, ``target_orientation_deg``, ``loop_error_deg``
        (the settled pose's distance from the target, deg; NaN if refused),
        ``searched`` (whether :func:`reach` ran), ``reach_error_deg`` (its result,
        NaN where the run is the witness), ``command_inclination_deg``,
        ``command_orientation_deg`` (the commanded pose that gets closest, NaN
        where not searched) and ``in_reach``.
    """
    from neckid.kinematics.rotation import platform_normal
    from neckid.necks import get_neck
    from neckid.units import DEG2RAD

    geometry = get_neck(neck)
    out = poses[["model", "payload_kg", "pose_id", "target_inclination_deg", "target_orientation_deg"]].copy()
    reached = platform_normal(poses["reached_inclination_deg"].to_numpy(float) * DEG2RAD,
                              np.nan_to_num(poses["reached_orientation_deg"].to_numpy(float)) * DEG2RAD)
    target = platform_normal(poses["target_inclination_deg"].to_numpy(float) * DEG2RAD,
                             poses["target_orientation_deg"].to_numpy(float) * DEG2RAD)
    loop_err = np.degrees(np.arccos(np.clip(np.sum(reached * target, axis=1), -1.0, 1.0)))
    loop_err[~np.isfinite(poses["reached_inclination_deg"].to_numpy(float))] = np.nan
    out["loop_error_deg"] = loop_err
    search = ~(loop_err <= REACH_TOLERANCE_DEG)  # NaN (refused) is searched too
    out["searched"] = search
    for col in ("reach_error_deg", "command_inclination_deg", "command_orientation_deg"):
        out[col] = np.nan
    out["in_reach"] = ~search
    for (label, payload), idx in out[search].groupby(["model", "payload_kg"], sort=False).groups.items():
        ik = _load_ik(geometry, models[label])
        r = reach(geometry, ik, out.loc[idx, "target_inclination_deg"].to_numpy(),
                  out.loc[idx, "target_orientation_deg"].to_numpy(), float(payload), seed=seed,
                  twin_config=twin_config)
        for col in ("reach_error_deg", "command_inclination_deg", "command_orientation_deg", "in_reach"):
            out.loc[idx, col] = r[col].to_numpy()
    out["in_reach"] = out["in_reach"].astype(bool)
    return out


def comparison_rows(summaries: Mapping[str, list[dict[str, Any]]], reach_table: pd.DataFrame | None = None,
                    loop_poses: Mapping[str, pd.DataFrame] | None = None) -> list[dict[str, Any]]:
    """One row per model, payload and loop from each loop's
    :func:`neckid.pipeline.evaluate_closed_loop.summarise`, ordered model, payload, loop.

    With ``reach_table`` (:func:`reach_outcomes`) and ``loop_poses`` (loop label ->
    that loop's poses), every row also counts ``poses_out_of_reach`` (targets the
    model cannot take the neck to, whatever the loop) and gives
    ``inclination_mean_abs_error_in_reach_deg``, the mean over the other targets;
    without them both are None.
    """
    rows = []
    for loop, summary in summaries.items():
        for s in summary:
            row = {"loop": loop, **s, "poses_out_of_reach": None, "inclination_mean_abs_error_in_reach_deg": None}
            if reach_table is not None and loop_poses is not None:
                r = reach_table[(reach_table["model"] == s["model"]) & (reach_table["payload_kg"] == s["payload_kg"])]
                out_ids = set(r.loc[~r["in_reach"], "pose_id"].tolist())
                p = loop_poses[loop]
                p = p[(p["model"] == s["model"]) & (p["payload_kg"] == s["payload_kg"]) & ~p["refused"]]
                keep = ~p["pose_id"].isin(out_ids)
                err = np.abs(p.loc[keep, "inclination_error_deg"].to_numpy(float))
                err = err[np.isfinite(err)]
                row["poses_out_of_reach"] = len(out_ids)
                row["inclination_mean_abs_error_in_reach_deg"] = float(err.mean()) if err.size else float("nan")
            rows.append(row)
    models = list(dict.fromkeys(r["model"] for r in rows))
    order = {loop: k for k, loop in enumerate(summaries)}
    rows.sort(key=lambda r: (models.index(r["model"]), r["payload_kg"], order[r["loop"]]))
    return rows


def _f(v: float, spec: str) -> str:
    return "n/a" if v is None or not math.isfinite(v) else format(v, spec)


def comparison_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """The comparison table in Markdown (one row per model, payload and loop).

    Where the rows carry reach outcomes (:func:`comparison_rows`), two more
    columns: the targets out of the model's reach and the mean inclination error
    over the others."""
    with_reach = any(r.get("poses_out_of_reach") is not None for r in rows)
    head = ("| model | payload (kg) | loop | mean / max inclination error (deg) | mean / max (% of target) "
            "| orientation error (deg) | settling (s) | settled | refused |")
    rule = "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
    if with_reach:
        head += " out of reach | mean in reach (deg) |"
        rule += " --- | --- |"
    lines = [head, rule]
    for r in rows:
        line = (
            f"| {r['model']} | {r['payload_kg']:g} | {r['loop']} | "
            f"{_f(r['inclination_mean_abs_error_deg'], '.2f')} / {_f(r['inclination_max_abs_error_deg'], '.2f')} | "
            f"{_f(r['inclination_mean_abs_error_pct'], '.1f')} / {_f(r['inclination_max_abs_error_pct'], '.1f')} | "
            f"{_f(r['orientation_mean_abs_error_deg'], '.2f')} | {_f(r['settling_time_mean_s'], '.2f')} | "
            f"{r['poses_settled']}/{r['poses'] - r['poses_refused']} | {r['poses_refused']}/{r['poses']} |")
        if with_reach:
            n_out = r.get("poses_out_of_reach")
            count = "n/a" if n_out is None else f"{n_out}/{r['poses']}"
            line += (f" {count} | "
                     f"{_f(r.get('inclination_mean_abs_error_in_reach_deg'), '.2f')} |")
        lines.append(line)
    return "\n".join(lines) + "\n"


def plot_comparison(rows: Sequence[Mapping[str, Any]], path: Path, title: str) -> Path:
    """Mean |inclination error| (% of target, the measure of Figure 6.26) per model,
    one panel per payload, open loop and outer loop side by side, the max as a whisker;
    below, the settling time. Shared scales across panels."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = list(dict.fromkeys(r["model"] for r in rows))
    payloads = sorted({r["payload_kg"] for r in rows})
    loops = list(dict.fromkeys(r["loop"] for r in rows))
    by = {(r["model"], r["payload_kg"], r["loop"]): r for r in rows}
    fig, axes = plt.subplots(2, len(payloads), figsize=(max(5.0, 4.2 * len(payloads)), 7.0), squeeze=False,
                             sharey="row")
    width = 0.8 / max(1, len(loops))
    x = np.arange(len(models))
    for i, p in enumerate(payloads):
        for j, loop in enumerate(loops):
            rs = [by.get((m, p, loop)) for m in models]
            mean = np.array([r["inclination_mean_abs_error_pct"] if r else np.nan for r in rs])
            top = np.array([r["inclination_max_abs_error_pct"] if r else np.nan for r in rs])
            settle = np.array([r["settling_time_mean_s"] if r else np.nan for r in rs])
            pos = x + (j - (len(loops) - 1) / 2) * width
            axes[0][i].bar(pos, mean, width, yerr=[np.zeros_like(mean), np.nan_to_num(top - mean)],
                           capsize=2, label=loop, color=f"C{j}")
            axes[1][i].bar(pos, settle, width, label=loop, color=f"C{j}")
        axes[0][i].set_title(f"payload {p:g} kg", fontsize=9)
        for ax in axes[:, i]:
            ax.set_xticks(x, models, rotation=35, ha="right", fontsize=7)
            ax.grid(alpha=0.3, axis="y")
    axes[0][0].set_ylabel("|inclination error| (% of target)\nbar: mean, whisker: max")
    axes[1][0].set_ylabel("settling time, mean (s)")
    axes[0][0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def loop_config_dict(loop_config) -> dict[str, Any]:
    """The loop config as written in the results (``enabled`` is per loop)."""
    d = asdict(replace(loop_config, enabled=True))
    d.pop("enabled")
    return d
