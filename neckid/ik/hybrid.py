"""Hybrid IK: the calibrated analytical model plus a learned residual.

    theta(pose) = theta_calibrated(pose) + MLP(pose)

The analytical part carries the physics (and extrapolates like it); a small MLP
learns what is left, the residual motor angles theta_measured - theta_calibrated,
on standardised features (orientation as sin/cos by default, reference section 7;
payload_kg as an input when ``payload_input``). The residual is shrunk towards zero
by an L2 penalty and early-stopped on a grouped validation fold, so where the data
say nothing the model falls back to the calibrated one. Not in the thesis: a
neckid model kind (issue 5).

Inference is numpy only (the residual is a :class:`neckid.models.features.NumpyMLP`);
training uses torch.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from neckid.errors import ConfigError
from neckid.ik.base import InverseKinematics
from neckid.ik.calibrated import CalibratedAnalyticalIK, CalibrationParams, calibrated_motor_angles
from neckid.necks.geometry import NeckGeometry, Workspace

__all__ = ["MODEL_KIND", "ResidualConfig", "fit_residual_mlp", "HybridIK"]

MODEL_KIND = "hybrid-cc"
_MOTORS = ["theta1_rad", "theta2_rad", "theta3_rad"]


@dataclass(frozen=True)
class ResidualConfig:
    """The residual network and its training (a small MLP; Adam; grouped early stopping)."""

    hidden: tuple[int, ...] = (32, 32)
    activation: str = "tanh"
    orientation_encoding: str = "sincos"
    payload_input: bool = False
    weight_decay: float = 1e-3
    learning_rate: float = 3e-3
    epochs: int = 300
    batch_size: int = 256
    patience: int = 30
    val_fraction: float = 0.2
    seed: int = 0

    def __post_init__(self) -> None:
        if self.activation not in ("tanh", "elu", "logistic", "relu"):
            raise ConfigError(f"residual.activation: tanh, elu, logistic or relu, got {self.activation!r}")
        if self.orientation_encoding not in ("raw", "sincos"):
            raise ConfigError(f"residual.orientation_encoding: raw or sincos, got {self.orientation_encoding!r}")
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))

    @property
    def inputs(self) -> tuple[str, ...]:
        base = ("inclination_deg", "orientation_deg")
        return base + (("payload_kg",) if self.payload_input else ())

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d


def fit_residual_mlp(x: np.ndarray, r: np.ndarray, groups: np.ndarray, cfg: ResidualConfig):
    """Train the residual MLP: raw inputs (n, k) -> residuals (n, 3) rad.

    A grouped fold of ``val_fraction`` of the poses (``groups``) early-stops the
    training; the best weights are kept. Returns a NumpyMLP and the loss history.
    """
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(1)  # a small net: threads cost more than they give
    try:
        return _fit_residual(x, r, groups, cfg)
    finally:
        torch.set_num_threads(before)


def _fit_residual(x: np.ndarray, r: np.ndarray, groups: np.ndarray, cfg: ResidualConfig):
    import torch

    from neckid.models.features import NumpyMLP, encode_inputs, fit_scaling

    z = encode_inputs(x, cfg.inputs, cfg.orientation_encoding)
    xm, xs = fit_scaling(z)
    ym, ys = np.zeros(r.shape[1]), np.full(r.shape[1], max(float(np.std(r)), 1e-6))
    rng = np.random.default_rng(cfg.seed)
    ug = np.unique(groups)
    val_g = rng.permutation(ug)[: max(1, int(round(cfg.val_fraction * ug.size)))] if ug.size > 1 else []
    is_val = np.isin(groups, val_g)
    if is_val.all() or not is_val.any():
        is_val = np.zeros(len(z), bool)
    zt = torch.tensor((z - xm) / xs, dtype=torch.float64)
    yt = torch.tensor((r - ym) / ys, dtype=torch.float64)
    tr_idx = torch.tensor(np.flatnonzero(~is_val))
    va_idx = torch.tensor(np.flatnonzero(is_val))
    gen = torch.Generator().manual_seed(cfg.seed)
    act = {"tanh": torch.nn.Tanh, "elu": torch.nn.ELU, "logistic": torch.nn.Sigmoid,
           "relu": torch.nn.ReLU}[cfg.activation]
    layers: list[torch.nn.Module] = []
    width = z.shape[1]
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(cfg.seed)
        for h in cfg.hidden:
            layers += [torch.nn.Linear(width, h, dtype=torch.float64), act()]
            width = h
        layers.append(torch.nn.Linear(width, r.shape[1], dtype=torch.float64))
        net = torch.nn.Sequential(*layers)
        torch.nn.init.zeros_(net[-1].weight)   # start from the calibrated model exactly
        torch.nn.init.zeros_(net[-1].bias)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.learning_rate)
    n = len(tr_idx)
    best, best_state, bad, history = math.inf, None, 0, []
    for epoch in range(cfg.epochs):
        perm = tr_idx[torch.randperm(n, generator=gen)]
        for s in range(0, n, cfg.batch_size):
            b = perm[s:s + cfg.batch_size]
            opt.zero_grad()
            loss = torch.mean((net(zt[b]) - yt[b]) ** 2)
            l2 = sum((m.weight ** 2).sum() for m in net if isinstance(m, torch.nn.Linear))
            (loss + cfg.weight_decay * l2 / len(b)).backward()
            opt.step()
        with torch.no_grad():
            tl = float(torch.mean((net(zt[tr_idx]) - yt[tr_idx]) ** 2))
            vl = float(torch.mean((net(zt[va_idx]) - yt[va_idx]) ** 2)) if len(va_idx) else tl
        history.append({"epoch": epoch + 1, "train_loss": tl, "val_loss": vl})
        if vl < best - 1e-7:
            best, bad = vl, 0
            best_state = [p.detach().clone() for p in net.parameters()]
        else:
            bad += 1
            if bad >= cfg.patience:
                break
    if best_state is not None:
        with torch.no_grad():
            for p, q in zip(net.parameters(), best_state):
                p.copy_(q)
    lin = [m for m in net if isinstance(m, torch.nn.Linear)]
    weights = [m.weight.detach().numpy().copy() for m in lin]
    biases = [m.bias.detach().numpy().copy() for m in lin]
    scaling = {"x_mean": xm, "x_scale": xs, "y_mean": ym, "y_scale": ys}
    mlp = NumpyMLP(weights, biases, cfg.activation, scaling, cfg.inputs, "inverse", cfg.orientation_encoding)
    return mlp, {"weights": weights, "biases": biases, "scaling": scaling}, history


class HybridIK(InverseKinematics):
    """Calibrated analytical IK + learned residual (see the module docstring).

    Args:
        base: the fitted :class:`CalibratedAnalyticalIK`.
        residual: a NumpyMLP on raw inputs ``config.inputs`` -> residual rad (or None: zero).
        config: the residual's :class:`ResidualConfig`.
    """

    model_kind = MODEL_KIND

    def __init__(self, base: CalibratedAnalyticalIK, residual: Any, config: ResidualConfig,
                 raw: Mapping[str, Any] | None = None, history: list[dict[str, float]] | None = None,
                 workspace: Workspace | None = None) -> None:
        super().__init__(base.geometry, workspace if workspace is not None else base.workspace)
        self.base = base
        self.residual = residual
        self.config = config
        self._raw = raw
        self.history = history or []

    @property
    def payload_aware(self) -> bool:  # type: ignore[override]
        return self.config.payload_input

    @classmethod
    def fit_dataset(cls, geometry: NeckGeometry, dataset, *, split: str | None = "train",
                    config: ResidualConfig | None = None, offsets: str = "common",
                    base: CalibratedAnalyticalIK | None = None) -> "HybridIK":
        """Calibrate the analytical part, then train the residual, on ``split`` rows."""
        cfg = config or ResidualConfig()
        frame = dataset.frame if split is None else dataset.subset(split)
        if base is None:
            base = CalibratedAnalyticalIK.fit(geometry, frame["inclination_deg"].to_numpy(),
                                              frame["orientation_deg"].to_numpy(),
                                              frame[_MOTORS].to_numpy(), offsets=offsets)
            base.fit_info["dataset_manifest_hash"] = getattr(dataset, "manifest_hash", None)
        theta = frame[_MOTORS].to_numpy()
        pred = calibrated_motor_angles(np.deg2rad(frame["inclination_deg"].to_numpy()),
                                       np.deg2rad(frame["orientation_deg"].to_numpy()), base.params)
        x = frame[list(cfg.inputs)].to_numpy(float)
        mlp, raw, history = fit_residual_mlp(x, theta - pred, frame["pose_id"].to_numpy(), cfg)
        return cls(base, mlp, cfg, raw, history)

    def _motor_angles(self, alpha, beta, payload):
        out = calibrated_motor_angles(alpha, beta, self.base.params)
        if self.residual is not None:
            cols = [np.rad2deg(alpha), np.rad2deg(beta)]
            if self.config.payload_input:
                cols.append(payload)
            out = out + self.residual.predict(np.stack(cols, axis=1))
        return out

    def _describe_extra(self) -> dict[str, Any]:
        return {"base": self.base.params.to_dict(), "residual": self.config.to_dict()}

    @property
    def model_id(self) -> str:
        """Kind, neck and a SHA-256 over the calibration and the residual's weights."""
        import hashlib
        import json

        h = hashlib.sha256(json.dumps(self.base.params.to_dict(), sort_keys=True).encode())
        if self._raw is not None:
            for w, b in zip(self._raw["weights"], self._raw["biases"]):
                h.update(np.ascontiguousarray(w, float).tobytes())
                h.update(np.ascontiguousarray(b, float).tobytes())
        return f"{MODEL_KIND}:{self.geometry.name}:{h.hexdigest()[:12]}"

    @property
    def n_params(self) -> int:
        return (0 if self.residual is None else self.residual.n_params) + 7

    # -- model folder -----------------------------------------------------------------------
    def export(self, folder: str | Path, metrics: Mapping[str, Any] | None = None) -> Path:
        from neckid.models.folder import write_model_folder

        if self._raw is None:
            raise ConfigError("HybridIK.export: no raw residual weights (build with fit_dataset or load)")
        tensors = {}
        for i, (w, b) in enumerate(zip(self._raw["weights"], self._raw["biases"])):
            tensors[f"layers.{i}.weight"] = np.asarray(w, float)
            tensors[f"layers.{i}.bias"] = np.asarray(b, float)
        body = {"base": {"params": self.base.params.to_dict(), "fit": self.base.fit_info},
                "residual": self.config.to_dict(),
                "scaling": {k: np.asarray(v, float).tolist() for k, v in self._raw["scaling"].items()},
                "n_layers": len(self._raw["weights"])}
        return write_model_folder(folder, MODEL_KIND, body, tensors, self.geometry,
                                  dataset_manifest_hash=self.base.fit_info.get("dataset_manifest_hash"),
                                  metrics=metrics)

    @classmethod
    def load(cls, folder: str | Path, geometry: NeckGeometry | None = None) -> "HybridIK":
        from neckid.models.features import NumpyMLP
        from neckid.models.folder import check_geometry, read_model_folder
        from neckid.necks.presets import get_neck

        mf = read_model_folder(folder, geometry, required_keys=("base", "residual", "scaling"))
        if geometry is None:
            geometry = get_neck(mf.config["geometry"]["name"])
            check_geometry(mf.config, geometry, folder)
        cfg = ResidualConfig(**mf.config["residual"])
        n = int(mf.config["n_layers"])
        weights = [mf.tensors[f"layers.{i}.weight"] for i in range(n)]
        biases = [mf.tensors[f"layers.{i}.bias"] for i in range(n)]
        scaling = {k: np.asarray(v, float) for k, v in mf.config["scaling"].items()}
        base = CalibratedAnalyticalIK(geometry, CalibrationParams.from_dict(mf.config["base"]["params"]),
                                      fit_info=mf.config["base"].get("fit"))
        mlp = NumpyMLP(weights, biases, cfg.activation, scaling, cfg.inputs, "inverse",
                       cfg.orientation_encoding)
        return cls(base, mlp, cfg, {"weights": weights, "biases": biases, "scaling": scaling})


