"""``neckid deploy`` as a user runs it: help with examples, a fault's exit status and summary."""

import json

import yaml
from hw_helpers import read_trace, targets

from neckid.cli.main import main


def test_help_shows_full_examples(capsys):
    try:
        main(["deploy", "--help"])
    except SystemExit as exc:
        assert exc.code == 0
    out = capsys.readouterr().out
    assert "neckid deploy --neck thesis-soft --ik analytical --trajectory quick" in out
    assert "--inject-fault" in out and "socketcan:can0" in out


def test_fault_exits_non_zero_with_summary(tmp_path, capsys):
    traj = tmp_path / "short.yaml"
    traj.write_text(yaml.safe_dump({"kind": "poses", "poses_deg": [[15, 0], [15, 120]], "dwell_s": 0.4,
                                    "sample_rate_hz": 50, "payload_kg": 0.0}))
    rc = main(["deploy", "--neck", "thesis-soft", "--trajectory", str(traj), "--log", str(tmp_path / "r.mcap"),
               "--can-trace", str(tmp_path / "r.blf"), "--mode", "csp", "--inject-fault", "following-error@0.3:3",
               "--json", "--start-ns", "0"])
    cap = capsys.readouterr()
    assert rc == 2
    summary = json.loads(cap.out)
    assert summary["mode"] == "csp" and summary["faults"][0].startswith("emcy on node 3")
    assert "0x8611" in cap.err and len(cap.err.strip().splitlines()) == 1
    assert (tmp_path / "r.mcap").stat().st_size > 0
    assert targets(read_trace(tmp_path / "r.blf"), 3)


def test_refuses_to_overwrite_and_bad_bus(tmp_path, capsys):
    log = tmp_path / "r.mcap"
    log.write_bytes(b"not neckid's")
    assert main(["deploy", "--neck", "thesis-soft", "--trajectory", "quick", "--log", str(log)]) == 2
    assert log.read_bytes() == b"not neckid's"
    assert main(["deploy", "--neck", "thesis-soft", "--trajectory", "quick", "--log", str(tmp_path / "x.mcap"),
                 "--bus", "nonsense:can0"]) == 2
    err = capsys.readouterr().err
    assert "exists" in err and "unknown python-can interface" in err
