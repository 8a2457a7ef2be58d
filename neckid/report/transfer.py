"""Sim-to-real transfer on the real spring data: pretrain on the twin, fine-tune on the recordings.

Thesis Section 5.3 trains the inverse networks on data of a model of the neck;
Chapter 3 builds that model. Here the model is the virtual neck
(:mod:`neckid.twin`), calibrated on the *training* recordings of a
leave-one-payload-out fold only (:func:`fold_twin`), so nothing of the held-out
payload reaches the twin:

1. calibrate: the held poses of every training file (open loop, closed loop,
   step: :func:`neckid.twin.calibrate.steady_states_from_frame` on the importer's
   frame, each kind in its own unit) refit the twin's bending and winch scales
   (:data:`neckid.twin.calibrate.FAST_FIT`), starting from
   configs/twin/spring.yaml's calibrated values;
2. generate: a pose grid spanning the recordings' inclinations
   (:data:`TWIN_INCLINATIONS_DEG`), commanded with the calibrated analytical IK
   of the same training rows (so the motor angles carry the recordings' own
   zero, :mod:`neckid.ik.calibrated`), settled by the twin at every payload of a
   schedule spanning 0..1 kg (:data:`TWIN_PAYLOADS_KG`); rows are the reached
   pose with IMU-like noise and the payload -> the commanded motor angles
   (the construction of :func:`neckid.datasets.twin_bulk.twin_grid_dataset`,
   which has one payload and the preset's config);
3. pretrain a payload-aware network on it (a configs/train config, default
   payload-mlp-tilt) and fine-tune it on the real training rows with a warm start
   (:func:`neckid.models.trainer.train`'s ``init_state``).

Candidates for :func:`neckid.report.realdata_lopo.fit_candidate`:
``transfer-<config>`` (pretrained and fine-tuned) and ``twin-only-<config>``
(pretrained, no real row seen). :func:`run_transfer_study` asks the question of
the small real training set: with the real files of one, two or all other
payloads, does pretraining on the twin help?

Measured with ``run_transfer_study(seeds=(0, 1, 2), epochs=100, rows_per_pose=20)``
(what ``neckid evaluate-real --out reports/transfer --models analytical-cc
--no-consistency --transfer --seeds 0 1 2 --epochs 100`` runs; 21 min on two
busy cores, of which 1 to 38 s per fold calibration): motor-angle RMSE (deg) on the held-out inner
payload (0.2..0.8 kg), mean over the four folds, ± sd over seeds 0, 1, 2;
payload-mlp-tilt; real training poses 22 / 43 / 160 on average.

=========  ==============  ==============  ==============
model      1 payload       2 payloads      all payloads
=========  ==============  ==============  ==============
real-only  15.22 ± 0.66    14.76 ± 1.86    12.42 ± 0.96
transfer   17.16 ± 0.91    13.96 ± 2.74    13.28 ± 0.80
twin-only  20.95 ± 0.18    18.61 ± 0.34    19.26 ± 0.12
=========  ==============  ==============  ==============

Pretraining on the twin does not help on these recordings: it costs 1.9 deg
with one payload, is within the seed spread with two (+0.8 ± 2.8 deg) and
costs 0.9 deg with all. The twin alone is 19 to 21 deg off. The twin reproduces
the inclination of the open-loop and step files to 1 to 5 deg but not the
motor angles the closed-loop sessions hold at a pose (their own zero,
data/humasoft/README.md), which are most of the inner payloads' test rows: the
twin calibrated on every file under-predicts the 0.4 to 0.8 kg closed-loop
inclinations by 7 to 9 deg (mean residual).
"""

from __future__ import annotations

import hashlib
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from neckid.errors import ConfigError, InputError

__all__ = [
    "MAX_REACHED_DEG",
    "PREFIXES",
    "STUDY_MODELS",
    "TWIN_INCLINATIONS_DEG",
    "TWIN_ORIENTATIONS_DEG",
    "TWIN_PAYLOADS_KG",
    "calibrate_on",
    "fit_transfer_candidate",
    "fold_twin",
    "plot_transfer",
    "pretrain",
    "run_transfer_study",
    "split_name",
    "training_payloads",
    "transfer_markdown",
    "transfer_paths",
    "twin_fold_dataset",
    "write_transfer",
]

