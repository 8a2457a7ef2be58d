"""``neckid record`` on the virtual neck, and the committed sample log."""

from pathlib import Path

import numpy as np
import yaml
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from neckid.cli.main import main
from neckid.logs import TOPICS, read_log

SAMPLE = Path(__file__).resolve().parents[2] / "data" / "sample" / "quick-thesis-soft.mcap"


def test_record_cli_on_the_virtual_neck(tmp_path, capsys):
    traj = tmp_path / "tiny.yaml"
    traj.write_text(yaml.safe_dump({"name": "tiny", "kind": "poses", "poses_deg": [[10, 0], [15, 120]],
                                    "dwell_s": 0.2, "sample_rate_hz": 50, "payload_kg": 0.0}))
    out = tmp_path / "tiny.mcap"
    rc = main(["record", "--neck", "thesis-soft", "--trajectory", str(traj), "--out", str(out),
               "--payload", "0.1", "--json", "--start-ns", "0"])
    assert rc == 0, capsys.readouterr().err
    log = read_log(out)
    assert len(log.frame) == 20 and (log.frame.payload_kg == 0.1).all()
    assert log.metadata[0]["neck"] == "thesis-soft" and log.metadata[0]["payload_kg"] == 0.1
    assert log.metadata[0]["ik_model_id"]


def test_record_cli_errors_are_one_line(tmp_path, capsys):
    rc = main(["record", "--neck", "thesis-soft", "--trajectory", "quick", "--out",
               str(tmp_path / "no" / "x.mcap")])
    err = capsys.readouterr()
    assert rc == 2 and err.out == "" and "does not exist" in err.err
    rc = main(["record", "--neck", "thesis-soft", "--trajectory", "quick", "--ik", "nowhere",
               "--out", str(tmp_path / "x.mcap")])
    assert rc == 2


def test_sample_log_is_small_and_readable_by_rosbags():
    assert SAMPLE.stat().st_size < 5_000_000
    with AnyReader([SAMPLE], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        assert {c.topic: c.msgtype for c in r.connections} == TOPICS
        assert {c.msgcount for c in r.connections} == {450}
    log = read_log(SAMPLE)
    assert len(log.frame) == 450 and (np.diff(log.frame.t_s) > 0).all()
    assert log.metadata[0]["trajectory"]["name"] == "quick"
