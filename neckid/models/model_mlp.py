"""The torch MLP of thesis Chapter 5, with its encoding and scaling inside.

:class:`NeckMLP` maps raw inputs in dataset units (e.g. inclination and
orientation in deg) to raw outputs (motor angles in rad): it encodes the
orientation (raw degrees or sin/cos), standardises with the training data's
mean and scale (buffers, saved with the weights), runs the hidden layers
(tanh, ELU, logistic or ReLU; Equations 5.1-5.3) and a linear output layer, and
undoes the output scaling. Training works on the scaled tensors through
:meth:`NeckMLP.forward_scaled`.

Initialisation follows scikit-learn's MLPRegressor (Glorot uniform, bound
sqrt(6 / (fan_in + fan_out)), sqrt(2 / ...) for logistic), so the torch and
sklearn backends start from the same distribution.
"""

from __future__ import annotations

import copy
import math
from typing import Any, Mapping, Sequence

import numpy as np
import torch
from torch import nn

from neckid.errors import ConfigError
from neckid.models.config_train import ModelConfig
from neckid.models.features import (
    ACTIVATIONS,
    encoded_input_names,
    encoded_output_names,
    output_names,
)

__all__ = ["ACTIVATION_MODULES", "NeckMLP", "StackedMLP", "architecture_from_config", "build_model"]

#: Hidden-layer activations (thesis Section 5.2.2); ELU with alpha = 1 (Eq. 5.2).
ACTIVATION_MODULES: dict[str, type[nn.Module]] = {
    "tanh": nn.Tanh, "elu": nn.ELU, "logistic": nn.Sigmoid, "relu": nn.ReLU,
}
_DTYPES = {"float64": torch.float64, "float32": torch.float32}


def architecture_from_config(model: ModelConfig) -> dict[str, Any]:
    """The architecture a model folder records: names, encoding, sizes, activation."""
    inputs = tuple(model.inputs or ())
    return {
        "direction": model.direction,
        "inputs": list(inputs),
        "outputs": list(output_names(model.direction)),
        "orientation_encoding": model.orientation_encoding,
        "encoded_inputs": list(encoded_input_names(inputs, model.orientation_encoding)),
        "encoded_outputs": list(encoded_output_names(model.direction, model.orientation_encoding)),
        "hidden": list(model.hidden_sizes),
        "activation": model.activation,
        "family": model.family,
        "depth": model.depth,
    }


