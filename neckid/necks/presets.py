"""Named neck presets: ``configs/necks/NAME.yaml``.

The configs folder is found, in order, from ``$NECKID_CONFIGS``; then inside the
installed package (``neckid/configs``, package data of the wheel: the top-level
``configs/`` folder shipped by ``setup.py``), through :mod:`importlib.resources`;
then beside the package (a source checkout or an editable install).
"""

from __future__ import annotations

import functools
import os
from importlib import resources
from pathlib import Path

from neckid.errors import ConfigError
from neckid.necks.geometry import NeckGeometry, load_geometry

__all__ = ["configs_dir", "list_necks", "get_neck"]


def configs_dir() -> Path:
    """The project's ``configs/`` folder (see the module docstring for the search order)."""
    env = os.environ.get("NECKID_CONFIGS")
    if env:
        path = Path(env)
    else:
        path = _packaged_configs() or Path(__file__).resolve().parents[2] / "configs"
    if not path.is_dir():
        raise ConfigError(
            f"configs folder not found at {path}: set NECKID_CONFIGS or reinstall neckid "
            "(the wheel ships its configs)"
        )
    return path


def _packaged_configs() -> Path | None:
    """``neckid/configs`` of an installed wheel, or None (a source tree has none)."""
    try:
        found = resources.files("neckid") / "configs"
    except ModuleNotFoundError:  # pragma: no cover - neckid is being imported
        return None
    # wheels install unzipped, so the resource is a real folder on disk
    path = Path(str(found))
    return path if (path / "necks").is_dir() else None


def list_necks() -> list[str]:
    """Names of the neck presets, sorted."""
    return sorted(p.stem for p in (configs_dir() / "necks").glob("*.yaml"))


@functools.lru_cache(maxsize=64)
def _load_cached(path: str, mtime: float) -> NeckGeometry:
    return load_geometry(path)


def get_neck(name_or_path: str | Path | NeckGeometry) -> NeckGeometry:
    """A preset by name (``"teo"``), a YAML path, or a geometry passed through."""
    if isinstance(name_or_path, NeckGeometry):
        return name_or_path
    text = str(name_or_path)
    if text.endswith((".yaml", ".yml")) or os.sep in text:
        path = Path(text)
    else:
        path = configs_dir() / "necks" / f"{text}.yaml"
        if not path.is_file():
            raise ConfigError(
                f"unknown neck {text!r}: known necks are {', '.join(list_necks())}"
            )
    if not path.is_file():
        raise ConfigError(f"neck file {str(path)!r} does not exist")
    geometry = _load_cached(str(path.resolve()), path.stat().st_mtime)
    if path.parent == configs_dir() / "necks" and geometry.name != path.stem:
        raise ConfigError(f"{path}: name: must equal the file name {path.stem!r}, got {geometry.name!r}")
    return geometry
