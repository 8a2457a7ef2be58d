"""Run the installed ``neckid`` entry point in a subprocess, as a user would."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest


def _entry_point() -> str:
    candidate = Path(sys.executable).with_name("neckid")
    if candidate.exists():
        return str(candidate)
    found = shutil.which("neckid")
    if not found:
        pytest.fail("the neckid entry point is not installed (pip install -e .)")
    return found


class Result:
    def __init__(self, proc: subprocess.CompletedProcess):
        self.rc, self.out, self.err = proc.returncode, proc.stdout, proc.stderr

    def json(self):
        return json.loads(self.out)


@pytest.fixture(scope="session")
def neckid_cli():
    exe = _entry_point()

    def run(*args, timeout=120, cwd=None):
        env = dict(os.environ, MPLBACKEND="Agg")
        proc = subprocess.run([exe, *map(str, args)], capture_output=True, text=True,
                              timeout=timeout, cwd=cwd, env=env)
        return Result(proc)

    return run


def assert_user_error(res, *fragments):
    """Exit 2, one line on stderr naming the problem, nothing on stdout, no traceback."""
    assert res.rc == 2, (res.rc, res.out, res.err)
    assert res.out == ""
    assert "Traceback" not in res.err
    lines = [ln for ln in res.err.splitlines() if ln.strip()]
    assert len(lines) == 1, res.err
    for f in fragments:
        assert f in lines[0], (f, lines[0])


def pytest_terminal_summary(terminalreporter):
    from .inproc import RUNS

    if RUNS:
        terminalreporter.write_line(
            f"neckid in-process runs: {sum(RUNS.values())} ("
            + ", ".join(f"exit {rc}: {n}" for rc, n in sorted(RUNS.items())) + ")")


# --- Sources the bad-input suite runs commands on, built once per session ------

TINY_TRAIN = {
    "name": "cli-tiny", "description": "a tiny MLP for the CLI bad-input suite",
    "model": {"kind": "mlp", "hidden": [8], "activation": "tanh", "orientation_encoding": "sincos"},
    "trainer": {"epochs": 3, "batch_size": "full", "learning_rate": 0.01, "seed": 0,
                "checkpoint_every": 1},
}

TINY_GRID = """name: tiny
engine: fast-mlp
estimator: {activation: logistic, random_state: 0, max_iter: 5}
inputs: [inclination_deg, orientation_deg]
grid:
  hidden_layer_sizes: [[4]]
  alpha: [ALPHA]
cv: {strategy: group-shuffled, n_splits: 2, seed: 0}
rows: train
scoring: neg_mean_squared_error
runner: {backend: local, n_jobs: 1}
"""


@pytest.fixture(scope="session")
def cli_sources(tmp_path_factory):
    """A real dataset (the HumaSoft spring CSV at 0 g, imported), a tiny train config,
    a trained run and its exported model folder, a tiny grid config, a recorded log."""
    import yaml

    from .inproc import run_cli

    root = tmp_path_factory.mktemp("sources")
    repo = Path(__file__).resolve().parents[2]
    csv = repo / "data" / "humasoft" / "spring-open-loop" / "spring_test_0gr.csv"
    res = run_cli("dataset", "import-humasoft", csv, "--out", root / "data")
    assert res.rc == 0, res
    (root / "train.yaml").write_text(yaml.safe_dump(TINY_TRAIN))
    (root / "grid.yaml").write_text(TINY_GRID.replace("ALPHA", "0.1"))
    res = run_cli("train", "--config", root / "train.yaml", "--data", root / "data",
                  "--out", root / "run", "--neck", "spring", "--no-progress", "--json")
    assert res.rc == 0, res
    res = run_cli("export", "--run", root / "run", "--out", root / "model")
    assert res.rc == 0, res
    res = run_cli("record", "--neck", "thesis-soft", "--trajectory", "quick", "--out", root / "quick.mcap",
                  "--start-ns", 0, "--json")
    assert res.rc == 0, res
    return {"root": root, "csv": csv, "data": root / "data", "train": root / "train.yaml",
            "grid": root / "grid.yaml", "run": root / "run", "model": root / "model",
            "log": root / "quick.mcap", "repo": repo}
