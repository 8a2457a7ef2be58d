"""Leave-one-payload-out on every real spring-neck recording: can a model serve an unseen payload?

The spring neck was recorded at six payloads, 0 to 1 kg in steps of 0.2 kg
(data/humasoft): open loop at 0 and 1 kg (70 poses each), closed loop at every
payload (inclination 15 deg, orientations 0/45/90 deg) and a step test at every
payload (20 deg, 90 deg). :func:`load_spring_data` imports them all
(:mod:`neckid.datasets.humasoft_sources`: each kind's encoder unit and settling
window) into one payload-varying dataset.

Folds (:func:`lopo_folds`): one per payload level; the held-out payload's samples
are the test set and *no* sample of it is in training. The inner payloads
(0.2 to 0.8 kg) are interpolation, 0 and 1 kg extrapolation, reported apart. In
the training payloads, the train/val split (val early-stops the networks) is
grouped by commanded pose, so no pose straddles it.

Candidates (:data:`CANDIDATES`): the nominal constant-curvature IK
(``analytical-cc``, thesis Eq. 3.14-3.17), the calibrated analytical model, the
thesis's networks the thesis way (configs/train/thesis-*.yaml: raw degrees, no
payload), the hybrid without and with a payload input, the current recommended
model (configs/train/neckid-best.yaml), and payload-aware MLPs in
each encoding (configs/train/payload-mlp-{raw,sincos,tilt}.yaml). Every learned
model is trained with several seeds; the score is the motor-angle RMSE (deg)
against the encoders at the measured (IMU) pose, mean and spread over seeds.

:func:`source_consistency` answers the other question of the data: how far does
each file sit from a payload-aware model fitted to all the *other* files? A file
far above the others' typical distance is flagged (and named in the report),
not silently pooled.

Disagreement handled on evidence: ``pooling="per-kind"`` (:func:`per_kind_folds`)
trains one model per recording kind, each predicting its own kind's held-out
rows; ``train_exclude`` keeps flagged files out of training while still scoring
them when their payload is held out (data/humasoft/README.md has both tables).

Budget: the settled rows of a pose are 50 to 150 near-identical samples at
100 Hz; ``rows_per_pose`` keeps that many evenly spaced rows of each pose (every
pose then weighs the same), and ``epochs`` caps every network's epochs, so a
run fits in minutes on two cores.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from neckid.ik.metrics import evaluate_ik
from neckid.units import RAD2DEG

__all__ = ["CANDIDATES", "THESIS", "ANALYTICAL", "Fold", "spring_sources", "load_spring_data",
           "lopo_folds", "fold_dataset", "run_lopo", "summarize", "verdict", "source_consistency",
           "write_report", "per_kind_folds", "markdown", "plot", "fit_candidate", "thin_poses"]

#: "analytical-cc", "calibrated", or the name of a train config in configs/train.
CANDIDATES: tuple[str, ...] = (
    "analytical-cc", "calibrated",
    "thesis-simple-mlp", "thesis-table-5-2-constant-tanh", "thesis-table-5-2-constant-elu",
    "thesis-table-5-4",
    "neckid-hybrid", "neckid-hybrid-payload", "neckid-best",
    "payload-mlp-raw", "payload-mlp-sincos", "payload-mlp-tilt",
)
THESIS = ("thesis-simple-mlp", "thesis-table-5-2-constant-tanh", "thesis-table-5-2-constant-elu",
          "thesis-table-5-4")
ANALYTICAL = ("analytical-cc", "calibrated")
_DETERMINISTIC = ANALYTICAL
_MOTORS = ["theta1_rad", "theta2_rad", "theta3_rad"]


def spring_sources(data_dir: str | Path) -> list[Path]:
    """Every spring-neck motor recording under ``data_dir`` (data/humasoft), sorted."""
    d = Path(data_dir)
    paths = (sorted((d / "spring-open-loop").glob("spring_test_*gr.csv"))
             + sorted((d / "spring-closed-loop").glob("frontier_test_*gr.csv"))
             + sorted((d / "three-necks-step").glob("test_spring_*gr.csv")))
    if not paths:
        from neckid.errors import InputError

        raise InputError(f"{d}: no spring recordings (spring-open-loop/, spring-closed-loop/, "
                         "three-necks-step/test_spring_*)")
    return paths


def thin_poses(frame: pd.DataFrame, rows_per_pose: int | None) -> pd.DataFrame:
    """Keep ``rows_per_pose`` evenly spaced rows of every pose (all when None)."""
    if rows_per_pose is None:
        return frame.reset_index(drop=True)
    keep = []
    for _, idx in frame.groupby("pose_id", sort=False).indices.items():
        pick = np.unique(np.linspace(0, len(idx) - 1, min(rows_per_pose, len(idx))).round().astype(int))
        keep.append(idx[pick])
    return frame.iloc[np.sort(np.concatenate(keep))].reset_index(drop=True)


def load_spring_data(data_dir: str | Path, *, rows_per_pose: int | None = None, neck: str = "spring",
                     exclude: Sequence[str] = ()):
    """All spring recordings as one :class:`~neckid.datasets.Dataset` (and the geometry).

    ``exclude``: file names left out (from training and testing alike).
    """
    from neckid.datasets.humasoft import import_humasoft
    from neckid.datasets.schema import Dataset
    from neckid.errors import InputError
    from neckid.necks import get_neck

    geometry = get_neck(neck)
    paths = spring_sources(data_dir)
    unknown = sorted(set(exclude) - {p.name for p in paths})
    if unknown:
        raise InputError(f"exclude {unknown[0]!r}: not a spring recording in {data_dir}")
    ds = import_humasoft([p for p in paths if p.name not in set(exclude)], geometry=geometry)
    return Dataset(thin_poses(ds.frame, rows_per_pose), ds.manifest), geometry


@dataclass(frozen=True)
class Fold:
    held_out_kg: float
    regime: str               # "interpolation" | "extrapolation"
    train_index: np.ndarray   # rows of the frame
    test_index: np.ndarray


def lopo_folds(frame: pd.DataFrame) -> list[Fold]:
    """One fold per payload level: held out entirely; the ends are extrapolation."""
    pay = np.round(frame["payload_kg"].to_numpy(float), 6)
    levels = np.unique(pay)
    folds = []
    for p in levels:
        regime = "extrapolation" if p in (levels.min(), levels.max()) else "interpolation"
        folds.append(Fold(float(p), regime, np.flatnonzero(pay != p), np.flatnonzero(pay == p)))
    return folds


def fold_dataset(ds, fold: Fold, seed: int, train_fraction: float = 0.8):
    """The fold's training rows, re-split train/val grouped by commanded pose (``seed``)."""
    from neckid.datasets.builder import assign_split
    from neckid.datasets.schema import Dataset

    f = ds.frame.iloc[fold.train_index].reset_index(drop=True)
    f["split"] = assign_split(f, train_fraction, seed)
    man = dict(ds.manifest)
    man["fold"] = {"held_out_kg": fold.held_out_kg, "seed": seed}
    return Dataset(f, man)


