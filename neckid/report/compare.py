"""Comparison of IK models and runs: one table, thesis-style plots.

* :func:`evaluate_ik` (from :mod:`neckid.ik.metrics`): any IK on a dataset
  frame: MSE (rad^2), R^2 and motor-angle RMSE in deg against the measured motor
  angles (thesis Section 5.3: measured pose in, measured motor angles out).
* :func:`compare_runs`: model folders and grid-run folders to a table (validation
  MSE, R^2, RMSE deg, training time, parameter count) plus PNG plots: loss curves
  per architecture family (Figures 5.10/5.11) and predicted motor angles over
  the pose grid (Figures 5.5/5.6/5.12).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pandas as pd

from neckid.errors import InputError
from neckid.ik.metrics import evaluate_ik

__all__ = ["evaluate_ik", "comparison_table", "plot_loss_curves", "plot_motor_angles_over_grid",
           "compare_runs"]

MOTORS = ["theta1_rad", "theta2_rad", "theta3_rad"]


def comparison_table(entries: Sequence[Mapping[str, Any]]) -> pd.DataFrame:
    """Rows of name + metrics, sorted by RMSE (columns in a fixed order)."""
    cols = ["name", "kind", "mse", "r2", "rmse_deg", "train_time_s", "n_params", "n"]
    df = pd.DataFrame([{c: e.get(c) for c in cols} for e in entries])
    return df.sort_values("rmse_deg", kind="stable").reset_index(drop=True)


def _label_value(label: str, key: str, default: str = "") -> str:
    """The value of ``key`` (or ``section.key``) in a ``k=v,k=v`` run label."""
    for part in label.split(","):
        k, _, v = part.partition("=")
        if k.split(".")[-1] == key:
            return v
    return default


def plot_loss_curves(histories: Mapping[str, Sequence[Sequence[Mapping[str, float]]]], out: Path,
                     title: str = "") -> list[Path]:
    """One PNG per family (and activation): training (and validation) loss per epoch.

    ``histories`` maps a run label (``family=constant,depth=10,activation=tanh``)
    to its per-fold histories (lists of ``{"epoch", "train_loss"[, "val_loss"]}``).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[tuple[str, str], list[str]] = {}
    for label in histories:
        groups.setdefault((_label_value(label, "family", "all"), _label_value(label, "activation")),
                          []).append(label)
    paths = []
    for (fam, act), labels in sorted(groups.items()):
        fig, ax = plt.subplots(figsize=(6, 4))
        for label in labels:
            h = histories[label][0]
            ep = [r["epoch"] for r in h]
            key = "val_loss" if h and "val_loss" in h[0] else "train_loss"
            ax.plot(ep, [r[key] for r in h], label=f"depth {_label_value(label, 'depth', '?')}" if
                    _label_value(label, "depth") else label)
        ax.set_yscale("log")
        ax.set_xlabel("epoch")
        ax.set_ylabel("loss")
        ax.set_title(f"{title} {fam} {act}".strip() + " (cf. thesis Figs. 5.10/5.11)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        p = out / f"loss_{fam}{'_' + act if act else ''}.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        paths.append(p)
    return paths


def plot_motor_angles_over_grid(models: Mapping[str, Any], out: Path, frame: pd.DataFrame | None = None,
                                inclinations_deg: Sequence[float] = (5, 10, 15, 20, 25, 30, 35)) -> Path:
    """Predicted motor angles along the thesis pose grid, one panel per model (Figs. 5.5/5.6/5.12).

    ``frame`` (optional) adds the measured motor angles of a dataset as the first panel.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    inc = np.repeat(np.asarray(inclinations_deg, float), 36)
    ori = np.tile(np.arange(0.0, 360.0, 10.0), len(inclinations_deg))
    panels = list(models.items())
    n = len(panels) + (frame is not None)
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.2 * n), sharex=False, squeeze=False)
    k = 0
    if frame is not None:
        ax = axes[k, 0]
        ax.plot(frame[MOTORS].to_numpy(), lw=0.6)
        ax.set_title("measured (encoders)", fontsize=9)
        ax.set_ylabel("rad")
        k += 1
    for name, ik in panels:
        ax = axes[k, 0]
        lo, hi = ik.workspace.inclination_min_deg, ik.workspace.inclination_max_deg
        keep = (inc >= lo) & (inc <= hi)
        p = ik.motor_angles(inc[keep], ori[keep], 0.0 if ik.payload_aware else None)
        ax.plot(p, lw=0.8)
        ax.set_title(name, fontsize=9)
        ax.set_ylabel("rad")
        k += 1
    axes[-1, 0].set_xlabel("pose index (inclination 5..35 deg, orientation 0..350 deg)")
    fig.tight_layout()
    path = out / "motor_angles_over_grid.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _folder_meta(folder: Path) -> dict[str, Any]:
    cfg = json.loads((folder / "config.json").read_text())
    m = cfg.get("metrics") or {}
    return {"kind": cfg.get("model_kind"), "train_time_s": m.get("train_time_s"),
            "n_params": m.get("n_params")}


def compare_runs(runs: Sequence[str | Path], out: str | Path, *, dataset=None, split: str = "val",
                 geometry=None, force: bool = False,
                 data_dir: str | Path | None = None) -> dict[str, Any]:
    """Compare model folders and grid-run folders; write ``comparison.csv/json`` and PNGs.

    Args:
        runs: model folders (``config.json``) and/or grid output folders (``results.json``).
        out: output folder (the rules of :mod:`neckid.outputs`: never around a run or
            the dataset; a foreign non-empty folder needs ``force``; written under a
            temporary name and renamed into place).
        dataset: evaluate the model folders on this dataset (rows ``split``; ``all`` for all).
            A dataset of another neck than ``geometry`` is refused, and its neck is the
            one every model folder must serve.
        geometry: the neck the model folders must serve (None: the dataset's, else the
            one each names).
        data_dir: the dataset's folder (a source ``out`` must stay clear of).
    """
    from neckid.ik import load_model
    from neckid.outputs import check_output_folder, output_folder

    sources = [("RUN", r) for r in runs] + [("--data", data_dir)]
    check_output_folder(out, command="neckid compare", force=force, sources=sources)
    if dataset is not None and dataset.neck is not None:
        from neckid.necks import get_neck

        if geometry is None:
            geometry = get_neck(dataset.neck)
        elif geometry.name != dataset.neck:
            raise InputError(f"--data: the dataset is of neck {dataset.neck!r}, not of --neck "
                             f"{geometry.name!r}")
    with output_folder(out, command="neckid compare", force=force, sources=sources) as work:
        summary = _compare_into(runs, Path(work), dataset, split, geometry, load_model)
        # The plots are named where they will be, not in the temporary folder.
        summary["plots"] = [str(Path(out) / Path(p).relative_to(work)) for p in summary["plots"]]
        (Path(work) / "comparison.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def _compare_into(runs, out: Path, dataset, split, geometry, load_model) -> dict[str, Any]:
    entries: list[dict[str, Any]] = []
    models: dict[str, Any] = {}
    plots: list[str] = []
    frame = None
    if dataset is not None:
        frame = dataset.frame if split == "all" else dataset.subset(split)
        if frame.empty:
            raise InputError(f"--split {split!r}: the dataset has no such rows")
    for run in runs:
        run = Path(run)
        if (run / "config.json").is_file():
            ik = load_model(run, geometry=geometry)
            name = run.name
            models[name] = ik
            e = {"name": name, **_folder_meta(run)}
            if frame is not None:
                e.update(evaluate_ik(ik, frame))
            else:
                m = json.loads((run / "config.json").read_text()).get("metrics") or {}
                e.update({k: m.get(k) for k in ("mse", "r2", "rmse_deg")})
            entries.append(e)
        elif (run / "results.json").is_file():
            res = json.loads((run / "results.json").read_text())
            for r in res["rows"]:
                entries.append({"name": f"{res['name']}:{r['label']}", "kind": res["engine"],
                                "mse": r.get("mean_mse"), "r2": r.get("mean_r2"),
                                "rmse_deg": r.get("mean_rmse_deg"),
                                "train_time_s": r.get("mean_fit_time_s"), "n_params": r.get("n_params")})
            hist = run / "histories.json"
            if hist.is_file():
                plots += [str(p) for p in plot_loss_curves(json.loads(hist.read_text()), out, res["name"])]
        else:
            raise InputError(f"{run}: neither a model folder (config.json) nor a grid run (results.json)")
    table = comparison_table(entries)
    table.to_csv(out / "comparison.csv", index=False)
    if models:
        plots.append(str(plot_motor_angles_over_grid(models, out)))
    return {"rows": json.loads(table.to_json(orient="records")), "plots": plots,
            "split": split if dataset is not None else None}