class NeckMLP(nn.Module):
    """An MLP with its feature encoding and standardisation stored inside.

    Args:
        architecture: as from :func:`architecture_from_config` (keys ``inputs``,
            ``outputs``, ``direction``, ``orientation_encoding``, ``encoded_inputs``,
            ``encoded_outputs``, ``hidden``, ``activation``).
        dtype: ``torch.float64`` (default; the numpy server computes in float64)
            or ``torch.float32``.
    """

    def __init__(self, architecture: Mapping[str, Any], dtype: torch.dtype = torch.float64) -> None:
        super().__init__()
        act = architecture["activation"]
        if act not in ACTIVATIONS:
            raise ConfigError(f"activation: expected one of {', '.join(ACTIVATIONS)}; got {act!r}")
        self.architecture = dict(architecture)
        n_in = len(architecture["encoded_inputs"])
        n_out = len(architecture["encoded_outputs"])
        sizes = [n_in, *architecture["hidden"], n_out]
        self.layers = nn.ModuleList(
            nn.Linear(a, b, dtype=dtype) for a, b in zip(sizes[:-1], sizes[1:]))
        self.act = ACTIVATION_MODULES[act]()
        self.register_buffer("x_mean", torch.zeros(n_in, dtype=dtype))
        self.register_buffer("x_scale", torch.ones(n_in, dtype=dtype))
        self.register_buffer("y_mean", torch.zeros(n_out, dtype=dtype))
        self.register_buffer("y_scale", torch.ones(n_out, dtype=dtype))
        self._orientation_col = (list(architecture["inputs"]).index("orientation_deg")
                                 if "orientation_deg" in architecture["inputs"] else None)

    # -- initialisation and scaling ----------------------------------------------------------
    def reset_parameters(self, generator: torch.Generator | None = None) -> None:
        """Glorot-uniform weights and biases as scikit-learn's MLPRegressor draws them."""
        factor = 2.0 if self.architecture["activation"] == "logistic" else 6.0
        with torch.no_grad():
            for layer in self.layers:
                bound = math.sqrt(factor / (layer.in_features + layer.out_features))
                layer.weight.uniform_(-bound, bound, generator=generator)
                layer.bias.uniform_(-bound, bound, generator=generator)

    def set_scaling(self, x_mean: np.ndarray, x_scale: np.ndarray,
                    y_mean: np.ndarray, y_scale: np.ndarray) -> None:
        """Store the standardisation of the encoded inputs and outputs (from training data)."""
        for name, value in (("x_mean", x_mean), ("x_scale", x_scale),
                            ("y_mean", y_mean), ("y_scale", y_scale)):
            buf = getattr(self, name)
            buf.copy_(torch.as_tensor(np.asarray(value, dtype=np.float64), dtype=buf.dtype))

    def scaling(self) -> dict[str, list[float]]:
        return {k: getattr(self, k).detach().cpu().double().tolist()
                for k in ("x_mean", "x_scale", "y_mean", "y_scale")}

    @property
    def n_params(self) -> int:
        return int(sum(p.numel() for p in self.parameters()))

    # -- forward passes ---------------------------------------------------------------------------
    def forward_scaled(self, z: torch.Tensor) -> torch.Tensor:
        """Standardised features (n, k_in) to standardised outputs (n, k_out)."""
        last = len(self.layers) - 1
        for i, layer in enumerate(self.layers):
            z = layer(z)
            if i < last:
                z = self.act(z)
        return z

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Raw inputs (n, len(inputs)) to encoded, unscaled features."""
        j = self._orientation_col
        if j is None:
            return x
        ori = x[:, j]
        if self.architecture["orientation_encoding"] == "tilt":  # mirrors neckid.ik.encoding
            r = torch.deg2rad(torch.remainder(ori, 360.0))
            inc = x[:, j - 1]
            return torch.cat([x[:, :j - 1], (inc * torch.cos(r))[:, None],
                              (inc * torch.sin(r))[:, None], x[:, j + 1:]], dim=1)
        if self.architecture["orientation_encoding"] == "sincos":
            r = torch.deg2rad(ori)
            return torch.cat([x[:, :j], torch.sin(r)[:, None], torch.cos(r)[:, None],
                              x[:, j + 1:]], dim=1)
        return torch.cat([x[:, :j], torch.remainder(ori, 360.0)[:, None], x[:, j + 1:]], dim=1)

    def decode(self, t: torch.Tensor) -> torch.Tensor:
        if (self.architecture["direction"] == "forward"
                and self.architecture["orientation_encoding"] == "tilt"):
            ori = torch.remainder(torch.rad2deg(torch.atan2(t[:, 1], t[:, 0])), 360.0)
            return torch.stack([torch.hypot(t[:, 0], t[:, 1]), ori], dim=1)
        if (self.architecture["direction"] == "forward"
                and self.architecture["orientation_encoding"] == "sincos"):
            ori = torch.remainder(torch.rad2deg(torch.atan2(t[:, 1], t[:, 2])), 360.0)
            return torch.stack([t[:, 0], ori], dim=1)
        return t

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Raw inputs (n, len(inputs)) in dataset units to raw outputs (n, len(outputs))."""
        z = (self.encode(x) - self.x_mean) / self.x_scale
        return self.decode(self.forward_scaled(z) * self.y_scale + self.y_mean)

    def numpy_layers(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Weights (n_out, n_in) and biases as float64 numpy arrays."""
        ws = [layer.weight.detach().cpu().double().numpy().copy() for layer in self.layers]
        bs = [layer.bias.detach().cpu().double().numpy().copy() for layer in self.layers]
        return ws, bs

    @classmethod
    def from_numpy(cls, architecture: Mapping[str, Any], weights: Sequence[np.ndarray],
                   biases: Sequence[np.ndarray], scaling: Mapping[str, Any],
                   dtype: torch.dtype = torch.float64) -> "NeckMLP":
        """Rebuild a module from numpy weights and scaling (e.g. from a model folder)."""
        model = cls(architecture, dtype=dtype)
        with torch.no_grad():
            for layer, w, b in zip(model.layers, weights, biases):
                if tuple(layer.weight.shape) != tuple(np.shape(w)):
                    raise ConfigError(
                        f"weights: layer of shape {tuple(np.shape(w))}, the architecture needs "
                        f"{tuple(layer.weight.shape)}")
                layer.weight.copy_(torch.as_tensor(np.asarray(w, dtype=np.float64)))
                layer.bias.copy_(torch.as_tensor(np.asarray(b, dtype=np.float64)))
        model.set_scaling(scaling["x_mean"], scaling["x_scale"], scaling["y_mean"], scaling["y_scale"])
        return model


def build_model(model: ModelConfig, dtype: str = "float64",
                generator: torch.Generator | None = None) -> NeckMLP:
    """An initialised :class:`NeckMLP` for a model config (scaling still identity)."""
    if model.kind != "mlp":
        raise ConfigError(f"model.kind: build_model builds 'mlp', got {model.kind!r}")
    net = NeckMLP(architecture_from_config(model), dtype=_DTYPES[dtype])
    net.reset_parameters(generator)
    return net


def _elu_(a: torch.Tensor) -> torch.Tensor:
    return torch.nn.functional.elu_(a)


#: In-place activations of the stacked training path, and each one's derivative
#: written in terms of its output y (ELU with alpha = 1: y + 1 = exp(x) for x <= 0).
_INPLACE = {"tanh": torch.Tensor.tanh_, "elu": _elu_, "logistic": torch.Tensor.sigmoid_,
            "relu": torch.Tensor.relu_}


def _times_derivative_(delta: torch.Tensor, y: torch.Tensor, activation: str) -> None:
    """``delta *= f'(x)`` in place, from the layer's output ``y = f(x)``: torch's own
    derivative kernels (those autograd runs), one pass each."""
    aten = torch.ops.aten
    if activation == "tanh":
        aten.tanh_backward.grad_input(delta, y, grad_input=delta)
    elif activation == "logistic":
        aten.sigmoid_backward.grad_input(delta, y, grad_input=delta)
    elif activation == "relu":
        delta.mul_(y > 0)
    else:                                      # elu, alpha 1, from its result: y + 1 where y <= 0
        aten.elu_backward.grad_input(delta, 1.0, 1, 1, True, y, grad_input=delta)


class StackedMLP(nn.Module):
    """G networks of one depth as one batched module (``torch.baddbmm``), for training
    many configs at once (the family study of thesis Section 5.4.2).

    Layer ``i`` of every network is a slice of one (G, fan_in, fan_out) weight tensor,
    zero-padded to the widest network at that depth. A padded unit stays exactly
    zero through training: its pre-activation is 0, every activation here maps 0
    to 0, its outgoing weights are 0, so all its gradients are 0 and Adam or SGD
    leave it at 0 (weight decay of 0 is 0). Each network therefore computes what
    it would alone, up to the rounding of the longer dot products. Networks may
    differ in activation: the stack is ordered so that equal activations form
    contiguous blocks (``order``: stack row -> the index of the network given).

    All parameters are one flat (G, n) tensor ``flat`` (every layer's weights, then
    every layer's biases); ``weights`` and ``biases`` are views of it. The optimizers
    used here (Adam, SGD) are elementwise, so one flat tensor updates as the
    per-layer tensors would, in a few operations. :meth:`loss_and_grad` is the
    training step's forward and backward pass written out (in-place activations,
    no autograd graph), :meth:`forward_scaled` the differentiable forward pass.

    Args:
        nets: initialised :class:`NeckMLP` s with the same depth, inputs and
            outputs (their weights are copied in).
    """

    def __init__(self, nets: Sequence[NeckMLP]) -> None:
        super().__init__()
        if not nets:
            raise ConfigError("StackedMLP: no networks to stack")
        depth = {len(n.layers) for n in nets}
        io = {(n.layers[0].in_features, n.layers[-1].out_features) for n in nets}
        if len(depth) != 1 or len(io) != 1:
            raise ConfigError("StackedMLP: the networks differ in depth, inputs or outputs")
        acts = [n.architecture["activation"] for n in nets]
        widths = {tuple(n.architecture["hidden"]) for n in nets}
        if len(widths) > 1 and "logistic" in acts:
            # sigmoid(0) = 1/2: a padded logistic unit would not stay silent
            raise ConfigError("StackedMLP: logistic networks stack only with equal widths")
        self.order = sorted(range(len(nets)), key=lambda g: acts[g])
        ordered = [nets[g] for g in self.order]
        self.architectures = [dict(nets[g].architecture) for g in self.order]
        self.blocks: list[tuple[int, int, nn.Module]] = []
        for g, net in enumerate(ordered):
            a = net.architecture["activation"]
            if self.blocks and ordered[self.blocks[-1][0]].architecture["activation"] == a:
                self.blocks[-1] = (self.blocks[-1][0], g + 1, self.blocks[-1][2])
            else:
                self.blocks.append((g, g + 1, ACTIVATION_MODULES[a]()))
        self._act_names = [ordered[s].architecture["activation"] for s, _, _ in self.blocks]
        p = next(nets[0].parameters())
        n_layers = len(ordered[0].layers)
        self.fan_in = [max(n.layers[i].in_features for n in ordered) for i in range(n_layers)]
        self.fan_out = [max(n.layers[i].out_features for n in ordered) for i in range(n_layers)]
        self._w_at, at = [], 0
        for a, b in zip(self.fan_in, self.fan_out):
            self._w_at.append((at, a, b))
            at += a * b
        self.n_weights = at
        self._b_at = []
        for b in self.fan_out:
            self._b_at.append((at, b))
            at += b
        G = len(ordered)
        self.flat = nn.Parameter(torch.zeros(G, at, dtype=p.dtype, device=p.device))
        with torch.no_grad():
            W, B = self.weights, self.biases
            for g, net in enumerate(ordered):
                for i, layer in enumerate(net.layers):
                    W[i][g, :layer.in_features, :layer.out_features] = layer.weight.T
                    B[i][g, 0, :layer.out_features] = layer.bias
        self._templates = ordered

    @property
    def n_networks(self) -> int:
        return len(self.order)

    def _views(self, t: torch.Tensor,
               cached: bool = False) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        if not cached:
            return ([t[:, o:o + a * b].view(-1, a, b) for o, a, b in self._w_at],
                    [t[:, o:o + b].view(-1, 1, b) for o, b in self._b_at])
        # graph-free paths only: kept while the storage is the same (optimizers update
        # it in place); building 2 x depth views costs a tenth of a depth-20 step
        key = (t.data_ptr(), tuple(t.shape), t.dtype, t.device)
        cache = self.__dict__.setdefault("_view_cache", {})
        hit = cache.get(key)
        if hit is None or hit[0] is not t:
            if len(cache) > 4:
                cache.clear()
            hit = cache[key] = (t, [t[:, o:o + a * b].view(-1, a, b) for o, a, b in self._w_at],
                                [t[:, o:o + b].view(-1, 1, b) for o, b in self._b_at])
        return hit[1], hit[2]

    @property
    def weights(self) -> list[torch.Tensor]:
        """Layer ``i``'s weights, (G, fan_in, fan_out) views of ``flat``."""
        return self._views(self.flat)[0]

    @property
    def biases(self) -> list[torch.Tensor]:
        """Layer ``i``'s biases, (G, 1, fan_out) views of ``flat``."""
        return self._views(self.flat)[1]

    def _act(self, a: torch.Tensor) -> torch.Tensor:
        if len(self.blocks) == 1:
            return self.blocks[0][2](a)
        return torch.cat([fn(a[s:e]) for s, e, fn in self.blocks], dim=0)

    def _act_(self, a: torch.Tensor) -> None:
        for (s, e, _), name in zip(self.blocks, self._act_names):
            _INPLACE[name](a if len(self.blocks) == 1 else a[s:e])

    def forward_scaled(self, z: torch.Tensor) -> torch.Tensor:
        """Standardised features, (n, k_in) shared by all or (G, n, k_in), to (G, n, k_out)."""
        last = len(self._w_at) - 1
        a = z
        for i, (W, b) in enumerate(zip(self.weights, self.biases)):
            a = torch.matmul(a, W) + b if a.dim() == 2 else torch.baddbmm(b, a, W)
            if i < last:
                a = self._act(a)
        return a

    def _forward_(self, z: torch.Tensor, keep: bool) -> list[torch.Tensor]:
        """The forward pass without a graph (in-place activations); every layer's
        output when ``keep``, else only the last."""
        G = self.n_networks
        W, B = self._views(self.flat, cached=True)
        a = z.expand(G, *z.shape) if z.dim() == 2 else z
        outs = [a]
        last = len(W) - 1
        for i in range(len(W)):
            a = torch.baddbmm(B[i], a, W[i])
            if i < last:
                self._act_(a)
            outs.append(a) if keep else None
        return outs if keep else [a]

    def predict_scaled(self, z: torch.Tensor) -> torch.Tensor:
        """:meth:`forward_scaled` without autograd (in-place activations): (G, n, k_out)."""
        with torch.no_grad():
            return self._forward_(z, keep=False)[-1]

    def loss_and_grad(self, z: torch.Tensor, t: torch.Tensor, weight_decay: float) -> torch.Tensor:
        """One batch: each network's MSE on ``t`` (G,), and in ``flat.grad`` the gradient
        of ``sum_g mse_g + weight_decay / n * ||W_g||^2`` (:func:`neckid.models.trainer.train_step`'s
        loss), computed by hand: the chain rule through the layers, in place, as
        autograd would compute it (the same products, in another order: equal to rounding).
        """
        with torch.no_grad():
            W, _ = self._views(self.flat, cached=True)
            acts = self._forward_(z, keep=True)
            n, k = t.shape[-2], t.shape[-1]
            delta = acts[-1].sub_(t)                           # (G, n, k), the error
            mse = torch.linalg.vecdot(delta.flatten(1), delta.flatten(1)).div_(n * k)
            delta.mul_(2.0 / (n * k))                          # d mse / d prediction
            grad = self.flat.grad
            if grad is None or grad.shape != self.flat.shape:
                grad = self.flat.grad = torch.empty_like(self.flat)
            GW, GB = self._views(grad, cached=True)
            torch.mul(self.flat[:, :self.n_weights], 2.0 * weight_decay / n, out=grad[:, :self.n_weights])
            for i in range(len(W) - 1, -1, -1):
                GW[i].baddbmm_(acts[i].transpose(1, 2), delta)
                torch.sum(delta, dim=1, keepdim=True, out=GB[i])
                if i > 0:
                    delta = torch.bmm(delta, W[i].transpose(1, 2))
                    y = acts[i]
                    for (s, e, _), name in zip(self.blocks, self._act_names):
                        one = len(self.blocks) == 1
                        _times_derivative_(delta if one else delta[s:e], y if one else y[s:e], name)
            return mse

    def unstack(self) -> list[NeckMLP]:
        """The networks, in the order they were given, each with its own widths and scaling."""
        out: list[NeckMLP | None] = [None] * self.n_networks
        W, B = self.weights, self.biases
        for g, template in enumerate(self._templates):
            net = copy.deepcopy(template)
            with torch.no_grad():
                for i, layer in enumerate(net.layers):
                    layer.weight.copy_(W[i][g, :layer.in_features, :layer.out_features].T)
                    layer.bias.copy_(B[i][g, 0, :layer.out_features])
            out[self.order[g]] = net
        return out  # type: ignore[return-value]
