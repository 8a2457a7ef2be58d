"""The main job on the embedded default: ``neckid demo``, the thesis's whole study on the virtual neck.

The pipeline of the thesis (Chapters 5 and 6) on the virtual neck, which stands
in for the hardware, behind its three simulated iPOS drives on python-can's
virtual bus (the host code of ``neckid deploy``):

1. **kinematics**: every preset's analytical IK over the workspace and back
   through its DK (round-trip error), with a PNG of the motor angles;
2. **collect**: the data-collection grid (Section 5.3.1; 7 inclinations x 36
   orientations by default, the thesis's) commanded with the analytical IK
   through the CAN stack and recorded as an MCAP log in ROS 2 types;
3. **dataset**: the log read back, the IMU-settling transient dropped, a 70/30
   split grouped by commanded pose;
4. **train**: the thesis's models, the simple MLP (Table 5.1), the constant
   10 x 25 TANH and ELU networks (Table 5.2) and the grid-optimised one (Table
   5.4), and neckid's recommended one (``configs/train/neckid-best.yaml``), each
   exported as a checksummed model folder;
5. **deploy and evaluate**: random poses (not on the grid) commanded through the
   CAN stack by every exported model and by the analytical IK, at 0, 0.5 and
   1 kg, open loop and with the outer IMU loop (Figure 6.11), the settled pose
   measured by the IMU and compared with the target (Section 6.6, Figures 6.18
   to 6.26): the comparison table in ``report.md`` and ``comparison.png``;
6. **reach**: every target the outer loop did not settle on is searched for
   over the model's whole image (:func:`neckid.pipeline.study.reach`); one
   outside it is counted as "out of reach" in the table and listed in the
   report (``evaluation/reach.csv``).

``quick`` shrinks every step (a 3 x 8 grid, one model, one pose at 0 and 1 kg)
for tests; see :class:`neckid.pipeline.config_demo.DemoConfig`.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from neckid.ik import analytical_ik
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
        collect = load_trajectory("thesis-grid", inclination_deg={"start": 10, "stop": 30, "step": 10},
                                  orientation_deg={"start": 0, "stop": 315, "step": 45})
    else:
        step = cfg.collect_orientation_step_deg
        collect = load_trajectory("thesis-grid", orientation_deg={"start": 0, "stop": 360 - step, "step": step})
    # Random targets across the collection grid's range (not on it: the grid's
    # inclinations are whole multiples of 5 deg, these are drawn uniformly).
    lo, hi = float(collect.inclination_deg.min()), float(collect.inclination_deg.max())
    evaluation = load_trajectory("random", n_poses=cfg.eval_poses_used, inclination_deg={"min": lo, "max": hi},
                                 seed=cfg.seed + 1)
    return collect, evaluation


def _config_file(name: str, folder: str, what: str) -> Path:
    """A config by name in ``configs/FOLDER`` or by path; refused in one line when missing."""
    from neckid.errors import ConfigError

    if name.endswith((".yaml", ".yml")) or "/" in name:
        path = Path(name)
        if not path.is_file():
            raise ConfigError(f"{what} {name!r}: no such file")
        return path
    path = configs_dir() / folder / f"{name}.yaml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in path.parent.glob("*.yaml")))
        raise ConfigError(f"unknown {what} {name!r}: known are {known}")
    return path


def run_demo(config: DemoConfig, progress: bool = False) -> dict[str, Any]:
    """Run the demo pipeline; writes ``summary.json``, ``report.md`` and plots under ``config.out``.

    ``config.out`` follows :mod:`neckid.outputs` (``config.force`` for a non-empty
    folder neckid did not write)."""
    from neckid.control.outer_loop import load_outer_loop_config
    from neckid.errors import ConfigError
    from neckid.hardware.config import load_hardware_config
    from neckid.models.config_train import load_train_config
    from neckid.outputs import output_folder

    # Every input is checked before any work starts.
    geometry = get_neck(config.neck)
    models = config.models
    if len(set(models)) != len(models):
        raise ConfigError(f"train configs {list(models)}: a model named twice")
    train_cfgs = {}
    for name in models:
        path = _config_file(name, "train", "train config")
        load_train_config(path)
        train_cfgs[name] = path
    loop_path = _config_file(config.loop_config, "control", "loop config")
    bus_path = _config_file(config.bus_config, "demo", "bus config")
    loop = load_outer_loop_config(loop_path)
    bus = load_hardware_config(bus_path)
    payload_max = geometry.limits.payload_max_kg
    if max(config.payloads_used) > payload_max:
        from neckid.errors import InputError

        raise InputError(f"payload {max(config.payloads_used):g} kg: above the neck's payload limit "
                         f"{payload_max:g} kg")

    # Every step writes into a temporary folder renamed into place at the end
    # (neckid.outputs): an interrupted demo leaves the previous one or nothing.
    with output_folder(config.out, command="neckid demo", force=config.force) as work:
        summary = _run_steps(config, geometry, train_cfgs, (loop_path, loop), (bus_path, bus), Path(work),
                             Path(config.out), progress)
        (Path(work) / "summary.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
        (Path(work) / "report.md").write_text(_report(summary))
    return summary


def _run_steps(config: DemoConfig, geometry, train_cfgs: dict[str, Path], loop, bus, out: Path, final: Path,
               progress: bool) -> dict[str, Any]:
    """The demo's steps, writing under ``out``; paths in the summary name ``final``."""
    from neckid.datasets.builder import build_dataset
    from neckid.models.run import run_training
    from neckid.pipeline.evaluate_closed_loop import summarise, write_results
    from neckid.pipeline.study import (
        ANALYTICAL,
        REACH_TOLERANCE_DEG,
        collect_through_can,
        comparison_rows,
        evaluate_study,
        loop_config_dict,
        plot_comparison,
        reach_outcomes,
    )

    loop_path, loop_cfg = loop
    bus_path, bus_cfg = bus
    timings: dict[str, float] = {}
    summary: dict[str, Any] = {"config": {**asdict(config), "models": list(config.models),
                                          "eval_poses_used": config.eval_poses_used,
                                          "payloads_used_kg": list(config.payloads_used)}}

    cpu: dict[str, float] = {}

    def cpu_s() -> float:
        # this process and its finished workers: on a shared machine the wall time
        # says more about the neighbours than about the demo
        import resource

        return time.process_time() + resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime

    def step(name: str, fn):
        if progress:
            print(f"[demo] {name} ...", file=sys.stderr, flush=True)
        t0, c0 = time.perf_counter(), cpu_s()
        result = fn()
        timings[name], cpu[name] = time.perf_counter() - t0, cpu_s() - c0
        if progress:
            print(f"[demo] {name}: {timings[name]:.1f} s ({cpu[name]:.1f} s of CPU)", file=sys.stderr, flush=True)
        return result

    summary["kinematics"] = step("kinematics", lambda: _kinematics_step(out))
    collect, evaluation = _trajectories(config)

    # 2. collect: the analytical IK commands the neck through the CAN stack, the recorder logs it.
    log = out / "collect.mcap"
    rec = step("collect (CAN stack)", lambda: collect_through_can(
        geometry, collect, log, seed=config.seed, hardware_config=bus_cfg, progress=progress))
    summary["collect"] = {"log": str(final / log.name), "trajectory": collect.name,
                          "inclination_levels": int(np.unique(collect.inclination_deg).size),
                          "orientation_levels": int(np.unique(collect.orientation_deg).size),
                          "poses": rec["poses"], "samples": rec["samples"],
                          "neck_time_s": rec["neck_time_s"], "bytes": log.stat().st_size,
                          "bus": {"config": str(bus_path), "sync_period_s": bus_cfg.sync_period_s}}

    # 3. dataset
    def dataset_step():
        ds, _ = build_dataset([log], seed=config.seed)
        ds.save(out / "dataset")
        return ds

    ds = step("dataset", dataset_step)
    summary["dataset"] = {"folder": str(final / "dataset"), **ds.counts(),
                          "settle_s": ds.manifest.get("settle_s")}

    # 4. train and export every model. The last one (neckid-best in the study) is the
    # deployed default and keeps its run at train/; the others run under models/NAME/.
    names = list(train_cfgs)
    model_dirs: dict[str, str | None] = {ANALYTICAL: None}
    summary["train"] = {}
    for name in names:
        rel = Path("train") if name == names[-1] else Path("models") / name
        run = step(f"train {name}", lambda name=name, rel=rel: run_training(
            train_cfgs[name], out / "dataset", out / rel, neck=geometry.name, epochs=config.epochs,
            seed=config.seed, progress=progress))
        model_dir = Path(run["model"])
        _name_final_paths(out / rel / "run.json", out, final)
        model_dirs[name] = str(model_dir)
        summary["train"][name] = {
            "config": str(train_cfgs[name]), "run": str(final / rel),
            "model": str(final / model_dir.relative_to(out)),
            "metrics": {k: run["metrics"][k] for k in ("rmse_deg", "r2", "train_time_s", "n_params", "epochs_run")}}

    # 5. deploy the exported folders (as a user would) through the CAN stack and evaluate.
    results = step("evaluate (CAN stack)", lambda: evaluate_study(
        geometry.name, model_dirs, evaluation, payloads_kg=config.payloads_used, loop_config=loop_cfg,
        hardware_config=bus_cfg, seed=config.seed, workers=config.workers, progress=progress))
    summaries = {}
    summary["evaluation"] = {"trajectory": {"n_poses": evaluation.n_poses,
                                            "inclination_deg": evaluation.inclination_deg.tolist(),
                                            "orientation_deg": evaluation.orientation_deg.tolist()},
                             "loop_config": {"file": str(loop_path), **loop_config_dict(loop_cfg)},
                             "sync_period_s": bus_cfg.sync_period_s, "workers": config.workers}
    for loop_label, (poses, trace) in results.items():
        summaries[loop_label] = summarise(poses)
        sub = Path("evaluation") / loop_label.replace(" ", "-")
        (out / sub).mkdir(parents=True)
        meta = {"neck": geometry.name, "outer_loop": loop_label == "outer loop",
                "payloads_kg": list(config.payloads_used), "seed": config.seed,
                "loop_config": loop_config_dict(loop_cfg), "sync_period_s": bus_cfg.sync_period_s,
                "models": {k: (None if v is None else str(final / Path(v).relative_to(out)))
                           for k, v in model_dirs.items()}}
        doc = write_results(poses, trace, summaries[loop_label], out / sub, meta, final=final / sub)
        summary["evaluation"][loop_label] = {"folder": str(final / sub), "files": doc["files"]}
    # 6. reach: a target the outer loop could not settle on is searched for in the model's
    # whole image (the workspace through the model and the neck): outside it, no loop helps.
    outer = results["outer loop"][0]
    reach_table = step("reach", lambda: reach_outcomes(geometry.name, model_dirs, outer, seed=config.seed))
    reach_table.to_csv(out / "evaluation" / "reach.csv", index=False)
    off = reach_table[~reach_table["in_reach"]]
    summary["reach"] = {"file": str(final / "evaluation" / "reach.csv"), "tolerance_deg": REACH_TOLERANCE_DEG,
                        "searched": int(reach_table["searched"].sum()),
                        "out_of_reach": off.drop(columns=["searched", "in_reach"]).to_dict(orient="records")}
    rows = comparison_rows(summaries, reach_table, {loop: p for loop, (p, _) in results.items()})
    summary["comparison"] = rows
    plot_comparison(rows, out / "comparison.png",
                    f"{geometry.name}: {evaluation.n_poses} random pose{'s' * (evaluation.n_poses != 1)} through the CAN stack, "
                    f"open loop and outer loop (kp {loop_cfg.kp:g}, ki {loop_cfg.ki:g}, lambda {loop_cfg.lam:g})")
    summary["timings_s"] = timings
    summary["cpu_s"] = cpu
    summary["wall_time_s"] = sum(timings.values())
    summary["cpu_time_s"] = sum(cpu.values())
    return summary


