"""End to end on the virtual bus, both modes: every pose reached, the MCAP log complete,
and the CAN trace (read back with can.LogReader) following CiA 301 / CiA 402."""


import numpy as np
import pytest
from hw_helpers import (
    NODES, PERIOD, controlwords, heartbeats, model_folder, nmt_commands, read_trace, rising_bit4,
    statuswords, syncs, targets,
)

from neckid.hardware.config import HardwareConfig
from neckid.cli.cmd_deploy import deploy
from neckid.hardware.protocol import NMT_PRE_OPERATIONAL, NMT_START, State402, state_of
from neckid.hardware.units import counts_per_rad
from neckid.ik import analytical_ik, load_model
from neckid.logs import messages as m
from neckid.logs.reader import read_log
from neckid.necks import get_neck
from neckid.trajectories import load_trajectory

GEOMETRY = get_neck("thesis-soft")
# The "quick" trajectory with a shorter dwell (the suite runs on two cores): each move
# still ends well inside its dwell at the profile velocity.
TRAJ = load_trajectory("quick", dwell_s=0.8)


@pytest.fixture(scope="module", params=["pp", "csp"])
def run(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp(f"deploy-{request.param}")
    if request.param == "pp":
        ik = analytical_ik(GEOMETRY)
    else:
        ik = load_model(model_folder(tmp / "model"), geometry=GEOMETRY)
    summary = deploy(GEOMETRY, ik, TRAJ, bus="virtual", mode=request.param, log_path=tmp / "run.mcap",
                     can_trace=tmp / ("run.asc" if request.param == "pp" else "run.blf"), start_ns=0)
    targets_rad = np.asarray(ik.motor_angles(TRAJ.inclination_deg, TRAJ.orientation_deg), float)
    return request.param, summary, read_trace(summary["can_trace"]), read_log(tmp / "run.mcap"), targets_rad


def test_reaches_every_pose(run):
    mode, summary, _, log, targets_rad = run
    assert summary["poses_reached"] == summary["poses"] == TRAJ.n_poses
    assert summary["faults"] == []
    # Independently from the log: the last measured angles of each pose are its targets.
    frame = log.frame
    one_count = 1.0 / counts_per_rad(HardwareConfig())
    for k in range(TRAJ.n_poses):
        last = frame[frame["pose_index"] == k].iloc[-1]
        measured = last[["theta1_rad", "theta2_rad", "theta3_rad"]].to_numpy(float)
        assert np.abs(measured - targets_rad[k]).max() <= 8 * one_count, (mode, k)


def test_log_holds_every_command_and_measurement(run):
    _, summary, _, log, _ = run
    n = TRAJ.n_samples
    msgs = summary["messages"]
    for topic in (m.TOPIC_JOINT_COMMANDS, m.TOPIC_COMMANDED_POSE, m.TOPIC_JOINT_STATES, m.TOPIC_IMU):
        assert msgs[topic] == n, topic
    meta = log.metadata[0]
    assert meta["plant"].startswith("neckid.hardware.CanNeck") and meta["can_mode"] == summary["mode"]


def test_trace_follows_cia402(run):
    mode, _, frames, _, _ = run
    nmt = nmt_commands(frames)
    for node in NODES:
        starts = [i for i, cs, n in nmt if cs == NMT_START and n == node]
        sets = targets(frames, node)
        assert starts and starts[0] < sets[0][0], "NMT start before the first set-point"
        # The enable sequence, in order, before the first set-point.
        cws = [cw for i, cw in controlwords(frames, node) if i < sets[0][0]]
        seq = [cw for k, cw in enumerate(cws) if k == 0 or cw != cws[k - 1]]
        assert seq[-3:] == [State402.CW_SHUTDOWN, State402.CW_SWITCH_ON, State402.CW_OPERATION_ENABLED]
        states = [state_of(sw) for _, sw in statuswords(frames, node)]
        assert "OPERATION ENABLED" in states
        # Clean shutdown: quick stop, disable voltage, NMT pre-operational.
        tail = [cw for _, cw in controlwords(frames, node)][-2:]
        assert tail == [State402.CW_QUICK_STOP, State402.CW_DISABLE_VOLTAGE]
        assert nmt[-1][1] == NMT_PRE_OPERATIONAL
        assert states[-1] == "SWITCH ON DISABLED"
        # The drive's heartbeat, produced every 20 ms of SYNC time.
        beats = heartbeats(frames, node)
        assert len(beats) >= 0.9 * len(syncs(frames)) * PERIOD / 0.02
        if mode == "pp":
            rises = rising_bit4(frames, node)
            # One rising bit 4 per pose, each after the target it validates and acknowledged by bit 12.
            assert len(rises) == TRAJ.n_poses
            for r in rises:
                assert any(i < r for i, _ in sets[1:])
                assert any(i > r and sw & 0x1000 for i, sw in statuswords(frames, node))


def test_csp_stream_is_rate_limited(run):
    mode, _, frames, _, _ = run
    if mode != "csp":
        pytest.skip("pp sends one target per pose")
    per_period = GEOMETRY.limits.motor_velocity_max_rad_s * PERIOD * counts_per_rad(HardwareConfig())
    for node in NODES:
        counts = np.array([c for _, c in targets(frames, node)])
        assert len(counts) > TRAJ.n_poses * 10  # streamed, not one per pose
        assert np.abs(np.diff(counts)).max() <= per_period + 1
        # exactly one set-point per SYNC period while streaming (before each SYNC)
        for a, b in zip(targets(frames, node)[1:], targets(frames, node)[2:]):
            assert any(f.index in range(a[0], b[0]) for f in syncs(frames))