def _with_seed(data: dict[str, Any], seed: int, epochs: int | None) -> dict[str, Any]:
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    trainer = dict(data.get("trainer") or {})
    trainer["seed"] = seed
    data["trainer"] = trainer
    if epochs is not None and data.get("model", {}).get("kind", "mlp") != "hybrid":
        trainer["epochs"] = epochs
    return data


def fit_candidate(name: str, train_ds, geometry, *, seed: int, configs_dir: str | Path,
                  epochs: int | None = None):
    """Train candidate ``name`` on ``train_ds``'s train split; returns the IK."""
    if name.startswith(("transfer-", "twin-only-")):
        from neckid.report.transfer import fit_transfer_candidate

        return fit_transfer_candidate(name, train_ds, geometry, seed=seed, configs_dir=configs_dir,
                                      epochs=epochs)
    from neckid.ik import ConstantCurvatureIK
    from neckid.ik.calibrated import CalibratedAnalyticalIK

    if name == "analytical-cc":
        return ConstantCurvatureIK(geometry)
    if name == "calibrated":
        return CalibratedAnalyticalIK.fit_dataset(geometry, train_ds, split="train")
    from neckid.configio import load_yaml

    data = _with_seed(load_yaml(Path(configs_dir) / f"{name}.yaml"), seed, epochs)
    if data.get("model", {}).get("kind") == "hybrid":
        from neckid.models.train_hybrid import train_hybrid_from_dict

        return train_hybrid_from_dict(data, train_ds, geometry, epochs=epochs)
    import tempfile

    from neckid.ik import load_model
    from neckid.models.config_train import train_config_from_dict
    from neckid.models.folder import export_model
    from neckid.models.trainer import train

    res = train(train_config_from_dict(data), train_ds, progress=False)
    with tempfile.TemporaryDirectory() as tmp:
        export_model(res, Path(tmp) / "m", geometry)
        return load_model(Path(tmp) / "m", geometry=geometry)


