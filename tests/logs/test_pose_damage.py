"""Damage in one pose is handled in that pose alone (dataset build).

A 12 s log with a pose every 2 s (settling window 1 s by default) is damaged in
one chunk (a flipped byte: the chunk fails its CRC) or cut anywhere. The oracle
is the intact log: every pose the damage did not touch keeps exactly the samples
it keeps from the intact file, with the same 1 s window, and the damaged pose
keeps only samples at least 1 s after its true command time (known from how the
log was written), or is dropped and counted.
"""

import os
import warnings

import numpy as np
import pytest
from hypothesis import given, settings

from damaged_inputs import damaged_mcap, mcap_records
from neckid.datasets.builder import build_dataset
from neckid.errors import NeckidError
from neckid.logs import Recorder
from neckid.logs.reader import scan_file

META = dict(neck="x", geometry={}, payload_kg=0, ik_model="a", ik_model_id="b",
            trajectory={"n_poses": 6}, seed=0)
DWELL_S, RATE_HZ, N_POSES = 2.0, 50, 6


def _write(path):
    rng = np.random.default_rng(1)
    with Recorder(path, META, start_ns=10**18) as rec:
        for i in range(int(N_POSES * DWELL_S * RATE_HZ)):
            t = i / RATE_HZ
            pose = int(t // DWELL_S)
            rec.write_joint_command(t, [0.1, 0.2, 0.3])
            rec.write_commanded_pose(t, 10.0 + pose, 90.0, 0.0, pose)
            q = rng.normal(size=4)
            rec.write_imu(t + 0.5 / RATE_HZ, q / np.linalg.norm(q))
            rec.write_joint_state(t + 0.5 / RATE_HZ, [0.1, 0.2, 0.3], [0, 0, 0], [0, 0, 0])
        rec.poses_recorded = N_POSES


@pytest.fixture(scope="module")
def intact(tmp_path_factory):
    p = tmp_path_factory.mktemp("dmg") / "intact.mcap"
    _write(p)
    return p


def _build(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_dataset([path], **kw)


def _by_pose(ds):
    """cmd inclination (one per pose here) -> sorted kept sample times, s since the pose's command."""
    f = ds.frame
    return {round(c, 6): np.sort(g.t_s.to_numpy()) for c, g in f.groupby("cmd_inclination_deg")}


def _first_ns(path):
    scan = scan_file(path)
    return min(msgs[0][0] for msgs in scan.messages.values() if msgs)


def _check_against_intact(damaged_path, intact_path):
    ds0, rep0 = _build(intact_path)
    ds, rep = _build(damaged_path)
    assert rep0["settle_s"] == 1.0
    clean = _by_pose(ds0)
    got = _by_pose(ds)
    # t_s counts from a file's first surviving message: realign on the writer's clock.
    shift = (_first_ns(damaged_path) - _first_ns(intact_path)) * 1e-9
    damaged_poses = {round(10.0 + d["pose_index"], 6): d for d in rep["damaged_poses"]}
    for k, v in got.items():
        true_cmd = (k - 10.0) * DWELL_S  # writer clock; ds0's t_s is the writer's clock
        if k in damaged_poses:
            # At least its window after the true command; the window is the run's
            # (1 s) or, with no intact pose left to say so, the full 2 s.
            window = damaged_poses[k]["window_s"]
            assert window in (1.0, 2.0)
            assert (v + shift >= true_cmd + window - 1e-9).all(), k
            assert set(np.round(v + shift, 6)) <= set(np.round(clean[k], 6))
        else:
            np.testing.assert_allclose(v + shift, clean[k], atol=1e-9)
    c = rep["poses"]
    assert c["kept"] + c["dropped"] == c["segments"]
    assert c["dropped"] == sum(c["dropped_by_reason"].values())
    assert len(got) == c["kept"]
    return rep


def test_intact_log_has_a_1s_window_for_every_pose(intact):
    ds, rep = _build(intact)
    assert rep["settle_s"] == 1.0 and rep["poses"]["dropped"] == 0 and not rep["damaged_poses"]
    assert ds.frame.groupby("pose_id").size().eq(int(RATE_HZ * DWELL_S / 2)).all()


@pytest.mark.parametrize("k", range(12))
def test_one_damaged_chunk_changes_only_its_pose(intact, tmp_path, k):
    data = bytearray(intact.read_bytes())
    chunks = [r for r in mcap_records(bytes(data)) if r[1] == 0x06]
    s, _, e = chunks[k]
    data[(s + e) // 2] ^= 0xFF
    p = tmp_path / "flip.mcap"
    p.write_bytes(bytes(data))
    _, rep = _build(p)
    assert rep["settle_s"] == 1.0  # one damaged pose does not shrink the others' window
    rep = _check_against_intact(p, intact)
    damaged = rep["damaged_poses"]
    # A chunk is 1 s: it holds the first or the second half of one pose.
    pose = k // 2
    assert pose in {d["pose_index"] for d in damaged}
    if k % 2 == 0 and pose > 0:  # first half lost: the start is unknown, nothing is 1 s after it
        d = next(d for d in damaged if d["pose_index"] == pose)
        assert "start lost" in d["damage"] and d["kept"] == 0
        assert rep["poses"]["dropped_by_reason"].get("start lost", 0) >= 1


def test_any_damage_keeps_intact_poses_exact(intact, tmp_path_factory):
    data = intact.read_bytes()

    @settings(max_examples=int(os.environ.get("NECKID_DAMAGE_EXAMPLES", 40)), database=None)
    @given(case=damaged_mcap(data))
    def run(case):
        name, damaged = case
        p = tmp_path_factory.mktemp("any") / "d.mcap"
        p.write_bytes(damaged)
        try:
            _check_against_intact(p, intact)
        except NeckidError as exc:  # nothing usable left: one plain line
            assert "\n" not in str(exc) and "np." not in str(exc)

    run()
