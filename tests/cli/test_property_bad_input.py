"""Property-based bad-input suite over every sub-command's numeric arguments and
generated damaged input files (CSV, YAML, MCAP).

The property: a command either gives a correct, self-consistent result (exit 0;
for ik/fk the round trip returns the pose), or exits 2 with exactly one line on
stderr and nothing on stdout. Never a traceback (in-process, an uncaught
exception fails the example), and no file changes outside ``--out``.

Commands whose valid run is expensive (train, grid, demo, bench) are paired with an
input that is refused after their numbers have been parsed, so the property still
covers every numeric option at the cost of a parse. The whole suite is sized for
CI (2 cores, under two minutes); ``NECKID_CLI_EXAMPLES=10`` multiplies every
example budget for a longer local run.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from neckid.ik import analytical_ik
from neckid.necks import get_neck

from .inproc import assert_ok_or_refused, run_cli, tree_hashes

SCALE = int(os.environ.get("NECKID_CLI_EXAMPLES", "1"))


def budget(n: int):
    return settings(max_examples=n * SCALE, deadline=None, derandomize=SCALE == 1,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture,
                                           HealthCheck.data_too_large])


# What a user (or a script) can type where a number is expected.
ODD = ["", " ", "1e", "0x10", "1_000", "--", "NaN", "-inf", "+5", "1e400", "-0", "5.", ".5",
       "\u0661\u0662", "abc", "1,5", "3 4", "1e-320", "4294967296", "-1", "0", "1e20", "nan(1)"]


def number_text(lo: float = -1e3, hi: float = 1e3):
    return st.one_of(
        st.floats(lo, hi).map(lambda x: f"{x:.6g}"),
        st.integers(int(lo), int(hi)).map(str),
        st.integers().map(str),
        st.floats(allow_nan=True, allow_infinity=True).map(repr),
        st.sampled_from(ODD),
    )


def opt(name: str, value: str | None) -> list[str]:
    """``--name=value`` (so a value that starts with '-' is not read as an option)."""
    return [] if value is None else [f"{name}={value}"]


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A cwd with a file in it: no command may change it."""
    d = tmp_path_factory.mktemp("cwd")
    (d / "sentinel.txt").write_text("untouched")
    return d


def _unchanged(workdir, before, allowed: tuple[str, ...] = ()):
    after = tree_hashes(workdir)
    for k in allowed:
        after = {p: h for p, h in after.items() if not (p == k or p.startswith(k + "/"))}
    assert after == before


