"""Helpers of the hardware tests: runs on the virtual bus and their CAN traces, read back
with python-can's LogReader and decoded with the CiA 301 / CiA 402 layouts.

(A plain module, not conftest.py: several test folders have a conftest.)
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import can
import numpy as np

from neckid.hardware.config import HardwareConfig
from neckid.hardware.protocol import (
    COB_HEARTBEAT, COB_RPDO1, COB_RPDO2, COB_SDO_TX, COB_SYNC, COB_TPDO1, CW_NEW_SET_POINT,
)
from neckid.trajectories import trajectory_from_dict

NODES = HardwareConfig().node_ids
PERIOD = HardwareConfig().sync_period_s


def short_trajectory(dwell_s: float = 0.4):
    """Two poses, a short dwell: the fault and safety tests' run."""
    return trajectory_from_dict({"name": "short", "kind": "poses", "poses_deg": [[6, 0], [6, 120]],
                                 "dwell_s": dwell_s, "sample_rate_hz": 50, "payload_kg": 0.0})


@dataclass
class Frame:
    index: int
    can_id: int
    data: bytes
    error: bool

    @property
    def node(self) -> int:
        return self.can_id & 0x7F

    @property
    def base(self) -> int:
        return self.can_id & ~0x7F


def read_trace(path) -> list[Frame]:
    """Every frame of an ASC/BLF trace, in order (can.LogReader)."""
    out = []
    for i, msg in enumerate(can.LogReader(str(path))):
        out.append(Frame(i, msg.arbitration_id, bytes(msg.data), bool(msg.is_error_frame)))
    return out


def syncs(frames) -> list[Frame]:
    return [f for f in frames if f.can_id == COB_SYNC and not f.error]


def controlwords(frames, node) -> list[tuple[int, int]]:
    """(frame index, controlword) of the RPDO1 frames to ``node``."""
    return [(f.index, struct.unpack_from("<H", f.data)[0]) for f in frames
            if not f.error and f.can_id == COB_RPDO1 + node]


def targets(frames, node) -> list[tuple[int, int]]:
    """(frame index, target counts) of the RPDO2 frames (set-points) to ``node``."""
    return [(f.index, struct.unpack_from("<i", f.data)[0]) for f in frames
            if not f.error and f.can_id == COB_RPDO2 + node]


def statuswords(frames, node) -> list[tuple[int, int]]:
    return [(f.index, struct.unpack_from("<H", f.data)[0]) for f in frames
            if not f.error and f.can_id == COB_TPDO1 + node]


def nmt_commands(frames) -> list[tuple[int, int, int]]:
    """(frame index, command specifier, node) of the NMT frames."""
    return [(f.index, f.data[0], f.data[1]) for f in frames if f.can_id == 0 and not f.error]


def heartbeats(frames, node) -> list[int]:
    return [f.index for f in frames if f.can_id == COB_HEARTBEAT + node]


def sdo_aborts(frames) -> list[Frame]:
    return [f for f in frames if f.base == COB_SDO_TX and f.data and f.data[0] == 0x80]


def rising_bit4(frames, node) -> list[int]:
    """Frame indices where the controlword's new-set-point bit rises."""
    out, prev = [], 0
    for i, cw in controlwords(frames, node):
        if cw & CW_NEW_SET_POINT and not prev & CW_NEW_SET_POINT:
            out.append(i)
        prev = cw
    return out


def sync_index_at(frames, k: int) -> int:
    """Frame index of the k-th SYNC (1-based)."""
    return syncs(frames)[k - 1].index


def syncs_between(frames, start_index: int, end_index: int) -> int:
    return sum(1 for f in syncs(frames) if start_index < f.index <= end_index)


def model_folder(path):
    """A small tanh MLP trained on the analytical IK of thesis-soft, exported as a model folder."""
    import pandas as pd

    from neckid.datasets import Dataset, grouped_split
    from neckid.ik.analytical import analytical_ik
    from neckid.models.config_train import train_config_from_dict
    from neckid.models.folder import export_model
    from neckid.models.trainer import train
    from neckid.necks import get_neck

    geometry = get_neck("thesis-soft")
    ik = analytical_ik(geometry)
    rows, pid = [], 0
    for inc in range(0, 35, 5):
        for ori in range(0, 360, 15):
            th = ik.motor_angles(float(inc), float(ori))
            rows.append(dict(pose_id=pid, t_s=0.0, inclination_deg=float(inc), orientation_deg=float(ori),
                             payload_kg=0.0, theta1_rad=th[0], theta2_rad=th[1], theta3_rad=th[2],
                             cmd_inclination_deg=float(inc), cmd_orientation_deg=float(ori),
                             cmd_theta1_rad=th[0], cmd_theta2_rad=th[1], cmd_theta3_rad=th[2],
                             split="train", source="fixture"))
            pid += 1
    frame = pd.DataFrame(rows)
    frame["split"] = grouped_split(frame["pose_id"].to_numpy(), 0.7, 0)
    data = Dataset(frame, {"neck": geometry.name, "generator": "tests.hardware", "seed": 0})
    cfg = train_config_from_dict({"name": "hw", "model": {"hidden": [8, 8], "activation": "tanh"},
                                  "trainer": {"epochs": 30, "batch_size": "full", "learning_rate": 0.01,
                                              "weight_decay": 0.0, "seed": 0}})
    res = train(cfg, data, progress=False)
    export_model(res, path, geometry)
    return path


def motors_within(pos, target, counts: float = 8) -> bool:
    return bool(np.abs(np.asarray(pos) - np.asarray(target)).max() <= counts / (HardwareConfig().counts_per_turn / (2 * np.pi)))


class VirtualSetup:
    """A virtual neck, its simulated drives, the host's CanNeck and a tap on the bus
    that keeps every frame (in memory), for the tests that inspect frames."""

    def __init__(self, mode="pp", ik=None, faults=(), fault_reset=False, channel=None):
        import uuid

        from neckid.hardware.neck import CanNeck
        from neckid.hardware.simulated import VirtualRig
        from neckid.necks import get_neck
        from neckid.twin import VirtualNeck

        self.channel = channel or f"test-{uuid.uuid4().hex[:8]}"
        self.geometry = get_neck("thesis-soft")
        self.rig = VirtualRig(VirtualNeck(self.geometry).simulator(), self.channel, faults=faults)
        self.tap = can.Bus(interface="virtual", channel=self.channel)
        self.buffer = can.BufferedReader()
        self.notifier = can.Notifier(self.tap, [self.buffer], timeout=0.05)
        self.host = can.Bus(interface="virtual", channel=self.channel)
        self.neck = CanNeck(self.geometry, self.host, self.rig, mode=mode, ik=ik, fault_reset=fault_reset,
                            clock="sync")
        self._frames = []

    def frames(self) -> list[Frame]:
        import time

        # Every frame sent is already queued on the tap (the virtual bus copies it on
        # send); wait until the tap's listener has taken them all.
        deadline = time.monotonic() + 5.0
        while not self.tap.queue.empty() and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.05)
        while True:
            msg = self.buffer.get_message(timeout=0.05)
            if msg is None:
                break
            self._frames.append(Frame(len(self._frames), msg.arbitration_id, bytes(msg.data),
                                      bool(msg.is_error_frame)))
        return list(self._frames)

    def close(self):
        self.neck.shutdown()
        self.notifier.stop()
        self.tap.shutdown()
        self.host.shutdown()
        self.rig.close()
