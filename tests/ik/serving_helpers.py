"""A LearnedIK of random weights and scaling, shared by the serving tests (a trained
net is not needed to test how a model is served)."""

import itertools

import numpy as np

from neckid.ik.encoding import encoded_names
from neckid.ik.learned import LearnedIK
from neckid.necks import get_neck

THESIS = get_neck("thesis-soft")


def random_learned(encoding, payload, activation="logistic", seed=0, **kwargs):
    """A (50, 50, 50) LearnedIK on the thesis neck, and the parts it was built from
    ``(weights, biases, scaling, architecture)``."""
    rng = np.random.default_rng(seed)
    inputs = ["inclination_deg", "orientation_deg"] + (["payload_kg"] if payload else [])
    k = len(encoded_names(inputs, encoding))
    sizes = [k, 50, 50, 50, 3]
    ws = [rng.normal(0, 1.5 / np.sqrt(a), (a, b)) for a, b in itertools.pairwise(sizes)]
    bs = [rng.normal(0, 0.5, b) for b in sizes[1:]]
    scaling = {"x_mean": rng.normal(0, 5, k), "x_scale": rng.uniform(1, 30, k),
               "y_mean": rng.normal(0, 0.3, 3), "y_scale": rng.uniform(0.1, 0.5, 3)}
    arch = {"direction": "inverse", "inputs": inputs, "orientation_encoding": encoding,
            "activation": activation, "hidden": sizes[1:-1]}
    ik = LearnedIK(arch, ws, bs, scaling, THESIS, "0" * 64, **kwargs)
    return ik, (ws, bs, scaling, arch)
