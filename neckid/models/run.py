"""A training run on disk: what ``neckid train`` writes and ``neckid export`` reads.

A run folder holds:

``config.yaml``       the resolved :class:`TrainConfig` (repeat the run from it alone)
``run.json``          neck, dataset folder and manifest hash, status, metrics
``history.csv``       per-epoch train and validation loss, learning rate, time
``loss.png``          the loss curves (matplotlib, Agg)
``checkpoint/``       the resumable checkpoint (torch backend; every
                      ``trainer.checkpoint_every`` epochs and on Ctrl-C)
``model/``            the exported model folder (when training finished); with
                      ``ensemble.seeds`` an ``ensemble`` folder of one member per seed
                      (:mod:`neckid.models.ensemble`; no checkpoint, ``history.csv``
                      has a ``seed`` column)
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import yaml

from neckid.errors import ConfigError, InputError
from neckid.models.config_train import TrainConfig, load_train_config
from neckid.outputs import staged_subfolder, write_text_atomic

__all__ = ["RUN_FILES", "run_training", "export_run", "plot_history"]

#: What a run folder holds (module docstring): a file neckid did not write under one
#: of these names refuses the folder, even with ``force``.
RUN_FILES = ("config.yaml", "run.json", "history.csv", "loss.png", "checkpoint", "model")


def plot_history(history: list[dict[str, float]], path: str | Path, title: str = "") -> Path:
    """Loss curves (log scale) of a run to a PNG, with the Agg backend (rows with a
    ``seed`` key: one pair of curves per ensemble member)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    # Rows of a seed ensemble carry their member's "seed": one pair of curves per member.
    groups: dict[Any, list[dict[str, float]]] = {}
    for h in history:
        groups.setdefault(h.get("seed"), []).append(h)
    for seed, rows in groups.items():
        tag = "" if seed is None else f", seed {seed}"
        epochs = [h["epoch"] for h in rows]
        line, = ax.plot(epochs, [h["train_loss"] for h in rows], label="train" + tag)
        if any(h["val_loss"] == h["val_loss"] for h in rows):
            style = {} if seed is None else {"color": line.get_color(), "linestyle": "--"}
            ax.plot(epochs, [h["val_loss"] for h in rows], label="validation (grouped)" + tag, **style)
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE (standardised outputs)")
    ax.set_title(title)
    ax.legend()
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def run_training(config: TrainConfig | str | Path, data_dir: str | Path, out_dir: str | Path, *,
                 neck: str | None = None, epochs: int | None = None, seed: int | None = None,
                 resume: bool = False, progress: bool | None = None,
                 force: bool = False, config_path: str | Path | None = None) -> dict[str, Any]:
    """Train from a config and a dataset folder and write a run folder (module docstring).

    The neck is the dataset manifest's ``neck`` unless ``neck`` is given (then
    both must agree when the manifest names one). Returns the run summary
    (also written to ``run.json``).

    The run folder follows :mod:`neckid.outputs`: a non-empty folder neckid did not
    write (or another command wrote) is refused unless ``force``, the dataset and
    the config never lie inside it, and every file the run creates is listed in its
    marker, also when training is interrupted (the checkpoint is written in place so
    that ``resume`` finds it). Without ``resume`` the files of an earlier run there
    are removed first; files neckid did not write are never touched.
    """
    from neckid.outputs import output_folder

    sources = [("--data", data_dir),
               ("--config", config_path if config_path is not None
                else None if isinstance(config, TrainConfig) else config)]
    with output_folder(out_dir, command="neckid train", force=force, sources=sources,
                       in_place=True, keep=resume, writes=RUN_FILES):
        return _run_training(config, data_dir, out_dir, neck=neck, epochs=epochs, seed=seed,
                             resume=resume, progress=progress)


