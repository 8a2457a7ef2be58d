"""The package layering of neckid, checked on the source with ``ast``.

Each package may import only packages of its own layer or below (the layer table
below); serving (``neckid.ik``) therefore never reaches training (``models``),
the grid search, the reports or the twin, not even inside a function. The
package graph (module-level and function-level imports together) must have no
cycle. ``datasets`` may use the IK and the twin to build data, but only inside
the functions that do so, so that reading a dataset stays light.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import neckid

ROOT = Path(neckid.__file__).resolve().parent

#: Layer of every top-level package or module of neckid; an import may only point
#: to the same layer or a lower one.
LAYERS: dict[str, int] = {
    "necks": 0, "units": 0, "errors": 0, "configio": 0, "schemas": 0, "outputs": 0, "csvio": 0,
    "argtypes": 0,
    "kinematics": 1,
    "ik": 2, "plant": 2, "trajectories": 2,
    "twin": 3, "hardware": 3, "control": 3, "logs": 3,
    "datasets": 4,
    "models": 5,
    "report": 6, "search": 6,
    "cli": 7, "bench": 7, "pipeline": 7,
}
#: (importer, imported) pairs allowed inside functions only.
MODULE_LEVEL_FORBIDDEN = {("datasets", "ik"), ("datasets", "twin")}


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _package_of(module: str) -> str | None:
    """``neckid.ik.learned`` -> ``ik``; the root package and foreign modules -> None."""
    parts = module.split(".")
    if parts[0] != "neckid" or len(parts) < 2:
        return None
    return parts[1]


def _resolve_relative(module: str, is_package: bool, level: int, target: str | None) -> str:
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (level - 1)] if level > 1 else base
    return ".".join(base + ([target] if target else []))


def _imports(path: Path) -> list[tuple[str, int, bool]]:
    """Every neckid module ``path`` imports: (module, line, at module level)."""
    module = _module_name(path)
    is_package = path.name == "__init__.py"
    tree = ast.parse(path.read_text(), filename=str(path))
    found: list[tuple[str, int, bool]] = []

    def visit(node: ast.AST, top: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inner = top and not isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                found.extend((a.name, child.lineno, top) for a in child.names)
            elif isinstance(child, ast.ImportFrom):
                base = (_resolve_relative(module, is_package, child.level, child.module)
                        if child.level else (child.module or ""))
                if base == "neckid":  # from neckid import ik -> neckid.ik
                    found.extend((f"neckid.{a.name}", child.lineno, top) for a in child.names)
                else:
                    found.append((base, child.lineno, top))
            elif (isinstance(child, ast.Call) and child.args
                  and isinstance(child.args[0], ast.Constant) and isinstance(child.args[0].value, str)
                  and ((isinstance(child.func, ast.Attribute) and child.func.attr == "import_module")
                       or (isinstance(child.func, ast.Name)
                           and child.func.id in ("import_module", "__import__")))):
                found.append((child.args[0].value, child.lineno, top))
            visit(child, inner)

    visit(tree, True)
    return [(m, line, top) for m, line, top in found if m.split(".")[0] == "neckid"]


def _sources() -> list[Path]:
    return sorted(ROOT.rglob("*.py"))


def _edges():
    for path in _sources():
        src = _package_of(_module_name(path))
        if src is None:
            continue
        for target, line, top in _imports(path):
            dst = _package_of(target)
            if dst is None or dst == src:
                continue
            yield path, line, src, dst, top


def layering_violations() -> list[str]:
    out = []
    for path, line, src, dst, top in _edges():
        rel = path.relative_to(ROOT.parent)
        for name in (src, dst):
            if name not in LAYERS:
                out.append(f"{rel}:{line}: package {name!r} has no layer in LAYERS")
        if src not in LAYERS or dst not in LAYERS:
            continue
        if LAYERS[dst] > LAYERS[src]:
            out.append(f"{rel}:{line}: {src} (layer {LAYERS[src]}) imports {dst} "
                       f"(layer {LAYERS[dst]}){'' if top else ' inside a function'}")
        elif top and (src, dst) in MODULE_LEVEL_FORBIDDEN:
            out.append(f"{rel}:{line}: {src} imports {dst} at module level (only inside functions)")
    return sorted(set(out))


def package_cycles() -> list[list[str]]:
    """Cycles of the package graph (Tarjan's strongly connected components of size > 1)."""
    graph: dict[str, set[str]] = {}
    for _, _, src, dst, _ in _edges():
        graph.setdefault(src, set()).add(dst)
        graph.setdefault(dst, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    sccs: list[list[str]] = []

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                sccs.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return sccs


def test_no_import_points_up_the_layers():
    bad = layering_violations()
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_no_package_level_cycle():
    cycles = package_cycles()
    assert not cycles, f"package cycles: {cycles}"


# -- the checker itself must catch what it is for -----------------------------------------------
def test_checker_sees_function_level_and_relative_imports(tmp_path):
    pkg = tmp_path / "neckid"
    (pkg / "ik").mkdir(parents=True)
    (pkg / "models").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "models" / "__init__.py").write_text("from ..ik import base\n")
    (pkg / "ik" / "__init__.py").write_text("")
    (pkg / "ik" / "base.py").write_text(
        "def f():\n    from neckid.models import trainer\n"
        "def g():\n    import importlib\n    importlib.import_module('neckid.report.compare')\n")
    globals()["ROOT"], saved = pkg, ROOT
    try:
        bad = layering_violations()
        assert any("ik (layer 2) imports models (layer 5) inside a function" in b for b in bad)
        assert any("imports report" in b for b in bad)
        assert package_cycles() == [["ik", "models"]]
    finally:
        globals()["ROOT"] = saved


@pytest.mark.parametrize("line, expected", [
    ("from neckid import models", "neckid.models"),
    ("import neckid.twin.rod", "neckid.twin.rod"),
])
def test_import_forms(tmp_path, line, expected):
    pkg = tmp_path / "neckid" / "ik"
    pkg.mkdir(parents=True)
    f = pkg / "x.py"
    f.write_text(line + "\n")
    global ROOT
    saved, ROOT = ROOT, tmp_path / "neckid"
    try:
        assert [m for m, _, _ in _imports(f)] == [expected]
    finally:
        ROOT = saved
