"""Fault injection on the virtual bus: every kind quick-stops or disables all three drives
within 100 ms of simulated time, no set-point follows, the run fails, the log is complete."""

import math
import warnings

import pytest
from hw_helpers import (
    NODES, PERIOD, controlwords, read_trace, rising_bit4, sdo_aborts, short_trajectory, statuswords,
    sync_index_at, syncs_between, targets,
)

from neckid.cli.cmd_deploy import deploy
from neckid.hardware.neck import HardwareFault
from neckid.hardware.protocol import State402, state_of
from neckid.hardware.simulated import FAULT_KINDS, FaultInjection, parse_fault
from neckid.ik import analytical_ik
from neckid.logs import messages as m
from neckid.logs.reader import DamagedLogWarning, read_log
from neckid.necks import get_neck

GEOMETRY = get_neck("thesis-soft")
TRAJ = short_trajectory(0.4)
AT_S = 0.25  # inside the first pose's dwell (the sdo-abort strikes at the next pose's set-up)
EXPECTED = {"overcurrent": "emcy", "following-error": "emcy", "limit": "emcy", "silent": "silent",
            "sdo-abort": "sdo-abort", "bus-error": "bus-error", "imu-silent": "imu"}


@pytest.mark.parametrize("mode,kind", [("pp", k) for k in FAULT_KINDS]
                         + [("csp", "silent"), ("csp", "overcurrent"), ("csp", "bus-error")])
def test_fault_stops_all_three(mode, kind, tmp_path):
    ik = analytical_ik(GEOMETRY)
    with pytest.raises(HardwareFault) as info:
        deploy(GEOMETRY, ik, TRAJ, mode=mode, log_path=tmp_path / "run.mcap",
               can_trace=tmp_path / "run.asc", faults=[FaultInjection(kind, AT_S, 2)], start_ns=0)
    fault = info.value
    assert fault.faults[0].kind == EXPECTED[kind], fault.faults
    frames = read_trace(tmp_path / "run.asc")
    if kind == "sdo-abort":
        aborts = sdo_aborts(frames)
        assert aborts and aborts[0].node == NODES[1]
        t_fault_index = aborts[0].index
    else:
        # The rig injects at the first SYNC whose period ends at or after AT_S.
        t_fault_index = sync_index_at(frames, math.ceil(AT_S / PERIOD - 1e-9))
    for node in NODES:
        stops = [i for i, cw in controlwords(frames, node)
                 if i > t_fault_index and cw in (State402.CW_QUICK_STOP, State402.CW_DISABLE_VOLTAGE)]
        assert stops, node
        # within 100 ms of simulated time: at most 10 SYNC periods of 10 ms
        assert syncs_between(frames, t_fault_index, stops[0]) * PERIOD <= 0.1
        # no set-point after the fault, and no new-set-point edge
        assert not [i for i, _ in targets(frames, node) if i > t_fault_index]
        assert not [i for i in rising_bit4(frames, node) if i > t_fault_index]
        if node != NODES[1] or kind != "silent":
            last = state_of(statuswords(frames, node)[-1][1])
            assert last in ("SWITCH ON DISABLED", "FAULT", "QUICK STOP ACTIVE"), (node, last)
    # The log up to the fault is complete and closed: no salvage needed, samples up to the fault.
    with warnings.catch_warnings():
        warnings.simplefilter("error", DamagedLogWarning)
        log = read_log(tmp_path / "run.mcap")
    assert fault.summary["faults"] and fault.summary["poses_commanded"] >= 1
    # (log time starts after the ~40 ms enable sequence; samples every 20 ms)
    assert log.frame["t_s"].max() >= AT_S - 0.1
    counts = log.files[0]["messages"]
    # every measurement made is logged; the sample the fault cut short has its command only
    assert counts[m.TOPIC_IMU] == counts[m.TOPIC_JOINT_STATES] >= 1
    assert counts[m.TOPIC_JOINT_COMMANDS] - counts[m.TOPIC_JOINT_STATES] in (0, 1)


def test_parse_fault():
    assert parse_fault("overcurrent@2.5:3") == FaultInjection("overcurrent", 2.5, 3)
    assert parse_fault("silent@1") == FaultInjection("silent", 1.0, 1)
    from neckid.errors import InputError

    for bad in ("overcurrent", "melt@1", "silent@x", "silent@1:4", "silent@-1"):
        with pytest.raises(InputError):
            parse_fault(bad)


def test_lost_heartbeat_alone_stops_the_neck(tmp_path):
    """With the TPDO watch slackened, the heartbeat watch alone catches a silent drive
    (20 ms heartbeat, lost after 50 ms), still within 100 ms; no set-point follows the
    quick stop (those of the detection time went out before the host could know)."""
    from neckid.hardware.config import HardwareConfig

    cfg = HardwareConfig(missed_pdo_limit=1000)
    with pytest.raises(HardwareFault) as info:
        deploy(GEOMETRY, analytical_ik(GEOMETRY), TRAJ, mode="csp", log_path=tmp_path / "run.mcap",
               can_trace=tmp_path / "run.asc", faults=[FaultInjection("silent", AT_S, 3)], config=cfg)
    first = info.value.faults[0]
    assert first.kind == "heartbeat" and first.node_id == NODES[2]
    frames = read_trace(tmp_path / "run.asc")
    t_fault_index = sync_index_at(frames, math.ceil(AT_S / PERIOD - 1e-9))
    for node in NODES:
        stops = [i for i, cw in controlwords(frames, node) if i > t_fault_index and cw == State402.CW_QUICK_STOP]
        assert stops and syncs_between(frames, t_fault_index, stops[0]) * PERIOD <= 0.1
        assert not [i for i, _ in targets(frames, node) if i > stops[0]]


def test_hardware_fault_crosses_a_process_boundary_whole():
    # A process pool sends an exception back pickled; rebuilt from its message alone,
    # HardwareFault's constructor would get a string and the faults would be lost.
    import pickle

    from neckid.hardware.neck import Fault

    faults = [Fault("emcy", 2, 0.25, "overcurrent 0x2310"), Fault("bus-error", None, 0.27, "bus off")]
    exc = HardwareFault(faults)
    back = pickle.loads(pickle.dumps(exc))  # noqa: S301 - our own object, made in this test
    assert type(back) is HardwareFault
    assert back.faults == faults
    assert str(back) == str(exc)
