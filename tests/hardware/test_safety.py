"""Invalid targets never reach the bus (the frames are inspected), a refused target
stops the neck, and the CiA 402 state machine only moves when the host says so."""

import numpy as np
import pytest
from hw_helpers import NODES, VirtualSetup, controlwords, short_trajectory, targets

from neckid.cli.cmd_deploy import deploy
from neckid.errors import InputError
from neckid.hardware.neck import HardwareFault
from neckid.hardware.protocol import State402
from neckid.hardware.simulated import FaultInjection
from neckid.ik import analytical_ik
from neckid.necks import get_neck

GEOMETRY = get_neck("thesis-soft")


class _NanIK:
    """A model gone wrong: NaN motor angles for every pose (no validation of its own)."""

    model_id = "nan-model"

    def __init__(self, nan_at=None):
        self.base = analytical_ik(GEOMETRY)

    def motor_angles(self, inclination_deg, orientation_deg, payload_kg=None):
        th = np.array(self.base.motor_angles(inclination_deg, orientation_deg), float)
        th[..., 1] = np.nan
        return th


class _DomainIK:
    """The analytical IK with a training domain of inclinations up to 3 degrees."""

    def __init__(self):
        self.base = analytical_ik(GEOMETRY)
        self.model_id = "domain-model"
        self.strict_seen = []

    def motor_angles(self, *a, **k):
        return self.base.motor_angles(*a, **k)

    def describe(self):
        return self.base.describe()

    def check_domain(self, inclination_deg, orientation_deg, payload_kg=None, *, strict=False):
        self.strict_seen.append(strict)
        if np.max(inclination_deg) > 3 and strict:
            raise InputError(f"inclination {float(np.max(inclination_deg))} deg: outside the training domain 0..3 deg")


def _setpoints(frames):
    return {n: [c for _, c in targets(frames, n)] for n in NODES}


@pytest.mark.parametrize("mode", ["pp", "csp"])
def test_invalid_targets_never_reach_the_bus(mode):
    s = VirtualSetup(mode, ik=analytical_ik(GEOMETRY))
    try:
        s.neck.start()
        before = _setpoints(s.frames())
        # A pose outside the workspace: the IK refuses it before any command.
        with pytest.raises(InputError):
            s.neck.move_to((80.0, 0.0))
        # Beyond the neck's position limit (8 rad), and NaN (a bad IK output).
        for bad in ([9.0, 0.0, 0.0], [0.0, float("nan"), 0.0]):
            with pytest.raises(InputError):
                s.neck.command(bad)
        after = _setpoints(s.frames())
        assert after == before  # not one more set-point frame
        # A refused target is a fault: all three drives were stopped.
        for n in NODES:
            assert State402.CW_QUICK_STOP in [cw for _, cw in controlwords(s.frames(), n)]
        assert [d.state for d in s.rig.drives] == ["SWITCH ON DISABLED"] * 3
    finally:
        s.close()


def test_jump_over_the_rate_limit_is_refused():
    s = VirtualSetup("csp")
    try:
        s.neck.start()
        here = s.neck.read_encoders()[0]
        s.neck.send_setpoint(here + 0.15)  # 15 rad/s over 10 ms: inside the 20 rad/s limit
        s.neck.advance(0.01)
        before = _setpoints(s.frames())
        with pytest.raises(InputError, match="rate limit"):
            s.neck.send_setpoint(here + 0.15 + 0.25)
        assert _setpoints(s.frames()) == before
        assert [d.state for d in s.rig.drives] == ["SWITCH ON DISABLED"] * 3
    finally:
        s.close()


def test_nan_model_and_domain_refused_before_the_bus(tmp_path):
    traj = short_trajectory(0.2)
    with pytest.raises(InputError, match="finite"):
        deploy(GEOMETRY, _NanIK(), traj, log_path=tmp_path / "a.mcap", can_trace=tmp_path / "a.asc")
    # Refused before the bus opened: no trace, no log.
    assert not (tmp_path / "a.asc").exists() and not (tmp_path / "a.mcap").exists()
    ik = _DomainIK()
    with pytest.raises(InputError, match="training domain"):
        deploy(GEOMETRY, ik, traj, log_path=tmp_path / "b.mcap", can_trace=tmp_path / "b.asc")
    assert ik.strict_seen == [True]
    assert not (tmp_path / "b.asc").exists()


