"""Training speed: the Table 5.3 grid, the family study, LearnedIK inference.

(a) The thesis's Table 5.3 grid (40 configs: 5 architectures x sgd/adam x 2 alphas x
    2 schedules, logistic) with 5-fold KFold on a 28,800-sample dataset (the CC
    model on the 8-level thesis grid, with noise): neckid's batched fast path
    (``engine: fast-mlp``, refit) against scikit-learn
    ``GridSearchCV(MLPRegressor, n_jobs=-1)`` (refit) on the same data, folds and
    cores; wall time, and every configuration's mean CV score (R^2) on both sides.
    Configurations further off than the tolerance (1e-6 in float64, 0.01 in
    float32) are named, each with its own control: scikit-learn refitted on inputs
    moved by one ulp (up, and down where up stays within the tolerance). A config
    whose control parts from scikit-learn's own score by more than the tolerance is
    counted chaotic (no implementation that rounds differently can be held to it);
    the others are printed as not explained. Fold by fold, the chaotic configs' fast
    fits are compared with the controls (each should be the further from
    scikit-learn about half the time), and the furthest off are traced (both loss
    curves).
(b) The 18-run family study (configs/grid/thesis-families.yaml) at 100 epochs: the
    stacks plan_stacks picks per depth, against one run per config in the same process.
(c) LearnedIK inference of a (50,50,50) logistic net: single-pose latency and batch
    throughput (float64, and float32 like the torch baseline) against scikit-learn
    ``predict`` and torch eager (float32), all in the same process. A single pose is
    the full public call (``ik.motor_angles(20.0, 90.0)``, validation included) in
    timeit's loop: the best of 200 rounds of about 1 ms is the figure (the median and
    the thread's CPU time are printed beside it); batches are the best of several
    rounds, with the CPU time of each batch (what a loaded machine cannot hide), the
    time of the net's bare arithmetic (its products and tanh) as a ceiling, and one
    thread's time per op of the served path.

examples:
  neckid bench train --quick
  neckid bench train --part grid --quick --json
  neckid bench train --part grid --dtype float64 --configs 8
  neckid bench train --part family --skip-baseline
  neckid bench train                      # the full run (about 60 minutes on 2 cores)
"""

from __future__ import annotations

import time
import timeit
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
    from neckid.argtypes import int_arg

    parser.add_argument("--quick", action="store_true",
                        help="small data, small grid, few epochs (a smoke run of every part)")
    parser.add_argument("--part", choices=("all", "grid", "family", "inference"), default="all")
    parser.add_argument("--n-jobs", type=int_arg("--n-jobs", -1, exclude=(0,)), default=-1,
                        help="cores for both sides (-1: all)")
    parser.add_argument("--skip-sklearn", action="store_true",
                        help="grid: skip the scikit-learn baseline (about 15 minutes on 2 cores)")
    parser.add_argument("--configs", type=int, default=0, metavar="N",
                        help="grid: only the first N configurations (ParameterGrid order; 0: all)")
    parser.add_argument("--trace", type=int, default=3, metavar="K",
                        help="grid: trace the K configurations furthest off scikit-learn fold by "
                             "fold (loss curves of both, and sklearn on inputs moved by one ulp)")
    parser.add_argument("--depth", type=int, default=0, metavar="D",
                        help="family: only the networks of depth D (10, 20 or 30; 0: all 18 runs)")
    parser.add_argument("--skip-baseline", action="store_true",
                        help="family: skip the one-run-per-config baseline")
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


def _grid_settings(args) -> tuple[list[dict[str, Any]], int]:
    """The Table 5.3 settings in ParameterGrid order (GridSearchCV's), and max_iter."""
    from sklearn.model_selection import ParameterGrid

    grid = dict(TABLE_5_3)
    max_iter = 200
    if args.quick:
        grid["hidden_layer_sizes"] = [(5, 5), (10, 10)]
        max_iter = 20
    settings = [dict(p) for p in ParameterGrid(grid)]
    if args.configs:
        settings = settings[:args.configs]
    return settings, max_iter


def _label(p: dict[str, Any]) -> str:
    return ",".join(f"{k}={v}" for k, v in p.items() if k != "activation")


def _first_divergence(a: list[float], b: list[float], rtol: float = 1e-9) -> int | None:
    """The first epoch (1-based) at which two loss curves differ by more than rtol."""
    n = min(len(a), len(b))
    d = np.abs(np.asarray(a[:n]) - np.asarray(b[:n])) > rtol * np.abs(np.asarray(b[:n]))
    if d.any():
        return int(np.argmax(d)) + 1
    return None if len(a) == len(b) else n + 1


