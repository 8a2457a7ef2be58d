"""``neckid grid``: a grid search from a config (GridSearchCV semantics), results as CSV/JSON."""

from __future__ import annotations

from pathlib import Path

from neckid.cli.common import add_command, add_output_args, emit_json, finite_float
from neckid.errors import InputError

__all__ = ["register", "run"]

DESCRIPTION = """Grid search from a config (configs/grid/*.yaml): every config on every fold,
scored on the held-out fold; writes results.csv, results.json (every config with its
per-fold scores, mean, std, rank, time and seed) and grid.resolved.yaml into --out.

The thesis's Table 5.3 search (configs/grid/thesis-table-5-3.yaml) keeps GridSearchCV's
default KFold without shuffling, whose score on pose-sorted data measures extrapolation
to unseen inclinations (the results say so); neckid's own searches use grouped folds.

examples:
  neckid dataset import-humasoft data/humasoft/spring-open-loop/spring_test_0gr.csv --out datasets/h0
  neckid grid --config configs/grid/thesis-table-5-3.yaml --data datasets/h0 --out runs/table-5-3
  neckid grid --config configs/grid/thesis-families.yaml --data datasets/h0 --out runs/families
  neckid grid --config configs/grid/neckid-mlp.yaml --data datasets/h0 --out runs/g --backend dask
  neckid grid --config configs/grid/thesis-table-5-3.yaml --data datasets/h0 --out runs/t --engine sklearn-mlp --json
"""


def register(sub) -> None:
    p = add_command(sub, "grid", help="grid search from a config (CV table as CSV/JSON)",
                    description=DESCRIPTION)
    p.add_argument("--config", required=True, help="grid config YAML (configs/grid/NAME.yaml)")
    p.add_argument("--data", required=True, help="dataset folder (samples.parquet + manifest.json)")
    add_output_args(p, help="output folder (never around --data or --config)")
    from neckid.cli.overrides import add_override_flags
    from neckid.search.config_grid import GridConfig

    # --engine, --backend, --address, --n-jobs: from the schema's overridable fields
    add_override_flags(p, GridConfig)
    p.add_argument("--connect-timeout", type=finite_float("--connect-timeout", 0.0, 600.0, lo_open=True),
                   default=10.0, metavar="S",
                   help="seconds to wait for the Dask scheduler at --address (default 10)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def _probe_scheduler(address: str, timeout_s: float) -> None:
    """Connect to the Dask scheduler once, within ``timeout_s``: an address that cannot
    be reached fails here with one clear line, not after the whole grid is prepared."""
    try:
        from distributed import Client
    except ImportError:
        raise InputError("--backend dask needs the 'dask' extra: pip install 'neckid[dask]'") from None
    try:
        client = Client(address, timeout=f"{timeout_s}s")
    except Exception as exc:  # dask raises OSError, TimeoutError or ValueError by transport
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise InputError(f"--address {address!r}: no Dask scheduler reachable within {timeout_s:g} s "
                         f"({reason[:200]})") from None
    client.close()


def run(args) -> int:
    from neckid.cli.overrides import apply_args
    from neckid.datasets.schema import Dataset
    from neckid.search.config_grid import load_grid_config
    from neckid.search.grid import run_grid

    from neckid.outputs import check_output_folder, output_folder

    sources = [("--data", args.data), ("--config", args.config)]
    check_output_folder(args.out, command="neckid grid", force=args.force, sources=sources)
    if not Path(args.data).is_dir():
        raise InputError(f"--data {args.data!r}: not a dataset folder")
    config = apply_args(load_grid_config(args.config), args)
    runner = config.runner
    dataset = Dataset.load(args.data)
    if runner.backend == "dask" and runner.address:
        _probe_scheduler(runner.address, args.connect_timeout)
    result = run_grid(config, dataset)
    with output_folder(args.out, command="neckid grid", force=args.force, sources=sources) as work:
        result.save(work)
    out = Path(args.out)
    best = result.table.loc[result.best_index]
    summary = {"out": str(out), "n_configs": int(len(result.table)), "best": best["label"],
               "best_score": float(best["mean_test_score"]), "scoring": config.scoring,
               "folds": result.folds_note, "wall_time_s": result.wall_time_s}
    if args.json:
        emit_json(summary)
    else:
        print(f"{len(result.table)} configs x {result.extra['n_folds']} folds in {result.wall_time_s:.1f} s; "
              f"best {best['label']} ({config.scoring} {best['mean_test_score']:.4f})")
        print(f"folds: {result.folds_note}")
        print(f"results: {out / 'results.csv'}")
    return 0
