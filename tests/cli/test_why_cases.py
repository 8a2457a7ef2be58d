"""One named test per case the reliability review found (data loss, tracebacks, bad input
accepted, messages), each run through the CLI as a user would.

Cases owned elsewhere: strict CSV / MCAP parsing and the importer's ranges
(tests/test_csvio.py, tests/datasets, tests/logs), interrupted training and
``--resume`` (tests/models, tests/search).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from neckid.errors import InputError

from .inproc import assert_one_line_error, run_cli, tree_hashes


def _foreign(folder: Path) -> dict[str, str]:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "notes.txt").write_text("my notes")
    (folder / "sub").mkdir(exist_ok=True)
    (folder / "sub" / "data.bin").write_bytes(b"\x00\x01")
    return tree_hashes(folder)


# --- Data loss ------------------------------------------------------------------

def test_export_into_a_foreign_folder_is_refused_and_deletes_nothing(cli_sources, tmp_path):
    before = _foreign(tmp_path / "dir")
    res = run_cli("export", "--run", cli_sources["run"], "--out", tmp_path / "dir")
    assert_one_line_error(res, "did not write", "--force")
    assert tree_hashes(tmp_path / "dir") == before
    # --force adds the model beside the user's files and replaces none of them.
    res = run_cli("export", "--run", cli_sources["run"], "--out", tmp_path / "dir", "--force", "--json")
    assert res.rc == 0, res
    after = tree_hashes(tmp_path / "dir")
    assert {k: after[k] for k in before} == before
    from neckid.outputs import MARKER_NAME

    assert "config.json" in after and MARKER_NAME in after


def test_export_out_dot_does_not_empty_the_current_folder(cli_sources, tmp_path):
    before = _foreign(tmp_path)
    for extra in ((), ("--force",)):
        res = run_cli("export", "--run", cli_sources["run"], "--out", ".", *extra, cwd=tmp_path)
        if extra:
            assert res.rc == 0, res  # forced: added beside, nothing replaced
        else:
            assert_one_line_error(res, "did not write")
    after = tree_hashes(tmp_path)
    assert {k: after[k] for k in before} == before


def test_export_out_around_the_run_is_refused(cli_sources, tmp_path):
    runs = tmp_path / "runs"
    res = run_cli("export", "--run", cli_sources["run"], "--out", runs / "x")  # fine
    assert res.rc == 0, res
    import shutil

    shutil.copytree(cli_sources["run"], runs / "best")
    before = tree_hashes(runs)
    for out in (runs, runs / "best", runs / "best" / "inner"):
        for extra in ((), ("--force",)):
            res = run_cli("export", "--run", runs / "best", "--out", out, *extra)
            assert_one_line_error(res, "source --run")
    assert tree_hashes(runs) == before


def test_export_twice_replaces_only_its_own_files(cli_sources, tmp_path):
    out = tmp_path / "m"
    assert run_cli("export", "--run", cli_sources["run"], "--out", out).rc == 0
    (out / "README.mine").write_text("added by the user")
    assert run_cli("export", "--run", cli_sources["run"], "--out", out, "--onnx").rc == 0
    assert (out / "README.mine").read_text() == "added by the user"
    assert (out / "model.onnx").is_file()


# --- Precision ------------------------------------------------------------------

def test_ik_orientation_1e20_is_refused():
    res = run_cli("ik", "--neck", "thesis-soft", "--inclination", 20, "--orientation", "1e20", "--json")
    assert_one_line_error(res, "orientation_deg=1e+20", "1e-6 deg precision")


def test_ik_large_orientations_wrap_exactly():
    a = run_cli("ik", "--neck", "thesis-soft", "--inclination", 20, "--orientation", 90 + 360 * 10**6, "--json")
    b = run_cli("ik", "--neck", "thesis-soft", "--inclination", 20, "--orientation", 90, "--json")
    assert a.rc == b.rc == 0
    assert a.json()["orientation_deg"] == 90.0
    assert a.json()["motor_angles_rad"] == b.json()["motor_angles_rad"]


# --- Tracebacks instead of exit 2 -------------------------------------------------

@pytest.mark.parametrize("argv", [
    ["twin", "--neck", "thesis-soft", "--motor-angles", "1", "0", "0"],
    ["record", "--neck", "thesis-soft", "--trajectory", "quick", "--out", "OUT/x.mcap"],
    ["dataset", "import-humasoft", "CSV", "--out", "OUT/d"],
    ["demo", "--quick", "--out", "OUT/demo"],
])
@pytest.mark.parametrize("seed", ["-1", str(2**32), "1.5", "abc"])
def test_bad_seed_is_refused_with_the_allowed_range(cli_sources, tmp_path, argv, seed):
    argv = [a.replace("OUT", str(tmp_path)).replace("CSV", str(cli_sources["csv"])) for a in argv]
    res = run_cli(*argv, f"--seed={seed}")
    line = assert_one_line_error(res, "--seed")
    assert ("[0, 4294967295]" in line) or ("expected an integer" in line)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("cmd", ["train", "grid", "compare", "demo", "export"])
def test_out_naming_an_existing_file_is_refused(cli_sources, tmp_path, cmd):
    f = tmp_path / "existing"
    f.write_text("keep me")
    s = cli_sources
    argv = {"train": ["train", "--config", s["train"], "--data", s["data"], "--no-progress"],
            "grid": ["grid", "--config", s["grid"], "--data", s["data"]],
            "compare": ["compare", s["model"]],
            "demo": ["demo", "--quick"],
            "export": ["export", "--run", s["run"]]}[cmd]
    for extra in ((), ("--force",)):
        res = run_cli(*argv, "--out", f, *extra)
        assert_one_line_error(res, "existing file")
    assert f.read_text() == "keep me" and sorted(p.name for p in tmp_path.iterdir()) == ["existing"]


def test_record_out_naming_a_folder_is_refused(tmp_path):
    for extra in ((), ("--force",)):
        res = run_cli("record", "--neck", "thesis-soft", "--trajectory", "quick", "--out", tmp_path, *extra)
        assert_one_line_error(res, "is a folder")
    assert list(tmp_path.iterdir()) == []


def test_ik_poses_naming_a_folder_is_refused(tmp_path):
    res = run_cli("ik", "--neck", "thesis-soft", "--poses", tmp_path)
    assert_one_line_error(res, str(tmp_path))


def test_grid_misspelt_key_is_refused(cli_sources, tmp_path):
    cfg = tmp_path / "typo.yaml"
    cfg.write_text(cli_sources["grid"].read_text().replace("alpha:", "alpah:"))
    res = run_cli("grid", "--config", cfg, "--data", cli_sources["data"], "--out", tmp_path / "g")
    assert_one_line_error(res, "alpah")


def test_grid_unreachable_dask_address_fails_within_its_timeout(cli_sources, tmp_path):
    pytest.importorskip("distributed")
    import time

    t0 = time.monotonic()
    res = run_cli("grid", "--config", cli_sources["grid"], "--data", cli_sources["data"],
                  "--out", tmp_path / "g", "--backend", "dask", "--address", "tcp://127.0.0.1:9",
                  "--connect-timeout", "2")
    elapsed = time.monotonic() - t0
    assert_one_line_error(res, "tcp://127.0.0.1:9", "within 2 s")
    assert elapsed < 60  # its own timeout, not dask's default retries forever
    assert not (tmp_path / "g").exists()


def test_closed_pipe_ends_quietly(tmp_path):
    """``neckid ik --poses big.csv --json | head -1``: the reader has gone when the result
    is written; the command ends with status 141 (SIGPIPE's) and nothing on stderr."""
    csv = tmp_path / "poses.csv"
    rows = "\n".join(f"{5 + (k % 30)},{k % 360}" for k in range(2000))
    csv.write_text("inclination_deg,orientation_deg\n" + rows + "\n")
    exe = Path(sys.executable).with_name("neckid")
    proc = subprocess.Popen([str(exe), "ik", "--neck", "thesis-soft", "--poses", str(csv), "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=dict(os.environ, MPLBACKEND="Agg"))
    proc.stdout.close()  # the reader went away, as `head` does once it has its lines
    err = proc.stderr.read().decode()
    rc = proc.wait(timeout=120)
    assert "Traceback" not in err and "BrokenPipe" not in err, err
    assert err == ""
    assert rc in (141, -signal.SIGPIPE)


def test_closed_pipe_in_process(monkeypatch):
    import io

    class ClosedPipe(io.StringIO):
        def write(self, text):
            raise BrokenPipeError(32, "Broken pipe")

    err = io.StringIO()
    monkeypatch.setattr(sys, "stdout", ClosedPipe())
    monkeypatch.setattr(sys, "stderr", err)
    from neckid.cli.main import EXIT_BROKEN_PIPE, main

    assert main(["fk", "--neck", "thesis-soft", "--motor-angles", "1", "0", "0"]) == EXIT_BROKEN_PIPE
    assert err.getvalue() == ""


def test_debug_shows_the_traceback():
    res = run_cli("--debug", "ik", "--neck", "thesis-soft", "--inclination", 50, "--orientation", 0)
    assert res.rc == 2 and res.out == ""
    assert "Traceback" in res.err and res.err.rstrip().splitlines()[-1].startswith("neckid: error:")
    res = run_cli("ik", "--neck", "thesis-soft", "--inclination", 50, "--orientation", 0, "--debug")
    assert res.rc == 2 and "Traceback" in res.err


def test_an_error_after_output_leaves_stdout_empty(monkeypatch):
    """Output is held until the command finished: an error cannot leave half a JSON."""
    import neckid.cli.cmd_fk as cmd_fk

    real = cmd_fk.emit_json

    def emit_then_fail(obj):
        real(obj)
        raise InputError("failed after printing")

    monkeypatch.setattr(cmd_fk, "emit_json", emit_then_fail)
    res = run_cli("fk", "--neck", "thesis-soft", "--motor-angles", 1, 0, 0, "--json")
    assert_one_line_error(res, "failed after printing")


# --- Bad input accepted -------------------------------------------------------------

@pytest.mark.parametrize("lengths", [("0.107", "0.107", "0.107"), ("0.1", "0.1", "0.1"),
                                     ("0.1", "0.1", "0.10000000000000001")])
def test_fk_at_zero_inclination_has_no_orientation(lengths):
    js = run_cli("fk", "--neck", "thesis-soft", "--cable-lengths", *lengths, "--json")
    assert js.rc == 0, js
    assert js.json()["inclination_deg"] == 0.0 and js.json()["orientation_deg"] is None
    text = run_cli("fk", "--neck", "thesis-soft", "--cable-lengths", *lengths)
    assert "orientation undefined" in text.out


@pytest.mark.parametrize("neck", ["thesis-soft", "teo"])
def test_orientation_zero_is_never_printed_as_360(neck):
    ik = run_cli("ik", "--neck", neck, "--inclination", 20, "--orientation", 0, "--json").json()
    for k in range(1, 4):
        theta = ik["motor_angles_rad"]
        fk = run_cli("fk", "--neck", neck, "--motor-angles", *theta, "--json").json()
        assert 0.0 <= fk["orientation_deg"] < 360.0
        assert min(fk["orientation_deg"], 360.0 - fk["orientation_deg"]) < 1e-6
        ik = run_cli("ik", "--neck", neck, "--inclination", 20, f"--orientation={-1e-12 * k}", "--json").json()
        assert 0.0 <= ik["orientation_deg"] < 360.0


@pytest.mark.parametrize("payload", ["3.5", "5", "100", "1e9"])
def test_fk_payload_has_the_necks_limit(payload):
    from neckid.necks import get_neck

    limit = get_neck("spring").limits.payload_max_kg  # configs/necks/spring.yaml
    res = run_cli("fk", "--neck", "spring", "--motor-angles", 1.5, -0.5, -0.5, "--payload", payload)
    assert_one_line_error(res, "out of range", f"[0, {limit:g}] kg")


@pytest.mark.parametrize("payload", ["3.5", "1e9", "-0.1"])
def test_twin_payload_has_the_necks_limit(payload):
    res = run_cli("twin", "--neck", "thesis-soft", "--motor-angles", 1, 0, 0, f"--payload={payload}")
    assert_one_line_error(res, "--payload", "out of range")


def test_twin_config_of_another_neck_is_refused(cli_sources):
    cfg = cli_sources["repo"] / "configs" / "twin" / "teo.yaml"
    res = run_cli("twin", "--neck", "thesis-soft", "--motor-angles", 1, 0, 0, "--config", cfg)
    assert_one_line_error(res, "neck 'teo'", "--neck 'thesis-soft'")


@pytest.mark.parametrize("text,fragments", [
    ("", ("empty.yaml: the file is empty",)), ("\n# only a comment\n", ("empty.yaml: the file is empty",)),
    # An empty mapping is not an empty file: the loader names the key it lacks.
    ("{}\n", ("empty.yaml: neck: a required key is missing",)),
])
def test_twin_empty_config_is_refused(tmp_path, text, fragments):
    cfg = tmp_path / "empty.yaml"
    cfg.write_text(text)
    res = run_cli("twin", "--neck", "thesis-soft", "--motor-angles", 1, 0, 0, "--config", cfg)
    assert_one_line_error(res, *fragments)


def test_grid_negative_alpha_is_refused(cli_sources, tmp_path):
    cfg = tmp_path / "neg.yaml"
    cfg.write_text(cli_sources["grid"].read_text().replace("alpha: [0.1]", "alpha: [-1]"))
    res = run_cli("grid", "--config", cfg, "--data", cli_sources["data"], "--out", tmp_path / "g")
    assert_one_line_error(res, "alpha")


@pytest.mark.parametrize("flag", ["--poses", "--scipy-poses", "--sim-poses"])
@pytest.mark.parametrize("value", ["0", "-3"])
def test_bench_twin_poses_zero_is_refused(flag, value):
    assert_one_line_error(run_cli("bench", "twin", f"{flag}={value}"), flag, ">= 1")


def test_a_model_without_payload_refuses_payload():
    res = run_cli("ik", "--neck", "thesis-soft", "--inclination", 20, "--orientation", 90, "--payload", 1)
    assert_one_line_error(res, "does not take a payload")
    res = run_cli("fk", "--neck", "thesis-soft", "--motor-angles", 1, 0, 0, "--payload", 1)
    assert_one_line_error(res, "does not take a payload")
    # 0 means "no payload" and is accepted; the payload-aware spring model takes one.
    assert run_cli("ik", "--neck", "thesis-soft", "--inclination", 20, "--orientation", 90,
                   "--payload", 0).rc == 0
    a = run_cli("ik", "--neck", "spring", "--inclination", 20, "--orientation", 90, "--payload", 1, "--json")
    b = run_cli("ik", "--neck", "spring", "--inclination", 20, "--orientation", 90, "--json")
    assert a.json()["motor_angles_rad"] != b.json()["motor_angles_rad"]


def test_a_learned_model_warns_outside_its_training_domain_and_strict_refuses(cli_sources):
    from neckid.ik import load_model

    ik = load_model(cli_sources["model"])
    dom = ik.training_domain
    lo, hi = dom.inclination_deg
    ws = ik.geometry.workspace
    # A pose inside the workspace (the IK serves it) but outside the recorded domain.
    far = (hi + ws.inclination_max_deg) / 2 if ws.inclination_max_deg - hi > 1 else (ws.inclination_min_deg + lo) / 2
    res = run_cli("ik", "--neck", "spring", "--model", cli_sources["model"], "--inclination", far,
                  "--orientation", 90, "--json")
    assert res.rc == 0 and "warning" in res.err and "training" in res.err
    res = run_cli("ik", "--neck", "spring", "--model", cli_sources["model"], "--inclination", far,
                  "--orientation", 90, "--strict")
    assert_one_line_error(res, "training")


def test_export_neck_is_checked(cli_sources, tmp_path):
    res = run_cli("export", "--run", cli_sources["run"], "--out", tmp_path / "m", "--neck", "thesis-soft")
    assert_one_line_error(res, "spring")
    assert not (tmp_path / "m").exists()
    res = run_cli("export", "--run", cli_sources["run"] / "checkpoint", "--out", tmp_path / "m",
                  "--neck", "teo")
    assert_one_line_error(res, "'teo'", "'spring'")
    res = run_cli("export", "--run", cli_sources["run"], "--out", tmp_path / "m", "--neck", "giraffe")
    assert_one_line_error(res, "giraffe")
    assert run_cli("export", "--run", cli_sources["run"], "--out", tmp_path / "m", "--neck", "spring").rc == 0


def test_compare_data_of_another_neck_is_refused(cli_sources, tmp_path):
    other = tmp_path / "teo-data"
    res = run_cli("record", "--neck", "teo", "--trajectory", "quick", "--out", tmp_path / "teo.mcap",
                  "--start-ns", 0)
    assert res.rc == 0, res
    assert run_cli("dataset", "build", tmp_path / "teo.mcap", "--out", other).rc == 0
    res = run_cli("compare", cli_sources["model"], "--data", other, "--out", tmp_path / "c")
    assert_one_line_error(res, "teo")
    assert not (tmp_path / "c").exists()
    res = run_cli("compare", cli_sources["model"], "--data", cli_sources["data"], "--neck", "teo",
                  "--out", tmp_path / "c")
    assert_one_line_error(res, "'spring'", "'teo'")
    res = run_cli("compare", cli_sources["model"], "--data", cli_sources["data"], "--out", tmp_path / "c",
                  "--split", "all", "--json")
    assert res.rc == 0, res
    assert all(Path(p).parent == tmp_path / "c" for p in res.json()["plots"])


def test_record_never_overwrites_an_existing_log(cli_sources, tmp_path):
    log = tmp_path / "run.mcap"
    log.write_bytes(b"an earlier recording")
    res = run_cli("record", "--neck", "thesis-soft", "--trajectory", "quick", "--out", log)
    assert_one_line_error(res, "already exists", "--force")
    assert log.read_bytes() == b"an earlier recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]
    res = run_cli("record", "--neck", "thesis-soft", "--trajectory", "quick", "--out", log, "--force",
                  "--start-ns", 0, "--json")
    assert res.rc == 0 and res.json()["path"] == str(log)
    assert log.read_bytes() == cli_sources["log"].read_bytes()  # the same seed, the same file
    assert oct(log.stat().st_mode & 0o777) == oct(0o666 & ~_umask())


def _umask() -> int:
    m = os.umask(0o022)
    os.umask(m)
    return m


# --- Messages ----------------------------------------------------------------------------

def test_error_lines_carry_plain_numbers():
    from neckid.cli.main import error_line

    msg = error_line(InputError(f"payload_kg={np.float64('nan')!r} and n={np.int64(3)!r}\nsecond line"))
    assert msg == "neckid: error: payload_kg=nan and n=3 second line"


@pytest.mark.parametrize("argv,fragments", [
    (["ik", "--neck", "thesis-soft", "--inclination", "nan", "--orientation", "0"], ("inclination_deg=nan", "wrong type")),
    (["twin", "--neck", "thesis-soft", "--motor-angles", "1", "0", "x"], ("'x'", "wrong type")),
    (["dataset", "import-humasoft", "f.csv", "--out", "o", "--split", "1.5"], ("--split=1.5", "out of range", "< 1")),
    (["dataset", "build", "f.mcap", "--out", "o", "--settle=-1"], ("--settle=-1", "out of range", ">= 0")),
    (["grid", "--config", "c", "--data", "d", "--out", "o", "--n-jobs", "0"], ("--n-jobs=0", "other than 0")),
    (["train", "--config", "c", "--data", "d", "--out", "o", "--epochs", "0"], ("--epochs=0", ">= 1")),
    (["bench", "train", "--n-jobs", "0"], ("--n-jobs=0", "other than 0")),
    (["bench", "io", "--minutes", "0"], ("--minutes=0", "> 0")),
])
def test_messages_say_out_of_range_or_wrong_type(argv, fragments, tmp_path):
    res = run_cli(*argv, cwd=tmp_path)
    assert_one_line_error(res, *fragments)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("rows,fragments", [
    ("5,0\n45,10\n", ("inclination_deg=45.0", "(line 3 of")),
    # checked where the file is read (neckid.csvio): line, column and value named
    ("5,0\n10,1e20\n", ("line 3", "column orientation_deg", "1e+20", "out of range")),
])
def test_poses_file_errors_name_the_file_line(tmp_path, rows, fragments):
    csv = tmp_path / "p.csv"
    csv.write_text("inclination_deg,orientation_deg\n" + rows)
    assert_one_line_error(run_cli("ik", "--neck", "teo", "--poses", csv), *fragments)


def test_poses_file_payload_errors_name_the_file_line(tmp_path):
    csv = tmp_path / "p.csv"
    csv.write_text("inclination_deg,orientation_deg,payload_kg\n5,0,9\n")
    assert_one_line_error(run_cli("ik", "--neck", "spring", "--poses", csv),
                          "line 2", "column payload_kg", "9 kg", "out of range")


def test_plurals_in_refusals(cli_sources, tmp_path):
    (tmp_path / "one").mkdir()
    (tmp_path / "one" / "a").write_text("x")
    line = assert_one_line_error(run_cli("compare", cli_sources["model"], "--out", tmp_path / "one"))
    assert "(1 file," in line
    (tmp_path / "one" / "b").write_text("x")
    line = assert_one_line_error(run_cli("compare", cli_sources["model"], "--out", tmp_path / "one"))
    assert "(2 files," in line


@pytest.mark.parametrize("argv", [
    ["ik", "--neck", "thesis-soft", "--inclination=0", "--orientation=--"],
    ["bench", "kinematics", "--repeat=--"],
    ["twin", "--neck", "thesis-soft", "--motor-angles", "1", "0", "0", "--seed=--"],
])
def test_a_value_of_double_dash_is_a_wrong_type_not_a_crash(argv):
    """argparse drops a value '--' and passed an empty list on (found by the property suite)."""
    assert_one_line_error(run_cli(*argv), "'--'", "wrong type")


def test_fk_accepts_negative_numbers_in_exponent_notation():
    """What ik prints (-1.5e-06) must parse back as a value, not as an option (found by the
    property suite)."""
    res = run_cli("fk", "--neck", "thesis-soft", "--motor-angles", "1e-6", "-1.5e-06", "5e-07", "--json")
    assert res.rc == 0, res


def test_record_start_ns_beyond_ros_stamps_is_refused_before_recording(tmp_path):
    res = run_cli("record", "--neck", "thesis-soft", "--trajectory", "quick", "--out", tmp_path / "x.mcap",
                  "--start-ns", 2**31 * 10**9 - 10**9)
    assert_one_line_error(res, "--start-ns", "out of range")
    assert list(tmp_path.iterdir()) == []
