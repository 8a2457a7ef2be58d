"""Training speed: the Table 5.3 grid, the family study, LearnedIK inference.

(a) The thesis's Table 5.3 grid (40 configs: 5 architectures x sgd/adam x 2 alphas x
    2 schedules, logistic) with 5-fold KFold on a 28,800-sample dataset (the CC
    model on the 8-level thesis grid, with noise): neckid's batched fast path
    (``engine: fast-mlp``, float32, refit) against scikit-learn
    ``GridSearchCV(MLPRegressor, n_jobs=-1)`` (refit) on the same data, folds and
    cores; wall time and best CV score (R^2) of each.
(b) The 18-run family study (configs/grid/thesis-families.yaml) at 100 epochs:
    total wall time (no baseline: the thesis gives none).
(c) LearnedIK inference of a (50,50,50) logistic net: single-pose latency and batch
    throughput (float64, and float32 like the torch baseline) against scikit-learn
    ``predict`` and torch eager (float32), all in the same process.

examples:
  neckid bench train --quick
  neckid bench train --part grid --quick --json
  neckid bench train                      # the full run (about 20 minutes on 2 cores)
"""

from __future__ import annotations

import math
import time
import warnings
from typing import Any

import numpy as np

__all__ = ["DESCRIPTION", "add_arguments", "run"]

DESCRIPTION = __doc__.split("\n\n", 1)[0] + "\n\n" + __doc__.split("\n\n", 1)[1]

TABLE_5_3 = {
    "hidden_layer_sizes": [(5, 5), (10, 10), (100,), (50, 50, 50), (50, 100, 50)],
    "activation": ["logistic"],
    "solver": ["sgd", "adam"],
    "alpha": [0.0001, 0.05],
    "learning_rate": ["constant", "adaptive"],
}


def add_arguments(parser) -> None:
    from neckid.cli.common import int_arg

    parser.add_argument("--quick", action="store_true",
                        help="small data, small grid, few epochs (a smoke run of every part)")
    parser.add_argument("--part", choices=("all", "grid", "family", "inference"), default="all")
    parser.add_argument("--n-jobs", type=int_arg("--n-jobs", -1, exclude=(0,)), default=-1,
                        help="cores for both sides (-1: all)")
    parser.add_argument("--skip-sklearn", action="store_true",
                        help="grid: skip the scikit-learn baseline (about 15 minutes on 2 cores)")
    parser.add_argument("--dtype", choices=("float32", "float64"), default="float32",
                        help="grid: precision of the fast path (float64 costs about twice as "
                             "much; the per-config score difference is printed either way)")


def _dataset(quick: bool):
    from neckid.datasets.generator import generate_dataset
    from neckid.ik import ConstantCurvatureIK
    from neckid.necks import get_neck

    ik = ConstantCurvatureIK(get_neck("thesis-soft"))
    if quick:
        return generate_dataset(ik, "thesis-grid-8", samples_per_pose=5, noise_pose_deg=0.3,
                                noise_motor_rad=0.005, seed=0)
    return generate_dataset(ik, "thesis-grid-8", noise_pose_deg=0.3, noise_motor_rad=0.005, seed=0)


