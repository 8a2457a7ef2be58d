"""Recorder -> MCAP -> rosbags / reader / dataset builder (issue acceptance)."""


import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from neckid.datasets.builder import build_dataset
from neckid.errors import ConfigError, InputError
from neckid.ik import analytical_ik
from neckid.logs import TOPICS, Recorder, read_logs, record_run, run_metadata
from neckid.trajectories import load_trajectory

START_NS = 1_700_000_000_000_000_000


def _record(plant, path, traj="quick", **over):
    ik = analytical_ik(plant.geometry)
    t = load_trajectory(traj, **over)
    meta = run_metadata(plant.geometry, ik, t, payload_kg=None, seed=0, plant="ideal-test-double")
    return t, record_run(plant, ik, t, path, metadata=meta, start_ns=START_NS)


def test_rosbags_reads_types_and_counts(ideal_neck, tmp_path):
    t, out = _record(ideal_neck, tmp_path / "run.mcap")
    with AnyReader([tmp_path / "run.mcap"], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as r:
        conns = {c.topic: c for c in r.connections}
        assert {k: c.msgtype for k, c in conns.items()} == TOPICS
        assert all(c.msgcount == t.n_samples for c in conns.values())
        seen = {k: 0 for k in TOPICS}
        for conn, stamp, raw in r.messages():
            msg = r.deserialize(raw, conn.msgtype)
            seen[conn.topic] += 1
            if conn.topic == "/neck/imu":
                q = msg.orientation
                assert abs(np.hypot(np.hypot(q.x, q.y), np.hypot(q.z, q.w)) - 1) < 1e-9
                assert msg.angular_velocity_covariance[0] == -1.0
            elif conn.topic == "/neck/joint_states":
                assert list(msg.name) == ["motor1", "motor2", "motor3"]
                assert len(msg.position) == len(msg.velocity) == len(msg.effort) == 3
            elif conn.topic == "/neck/joint_commands":
                assert len(msg.position) == 3 and len(msg.velocity) == 0
            else:
                assert msg.pose_index <= t.n_poses - 1 and msg.payload_kg == 0.0
        assert seen == {k: t.n_samples for k in TOPICS}


def test_chunks_are_zstd_and_flushed_each_second(ideal_neck, tmp_path):
    from mcap.reader import make_reader

    t, _ = _record(ideal_neck, tmp_path / "run.mcap")
    with open(tmp_path / "run.mcap", "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        meta = list(reader.iter_metadata())
    chunks = summary.chunk_indexes
    assert chunks and all(c.compression == "zstd" for c in chunks)
    spans = [(c.message_end_time - c.message_start_time) / 1e9 for c in chunks]
    assert max(spans) <= 1.0 + 1e-9
    assert len(chunks) >= int(t.duration_s)
    keys = set(meta[0].metadata)
    assert {"neck", "geometry", "payload_kg", "ik_model", "ik_model_id", "trajectory",
            "software_version", "seed"} <= keys


def test_record_read_build_keeps_every_sample(ideal_neck, tmp_path):
    t, _ = _record(ideal_neck, tmp_path / "run.mcap")
    log = read_logs(tmp_path / "run.mcap")
    f = log.frame
    assert len(f) == t.n_samples
    assert (np.diff(f.t_s.to_numpy()) > 0).all()
    assert f.groupby("segment").size().tolist() == t.samples_per_pose.tolist()
    np.testing.assert_allclose(log.segments.t_cmd_s, t.start_s, atol=1e-9)
    ds, report = build_dataset([tmp_path / "run.mcap"], settle_s=0.0)
    assert ds.counts()["samples"] == t.n_samples
    # The IMU pose is the quaternion's: with a slow lag the settled tail nears the command.
    tail = ds.frame.groupby("pose_id").tail(5)
    assert np.abs(tail.inclination_deg - tail.cmd_inclination_deg).max() < 0.5


@pytest.mark.parametrize("settle_s", [0.0, 0.3, 0.5, 1.0, 1.49])
def test_settling_window_drops_exactly_what_it_says(ideal_neck, tmp_path, settle_s):
    t, _ = _record(ideal_neck, tmp_path / "run.mcap")
    ds, report = build_dataset([tmp_path / "run.mcap"], settle_s=settle_s)
    # Samples of a pose are at j / rate after the command, j = 1..n.
    per_pose = t.samples_per_pose[0]
    elapsed = np.arange(1, per_pose + 1) / t.sample_rate_hz
    kept_per_pose = int((elapsed >= settle_s - 1e-9).sum())
    assert ds.frame.groupby("pose_id").size().eq(kept_per_pose).all()
    assert report["dropped_settling"] == t.n_poses * (per_pose - kept_per_pose)
    assert report["counts"]["samples"] == t.n_poses * kept_per_pose


def test_default_settling_follows_the_imu_settling_and_dwell(ideal_neck, tmp_path):
    _record(ideal_neck, tmp_path / "run.mcap")  # quick: 1.5 s dwell
    _, report = build_dataset([tmp_path / "run.mcap"])
    assert report["settle_s"] == pytest.approx(0.75)


def test_payload_schedule_is_recorded(ideal_neck, tmp_path):
    t, _ = _record(ideal_neck, tmp_path / "run.mcap", "payload-schedule", dwell_s=0.2)
    f = read_logs(tmp_path / "run.mcap").frame
    assert sorted(np.unique(f.payload_kg)) == sorted(np.unique(t.payload_kg))
    assert [p for _, p in ideal_neck.payload_log] == sorted(set(t.payload_kg.tolist()))


def test_messages_are_validated_before_writing(tmp_path):
    meta = dict(neck="x", geometry={}, payload_kg=0, ik_model="a", ik_model_id="b",
                trajectory={}, seed=0)
    with Recorder(tmp_path / "v.mcap", meta, start_ns=0) as rec:
        with pytest.raises(InputError, match="finite"):
            rec.write_joint_state(0.0, [0.1, np.nan, 0.2])
        with pytest.raises(InputError, match="3 joints"):
            rec.write_joint_command(0.0, [0.1, 0.2])
        with pytest.raises(InputError, match="norm"):
            rec.write_imu(0.0, [0, 0, 0, 0.5])
        with pytest.raises(InputError, match="goes back"):
            rec.write_imu(1.0, [0, 0, 0, 1])
            rec.write_imu(0.5, [0, 0, 0, 1])
        with pytest.raises(InputError, match="pose_index"):
            rec.write_commanded_pose(2.0, 10, 0, 0, -1)
    with pytest.raises(InputError, match="missing keys"):
        Recorder(tmp_path / "w.mcap", {"neck": "x"})


def test_missing_topic_and_unknown_schema_are_clear_errors(tmp_path):
    from mcap.writer import Writer

    p = tmp_path / "other.mcap"
    with open(p, "wb") as f:
        w = Writer(f)
        w.start(profile="ros2")
        sid = w.register_schema("my_msgs/msg/Thing", "ros2msg", b"float64 x\n")
        cid = w.register_channel("/neck/imu", "cdr", sid)
        w.add_message(cid, log_time=1, publish_time=1, data=b"\x00\x01\x00\x00" + b"\x00" * 8)
        w.finish()
    with pytest.raises(ConfigError, match="schema my_msgs/msg/Thing"):
        read_logs(p)
    p2 = tmp_path / "few.mcap"
    meta = dict(neck="x", geometry={}, payload_kg=0, ik_model="a", ik_model_id="b", trajectory={}, seed=0)
    with Recorder(p2, meta, start_ns=0) as rec:
        rec.write_imu(0.0, [0, 0, 0, 1])
    with pytest.raises(ConfigError, match="/neck/joint_states .* is missing"):
        read_logs(p2)
    (tmp_path / "not.mcap").write_bytes(b"hello world, not mcap")
    with pytest.raises(ConfigError, match="not an MCAP file"):
        read_logs(tmp_path / "not.mcap")


def test_grouped_split_over_many_files(ideal_neck, tmp_path):
    paths = []
    for k, traj in enumerate(["quick", "spiral"]):
        _record(ideal_neck, tmp_path / f"r{k}.mcap", traj, **({"n_poses": 20} if traj == "spiral" else {}))
        paths.append(tmp_path / f"r{k}.mcap")
    ds, _ = build_dataset(paths, settle_s=0.1, seed=5)
    f = ds.frame
    assert not set(f.pose_id[f.split == "train"]) & set(f.pose_id[f.split == "val"])
    key = ["cmd_inclination_deg", "cmd_orientation_deg", "payload_kg"]
    tr = set(map(tuple, f.loc[f.split == "train", key].to_numpy()))
    va = set(map(tuple, f.loc[f.split == "val", key].to_numpy()))
    assert tr and va and not tr & va
    assert f.pose_id.nunique() == 6 + 20
    assert len(ds.manifest["sources"]) == 2 and all(s["sha256"] for s in ds.manifest["sources"])
