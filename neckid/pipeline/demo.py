"""The main job on the embedded default: ``neckid demo``.

The whole pipeline of the thesis (Chapters 5 and 6) on the virtual neck, which
stands in for the hardware:

1. **kinematics**: every preset's analytical IK over the workspace and back
   through its DK (round-trip error), with a PNG of the motor angles;
2. **collect**: the thesis data-collection grid (Section 5.3) commanded with the
   analytical IK on the virtual neck and recorded as an MCAP log in ROS 2 types;
3. **dataset**: the log read back, the IMU-settling transient dropped, a 70/30
   split grouped by commanded pose;
4. **train**: ``configs/train/neckid-best.yaml`` (or ``--train-config``) on it,
   exported as a checksummed model folder;
5. **deploy and evaluate**: random poses (not in the grid) commanded on the same
   virtual neck with the learned IK and with the analytical IK, the reached pose
   measured by the IMU and compared with the target (Section 6.6, Figures 6.18
   to 6.26).

``quick`` shrinks the data (a 4 x 12 grid, 12 evaluation poses) for tests.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from neckid.ik import analytical_ik, load_model
from neckid.necks import configs_dir, get_neck, list_necks
from neckid.pipeline.config_demo import DemoConfig

__all__ = ["DemoConfig", "run_demo"]


def _kinematics_step(out: Path) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = {}
    inc = np.linspace(0.0, 40.0, 41)
    ori = np.linspace(0.0, 360.0, 73)
    I, O = np.meshgrid(inc, ori, indexing="ij")
    names = list_necks()
    fig, axes = plt.subplots(len(names), 3, figsize=(11, 3.2 * len(names)),
                             subplot_kw={"projection": "polar"}, squeeze=False)
    for row, name in enumerate(names):
        ik = analytical_ik(get_neck(name))
        theta = ik.motor_angles(I.ravel(), O.ravel())
        back = ik.forward(theta)
        a_err = np.abs(back.inclination_deg - I.ravel()).max()
        moving = I.ravel() > 0
        b_err = np.abs((back.orientation_deg[moving] - O.ravel()[moving] + 180) % 360 - 180).max()
        summary[name] = {"model": ik.model_id, "poses": int(I.size),
                         "max_roundtrip_error_deg": float(max(a_err, b_err))}
        for k in range(3):
            ax = axes[row, k]
            mesh = ax.pcolormesh(np.radians(O), I, theta[:, k].reshape(I.shape), shading="auto",
                                 cmap="coolwarm")
            ax.set_title(f"{name}: theta{k + 1} (rad)", fontsize=9)
            fig.colorbar(mesh, ax=ax, shrink=0.7)
    fig.suptitle("Analytical IK over the workspace (radius: inclination deg; angle: orientation)")
    fig.tight_layout()
    fig.savefig(out / "kinematics.png", dpi=80)
    plt.close(fig)
    return summary


def _trajectories(cfg: DemoConfig):
    from neckid.trajectories import load_trajectory

    if cfg.quick:
        collect = load_trajectory("thesis-grid", inclination_deg={"start": 5, "stop": 35, "step": 10},
                                  orientation_deg={"start": 0, "stop": 330, "step": 30})
    else:
        collect = load_trajectory("thesis-grid")
    n_eval = min(cfg.eval_poses, 12) if cfg.quick else cfg.eval_poses
    # Random targets jump across the workspace, so each is held 3 s and scored on
    # its last 0.5 s: the IMU filter needs about 2 s to settle (Figure 5.4).
    evaluation = load_trajectory("random", n_poses=n_eval, inclination_deg={"min": 5, "max": 35},
                                 seed=cfg.seed + 1, dwell_s=3.0)
    return collect, evaluation


def run_demo(config: DemoConfig, progress: bool = False) -> dict[str, Any]:
    """Run the demo pipeline; writes ``summary.json``, ``report.md`` and plots under ``config.out``."""
    from neckid.datasets.builder import build_dataset
    from neckid.logs.session import record_run, run_metadata
    from neckid.models.run import run_training
    from neckid.pipeline.evaluate import evaluate_on_twin, plot_evaluation
    from neckid.twin import VirtualNeck

    from neckid.errors import ConfigError
    from neckid.models.config_train import load_train_config

    # Every input is checked before any work starts.
    geometry = get_neck(config.neck)
    train_cfg = configs_dir() / "train" / f"{config.train_config}.yaml"
    if not train_cfg.is_file():
        known = ", ".join(sorted(p.stem for p in train_cfg.parent.glob("*.yaml")))
        raise ConfigError(f"unknown train config {config.train_config!r}: known configs are {known}")
    load_train_config(train_cfg)
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    timings: dict[str, float] = {}
    summary: dict[str, Any] = {"config": asdict(config)}

    def step(name: str, fn):
        t0 = time.perf_counter()
        result = fn()
        timings[name] = time.perf_counter() - t0
        if progress:
            print(f"[demo] {name}: {timings[name]:.1f} s", file=sys.stderr, flush=True)
        return result

    summary["kinematics"] = step("kinematics", lambda: _kinematics_step(out))
    collect, evaluation = _trajectories(config)

    # 2. collect: the analytical IK commands the virtual neck, the recorder logs it.
    ik_cc = analytical_ik(geometry)
    log = out / "collect.mcap"

    def collect_step():
        sim = VirtualNeck(geometry, seed=config.seed).simulator()
        meta = run_metadata(geometry, ik_cc, collect, payload_kg=None, seed=config.seed,
                            plant="neckid.twin.VirtualNeck", extra={"purpose": "demo collection"})
        return record_run(sim, ik_cc, collect, log, metadata=meta,
                          start_ns=1_700_000_000_000_000_000, progress=progress)

    rec = step("collect", collect_step)
    summary["collect"] = {"log": str(log), "poses": rec["poses"], "samples": rec["samples"],
                          "neck_time_s": rec["neck_time_s"], "bytes": log.stat().st_size}

    # 3. dataset
    def dataset_step():
        ds, report = build_dataset([log], seed=config.seed)
        ds.save(out / "dataset")
        return ds

    ds = step("dataset", dataset_step)
    summary["dataset"] = {"folder": str(out / "dataset"), **ds.counts(),
                          "settle_s": ds.manifest.get("settle_s")}

    # 4. train and export
    epochs = config.epochs
    run = step("train", lambda: run_training(train_cfg, out / "dataset", out / "train",
                                             neck=geometry.name, epochs=epochs, seed=config.seed,
                                             progress=progress))
    model_dir = Path(run["model"])
    summary["train"] = {"config": str(train_cfg), "model": str(model_dir),
                        "metrics": {k: run["metrics"][k] for k in
                                    ("rmse_deg", "r2", "train_time_s", "n_params", "epochs_run")}}

    # 5. deploy the exported folder (as a user would) and evaluate both models.
    learned = load_model(model_dir, geometry=geometry)
    evals = {}
    for label, ik in (("analytical CC", ik_cc), (f"learned ({config.train_config})", learned)):
        name = "analytical" if ik is ik_cc else "learned"
        res = step(f"evaluate {name}", lambda ik=ik, name=name: evaluate_on_twin(
            ik, evaluation, out / "evaluation", seed=config.seed, name=name, settle_s=2.5,
            progress=progress))
        evals[label] = res.pop("errors")
        summary.setdefault("evaluation", {})[name] = res
    plot_evaluation(evals, out / "evaluation.png",
                    f"{geometry.name}: {len(next(iter(evals.values())))} random poses on the virtual neck")
    summary["timings_s"] = timings
    summary["wall_time_s"] = sum(timings.values())
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    (out / "report.md").write_text(_report(summary))
    return summary


def _report(s: dict[str, Any]) -> str:
    ev = s["evaluation"]
    lines = [
        f"# neckid demo: {s['config']['neck']}",
        "",
        f"- collected {s['collect']['poses']} poses ({s['collect']['samples']} samples, "
        f"{s['collect']['neck_time_s']:.0f} s of neck time) on the virtual neck: `{s['collect']['log']}`",
        f"- dataset: {s['dataset']['samples']} settled samples, {s['dataset']['train_poses']} train / "
        f"{s['dataset']['val_poses']} validation poses (grouped split)",
        f"- trained `{s['train']['config']}`: validation motor-angle RMSE "
        f"{s['train']['metrics']['rmse_deg']:.3f} deg, {s['train']['metrics']['n_params']} parameters",
        f"- model folder: `{s['train']['model']}`",
        "",
        "Deployed on the virtual neck, random target poses, reached pose measured by the IMU:",
        "",
        "| model | inclination RMSE (deg) | mean error (deg) | mean abs error (%) | orientation RMSE (deg) | refused |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, e in ev.items():
        lines.append(f"| {name} | {e['inclination_rmse_deg']:.2f} | {e['inclination_mean_error_deg']:+.2f} | "
                     f"{e['inclination_mean_abs_error_pct']:.1f} | {e['orientation_rmse_deg']:.2f} | "
                     f"{e['refused_poses']} |")
    lines += ["", "Plots: `kinematics.png`, `evaluation.png`, `train/loss.png`.", ""]
    return "\n".join(lines)
