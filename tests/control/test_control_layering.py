"""neckid.control is layer 3: numpy and scipy, and only the neckid layers below it (and never
the twin or hardware it will drive: it works on any plant)."""

import ast
from pathlib import Path

import neckid.control

ALLOWED = {"neckid.control", "neckid.necks", "neckid.units", "neckid.errors", "neckid.configio",
           "neckid.schemas", "neckid.kinematics", "neckid.plant"}
THIRD_PARTY = {"numpy", "scipy", "matplotlib", "tqdm"}  # matplotlib and tqdm: plots only


def _imports(path: Path):
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0:
            yield node.module


def test_control_imports_only_lower_layers():
    root = Path(neckid.control.__file__).parent
    files = sorted(root.rglob("*.py"))
    assert len(files) >= 6
    for f in files:
        for name in _imports(f):
            top = name.split(".")[0]
            if top == "neckid":
                assert any(name == a or name.startswith(a + ".") for a in ALLOWED), (f.name, name)
            elif top not in {"__future__", "math", "dataclasses", "typing", "pathlib"}:
                assert top in THIRD_PARTY, (f.name, name)
