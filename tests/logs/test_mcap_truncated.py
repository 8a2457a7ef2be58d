"""Truncated, empty and damaged MCAP files give plain, true messages.

A file too short to hold the MCAP magic and header is "truncated" (not a
missing topic); an empty log does not list as found the topic it says is
missing; a cut at any offset either salvages what is complete or fails with one
NeckidError line, never another exception.
"""

import os
import re
import warnings

import numpy as np
import pytest
from hypothesis import given, settings

from damaged_inputs import damaged_mcap, damaged_mcap_cases
from neckid.cli.main import main
from neckid.errors import ConfigError, NeckidError
from neckid.logs import TOPICS, Recorder, read_logs

META = dict(neck="x", geometry={}, payload_kg=0, ik_model="a", ik_model_id="b", trajectory={}, seed=0)


def _small_log(path, n=150):
    rng = np.random.default_rng(2)
    with Recorder(path, META, start_ns=10**18) as rec:
        for i in range(n):
            t = i * 0.02
            rec.write_joint_command(t, [0.1, 0.2, 0.3])
            rec.write_commanded_pose(t, 10.0, 90.0, 0.0, i // 50)
            q = rng.normal(size=4)
            rec.write_imu(t + 0.01, q / np.linalg.norm(q))
            rec.write_joint_state(t + 0.01, [0.1, 0.2, 0.3])
    return path


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    return _small_log(tmp_path_factory.mktemp("mcap") / "small.mcap").read_bytes()


def _read(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_logs(path)


@pytest.mark.parametrize("n", [0, 1, 7, 8, 12, 20])
def test_too_short_for_the_header_is_truncated(small, tmp_path, n):
    p = tmp_path / "cut.mcap"
    p.write_bytes(small[:n])
    with pytest.raises(ConfigError, match=rf"cut.mcap: truncated: {n} bytes?, too short to hold the MCAP magic"):
        read_logs(p)


def test_cli_reports_truncated_in_one_line(small, tmp_path, capsys):
    p = tmp_path / "cut.mcap"
    p.write_bytes(small[:8])
    rc = main(["dataset", "build", str(p), "--out", str(tmp_path / "ds")])
    out = capsys.readouterr()
    assert rc == 2 and out.out == ""
    assert len(out.err.strip().splitlines()) == 1 and "truncated" in out.err and "missing" not in out.err


def test_empty_log_lists_no_topic_as_found(tmp_path):
    p = tmp_path / "empty.mcap"
    with Recorder(p, META, start_ns=0):
        pass
    with pytest.raises(ConfigError) as err:
        read_logs(p)
    msg = str(err.value)
    assert "empty, no messages on any of the 4 topics" in msg
    assert not any(t in msg for t in TOPICS)


def test_missing_topic_is_not_listed_as_found(tmp_path):
    p = tmp_path / "imu_only.mcap"
    with Recorder(p, META, start_ns=0) as rec:
        rec.write_imu(0.0, [0, 0, 0, 1])
        rec.write_imu(0.01, [0, 0, 0, 1])
    with pytest.raises(ConfigError) as err:
        read_logs(p)
    msg = str(err.value)
    missing, found = msg.split("; topics with messages: ")
    assert "/neck/joint_states" in missing and "holds no messages" in missing
    assert found == "/neck/imu (2 messages)"


def test_every_truncation_class_and_damage_is_salvaged_or_one_line(small, tmp_path):
    for name, data in damaged_mcap_cases(small).items():
        p = tmp_path / "d.mcap"
        p.write_bytes(data)
        try:
            log = _read(p)
        except NeckidError as exc:
            msg = str(exc)
            assert "\n" not in msg and "np." not in msg, name
            if len(data) < 30 and data == small[:len(data)]:
                assert "truncated" in msg, (name, msg)
            continue
        assert len(log.frame) <= 150, name
        assert log.frame.t_s.is_monotonic_increasing, name


def test_generated_damage_never_escapes_as_another_exception(small, tmp_path_factory):
    @settings(max_examples=int(os.environ.get("NECKID_DAMAGE_EXAMPLES", 150)), database=None)
    @given(case=damaged_mcap(small))
    def run(case):
        _, data = case
        p = tmp_path_factory.mktemp("g") / "g.mcap"
        p.write_bytes(data)
        try:
            log = _read(p)
        except NeckidError as exc:
            assert "\n" not in str(exc) and not re.search(r"np\.\w+\(", str(exc))
            return
        # What is kept is true: at most what was written, in time order, finite.
        assert len(log.frame) <= 150
        num = log.frame[["t_s", "theta1_rad", "cmd_theta1_rad", "inclination_deg"]].to_numpy()
        assert np.isfinite(num).all()

    run()