def _kinds(ds) -> np.ndarray:
    kind = {n["name"]: n.get("kind", "other") for n in ds.manifest.get("sources", [])}
    return ds.frame["source"].map(kind).to_numpy()


def per_kind_folds(ds, folds: Sequence[Fold]) -> list[Fold]:
    """Each fold split by recording kind: train and test on one kind (session) at a time.

    The recordings of different kinds disagree at the same pose and payload
    (data/humasoft/README.md); this is the "do not pool" treatment: the held-out
    payload stays out of training, but a closed-loop test row is predicted by a
    model of the closed-loop files only, and so on.
    """
    kinds = _kinds(ds)
    out = []
    for fo in folds:
        for k in dict.fromkeys(kinds[fo.test_index]):
            tr = fo.train_index[kinds[fo.train_index] == k]
            te = fo.test_index[kinds[fo.test_index] == k]
            if len(tr) and len(np.unique(ds.frame["pose_id"].to_numpy()[tr])) > 1:
                out.append(Fold(fo.held_out_kg, fo.regime, tr, te))
    return out


def run_lopo(data_dir: str | Path, configs_dir: str | Path, *, seeds: Sequence[int] = (0, 1, 2),
             candidates: Sequence[str] = CANDIDATES, epochs: int | None = None,
             rows_per_pose: int | None = 20, pooling: str = "all", exclude: Sequence[str] = (),
             train_exclude: Sequence[str] = (), progress: bool = True) -> pd.DataFrame:
    """Motor-angle RMSE (deg) of every candidate in every fold and seed.

    Args:
        pooling: "all": every training payload's files pooled; "per-kind": one
            model per recording kind (:func:`per_kind_folds`), the fold's RMSE
            over all its test rows.
        exclude: source files left out entirely (:func:`load_spring_data`).
        train_exclude: source files never trained on but still scored when their
            payload is held out (the treatment of a source flagged inconsistent).

    Returns one row per (model, held_out_kg, seed): ``regime``, ``rmse_deg``,
    ``n_test``, ``n_train``, ``train_time_s``.
    """
    from tqdm import tqdm

    if pooling not in ("all", "per-kind"):
        from neckid.errors import InputError

        raise InputError(f"pooling {pooling!r}: all or per-kind")
    ds, geometry = load_spring_data(data_dir, rows_per_pose=rows_per_pose, exclude=exclude)
    folds = lopo_folds(ds.frame)
    if train_exclude:
        from neckid.errors import InputError

        unknown = sorted(set(train_exclude) - set(ds.frame["source"]))
        if unknown:
            raise InputError(f"train_exclude {unknown[0]!r}: not a source of the data")
        bad = ds.frame["source"].isin(list(train_exclude)).to_numpy()
        folds = [Fold(fo.held_out_kg, fo.regime, fo.train_index[~bad[fo.train_index]], fo.test_index)
                 for fo in folds]
    if pooling == "per-kind":
        folds = per_kind_folds(ds, folds)
    jobs = [(i, f, s, m) for i, f in enumerate(folds) for s in seeds for m in candidates
            if not (m in _DETERMINISTIC and s != seeds[0])]
    rows: list[dict[str, Any]] = []
    cache: dict[tuple[int, int], Any] = {}
    for i, fold, seed, name in tqdm(jobs, desc="lopo", disable=not progress):
        key = (i, seed)
        if key not in cache:
            cache = {key: fold_dataset(ds, fold, seed)}
        train_ds = cache[key]
        t0 = time.perf_counter()
        ik = fit_candidate(name, train_ds, geometry, seed=seed, configs_dir=configs_dir, epochs=epochs)
        dt = time.perf_counter() - t0
        test = ds.frame.iloc[fold.test_index]
        m = evaluate_ik(ik, test)
        base = {"model": name, "held_out_kg": fold.held_out_kg, "regime": fold.regime,
                "n_test": m["n"], "n_train": int(len(train_ds.frame)), "train_time_s": dt}
        # Deterministic models: the same number stands for every seed.
        for s in (seeds if name in _DETERMINISTIC else [seed]):
            rows.append({**base, "seed": s, "rmse_deg": m["rmse_deg"], "mse": m["mse"]})
    df = pd.DataFrame(rows)
    if pooling == "per-kind":
        # One number per fold: the RMSE over all its test rows (sub-folds pooled by MSE).
        df["sse"] = df["mse"] * df["n_test"]
        g = df.groupby(["model", "held_out_kg", "regime", "seed"], sort=False)
        df = g.agg(sse=("sse", "sum"), n_test=("n_test", "sum"), n_train=("n_train", "sum"),
                   train_time_s=("train_time_s", "sum")).reset_index()
        df["rmse_deg"] = np.sqrt(df["sse"] / df["n_test"]) * RAD2DEG
        df = df.drop(columns="sse")
    df["pooling"] = pooling
    return df.drop(columns=[c for c in ("mse",) if c in df.columns])


