"""The HumaSoft importer on damaged copies of the group's files.

Every kept row is finite and in range; a commanded value or payload out of range
refuses the file naming the line; a measured value out of range drops its row,
counted per file and column; nothing is dropped silently (rows = kept + dropped
by settling + dropped out of range). The oracle is the intact file's import.
"""

import os
import re

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings

from damaged_inputs import damaged_csv, damaged_csv_cases
from neckid.cli.main import main
from neckid.datasets.humasoft import import_humasoft
from neckid.errors import InputError
from neckid.necks import get_neck

from test_humasoft_import import DATA

STEP = DATA / "three-necks-step" / "test_spring_0gr.csv"


def _copy(tmp_path, name="run_0gr.csv", edit=None):
    raw = pd.read_csv(STEP).astype(object)
    if edit:
        edit(raw)
    p = tmp_path / name
    raw.to_csv(p, index=False)
    return p


def _counts_add_up(ds):
    for n in ds.manifest["sources"]:
        assert n["rows"] == n["kept"] + n["dropped_settling"] + n["dropped_out_of_range"]


def test_huge_measured_value_in_a_kept_row_is_dropped_and_counted(tmp_path):
    clean = import_humasoft([STEP])
    row = 250  # well after the step's settling: a kept row (file line 252)
    p = _copy(tmp_path, edit=lambda r: r.__setitem__("encoder2", r["encoder2"].where(r.index != row, "1e308")))
    ds = import_humasoft([p])
    f = ds.frame
    assert len(f) == len(clean.frame) - 1
    assert np.isfinite(f.select_dtypes("number").to_numpy()).all()
    assert np.abs(f[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()).max() <= 8.0
    note = ds.manifest["sources"][0]
    assert note["dropped_out_of_range"] == 1 and note["dropped_out_of_range_by_column"] == {"encoder2": 1}
    _counts_add_up(ds)


def test_huge_commanded_value_refuses_the_file_with_its_line(tmp_path):
    p = _copy(tmp_path, edit=lambda r: r.__setitem__("inclination_target",
                                                     r["inclination_target"].where(r.index != 40, "1e308")))
    with pytest.raises(InputError, match=r"line 42, column inclination_target: 1e\+308 deg is out of range"):
        import_humasoft([p])
    p = _copy(tmp_path, edit=lambda r: r.__setitem__("motor_target2",
                                                     r["motor_target2"].where(r.index != 7, "1e6")))
    with pytest.raises(InputError, match=r"line 9, column motor_target2: .*position limit"):
        import_humasoft([p])


def test_payload_is_checked_against_the_neck_limits(tmp_path):
    with pytest.raises(InputError, match=r"payload 1e\+09 kg is out of range \[0, 3\] kg"):
        import_humasoft([STEP], payload_kg=1e9)
    p = _copy(tmp_path, name="run_1000000000000gr.csv")
    with pytest.raises(InputError, match=r"payload 1e\+09 kg is out of range"):
        import_humasoft([p])
    with pytest.raises(InputError, match="out of range"):
        import_humasoft([STEP], payload_kg=-0.5)
    spring = get_neck("spring")
    ds = import_humasoft([STEP], geometry=spring)
    assert ds.manifest["neck"] == "spring"
    assert ds.manifest["limits"]["payload_max_kg"] == spring.limits.payload_max_kg


def test_shifted_row_is_refused_not_reinterpreted(tmp_path):
    lines = STEP.read_text().splitlines()
    lines[10] = "0," + lines[10]  # one field too many on file line 11
    p = tmp_path / "shift_0gr.csv"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=r"line 11 has 12 fields, the header \(line 1\) has 11"):
        import_humasoft([p])


def test_orientation_360_is_wrapped_to_0(tmp_path):
    p = _copy(tmp_path, edit=lambda r: r.__setitem__("orientation_sensor",
                                                     r["orientation_sensor"].where(r.index != 250, "360")))
    f = import_humasoft([p]).frame
    assert f.orientation_deg.max() < 360.0 and (f.orientation_deg >= 0).all()


HEADER = list(pd.read_csv(STEP, nrows=0).columns)
ROWS = [line.split(",") for line in STEP.read_text().splitlines()[1:13]]


@pytest.mark.parametrize("case", damaged_csv_cases(HEADER, ROWS, k=3), ids=lambda c: c.kind)
def test_every_damage_kind_is_refused_with_its_line(tmp_path, case):
    p = tmp_path / "d_0gr.csv"
    p.write_bytes(case.data)
    with pytest.raises(InputError) as err:
        import_humasoft([p], settle_s=0.0)
    if case.line is not None:
        assert re.search(rf"\bline {case.line}\b", str(err.value)), str(err.value)


@settings(max_examples=int(os.environ.get("NECKID_DAMAGE_EXAMPLES", 100)))
@given(damaged_csv(HEADER, ROWS))
def test_generated_damage_never_gives_a_bad_row(tmp_path_factory, case):
    p = tmp_path_factory.mktemp("hs") / "g_0gr.csv"
    p.write_bytes(case.data)
    try:
        ds = import_humasoft([p], settle_s=0.0)
    except InputError as exc:
        assert "\n" not in str(exc) and "np." not in str(exc)
        return
    f = ds.frame
    assert np.isfinite(f.select_dtypes("number").to_numpy()).all()
    assert f.inclination_deg.between(0, 180).all() and f.orientation_deg.between(0, 360, inclusive="left").all()
    assert np.abs(f[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy()).max() <= 8.0
    _counts_add_up(ds)


def test_cli_prints_per_file_counts(tmp_path, capsys):
    p = _copy(tmp_path, edit=lambda r: r.__setitem__("encoder1", r["encoder1"].where(r.index != 250, "1e308")))
    rc = main(["dataset", "import-humasoft", str(p), str(STEP), "--out", str(tmp_path / "ds")])
    out = capsys.readouterr()
    assert rc == 0
    assert re.search(r"run_0gr\.csv: 301 rows, kept 100, dropped 200 by settling, 1 out of range \(encoder1: 1\)",
                     out.out), out.out
    assert "test_spring_0gr.csv: 301 rows, kept 101, dropped 200 by settling, 0 out of range" in out.out
    warn = [ln for ln in out.err.splitlines() if "out of range" in ln]
    assert len(warn) == 1 and "1 row" in warn[0] and "run_0gr.csv" in warn[0]
