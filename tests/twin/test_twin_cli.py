"""``neckid twin``: the command line of the virtual neck."""

import json

import pytest

from neckid.cli.main import main


def test_twin_json(capsys):
    rc = main(["twin", "--neck", "thesis-soft", "--motor-angles", "2.3876", "-1.0853", "-1.0853",
               "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert len(out["tensions_n"]) == 3 and min(out["tensions_n"]) >= 0.0
    assert 10.0 < out["inclination_deg"] < 20.0              # CC says 20; the twin bends less
    assert abs(out["orientation_deg"] - 90.0) < 3.0


def test_twin_payload_changes_the_pose(capsys):
    args = ["twin", "--neck", "thesis-soft", "--motor-angles", "2.3876", "-1.0853", "-1.0853",
            "--json"]
    main(args)
    a = json.loads(capsys.readouterr().out)
    main(args + ["--payload", "1"])
    b = json.loads(capsys.readouterr().out)
    assert b["inclination_deg"] > a["inclination_deg"]


@pytest.mark.parametrize("extra, word", [
    (["--motor-angles", "nan", "0", "0"], "finite"),
    (["--motor-angles", "7.9", "0", "0"], "past its limit"),
    (["--motor-angles", "1", "0", "0", "--payload", "-0.5"], ">= 0"),
    (["--motor-angles", "20", "0", "0"], "limit"),
])
def test_twin_bad_input_exits_2(capsys, extra, word):
    rc = main(["twin", "--neck", "thesis-soft", "--json"] + extra)
    cap = capsys.readouterr()
    assert rc == 2
    assert cap.out == ""
    assert word in cap.err and cap.err.count("\n") == 1
