"""Synchronous delivery on the virtual bus (LockstepBus) changes nothing but the threads:
the same frames in the same order as python-can's threaded virtual bus, the same neck,
and the drives' PDOs packed as canopen packs them."""

import contextlib
import struct

import can
import numpy as np
import pytest
from hw_helpers import read_trace, statuswords, syncs

from neckid.hardware.bus import LockstepBus
from neckid.hardware.config import HardwareConfig
from neckid.hardware.neck import HardwareFault
from neckid.hardware.protocol import COB_HEARTBEAT, COB_TPDO1, OBJ
from neckid.hardware.simulated import FaultInjection
from neckid.hardware.virtual import open_virtual_neck
from neckid.ik import analytical_ik
from neckid.necks import get_neck
from neckid.twin import VirtualNeck

GEOMETRY = get_neck("thesis-soft")
NODES = HardwareConfig().node_ids


def _run(tmp_path, name, lockstep, faults=()):
    """Two poses on the virtual bus (pp), traced; returns the frames and what the host read."""
    ik = analytical_ik(GEOMETRY)
    reads, fault = [], None
    with contextlib.ExitStack() as stack:
        sim = VirtualNeck(GEOMETRY, seed=0).simulator()
        neck, _ = open_virtual_neck(stack, GEOMETRY, sim, config=HardwareConfig(), ik=ik,
                                    can_trace=tmp_path / f"{name}.asc", lockstep=lockstep, faults=faults)
        try:
            with neck:
                for inc, ori in ((8.0, 30.0), (12.0, 200.0)):
                    neck.command(ik.motor_angles(np.array([inc]), np.array([ori]))[0])
                    for _ in range(12):
                        neck.advance(0.05)
                        pos, vel, cur = neck.read_encoders()
                        reads.append(np.r_[neck.time_s, pos, vel, cur, neck.read_imu().quaternion_xyzw])
        except HardwareFault as exc:
            fault = [(f.kind, f.node_id, f.t_s) for f in exc.faults]
    frames = [(f.can_id, f.data, f.error) for f in read_trace(tmp_path / f"{name}.asc")]
    return frames, np.array(reads), fault


@pytest.mark.parametrize("faults", [(), (FaultInjection("overcurrent", 0.4, 2),)], ids=["clean", "fault"])
def test_lockstep_gives_the_threaded_frames_and_run(tmp_path, faults):
    fa, ra, xa = _run(tmp_path, "threaded", False, faults)
    fb, rb, xb = _run(tmp_path, "lockstep", True, faults)
    assert len(fa) > 500
    assert fa == fb
    np.testing.assert_array_equal(ra, rb)
    assert xa == xb
    assert (xb is not None) == bool(faults)


def test_every_sync_is_answered_before_the_next(tmp_path):
    _run(tmp_path, "order", True)
    traced = read_trace(tmp_path / "order.asc")
    sync_at = [f.index for f in syncs(traced)]
    for node in NODES:
        tpdo = [i for i, _ in statuswords(traced, node)]
        # Once the drive is operational, exactly one TPDO1 between consecutive SYNCs, after the first.
        first = next(k for k, s in enumerate(sync_at) if s > tpdo[0]) - 1
        for k in range(first, len(sync_at) - 3):
            assert sum(sync_at[k] < i < sync_at[k + 1] for i in tpdo) == 1


def test_tpdos_are_packed_as_canopen_packs_them_and_sdo_reads_are_live():
    with contextlib.ExitStack() as stack:
        sim = VirtualNeck(GEOMETRY, seed=0).simulator()
        neck, rig = open_virtual_neck(stack, GEOMETRY, sim, ik=analytical_ik(GEOMETRY))
        with neck:
            neck.command(analytical_ik(GEOMETRY).motor_angles(np.array([10.0]), np.array([45.0]))[0])
            neck.advance(0.1)  # mid-move: non-trivial velocity and current
            for drive, host in zip(rig.drives, neck.drives):
                values = drive.actual_values()
                assert values[2] != 0
                for no in (1, 2):
                    pdo_map = drive.node.tpdo[no]
                    for var in pdo_map.map:  # canopen's own encoding of the same values
                        var.raw = values[{OBJ["statusword"]: 0, OBJ["position_actual"]: 1,
                                          OBJ["velocity_actual"]: 2, OBJ["current_actual"]: 3}[var.od.index]]
                    assert drive.pack_tpdo(no, values) == bytes(pdo_map.data)
                # The host decoded the last TPDOs into these, and an SDO read gives the same.
                assert (host.statusword, host.position_counts, host.velocity_counts_s,
                        host.current_permille) == values
                assert host.node.sdo[OBJ["position_actual"]].raw == values[1]
                assert host.node.sdo[OBJ["statusword"]].raw == values[0]