def summarize(df: pd.DataFrame) -> pd.DataFrame:
    """Per model: mean and sd over seeds per held-out payload; interpolation/extrapolation means."""
    g = df.groupby(["model", "held_out_kg"])["rmse_deg"].agg(["mean", "std"]).reset_index()
    out = []
    order = list(dict.fromkeys(df["model"]))
    for name in order:
        sub = g[g["model"] == name]
        row: dict[str, Any] = {"model": name}
        for _, r in sub.iterrows():
            row[f"{r['held_out_kg']:g} kg"] = r["mean"]
            row[f"{r['held_out_kg']:g} kg sd"] = 0.0 if math.isnan(r["std"]) else r["std"]
        reg = df[df["model"] == name].groupby(["regime", "seed"])["rmse_deg"].mean()
        for regime in ("interpolation", "extrapolation"):
            if regime in reg.index.get_level_values(0):
                v = reg.loc[regime]
                row[f"{regime} mean"] = float(v.mean())
                row[f"{regime} sd"] = float(v.std(ddof=1)) if len(v) > 1 else 0.0
        out.append(row)
    return pd.DataFrame(out)


def verdict(df: pd.DataFrame, threshold_deg: float = 4.0) -> dict[str, Any]:
    """The recommended model (lowest interpolation mean) and the acceptance checks.

    ``beats_all_folds``: its seed-mean RMSE is below every thesis config's and
    both analytical models' in every interpolation fold; ``margins_deg`` the
    smallest margin per fold (positive: it wins).
    """
    s = summarize(df).set_index("model")
    best = str(s["interpolation mean"].idxmin())
    fold_means = df[df["regime"] == "interpolation"].groupby(["held_out_kg", "model"])["rmse_deg"].mean()
    rivals = [m for m in (*THESIS, *ANALYTICAL) if m in s.index and m != best]
    margins = {}
    for p in sorted(set(fold_means.index.get_level_values(0))):
        fm = fold_means.loc[p]
        margins[f"{p:g}"] = float(min(fm[r] for r in rivals) - fm[best]) if rivals else float("nan")
    interp = float(s.loc[best, "interpolation mean"])
    return {"recommended": best, "interpolation_mean_deg": interp,
            "extrapolation_mean_deg": float(s.loc[best].get("extrapolation mean", float("nan"))),
            "meets_threshold": interp <= threshold_deg, "threshold_deg": threshold_deg,
            "gap_deg": max(0.0, interp - threshold_deg),
            "beats_all_folds": all(v > 0 for v in margins.values()), "margins_deg": margins}


