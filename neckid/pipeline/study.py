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
- :func:`comparison_rows`, :func:`comparison_markdown`, :func:`plot_comparison`:
  the comparison table (model x payload x loop: mean and max inclination error
  in deg and in % of the target, orientation error, settling time, refused
  poses) as Markdown and as a PNG (the form of Figure 6.26).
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
    "collect_through_can",
    "comparison_markdown",
    "comparison_rows",
    "evaluate_study",
    "loop_config_dict",
    "plot_comparison",
]

#: The label of the analytical constant-curvature IK in the study's tables.
ANALYTICAL = "analytical CC"
#: The two evaluations of every model: (label, outer loop closed).
LOOPS = (("open loop", False), ("outer loop", True))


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


def _load_ik(geometry, model_dir: str | None):
    from neckid.ik import analytical_ik, load_model

    return analytical_ik(geometry) if model_dir is None else load_model(model_dir, geometry=geometry)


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


def comparison_rows(summaries: Mapping[str, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """One row per model, payload and loop from each loop's
    :func:`neckid.pipeline.evaluate_closed_loop.summarise`, ordered model, payload, loop."""
    rows = []
    for loop, summary in summaries.items():
        for s in summary:
            rows.append({"loop": loop, **s})
    models = list(dict.fromkeys(r["model"] for r in rows))
    order = {loop: k for k, loop in enumerate(summaries)}
    rows.sort(key=lambda r: (models.index(r["model"]), r["payload_kg"], order[r["loop"]]))
    return rows


def _f(v: float, spec: str) -> str:
    return "n/a" if v is None or not math.isfinite(v) else format(v, spec)


def comparison_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """The comparison table in Markdown (one row per model, payload and loop)."""
    lines = [("| model | payload (kg) | loop | mean / max inclination error (deg) | mean / max (% of target) "
              "| orientation error (deg) | settling (s) | settled | refused |"),
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(
            f"| {r['model']} | {r['payload_kg']:g} | {r['loop']} | "
            f"{_f(r['inclination_mean_abs_error_deg'], '.2f')} / {_f(r['inclination_max_abs_error_deg'], '.2f')} | "
            f"{_f(r['inclination_mean_abs_error_pct'], '.1f')} / {_f(r['inclination_max_abs_error_pct'], '.1f')} | "
            f"{_f(r['orientation_mean_abs_error_deg'], '.2f')} | {_f(r['settling_time_mean_s'], '.2f')} | "
            f"{r['poses_settled']}/{r['poses'] - r['poses_refused']} | {r['poses_refused']}/{r['poses']} |")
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