#: Candidate name prefixes: pretrain + fine-tune, and pretrain only.
PREFIXES = ("transfer-", "twin-only-")
#: The payload schedule of the twin's dataset, kg (the recordings' 0..1 kg).
TWIN_PAYLOADS_KG = (0.0, 0.2, 0.4, 0.6, 0.8, 1.0)
#: Commanded inclinations of the twin's grid, deg: the recordings hold 15 to 25 deg
#: targets and reach 12 to 25 deg on the IMU (data/humasoft/README.md).
TWIN_INCLINATIONS_DEG = (8.0, 12.0, 16.0, 20.0, 24.0, 28.0)
#: Commanded orientations of the twin's grid, deg (every 20 deg).
TWIN_ORIENTATIONS_DEG = tuple(float(a) for a in np.arange(0.0, 360.0, 20.0))
#: Settled poses above this inclination (deg) are left out of the twin's data.
MAX_REACHED_DEG = 40.0
#: The study's models, in table order.
STUDY_MODELS = ("real-only", "transfer", "twin-only")

_MOTORS = ["theta1_rad", "theta2_rad", "theta3_rad"]
# Per-process caches: a fold's twin (calibration and settled grid) does not depend
# on the seed, and "transfer-" and "twin-only-" of one seed share the pretraining.
_TWIN_CACHE: dict[str, dict[str, Any]] = {}
_PRETRAIN_CACHE: dict[tuple, Any] = {}


def split_name(name: str) -> tuple[str, str]:
    """``"transfer-payload-mlp-tilt"`` -> ``("transfer", "payload-mlp-tilt")``."""
    for p in PREFIXES:
        if name.startswith(p) and len(name) > len(p):
            return p[:-1], name[len(p):]
    raise InputError(f"candidate {name!r}: not a transfer candidate (transfer-<config> or "
                     "twin-only-<config>)")


def _fold_key(frame: pd.DataFrame, geometry) -> str:
    # The training rows, not their train/val split (which changes with the seed).
    cols = ["pose_id", "payload_kg", *_MOTORS, "inclination_deg", "orientation_deg"]
    h = hashlib.sha256(geometry.name.encode())
    h.update(",".join(map(str, frame["source"])).encode())
    h.update(np.ascontiguousarray(frame[cols].to_numpy(float)).tobytes())
    return h.hexdigest()


def calibrate_on(frame: pd.DataFrame, geometry, *, poses_per_file: int = 6,
                 max_nfev: int = 5) -> dict[str, Any]:
    """The twin calibrated on the recordings in ``frame`` (importer rows, any kinds).

    Starts from configs/twin/<neck>.yaml's calibrated values and refits
    :data:`~neckid.twin.calibrate.FAST_FIT` on at most ``poses_per_file`` held
    poses per file. One payload cannot tell the bending stiffness (what the
    payload bends) from the winch scale (what the motors bend): then only the
    winch is refitted. The bounds keep a fit of a few poses near the full
    calibration's values (bending within a factor 2, winch 0.8 to 1.25).

    Returns ``calibration``, ``steady`` (the poses fitted), ``report`` (residual
    per payload and per file) and ``calibrate_s``.
    """
    from neckid.twin.calibrate import FAST_FIT, fit_twin, residual_report, steady_states_from_frame
    from neckid.twin.config import load_twin_config

    t0 = time.perf_counter()
    steady = steady_states_from_frame(frame, poses_per_file=poses_per_file)
    base = load_twin_config(geometry.name)
    one_payload = np.unique(np.round(steady.payload_kg, 6)).size < 2
    b0 = base.rod.bending_scale
    cal = fit_twin(geometry, steady, base, fit=("winch_radius_scale",) if one_payload else FAST_FIT,
                   bounds={"bending_scale": (b0 / 2.0, b0 * 2.0), "winch_radius_scale": (0.8, 1.25)},
                   max_nfev=max_nfev)
    return {"calibration": cal, "steady": steady, "report": residual_report(cal, steady),
            "calibrate_s": time.perf_counter() - t0}