def _circ(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


# --- ik and fk: the round trip is the oracle -------------------------------------

@budget(150)
@given(neck=st.sampled_from(["thesis-soft", "teo", "spring", "soft-arm"]),
       inc=number_text(-10, 60), ori=number_text(-1e4, 1e4),
       payload=st.none() | number_text(-1, 5))
def test_ik_numbers(workdir, neck, inc, ori, payload):
    before = tree_hashes(workdir)
    res = run_cli("ik", "--neck", neck, *opt("--inclination", inc), *opt("--orientation", ori),
                  *opt("--payload", payload), "--json", cwd=workdir)
    _unchanged(workdir, before)
    if not assert_ok_or_refused(res):
        return
    out = res.json()
    theta = np.array(out["motor_angles_rad"], float)
    g = get_neck(neck)
    assert theta.shape == (3,) and np.all(np.isfinite(theta))
    assert np.all(np.abs(theta) <= g.limits.motor_position_max_rad)
    a, b = float(inc), float(ori)
    assert 0.0 <= out["orientation_deg"] < 360.0
    assert _circ(out["orientation_deg"], b % 360.0) < 1e-6
    if neck in ("thesis-soft", "teo"):  # the constant-curvature DK is the exact inverse
        fk = run_cli("fk", "--neck", neck, "--motor-angles", *map(repr, theta.tolist()), "--json")
        assert fk.rc == 0, fk
        back = fk.json()
        # fk reports inclinations below 1e-6 deg as 0 (ZERO_INCLINATION_DEG).
        assert abs(back["inclination_deg"] - a) < 2e-6
        if a > 1e-3:
            assert _circ(back["orientation_deg"], b) < 1e-4


@budget(120)
@given(neck=st.sampled_from(["thesis-soft", "teo"]), kind=st.sampled_from(["--motor-angles", "--cable-lengths"]),
       values=st.lists(number_text(-3, 3), min_size=1, max_size=4), payload=st.none() | number_text(-1, 5))
def test_fk_numbers(workdir, neck, kind, values, payload):
    if kind == "--cable-lengths":
        values = [v if not _is_num(v) else f"{0.107 + float(v) / 100:.6g}" for v in values]
    before = tree_hashes(workdir)
    res = run_cli("fk", "--neck", neck, kind, *values, *opt("--payload", payload), "--json", cwd=workdir)
    _unchanged(workdir, before)
    if not assert_ok_or_refused(res):
        return
    out = res.json()
    g = get_neck(neck)
    assert 0.0 <= out["inclination_deg"] <= g.workspace.inclination_max_deg + 1e-6
    ori = out["orientation_deg"]
    assert ori is None or 0.0 <= ori < 360.0
    if ori is None:
        assert out["inclination_deg"] == 0.0
    # fk(ik(fk(x))) == fk(x): the pose printed is one the IK serves, back to itself.
    ik = analytical_ik(g)
    inc = min(out["inclination_deg"], g.workspace.inclination_max_deg)
    theta = ik.motor_angles(inc, 0.0 if ori is None else ori)
    again = run_cli("fk", "--neck", neck, "--motor-angles", *map(repr, np.ravel(theta).tolist()), "--json").json()
    assert abs(again["inclination_deg"] - out["inclination_deg"]) < 1e-5
    if ori is not None and out["inclination_deg"] > 1e-3:
        assert _circ(again["orientation_deg"], ori) < 1e-3


def _is_num(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False


@budget(25)
@given(angles=st.lists(number_text(-3, 3), min_size=3, max_size=3), payload=st.none() | number_text(-1, 5),
       seed=st.none() | number_text(-10, 2**33))
def test_twin_numbers(workdir, angles, payload, seed):
    before = tree_hashes(workdir)
    res = run_cli("twin", "--neck", "thesis-soft", "--motor-angles", *angles, *opt("--payload", payload),
                  *opt("--seed", seed), "--json", cwd=workdir)
    _unchanged(workdir, before)
    if assert_ok_or_refused(res):
        out = res.json()
        assert math.isfinite(out["inclination_deg"]) and out["inclination_deg"] >= 0
        assert out["orientation_deg"] is None or 0.0 <= out["orientation_deg"] < 360.0
        assert 0 <= out["seed"] < 2**32 and 0 <= out["payload_kg"] <= 3.0


# --- Commands that write: numbers, and nothing changed outside --out ---------------

@budget(6)
@given(payload=st.none() | number_text(-1, 5), seed=st.none() | number_text(-10, 2**33),
       start=st.none() | number_text(-10, 1e20))
def test_record_numbers(workdir, payload, seed, start):
    before = tree_hashes(workdir)
    out = "rec.mcap"
    res = run_cli("record", "--neck", "thesis-soft", "--trajectory", "quick", "--out", out,
                  *opt("--payload", payload), *opt("--seed", seed), *opt("--start-ns", start), "--json",
                  cwd=workdir)
    _unchanged(workdir, before, allowed=(out,))
    ok = assert_ok_or_refused(res)
    if ok:
        assert (workdir / out).stat().st_size == res.json()["bytes"]
    else:
        # Refused before recording: no log. (An interrupted recording keeps its closed log.)
        assert not (workdir / out).exists(), res
    (workdir / out).unlink(missing_ok=True)


@budget(6)
@given(settle=st.none() | number_text(-1, 3), split=st.none() | number_text(-1, 2),
       seed=st.none() | number_text(-10, 2**33), keep=st.none() | number_text(-5, 100),
       payload=st.none() | number_text(-1, 5))
def test_dataset_import_numbers(cli_sources, workdir, settle, split, seed, keep, payload):
    before = tree_hashes(workdir)
    res = run_cli("dataset", "import-humasoft", cli_sources["csv"], "--out", "ds", *opt("--settle", settle),
                  *opt("--split", split), *opt("--seed", seed), *opt("--keep-last", keep),
                  *opt("--payload", payload), "--json", cwd=workdir)
    _unchanged(workdir, before, allowed=("ds",))
    if assert_ok_or_refused(res):
        c = res.json()["counts"]
        assert c["train_samples"] + c["val_samples"] == c["samples"] > 0
        _remove_own(workdir / "ds")


@budget(6)
@given(settle=st.none() | number_text(-1, 3), split=st.none() | number_text(-1, 2),
       seed=st.none() | number_text(-10, 2**33))
def test_dataset_build_numbers(cli_sources, workdir, settle, split, seed):
    before = tree_hashes(workdir)
    res = run_cli("dataset", "build", cli_sources["log"], "--out", "ds", *opt("--settle", settle),
                  *opt("--split", split), *opt("--seed", seed), "--json", cwd=workdir)
    _unchanged(workdir, before, allowed=("ds",))
    if assert_ok_or_refused(res):
        c = res.json()["counts"]
        assert c["train_samples"] + c["val_samples"] == c["samples"]
        _remove_own(workdir / "ds")


def _remove_own(folder: Path) -> None:
    """Remove a folder the command under test wrote (listed in its marker)."""
    import json

    from neckid.outputs import MARKER_NAME

    files = json.loads((folder / MARKER_NAME).read_text())["files"]
    for f in files:
        (folder / f).unlink()
    (folder / MARKER_NAME).unlink()
    for d in sorted((p for p in folder.rglob("*") if p.is_dir()), key=lambda p: -len(p.parts)):
        d.rmdir()
    folder.rmdir()


@budget(40)
@given(cmd=st.sampled_from(["train", "grid", "demo", "bench-twin", "bench-kinematics", "bench-io",
                            "bench-train"]),
       a=number_text(-10, 1e6), b=number_text(-10, 1e6), c=number_text(-10, 1e6))
def test_expensive_commands_numbers(cli_sources, workdir, cmd, a, b, c):
    """Numbers of the commands whose valid run is long: parsed, then refused at a
    missing or unknown input (never run), or refused for the number itself."""
    s = cli_sources
    argv = {
        "train": ["train", "--config", s["train"], "--data", "missing-data", "--out", "o",
                  *opt("--epochs", a), *opt("--seed", b)],
        "grid": ["grid", "--config", s["grid"], "--data", "missing-data", "--out", "o",
                 *opt("--n-jobs", a), *opt("--connect-timeout", b)],
        "demo": ["demo", "--train-config", "no-such-config", "--out", "o", *opt("--seed", a),
                 *opt("--epochs", b), *opt("--eval-poses", c)],
        "bench-twin": ["bench", "twin", "--neck", "giraffe", *opt("--poses", a), *opt("--scipy-poses", b),
                       *opt("--sim-poses", c), *opt("--dwell", a)],
        "bench-kinematics": ["bench", "kinematics", "--neck", "giraffe", *opt("--poses", a),
                             *opt("--repeat", b), *opt("--seed", c)],
        "bench-io": ["bench", "io", *opt("--minutes", "-" + a.lstrip("-+") if a else a),
                     *opt("--rate-hz", b)],
        "bench-train": ["bench", "train", "--part", "nonsense", *opt("--n-jobs", a)],
    }[cmd]
    before = tree_hashes(workdir)
    res = run_cli(*argv, cwd=workdir)
    _unchanged(workdir, before)
    assert res.rc == 2, res
    assert_ok_or_refused(res)


# --- Generated damaged input files ------------------------------------------------

FIELD = st.one_of(st.floats(0, 40).map(lambda x: f"{x:.4g}"), st.floats(0, 360).map(lambda x: f"{x:.4g}"),
                  st.sampled_from(ODD + ["1e308", "-1e308", "\"5\"", "5;6"]))


@budget(60)
@given(header=st.sampled_from(["inclination_deg,orientation_deg", "inclination_deg,orientation_deg,payload_kg",
                               "orientation_deg,inclination_deg", "inc,ori", "inclination_deg", ""]),
       rows=st.lists(st.lists(FIELD, min_size=1, max_size=4), min_size=0, max_size=6),
       cut=st.none() | st.integers(0, 200))
def test_ik_poses_csv_damaged(tmp_path_factory, header, rows, cut):
    d = tmp_path_factory.mktemp("csv")
    text = header + "\n" + "\n".join(",".join(r) for r in rows) + "\n"
    if cut is not None:
        text = text[:cut]
    (d / "p.csv").write_text(text)
    before = tree_hashes(d)
    res = run_cli("ik", "--neck", "thesis-soft", "--poses", "p.csv", "--json", cwd=d)
    assert tree_hashes(d) == before
    if not assert_ok_or_refused(res):
        return
    out = res.json()
    theta = np.array(out["motor_angles_rad"], float).reshape(-1, 3)
    assert np.all(np.isfinite(theta))
    import csv
    import io

    parsed = list(csv.reader(io.StringIO(text)))
    n_fields = len(header.split(","))
    if cut is None and all(len(r) == n_fields for r in parsed[1:]):
        # A well-formed file: the poses served are the file's own (read by the csv
        # module, the oracle), in order.
        col = header.split(",").index("inclination_deg")
        assert out["inclination_deg"] == [float(r[col]) for r in parsed[1:]]


@budget(25)
@given(doc=st.one_of(
    st.sampled_from(["", "{}", "[]", "neck: 3", "neck: teo", "rod: 5", "rod: {bending_scale: -1}",
                     "cables: {stiffness_n_m: .nan}", "loads: {gravity_m_s2: 1e308}", ": :", "neck: [",
                     "\x00\x01", "rod: {n_segments: 0}", "unknown: {}"]),
    st.dictionaries(st.sampled_from(["neck", "rod", "cables", "loads", "drive", "imu", "x"]),
                    st.one_of(st.none(), st.integers(), st.floats(allow_nan=True), st.text(max_size=5),
                              st.dictionaries(st.text(max_size=8), st.floats(allow_nan=True, allow_infinity=True),
                                              max_size=3)), max_size=3).map(lambda d: __import__("yaml").safe_dump(d))))
def test_twin_config_damaged(tmp_path_factory, doc):
    d = tmp_path_factory.mktemp("yaml")
    (d / "t.yaml").write_text(doc)
    res = run_cli("twin", "--neck", "thesis-soft", "--motor-angles", "1", "0", "0", "--config", "t.yaml",
                  "--json", cwd=d)
    if assert_ok_or_refused(res):
        assert math.isfinite(res.json()["inclination_deg"])


@budget(12)
@given(frac=st.floats(0.0, 1.0), flip=st.none() | st.integers(0, 10**6))
def test_dataset_build_damaged_log(cli_sources, tmp_path_factory, frac, flip):
    d = tmp_path_factory.mktemp("mcap")
    data = bytearray(cli_sources["log"].read_bytes())
    data = data[: int(len(data) * frac)]
    if flip is not None and data:
        data[flip % len(data)] ^= 0xFF
    (d / "cut.mcap").write_bytes(bytes(data))
    before = tree_hashes(d)
    res = run_cli("dataset", "build", "cut.mcap", "--out", "ds", "--json", cwd=d)
    _unchanged(d, before, allowed=("ds",))
    if res.rc == 0:
        assert "Traceback" not in res.err
        assert res.json()["counts"]["samples"] >= 0
    else:
        assert_ok_or_refused(res)