def _name_final_paths(run_json: Path, work: Path, final: Path) -> None:
    """The run record names the dataset and model where they will be after the demo's
    folder is renamed into place, not in the temporary folder."""
    data = json.loads(run_json.read_text())
    for key in ("dataset", "model"):
        if isinstance(data.get(key), str) and Path(data[key]).is_relative_to(work):
            data[key] = str(final / Path(data[key]).relative_to(work))
    run_json.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")


def _reach_lines(reach: dict[str, Any] | None) -> list[str]:
    """The report's paragraph on the targets outside a model's reach (``reach.csv``)."""
    if not reach:
        return []
    tol = reach["tolerance_deg"]
    lines = [(f"Reach: a target the outer loop did not settle within {tol:g} deg of (angle between the "
              "platform normals) is searched for over every pose the model can be asked for in its "
              "workspace, through the virtual neck's statics and its settled IMU reading "
              f"(`{reach['file']}`: {reach['searched']} searched). "
              + ("Every target is within reach of every model." if not reach["out_of_reach"] else
                 "Outside the model's reach, where no outer loop can take the neck:")), ""]
    for r in reach["out_of_reach"]:
        lines.append(f"- `{r['model']}` at {r['payload_kg']:g} kg: target {r['target_inclination_deg']:.1f} deg "
                     f"at {r['target_orientation_deg']:.0f} deg; the closest the neck gets is "
                     f"{r['reach_error_deg']:.2f} deg from it (commanding {r['command_inclination_deg']:.1f} deg "
                     f"at {r['command_orientation_deg']:.0f} deg); the outer loop ended "
                     f"{r['loop_error_deg']:.2f} deg from it.")
    return [*lines, ""] if reach["out_of_reach"] else lines


