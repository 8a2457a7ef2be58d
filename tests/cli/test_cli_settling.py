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


def test_cli_identify_loop_writes_the_shipped_law_and_refuses_to_overwrite(tmp_path):
    import numpy as np

    from neckid.control.identify import load_identified_law
    from neckid.necks.presets import configs_dir

    dest = tmp_path / "law.yaml"
    res = run_cli("settling", "--data", DATA, "--identify-loop", dest)
    assert res.rc == 0, res.err
    got = load_identified_law(dest)
    shipped = load_identified_law(configs_dir() / "control" / "spring-group-loop.yaml")
    assert np.allclose(got.b, shipped.b) and abs(got.a - shipped.a) < 1e-9
    res = run_cli("settling", "--data", DATA, "--identify-loop", dest)
    assert_one_line_error(res, "--identify-loop", "exists")
