"""Run ``neckid`` in-process (``neckid.cli.main.main``) with captured stdout and stderr.

Much faster than a subprocess (no interpreter start, imports shared), so the
property-based suite can try many inputs; a few tests still use the real entry
point (``neckid_cli`` in conftest.py).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
from pathlib import Path

from neckid.cli.main import main

__all__ = ["Run", "run_cli", "assert_one_line_error", "assert_ok_or_refused", "tree_hashes", "chdir"]


class Run:
    def __init__(self, rc: int, out: str, err: str):
        self.rc, self.out, self.err = rc, out, err

    def json(self):
        return json.loads(self.out)

    def __repr__(self) -> str:
        return f"Run(rc={self.rc}, out={self.out[:200]!r}, err={self.err[-500:]!r})"


#: How many commands ran in-process this session, by exit status (reported at the end).
RUNS: dict[int, int] = {}


def run_cli(*argv, cwd: str | Path | None = None) -> Run:
    """``main(argv)`` with stdout/stderr captured; SystemExit (argparse --help) becomes rc."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.ExitStack() as stack:
        if cwd is not None:
            stack.enter_context(chdir(cwd))
        stack.enter_context(contextlib.redirect_stdout(out))
        stack.enter_context(contextlib.redirect_stderr(err))
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as done:
            rc = int(done.code or 0)
    RUNS[rc] = RUNS.get(rc, 0) + 1
    return Run(rc, out.getvalue(), err.getvalue())


@contextlib.contextmanager
def chdir(path):
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


def assert_one_line_error(res: Run, *fragments: str) -> str:
    """Exit 2, exactly one line on stderr (naming ``fragments``), nothing on stdout."""
    assert res.rc == 2, res
    assert res.out == "", res
    assert "Traceback" not in res.err, res
    lines = [ln for ln in res.err.splitlines() if ln.strip()]
    assert len(lines) == 1, res
    assert lines[0].startswith("neckid: error: "), res
    assert "np.float" not in lines[0] and "np.int" not in lines[0], res
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


def assert_ok_or_refused(res: Run) -> bool:
    """The property of every command: exit 0, or a clean refusal. True when it succeeded."""
    if res.rc == 0:
        assert "Traceback" not in res.err, res
        return True
    assert_one_line_error(res)
    return False


def tree_hashes(folder: str | Path) -> dict[str, str]:
    """SHA-256 of every file under ``folder`` (relative POSIX path -> hex digest)."""
    folder = Path(folder)
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file() and not p.is_symlink()}