def source_consistency(data_dir: str | Path, configs_dir: str | Path, *, model: str = "calibrated",
                       seed: int = 0, epochs: int | None = None, rows_per_pose: int | None = 20,
                       flag_factor: float = 2.0, scope: str = "kind",
                       progress: bool = True) -> pd.DataFrame:
    """RMSE (deg) of each source file under a ``model`` fitted to every other file.

    ``scope`` "kind": the other files of the same recording kind (one session's
    conventions; the median and the flag are per kind); "all": every other file.

    A source is flagged when its RMSE exceeds ``flag_factor`` times the median
    over the sources (the typical distance of a file from the rest). ``bias_deg``
    is the RMS over the motors of the file's mean residual: a session zero or
    pre-tension that differs shows as bias, scatter as RMSE without it. The
    default model is the calibrated analytical one (five parameters, no payload):
    a network fitted to the others extrapolates badly in pose when an open-loop
    file (most of the poses) is the one left out.
    """
    from tqdm import tqdm

    from neckid.datasets.builder import assign_split
    from neckid.datasets.schema import Dataset

    if scope not in ("kind", "all"):
        from neckid.errors import InputError

        raise InputError(f"consistency scope {scope!r}: kind or all")
    ds, geometry = load_spring_data(data_dir, rows_per_pose=rows_per_pose)
    kinds = pd.Series(_kinds(ds), index=ds.frame.index)
    rows = []
    for src in tqdm(list(dict.fromkeys(ds.frame["source"])), desc="consistency", disable=not progress):
        own = ds.frame["source"] == src
        kind = kinds[own].iloc[0]
        others = ~own & ((kinds == kind) if scope == "kind" else True)
        f = ds.frame[others].reset_index(drop=True)
        f["split"] = assign_split(f, 0.8, seed)
        ik = fit_candidate(model, Dataset(f, ds.manifest), geometry, seed=seed,
                           configs_dir=configs_dir, epochs=epochs)
        test = ds.frame[own]
        pay = test["payload_kg"].to_numpy() if ik.payload_aware else None
        res = (np.asarray(ik.motor_angles(test["inclination_deg"].to_numpy(),
                                          test["orientation_deg"].to_numpy(), pay), float)
               - test[_MOTORS].to_numpy()) * RAD2DEG
        rows.append({"source": src, "kind": kind, "scope": scope,
                     "payload_kg": float(test["payload_kg"].iloc[0]),
                     "poses": int(test["pose_id"].nunique()),
                     "rmse_deg": float(np.sqrt(np.mean(res ** 2))),
                     "bias_deg": float(np.sqrt(np.mean(res.mean(axis=0) ** 2)))})
    out = pd.DataFrame(rows)
    groups = out["kind"] if scope == "kind" else pd.Series("all", index=out.index)
    out["flag_limit_deg"] = flag_factor * out.groupby(groups)["rmse_deg"].transform("median")
    out["flagged"] = out["rmse_deg"] > out["flag_limit_deg"]
    return out


