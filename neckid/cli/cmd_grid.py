"""``neckid grid``: a grid search from a config (GridSearchCV semantics), results as CSV/JSON."""

from __future__ import annotations

from pathlib import Path

from neckid.cli.common import add_command, emit_json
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
    p.add_argument("--out", required=True, help="output folder")
    from neckid.cli.overrides import add_override_flags
    from neckid.search.config_grid import GridConfig

    # --engine, --backend, --address, --n-jobs: from the schema's overridable fields
    add_override_flags(p, GridConfig)
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    from neckid.cli.overrides import apply_args
    from neckid.datasets.schema import Dataset
    from neckid.search.config_grid import load_grid_config
    from neckid.search.grid import run_grid

    if not Path(args.data).is_dir():
        raise InputError(f"--data {args.data!r}: not a dataset folder")
    config = apply_args(load_grid_config(args.config), args)
    result = run_grid(config, Dataset.load(args.data))
    out = result.save(args.out)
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
