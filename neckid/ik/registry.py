"""The model kinds neckid serves, and the one way to load a model.

:data:`MODEL_KINDS` is a literal table, the only place that maps a folder's
``model_kind`` to the class that serves it: nothing registers itself when it is
imported, so which kinds exist never depends on what was imported before.
Every class is numpy-only inference (training lives in :mod:`neckid.models`).

:func:`load_model` loads any model folder; :func:`resolve_ik` is what the CLI's
``--ik`` / ``--model`` options mean: ``analytical`` (or nothing) or a folder.
"""

from __future__ import annotations

from pathlib import Path

from neckid.errors import InputError
from neckid.ik.analytical import analytical_ik
from neckid.ik.base import InverseKinematics
from neckid.ik.calibrated import CalibratedAnalyticalIK
from neckid.ik.ensemble import EnsembleIK
from neckid.ik.folder import read_model_folder
from neckid.ik.hybrid import HybridIK
from neckid.ik.learned import LearnedIK

__all__ = ["MODEL_KINDS", "model_kinds", "load_model", "resolve_ik"]

#: ``model_kind`` of a folder -> the class whose ``from_folder`` serves it.
MODEL_KINDS: dict[str, type[InverseKinematics]] = {
    "mlp": LearnedIK,
    "calibrated-cc": CalibratedAnalyticalIK,
    "hybrid-cc": HybridIK,
    "ensemble": EnsembleIK,
}


def model_kinds() -> tuple[str, ...]:
    """The kinds a model folder may name, sorted."""
    return tuple(sorted(MODEL_KINDS))


def load_model(folder: str | Path, geometry=None, **kwargs) -> InverseKinematics:
    """Load any model folder as an :class:`~neckid.ik.base.InverseKinematics`.

    Args:
        folder: a model folder (``config.json`` naming its ``model_kind``).
        geometry: the neck it must serve (None: the neck stored in the folder);
            a folder for another neck or another geometry is refused.
        kwargs: passed to the kind's loader (``batch_dtype`` for ``mlp``, and for the
            ``mlp`` members of an ``ensemble``).

    Raises:
        ModelFolderError: no such folder, unknown kind or version, a schema
            violation, a checksum mismatch or another neck.
    """
    mf = read_model_folder(folder, geometry)
    return MODEL_KINDS[mf.model_kind].from_folder(mf, geometry, **kwargs)


def resolve_ik(spec: str | Path | None, geometry) -> InverseKinematics:
    """The IK a CLI option names: ``None`` or ``"analytical"`` -> the analytical model of
    ``geometry``; a folder -> :func:`load_model` for that geometry.

    Raises:
        InputError: ``spec`` is neither ``analytical`` nor a folder.
        ModelFolderError: the folder is refused (see :func:`load_model`).
    """
    if spec is None or str(spec) == "analytical":
        return analytical_ik(geometry)
    if not Path(spec).is_dir():
        raise InputError(f"{str(spec)!r}: expected 'analytical' or a model folder")
    return load_model(spec, geometry=geometry)
