"""Reading YAML configs: one place for the file, syntax and validation errors.

Every config loader (necks, twin, trajectories, train, grid) reads a file,
parses it and builds a validated frozen dataclass; each error names the file,
then the key and the bad value (from the builder's ConfigError).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, TypeVar

import yaml

from neckid.errors import ConfigError

__all__ = ["load_yaml_config"]

T = TypeVar("T")


def load_yaml_config(path: str | Path, build: Callable[[Any], T]) -> T:
    """Parse the YAML file ``path`` and pass its content to ``build``.

    Raises:
        ConfigError: ``"<path>: cannot read (...)"``, ``"<path>: not valid YAML (...)"``
            or the builder's own ConfigError prefixed with the path.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({exc})") from None
    try:
        return build(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
