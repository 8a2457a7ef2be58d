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
trains one model per recording kind (one session's conventions), each predicting
its own kind's held-out rows. Within the closed-loop kind two sessions (0 and
200 g, :data:`FLAGGED`) need 1.3 and 1.6 times the motor angles of the other four
at the same IMU pose (:func:`closed_loop_evidence`): every run starts at rest with
the encoders at zero (no encoder zero to correct), the unit fits like the others'
within 0.3 %, a per-motor offset (a pre-tension) leaves 9 and 15 deg, an
orientation offset cannot scale the motor angles. No label-free correction
exists, so the README's table leaves them out of training and scoring, and a
second table scores them (``train_exclude``: never trained on).

Pose error: the motor angles a model predicts are also mapped to a pose through
a calibrated forward model fitted on the fold's training rows
(:func:`calibrated_forward_deg`) and compared with the IMU pose
(:func:`run_lopo`'s ``pose_*`` columns).

:func:`readme_report` / ``neckid evaluate-real --preset readme`` produce every table
of the README's real-data section in one run (:func:`readme_markdown`).

Budget: the settled rows of a pose are 50 to 150 near-identical samples at
100 Hz; ``rows_per_pose`` keeps that many evenly spaced rows of each pose (every
pose then weighs the same), and ``epochs`` caps every network's epochs, so a
run fits in minutes on two cores.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from neckid.ik.metrics import evaluate_ik
from neckid.units import RAD2DEG

__all__ = [
    "ANALYTICAL",
    "CANDIDATES",
    "FLAGGED",
    "FLAGGED_REASON",
    "README",
    "THESIS",
    "Fold",
    "calibrated_forward_deg",
    "closed_loop_evidence",
    "fit_candidate",
    "fold_dataset",
    "import_table",
    "load_spring_data",
    "lopo_folds",
    "markdown",
    "payload_of",
    "per_kind_folds",
    "plot",
    "pose_summary",
    "readme_markdown",
    "readme_report",
    "report_paths",
    "run_lopo",
    "source_consistency",
    "spring_sources",
    "summarize",
    "thin_poses",
    "tilt_deg",
    "verdict",
    "write_readme_report",
    "write_report",
]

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
    for idx in frame.groupby("pose_id", sort=False).indices.values():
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

    cfg = train_config_from_dict(data)
    if cfg.ensemble.enabled:  # one candidate, one network: an ensemble would silently be its first seed
        from neckid.errors import ConfigError

        raise ConfigError(f"{name}: ensemble.seeds: the leave-one-payload-out table trains one network "
                          "per seed itself (--seeds); drop the ensemble section")
    res = train(cfg, train_ds, progress=False)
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


def calibrated_forward_deg(params, theta_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pose (deg) that motor angles (rad, (n, 3)) give under a fitted calibrated model.

    Inverts :func:`neckid.ik.calibrated.calibrated_motor_angles` (thesis Eq. 3.14-3.17
    with fitted geometry and offsets): with u_i = R (theta_i - o_i), the cable terms
    are u_i = c + X cos(phi_i) + Y sin(phi_i), (X, Y) = 2 r sin(alpha/2) (cos b, sin b),
    b = beta + orientation offset; the three equations give (c, X, Y) exactly. The
    pose comes from the differential part (X, Y) only, as the group's own forward
    kinematics does (neckid/datasets/humasoft_sources.py): the common mode c is
    where the session zero and pre-tension sit. Returns inclination and
    orientation in degrees.
    """
    th = np.asarray(theta_rad, float).reshape(-1, 3)
    u = (th - np.asarray(params.offsets_rad)) * params.winch_radius_m
    phi = np.asarray(params.cable_angles_rad, float)
    m = np.column_stack([np.ones(3), np.cos(phi), np.sin(phi)])
    c_xy = np.linalg.solve(m, u.T).T
    x, y = c_xy[:, 1], c_xy[:, 2]
    h = np.clip(np.hypot(x, y) / (2.0 * params.anchor_radius_m), 0.0, 1.0)
    alpha = 2.0 * np.arcsin(h)
    beta = np.arctan2(y, x) - params.orientation_offset_rad
    return alpha * RAD2DEG, np.mod(beta * RAD2DEG, 360.0)


def tilt_deg(inclination_deg: np.ndarray, orientation_deg: np.ndarray) -> np.ndarray:
    """The tilt vector (alpha cos beta, alpha sin beta), deg, shape (n, 2): no wrap at 0/360."""
    a = np.asarray(inclination_deg, float)
    b = np.deg2rad(np.asarray(orientation_deg, float))
    return np.column_stack([a * np.cos(b), a * np.sin(b)])


def _predict(ik, frame: pd.DataFrame) -> np.ndarray:
    pay = frame["payload_kg"].to_numpy() if ik.payload_aware else None
    return np.asarray(ik.motor_angles(frame["inclination_deg"].to_numpy(),
                                      frame["orientation_deg"].to_numpy(), pay), float).reshape(-1, 3)


def _pose_ms(forward_params, theta_rad: np.ndarray, test: pd.DataFrame) -> tuple[float, float, float]:
    """Mean squared pose errors (deg^2) of the pose ``theta_rad`` gives, through the forward model.

    Returns the inclination error and the tilt-vector error against the measured
    (IMU) pose, and the tilt-vector shift against the pose the forward model gives
    for the measured encoders: the pose change the motor-angle error causes, free of
    the forward model's own error (which the tilt error against the IMU contains).
    """
    inc, ori = calibrated_forward_deg(forward_params, theta_rad)
    meas_inc = test["inclination_deg"].to_numpy(float)
    tilt = tilt_deg(inc, ori)
    d_tilt = tilt - tilt_deg(meas_inc, test["orientation_deg"].to_numpy(float))
    d_shift = tilt - tilt_deg(*calibrated_forward_deg(forward_params, test[_MOTORS].to_numpy()))
    return (float(np.mean((inc - meas_inc) ** 2)), float(np.mean(np.sum(d_tilt ** 2, axis=1))),
            float(np.mean(np.sum(d_shift ** 2, axis=1))))


def _same_command_ms(train: pd.DataFrame, test: pd.DataFrame) -> tuple[float, int]:
    """Mean squared error (rad^2) of the training rows' mean motor angles at each test row's
    commanded pose, and the number of test rows that have one.

    The answer of the other sessions to the same command: their spread is the
    session-to-session disagreement (data/humasoft/README.md), a reference for what
    a model of the measured pose alone achieves on a held-out session. Not an IK (it
    needs the command); NaN where no training row shares a test row's command.
    """
    keys = ["cmd_inclination_deg", "cmd_orientation_deg"]
    ref = train.groupby(keys)[_MOTORS].mean()
    idx = pd.MultiIndex.from_frame(test[keys])
    have = idx.isin(ref.index)
    if not have.any():
        return float("nan"), 0
    err = ref.loc[idx[have]].to_numpy() - test.loc[have, _MOTORS].to_numpy()
    return float(np.mean(err ** 2)), int(have.sum())


def run_lopo(data_dir: str | Path, configs_dir: str | Path, *, seeds: Sequence[int] = (0, 1, 2),
             candidates: Sequence[str] = CANDIDATES, epochs: int | None = None,
             rows_per_pose: int | None = 20, pooling: str = "all", exclude: Sequence[str] = (),
             train_exclude: Sequence[str] = (), held_out: Sequence[float] | None = None,
             progress: bool = True) -> pd.DataFrame:
    """Motor-angle RMSE (deg) of every candidate in every fold and seed.

    Args:
        pooling: "all": every training payload's files pooled; "per-kind": one
            model per recording kind (:func:`per_kind_folds`), the fold's RMSE
            over all its test rows.
        exclude: source files left out entirely (:func:`load_spring_data`).
        train_exclude: source files never trained on but still scored when their
            payload is held out (the treatment of a source flagged inconsistent).
        held_out: run only the folds of these payloads (kg; None: every fold); the
            regimes stay those of the full set of payload levels.

    Returns one row per (model, held_out_kg, seed): ``regime``, ``rmse_deg``,
    ``n_test``, ``n_train``, ``train_time_s``, and the pose the predicted motor
    angles give through a calibrated forward model fitted on the fold's training
    rows (:func:`calibrated_forward_deg`; per kind: that kind's rows), deg RMS:
    ``pose_incl_rmse_deg`` and ``pose_tilt_rmse_deg`` against the measured (IMU)
    pose, ``pose_tilt_shift_deg`` against the forward model's pose of the measured
    encoders, and ``pose_tilt_floor_deg``, the forward model's own tilt error on the
    measured encoders (the tilt error of a perfect motor-angle prediction);
    ``same_command_rmse_deg``: the training rows' mean motor angles at the test
    rows' commanded poses against the encoders (:func:`_same_command_ms`). The
    calibrated candidate is that forward model's inverse, so its pose errors sit
    near zero by construction: the pose columns rank the other models.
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
    if held_out is not None:
        keep = np.round(np.asarray(held_out, float), 6)
        folds = [fo for fo in folds if np.isclose(fo.held_out_kg, keep).any()]
    if pooling == "per-kind":
        folds = per_kind_folds(ds, folds)
    jobs = [(i, f, s, m) for i, f in enumerate(folds) for s in seeds for m in candidates
            if not (m in _DETERMINISTIC and s != seeds[0])]
    rows: list[dict[str, Any]] = []
    cache: dict[tuple[int, int], Any] = {}
    forward: dict[int, Any] = {}
    for i, fold, seed, name in tqdm(jobs, desc="lopo", disable=not progress):
        key = (i, seed)
        if key not in cache:
            cache = {key: fold_dataset(ds, fold, seed)}
        train_ds = cache[key]
        test = ds.frame.iloc[fold.test_index]
        if i not in forward:
            # The pose check's forward model: calibrated on every training row of the
            # fold (never the held-out payload), the same for every candidate and seed.
            from neckid.ik.calibrated import CalibratedAnalyticalIK

            cal = CalibratedAnalyticalIK.fit_dataset(geometry, train_ds, split=None).params
            forward = {i: (cal, _pose_ms(cal, test[_MOTORS].to_numpy(), test)[1],
                           *_same_command_ms(train_ds.frame, test))}
        cal, floor_ms, ref_ms, n_ref = forward[i]
        t0 = time.perf_counter()
        ik = fit_candidate(name, train_ds, geometry, seed=seed, configs_dir=configs_dir, epochs=epochs)
        dt = time.perf_counter() - t0
        m = evaluate_ik(ik, test)
        incl_ms, tilt_ms, shift_ms = _pose_ms(cal, _predict(ik, test), test)
        base = {"model": name, "held_out_kg": fold.held_out_kg, "regime": fold.regime,
                "n_test": m["n"], "n_train": len(train_ds.frame), "train_time_s": dt}
        # Deterministic models: the same number stands for every seed.
        for s in (seeds if name in _DETERMINISTIC else [seed]):
            rows.append({**base, "seed": s, "rmse_deg": m["rmse_deg"], "mse": m["mse"],
                         "incl_ms": incl_ms, "tilt_ms": tilt_ms, "shift_ms": shift_ms,
                         "floor_ms": floor_ms, "ref_ms": ref_ms, "n_ref": n_ref})
    df = pd.DataFrame(rows)
    ms = ["mse", "incl_ms", "tilt_ms", "shift_ms", "floor_ms"]
    if pooling == "per-kind":
        # One number per fold: the RMSE over all its test rows (sub-folds pooled by MSE).
        for c in ms:
            df[c] = df[c] * df["n_test"]
        df["ref_ms"] = df["ref_ms"].fillna(0.0) * df["n_ref"]
        g = df.groupby(["model", "held_out_kg", "regime", "seed"], sort=False)
        df = g.agg(**{c: (c, "sum") for c in (*ms, "ref_ms", "n_ref")}, n_test=("n_test", "sum"),
                   n_train=("n_train", "sum"), train_time_s=("train_time_s", "sum")).reset_index()
        for c in ms:
            df[c] = df[c] / df["n_test"]
        df["ref_ms"] = df["ref_ms"] / df["n_ref"].where(df["n_ref"] > 0)
        df["rmse_deg"] = np.sqrt(df["mse"]) * RAD2DEG
    df["pose_incl_rmse_deg"] = np.sqrt(df["incl_ms"])
    df["pose_tilt_rmse_deg"] = np.sqrt(df["tilt_ms"])
    df["pose_tilt_shift_deg"] = np.sqrt(df["shift_ms"])
    df["pose_tilt_floor_deg"] = np.sqrt(df["floor_ms"])
    df["same_command_rmse_deg"] = np.sqrt(df["ref_ms"]) * RAD2DEG
    df["pooling"] = pooling
    return df.drop(columns=[*ms, "ref_ms"])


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


def _margins(df: pd.DataFrame, best: str, names: Sequence[str]) -> tuple[dict[str, float], dict[str, float]]:
    """Per interpolation fold: the smallest margin of ``best`` over the thesis configs and
    the analytical models (seed means; positive: it wins), and the seed sd of that margin."""
    interp = df[df["regime"] == "interpolation"]
    g = interp.groupby(["held_out_kg", "model"])["rmse_deg"]
    mean, sd = g.mean(), g.std().fillna(0.0)
    rivals = [m for m in (*THESIS, *ANALYTICAL) if m in names and m != best]
    margins, spread = {}, {}
    for p in sorted(set(mean.index.get_level_values(0))):
        if not rivals:
            margins[f"{p:g}"] = spread[f"{p:g}"] = float("nan")
            continue
        r = min(rivals, key=lambda m: mean[(p, m)])
        margins[f"{p:g}"] = float(mean[(p, r)] - mean[(p, best)])
        spread[f"{p:g}"] = float(math.hypot(sd[(p, r)], sd[(p, best)]))
    return margins, spread


def verdict(df: pd.DataFrame, threshold_deg: float = 4.0) -> dict[str, Any]:
    """The recommended model (lowest interpolation mean) and the acceptance checks.

    ``beats_all_folds``: its seed-mean RMSE is below every thesis config's and
    both analytical models' in every interpolation fold; ``margins_deg`` the
    smallest margin per fold (positive: it wins), ``margin_sd_deg`` the seed sd of
    that margin (the two models' sds combined). ``neckid``: the same for the best of
    neckid's own candidates (neither a thesis config nor an analytical model), which
    is the recommended one unless a thesis config has the lowest mean.
    """
    s = summarize(df).set_index("model")
    names = list(s.index)

    def one(best: str) -> dict[str, Any]:
        margins, spread = _margins(df, best, names)
        interp = float(s.loc[best, "interpolation mean"])
        return {"recommended": best, "interpolation_mean_deg": interp,
                "interpolation_sd_deg": float(s.loc[best].get("interpolation sd", float("nan"))),
                "extrapolation_mean_deg": float(s.loc[best].get("extrapolation mean", float("nan"))),
                "meets_threshold": interp <= threshold_deg, "threshold_deg": threshold_deg,
                "gap_deg": max(0.0, interp - threshold_deg),
                "beats_all_folds": all(v > 0 for v in margins.values()), "margins_deg": margins,
                "margin_sd_deg": spread}

    out = one(str(s["interpolation mean"].idxmin()))
    own = s.drop(index=[m for m in (*THESIS, *ANALYTICAL) if m in s.index])
    out["neckid"] = one(str(own["interpolation mean"].idxmin())) if len(own) else None
    return out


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


def closed_loop_evidence(data_dir: str | Path, rest_rows: int = 2) -> pd.DataFrame:
    """What separates each closed-loop file from the others: zero, offset, orientation, unit or gain.

    Every closed-loop run (data/humasoft/spring-closed-loop: three runs of 5 s per
    file, the clock restarting at 0) starts at rest. Per file:

    * ``rest_encoder_max_deg``: the largest |encoder| (deg, converted) over rows
      1..``rest_rows`` of each run (row 0 can be the previous run's last IMU
      sample): an encoder zero needs no test label, and this is it;
    * ``rest_imu_incl_deg``: the largest median IMU inclination over those rows
      (the IMU's zero at rest);
    * ``fk_scale``: the deg-per-unit factor that makes the group's forward
      kinematics reproduce the file's own kinematics column
      (:func:`neckid.datasets.humasoft_sources.closed_loop_scale`): a unit;
      ``fk_rms_deg`` the tilt RMS there, ``fk_rms_if_deg`` / ``fk_rms_if_rad`` if the
      encoders were degrees / plain radians;
    * against the median over the *other* closed-loop files of the settled motor
      angles (deg, :data:`SETTLE_S` window) at the same commanded pose:
      ``rmse_deg`` as recorded, ``offset_rmse_deg`` after the best per-motor offset
      (``offset_deg``, 3 parameters: a zero or pre-tension), ``gain`` and
      ``gain_rmse_deg`` after the best common gain (1 parameter), ``gain_lo`` /
      ``gain_hi`` the best gain per commanded orientation, and ``ori_shift_deg`` the
      mean difference of the settled IMU orientation (an orientation offset).

    The offset and gain fits use the file's own motor angles (test labels): they
    say which explanation fits, not a correction a model could apply unseen.
    """
    from neckid.csvio import read_numeric_csv
    from neckid.datasets.humasoft_sources import (
        CLOSED_LOOP_DEG_PER_UNIT,
        SETTLE_S,
        closed_loop_scale,
        fit_group_fk,
    )

    d = Path(data_dir)
    paths = sorted((d / "spring-closed-loop").glob("frontier_test_*gr.csv"))
    if not paths:
        from neckid.errors import InputError

        raise InputError(f"{d}: no closed-loop recordings (spring-closed-loop/frontier_test_*gr.csv)")
    fk = fit_group_fk(sorted((d / "spring-open-loop").glob("spring_test_*gr.csv")))
    enc_cols = ("encoder1", "encoder2", "encoder3")
    per: dict[str, dict[str, Any]] = {}
    for p in paths:
        t = read_numeric_csv(p, required=("time", "orientation_target", "inclination_sensor",
                                          "orientation_sensor", *enc_cols),
                             extra="ignore", label=f"humasoft file {p}")
        enc = np.column_stack([t[c] for c in enc_cols]) * CLOSED_LOOP_DEG_PER_UNIT
        time_s = np.asarray(t["time"], float)
        starts = np.flatnonzero(np.r_[True, np.diff(time_s) < 0])
        rest_enc, rest_imu, settled, imu_ori = [], [], {}, {}
        for k, s0 in enumerate(starts):
            s1 = starts[k + 1] if k + 1 < len(starts) else len(time_s)
            rest = slice(s0 + 1, min(s0 + 1 + rest_rows, s1))
            rest_enc.append(np.abs(enc[rest]).max())
            rest_imu.append(float(np.median(t["inclination_sensor"][rest])))
            run = np.arange(s0, s1)
            keep = run[time_s[run] - time_s[s0] >= SETTLE_S["closed-loop"] - 1e-9]
            target = float(t["orientation_target"][s0])
            settled[target] = enc[keep].mean(axis=0)
            # Circular mean: the IMU orientation can straddle 0 = 360 deg.
            b = np.deg2rad(t["orientation_sensor"][keep])
            imu_ori[target] = float(np.rad2deg(np.arctan2(np.sin(b).mean(), np.cos(b).mean())))
        unit = closed_loop_scale(p, fk)
        per[p.name] = {"rest_encoder_max_deg": float(max(rest_enc)), "rest_imu_incl_deg": float(max(rest_imu)),
                       "fk_scale": unit["scale"], "fk_rms_deg": unit["rms_deg"],
                       "fk_rms_if_deg": unit["rms_if_deg"], "fk_rms_if_rad": unit["rms_if_rad"],
                       "settled": settled, "ori": imu_ori}
    rows = []
    for name, e in per.items():
        targets = sorted(e["settled"])
        others = [o for o in per if o != name]
        ref = np.array([np.median([per[o]["settled"][g] for o in others], axis=0) for g in targets])
        ref_ori = np.array([np.median([per[o]["ori"][g] for o in others]) for g in targets])
        y = np.array([e["settled"][g] for g in targets])
        r = y - ref
        gain = float(ref.ravel() @ y.ravel() / (ref.ravel() @ ref.ravel()))
        per_gain = [float(ref[i] @ y[i] / (ref[i] @ ref[i])) for i in range(len(targets))]
        ori = np.array([e["ori"][g] for g in targets])
        rows.append({"source": name, "payload_kg": payload_of(name),
                     "rest_encoder_max_deg": e["rest_encoder_max_deg"],
                     "rest_imu_incl_deg": e["rest_imu_incl_deg"],
                     **{k: e[k] for k in ("fk_scale", "fk_rms_deg", "fk_rms_if_deg", "fk_rms_if_rad")},
                     "rmse_deg": float(np.sqrt(np.mean(r ** 2))),
                     "offset_rmse_deg": float(np.sqrt(np.mean((r - r.mean(axis=0)) ** 2))),
                     "offset_deg": " ".join(f"{v:+.1f}" for v in r.mean(axis=0)),
                     "gain": gain, "gain_rmse_deg": float(np.sqrt(np.mean((y - gain * ref) ** 2))),
                     "gain_lo": min(per_gain), "gain_hi": max(per_gain),
                     "ori_shift_deg": float(np.mean((ori - ref_ori + 180.0) % 360.0 - 180.0))})
    return pd.DataFrame(rows)


def import_table(data_dir: str | Path) -> pd.DataFrame:
    """The importer's report of every motor recording under ``data_dir``, one row per file group.

    Each file of data/humasoft (spring open loop, closed loop, the three necks' step
    tests) through :func:`neckid.datasets.humasoft.import_humasoft`
    (:func:`neckid.datasets.humasoft_sources.describe_sources`); files with the same
    kind, unit and counts share a row.
    """
    from neckid.datasets.humasoft import import_humasoft
    from neckid.datasets.humasoft_sources import describe_sources

    d = Path(data_dir)
    paths = (sorted((d / "spring-open-loop").glob("*.csv")) + sorted((d / "spring-closed-loop").glob("*.csv"))
             + sorted((d / "three-necks-step").glob("test_*.csv")))
    notes = import_humasoft(paths).manifest["sources"]
    rows = []
    for n, r in zip(notes, describe_sources(notes)):
        scale = n.get("deg_per_encoder_unit", 1.0)
        unit = ("deg (motor targets' gain ~1)" if scale == 1.0 else
                f"{scale:g} deg per unit (own FK column)")
        rows.append({"file": r["file"], "kind": r["kind"], "encoder unit": unit, "rows": r["rows"],
                     "kept": r["kept"], "dropped (settling)": r["dropped_settling"],
                     "dropped (out of range)": r["dropped_out_of_range"]})
    full = pd.DataFrame(rows)
    keys = ["kind", "encoder unit", "rows", "kept", "dropped (settling)", "dropped (out of range)"]
    out = []
    for k, g in full.groupby(keys, sort=False):
        names = list(g["file"])
        files = ", ".join(names) if len(names) <= 2 else f"{len(names)} files, {names[0]} .. {names[-1]}"
        out.append({"files": files, **dict(zip(keys, k))})
    total = {"files": f"all {len(full)}", "kind": "", "encoder unit": "",
             **{c: int(full[c].sum()) for c in keys[2:]}}
    return pd.DataFrame([*out, total])


def payload_of(name: str) -> float:
    """The payload (kg) a HumaSoft file name states (``_<N>gr``)."""
    from neckid.datasets.humasoft import payload_from_name

    return float(payload_from_name(name))


def _md_table(frame: pd.DataFrame, floatfmt: str = "{:.2f}") -> str:
    cols = list(frame.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in frame.iterrows():
        cells = [floatfmt.format(v) if isinstance(v, (float, np.floating)) else str(v) for v in r]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def pose_summary(df: pd.DataFrame) -> pd.DataFrame:
    """Per model: the pose columns of :func:`run_lopo` (deg), mean over folds and seeds per regime."""
    cols = {"pose_tilt_rmse_deg": "tilt vs IMU", "pose_tilt_shift_deg": "tilt shift",
            "pose_incl_rmse_deg": "incl. vs IMU"}
    out = []
    for name in dict.fromkeys(df["model"]):
        sub = df[df["model"] == name]
        row: dict[str, Any] = {"model": name}
        for regime, short in (("interpolation", "interp."), ("extrapolation", "extrap.")):
            r = sub[sub["regime"] == regime]
            for c, label in cols.items():
                row[f"{short} {label}"] = float(r[c].mean()) if len(r) else float("nan")
        out.append(row)
    return pd.DataFrame(out)


def _margin_text(v: dict[str, Any]) -> str:
    sd = v.get("margin_sd_deg", {})
    return ", ".join(f"{k} kg {m:+.2f}" + (f" ± {sd[k]:.2f}" if k in sd else "")
                     for k, m in v["margins_deg"].items())


def _verdict_text(v: dict[str, Any]) -> str:
    text = (f"Lowest interpolation mean: **{v['recommended']}**, "
            f"{v['interpolation_mean_deg']:.2f} deg on the inner payloads "
            f"({'meets' if v['meets_threshold'] else 'misses'} {v['threshold_deg']:g} deg"
            + ("" if v["meets_threshold"] else f" by {v['gap_deg']:.2f} deg") + "), "
            f"{v['extrapolation_mean_deg']:.2f} deg at 0 and 1 kg. Smallest margin over the thesis "
            "configs and the analytical models per interpolation fold (deg, positive: it wins; "
            "± its seed sd): " + _margin_text(v) + ".")
    own = v.get("neckid")
    if own and own["recommended"] != v["recommended"]:
        text += ("\n\n" f"Best of neckid's own candidates: **{own['recommended']}**, "
                 f"{own['interpolation_mean_deg']:.2f} deg on the inner payloads "
                 f"({'meets' if own['meets_threshold'] else 'misses'} {own['threshold_deg']:g} deg"
                 + ("" if own["meets_threshold"] else f" by {own['gap_deg']:.2f} deg") + "), "
                 f"{own['extrapolation_mean_deg']:.2f} deg at 0 and 1 kg; margins: "
                 + _margin_text(own) + ".")
    return text


def markdown(df: pd.DataFrame, consistency: pd.DataFrame | None = None, *,
             title: str = "Leave-one-payload-out, spring neck") -> str:
    """The LOPO table (mean +- sd over seeds), the verdict, the pose errors and the consistency report."""
    s = summarize(df)
    pays = sorted(df["held_out_kg"].unique())
    show = pd.DataFrame({"model": s["model"]})
    for p in pays:
        show[f"{p:g} kg"] = [f"{m:.2f} ± {sd:.2f}" for m, sd in zip(s[f"{p:g} kg"], s[f"{p:g} kg sd"])]
    show["interp. mean"] = [f"{m:.2f} ± {sd:.2f}" for m, sd in zip(s["interpolation mean"], s["interpolation sd"])]
    show["extrap. mean"] = [f"{m:.2f} ± {sd:.2f}" for m, sd in zip(s["extrapolation mean"], s["extrapolation sd"])]
    v = verdict(df)
    seeds = sorted(df["seed"].unique())
    text = [(f"{title}, motor-angle RMSE (deg), mean ± sd over seeds "
             f"{', '.join(map(str, seeds))}; columns: the held-out payload "
             f"(0 and 1 kg: extrapolation)."), "", _md_table(show), "",
            _verdict_text(v)]
    if "same_command_rmse_deg" in df.columns:
        ref = df.groupby("held_out_kg")["same_command_rmse_deg"].first()
        text += ["", "Same-command reference (not an IK: it knows the command): the training files' "
                 "mean motor angles at each test row's commanded pose (closed loop: the same IMU "
                 "target; open loop and step: the same motor targets), RMSE (deg): "
                 + ", ".join(f"{p:g} kg {v:.2f}" for p, v in ref.items()) + "."]
    if "pose_tilt_rmse_deg" in df.columns:
        floor = df.groupby("regime")["pose_tilt_floor_deg"].mean()
        text += ["", "Pose error the predicted motor angles cause (deg RMS, mean over folds and seeds), "
                 "through the calibrated forward model fitted on each fold's training rows: the "
                 "tilt vector (alpha cos beta, alpha sin beta) and the inclination against the IMU, "
                 "and the tilt shift against the forward model's pose of the measured encoders. "
                 "The forward model's own tilt error on the measured encoders (a perfect "
                 "prediction's) is "
                 + ", ".join(f"{floor[r]:.2f} deg ({r})" for r in ("interpolation", "extrapolation")
                             if r in floor.index)
                 + "; the calibrated model is that forward model's inverse, so its pose errors are "
                 "near zero by construction.", "", _md_table(pose_summary(df))]
    if consistency is not None:
        c = consistency.copy()
        c["flagged"] = c["flagged"].map({True: "FLAGGED", False: ""})
        text += ["", ("Per-source consistency: RMSE and bias (deg) of each file under a model fitted "
                      "to the other files (scope kind: of the same recording kind; all: every other "
                      "file); flagged above the limit, twice the median (per kind for scope kind)."), "",
                 _md_table(c)]
    return "\n".join(text) + "\n"


def plot(df: pd.DataFrame, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("rmse_deg", "motor-angle RMSE (deg)")]
    if "pose_tilt_rmse_deg" in df.columns:
        panels.append(("pose_tilt_rmse_deg", "pose (tilt vector) error vs IMU (deg)"))
    fig, axes = plt.subplots(1, len(panels), figsize=(8 * len(panels), 5), squeeze=False)
    for ax, (col, label) in zip(axes[0], panels):
        g = df.groupby(["model", "held_out_kg"])[col].agg(["mean", "std"]).reset_index()
        for name in dict.fromkeys(df["model"]):
            sub = g[g["model"] == name]
            ax.errorbar(sub["held_out_kg"], sub["mean"], yerr=sub["std"].fillna(0.0), marker="o",
                        capsize=3, label=name, linestyle="--" if name in (*THESIS, *ANALYTICAL) else "-")
        if col == "rmse_deg":
            ax.axhline(4.0, color="k", lw=0.8, ls=":")
        ax.set_yscale("log")
        ax.set_xlabel("held-out payload (kg)")
        ax.set_ylabel(label)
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


#: The closed-loop sessions left out of the README's table, training and scoring alike:
#: their motor angles need a 1.3 / 1.6 times larger gain than the other four files'
#: at the same IMU pose, which no zero, offset, orientation or unit explains
#: (:func:`closed_loop_evidence`; data/humasoft/README.md).
FLAGGED = ("frontier_test_000gr.csv", "frontier_test_200gr.csv")
FLAGGED_REASON = ("at the same IMU pose their motor angles are 1.3 and 1.6 times the other closed-loop "
                  "files' (a gain, 1.09 to 1.76 per orientation); their encoders start each run at "
                  "zero, their unit fits like the others' and a per-motor offset leaves 9 and 15 deg, "
                  "so no label-free correction exists")

#: ``neckid evaluate-real --preset readme``: the README's real-data section.
#: epochs None: each config's own (the thesis configs' 100 or 200 epochs).
README = {"seeds": (0, 1, 2), "epochs": None, "rows_per_pose": 20, "pooling": "per-kind",
          "candidates": (*CANDIDATES, "neckid-best-tilt", "neckid-best-payload")}


def readme_report(data_dir: str | Path, configs_dir: str | Path, *, seeds: Sequence[int] = README["seeds"],
                  epochs: int | None = README["epochs"], rows_per_pose: int | None = README["rows_per_pose"],
                  candidates: Sequence[str] = README["candidates"], progress: bool = True) -> dict[str, Any]:
    """Every table of the README's real-data section, at the given budget.

    ``lopo``: per kind, the :data:`FLAGGED` files left out of training and scoring;
    ``lopo_scored``: the same with those files scored (never trained on);
    ``consistency`` (scopes kind and all), ``evidence`` (:func:`closed_loop_evidence`)
    and ``imports`` (:func:`import_table`).
    """
    common = {"seeds": tuple(seeds), "candidates": tuple(candidates), "epochs": epochs,
              "rows_per_pose": rows_per_pose, "pooling": README["pooling"], "progress": progress}
    main = run_lopo(data_dir, configs_dir, exclude=FLAGGED, **common)
    # Scored: only the folds that test a flagged file differ (the same training rows
    # elsewhere, tests/report/test_realdata_readme.py): run those, reuse the rest.
    pay = load_spring_data(data_dir, rows_per_pose=1)[0].frame
    flagged_kg = sorted(set(pay.loc[pay["source"].isin(FLAGGED), "payload_kg"].round(6)))
    scored = run_lopo(data_dir, configs_dir, train_exclude=FLAGGED, held_out=flagged_kg, **common)
    rest = main[~np.isclose(main["held_out_kg"].to_numpy()[:, None], flagged_kg).any(axis=1)]
    scored = (pd.concat([scored, rest], ignore_index=True)
              .sort_values(["held_out_kg"], kind="stable").reset_index(drop=True))
    cons = pd.concat([source_consistency(data_dir, configs_dir, rows_per_pose=rows_per_pose, scope=scope,
                                         progress=progress) for scope in ("kind", "all")],
                     ignore_index=True)
    return {"lopo": main, "lopo_scored": scored, "consistency": cons,
            "evidence": closed_loop_evidence(data_dir), "imports": import_table(data_dir)}


def readme_markdown(parts: dict[str, Any]) -> str:
    """The README section's tables from :func:`readme_report`'s parts."""
    ev = parts["evidence"][["source", "payload_kg", "rest_encoder_max_deg", "rest_imu_incl_deg", "fk_scale",
                            "fk_rms_deg", "fk_rms_if_deg", "fk_rms_if_rad",
                            "rmse_deg", "offset_rmse_deg", "gain", "gain_lo", "gain_hi", "gain_rmse_deg",
                            "ori_shift_deg"]]
    kind = parts["consistency"]
    kind = kind[kind["scope"] == "kind"][["source", "kind", "payload_kg", "rmse_deg", "bias_deg", "flagged"]]
    flagged = ", ".join(FLAGGED)
    return "\n".join([
        "Import report (neckid dataset import-humasoft), every motor recording:", "",
        _md_table(parts["imports"]), "",
        ("Closed-loop sessions against the median of the other closed-loop files at the same "
         "commanded pose (settled motor angles, deg): rest rows, unit, and the best per-motor "
         "offset or common gain."), "", _md_table(ev, "{:.3f}"), "",
        ("Per-source consistency within each recording kind (each file under the calibrated "
         "model of the other files of its kind):"), "", _md_table(kind), "",
        markdown(parts["lopo"], title=f"Per kind, {flagged} left out (training and scoring)"),
        "", ("The same, the flagged files scored but never trained on (the folds that test "
         "no flagged file, 0.4 to 1 kg, are the same runs as above; all columns in "
         "lopo-scored.md):"), "", _md_table(_scored_short(parts["lopo_scored"], parts["lopo"])),
        "", _verdict_text(verdict(parts["lopo_scored"])),
    ])


def _scored_short(scored: pd.DataFrame, main: pd.DataFrame) -> pd.DataFrame:
    """The scored table's columns that differ from the main table's, and both means."""
    s = summarize(scored)
    same = summarize(main).set_index("model")
    cols = [c for c in s.columns if c.endswith(" kg") and not np.allclose(s[c].to_numpy(float),
                                                                          same.loc[s["model"], c].to_numpy(float))]
    show = pd.DataFrame({"model": s["model"]})
    for c in cols:
        show[c] = [f"{m:.2f} ± {sd:.2f}" for m, sd in zip(s[c], s[f"{c} sd"])]
    for regime, short in (("interpolation", "interp."), ("extrapolation", "extrap.")):
        show[f"{short} mean"] = [f"{m:.2f} ± {sd:.2f}" for m, sd in zip(s[f"{regime} mean"], s[f"{regime} sd"])]
    return show


def write_readme_report(out: str | Path, parts: dict[str, Any], info: dict[str, Any] | None = None
                        ) -> dict[str, Path]:
    """:func:`write_report` of the main table, and the other parts beside it (readme.md: all tables)."""
    import json

    out = Path(out)
    paths = write_report(out, parts["lopo"], parts["consistency"],
                         {**(info or {}), "excluded": list(FLAGGED), "excluded_reason": FLAGGED_REASON})
    extra = {"scored_csv": out / "lopo-scored.csv", "scored_md": out / "lopo-scored.md",
             "evidence": out / "evidence.csv", "imports": out / "imports.csv", "readme": out / "readme.md"}
    parts["lopo_scored"].to_csv(extra["scored_csv"], index=False)
    extra["scored_md"].write_text(markdown(parts["lopo_scored"], parts["consistency"]))
    parts["evidence"].to_csv(extra["evidence"], index=False)
    parts["imports"].to_csv(extra["imports"], index=False)
    extra["readme"].write_text(readme_markdown(parts))
    v = json.loads(paths["verdict"].read_text())
    v["with_flagged_scored"] = verdict(parts["lopo_scored"])
    paths["verdict"].write_text(json.dumps(v, indent=2) + "\n")
    return {**paths, **extra}