def fold_twin(train_frame: pd.DataFrame, geometry, *, poses_per_file: int = 6,
              max_nfev: int = 5, payloads_kg: Sequence[float] = TWIN_PAYLOADS_KG,
              inclinations_deg: Sequence[float] = TWIN_INCLINATIONS_DEG,
              orientations_deg: Sequence[float] = TWIN_ORIENTATIONS_DEG) -> dict[str, Any]:
    """The twin of one fold: calibrated on ``train_frame``'s recordings, settled over a grid.

    Returns :func:`calibrate_on`'s dict plus ``grid`` (a frame: commanded pose
    and motor angles, payload, reached pose, one row per converged settle at most
    :data:`MAX_REACHED_DEG`), ``commander`` (the calibrated analytical IK's
    parameters) and ``generate_s`` (seconds). Cached per training rows and options.
    """
    from neckid.ik.calibrated import CalibratedAnalyticalIK
    from neckid.twin import VirtualNeck

    key = "|".join([_fold_key(train_frame, geometry), str(poses_per_file), str(max_nfev),
                    repr(tuple(payloads_kg)), repr(tuple(inclinations_deg)),
                    repr(tuple(orientations_deg))])
    if key in _TWIN_CACHE:
        return _TWIN_CACHE[key]
    calibrated = calibrate_on(train_frame, geometry, poses_per_file=poses_per_file, max_nfev=max_nfev)
    cal = calibrated["calibration"]
    t1 = time.perf_counter()
    # The commands in the recordings' own motor zero: the CC model calibrated on
    # the same training rows (its common-mode offset is the group's zero).
    commander = CalibratedAnalyticalIK.fit(
        geometry, train_frame["inclination_deg"].to_numpy(), train_frame["orientation_deg"].to_numpy(),
        train_frame[_MOTORS].to_numpy())
    inc = np.repeat(np.asarray(inclinations_deg, float), len(orientations_deg))
    ori = np.tile(np.asarray(orientations_deg, float), len(inclinations_deg))
    theta = np.asarray(commander.motor_angles(inc, ori), float)
    neck = VirtualNeck(geometry, cal.config, seed=0)
    parts, ws = [], None
    for p in payloads_kg:
        # Same commands, the next payload: the last payload's shape is a close start.
        res = neck.settle(theta, float(p), check_tension=False, warm_start=ws)
        ws = res
        # A neck fallen over far past the recordings' range is not a training pose.
        ok = (res.converged & np.isfinite(res.orientation_rad)
              & (np.degrees(res.inclination_rad) <= MAX_REACHED_DEG))
        parts.append(pd.DataFrame({
            "cmd_inclination_deg": inc[ok], "cmd_orientation_deg": ori[ok], "payload_kg": float(p),
            **{f"cmd_{c}": theta[ok, k] for k, c in enumerate(_MOTORS)},
            "reached_inclination_deg": np.degrees(res.inclination_rad[ok]),
            "reached_orientation_deg": np.degrees(res.orientation_rad[ok])}))
    grid = pd.concat(parts, ignore_index=True)
    if grid.empty:
        raise InputError("transfer: the twin settled none of the grid's commands")
    out = {**calibrated, "key": key, "grid": grid, "commander": commander.params.to_dict(),
           "generate_s": time.perf_counter() - t1}
    if len(_TWIN_CACHE) >= 4:
        _TWIN_CACHE.pop(next(iter(_TWIN_CACHE)))
    _TWIN_CACHE[key] = out
    return out


