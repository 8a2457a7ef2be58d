"""Buses by name and CAN traces: what ``neckid deploy`` opens.

``virtual[:NAME]`` is python-can's in-process virtual bus (the simulated drives,
:class:`~neckid.hardware.simulated.VirtualRig`); ``socketcan:can0``,
``pcan:PCAN_USBBUS1`` and the other python-can interfaces are real buses.
:class:`CanTrace` writes every frame on the bus in a python-can log format
(``.asc`` or ``.blf``), which candump-style tools and :class:`can.LogReader` read.
"""

from __future__ import annotations

import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import can

from neckid.errors import ConfigError, InputError

__all__ = ["BusSpec", "parse_bus", "CanTrace"]

_TRACE_SUFFIXES = (".asc", ".blf")


@dataclass(frozen=True)
class BusSpec:
    """A bus named on the command line: ``virtual[:CHANNEL]`` or ``INTERFACE:CHANNEL``."""

    interface: str
    channel: str

    @property
    def virtual(self) -> bool:
        return self.interface == "virtual"


def parse_bus(text: str) -> BusSpec:
    """``virtual``, ``virtual:NAME``, ``socketcan:can0``, ``pcan:PCAN_USBBUS1``, ... as a BusSpec."""
    interface, _, channel = text.partition(":")
    if not interface:
        raise InputError(f"--bus {text!r}: expected virtual, socketcan:can0, pcan:PCAN_USBBUS1, ...")
    if interface == "virtual":
        # A fresh channel per run; no trailing digits, which BLF would read as a channel number.
        return BusSpec("virtual", channel or f"neckid-{uuid.uuid4().hex[:8]}-virtual")
    if interface not in can.VALID_INTERFACES:
        raise InputError(f"--bus {text!r}: unknown python-can interface {interface!r}")
    if not channel:
        raise InputError(f"--bus {text!r}: name the channel, e.g. {interface}:can0")
    return BusSpec(interface, channel)


class CanTrace:
    """Every frame on the bus to an ASC or BLF file, through a second (listen-only)
    handle on the same bus and a :class:`can.Notifier` with python-can's writer."""

    def __init__(self, path: str | os.PathLike, spec: BusSpec) -> None:
        path = Path(path)
        if path.suffix.lower() not in _TRACE_SUFFIXES:
            raise InputError(f"--can-trace {str(path)!r}: expected a .asc or .blf file")
        if path.exists():
            raise InputError(f"--can-trace {str(path)!r}: exists; neckid does not overwrite files")
        if spec.interface not in ("virtual", "socketcan"):
            raise ConfigError(f"--can-trace on {spec.interface}: only virtual and socketcan buses can be "
                              "opened twice (use candump on the bus instead)")
        self.path = path
        self.bus = can.Bus(interface=spec.interface, channel=spec.channel)
        self.writer = can.Logger(str(path))
        self.notifier = can.Notifier(self.bus, [self.writer], timeout=0.05)

    def close(self) -> None:
        # Let the listener drain what is already queued before stopping it.
        queue = getattr(self.bus, "queue", None)
        deadline = time.monotonic() + 2.0
        while queue is not None and not queue.empty() and time.monotonic() < deadline:
            time.sleep(0.01)
        time.sleep(0.1)
        self.notifier.stop()  # stops (flushes and closes) the writer too
        self.bus.shutdown()
        if self.notifier.exception is not None:
            raise ConfigError(f"--can-trace {str(self.path)!r}: the trace writer failed "
                              f"({self.notifier.exception}); the trace is incomplete")