def _sklearn_fold(X, Y, tr, te, params: dict[str, Any], max_iter: int, ulp: float) -> dict[str, Any]:
    """One scikit-learn fit of a fold, on the inputs as they are (``ulp`` 0) or moved by
    one ulp (``np.nextafter`` towards ``ulp``: +inf or -inf): its test score, epochs and
    loss curve."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.neural_network import MLPRegressor

    Xin = np.nextafter(X, ulp) if ulp else X
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        sk = MLPRegressor(random_state=0, max_iter=max_iter, **params).fit(Xin[tr], Y[tr])
    return {"score": float(sk.score(Xin[te], Y[te])), "n_iter": int(sk.n_iter_),
            "curve": list(map(float, sk.loss_curve_))}


def _ulp_controls(X, Y, folds, settings: list[dict[str, Any]], which: list[int], max_iter: int,
                  n_jobs: int, towards: float = np.inf) -> dict[int, list[dict[str, Any]]]:
    """scikit-learn's fit of every fold of the configs ``which`` on inputs moved by one
    ulp (towards ``towards``): the evidence a config is chaotic (scikit-learn's own score
    moves further than the tolerance when the inputs move by one ulp)."""
    from joblib import Parallel, delayed

    tasks = [(i, k) for i in which for k in range(len(folds))]
    res = Parallel(n_jobs=n_jobs)(delayed(_sklearn_fold)(X, Y, folds[k][0], folds[k][1], settings[i],
                                                         max_iter, towards) for i, k in tasks)
    out: dict[int, list[dict[str, Any]]] = {i: [] for i in which}
    for (i, _), r in zip(tasks, res):
        out[i].append(r)
    return out


def _divergence(X, Y, folds, params: dict[str, Any], fast_row, max_iter: int, ulp_folds,
                rtol: float = 1e-9) -> dict[str, Any]:
    """Fold by fold: scikit-learn's and the fast path's loss curves of one config, and
    scikit-learn against itself on inputs moved by one ulp (a chaotic fit moves too)."""
    out = []
    for k, (tr, te) in enumerate(folds):
        sk = _sklearn_fold(X, Y, tr, te, params, max_iter, 0.0)
        sk_ulp = ulp_folds[k]
        fast_curve = [h["train_loss"] for h in fast_row["histories"][k]]
        sk_curve = sk["curve"]
        out.append({
            "fold": k, "sklearn_score": sk["score"],
            "fast_score": float(fast_row[f"split{k}_test_score"]),
            "sklearn_ulp_score": sk_ulp["score"],
            "sklearn_n_iter": sk["n_iter"], "fast_n_iter": len(fast_curve),
            "sklearn_ulp_n_iter": sk_ulp["n_iter"],
            "first_divergent_epoch": _first_divergence(fast_curve, sk_curve, rtol),
            "ulp_first_divergent_epoch": _first_divergence(sk_ulp["curve"], sk_curve, rtol),
            "rtol": rtol,
            "sklearn_curve": sk_curve, "fast_curve": fast_curve,
        })
    return {"folds": out}


def _grid(args, ds) -> dict[str, Any]:
    """(a): the fast path against GridSearchCV, per configuration."""
    from neckid.search.folds import make_folds
    from neckid.search.grid import grid_config_from_dict, run_grid

    settings, max_iter = _grid_settings(args)
    cfg = grid_config_from_dict({
        "name": "bench-table-5-3", "engine": "fast-mlp",
        "estimator": {"random_state": 0, "max_iter": max_iter},
        "grid": [{k: [list(v) if isinstance(v, tuple) else v] for k, v in p.items()} for p in settings],
        "cv": {"strategy": "kfold", "n_splits": 5}, "rows": "all", "scoring": "r2", "refit": True,
        "dtype": args.dtype, "runner": {"backend": "local", "n_jobs": args.n_jobs}})
    X = ds.frame[["inclination_deg", "orientation_deg"]].to_numpy()
    Y = ds.frame[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()
    # untimed warm-up: worker processes and their imports, paid by neither side (the
    # scikit-learn side, run second, finds the same workers started)
    from dataclasses import replace

    run_grid(replace(cfg, grid=({"hidden_layer_sizes": ((5,), (6,)), "solver": ("adam",)},), refit=False,
                     estimator={"random_state": 0, "max_iter": 1}), ds, progress=False, keep_curves=False)
    t0 = time.perf_counter()
    res = run_grid(cfg, ds, progress=False, keep_curves=True)
    fast_s = time.perf_counter() - t0
    tol = 1e-6 if args.dtype == "float64" else 0.01
    out: dict[str, Any] = {"n_samples": int(len(X)), "n_configs": int(len(res.table)), "n_folds": 5,
                           "dtype": args.dtype, "tolerance": tol,
                           "max_iter": max_iter, "fast_wall_s": fast_s, "fast_best_score": res.best_score,
                           "fast_best": res.table.loc[res.best_index, "label"]}
    if args.skip_sklearn:
        return out
    import os

    from sklearn.exceptions import ConvergenceWarning
    from sklearn.model_selection import GridSearchCV
    from sklearn.neural_network import MLPRegressor

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        os.environ["PYTHONWARNINGS"] = "ignore"  # loky workers inherit it
        # one single-point grid per setting: the same configs, in the same order
        gs = GridSearchCV(MLPRegressor(random_state=0, max_iter=max_iter),
                          [{k: [v] for k, v in p.items()} for p in settings], cv=5,
                          n_jobs=args.n_jobs, refit=True)
        gs.fit(X, Y)
    sk_s = time.perf_counter() - t0
    # the fast path again after the baseline, and the mean of the two runs as its time:
    # the machine's speed drifts over the baseline's minutes (on a shared 2-core VM the
    # same fast run took 133 - 190 s within one hour), and a run on each side of it
    # cancels a steady drift to first order (an A-B-A design)
    t0 = time.perf_counter()
    again = run_grid(cfg, ds, progress=False, keep_curves=False)
    fast_after_s = time.perf_counter() - t0
    if not np.array_equal(again.table["mean_test_score"].to_numpy(), res.table["mean_test_score"].to_numpy(),
                          equal_nan=True):
        raise RuntimeError("bench train (a): the fast path's second run gave other scores (it is seeded)")
    fast_s = 0.5 * (fast_s + fast_after_s)
    out.update(fast_wall_s=fast_s, fast_before_s=out["fast_wall_s"], fast_after_s=fast_after_s)
    sk_scores = np.asarray(gs.cv_results_["mean_test_score"], float)
    fast_scores = res.table["mean_test_score"].to_numpy()
    diff = np.abs(fast_scores - sk_scores)
    names = [_label(p) for p in settings]
    off = [int(i) for i in np.argsort(-diff) if not diff[i] <= tol]     # NaN counts as off
    faithful = [i for i in range(len(settings)) if i not in off]
    # A config off tolerance counts as chaotic only on its own evidence: scikit-learn
    # refitted on inputs moved by one ulp (up, and down where up stays within the
    # tolerance) parts from its own score by more than the tolerance, so no
    # implementation that rounds differently can be held to it. The others are named
    # as not explained.
    folds = make_folds("kfold", 5, groups=ds.frame["pose_id"].to_numpy())
    controls = _ulp_controls(X, Y, folds, settings, off, max_iter, args.n_jobs)
    ulp_diff = {i: abs(float(np.mean([r["score"] for r in controls[i]])) - sk_scores[i]) for i in off}
    calm = [i for i in off if not ulp_diff[i] > tol]
    down = _ulp_controls(X, Y, folds, settings, calm, max_iter, args.n_jobs, -np.inf) if calm else {}
    ulp_down_diff = {i: abs(float(np.mean([r["score"] for r in down[i]])) - sk_scores[i]) for i in calm}
    spread = {i: max(ulp_diff[i], ulp_down_diff.get(i, 0.0)) for i in off}
    chaotic = [i for i in off if spread[i] > tol]
    # fold by fold, the fast fit and sklearn's one-ulp refit are two more draws of a
    # chaotic fit: each is the further from sklearn about half the time
    pairs = [(abs(float(res.table.loc[i, f"split{k}_test_score"]) - gs.cv_results_[f"split{k}_test_score"][i]),
              abs(controls[i][k]["score"] - gs.cv_results_[f"split{k}_test_score"][i]))
             for i in chaotic for k in range(len(folds))]
    further = sum(a > b for a, b in pairs)
    if pairs:
        from scipy.stats import binomtest

        out["chaotic_folds"] = {"pairs": len(pairs), "fast_further": int(further),
                                "binomial_p": float(binomtest(further, len(pairs), 0.5).pvalue)}
    out.update(sklearn_wall_s=sk_s, sklearn_best_score=float(gs.best_score_),
               sklearn_best=_label(gs.best_params_), speedup=sk_s / fast_s,
               per_config=[{"config": names[i], "fast": float(fast_scores[i]),
                            "sklearn": float(sk_scores[i]), "abs_diff": float(diff[i]),
                            "sklearn_ulp_abs_diff": ulp_diff.get(i),
                            "sklearn_ulp_down_abs_diff": ulp_down_diff.get(i), "chaotic": i in chaotic,
                            "within_ulp_spread": bool(diff[i] <= spread[i]) if i in spread else None}
                           for i in range(len(settings))],
               max_abs_diff_faithful=float(diff[faithful].max()) if faithful else None,
               n_faithful=len(faithful), off_tolerance=[names[i] for i in off],
               chaotic=[names[i] for i in chaotic],
               not_explained=[names[i] for i in off if i not in chaotic])
    rtol = 1e-9 if args.dtype == "float64" else 1e-5
    out["divergence"] = {names[i]: _divergence(X, Y, folds, settings[i], res.table.loc[i], max_iter,
                                               controls[i], rtol)
                         for i in off[:args.trace]}
    return out


def _print_grid(g: dict[str, Any]) -> None:
    line = (f"(a) Table 5.3 grid, {g['n_configs']} configs x 5 folds, {g['n_samples']} samples, "
            f"max_iter {g['max_iter']}: fast path ({g['dtype']}) {g['fast_wall_s']:.1f} s "
            f"(best R^2 {g['fast_best_score']:.4f}, {g['fast_best']})")
    print(line)
    if "sklearn_wall_s" not in g:
        return
    print(f"    sklearn GridSearchCV {g['sklearn_wall_s']:.1f} s (best R^2 {g['sklearn_best_score']:.4f}, "
          f"{g['sklearn_best']}); speed-up x{g['speedup']:.2f} (same process, same folds and cores; "
          f"the fast path's time is the mean of its runs before and after the baseline, "
          f"{g['fast_before_s']:.1f} and {g['fast_after_s']:.1f} s)")
    mx = g["max_abs_diff_faithful"]
    print(f"    {g['n_faithful']} of {g['n_configs']} configs within {g['tolerance']:g} R^2 of sklearn"
          + (f" (largest difference {mx:.3g})" if mx is not None else ""))
    if g["off_tolerance"]:
        print(f"    off tolerance: {len(g['off_tolerance'])}; chaotic on their own evidence (sklearn "
              f"refitted on inputs moved by one ulp parts from its own score by more than "
              f"{g['tolerance']:g}): {len(g['chaotic'])}; not explained: {len(g['not_explained'])}")
    cf = g.get("chaotic_folds")
    if cf:
        print(f"    chaotic configs fold by fold: the fast path is further from sklearn than sklearn(X + 1 ulp) "
              f"is in {cf['fast_further']} of {cf['pairs']} (config, fold) pairs (two-sided binomial p "
              f"{cf['binomial_p']:.2f}; about half if both are draws of the same chaotic spread)")
    for row in g["per_config"]:
        flag = ""
        if not row["abs_diff"] <= g["tolerance"]:
            kind = "chaotic" if row["chaotic"] else "NOT explained"
            down = row.get("sklearn_ulp_down_abs_diff")
            flag = (f"   <-- off, {kind}: sklearn(X + 1 ulp) |diff| {row['sklearn_ulp_abs_diff']:.2e}"
                    + (f", sklearn(X - 1 ulp) |diff| {down:.2e}" if down is not None else ""))
        print(f"      {row['config']:<75s} fast {row['fast']:+.8f} sklearn {row['sklearn']:+.8f} "
              f"|diff| {row['abs_diff']:.2e}{flag}")
    for name, dv in g.get("divergence", {}).items():
        print(f"    divergence of {name}, fold by fold (loss curves: 0.5 MSE + L2 per epoch):")
        for f in dv["folds"]:
            e, eu = f["first_divergent_epoch"], f["ulp_first_divergent_epoch"]
            print(f"      fold {f['fold']}: R^2 sklearn {f['sklearn_score']:+.6f} fast {f['fast_score']:+.6f} "
                  f"sklearn(X + 1 ulp) {f['sklearn_ulp_score']:+.6f}; epochs {f['sklearn_n_iter']}/"
                  f"{f['fast_n_iter']}/{f['sklearn_ulp_n_iter']}; curves part (rel {f['rtol']:g}) at epoch "
                  f"{e if e else '-'} (fast) and {eu if eu else '-'} (sklearn X + 1 ulp)")
            sk, fa = f["sklearn_curve"], f["fast_curve"]
            for ep in sorted({1, 5, 10, 20, 50, 100, 150, 200, len(sk), len(fa)}):
                if ep <= max(len(sk), len(fa)):
                    a = f"{sk[ep - 1]:.12e}" if ep <= len(sk) else "(stopped)"
                    b = f"{fa[ep - 1]:.12e}" if ep <= len(fa) else "(stopped)"
                    print(f"        epoch {ep:4d}: sklearn {a:>20s}  fast {b:>20s}")


def _family(args, ds) -> dict[str, Any]:
    """(b): the family study, stacked (the stacks :func:`neckid.models.trainer.plan_stacks`
    picks per depth) against one run per config."""
    from dataclasses import replace

    from neckid.necks.presets import configs_dir
    from neckid.search.grid import load_grid_config, run_grid

    cfg = load_grid_config(configs_dir() / "grid" / "thesis-families.yaml")
    if args.quick:
        cfg = replace(cfg, grid=({"model.family": ("symmetric", "constant", "alternating"),
                                  "model.depth": (10,), "model.activation": ("tanh", "elu"),
                                  "trainer.epochs": (3,)},))
    cfg = replace(cfg, runner=replace(cfg.runner, n_jobs=args.n_jobs))
    # untimed warm-up: worker processes, imports and first-call costs, paid by neither side
    run_grid(replace(cfg, grid=({"model.family": ("constant",), "model.depth": (2,),
                                 "trainer.epochs": (1,)},)), ds, progress=False, keep_curves=False)
    if args.depth:
        cfg = replace(cfg, grid=tuple(dict(g, **{"model.depth": (args.depth,)}) for g in cfg.grid))
    t0 = time.perf_counter()
    res = run_grid(cfg, ds, progress=False, keep_curves=False)
    wall = time.perf_counter() - t0
    best = res.table.loc[res.best_index]
    out = {"n_runs": int(len(res.table)), "wall_s": wall, "best": best["label"],
           "best_val_rmse_deg": float(best["mean_rmse_deg"])}
    if not args.skip_baseline:
        t0 = time.perf_counter()
        alone = run_grid(cfg, ds, progress=False, keep_curves=False, stack=False)
        out["baseline_wall_s"] = time.perf_counter() - t0
        out["speedup"] = out["baseline_wall_s"] / wall
        a, b = res.table["mean_mse"].to_numpy(), alone.table["mean_mse"].to_numpy()
        out["max_rel_mse_diff"] = float(np.max(np.abs(a - b) / np.abs(b)))
    return out


def _timeit(fn, n: int, rounds: int = 5) -> tuple[float, float]:
    """(wall, CPU) seconds per call of ``fn``: the best of ``rounds`` rounds of ``n // rounds``.

    The best round is the one least disturbed by other processes on a shared
    machine (as :mod:`timeit` advises); the CPU time (every thread of the process)
    tells on a loaded machine what the wall time would be on a quiet one.
    """
    fn()
    per = max(1, n // rounds)
    wall, cpu = np.inf, np.inf
    for _ in range(rounds):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(per):
            fn()
        wall = min(wall, (time.perf_counter() - t0) / per)
        cpu = min(cpu, (time.process_time() - c0) / per)
    return wall, cpu


def _latencies(stmts: dict[str, tuple[str, int]], names: dict[str, Any],
               rounds: int) -> dict[str, dict[str, float]]:
    """Seconds per run of each statement: the best and the median of ``rounds`` rounds.

    ``stmts`` maps a name to a statement and its runs per round. Each statement runs in
    :mod:`timeit`'s own loop (no function call of ours around it: what is timed is the
    statement itself, the full public call), and the rounds of all statements take
    turns, so that a disturbed stretch of a shared machine falls on each alike. The
    best round is the figure to compare (the one least disturbed by other processes,
    as :mod:`timeit` advises); the median shows how disturbed the machine was, and the
    best CPU time of this thread what a quiet machine's wall time would be.
    """
    timers = {k: (timeit.Timer(stmt, globals=names), calls) for k, (stmt, calls) in stmts.items()}
    for timer, calls in timers.values():
        timer.timeit(calls)  # warm up: caches, branch predictors, lazily built state
    walls: dict[str, list[float]] = {k: [] for k in timers}
    cpus: dict[str, list[float]] = {k: [] for k in timers}
    for _ in range(rounds):
        for k, (timer, calls) in timers.items():
            c0 = time.thread_time()
            walls[k].append(timer.timeit(calls) / calls)
            cpus[k].append((time.thread_time() - c0) / calls)
    return {k: {"best": min(walls[k]), "median": float(np.median(walls[k])), "cpu_best": min(cpus[k]),
                "rounds": rounds, "calls": timers[k][1]} for k in timers}


def _net_ops_s(ik, inc_rad: np.ndarray, ori_rad: np.ndarray) -> dict[str, float]:
    """One thread's time per op of the served batch path, for ``len(inc_rad)`` poses.

    Each op of :class:`neckid.ik.mlp.CompiledMLP`'s batch loop alone, repeated on
    block-sized buffers with the net's own weights and layout (feature-major blocks
    of ``block_chunks`` products of ``chunk`` columns): the features
    (:func:`neckid.ik.encoding.fill_pose_features_rad`), the first layer (one product
    over the block, as for a net of few inputs), the hidden-to-hidden products (one
    batched ``matmul`` per block), the tanh (one per hidden layer) and the output
    layer. ``products_s + tanh_s`` is the net's bare arithmetic, what no numpy serving
    code can go below.
    """
    from neckid.ik.encoding import fill_pose_features_rad
    from neckid.ik.mlp import _block_buffer  # the net's own (padded) block buffers

    net = ik._net
    n = len(inc_rad)
    c, q = net.chunk, net.block_chunks
    rows = c * q
    reps = max(1, n // rows)
    x = _block_buffer(net.n_in + 1, rows, net.dtype, 1.0)[:, :rows]
    full = [_block_buffer(w.shape[0] + 1, rows, net.dtype, 1.0) for w in net._wt]
    bufs = [b[:, :rows] for b in full]
    out = np.empty((rows, net.n_out), dtype=net.dtype)

    def by_chunk(a):
        return a.reshape(a.shape[0], q, c).transpose(1, 0, 2)

    def features():
        for i in range(reps):
            s = (i * rows) % max(1, n - rows)
            fill_pose_features_rad(x[:-1], inc_rad[s:s + rows], ori_rad[s:s + rows], None,
                                   ik._encoding, ik.payload_aware)

    def first():
        for _ in range(reps):
            np.matmul(net._wt[0], x, out=bufs[0][:-1])

    hidden = [(w, by_chunk(h), by_chunk(z[:-1])) for w, h, z in zip(net._wt[1:], bufs, bufs[1:])]

    def products():
        for _ in range(reps):
            for w, h, z in hidden:
                np.matmul(w, h, out=z)

    def tanh():
        for _ in range(reps):
            for b in full:
                np.tanh(b[:-1], out=b[:-1])

    def last():
        for _ in range(reps):
            np.matmul(bufs[-1].T, net._wl, out=out)

    times = {}
    for name, fn in (("features_s", features), ("first_layer_s", first), ("products_s", products),
                     ("tanh_s", tanh), ("last_layer_s", last)):
        fn()
        best = np.inf
        for _ in range(3):  # the best of three: the least disturbed by other processes
            t0 = time.thread_time()
            fn()
            best = min(best, time.thread_time() - t0)
        times[name] = best * n / (reps * rows)
    return times


def _inference(args) -> dict[str, Any]:
    import tempfile
    from pathlib import Path

    import torch
    from sklearn.neural_network import MLPRegressor

    from neckid.datasets.generator import generate_dataset
    from neckid.ik import ConstantCurvatureIK
    from neckid.ik.base import validate_poses
    from neckid.ik.learned import LearnedIK
    from neckid.models.config_train import train_config_from_dict
    from neckid.models.folder import export_model
    from neckid.models.trainer import train
    from neckid.necks import get_neck
    from neckid.necks.limits import validate_motor_angles
    from neckid.units import DEG2RAD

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
    x1 = X[:1]
    t1 = torch.tensor(x1, dtype=torch.float32)
    tb = torch.tensor(X, dtype=torch.float32)
    rounds = 3 if args.quick else 5
    # single pose: rounds of about 1 ms (short enough that many run between two
    # preemptions of a shared machine), many of them; the best round is the figure
    n_rounds = 20 if args.quick else 200
    names = {"ik": ik, "sk": sk, "net": net, "x1": x1, "t1": t1}
    # and where a LearnedIK pose's time goes: the net's forward alone (its numpy calls on
    # the preallocated buffers), with the features and the lock (the model's own part),
    # and the rest of the public call (pose validation, motor-limit check, the call)
    a, b = 20.0 * DEG2RAD, 90.0 * DEG2RAD
    with torch.inference_mode():
        lat = _latencies({"learned_ik_s": ("ik.motor_angles(20.0, 90.0)", 300),
                          "sklearn_predict_s": ("sk.predict(x1)", 10),
                          "torch_eager_s": ("net(t1)", 40),
                          "net_forward_s": ("ik._net.forward_one()", 300),
                          "model_one_s": (f"ik._motor_angles_one({a!r}, {b!r}, 0.0)", 300)},
                         names, n_rounds)
        single_parts = {k: lat.pop(k)["best"] for k in ("net_forward_s", "model_one_s")}
        single_parts["validation_and_checks_s"] = lat["learned_ik_s"]["best"] - single_parts["model_one_s"]
        single = {k: (v["best"], v["cpu_best"]) for k, v in lat.items()}
        batch = {
            "learned_ik_s": _timeit(lambda: ik.motor_angles(inc, ori), rounds, rounds),
            "learned_ik_float32_s": _timeit(lambda: ik32.motor_angles(inc, ori), rounds, rounds),
            "sklearn_predict_s": _timeit(lambda: sk.predict(X), 2, 2),
            "torch_eager_s": _timeit(lambda: net(tb), rounds, rounds),
        }
    # where the time goes, on one thread: the served net's ops one by one, the whole
    # served net, and the checks of poses and motor angles around it
    poses = validate_poses(inc, ori, None, ik.workspace, ik.payload_max_kg)
    ops = _net_ops_s(ik, poses.inclination_rad, poses.orientation_rad)
    threads = ik._net.threads
    ik._net.threads = 1
    try:
        net_one = _timeit(lambda: ik._motor_angles(*poses), 3, 3)
    finally:
        ik._net.threads = threads
    out = ik.motor_angles(inc, ori)
    checks = {"poses_s": _timeit(lambda: validate_poses(inc, ori, None, ik.workspace,
                                                        ik.payload_max_kg), 3, 3)[1],
              "motor_angles_s": _timeit(lambda: validate_motor_angles(out, geometry.limits, copy=False),
                                        3, 3)[1]}
    floor_s = ops["products_s"] + ops["tanh_s"]
    wall = {k: v[0] for k, v in batch.items()}
    return {"n_batch": n_batch, "threads": threads, "torch_threads": torch.get_num_threads(),
            "single_us": {k: v[0] * 1e6 for k, v in single.items()},
            "single_median_us": {k: v["median"] * 1e6 for k, v in lat.items()},
            "single_cpu_us": {k: v["cpu_best"] * 1e6 for k, v in lat.items()},
            "single_rounds": {k: [v["rounds"], v["calls"]] for k, v in lat.items()},
            "single_parts_us": {k: v * 1e6 for k, v in single_parts.items()},
            "batch_poses_per_s": {k: n_batch / v for k, v in wall.items()},
            "batch_cpu_s": {k: v[1] for k, v in batch.items()},
            "net_ops_one_thread_s": ops,
            "net_one_thread_s": {"wall": net_one[0], "cpu": net_one[1]},
            "checks_one_thread_s": checks,
            "net_floor_poses_per_s": n_batch * threads / floor_s,
            "single_speedup_vs_sklearn": single["sklearn_predict_s"][0] / single["learned_ik_s"][0],
            "single_speedup_vs_torch": single["torch_eager_s"][0] / single["learned_ik_s"][0],
            "batch_speedup_vs_sklearn": wall["sklearn_predict_s"] / wall["learned_ik_s"],
            "batch_speedup_vs_torch": wall["torch_eager_s"] / wall["learned_ik_s"],
            "batch_float32_speedup_vs_torch": wall["torch_eager_s"] / wall["learned_ik_float32_s"]}


def run(args) -> dict[str, Any]:
    figures: dict[str, Any] = {"quick": bool(args.quick)}
    want = args.part
    ds = None
    if want in ("all", "grid", "family"):
        ds = _dataset(args.quick)
    if want in ("all", "grid"):
        g = _grid(args, ds)
        figures["grid"] = g
        _print_grid(g)
    if want in ("all", "family"):
        f = _family(args, ds)
        figures["family"] = f
        line = (f"(b) family study: {f['n_runs']} runs, stacked (plan_stacks), in {f['wall_s']:.1f} s "
                f"(best {f['best']}, val RMSE {f['best_val_rmse_deg']:.3f} deg)")
        if "baseline_wall_s" in f:
            line += (f"; one run per config {f['baseline_wall_s']:.1f} s (same process): x{f['speedup']:.2f}; "
                     f"largest relative val-MSE difference stacked vs alone {f['max_rel_mse_diff']:.2g}")
        print(line)
    if want in ("all", "inference"):
        i = _inference(args)
        figures["inference"] = i
        s, b = i["single_us"], i["batch_poses_per_s"]
        sm, sc, nr = i["single_median_us"], i["single_cpu_us"], i["single_rounds"]["learned_ik_s"][0]
        print(f"(c) single pose, best of {nr} rounds (median; this thread's best CPU time): LearnedIK "
              f"{s['learned_ik_s']:.2f} us ({sm['learned_ik_s']:.2f}; {sc['learned_ik_s']:.2f}), sklearn "
              f"{s['sklearn_predict_s']:.1f} us ({sm['sklearn_predict_s']:.1f}) "
              f"(x{i['single_speedup_vs_sklearn']:.1f}), torch eager {s['torch_eager_s']:.1f} us "
              f"({sm['torch_eager_s']:.1f}) (x{i['single_speedup_vs_torch']:.1f})")
        sp = i["single_parts_us"]
        print(f"    a LearnedIK pose: the net's forward {sp['net_forward_s']:.2f} us (seven numpy calls), "
              f"+ features and lock {sp['model_one_s'] - sp['net_forward_s']:.2f} us, + pose validation, "
              f"motor-limit check and the call {sp['validation_and_checks_s']:.2f} us")
        print(f"    batch of {i['n_batch']}: LearnedIK {b['learned_ik_s'] / 1e6:.2f} M poses/s, sklearn "
              f"{b['sklearn_predict_s'] / 1e6:.2f} M/s (x{i['batch_speedup_vs_sklearn']:.1f}), torch eager "
              f"{b['torch_eager_s'] / 1e6:.2f} M/s (x{i['batch_speedup_vs_torch']:.1f}); LearnedIK float32 "
              f"{b['learned_ik_float32_s'] / 1e6:.2f} M/s (x{i['batch_float32_speedup_vs_torch']:.1f} torch eager, "
              f"both float32)")
        c, op = i["batch_cpu_s"], i["net_ops_one_thread_s"]
        print(f"    CPU s per batch (all threads; {i['threads']} ours, {i['torch_threads']} torch's): LearnedIK "
              f"{c['learned_ik_s']:.3f}, float32 {c['learned_ik_float32_s']:.3f}, torch eager "
              f"{c['torch_eager_s']:.3f}; the net's arithmetic alone on one thread: two 50x50 products "
              f"{op['products_s']:.3f} s + three tanh {op['tanh_s']:.3f} s, a ceiling of "
              f"{i['net_floor_poses_per_s'] / 1e6:.2f} M poses/s on {i['threads']} threads")
        ns = 1e9 / i["n_batch"]
        parts = sum(op.values())
        one, ck = i["net_one_thread_s"], i["checks_one_thread_s"]
        print(f"    one thread, ns per pose: features {op['features_s'] * ns:.0f} + first layer "
              f"{op['first_layer_s'] * ns:.0f} + products {op['products_s'] * ns:.0f} + tanh "
              f"{op['tanh_s'] * ns:.0f} + output layer {op['last_layer_s'] * ns:.0f} = {parts * ns:.0f}; "
              f"the served net {one['cpu'] * ns:.0f} CPU ({one['wall'] * ns:.0f} wall; loops and calls "
              f"{(one['cpu'] - parts) * ns:.0f}); pose checks {ck['poses_s'] * ns:.0f}, motor-angle "
              f"check {ck['motor_angles_s'] * ns:.0f}; {i['threads']} threads: "
              f"{1e9 / b['learned_ik_s']:.0f} wall (x{one['wall'] * b['learned_ik_s'] / i['n_batch']:.2f} "
              f"of one thread's wall)")
    return figures
