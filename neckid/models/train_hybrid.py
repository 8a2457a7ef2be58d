"""Training of the hybrid IK (:class:`neckid.ik.hybrid.HybridIK`): calibrate, then fit the residual.

First the calibrated constant-curvature model is fitted to the training rows
(:meth:`neckid.ik.calibrated.CalibratedAnalyticalIK.fit`); then a small MLP is
trained on the residual motor angles theta_measured - theta_calibrated, with
torch (Adam, float64). The residual's last layer starts at zero, so training
starts from the calibrated model exactly; an L2 penalty shrinks it and a grouped
validation fold (whole poses, ``pose_id``) early-stops it, so where the data
say nothing the model falls back to the calibrated one.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

import numpy as np

from neckid.configio import validate_config
from neckid.errors import ConfigError
from neckid.ik.calibrated import CalibratedAnalyticalIK, calibrated_motor_angles
from neckid.ik.domain import TrainingDomain
from neckid.ik.encoding import encode_columns
from neckid.ik.hybrid import HybridIK, ResidualConfig, ResidualNet
from neckid.models.features import fit_scaling
from neckid.necks.geometry import NeckGeometry

__all__ = ["fit_residual_mlp", "fit_hybrid", "train_hybrid_from_dict"]

_MOTORS = ["theta1_rad", "theta2_rad", "theta3_rad"]


def fit_residual_mlp(x: np.ndarray, r: np.ndarray, groups: np.ndarray,
                     cfg: ResidualConfig) -> tuple[ResidualNet, list[dict[str, float]]]:
    """Train the residual MLP: raw inputs (n, k) in dataset units -> residuals (n, 3) rad.

    A grouped fold of ``val_fraction`` of the poses (``groups``) early-stops the
    training; the best weights are kept. Returns the :class:`ResidualNet` and the
    loss history.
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

    from neckid.models.model_mlp import ACTIVATION_MODULES

    z = encode_columns(x, cfg.inputs, cfg.orientation_encoding)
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
    act = ACTIVATION_MODULES[cfg.activation]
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
    weights = [m.weight.detach().numpy().T.copy() for m in lin]  # x @ W + b layout
    biases = [m.bias.detach().numpy().copy() for m in lin]
    scaling = {"x_mean": xm, "x_scale": xs, "y_mean": ym, "y_scale": ys}
    return ResidualNet(weights, biases, scaling), history


def fit_hybrid(geometry: NeckGeometry, dataset, *, split: str | None = "train",
               config: ResidualConfig | None = None, offsets: str = "common",
               base: CalibratedAnalyticalIK | None = None) -> HybridIK:
    """Calibrate the analytical part, then train the residual, on the ``split`` rows."""
    cfg = config or ResidualConfig()
    frame = dataset.frame if split is None else dataset.subset(split)
    if base is None:
        base = CalibratedAnalyticalIK.fit(geometry, frame["inclination_deg"].to_numpy(),
                                          frame["orientation_deg"].to_numpy(),
                                          frame[_MOTORS].to_numpy(), offsets=offsets)
    domain = TrainingDomain.from_samples(
        frame["inclination_deg"].to_numpy(), frame["orientation_deg"].to_numpy(),
        frame["payload_kg"].to_numpy() if cfg.payload_input else None,
        getattr(dataset, "manifest_hash", None))
    base.training_domain = domain
    theta = frame[_MOTORS].to_numpy()
    pred = calibrated_motor_angles(np.deg2rad(frame["inclination_deg"].to_numpy()),
                                   np.deg2rad(frame["orientation_deg"].to_numpy()), base.params)
    x = frame[list(cfg.inputs)].to_numpy(float)
    net, history = fit_residual_mlp(x, theta - pred, frame["pose_id"].to_numpy(), cfg)
    return HybridIK(base, net, cfg, history, training_domain=domain)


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
    try:
        cfg = validate_config(ResidualConfig, res)
    except ConfigError as exc:
        raise ConfigError(f"model.residual.{exc}") from None
    offsets = (model.get("base") or {}).get("offsets", "common")
    return fit_hybrid(geometry, dataset, split="train", config=cfg, offsets=offsets)
