"""Model kinds: which loader turns a model folder into an :class:`InverseKinematics`.

Every model folder names its ``model_kind`` in ``config.json``;
:func:`load_model` dispatches on it. A kind is known when

* it is registered with :func:`register_model_kind` (a callable, or a lazy
  ``"module:attribute"`` string so that nothing heavy is imported early), or
* a module ``neckid/models/kind_<name>.py`` exists (``-`` in the kind becomes
  ``_``) that defines ``MODEL_KIND`` and ``load_folder(folder, geometry=None)``;
  it is discovered the first time a folder of that kind is loaded.

Built in (numpy only): ``mlp`` -> :meth:`neckid.ik.learned.LearnedIK.load`,
``calibrated-cc`` -> :meth:`neckid.ik.calibrated.CalibratedAnalyticalIK.load`,
``hybrid-cc`` -> :meth:`neckid.ik.hybrid.HybridIK.load`.
"""

from __future__ import annotations

import importlib
import json
from pathlib import Path
from typing import Any, Callable

from neckid.errors import NeckidError

__all__ = ["register_model_kind", "model_kinds", "loader_for", "load_model"]

Loader = Callable[..., Any]
_LOADERS: dict[str, Loader | str] = {
    "mlp": "neckid.ik.learned:LearnedIK.load",
    "calibrated-cc": "neckid.ik.calibrated:CalibratedAnalyticalIK.load",
    "hybrid-cc": "neckid.ik.hybrid:HybridIK.load",
}


def register_model_kind(kind: str, loader: Loader | str, *, replace: bool = False) -> None:
    """Register ``loader(folder, geometry=None) -> InverseKinematics`` for ``kind``.

    ``loader`` may be ``"package.module:attr.path"``, imported on first use.
    Registering a kind twice with different loaders needs ``replace=True``.
    """
    if not isinstance(kind, str) or not kind:
        raise ValueError(f"kind: expected a non-empty string, got {kind!r}")
    if kind in _LOADERS and _LOADERS[kind] != loader and not replace:
        raise ValueError(f"model kind {kind!r} is already registered ({_LOADERS[kind]!r})")
    _LOADERS[kind] = loader


def model_kinds() -> tuple[str, ...]:
    """The kinds registered so far (discoverable ``kind_*`` modules not included)."""
    return tuple(sorted(_LOADERS))


def _resolve(spec: str) -> Loader:
    module, _, attr = spec.partition(":")
    obj: Any = importlib.import_module(module)
    for part in attr.split("."):
        obj = getattr(obj, part)
    return obj


def loader_for(kind: str) -> Loader:
    """The loader of a kind, importing a lazy or discoverable module if needed."""
    if kind not in _LOADERS:
        name = f"neckid.models.kind_{kind.replace('-', '_')}"
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            raise NeckidError(f"unknown model_kind {kind!r} (known: {', '.join(model_kinds())})") from None
        if getattr(module, "MODEL_KIND", None) != kind or not hasattr(module, "load_folder"):
            raise NeckidError(f"{name} does not define MODEL_KIND = {kind!r} and load_folder()")
        _LOADERS.setdefault(kind, module.load_folder)
    loader = _LOADERS[kind]
    if isinstance(loader, str):
        loader = _resolve(loader)
        _LOADERS[kind] = loader
    return loader


def load_model(folder: str | Path, geometry=None):
    """Load any model folder as an :class:`~neckid.ik.base.InverseKinematics`.

    Args:
        folder: a model folder (``config.json`` naming its ``model_kind``).
        geometry: the neck it must serve (None: the neck the folder names); a
            folder for another neck is refused.

    Raises:
        NeckidError: no such folder, unknown kind, or the kind's loader refuses it.
    """
    folder = Path(folder)
    cfg = folder / "config.json"
    if not cfg.is_file():
        raise NeckidError(f"model folder {folder}: no config.json (not a model folder)")
    try:
        kind = json.loads(cfg.read_text()).get("model_kind")
    except (json.JSONDecodeError, AttributeError, UnicodeDecodeError):
        raise NeckidError(f"model folder {folder}: config.json is not a JSON object") from None
    if not isinstance(kind, str):
        raise NeckidError(f"model folder {folder}: config.json names no model_kind")
    return loader_for(kind)(folder, geometry=geometry)
