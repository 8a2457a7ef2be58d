"""Strict CSV reading (neckid.csvio) and its use by ``neckid ik --poses``.

The oracle for good files is Python's own csv module plus float(); damaged files
come from tests/damaged_inputs.py and must be refused naming the file line.
"""

import json
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from damaged_inputs import csv_bytes, damaged_csv, damaged_csv_cases
from neckid.cli.main import main
from neckid.errors import InputError

HEADER = ["inclination_deg", "orientation_deg"]
ROWS = [[10, 0], [20, 90.5], [15.25, 359], [5, 1e-3]]


def _read(p, **kw):
    from neckid.csvio import read_numeric_csv  # here, so the CLI tests below also run alone

    return read_numeric_csv(p, required=HEADER, optional=("payload_kg",), **kw)


def test_good_file_reads_every_value(tmp_path):
    p = tmp_path / "poses.csv"
    p.write_bytes(b"\xef\xbb\xbf" + csv_bytes(HEADER + ["payload_kg"], [r + [0.5] for r in ROWS]) + b"\n\n")
    t = _read(p)
    np.testing.assert_array_equal(t["inclination_deg"], [r[0] for r in ROWS])
    np.testing.assert_array_equal(t["orientation_deg"], [r[1] for r in ROWS])
    assert t.lines.tolist() == [2, 3, 4, 5]
    assert t.header == ("inclination_deg", "orientation_deg", "payload_kg")


def test_quoted_fields_and_crlf_are_csv(tmp_path):
    p = tmp_path / "q.csv"
    p.write_bytes(b'"inclination_deg","orientation_deg"\r\n"20", 30\r\n')
    t = _read(p)
    assert t["inclination_deg"].tolist() == [20.0] and t["orientation_deg"].tolist() == [30.0]


def test_shifted_row_is_refused_with_its_line(tmp_path):
    # pandas reads this as inclination 30, orientation 5 (the first field becomes the index).
    p = tmp_path / "shift.csv"
    p.write_text("inclination_deg,orientation_deg\n10,0\n20,30,5\n")
    with pytest.raises(InputError, match=r"line 3 has 3 fields, the header \(line 1\) has 2"):
        _read(p)


@pytest.mark.parametrize("case", damaged_csv_cases(HEADER, ROWS, k=2), ids=lambda c: c.kind)
def test_every_damage_kind_is_refused(tmp_path, case):
    p = tmp_path / "bad.csv"
    p.write_bytes(case.data)
    with pytest.raises(InputError) as err:
        _read(p)
    msg = str(err.value)
    assert "\n" not in msg and "np.float64" not in msg and str(p) in msg
    if case.line is not None:
        assert re.search(rf"\bline {case.line}\b", msg), msg


