"""``neckid fopi tune | bode | step``: output, files and bad input (in-process, and once
through the installed entry point)."""

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import pytest

from neckid.cli.main import build_parser, main

PLANT = ["--num", "329.34", "--den", "1", "54.89", "0", "--wc", "12", "--pm", "60"]
FAST = ["--dt", "0.01"]  # 100 Hz keeps the GL memory short in the plot tests


def run(capsys, *args):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def assert_one_line_error(rc, out, err, *fragments):
    assert rc == 2, (rc, out, err)
    assert out == ""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err and "np.float64" not in err
    for f in fragments:
        assert f in lines[0], (f, lines[0])


def test_tune_json_meets_the_specifications(capsys):
    rc, out, err = run(capsys, "fopi", "tune", *PLANT, "--json")
    assert rc == 0, err
    d = json.loads(out)
    f = d["fopi"]
    s = 12j
    loop = (f["kp"] + f["ki"] * s ** -f["lam"]) * 329.34 / (s * (s + 54.89))
    assert abs(abs(loop) - 1) < 1e-3
    assert abs(math.degrees(math.atan2(loop.imag, loop.real)) + 180 - 60) < 0.06
    assert f["margins"]["phase_margin_deg"] == pytest.approx(60, abs=1e-6)
    assert f["margins"]["crossover_rad_s"] == pytest.approx(12, rel=1e-6)
    assert f["margins"]["gain_margin_db"] is None  # no phase crossover: JSON null
    assert d["pi"]["lam"] == 1.0 and not d["pi"]["flat_phase"]


def test_tune_text_names_gains_and_margins(capsys):
    rc, out, _ = run(capsys, "fopi", "tune", *PLANT)
    assert rc == 0
    assert "FOPI  C(s) = 1.75" in out and "s^-0.80" in out
    assert "phase margin 60.000000 deg" in out and "PI    C(s)" in out


def test_tune_json_with_a_delay_has_a_finite_gain_margin(capsys):
    rc, out, _ = run(capsys, "fopi", "tune", *PLANT, "--delay", "0.0005", "--json")
    assert rc == 0
    assert 40 < json.loads(out)["fopi"]["margins"]["gain_margin_db"] < 50


@pytest.mark.parametrize("args,fragments", [
    (["--num", "1", "2", "3", "--den", "1", "2", "--wc", "12", "--pm", "60"], ["degree 2 above the degree 1"]),
    (["--num", "329.34", "--den", "1", "54.89", "0", "--wc", "0", "--pm", "60"], ["wc_rad_s=0.0", "> 0"]),
    (["--num", "329.34", "--den", "1", "54.89", "0", "--wc", "-3", "--pm", "60"], ["wc_rad_s=-3.0"]),
    (["--num", "329.34", "--den", "1", "54.89", "0", "--wc", "12", "--pm", "0"], ["pm_deg=0.0", "(0, 180)"]),
    (["--num", "329.34", "--den", "1", "54.89", "0", "--wc", "12", "--pm", "190"], ["pm_deg=190.0"]),
    (["--num", "329.34", "--den", "1", "54.89", "0", "--wc", "abc", "--pm", "60"], ["--wc", "'abc'"]),
    (["--num", "x", "--den", "1", "54.89", "0", "--wc", "12", "--pm", "60"], ["--num", "'x'"]),
    (["--num", "nan", "--den", "1", "54.89", "0", "--wc", "12", "--pm", "60"], ["num=nan", "wrong type"]),
    (["--num", "329.34", "--den", "1", "54.89", "0", "--wc", "12", "--pm", "60", "--delay", "0.01"], ["no FOPI"]),
    (["--num", "329.34", "--den", "1", "54.89", "0", "--wc", "12", "--pm", "60", "--delay", "-1"], ["delay_s=-1.0"]),
    (["--num", "329.34", "--den", "1", "54.89", "0", "--wc", "12", "--pm", "100"], ["between -90 and 0 deg"]),
])
def test_bad_input_is_one_line_and_exit_2(capsys, args, fragments):
    assert_one_line_error(*run(capsys, "fopi", "tune", *args), *fragments)


@pytest.mark.parametrize("action", ["bode", "step"])
def test_plots_are_pngs_and_existing_files_are_kept_unless_force(capsys, tmp_path, action):
    out = tmp_path / f"{action}.png"
    extra = FAST + (["--duration", "1"] if action == "step" else [])
    rc, stdout, err = run(capsys, "fopi", action, *PLANT, *extra, "--out", out)
    assert rc == 0, err
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert mpimg.imread(out).shape[0] > 300
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary file left behind
    before = out.read_bytes()
    assert_one_line_error(*run(capsys, "fopi", action, *PLANT, *extra, "--out", out), "exists", "--force")
    assert out.read_bytes() == before
    rc, _, err = run(capsys, "fopi", action, *PLANT, *extra, "--out", out, "--force")
    assert rc == 0, err


def test_step_json_reports_both_spreads(capsys, tmp_path):
    out = tmp_path / "s.png"
    rc, stdout, err = run(capsys, "fopi", "step", *PLANT, "--dt", "0.002", "--duration", "2", "--out", out, "--json")
    assert rc == 0, err
    d = json.loads(stdout)
    assert d["gains"] == [0.5, 0.75, 1.0, 1.5, 2.0]
    assert len(d["fopi"]["overshoot_percent"]) == 5
    assert d["fopi"]["spread_points"] < d["pi"]["spread_points"]


@pytest.mark.parametrize("extra,fragments", [
    (["--out", "x.txt"], ["must name a .png"]),
    (["--out", "no/such/folder/x.png"], ["does not exist"]),
    (["--out", "x.png", "--dt", "0"], ["--dt 0.0"]),
    (["--out", "x.png", "--form", "euler"], ["invalid choice"]),
])
def test_bad_plot_arguments(capsys, tmp_path, monkeypatch, extra, fragments):
    monkeypatch.chdir(tmp_path)
    assert_one_line_error(*run(capsys, "fopi", "step", *PLANT, *extra), *fragments)
    assert list(tmp_path.iterdir()) == []


def test_help_has_full_examples():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    fopi = sub.choices["fopi"]
    inner = next(a for a in fopi._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, p in inner.choices.items():
        assert f"neckid fopi {name} --num 329.34 --den 1 54.89 0 --wc 12 --pm 60" in p.description


def test_entry_point_exit_status():
    exe = Path(sys.executable).with_name("neckid")
    exe = str(exe) if exe.exists() else shutil.which("neckid")
    if exe is None:
        pytest.fail("the neckid entry point is not installed")
    ok = subprocess.run([exe, "fopi", "tune", *PLANT, "--json"], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0 and json.loads(ok.stdout)["fopi"]["lam"] == pytest.approx(0.8032, abs=1e-4)
    bad = subprocess.run([exe, "fopi", "tune", *PLANT[:-1], "-5"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stdout == "" and len(bad.stderr.strip().splitlines()) == 1
