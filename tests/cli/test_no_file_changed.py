"""No command changes a file outside its --out.

A folder is filled with files (some named like the files neckid writes), then
every command runs against it: as --out (the folder itself, a file in it, a
non-empty sub-folder, '.' from inside it, with and without --force) and as the
working directory (with a new --out inside it). The SHA-256 of every file that
was there before must be the same afterwards; new files may appear only inside
the --out folders the commands were given.
"""

from __future__ import annotations

import json
import os
import shutil

import pytest

from neckid.outputs import MARKER_NAME

from .inproc import run_cli, tree_hashes

# Names neckid itself writes, so a careless writer would overwrite them.
PLANTED = ["comparison.csv", "comparison.json", "results.csv", "results.json", "manifest.json",
           "samples.parquet", "config.json", "config.yaml", "run.json", "history.csv", "loss.png",
           "summary.json", "report.md", "model/config.json", "model/weights.safetensors",
           "checkpoint/checkpoint.json", "x.mcap", "notes.txt", "deep/a/b/c.bin",
           "existing-dir/keep.txt"]


# Commands also run with --force (cheap ones; --force is handled in one place, neckid.outputs).
FORCED = ("record", "dataset import", "compare", "export", "export own run")


@pytest.fixture()
def victim(tmp_path, cli_sources):
    v = tmp_path / "victim"
    for k, name in enumerate(PLANTED):
        p = v / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(os.urandom(64) + name.encode() + bytes([k]))
    (v / "existing-file").write_text("a file, not a folder")
    (v / "poses.csv").write_text("inclination_deg,orientation_deg\n10,0\n20,90\n")
    shutil.copytree(cli_sources["run"], v / "run")  # a source that lives in the folder
    return v


def _commands(s, out):
    """Every command that writes, with ``out`` as its --out."""
    return {
        "record": ["record", "--neck", "thesis-soft", "--trajectory", "quick", "--out", out,
                   "--start-ns", "0"],
        "dataset build": ["dataset", "build", str(s["log"]), "--out", out],
        "dataset import": ["dataset", "import-humasoft", str(s["csv"]), "--out", out],
        "train": ["train", "--config", str(s["train"]), "--data", str(s["data"]), "--neck", "spring",
                  "--no-progress", "--out", out],
        "grid": ["grid", "--config", str(s["grid"]), "--data", str(s["data"]), "--out", out],
        "compare": ["compare", str(s["model"]), "--out", out],
        "export": ["export", "--run", str(s["run"]), "--out", out],
        "export own run": ["export", "--run", "run", "--out", out],
        "demo": ["demo", "--quick", "--out", out],
    }


def test_no_command_changes_a_file_outside_its_out(victim, cli_sources):
    before = tree_hashes(victim)
    refused = []
    # 1. Every command, --out naming the folder, a file in it, a non-empty sub-folder, '.'.
    # (All plain runs first: after a forced run a folder carries neckid's marker.)
    for extra in ((), ("--force",)):
        for target in (str(victim), str(victim / "existing-file"), str(victim / "existing-dir"), "."):
            for name, argv in _commands(cli_sources, target).items():
                if extra and name not in FORCED:
                    continue  # forced runs of the expensive commands are covered by the cheap ones
                res = run_cli(*argv, *extra, cwd=victim)
                if name == "record" and target == str(victim / "existing-file") and extra:
                    # --force replaces a file at the --out the user named: that is the --out.
                    assert res.rc == 0, res
                    before["existing-file"] = tree_hashes(victim)["existing-file"]
                    continue
                if not extra:
                    assert res.rc == 2, (name, target, res)
                    refused.append((name, target))
                else:
                    assert res.rc in (0, 2), (name, target, res)
                assert "Traceback" not in res.err
    assert len(refused) >= 30
    # 2. The folder as the working directory, each command writing a new --out inside it.
    for name, argv in _commands(cli_sources, "new-out").items():
        if name == "demo":
            continue  # its pipeline has its own test (tests/pipeline); refusals are above
        if name == "record":
            argv = [a if a != "new-out" else "new-out.mcap" for a in argv]
        res = run_cli(*argv, cwd=victim)
        assert res.rc == 0, (name, res)
        assert "Traceback" not in res.err
        _remove_written(victim, "new-out.mcap" if name == "record" else "new-out")
    # 3. Commands that read only, with the folder as the working directory.
    for argv in (["ik", "--neck", "thesis-soft", "--poses", "poses.csv", "--json"],
                 ["fk", "--neck", "thesis-soft", "--motor-angles", "1", "0", "0"],
                 ["twin", "--neck", "thesis-soft", "--motor-angles", "1", "0", "0"],
                 ["bench", "kinematics", "--poses", "10", "--repeat", "1"]):
        assert run_cli(*argv, cwd=victim).rc == 0
    after = tree_hashes(victim)
    assert {k: after.get(k) for k in before} == before
    # Whatever is new was written by neckid with --force and is listed in a marker.
    new = set(after) - set(before)
    listed = set()
    for marker in victim.rglob(MARKER_NAME):
        base = marker.parent.relative_to(victim).as_posix()
        prefix = "" if base == "." else base + "/"
        listed |= {prefix + f for f in json.loads(marker.read_text())["files"]}
        listed.add(prefix + MARKER_NAME)
    assert new <= listed, sorted(new - listed)


def _remove_written(root, rel):
    p = root / rel
    if p.is_file():
        p.unlink()
        return
    files = json.loads((p / MARKER_NAME).read_text())["files"]
    for f in files:
        (p / f).unlink()
    (p / MARKER_NAME).unlink()
    for d in sorted((q for q in p.rglob("*") if q.is_dir()), key=lambda q: -len(q.parts)):
        d.rmdir()
    p.rmdir()