def test_delivery_is_first_in_first_out_and_a_plain_bus_sees_the_same_order():
    channel = "lockstep-order"
    a, b = LockstepBus(channel), LockstepBus(channel)
    tap = can.Bus(interface="virtual", channel=channel)
    got_a, got_b = [], []

    class Echo(can.Listener):
        def __init__(self, bus, log, reply):
            self.bus, self.log, self.reply = bus, log, reply

        def on_message_received(self, msg):
            self.log.append(msg.arbitration_id)
            if self.reply and msg.arbitration_id < 0x100:  # answer twice, as a drive answers a SYNC
                for k in (1, 2):
                    self.bus.send(can.Message(arbitration_id=msg.arbitration_id + 0x100 * k, data=b"",
                                              is_extended_id=False))

    try:
        a.attach([Echo(a, got_a, False)])
        b.attach([Echo(b, got_b, True)])
        for cid in (0x10, 0x20):
            a.send(can.Message(arbitration_id=cid, data=b"\x01", is_extended_id=False))
        assert got_b == [0x10, 0x20]
        assert got_a == [0x110, 0x210, 0x120, 0x220]  # each answer after its cause, in order
        seen = [tap.recv(1.0).arbitration_id for _ in range(6)]
        assert seen == [0x10, 0x110, 0x210, 0x20, 0x120, 0x220]
        assert a.recv(0.01) is None  # attached: nothing waits in a queue
    finally:
        for bus in (a, b, tap):
            bus.shutdown()


def test_an_unattached_lockstep_bus_is_an_ordinary_virtual_bus():
    channel = "lockstep-plain"
    a, plain = LockstepBus(channel), can.Bus(interface="virtual", channel=channel)
    try:
        plain.send(can.Message(arbitration_id=COB_HEARTBEAT + 1, data=b"\x05", is_extended_id=False))
        msg = a.recv(1.0)
        assert msg.arbitration_id == COB_HEARTBEAT + 1 and bytes(msg.data) == b"\x05"
        a.send(can.Message(arbitration_id=COB_TPDO1 + 1, data=struct.pack("<Hi", 0x27, -5),
                           is_extended_id=False))
        back = plain.recv(1.0)
        assert back.arbitration_id == COB_TPDO1 + 1 and struct.unpack("<Hi", back.data) == (0x27, -5)
    finally:
        a.shutdown()
        plain.shutdown()


@pytest.mark.parametrize("names", [("Statusword", "Position actual value"),
                                   ("Velocity actual value", "Current actual value"),
                                   ("Controlword", "Target position")])
def test_pdo_value_decodes_as_canopen_decodes(names):
    """The struct layout both ends use (pdo_fields / pdo_value) gives canopen's own
    decoding of the same bytes, for random data, signed and unsigned fields alike."""
    import canopen

    from neckid.hardware.protocol import EDS_PATH, pdo_fields, pdo_value

    node = canopen.RemoteNode(5, EDS_PATH)
    pdo_map = node.tpdo[1]
    pdo_map.clear()
    for name in names:
        pdo_map.add_variable(name)
    fields = pdo_fields(pdo_map)
    assert set(fields) == set(names)  # whole bytes, fixed sizes: every field by struct
    rng = np.random.default_rng(3)
    n = len(pdo_map.data)
    for data in [bytes(n), b"\xff" * n, *(rng.integers(0, 256, n, dtype=np.uint8).tobytes() for _ in range(200))]:
        pdo_map.data = bytearray(data)
        for name in names:
            assert pdo_value(pdo_map, fields, name) == int(pdo_map[name].raw)


def test_pdo_value_falls_back_to_canopen_off_the_byte_grid():
    """A field at a bit offset has no struct layout: pdo_value reads it through canopen."""
    import canopen

    from neckid.hardware.protocol import EDS_PATH, pdo_fields, pdo_value

    node = canopen.RemoteNode(5, EDS_PATH)
    pdo_map = node.tpdo[1]
    pdo_map.clear()
    pdo_map.add_variable("Statusword", length=4)  # a 4-bit field (CiA 301 allows any bit length)
    pdo_map.add_variable("Position actual value")  # at bit 4: off the byte grid
    fields = pdo_fields(pdo_map)
    assert fields == {}
    pdo_map.data = bytearray(b"\x5a\x12\x34\x56\x78")
    for name in ("Statusword", "Position actual value"):
        assert pdo_value(pdo_map, fields, name) == int(pdo_map[name].raw)