def _run_training(config, data_dir, out_dir, *, neck, epochs, seed, resume, progress) -> dict[str, Any]:
    from neckid.datasets import Dataset
    from neckid.models.folder import export_model
    from neckid.models.trainer import train
    from neckid.necks import get_neck

    cfg = config if isinstance(config, TrainConfig) else load_train_config(config)
    cfg = cfg.with_overrides(epochs=epochs, seed=seed)
    dataset = Dataset.load(data_dir)
    name = neck or dataset.neck
    if name is None:
        raise ConfigError(f"dataset {data_dir}: its manifest names no neck; pass --neck NAME")
    if neck is not None and dataset.neck is not None and dataset.neck != neck:
        raise ConfigError(f"--neck {neck!r}: the dataset {data_dir} is for neck {dataset.neck!r}")
    geometry = get_neck(name)
    out = Path(out_dir)
    ck = out / "checkpoint" if cfg.backend == "torch" and not cfg.ensemble.enabled else None
    if resume:
        # Refused before anything in the run folder is written: no checkpoint, or one
        # of another resolved config or dataset.
        from neckid.models.trainer import check_resumable, resume_meta

        if cfg.ensemble.enabled:
            raise InputError("--resume: an ensemble run (ensemble.seeds) writes no checkpoint to "
                             "resume from; train it again")
        if ck is None:
            raise InputError(f"--resume: backend {cfg.backend!r} writes no checkpoint to resume from")
        check_resumable(ck, resume_meta(cfg, dataset.manifest_hash))
    write_text_atomic(out / "config.yaml", yaml.safe_dump(cfg.to_dict(), sort_keys=False))
    write_text_atomic(out / "run.json", json.dumps({"name": cfg.name, "neck": geometry.name,
                                                   "dataset": str(Path(data_dir)), "finished": False},
                                                  indent=2, sort_keys=True) + "\n")
    if cfg.model.kind == "hybrid":
        return _run_hybrid(cfg, dataset, geometry, out, data_dir, epochs)
    if cfg.ensemble.enabled:
        return _run_ensemble(cfg, dataset, geometry, out, data_dir, progress)
    result = train(cfg, dataset, progress=progress, checkpoint_dir=ck, resume=resume)
    result.history_frame().to_csv(out / "history.csv", index=False)
    plot_history(result.history, out / "loss.png", title=cfg.name)
    summary: dict[str, Any] = {
        "name": cfg.name, "neck": geometry.name, "dataset": str(Path(data_dir)),
        "dataset_manifest_hash": dataset.manifest_hash, "finished": result.metrics["finished"],
        "metrics": result.metrics, "resumed_from_epoch": result.extra.get("resumed_from_epoch"),
    }
    if result.metrics["finished"]:
        with staged_subfolder(out / "model") as work:
            export_model(result, work, geometry)
        summary["model"] = str(out / "model")
    from neckid.ik.folder import jsonable as _jsonable

    write_text_atomic(out / "run.json", json.dumps(_jsonable(summary), indent=2, sort_keys=True) + "\n")
    return summary


def _run_hybrid(cfg: TrainConfig, dataset, geometry, out: Path, data_dir,
                epochs: int | None) -> dict[str, Any]:
    """``model.kind: hybrid``: the calibrated CC model plus a residual MLP
    (:func:`neckid.models.train_hybrid.train_hybrid_from_dict`), scored on the grouped
    validation poses and exported as a model folder of kind ``hybrid-cc``."""
    import time

    from neckid.ik.folder import jsonable as _jsonable
    from neckid.ik.metrics import evaluate_ik
    from neckid.models.train_hybrid import train_hybrid_from_dict

    t0 = time.perf_counter()
    ik = train_hybrid_from_dict(cfg.to_dict(), dataset, geometry, epochs=epochs)
    metrics = {**evaluate_ik(ik, dataset.subset("val")), "train_time_s": time.perf_counter() - t0,
               "n_params": ik.n_params, "finished": True}
    with staged_subfolder(out / "model") as work:
        ik.export(work, metrics=metrics)
    summary = {"name": cfg.name, "neck": geometry.name, "dataset": str(Path(data_dir)),
               "dataset_manifest_hash": dataset.manifest_hash, "finished": True,
               "metrics": metrics, "model": str(out / "model")}
    write_text_atomic(out / "run.json", json.dumps(_jsonable(summary), indent=2, sort_keys=True) + "\n")
    return summary


def _run_ensemble(cfg: TrainConfig, dataset, geometry, out: Path, data_dir,
                  progress: bool | None) -> dict[str, Any]:
    """``ensemble.seeds``: one member per seed (:mod:`neckid.models.ensemble`), written as an
    ``ensemble`` model folder; ``history.csv`` holds every member's epochs (column ``seed``)."""
    import pandas as pd

    from neckid.ik.folder import jsonable as _jsonable
    from neckid.models.ensemble import export_ensemble, train_ensemble

    results = train_ensemble(cfg, dataset, progress=progress)
    frames = [r.history_frame().assign(seed=s) for s, r in zip(cfg.ensemble.seeds, results)]
    pd.concat(frames, ignore_index=True)[["seed", *frames[0].columns[:-1]]].to_csv(
        out / "history.csv", index=False)
    plot_history([dict(h, seed=s) for s, r in zip(cfg.ensemble.seeds, results) for h in r.history],
                 out / "loss.png", title=f"{cfg.name} ({len(results)} seeds)")
    with staged_subfolder(out / "model") as work:
        metrics = export_ensemble(results, work, geometry, cfg, dataset)
    metrics["finished"] = True
    summary = {"name": cfg.name, "neck": geometry.name, "dataset": str(Path(data_dir)),
               "dataset_manifest_hash": dataset.manifest_hash, "finished": True,
               "metrics": metrics, "seeds": list(cfg.ensemble.seeds),
               "members": [r.metrics for r in results], "model": str(out / "model")}
    write_text_atomic(out / "run.json", json.dumps(_jsonable(summary), indent=2, sort_keys=True) + "\n")
    return summary


