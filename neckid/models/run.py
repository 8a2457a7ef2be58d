"""A training run on disk: what ``neckid train`` writes and ``neckid export`` reads.

A run folder holds:

``config.yaml``       the resolved :class:`TrainConfig` (repeat the run from it alone)
``run.json``          neck, dataset folder and manifest hash, status, metrics
``history.csv``       per-epoch train and validation loss, learning rate, time
``loss.png``          the loss curves (matplotlib, Agg)
``checkpoint/``       the resumable checkpoint (torch backend; every
                      ``trainer.checkpoint_every`` epochs and on Ctrl-C)
``model/``            the exported model folder (when training finished)
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import yaml

from neckid.errors import ConfigError, InputError
from neckid.models.config_train import TrainConfig, load_train_config

__all__ = ["run_training", "export_run", "plot_history"]


def plot_history(history: list[dict[str, float]], path: str | Path, title: str = "") -> Path:
    """Loss curves (log scale) of a run to a PNG, with the Agg backend."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    epochs = [h["epoch"] for h in history]
    ax.plot(epochs, [h["train_loss"] for h in history], label="train")
    if any(h["val_loss"] == h["val_loss"] for h in history):
        ax.plot(epochs, [h["val_loss"] for h in history], label="validation (grouped)")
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
                 resume: bool = False, progress: bool | None = None) -> dict[str, Any]:
    """Train from a config and a dataset folder and write a run folder (module docstring).

    The neck is the dataset manifest's ``neck`` unless ``neck`` is given (then
    both must agree when the manifest names one). Returns the run summary
    (also written to ``run.json``).
    """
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
    ck = out / "checkpoint" if cfg.backend == "torch" else None
    if resume:
        # Refused before anything in the run folder is written: no checkpoint, or one
        # of another resolved config or dataset.
        from neckid.models.trainer import check_resumable, resume_meta

        if ck is None:
            raise InputError(f"--resume: backend {cfg.backend!r} writes no checkpoint to resume from")
        check_resumable(ck, resume_meta(cfg, dataset.manifest_hash))
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(cfg.to_dict(), sort_keys=False))
    (out / "run.json").write_text(json.dumps({"name": cfg.name, "neck": geometry.name,
                                              "dataset": str(Path(data_dir)), "finished": False},
                                             indent=2, sort_keys=True) + "\n")
    if cfg.model.kind == "hybrid":
        return _run_hybrid(cfg, dataset, geometry, out, data_dir, epochs)
    result = train(cfg, dataset, progress=progress, checkpoint_dir=ck, resume=resume)
    result.history_frame().to_csv(out / "history.csv", index=False)
    plot_history(result.history, out / "loss.png", title=cfg.name)
    summary: dict[str, Any] = {
        "name": cfg.name, "neck": geometry.name, "dataset": str(Path(data_dir)),
        "dataset_manifest_hash": dataset.manifest_hash, "finished": result.metrics["finished"],
        "metrics": result.metrics, "resumed_from_epoch": result.extra.get("resumed_from_epoch"),
    }
    if result.metrics["finished"]:
        export_model(result, out / "model", geometry)
        summary["model"] = str(out / "model")
    from neckid.models.folder import _jsonable

    (out / "run.json").write_text(json.dumps(_jsonable(summary), indent=2, sort_keys=True) + "\n")
    return summary


def _run_hybrid(cfg: TrainConfig, dataset, geometry, out: Path, data_dir,
                epochs: int | None) -> dict[str, Any]:
    """``model.kind: hybrid``: the calibrated CC model plus a residual MLP
    (:func:`neckid.ik.hybrid.train_hybrid_from_dict`), scored on the grouped
    validation poses and exported as a model folder of kind ``hybrid-cc``."""
    import time

    from neckid.ik.hybrid import train_hybrid_from_dict
    from neckid.models.folder import _jsonable
    from neckid.report.compare import evaluate_ik

    t0 = time.perf_counter()
    ik = train_hybrid_from_dict(cfg.to_dict(), dataset, geometry, epochs=epochs)
    metrics = {**evaluate_ik(ik, dataset.subset("val")), "train_time_s": time.perf_counter() - t0,
               "n_params": ik.n_params, "finished": True}
    ik.export(out / "model", metrics=metrics)
    summary = {"name": cfg.name, "neck": geometry.name, "dataset": str(Path(data_dir)),
               "dataset_manifest_hash": dataset.manifest_hash, "finished": True,
               "metrics": metrics, "model": str(out / "model")}
    (out / "run.json").write_text(json.dumps(_jsonable(summary), indent=2, sort_keys=True) + "\n")
    return summary


def export_run(run: str | Path, out: str | Path, *, onnx: bool = False,
               neck: str | None = None) -> dict[str, Any]:
    """Turn a run folder, a model folder or a checkpoint into a model folder at ``out``.

    * a model folder (``config.json``): verified, then copied;
    * a run folder with ``model/``: its model folder, verified, copied;
    * a run folder with only ``checkpoint/`` (an interrupted run), or a
      checkpoint folder: the checkpoint's current weights (the best so far when
      early stopping is on), with ``metrics`` empty.

    With ``onnx``, ``model.onnx`` is written next to it (float32, raw inputs in,
    raw outputs out; derived from the weights, outside the checksum). Returns a
    summary (source kind, folder, checksum).
    """
    from neckid.models.checkpoint import checkpoint_exists
    from neckid.models.folder import read_model_folder

    run, out = Path(run), Path(out)
    if out.resolve() == run.resolve():
        raise ConfigError(f"--out {out}: must differ from the source folder")
    if (run / "config.json").is_file():
        source, kind = run, "model folder"
    elif (run / "model" / "config.json").is_file():
        source, kind = run / "model", "run"
    elif checkpoint_exists(run) or checkpoint_exists(run / "checkpoint"):
        source, kind = None, "checkpoint"
    else:
        raise ConfigError(f"{run}: neither a model folder, a run folder nor a checkpoint")
    if source is not None:
        mf = read_model_folder(source)
        if out.exists():
            shutil.rmtree(out)
        shutil.copytree(source, out)
    else:
        mf = _export_checkpoint(run, out, neck)
    if onnx:
        from neckid.models.onnx_export import export_onnx

        export_onnx(out, out / "model.onnx")
    mf = read_model_folder(out)
    return {"source": kind, "folder": str(out), "model_kind": mf.model_kind,
            "checksum": mf.checksum, "onnx": str(out / "model.onnx") if onnx else None}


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
    name = neck or (json.loads(run_json.read_text()).get("neck") if run_json.is_file() else None)
    if name is None:
        raise ConfigError(f"checkpoint {ck_dir}: the neck is not recorded; pass --neck NAME")
    model = build_model(cfg.model, dtype=cfg.trainer.dtype)
    state = ck["best_state"] if ck["best_state"] is not None else ck["model_state"]
    model.load_state_dict(state)
    export_model(model, out, get_neck(name), dataset_manifest_hash=meta.get("dataset_manifest_hash"),
                 metrics={"epochs_run": ck["state"].get("epoch"), "from_checkpoint": True},
                 train_config=cfg.to_dict())
    return read_model_folder(out)
