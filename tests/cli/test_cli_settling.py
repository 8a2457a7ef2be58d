"""``neckid settling`` refuses what it cannot compare, and never writes over a foreign folder."""

from pathlib import Path

from .inproc import assert_one_line_error, run_cli

DATA = Path(__file__).resolve().parents[2] / "data" / "humasoft"


def test_cli_refuses_a_payload_without_recording_and_a_foreign_folder(tmp_path):
    res = run_cli("settling", "--data", DATA, "--out", tmp_path / "r", "--payloads", "0.3")
    assert_one_line_error(res, "--payloads 0.3", "no closed-loop recording")
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("not neckid's")
    res = run_cli("settling", "--data", DATA, "--out", foreign, "--payloads", "0")
    assert_one_line_error(res, "--out")
    assert (foreign / "notes.txt").read_text() == "not neckid's"


def test_cli_finds_its_twin_config_outside_a_clone(tmp_path, monkeypatch):
    """The default spring twin config is the shipped one, not a path relative to the cwd."""
    monkeypatch.chdir(tmp_path)
    res = run_cli("settling", "--data", DATA, "--out", tmp_path / "r", "--payloads", "0.3")
    assert_one_line_error(res, "--payloads 0.3", "no closed-loop recording")
    assert not (tmp_path / "r").exists()