def twin_fold_dataset(twin: dict[str, Any], geometry, *, seed: int, samples_per_pose: int = 2,
                      noise_inclination_deg: float = 0.2, noise_orientation_deg: float = 0.3,
                      train_fraction: float = 0.8):
    """The fold's twin data as a :class:`~neckid.datasets.Dataset` (seeded noise and split).

    ``samples_per_pose`` noisy readings (deg) of each settled pose; the motor
    angles are the commanded ones (measured = commanded: the statics has no
    drive error). Split grouped by (pose, payload).
    """
    from neckid.datasets.schema import Dataset, grouped_split

    g = twin["grid"]
    rng = np.random.default_rng([int(seed), 17])
    idx = np.repeat(np.arange(len(g)), samples_per_pose)
    n = idx.size
    rows = g.iloc[idx].reset_index(drop=True)
    frame = pd.DataFrame({
        "pose_id": idx.astype(np.int64), "t_s": np.arange(n) * 0.02,
        "inclination_deg": np.abs(rows["reached_inclination_deg"].to_numpy()
                                  + rng.normal(0.0, noise_inclination_deg, n)),
        "orientation_deg": np.mod(rows["reached_orientation_deg"].to_numpy()
                                  + rng.normal(0.0, noise_orientation_deg, n), 360.0),
        "payload_kg": rows["payload_kg"].to_numpy(),
        **{c: rows[f"cmd_{c}"].to_numpy() for c in _MOTORS},
        "cmd_inclination_deg": rows["cmd_inclination_deg"].to_numpy(),
        "cmd_orientation_deg": rows["cmd_orientation_deg"].to_numpy(),
        **{f"cmd_{c}": rows[f"cmd_{c}"].to_numpy() for c in _MOTORS},
        "split": "train", "source": "twin",
    })
    frame["split"] = grouped_split(frame["pose_id"].to_numpy(), train_fraction, int(seed))
    return Dataset(frame, {"neck": geometry.name, "kind": "twin", "generator": "neckid.report.transfer",
                           "seed": int(seed), "samples_per_pose": samples_per_pose,
                           "twin_params": twin["calibration"].params})


def _train_config(config: str, configs_dir: str | Path, seed: int, epochs: int | None):
    from neckid.configio import load_yaml
    from neckid.models.config_train import train_config_from_dict

    path = Path(configs_dir) / f"{config}.yaml"
    if not path.is_file():
        raise InputError(f"transfer: no train config {path}")
    data = dict(load_yaml(path))
    trainer = dict(data.get("trainer") or {})
    trainer["seed"] = int(seed)
    if epochs is not None:
        trainer["epochs"] = int(epochs)
    data["trainer"] = trainer
    cfg = train_config_from_dict(data)
    if cfg.model.kind != "mlp" or not cfg.model.payload_input or cfg.backend != "torch":
        raise ConfigError(f"{path}: transfer needs a payload-aware torch MLP (model.kind mlp, "
                          "payload_kg among model.inputs, backend torch)")
    return cfg


def pretrain(twin: dict[str, Any], geometry, *, config: str, configs_dir: str | Path, seed: int,
             epochs: int | None = None):
    """The network of ``config`` trained on the fold's twin data (a TrainResult; cached)."""
    from neckid.models.trainer import train

    key = (twin["key"], config, str(configs_dir), int(seed), epochs)
    if key in _PRETRAIN_CACHE:
        return _PRETRAIN_CACHE[key]
    cfg = _train_config(config, configs_dir, seed, epochs)
    res = train(cfg, twin_fold_dataset(twin, geometry, seed=seed), progress=False)
    _PRETRAIN_CACHE.clear()
    _PRETRAIN_CACHE[key] = res
    return res


def _as_ik(res, geometry):
    import tempfile

    from neckid.ik import load_model
    from neckid.models.folder import export_model

    with tempfile.TemporaryDirectory() as tmp:
        export_model(res, Path(tmp) / "m", geometry)
        return load_model(Path(tmp) / "m", geometry=geometry)


def fit_transfer_candidate(name: str, train_ds, geometry, *, seed: int, configs_dir: str | Path,
                           epochs: int | None = None, twin_options: dict[str, Any] | None = None):
    """A ``transfer-<config>`` or ``twin-only-<config>`` IK for a fold's training rows.

    The twin is calibrated on ``train_ds``'s rows (train and val: every row of
    the fold's training payloads, nothing of the held-out one); the network
    pretrains on the twin's data and, for ``transfer-``, fine-tunes on the
    ``train`` split (val early-stops it if the config asks). ``epochs`` caps both;
    ``twin_options``: keyword arguments of :func:`fold_twin` (grid, calibration budget).
    """
    from neckid.models.trainer import train

    kind, config = split_name(name)
    twin = fold_twin(train_ds.frame, geometry, **(twin_options or {}))
    pre = pretrain(twin, geometry, config=config, configs_dir=configs_dir, seed=seed, epochs=epochs)
    if kind == "twin-only":
        return _as_ik(pre, geometry)
    cfg = _train_config(config, configs_dir, seed, epochs)
    return _as_ik(train(cfg, train_ds, progress=False, init_state=pre), geometry)


