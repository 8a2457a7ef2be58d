"""The notebooks in notebooks/ run top to bottom in a real Jupyter kernel (nbclient, ipykernel),
and every cell tagged ``plot`` shows its figure inline (an image/png output)."""

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


def _images(cell) -> int:
    return sum("image/png" in out.get("data", {}) for out in cell.get("outputs", []))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_runs_in_a_kernel_and_shows_its_plots(path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    # The kernel is a child process: it imports this checkout and draws with its own inline backend.
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    monkeypatch.delenv("MPLBACKEND", raising=False)
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3",
                                     resources={"metadata": {"path": str(ROOT)}})
    client.execute()  # a failing cell raises CellExecutionError with its traceback
    plots = [c for c in nb.cells if c.cell_type == "code" and "plot" in c.metadata.get("tags", [])]
    assert plots, f"{path.name}: no cell tagged 'plot'"
    for c in plots:
        assert _images(c) >= 1, f"{path.name}: plot cell shows no image:\n{c.source[:200]}"


def test_there_are_the_two_notebooks():
    names = {p.name for p in NOTEBOOKS}
    assert {"01-kinematics.ipynb", "02-walkthrough.ipynb"} <= names
