"""Helpers of the ensemble tests: small ``mlp`` model folders written with numpy alone.

The members share one base network and differ by a seeded perturbation of its weights,
as networks trained from different seeds differ; no training library is needed, so
the folder and serving tests run in milliseconds. (A plain module, not conftest.py.)
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from neckid.ik.domain import TrainingDomain
from neckid.ik.encoding import encoded_names
from neckid.ik.folder import write_model_folder

OUTPUTS = ["theta1_rad", "theta2_rad", "theta3_rad"]


def member_folder(folder: str | Path, geometry, seed: int, *, payload: bool = True,
                  inclination_deg=(5.0, 25.0), payload_kg=(0.0, 0.6), hidden=(8,),
                  perturbation: float = 0.1) -> Path:
    """An inverse ``mlp`` folder (tilt encoding, tanh) whose weights are a base network
    (seed 1234) plus ``perturbation`` x a seeded random one, with a training domain."""
    inputs = ["inclination_deg", "orientation_deg"] + (["payload_kg"] if payload else [])
    enc = list(encoded_names(inputs, "tilt"))
    sizes = [len(enc), *hidden, 3]
    base, own = np.random.default_rng(1234), np.random.default_rng(seed)
    tensors = {}
    for i, (a, b) in enumerate(itertools.pairwise(sizes)):
        tensors[f"layers.{i}.weight"] = (base.normal(0, 1 / np.sqrt(a), (b, a))
                                         + perturbation * own.normal(0, 1 / np.sqrt(a), (b, a)))
        tensors[f"layers.{i}.bias"] = base.normal(0, 0.1, b) + perturbation * own.normal(0, 0.1, b)
    body = {
        "architecture": {"direction": "inverse", "inputs": inputs, "outputs": OUTPUTS,
                         "orientation_encoding": "tilt", "encoded_inputs": enc,
                         "encoded_outputs": OUTPUTS, "hidden": list(hidden), "activation": "tanh"},
        "units": {**{n: "deg" for n in inputs[:2]}, **({"payload_kg": "kg"} if payload else {}),
                  **{n: "rad" for n in OUTPUTS}},
        "scaling": {"x_mean": [0.0] * len(enc), "x_scale": [20.0, 20.0] + ([0.5] if payload else []),
                    "y_mean": [0.2, -0.1, -0.1], "y_scale": [0.5, 0.5, 0.5]},
        "train_config": {"seed": seed},
    }
    dom = TrainingDomain(tuple(inclination_deg), tuple(payload_kg) if payload else None, (0.0, 350.0),
                         "f" * 64)
    return write_model_folder(folder, "mlp", body, tensors, geometry, training_domain=dom,
                              metrics={"rmse_deg": 1.0 + seed})


def member_folders(root: str | Path, geometry, seeds=(0, 1, 2), **kwargs) -> list[Path]:
    """One :func:`member_folder` per seed under ``root/src-<seed>``."""
    return [member_folder(Path(root) / f"src-{s}", geometry, s, **kwargs) for s in seeds]