def training_payloads(levels: Sequence[float], held_out_kg: float) -> dict[str, tuple[float, ...]]:
    """The training payloads of the study for a held-out payload.

    ``"1"``: the nearest other payload (a tie goes to the lighter: for 0.2 kg held
    out that is 0 kg, whose files include the 70-pose open loop); ``"2"``: the two
    nearest (the neighbours either side of an inner payload); ``"all"``: every other.
    """
    others = sorted(float(p) for p in levels if abs(p - held_out_kg) > 1e-9)
    if not others:
        raise InputError(f"held-out payload {held_out_kg:g} kg: no other payload to train on")
    near = sorted(others, key=lambda p: (round(abs(p - held_out_kg), 6), p))
    return {"1": tuple(near[:1]), "2": tuple(sorted(near[:2])), "all": tuple(others)}


def run_transfer_study(data_dir: str | Path, configs_dir: str | Path, *,
                       seeds: Sequence[int] = (0, 1, 2), epochs: int | None = None,
                       rows_per_pose: int | None = 20, progress: bool = True,
                       config: str = "payload-mlp-tilt",
                       held_out_kg: Sequence[float] | None = None,
                       n_train: Sequence[str] = ("1", "2", "all"),
                       twin_options: dict[str, Any] | None = None,
                       calibrate_all: bool = True) -> pd.DataFrame:
    """Real-only vs transfer vs twin-only with one, two and all training payloads.

    For each held-out inner payload (default 0.2..0.8 kg: interpolation) and each
    training set of :func:`training_payloads`: ``real-only`` trains ``config`` on
    the real training rows from scratch; ``transfer`` pretrains it on the fold's
    twin (calibrated on those rows only) and fine-tunes it on them; ``twin-only``
    is the pretrained network. The split of the training rows is grouped by pose
    (:func:`neckid.report.realdata_lopo.fold_dataset`).

    Returns the long table, one row per (model, n_train_payloads, held_out_kg,
    seed): ``rmse_deg`` (motor angles on the held-out payload's rows), ``n_train``
    (training rows), ``n_train_poses``, ``train_payloads_kg``, ``n_test``,
    ``calib_rms_deg`` (the fold twin's residual on its own training poses),
    ``train_time_s``. ``df.attrs["calibration"]`` holds the residual report of
    every fold twin (per payload and per file); with ``calibrate_all``,
    ``df.attrs["calibration_all"]`` that of the twin calibrated on every payload's
    files (no payload held out). ``twin_options``: keyword arguments of
    :func:`fold_twin` (a small grid and budget for tests).
    """
    from tqdm import tqdm

    from neckid.ik.metrics import evaluate_ik
    from neckid.report.realdata_lopo import Fold, fit_candidate, fold_dataset, load_spring_data

    ds, geometry = load_spring_data(data_dir, rows_per_pose=rows_per_pose)
    pay = np.round(ds.frame["payload_kg"].to_numpy(float), 6)
    levels = np.unique(pay)
    if held_out_kg is None:
        held = [float(p) for p in levels[1:-1]]
    else:
        held = [float(p) for p in held_out_kg]
        bad = [p for p in held if not np.any(np.isclose(levels, p))]
        if bad:
            raise InputError(f"held-out payload {bad[0]:g} kg: the recordings have "
                             f"{', '.join(f'{p:g}' for p in levels)} kg")
    for k in n_train:
        if k not in ("1", "2", "all"):
            raise InputError(f"n_train {k!r}: 1, 2 or all")
    opts = dict(twin_options or {})
    jobs = [(p, k, s) for p in held for k in n_train for s in seeds]
    rows: list[dict[str, Any]] = []
    reports = []
    seen = set()
    for p, k, seed in tqdm(jobs, desc="transfer", disable=not progress):
        train_pay = training_payloads(levels, p)[k]
        tr_idx = np.flatnonzero(np.isin(pay, np.round(train_pay, 6)))
        te_idx = np.flatnonzero(np.isclose(pay, p))
        fold = Fold(p, "interpolation" if levels.min() < p < levels.max() else "extrapolation",
                    tr_idx, te_idx)
        train_ds = fold_dataset(ds, fold, seed)
        twin = fold_twin(train_ds.frame, geometry, **opts)
        if (p, k) not in seen:
            seen.add((p, k))
            rep = twin["report"].copy()
            rep.insert(0, "n_train_payloads", k)
            rep.insert(0, "held_out_kg", p)
            rep["fit_params"] = ", ".join(f"{n} {v:.4g}" for n, v in twin["calibration"].params.items())
            rep["calibrate_s"] = twin["calibrate_s"]
            reports.append(rep)
        test = ds.frame.iloc[te_idx]
        base = {"held_out_kg": p, "n_train_payloads": k,
                "train_payloads_kg": " ".join(f"{q:g}" for q in train_pay), "seed": seed,
                "n_train": len(train_ds.frame), "n_train_poses": int(train_ds.frame.groupby(
                    ["source", "pose_id"]).ngroups), "n_test": len(test),
                "calib_rms_deg": twin["calibration"].rms_deg, "config": config}
        for model in STUDY_MODELS:
            t0 = time.perf_counter()
            if model == "real-only":
                ik = fit_candidate(config, train_ds, geometry, seed=seed, configs_dir=configs_dir,
                                   epochs=epochs)
            else:
                ik = fit_transfer_candidate(f"{model}-{config}", train_ds, geometry, seed=seed,
                                            configs_dir=configs_dir, epochs=epochs,
                                            twin_options=opts)
            dt = time.perf_counter() - t0
            m = evaluate_ik(ik, test)
            rows.append({"model": model, **base, "rmse_deg": m["rmse_deg"], "train_time_s": dt})
    df = pd.DataFrame(rows)
    df.attrs["calibration"] = pd.concat(reports, ignore_index=True) if reports else pd.DataFrame()
    if calibrate_all:
        keep = {k: opts[k] for k in ("poses_per_file", "max_nfev") if k in opts}
        full = calibrate_on(ds.frame, geometry, **keep)
        rep = full["report"].copy()
        rep["fit_params"] = ", ".join(f"{n} {v:.4g}" for n, v in full["calibration"].params.items())
        rep["initial_rms_deg"] = full["calibration"].initial_rms_deg
        rep["calibrate_s"] = full["calibrate_s"]
        df.attrs["calibration_all"] = rep
    return df


