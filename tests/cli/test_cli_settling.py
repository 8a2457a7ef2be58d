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


def test_cli_lopo_statics_runs_each_payload_on_a_twin_fitted_without_its_closed_loop_file(tmp_path, monkeypatch):
    import json

    import numpy as np

    from neckid.report import settling as st

    real_lopo, seen = st.lopo_statics_twin, []

    def lopo(data_dir, held_out_kg, base_config, **kw):
        fold = real_lopo(data_dir, held_out_kg, base_config, **kw)
        seen.append((held_out_kg, fold))
        return fold

    def twin_settling(payloads_kg, *, twin_config, band_deg, targets_deg, **_):
        # the twin run itself (minutes) replaced by the recording at the payload: this test is
        # about which statics each payload's twin gets, not its settling
        (p,) = payloads_kg
        assert twin_config is seen[-1][1]["config"] and seen[-1][0] == p
        rec = st.recorded_settling(DATA, payloads_kg=[p], band_deg=band_deg)
        return rec, []

    monkeypatch.setattr(st, "lopo_statics_twin", lopo)
    monkeypatch.setattr(st, "twin_settling", twin_settling)
    res = run_cli("settling", "--data", DATA, "--out", tmp_path / "r", "--payloads", "0.4,1", "--lopo-statics",
                  "--twin-config", Path(__file__).resolve().parents[2] / "configs" / "twin" / "spring-loaded-zero.yaml",
                  "--json")
    assert res.rc == 0, res.err
    assert [p for p, _ in seen] == [0.4, 1.0]
    for p, fold in seen:
        name = f"frontier_test_{round(p * 1000):03d}gr.csv" if p < 1 else "frontier_test_1000gr.csv"
        assert name not in fold["files"] and len([f for f in fold["files"] if f.startswith("frontier")]) == 5
        assert fold["config"].cables.zero_under_payload  # the base config's physics kept
    info = json.loads((tmp_path / "r" / "settling.json").read_text())["info"]
    assert [f["held_out_kg"] for f in info["lopo_statics"]] == [0.4, 1.0]
    assert np.isfinite([f["rms_deg"] for f in info["lopo_statics"]]).all()