def test_nan_inside_the_plant_stops_the_neck():
    """A NaN that reaches the plant (the neck's own move_to through the model) is refused there too."""
    s = VirtualSetup("pp", ik=_NanIK())
    try:
        s.neck.start()
        before = _setpoints(s.frames())
        with pytest.raises(InputError, match="finite"):
            s.neck.move_to((10.0, 0.0))
        assert _setpoints(s.frames()) == before
    finally:
        s.close()


def test_drive_checks_its_software_limits():
    """0x607D is written at start-up from the neck's limits; a target beyond it that
    bypasses the host's checks is refused by the drive (EMCY 0xFF06) and stops the neck."""
    s = VirtualSetup("pp")
    try:
        s.neck.start()
        lim = s.rig.drives[0]._get(0x607D, 2)
        assert lim == round(GEOMETRY.limits.motor_position_max_rad * 49152 / (2 * np.pi))
        d = s.neck.drives[0]
        d.send_target_counts(lim + 100)
        d.send_controlword(State402.CW_OPERATION_ENABLED | 0x10)
        with pytest.raises(HardwareFault, match="0xFF06"):
            s.neck.advance(0.05)
        assert s.rig.drives[0].state == "FAULT"
        assert s.rig.drives[0].axis.position_rad == pytest.approx(0.0, abs=1e-3)
    finally:
        s.close()


def test_fault_reset_only_when_asked():
    s = VirtualSetup("pp", faults=[FaultInjection("overcurrent", 0.1, 1)])
    channel, rig = s.channel, s.rig
    try:
        s.neck.start()
        with pytest.raises(HardwareFault):
            s.neck.advance(0.2)
        assert rig.drives[0].state == "FAULT"
    finally:
        s.notifier.stop()
        s.tap.shutdown()
        s.host.shutdown()
    import can

    from neckid.hardware.neck import CanNeck

    for reset in (False, True):
        host = can.Bus(interface="virtual", channel=channel)
        neck = CanNeck(GEOMETRY, host, rig, mode="pp", fault_reset=reset, clock="sync")
        try:
            if not reset:
                with pytest.raises(HardwareFault, match="FAULT"):
                    neck.start()
                assert rig.drives[0].state == "FAULT"
            else:
                neck.start()
                assert [d.state for d in rig.drives] == ["OPERATION ENABLED"] * 3
        finally:
            neck.shutdown()
            host.shutdown()
    rig.close()


def test_ctrl_c_shuts_down_cleanly_and_closes_the_log(tmp_path):
    """A KeyboardInterrupt mid-run: quick stop, disable voltage, NMT pre-operational, and
    the MCAP log up to it readable without salvage."""
    import warnings

    from hw_helpers import nmt_commands

    from neckid.hardware.protocol import NMT_PRE_OPERATIONAL
    from neckid.logs.reader import DamagedLogWarning, read_log
    from neckid.logs.session import record_run, run_metadata

    ik = analytical_ik(GEOMETRY)
    s = VirtualSetup("csp", ik=ik)

    def interrupt(neck):
        if neck.time_s > 0.3:
            raise KeyboardInterrupt

    s.neck.on_cycle = interrupt
    traj = short_trajectory(0.4)
    meta = run_metadata(GEOMETRY, ik, traj, payload_kg=None, seed=0, plant="test")
    try:
        with pytest.raises(KeyboardInterrupt):
            with s.neck:
                record_run(s.neck, ik, traj, tmp_path / "r.mcap", metadata=meta, start_ns=0)
        frames = s.frames()
        for n in NODES:
            tail = [cw for _, cw in controlwords(frames, n)][-2:]
            assert tail == [State402.CW_QUICK_STOP, State402.CW_DISABLE_VOLTAGE]
        assert nmt_commands(frames)[-1][1] == NMT_PRE_OPERATIONAL
        assert [d.node.nmt.state for d in s.rig.drives] == ["PRE-OPERATIONAL"] * 3
        with warnings.catch_warnings():
            warnings.simplefilter("error", DamagedLogWarning)
            log = read_log(tmp_path / "r.mcap")
        assert 0.2 < log.frame["t_s"].max() <= 0.3
    finally:
        s.close()