def _grid(args, ds) -> dict[str, Any]:
    from neckid.search.grid import grid_config_from_dict, run_grid

    grid = dict(TABLE_5_3)
    max_iter = 200
    if args.quick:
        grid["hidden_layer_sizes"] = [(5, 5), (50, 50, 50)]
        max_iter = 20
    cfg = grid_config_from_dict({
        "name": "bench-table-5-3", "engine": "fast-mlp",
        "estimator": {"random_state": 0, "max_iter": max_iter},
        "grid": {k: [list(v) if isinstance(v, tuple) else v for v in vals] for k, vals in grid.items()},
        "cv": {"strategy": "kfold", "n_splits": 5}, "rows": "all", "scoring": "r2", "refit": True,
        "dtype": args.dtype, "runner": {"backend": "local", "n_jobs": args.n_jobs}})
    X = ds.frame[["inclination_deg", "orientation_deg"]].to_numpy()
    Y = ds.frame[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()
    t0 = time.perf_counter()
    res = run_grid(cfg, ds, progress=False, keep_curves=False)
    fast_s = time.perf_counter() - t0
    out: dict[str, Any] = {"n_samples": int(len(X)), "n_configs": int(len(res.table)), "n_folds": 5,
                           "dtype": args.dtype,
                           "max_iter": max_iter, "fast_wall_s": fast_s, "fast_best_score": res.best_score,
                           "fast_best": res.table.loc[res.best_index, "label"]}
    if not args.skip_sklearn:
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.model_selection import GridSearchCV
        from sklearn.neural_network import MLPRegressor

        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            gs = GridSearchCV(MLPRegressor(random_state=0, max_iter=max_iter), grid, cv=5,
                              n_jobs=args.n_jobs, refit=True)
            import os

            os.environ["PYTHONWARNINGS"] = "ignore"  # loky workers inherit it
            gs.fit(X, Y)
        sk_s = time.perf_counter() - t0
        out.update(sklearn_wall_s=sk_s, sklearn_best_score=float(gs.best_score_),
                   sklearn_best=str(gs.best_params_), speedup=sk_s / fast_s,
                   max_abs_score_diff=float(np.max(np.abs(
                       np.asarray(gs.cv_results_["mean_test_score"]) - res.table["mean_test_score"].to_numpy()))))
    return out


def _family(args, ds) -> dict[str, Any]:
    from neckid.search.grid import load_grid_config, run_grid
    from neckid.necks.presets import configs_dir

    from dataclasses import replace

    cfg = load_grid_config(configs_dir() / "grid" / "thesis-families.yaml")
    if args.quick:
        cfg = replace(cfg, grid=({"model.family": ("symmetric", "constant", "alternating"),
                                  "model.depth": (10,), "model.activation": ("tanh", "elu"),
                                  "trainer.epochs": (3,)},))
    cfg = replace(cfg, runner=replace(cfg.runner, n_jobs=args.n_jobs))
    t0 = time.perf_counter()
    res = run_grid(cfg, ds, progress=False, keep_curves=False)
    wall = time.perf_counter() - t0
    best = res.table.loc[res.best_index]
    return {"n_runs": int(len(res.table)), "wall_s": wall, "best": best["label"],
            "best_val_rmse_deg": float(best["mean_rmse_deg"])}


def _timeit(fn, n: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def _inference(args) -> dict[str, Any]:
    import tempfile
    from pathlib import Path

    import torch
    from sklearn.neural_network import MLPRegressor

    from neckid.datasets.generator import generate_dataset
    from neckid.ik import ConstantCurvatureIK
    from neckid.ik.learned import LearnedIK
    from neckid.models.config_train import train_config_from_dict
    from neckid.models.folder import export_model
    from neckid.models.trainer import train
    from neckid.necks import get_neck

    geometry = get_neck("thesis-soft")
    ds = generate_dataset(ConstantCurvatureIK(geometry), "thesis-grid", samples_per_pose=2, seed=0)
    cfg = train_config_from_dict({"name": "bench-inference", "model": {
        "hidden": [50, 50, 50], "activation": "logistic"}, "trainer": {"epochs": 2, "seed": 0}})
    res = train(cfg, ds, progress=False)
    n_batch = 100_000 if args.quick else 1_000_000
    rng = np.random.default_rng(0)
    inc = rng.uniform(0, 40, n_batch)
    ori = rng.uniform(0, 360, n_batch)
    with tempfile.TemporaryDirectory() as tmp:
        export_model(res, Path(tmp) / "m", geometry)
        ik = LearnedIK.load(Path(tmp) / "m", geometry=geometry)
        ik32 = LearnedIK.load(Path(tmp) / "m", geometry=geometry, batch_dtype="float32")
    X = np.stack([inc, ori], axis=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sk = MLPRegressor(hidden_layer_sizes=(50, 50, 50), activation="logistic", max_iter=1,
                          random_state=0).fit(X[:1000], rng.normal(size=(1000, 3)))
    net = torch.nn.Sequential(torch.nn.Linear(2, 50), torch.nn.Sigmoid(), torch.nn.Linear(50, 50),
                              torch.nn.Sigmoid(), torch.nn.Linear(50, 50), torch.nn.Sigmoid(),
                              torch.nn.Linear(50, 3)).eval()
    reps = 2000 if args.quick else 20000
    x1 = X[:1]
    t1 = torch.tensor(x1, dtype=torch.float32)
    tb = torch.tensor(X, dtype=torch.float32)
    single = {
        "learned_ik_s": _timeit(lambda: ik.motor_angles(20.0, 90.0), reps),
        "sklearn_predict_s": _timeit(lambda: sk.predict(x1), max(reps // 10, 100)),
    }
    with torch.inference_mode():
        single["torch_eager_s"] = _timeit(lambda: net(t1), max(reps // 4, 100))
        batch = {
            "learned_ik_s": _timeit(lambda: ik.motor_angles(inc, ori), 3),
            "learned_ik_float32_s": _timeit(lambda: ik32.motor_angles(inc, ori), 3),
            "sklearn_predict_s": _timeit(lambda: sk.predict(X), 3),
            "torch_eager_s": _timeit(lambda: net(tb), 3),
        }
    return {"n_batch": n_batch,
            "single_us": {k: v * 1e6 for k, v in single.items()},
            "batch_poses_per_s": {k: n_batch / v for k, v in batch.items()},
            "single_speedup_vs_sklearn": single["sklearn_predict_s"] / single["learned_ik_s"],
            "single_speedup_vs_torch": single["torch_eager_s"] / single["learned_ik_s"],
            "batch_speedup_vs_sklearn": batch["sklearn_predict_s"] / batch["learned_ik_s"],
            "batch_speedup_vs_torch": batch["torch_eager_s"] / batch["learned_ik_s"],
            "batch_float32_speedup_vs_torch": batch["torch_eager_s"] / batch["learned_ik_float32_s"]}


def run(args) -> dict[str, Any]:
    figures: dict[str, Any] = {"quick": bool(args.quick)}
    want = args.part
    ds = None
    if want in ("all", "grid", "family"):
        ds = _dataset(args.quick)
    if want in ("all", "grid"):
        g = _grid(args, ds)
        figures["grid"] = g
        line = (f"(a) Table 5.3 grid, {g['n_configs']} configs x 5 folds, {g['n_samples']} samples, "
                f"max_iter {g['max_iter']}: fast path ({g['dtype']}) {g['fast_wall_s']:.1f} s "
                f"(best R^2 {g['fast_best_score']:.4f})")
        if "sklearn_wall_s" in g:
            line += (f"; sklearn GridSearchCV {g['sklearn_wall_s']:.1f} s (best R^2 {g['sklearn_best_score']:.4f}); "
                     f"speed-up x{g['speedup']:.2f}; largest per-config score difference "
                     f"{g['max_abs_score_diff']:.3g}")
        print(line)
    if want in ("all", "family"):
        f = _family(args, ds)
        figures["family"] = f
        print(f"(b) family study: {f['n_runs']} runs in {f['wall_s']:.1f} s "
              f"(best {f['best']}, val RMSE {f['best_val_rmse_deg']:.3f} deg)")
    if want in ("all", "inference"):
        i = _inference(args)
        figures["inference"] = i
        s, b = i["single_us"], i["batch_poses_per_s"]
        print(f"(c) single pose: LearnedIK {s['learned_ik_s']:.2f} us, sklearn {s['sklearn_predict_s']:.1f} us "
              f"(x{i['single_speedup_vs_sklearn']:.1f}), torch eager {s['torch_eager_s']:.1f} us "
              f"(x{i['single_speedup_vs_torch']:.1f})")
        print(f"    batch of {i['n_batch']}: LearnedIK {b['learned_ik_s'] / 1e6:.2f} M poses/s, sklearn "
              f"{b['sklearn_predict_s'] / 1e6:.2f} M/s (x{i['batch_speedup_vs_sklearn']:.1f}), torch eager "
              f"{b['torch_eager_s'] / 1e6:.2f} M/s (x{i['batch_speedup_vs_torch']:.1f}); LearnedIK float32 "
              f"{b['learned_ik_float32_s'] / 1e6:.2f} M/s (x{i['batch_float32_speedup_vs_torch']:.1f} torch eager, "
              f"both float32)")
    return figures