def export_run(run: str | Path, out: str | Path, *, onnx: bool = False,
               neck: str | None = None, force: bool = False) -> dict[str, Any]:
    """Turn a run folder, a model folder or a checkpoint into a model folder at ``out``.

    * a model folder (``config.json``): verified (an ensemble with its members), then copied;
    * a run folder with ``model/``: its model folder, verified, copied;
    * a run folder with only ``checkpoint/`` (an interrupted run), or a
      checkpoint folder: the checkpoint's current weights (the best so far when
      early stopping is on), with ``metrics`` empty.

    With ``onnx``, ``model.onnx`` is written next to it (float32, raw inputs in,
    raw outputs out; derived from the weights, outside the checksum). ``neck``
    names the neck the result must serve: a model folder or run of another neck is
    refused; for a checkpoint that does not record its neck, it is the neck.
    Returns a summary (source kind, folder, checksum).

    ``out`` follows :mod:`neckid.outputs`: it never contains or lies inside ``run``;
    a non-empty folder neckid did not write, or an existing file, is refused unless
    ``force`` (and even then only neckid's own files are replaced); the folder is
    written under a temporary name and renamed into place.
    """
    from neckid.models.checkpoint import checkpoint_exists
    from neckid.models.folder import read_model_folder
    from neckid.outputs import check_output_folder, output_folder

    run, out = Path(run), Path(out)
    check_output_folder(out, command="neckid export", force=force, sources=[("--run", run)])
    if (run / "config.json").is_file():
        source, kind = run, "model folder"
    elif (run / "model" / "config.json").is_file():
        source, kind = run / "model", "run"
    elif checkpoint_exists(run) or checkpoint_exists(run / "checkpoint"):
        source, kind = None, "checkpoint"
    else:
        raise ConfigError(f"{run}: neither a model folder, a run folder nor a checkpoint")
    if source is not None:
        _verify(source)
        if neck is not None:
            _check_neck(source, neck)
    with output_folder(out, command="neckid export", force=force, sources=[("--run", run)]) as work:
        if source is not None:
            shutil.copytree(source, work, dirs_exist_ok=True)
        else:
            _export_checkpoint(run, work, neck)
        if onnx:
            from neckid.models.onnx_export import export_onnx

            export_onnx(work, work / "model.onnx")
        _verify(work)
    mf = read_model_folder(out)
    return {"source": kind, "folder": str(out), "model_kind": mf.model_kind,
            "checksum": mf.checksum, "onnx": str(out / "model.onnx") if onnx else None}


def _verify(folder: Path) -> None:
    """Verify a model folder; an ensemble's members too (each against its recorded checksum)."""
    from neckid.models.folder import read_model_folder

    if read_model_folder(folder).model_kind == "ensemble":
        from neckid.ik import load_model

        load_model(folder)


def _check_neck(folder: Path, neck: str) -> None:
    """Refuse a model folder that does not serve ``neck`` (the loader's own check)."""
    import neckid.ik.calibrated  # noqa: F401  (registers the model kinds)
    import neckid.ik.hybrid  # noqa: F401
    from neckid.ik import load_model
    from neckid.necks import get_neck

    load_model(folder, geometry=get_neck(neck))


def _export_checkpoint(run: Path, out: Path, neck: str | None):
    from neckid.models.checkpoint import checkpoint_exists, load_checkpoint
    from neckid.models.config_train import train_config_from_dict
    from neckid.models.folder import export_model, read_model_folder
    from neckid.models.model_mlp import build_model
    from neckid.necks import get_neck

    ck_dir = run if checkpoint_exists(run) else run / "checkpoint"
    ck = load_checkpoint(ck_dir)
    meta = ck["state"].get("meta", {})
    cfg_dict = meta.get("config")
    if cfg_dict is None:
        raise ConfigError(f"checkpoint {ck_dir}: no config recorded")
    cfg_dict = dict(cfg_dict, trainer=dict(cfg_dict["trainer"], epochs=meta.get("epochs", 1)))
    cfg = train_config_from_dict(cfg_dict)
    run_json = ck_dir.parent / "run.json"
    recorded = json.loads(run_json.read_text()).get("neck") if run_json.is_file() else None
    if neck is not None and recorded is not None and neck != recorded:
        raise ConfigError(f"--neck {neck!r}: the checkpoint {ck_dir} was trained for neck {recorded!r}")
    name = neck or recorded
    if name is None:
        raise ConfigError(f"checkpoint {ck_dir}: the neck is not recorded; pass --neck NAME")
    model = build_model(cfg.model, dtype=cfg.trainer.dtype)
    state = ck["best_state"] if ck["best_state"] is not None else ck["model_state"]
    model.load_state_dict(state)
    export_model(model, out, get_neck(name), dataset_manifest_hash=meta.get("dataset_manifest_hash"),
                 metrics={"epochs_run": ck["state"].get("epoch"), "from_checkpoint": True},
                 train_config=cfg.to_dict())
    return read_model_folder(out)