def _order(df: pd.DataFrame) -> list[str]:
    return [k for k in ("1", "2", "all") if k in set(df["n_train_payloads"])]


def transfer_markdown(df: pd.DataFrame) -> str:
    """The study's table: RMSE (deg) mean ± sd over seeds per model and number of payloads."""
    from neckid.report.realdata_lopo import _md_table

    order = _order(df)
    seeds = sorted(df["seed"].unique())
    held = sorted(df["held_out_kg"].unique())
    per = df.groupby(["model", "n_train_payloads", "held_out_kg"])["rmse_deg"].mean()
    # The mean over held-out payloads, per seed; then mean and sd over seeds.
    over = df.groupby(["model", "n_train_payloads", "seed"])["rmse_deg"].mean()
    lines = []
    for model in [m for m in STUDY_MODELS if m in set(df["model"])]:
        row: dict[str, Any] = {"model": model}
        for k in order:
            v = over.loc[(model, k)]
            row[f"{k} payload(s)"] = (f"{v.mean():.2f} ± {v.std(ddof=1):.2f}" if len(v) > 1
                                      else f"{v.mean():.2f}")
        lines.append(row)
    detail = []
    for model in [m for m in STUDY_MODELS if m in set(df["model"])]:
        for k in order:
            r: dict[str, Any] = {"model": model, "payloads": k}
            for p in held:
                r[f"{p:g} kg"] = float(per.get((model, k, p), float("nan")))
            detail.append(r)
    gain = []
    for k in order:
        a, b = over.loc[("real-only", k)], over.loc[("transfer", k)]
        d = (a - b).to_numpy()
        gain.append(f"{k}: {d.mean():+.2f} deg" + (f" (sd {d.std(ddof=1):.2f})" if len(d) > 1 else ""))
    sizes = df.groupby("n_train_payloads")["n_train_poses"].mean()
    head = (f"Sim-to-real transfer, spring neck ({df['config'].iloc[0]}): motor-angle RMSE (deg) "
            f"on the held-out payload ({', '.join(f'{p:g}' for p in held)} kg), mean over those "
            f"folds, ± sd over seeds {', '.join(map(str, seeds))}. Columns: the real training "
            "files of the nearest one, the two nearest or all other payloads "
            f"(mean real training poses: {', '.join(f'{k}: {sizes[k]:.0f}' for k in order)}). "
            "transfer = pretrained on the fold's twin (calibrated on the training files only) "
            "and fine-tuned; twin-only = pretrained only.")
    gains = ("Gain of pretraining (real-only minus transfer, positive: the twin helps): "
             + "; ".join(gain) + ".")
    text = [head, "", _md_table(pd.DataFrame(lines)), "", gains, "",
            "Per held-out payload (seed means):", "", _md_table(pd.DataFrame(detail))]
    full = df.attrs.get("calibration_all")
    if isinstance(full, pd.DataFrame) and not full.empty:
        c = full[["scope", "payload_kg", "file", "poses", "rms_deg", "mean_deg", "max_abs_deg"]]
        pp = full[full["scope"] == "payload"]
        rms = float(np.sqrt((pp["rms_deg"] ** 2 * pp["poses"]).sum() / pp["poses"].sum()))
        intro = ("The twin calibrated on every payload's files (open loop, closed loop, step; "
                 f"fitted {full['fit_params'].iloc[0]}; all poses {rms:.2f} deg RMS, "
                 f"{full['initial_rms_deg'].iloc[0]:.2f} deg at configs/twin/spring.yaml's values, "
                 f"{full['calibrate_s'].iloc[0]:.0f} s): inclination residual (deg) per payload "
                 "and per file (mean: twin minus IMU).")
        text += ["", intro, "", _md_table(c)]
    cal = df.attrs.get("calibration")
    if isinstance(cal, pd.DataFrame) and not cal.empty:
        c = cal[cal["scope"] == "payload"][["held_out_kg", "n_train_payloads", "payload_kg",
                                            "poses", "rms_deg", "mean_deg", "max_abs_deg"]]
        text += ["", ("Fold twins: inclination residual (deg) per training payload of the twin "
                 "calibrated on that fold's files (mean: twin minus IMU)."), "", _md_table(c)]
    return "\n".join(text) + "\n"