def test_messages_name_column_value_and_kind(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("inclination_deg,orientation_deg\n10,0\n10,abc\n")
    with pytest.raises(InputError, match=r"line 3, column orientation_deg: 'abc' is not a number \(wrong type"):
        _read(p)
    p.write_text("inclination_deg,orientation_deg\n10,1e400\n")
    with pytest.raises(InputError, match=r"line 2, column orientation_deg: 1e400 is out of range"):
        _read(p)
    p.write_text("inclination_deg,orientation_deg,speed\n10,0,1\n")
    with pytest.raises(InputError, match="unknown column speed"):
        _read(p)
    from neckid.csvio import read_numeric_csv

    assert "speed" not in read_numeric_csv(p, required=HEADER, extra="ignore")


def test_folder_and_missing_file_are_one_line(tmp_path):
    with pytest.raises(InputError, match="is a folder"):
        _read(tmp_path)
    with pytest.raises(InputError, match="file not found"):
        _read(tmp_path / "none.csv")


def test_range_and_angle_checks_name_the_line(tmp_path):
    p = tmp_path / "r.csv"
    p.write_text("inclination_deg,orientation_deg,payload_kg\n10,-90,0\n10,720.5,1e9\n")
    t = _read(p)
    np.testing.assert_array_equal(t.wrap_angle_deg("orientation_deg"), [270.0, 0.5])
    with pytest.raises(InputError, match=r"line 3, column payload_kg: 1e\+09 kg is out of range \[0, 3\] kg"):
        t.check_range("payload_kg", 0.0, 3.0, "kg")
    p.write_text("inclination_deg,orientation_deg\n10,1e20\n")
    with pytest.raises(InputError, match=r"line 2, column orientation_deg: 1e\+20 deg is out of range"):
        _read(p).wrap_angle_deg("orientation_deg")


@settings(max_examples=150)
@given(st.lists(st.tuples(st.floats(-1e6, 1e6, allow_nan=False), st.floats(-1e6, 1e6, allow_nan=False)),
                min_size=1, max_size=6))
def test_round_trip_of_any_finite_numbers(tmp_path_factory, rows):
    p = tmp_path_factory.mktemp("rt") / "p.csv"
    p.write_bytes(csv_bytes(HEADER, [[repr(a), repr(b)] for a, b in rows]))
    t = _read(p)
    assert t["inclination_deg"].tolist() == [a for a, _ in rows]
    assert t["orientation_deg"].tolist() == [b for _, b in rows]


@settings(max_examples=200)
@given(damaged_csv(HEADER, ROWS))
def test_generated_damage_is_refused_or_read_exactly(tmp_path_factory, case):
    """Either an InputError naming the damaged line, or (a truncation that left whole
    rows, a finite huge value) exactly the rows that are in the file."""
    p = tmp_path_factory.mktemp("dmg") / "d.csv"
    p.write_bytes(case.data)
    try:
        t = _read(p)
    except InputError as exc:
        msg = str(exc)
        assert "\n" not in msg and "np." not in msg
        if case.line is not None and "huge" not in case.kind:
            assert f"line {case.line}" in msg, (case, msg)
        return
    assert case.kind.startswith(("truncated", "huge"))
    text = case.data.decode()
    import csv
    import io

    expect = [r for r in csv.reader(io.StringIO(text)) if r][1:]
    assert t["inclination_deg"].tolist() == [float(r[0]) for r in expect]
    assert t["orientation_deg"].tolist() == [float(r[1]) for r in expect]


# -- the CLI: ik --poses ------------------------------------------------------------------

def test_ik_poses_shifted_row_exits_2(tmp_path, capsys):
    p = tmp_path / "poses.csv"
    p.write_text("inclination_deg,orientation_deg\n20,30,5\n")
    rc = main(["ik", "--neck", "thesis-soft", "--poses", str(p), "--json"])
    out = capsys.readouterr()
    assert rc == 2 and out.out == ""
    assert "line 2 has 3 fields" in out.err and len(out.err.strip().splitlines()) == 1


def test_ik_poses_folder_exits_2(tmp_path, capsys):
    rc = main(["ik", "--neck", "thesis-soft", "--poses", str(tmp_path), "--json"])
    out = capsys.readouterr()
    assert rc == 2 and out.out == "" and "is a folder" in out.err
    assert len(out.err.strip().splitlines()) == 1


def test_ik_poses_payload_limit_and_wrapped_orientation(tmp_path, capsys):
    p = tmp_path / "poses.csv"
    p.write_text("inclination_deg,orientation_deg,payload_kg\n20,-90,0\n20,450,1e9\n")
    rc = main(["ik", "--neck", "spring", "--poses", str(p), "--json"])
    out = capsys.readouterr()
    assert rc == 2 and out.out == "" and "line 3, column payload_kg" in out.err
    p.write_text("inclination_deg,orientation_deg\n20,-90\n20,450\n")
    assert main(["ik", "--neck", "thesis-soft", "--poses", str(p), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["orientation_deg"] == [270.0, 90.0]
