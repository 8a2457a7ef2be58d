"""The real-data comparison: train on one HumaSoft spring recording, test on the other.

A check of the thesis's networks (Chapter 5) on real data: the spring neck was recorded at 0 g
and at 1000 g (``data/humasoft/spring-open-loop``); every model is fitted on one
payload's file (its grouped 70/30 split; the 30 % early-stops the networks) and
scored on *all* settled samples of the other file (motor-angle RMSE against the
encoders, from the IMU pose). Models:

* ``analytical-cc``: the constant-curvature IK on the nominal spring geometry
  (how the group commanded the neck);
* ``calibrated``: :class:`~neckid.ik.calibrated.CalibratedAnalyticalIK`;
* the thesis networks, the thesis way (raw degrees in, no payload):
  ``configs/train/thesis-simple-mlp.yaml`` (Table 5.1),
  ``thesis-table-5-2-constant-{tanh,elu}.yaml`` (Table 5.2), ``thesis-table-5-4.yaml``;
* ``neckid-hybrid`` (calibrated + residual MLP) and ``neckid-best`` (configs/train).

With one payload in the training data no model can learn the payload's effect;
the question is which one degrades least.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

import pandas as pd

from neckid.report.compare import evaluate_ik

__all__ = ["THESIS_CONFIGS", "fit_model_from_config", "real_data_comparison"]

THESIS_CONFIGS = ("thesis-simple-mlp", "thesis-table-5-2-constant-tanh",
                  "thesis-table-5-2-constant-elu", "thesis-table-5-4")


def fit_model_from_config(path: str | Path, dataset, geometry, *, epochs: int | None = None):
    """Train the model a train config describes (mlp or hybrid kind) and return an IK + info."""
    from neckid.configio import load_yaml

    data = load_yaml(path)  # the project's one YAML reader (YAML 1.2 numbers)
    kind = (data.get("model") or {}).get("kind", "mlp")
    t0 = time.perf_counter()
    if kind == "hybrid":
        from neckid.models.train_hybrid import train_hybrid_from_dict

        ik = train_hybrid_from_dict(data, dataset, geometry, epochs=epochs)
        return ik, {"train_time_s": time.perf_counter() - t0, "n_params": ik.n_params}
    from neckid.ik import load_model
    from neckid.models.config_train import train_config_from_dict
    from neckid.models.folder import export_model
    from neckid.models.trainer import train

    cfg = train_config_from_dict(data)
    if epochs is not None:
        cfg = cfg.with_overrides(epochs=epochs)
    res = train(cfg, dataset, progress=False)
    with tempfile.TemporaryDirectory() as tmp:
        export_model(res, Path(tmp) / "m", geometry)
        ik = load_model(Path(tmp) / "m", geometry=geometry)
    return ik, {"train_time_s": res.metrics.get("train_time_s"), "n_params": res.metrics.get("n_params")}


def real_data_comparison(train_csv: str | Path, test_csv: str | Path, *, configs_dir: str | Path,
                         neck: str = "spring", extra_configs: Sequence[str] = ("neckid-hybrid", "neckid-best"),
                         epochs: int | None = None) -> pd.DataFrame:
    """RMSE (deg) etc. of every model trained on ``train_csv`` and tested on ``test_csv``.

    Returns one row per model with ``test_*`` (the other payload, all rows) and
    ``val_*`` (the training file's own grouped 30 %) metrics.
    """
    from neckid.datasets.humasoft import import_humasoft
    from neckid.ik import ConstantCurvatureIK
    from neckid.ik.calibrated import CalibratedAnalyticalIK
    from neckid.necks import get_neck

    geometry = get_neck(neck)
    train_ds = import_humasoft(train_csv)
    test_ds = import_humasoft(test_csv)
    rows: list[dict[str, Any]] = []

    def add(name: str, ik, info: dict[str, Any]) -> None:
        test = evaluate_ik(ik, test_ds.frame)
        val = evaluate_ik(ik, train_ds.subset("val"))
        rows.append({"model": name, "train": Path(train_csv).name, "test": Path(test_csv).name,
                     **{f"test_{k}": v for k, v in test.items() if k != "n"},
                     **{f"val_{k}": v for k, v in val.items() if k != "n"}, **info})

    add("analytical-cc", ConstantCurvatureIK(geometry), {"train_time_s": 0.0, "n_params": 0})
    t0 = time.perf_counter()
    cal = CalibratedAnalyticalIK.fit_dataset(geometry, train_ds, split="train")
    add("calibrated", cal, {"train_time_s": time.perf_counter() - t0, "n_params": 5})
    for name in (*THESIS_CONFIGS, *extra_configs):
        ik, info = fit_model_from_config(Path(configs_dir) / f"{name}.yaml", train_ds, geometry,
                                         epochs=epochs)
        add(name, ik, info)
    df = pd.DataFrame(rows)
    df["test_rmse_deg"] = df["test_rmse_deg"].astype(float)
    return df


def _fmt(x: float) -> str:
    return "nan" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.2f}"
