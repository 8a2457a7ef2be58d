"""Damaged logs: a file cut in half and one with a flipped byte (issue acceptance).

The expected counts come from the intact file through the ``mcap`` library (its
summary's chunk indexes and its own chunk decoder), not from neckid's scanner.
"""

import io
import warnings

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.data_stream import ReadDataStream
from mcap.stream_reader import breakup_chunk

from neckid.cli.main import main
from neckid.logs import DamagedLogWarning, Recorder, read_logs
from neckid.logs.reader import scan_file

META = dict(neck="x", geometry={}, payload_kg=0, ik_model="a", ik_model_id="b", trajectory={}, seed=0)


@pytest.fixture
def intact(tmp_path):
    """A 12 s log: 4 topics at 50 Hz, poses every 2 s, chunks flushed every second."""
    p = tmp_path / "intact.mcap"
    rng = np.random.default_rng(0)
    with Recorder(p, META, start_ns=10**18) as rec:
        for i in range(600):
            t = i * 0.02
            rec.write_joint_command(t, [0.1, 0.2, 0.3])
            rec.write_commanded_pose(t, 10.0, 90.0, 0.0, i // 100)
            q = rng.normal(size=4)
            rec.write_imu(t + 0.01, q / np.linalg.norm(q))
            rec.write_joint_state(t + 0.01, [0.1, 0.2, 0.3], [0, 0, 0], [0, 0, 0])
    return p


def _chunks(path):
    """(start, end, n_messages) of every chunk, from the mcap library."""
    data = path.read_bytes()
    with open(path, "rb") as f:
        idx = make_reader(f, validate_crcs=True).get_summary().chunk_indexes
    out = []
    for c in idx:
        rec = data[c.chunk_start_offset:c.chunk_start_offset + c.chunk_length]
        assert rec[0] == 0x06  # the chunk opcode
        chunk = Chunk.read(ReadDataStream(io.BytesIO(rec[9:])))
        n = sum(isinstance(r, Message) for r in breakup_chunk(chunk, validate_crc=True))
        out.append((c.chunk_start_offset, c.chunk_start_offset + c.chunk_length, n))
    return out


def test_intact_file_reads_without_warning(intact):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        log = read_logs(intact)
    assert len(log.frame) == 600
    assert sum(n for _, _, n in _chunks(intact)) == 2400


def test_cut_in_half_salvages_every_complete_chunk(intact, tmp_path):
    data = intact.read_bytes()
    cut = len(data) // 2
    p = tmp_path / "cut.mcap"
    p.write_bytes(data[:cut])
    chunks = _chunks(intact)
    complete = [c for c in chunks if c[1] <= cut]
    partial = [c for c in chunks if c[0] < cut < c[1]]
    expected = sum(n for _, _, n in complete)
    with pytest.warns(DamagedLogWarning, match=r"salvaged \d+ complete messages; lost \d+ bytes"):
        read_logs(p)
    r = scan_file(p).report()
    assert r["salvaged_messages"] == expected
    if partial:  # the cut falls inside a chunk: that chunk is lost, from its start
        assert r["lost_bytes"] == cut - partial[0][0]
        assert abs(r["lost_messages"] - partial[0][2]) <= 4  # estimated: one per channel at most
    assert r["lost_messages"] > 0


def test_flipped_byte_loses_exactly_one_chunk(intact, tmp_path):
    data = bytearray(intact.read_bytes())
    chunks = _chunks(intact)
    start, end, n_lost = chunks[len(chunks) // 2]
    data[(start + end) // 2] ^= 0xFF
    p = tmp_path / "flip.mcap"
    p.write_bytes(bytes(data))
    with pytest.warns(DamagedLogWarning, match="lost"):
        log = read_logs(p)
    r = scan_file(p).report()
    assert r["salvaged_messages"] == 2400 - n_lost
    assert r["lost_messages"] == n_lost and r["lost_messages_exact"] == n_lost
    assert r["lost_bytes"] == end - start
    assert len(log.frame) > 0


def test_flipped_length_field_resynchronises(intact, tmp_path):
    data = bytearray(intact.read_bytes())
    chunks = _chunks(intact)
    start, end, n_lost = chunks[3]
    data[start + 5] ^= 0x40  # a high byte of the chunk's record length
    p = tmp_path / "len.mcap"
    p.write_bytes(bytes(data))
    r = scan_file(p).report()
    assert r["salvaged_messages"] == 2400 - n_lost
    assert r["lost_messages"] == n_lost


@pytest.mark.parametrize("damage", ["cut", "flip"])
def test_dataset_build_reports_the_loss_and_never_tracebacks(intact, tmp_path, capsys, damage):
    data = bytearray(intact.read_bytes())
    if damage == "cut":
        data = data[: len(data) // 2]
    else:
        s, e, _ = _chunks(intact)[4]
        data[(s + e) // 2] ^= 0x01
    p = tmp_path / f"{damage}.mcap"
    p.write_bytes(bytes(data))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rc = main(["dataset", "build", str(p), "--out", str(tmp_path / "ds"), "--settle", "0.5"])
    out = capsys.readouterr()
    assert rc == 0, out.err
    text = out.out + out.err
    assert "salvaged" in text and "lost" in text
    assert (tmp_path / "ds" / "samples.parquet").is_file()


def test_abandoned_recording_keeps_everything_flushed(tmp_path):
    p = tmp_path / "crash.mcap"
    rec = Recorder(p, META, start_ns=0)
    for i in range(250):  # 5 s at 50 Hz
        t = i * 0.02
        rec.write_joint_command(t, [0.1, 0.2, 0.3])
        rec.write_commanded_pose(t, 10.0, 0.0, 0.0, 0)
        rec.write_imu(t + 0.01, [0, 0, 0, 1])
        rec.write_joint_state(t + 0.01, [0.1, 0.2, 0.3])
    size_before = p.stat().st_size
    # What a crash leaves: only what was flushed (at most about 1 s is missing).
    crashed = tmp_path / "crashed.mcap"
    crashed.write_bytes(p.read_bytes()[:size_before])
    rec.abandon()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        log = read_logs(crashed)
    assert log.frame.t_s.max() >= 5.0 - 1.0 - 0.05
