"""No motor passes the neck's position limit on validated targets, and one that does anyway
is a drive fault (the iPOS's software position limit 0x607D): all three drives stop, the
fault names the motor, its position and the limit, and nothing re-enables the drives."""

import contextlib
import uuid

import can
import numpy as np
import pytest

from neckid.errors import InputError
from neckid.hardware.config import HardwareConfig
from neckid.hardware.neck import CanNeck, HardwareFault
from neckid.hardware.protocol import EMCY_SOFT_LIMIT_POSITIVE
from neckid.hardware.simulated import VirtualRig
from neckid.hardware.virtual import open_virtual_neck
from neckid.ik import analytical_ik
from neckid.necks import get_neck
from neckid.twin import VirtualNeck

GEOMETRY = get_neck("thesis-soft")
LIMIT = GEOMETRY.limits.motor_position_max_rad
#: The drive's position loop passes a target it reaches at full speed by about 0.05 rad
#: (P gain 25 1/s on the velocity loop's 54.89 rad/s pole, damping 0.74).
LOOP_OVERSHOOT_RAD = 0.06


@pytest.mark.parametrize("first, second", [
    # Motor 1 at -10 rad/s at -1.0 rad, towards -2.41, when the second pose turns it back
    # to -0.76 rad: braking with its share of that move's acceleration (its 0.24 rad
    # against motor 3's 2.83 rad) took it past -8 rad.
    ((24.74, 297.97), (24.41, 197.85)),
    # Motor 1 at +10 rad/s towards 2.18 rad, turned back to -0.18 rad with a share of 0.24:
    # it ran on to 4.67 rad, 2.5 rad beyond both its targets.
    ((21.4, 57.8), (37.3, 185.8)),
])
def test_a_set_point_taken_in_motion_is_not_overrun(first, second):
    cfg = HardwareConfig()
    ik = analytical_ik(GEOMETRY)
    with contextlib.ExitStack() as stack:
        sim = VirtualNeck(GEOMETRY, seed=0).simulator()
        neck, _ = open_virtual_neck(stack, GEOMETRY, sim, config=cfg, ik=ik)
        with neck:
            a = ik.motor_angles(np.array([first[0]]), np.array([first[1]]))[0]
            b = ik.motor_angles(np.array([second[0]]), np.array([second[1]]))[0]
            neck.command(a)
            neck.advance(0.2)  # mid-move, at speed
            assert np.abs(neck.read_encoders()[1]).max() > 0.5 * cfg.profile_velocity_rad_s
            neck.command(b)
            lo = np.minimum(np.minimum(a, b), 0.0) - LOOP_OVERSHOOT_RAD
            hi = np.maximum(np.maximum(a, b), 0.0) + LOOP_OVERSHOOT_RAD
            for _ in range(300):
                neck.advance(cfg.sync_period_s)
                theta = sim.true_motor_angles()
                assert (theta >= lo).all() and (theta <= hi).all(), (theta, lo, hi)
            assert np.abs(sim.true_motor_angles() - b).max() < 1e-3  # and it got there


class _OvershootingAxes:
    """Three axes whose position loop lands ``overshoot_rad`` past every target (in the
    direction of the move) within one SYNC period: a drive that overshoots a target
    near the limit."""

    def __init__(self, overshoot_rad: float) -> None:
        self.axes = tuple(_Axis() for _ in range(3))
        self.overshoot_rad = overshoot_rad

    def commit(self) -> None:
        pass

    def advance(self, duration_s: float) -> None:
        for a in self.axes:
            if a.target_rad != a.goal_of:
                a.goal_of = a.target_rad
                a.position_rad = a.target_rad + np.sign(a.target_rad - a.position_rad) * self.overshoot_rad

    def hold(self) -> None:
        for a in self.axes:
            a.reset()


class _Axis:
    def __init__(self) -> None:
        self.position_rad = self.target_rad = self.goal_of = 0.0
        self.velocity_rad_s = self.current_a = 0.0

    def set_target(self, rad: float) -> None:
        self.target_rad = float(rad)

    def reset(self) -> None:
        self.target_rad = self.goal_of = self.position_rad

    @property
    def following_error_rad(self) -> float:
        return self.target_rad - self.position_rad


@contextlib.contextmanager
def _overshooting_rig(overshoot_rad: float = 0.1):
    """A started host on a rig whose drives overshoot every target by ``overshoot_rad``."""
    channel = f"test-limit-{uuid.uuid4().hex[:8]}"
    rig = VirtualRig(None, channel, motion=_OvershootingAxes(overshoot_rad))
    host = can.Bus(interface="virtual", channel=channel)
    neck = CanNeck(GEOMETRY, host, None, clock="sync")
    try:
        neck.start()
        yield neck, rig
    finally:
        neck.shutdown()
        host.shutdown()
        rig.close()


def test_a_motor_past_its_limit_is_a_drive_fault_that_stops_all_three():
    with _overshooting_rig() as (neck, rig):
        target = np.array([LIMIT - 0.05, 0.5, -0.5])  # valid: within the limit
        neck.command(target)
        with pytest.raises(HardwareFault) as info:
            neck.advance(0.5)
        faults = info.value.faults
        limit_faults = [f for f in faults if f.kind == "position-limit"]
        assert [f.node_id for f in limit_faults] == [neck.drives[0].node_id]
        detail = limit_faults[0].detail
        assert detail.startswith("motor 1 at ") and detail.endswith(f"limit of +-{LIMIT} rad")
        # the position the drive reported (whole counts: within one count of 8.05 rad)
        assert float(detail.split()[3]) == pytest.approx(LIMIT + 0.05, abs=2.0 / neck._cpr)
        # The drive tripped on its own software limit (its EMCY) ...
        assert any(f.kind == "emcy" and f.node_id == neck.drives[0].node_id and "FF06" in f.detail for f in faults)
        assert (EMCY_SOFT_LIMIT_POSITIVE in [code for _, code in rig.drives[0].faults])
        # ... and the host stopped all three: the others quick-stopped and disabled.
        assert rig.drives[0].state == "FAULT"
        assert [d.state for d in rig.drives[1:]] == ["SWITCH ON DISABLED"] * 2
        # Nothing re-enables them: the neck takes no command, the faulted drive stays in FAULT.
        with pytest.raises(InputError):
            neck.command(target)
        assert rig.drives[0].state == "FAULT"


def test_a_motor_within_its_limit_runs_on():
    """The same overshooting drive on a target 0.2 rad inside the limit: no fault."""
    with _overshooting_rig() as (neck, rig):
        neck.command(np.array([LIMIT - 0.2, 0.5, -0.5]))
        neck.advance(0.5)
        assert neck.read_encoders()[0][0] == pytest.approx(LIMIT - 0.1, abs=1e-3)
        assert [d.state for d in rig.drives] == ["OPERATION ENABLED"] * 3
