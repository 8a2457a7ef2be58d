"""Resumable training checkpoints: safetensors tensors + a JSON state, never pickle.

A checkpoint folder holds ``checkpoint.safetensors`` (model parameters and
buffers under ``model.``, the best weights so far under ``best.``, every
optimizer state tensor under ``optim.<param index>.<name>``, the shuffling
generator's state as ``rng.shuffle``) and ``checkpoint.json`` (epoch, history,
schedule and early-stopping counters, the optimizer's param groups, the
resolved config and the dataset manifest hash). Both are written to a temporary
name and renamed, so an interrupted save leaves the previous checkpoint intact.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save_file

from neckid.errors import ConfigError

__all__ = ["CHECKPOINT_VERSION", "save_checkpoint", "load_checkpoint", "checkpoint_exists"]

CHECKPOINT_VERSION = 2  # 2: the lr schedule is a torch scheduler state
_TENSORS, _STATE = "checkpoint.safetensors", "checkpoint.json"


def checkpoint_exists(folder: str | Path) -> bool:
    folder = Path(folder)
    return (folder / _TENSORS).is_file() and (folder / _STATE).is_file()


def save_checkpoint(folder: str | Path, *, model_state: dict[str, torch.Tensor],
                    best_state: dict[str, torch.Tensor] | None,
                    optimizer_state: dict[str, Any], rng_state: torch.Tensor,
                    state: dict[str, Any]) -> Path:
    """Write one checkpoint (see the module docstring); returns the folder."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    tensors: dict[str, torch.Tensor] = {}
    for k, v in model_state.items():
        tensors[f"model.{k}"] = v.detach().cpu().contiguous()
    for k, v in (best_state or {}).items():
        tensors[f"best.{k}"] = v.detach().cpu().contiguous()
    for idx, entries in optimizer_state["state"].items():
        for name, value in entries.items():
            if isinstance(value, torch.Tensor):
                tensors[f"optim.{idx}.{name}"] = value.detach().cpu().contiguous()
    tensors["rng.shuffle"] = rng_state.cpu().contiguous()
    groups = [{k: (list(v) if isinstance(v, tuple) else v) for k, v in g.items()}
              for g in optimizer_state["param_groups"]]
    doc = dict(state, checkpoint_version=CHECKPOINT_VERSION, optimizer_param_groups=groups,
               has_best=best_state is not None)
    tmp_t, tmp_s = folder / (_TENSORS + ".tmp"), folder / (_STATE + ".tmp")
    save_file(tensors, str(tmp_t))
    tmp_s.write_text(json.dumps(doc, indent=1, sort_keys=True, allow_nan=True) + "\n")
    os.replace(tmp_t, folder / _TENSORS)
    os.replace(tmp_s, folder / _STATE)
    return folder


def load_checkpoint(folder: str | Path) -> dict[str, Any]:
    """Read a checkpoint back: ``state`` (the JSON), ``model_state``, ``best_state``
    (or None), ``optimizer_state`` (a torch ``state_dict``) and ``rng_state``."""
    folder = Path(folder)
    if not checkpoint_exists(folder):
        raise ConfigError(f"checkpoint {folder}: no {_TENSORS} and {_STATE} there")
    state = json.loads((folder / _STATE).read_text())
    if state.get("checkpoint_version") != CHECKPOINT_VERSION:
        raise ConfigError(f"checkpoint {folder}: checkpoint_version {state.get('checkpoint_version')!r}, "
                          f"this neckid reads {CHECKPOINT_VERSION}")
    tensors = load_file(str(folder / _TENSORS))
    model_state = {k[6:]: v for k, v in tensors.items() if k.startswith("model.")}
    best = {k[5:]: v for k, v in tensors.items() if k.startswith("best.")}
    optim: dict[int, dict[str, torch.Tensor]] = {}
    for k, v in tensors.items():
        if k.startswith("optim."):
            _, idx, name = k.split(".", 2)
            optim.setdefault(int(idx), {})[name] = v
    groups = state.pop("optimizer_param_groups")
    for g in groups:
        if "betas" in g:
            g["betas"] = tuple(g["betas"])
    return {
        "state": state,
        "model_state": model_state,
        "best_state": best if state.get("has_best") else None,
        "optimizer_state": {"state": optim, "param_groups": groups},
        "rng_state": tensors["rng.shuffle"],
    }
