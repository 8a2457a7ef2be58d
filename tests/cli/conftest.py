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