def _report(s: dict[str, Any]) -> str:
    from neckid.pipeline.study import comparison_markdown

    c, ev, cfg = s["collect"], s["evaluation"], s["config"]
    lc = ev["loop_config"]
    lines = [
        f"# neckid demo: the thesis's study on {cfg['neck']}",
        "",
        (f"- collected {c['poses']} poses ({c['inclination_levels']} inclinations x {c['orientation_levels']} "
         f"orientations, {c['samples']} samples, {c['neck_time_s']:.0f} s of neck time) through the CAN stack "
         f"(simulated iPOS drives, SYNC {c['bus']['sync_period_s'] * 1000:g} ms): `{c['log']}`"),
        (f"- dataset: {s['dataset']['samples']} settled samples, {s['dataset']['train_poses']} train / "
         f"{s['dataset']['val_poses']} validation poses (grouped split)"),
        "- trained (validation motor-angle RMSE; epochs"
        + (f" overridden to {cfg['epochs']}" if cfg["epochs"] else " as in each config") + "):",
    ]
    for name, t in s["train"].items():
        m = t["metrics"]
        lines.append(f"  - `{name}`: {m['rmse_deg']:.3f} deg, {m['n_params']} parameters, "
                     f"{m['epochs_run']} epochs: `{t['model']}`")
    lines += [
        "",
        (f"Deployed through the CAN stack: {ev['trajectory']['n_poses']} random target "
         f"pose{'s' * (ev['trajectory']['n_poses'] != 1)} (not on the grid) "
         f"at {', '.join(f'{p:g}' for p in cfg['payloads_used_kg'])} kg, open loop and with the outer IMU loop "
         f"(FOPI kp {lc['kp']:g}, ki {lc['ki']:g}, lambda {lc['lam']:g}, every {lc['period_s']:g} s, "
         f"`{lc['file']}`); the settled IMU pose against the target. Orientation errors count targets "
         "of 5 deg and more; settled counts the poses whose IMU pose stayed within "
         f"{lc['settle_tolerance_deg']:g} deg for {lc['settle_hold_s']:g} s before {lc['timeout_s']:g} s."),
        "",
        comparison_markdown(s["comparison"]),
        *_reach_lines(s.get("reach")),
        ("Plots: `comparison.png`, `kinematics.png`, `evaluation/open-loop/*.png`, "
         "`evaluation/outer-loop/*.png`, each model's `loss.png`; reach: `evaluation/reach.csv`."),
        "",
        (f"Run time {s['wall_time_s']:.0f} s ({s['cpu_time_s']:.0f} s of CPU): "
         + ", ".join(f"{k} {v:.0f} s" for k, v in s["timings_s"].items()) + "."),
        "",
    ]
    return "\n".join(lines)
