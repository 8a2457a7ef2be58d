"""neckid.outputs: the rules every writing command follows (module docstring of neckid/outputs.py)."""

import hashlib
import json
from pathlib import Path

import pytest

from neckid.errors import InputError
from neckid.outputs import MARKER_NAME, output_file, output_folder, read_marker


def _tree(folder: Path) -> dict[str, str]:
    return {p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _write(folder, command="neckid test", files=("a.txt", "sub/b.txt"), **kw):
    with output_folder(folder, command=command, **kw) as work:
        for f in files:
            (work / f).parent.mkdir(parents=True, exist_ok=True)
            (work / f).write_text(f"{f} by {command}")
    return folder


def test_new_folder_gets_a_marker_listing_its_files(tmp_path):
    out = _write(tmp_path / "new" / "deep")
    m = read_marker(out)
    assert m["command"] == "neckid test"
    assert m["files"] == ["a.txt", "sub/b.txt"]
    assert not list(tmp_path.glob("**/*.tmp-*"))


def test_rewriting_own_folder_replaces_only_what_it_wrote(tmp_path):
    out = _write(tmp_path / "o")
    _write(out, files=("c.txt",))
    assert sorted(_tree(out)) == [MARKER_NAME, "c.txt"]
    assert read_marker(out)["files"] == ["c.txt"]


def test_foreign_non_empty_folder_refused_and_untouched(tmp_path):
    (tmp_path / "mine.txt").write_text("precious")
    before = _tree(tmp_path)
    with pytest.raises(InputError, match="did not write.*--force"):
        _write(tmp_path)
    assert _tree(tmp_path) == before


def test_force_adds_beside_foreign_files_and_never_replaces_them(tmp_path):
    (tmp_path / "mine.txt").write_text("precious")
    _write(tmp_path, force=True)
    assert (tmp_path / "mine.txt").read_text() == "precious"
    assert read_marker(tmp_path)["files"] == ["a.txt", "sub/b.txt"]
    # A second forced run replaces its own files, still not the foreign one.
    _write(tmp_path, force=True, files=("a.txt",))
    assert sorted(_tree(tmp_path)) == [MARKER_NAME, "a.txt", "mine.txt"]


def test_force_refuses_a_result_named_like_a_foreign_file(tmp_path):
    (tmp_path / "a.txt").write_text("precious")
    before = _tree(tmp_path)
    with pytest.raises(InputError, match="'a.txt' would replace a file neckid did not write"):
        _write(tmp_path, force=True)
    assert _tree(tmp_path) == before
    assert not list(tmp_path.parent.glob(f"{tmp_path.name}.tmp-*"))


def test_existing_file_refused_even_with_force(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    for force in (False, True):
        with pytest.raises(InputError, match="existing file"):
            _write(f, force=force)
    assert f.read_text() == "x"


def test_other_commands_output_needs_force(tmp_path):
    out = _write(tmp_path / "o", command="neckid train")
    with pytest.raises(InputError, match="output of 'neckid train'"):
        _write(out, command="neckid compare")
    _write(out, command="neckid compare", force=True, files=("z",))
    assert read_marker(out)["command"] == "neckid compare"
    assert sorted(_tree(out)) == [MARKER_NAME, "z"]


@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_failure_or_ctrl_c_leaves_the_old_result(tmp_path, exc):
    out = _write(tmp_path / "o")
    before = _tree(out)
    with pytest.raises(exc):
        with output_folder(out, command="neckid test") as work:
            (work / "a.txt").write_text("half")
            raise exc()
    assert _tree(out) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]


def test_failure_leaves_nothing_when_there_was_nothing(tmp_path):
    with pytest.raises(RuntimeError):
        with output_folder(tmp_path / "o", command="neckid test") as work:
            (work / "a.txt").write_text("half")
            raise RuntimeError
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("src,out", [("runs/best", "runs"), ("runs/best", "runs/best"),
                                     ("runs/best", "runs/best/copy"), ("runs/best", ".")])
def test_source_never_inside_the_output(tmp_path, monkeypatch, src, out):
    monkeypatch.chdir(tmp_path)
    Path(src).mkdir(parents=True)
    (Path(src) / "config.json").write_text("{}")
    before = _tree(tmp_path)
    for force in (False, True):
        with pytest.raises(InputError, match="source --run"):
            _write(out, force=force, sources=[("--run", src)])
    assert _tree(tmp_path) == before


def test_in_place_marks_every_file_it_created_even_when_interrupted(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        with output_folder(out, command="neckid train", in_place=True) as work:
            assert work == out
            (work / "checkpoint").mkdir()
            (work / "checkpoint" / "state.json").write_text("{}")
            raise KeyboardInterrupt
    assert read_marker(out)["files"] == ["checkpoint/state.json"]
    # Resuming keeps it; a new run (keep=False) removes it first.
    with output_folder(out, command="neckid train", in_place=True, keep=True) as work:
        assert (work / "checkpoint" / "state.json").is_file()
        (work / "model.txt").write_text("m")
    assert read_marker(out)["files"] == ["checkpoint/state.json", "model.txt"]
    with output_folder(out, command="neckid train", in_place=True) as work:
        assert not (work / "checkpoint").exists()


def test_output_file_rules(tmp_path):
    f = tmp_path / "log.mcap"
    with output_file(f, command="neckid record") as tmp:
        tmp.write_bytes(b"one")
    assert f.read_bytes() == b"one"
    with pytest.raises(InputError, match="already exists.*--force"):
        with output_file(f, command="neckid record") as tmp:
            pass
    with pytest.raises(RuntimeError):
        with output_file(f, command="neckid record", force=True) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError
    assert f.read_bytes() == b"one"
    with output_file(f, command="neckid record", force=True) as tmp:
        tmp.write_bytes(b"two")
    assert f.read_bytes() == b"two"
    for force in (False, True):
        with pytest.raises(InputError, match="is a folder"):
            with output_file(tmp_path, command="neckid record", force=force):
                pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.mcap"]


def test_a_damaged_marker_counts_as_foreign(tmp_path):
    out = _write(tmp_path / "o")
    (out / MARKER_NAME).write_text("{not json")
    with pytest.raises(InputError, match="did not write"):
        _write(out)
    m = json.loads(json.dumps(read_marker(tmp_path) or {}))
    assert m == {}


def test_in_place_refuses_to_write_over_a_foreign_file_even_with_force(tmp_path):
    (tmp_path / "run.json").write_text("mine")
    (tmp_path / "model").mkdir()
    (tmp_path / "model" / "x").write_text("mine")
    before = _tree(tmp_path)
    for writes in (["run.json"], ["model"]):
        with pytest.raises(InputError, match="not neckid's"):
            with output_folder(tmp_path, command="neckid train", force=True, in_place=True, writes=writes):
                raise AssertionError("not reached")
    assert _tree(tmp_path) == before
    with output_folder(tmp_path, command="neckid train", force=True, in_place=True, writes=["loss.png"]) as w:
        (w / "loss.png").write_text("png")
    assert read_marker(tmp_path)["files"] == ["loss.png"]


def test_a_marker_naming_paths_outside_removes_nothing_there(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("precious")
    out = _write(tmp_path / "o")
    (out / MARKER_NAME).write_text(json.dumps({"command": "neckid test",
                                               "files": ["a.txt", "../outside.txt", str(outside)]}))
    _write(out, files=("c.txt",))
    assert outside.read_text() == "precious"


def test_an_empty_folder_of_the_user_is_kept(tmp_path):
    out = _write(tmp_path / "o")
    (out / "mine").mkdir()
    _write(out, files=("c.txt",))
    assert (out / "mine").is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o"]
