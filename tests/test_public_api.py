"""Every name a package lists in ``__all__`` exists (scikit-learn's habit)."""

import importlib
import pkgutil

import pytest

import neckid

# Optional back-ends whose import needs an extra; their own tests cover them.
_OPTIONAL = {"neckid.search.dask_backend", "neckid.models.onnx_export"}


def _modules():
    names = ["neckid"]
    for info in pkgutil.walk_packages(neckid.__path__, prefix="neckid."):
        names.append(info.name)
    return sorted(n for n in names if n not in _OPTIONAL)


@pytest.mark.parametrize("name", _modules())
def test_all_names_exist(name):
    module = importlib.import_module(name)
    listed = getattr(module, "__all__", None)
    if name.startswith("neckid.cli.cmd_") or name.endswith("__main__"):
        return
    assert listed is not None, f"{name} has no __all__"
    missing = [n for n in listed if not hasattr(module, n)]
    assert not missing, f"{name}.__all__ lists missing names {missing}"
    assert len(set(listed)) == len(listed), f"{name}.__all__ has duplicates"