def _register() -> None:
    try:
        from neckid.models.registry import model_kinds, register_model_kind

        if MODEL_KIND not in model_kinds():
            register_model_kind(MODEL_KIND, "neckid.ik.hybrid:HybridIK.load")
    except ImportError:  # pragma: no cover
        pass


_register()


def _register_config_kind() -> None:
    try:
        from neckid.models.config_train import register_config_kind

        register_config_kind("hybrid", ("base", "residual"))
    except ImportError:  # pragma: no cover
        pass


_register_config_kind()


def train_hybrid_from_dict(data: Mapping[str, Any], dataset, geometry: NeckGeometry, *,
                           epochs: int | None = None) -> HybridIK:
    """Train a hybrid model from a train-config mapping with ``model.kind: hybrid``.

    Keys: ``model.base.offsets`` (none | common | per-motor), ``model.residual`` (the
    fields of :class:`ResidualConfig`), ``trainer.seed``. Trained on the dataset's
    ``train`` rows.
    """
    model = dict(data.get("model") or {})
    if model.get("kind") != "hybrid":
        raise ConfigError(f"model.kind: expected hybrid, got {model.get('kind')!r}")
    res = dict(model.get("residual") or {})
    seed = (data.get("trainer") or {}).get("seed")
    if seed is not None:
        res.setdefault("seed", seed)
    if epochs is not None:
        res["epochs"] = epochs
    known = set(ResidualConfig.__dataclass_fields__)
    bad = sorted(set(res) - known)
    if bad:
        raise ConfigError(f"model.residual.{bad[0]}: unknown key (known: {', '.join(sorted(known))})")
    cfg = ResidualConfig(**res)
    offsets = (model.get("base") or {}).get("offsets", "common")
    return HybridIK.fit_dataset(geometry, dataset, split="train", config=cfg, offsets=offsets)