def _md_table(frame: pd.DataFrame, floatfmt: str = "{:.2f}") -> str:
    cols = list(frame.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in frame.iterrows():
        cells = [floatfmt.format(v) if isinstance(v, (float, np.floating)) else str(v) for v in r]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def markdown(df: pd.DataFrame, consistency: pd.DataFrame | None = None) -> str:
    """The LOPO table (mean +- sd over seeds), the verdict and the consistency report."""
    s = summarize(df)
    pays = sorted(df["held_out_kg"].unique())
    show = pd.DataFrame({"model": s["model"]})
    for p in pays:
        show[f"{p:g} kg"] = [f"{m:.2f} ± {sd:.2f}" for m, sd in zip(s[f"{p:g} kg"], s[f"{p:g} kg sd"])]
    show["interp. mean"] = [f"{m:.2f} ± {sd:.2f}" for m, sd in zip(s["interpolation mean"], s["interpolation sd"])]
    show["extrap. mean"] = [f"{m:.2f} ± {sd:.2f}" for m, sd in zip(s["extrapolation mean"], s["extrapolation sd"])]
    v = verdict(df)
    seeds = sorted(df["seed"].unique())
    text = [f"Leave-one-payload-out, spring neck, motor-angle RMSE (deg), mean ± sd over seeds "
            f"{', '.join(map(str, seeds))}; columns: the held-out payload "
            f"(0 and 1 kg: extrapolation).", "", _md_table(show), "",
            f"Recommended (lowest interpolation mean): **{v['recommended']}**, "
            f"{v['interpolation_mean_deg']:.2f} deg on the inner payloads "
            f"({'meets' if v['meets_threshold'] else 'misses'} {v['threshold_deg']:g} deg"
            + ("" if v["meets_threshold"] else f" by {v['gap_deg']:.2f} deg") + "), "
            f"{v['extrapolation_mean_deg']:.2f} deg at 0 and 1 kg. Smallest margin over the thesis "
            "configs and the analytical models per interpolation fold (deg, positive: it wins): "
            + ", ".join(f"{k} kg {m:+.2f}" for k, m in v["margins_deg"].items()) + "."]
    if consistency is not None:
        c = consistency.copy()
        c["flagged"] = c["flagged"].map({True: "FLAGGED", False: ""})
        text += ["", "Per-source consistency: RMSE and bias (deg) of each file under a model fitted "
                 "to the other files (scope kind: of the same recording kind; all: every other "
                 "file); flagged above the limit, twice the median (per kind for scope kind).", "",
                 _md_table(c)]
    return "\n".join(text) + "\n"


def plot(df: pd.DataFrame, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    g = df.groupby(["model", "held_out_kg"])["rmse_deg"].agg(["mean", "std"]).reset_index()
    for name in dict.fromkeys(df["model"]):
        sub = g[g["model"] == name]
        ax.errorbar(sub["held_out_kg"], sub["mean"], yerr=sub["std"].fillna(0.0), marker="o",
                    capsize=3, label=name, linestyle="--" if name in (*THESIS, *ANALYTICAL) else "-")
    ax.axhline(4.0, color="k", lw=0.8, ls=":")
    ax.set_xlabel("held-out payload (kg)")
    ax.set_ylabel("motor-angle RMSE (deg)")
    ax.set_title("leave-one-payload-out, spring neck (mean ± sd over seeds)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def report_paths(out: Path, *, with_consistency: bool = True) -> dict[str, Path]:
    """The files :func:`write_report` writes into ``out``."""
    paths = {"csv": out / "lopo.csv", "md": out / "lopo.md", "png": out / "lopo.png"}
    if with_consistency:
        paths["consistency"] = out / "consistency.csv"
    paths["verdict"] = out / "verdict.json"
    return paths


def write_report(out: str | Path, df: pd.DataFrame, consistency: pd.DataFrame | None = None,
                 info: dict[str, Any] | None = None) -> dict[str, Path]:
    """lopo.csv, lopo.md, lopo.png (and consistency.csv) into ``out``."""
    import json

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = report_paths(out, with_consistency=consistency is not None)
    df.to_csv(paths["csv"], index=False)
    paths["md"].write_text(markdown(df, consistency))
    plot(df, paths["png"])
    if consistency is not None:
        consistency.to_csv(paths["consistency"], index=False)
    paths["verdict"].write_text(json.dumps({**verdict(df), **(info or {})}, indent=2) + "\n")
    return paths