def plot_transfer(df: pd.DataFrame, path: str | Path) -> Path:
    """Error against the number of training payloads, one line per model (PNG, Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    order = _order(df)
    over = df.groupby(["model", "n_train_payloads", "seed"])["rmse_deg"].mean()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    x = np.arange(len(order))
    for j, model in enumerate(m for m in STUDY_MODELS if m in set(df["model"])):
        mean = [over.loc[(model, k)].mean() for k in order]
        sd = [over.loc[(model, k)].std(ddof=1) if len(over.loc[(model, k)]) > 1 else 0.0
              for k in order]
        ax.errorbar(x + (j - 1) * 0.05, mean, yerr=sd, marker="o", capsize=3, label=model)
    ax.set_xticks(x, [f"{k}" for k in order])
    ax.set_xlabel("real training payloads (nearest one, two nearest, all others)")
    ax.set_ylabel("motor-angle RMSE on the held-out payload (deg)")
    ax.set_title("sim-to-real transfer, spring neck (mean ± sd over seeds)")
    ax.legend()
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def transfer_paths(out: str | Path) -> dict[str, Path]:
    """The files :func:`write_transfer` writes into ``out``."""
    out = Path(out)
    return {"transfer_csv": out / "transfer.csv", "transfer_md": out / "transfer.md",
            "transfer_png": out / "transfer.png",
            "transfer_calibration": out / "transfer_calibration.csv"}


def write_transfer(out: str | Path, df: pd.DataFrame) -> dict[str, Path]:
    """transfer.csv (the long table), transfer.md, transfer.png and transfer_calibration.csv
    (every fold twin's residual report, and the all-files twin's with held_out_kg NaN)."""
    paths = transfer_paths(out)
    Path(out).mkdir(parents=True, exist_ok=True)
    df.to_csv(paths["transfer_csv"], index=False)
    paths["transfer_md"].write_text(transfer_markdown(df))
    plot_transfer(df, paths["transfer_png"])
    cal = [df.attrs.get("calibration"), df.attrs.get("calibration_all")]
    cal = [c for c in cal if isinstance(c, pd.DataFrame) and not c.empty]
    (pd.concat(cal, ignore_index=True) if cal else pd.DataFrame()).to_csv(
        paths["transfer_calibration"], index=False)
    return paths
