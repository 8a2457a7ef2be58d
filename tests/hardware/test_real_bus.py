"""On a real neck (``pytest --hardware``, bus from NECKID_CAN_BUS, e.g. socketcan:can0):
start, a 5 degree move and back, clean shutdown. Off by default."""

import os

import numpy as np
import pytest

pytestmark = pytest.mark.hardware


def test_first_safe_move():
    import can

    from neckid.hardware import CanNeck, HardwareConfig
    from neckid.hardware.bus import parse_bus
    from neckid.ik import analytical_ik
    from neckid.necks import get_neck

    spec = parse_bus(os.environ.get("NECKID_CAN_BUS", "socketcan:can0"))
    ids = tuple(int(x) for x in os.environ.get("NECKID_NODE_IDS", "1,2,3").split(","))
    g = get_neck(os.environ.get("NECKID_NECK", "thesis-soft"))
    ik = analytical_ik(g)
    bus = can.Bus(interface=spec.interface, channel=spec.channel)
    try:
        with CanNeck(g, bus, None, config=HardwareConfig(node_ids=ids), mode="pp", ik=ik) as neck:
            assert [d.state for d in neck.drives] == ["OPERATION ENABLED"] * 3
            target = neck.move_to((5.0, 0.0))
            assert np.abs(neck.read_encoders()[0] - target).max() < 1e-3
            neck.move_to((0.0, 0.0))
        assert [d.state for d in neck.drives] == ["SWITCH ON DISABLED"] * 3
    finally:
        bus.shutdown()
