"""Buses by name and CAN traces: what ``neckid deploy`` opens.

``virtual[:NAME]`` is python-can's in-process virtual bus (the simulated drives,
:class:`~neckid.hardware.simulated.VirtualRig`); ``socketcan:can0``,
``pcan:PCAN_USBBUS1`` and the other python-can interfaces are real buses.
:class:`CanTrace` writes every frame on the bus in a python-can log format
(``.asc`` or ``.blf``), which candump-style tools and :class:`can.LogReader` read.

:class:`LockstepBus` is python-can's virtual bus with synchronous delivery, for
the simulated drives in lock-step with SYNC: a frame sent on the channel is
handed to each lock-step bus's listeners in the sender's own thread, in the order
the frames were sent (a frame sent while another is being delivered waits for
it, as on the wire), instead of waking one receiving thread per bus. The frames,
the CANopen stacks on both ends and every ordinary virtual bus on the same channel
(a trace, a tap) are unchanged; only the thread hand-offs go, which on a busy
machine cost milliseconds per SYNC.
"""

from __future__ import annotations

import os
import queue
import threading
import time
import uuid
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import can
from can.interfaces.virtual import VirtualBus, channels_lock

from neckid.errors import ConfigError, InputError

__all__ = ["BusSpec", "parse_bus", "CanTrace", "LockstepBus"]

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


class _Delivery:
    """The frames in flight on one channel's lock-step buses, delivered first in, first out."""

    def __init__(self) -> None:
        self.lock = threading.RLock()
        self.pending: deque = deque()
        self.active = False

    def deliver(self, bus: LockstepBus, msg: can.Message) -> None:
        with self.lock:
            self.pending.append((bus, msg))
            if self.active:
                return  # sent from a listener: delivered once the frame in hand is done
            self.active = True
            try:
                while self.pending:
                    target, m = self.pending.popleft()
                    for listener in list(target.listeners):
                        listener.on_message_received(m)
            finally:
                self.active = False
                self.pending.clear()


_deliveries: dict = {}


class _Inbox:
    """A lock-step bus's place in the virtual channel's list of receive queues:
    ``put`` hands the frame to the bus (what python-can's virtual bus calls on send)."""

    def __init__(self, bus: LockstepBus) -> None:
        self.bus = bus

    def put(self, msg: can.Message, block: bool = True, timeout: float | None = None) -> None:
        self.bus._receive(msg)

    def empty(self) -> bool:
        return self.bus._buffer.empty()


def _clone(msg: can.Message, timestamp: float, channel, is_rx: bool) -> can.Message:
    return can.Message(timestamp=timestamp, arbitration_id=msg.arbitration_id,
                       is_extended_id=msg.is_extended_id, is_remote_frame=msg.is_remote_frame,
                       is_error_frame=msg.is_error_frame, channel=channel, dlc=msg.dlc,
                       data=bytes(msg.data), is_fd=msg.is_fd, is_rx=is_rx,
                       bitrate_switch=msg.bitrate_switch, error_state_indicator=msg.error_state_indicator)


class LockstepBus(VirtualBus):
    """python-can's virtual bus on ``channel`` with synchronous delivery to ``listeners``.

    Until :meth:`attach` names the listeners (a canopen ``Network.listeners``
    list, the same list its notifier reads), frames queue for :meth:`recv` as on
    an ordinary virtual bus. Once attached, every frame on the channel is handed
    to them in the sending thread, and :meth:`recv` returns nothing (a notifier
    started on the bus idles and stops within ``IDLE_S``). Listeners must not wait
    for another thread to send: delivery holds the channel while it runs.
    """

    #: How long an idle receive waits (a notifier's thread checks for its stop this often).
    IDLE_S = 0.02

    def __init__(self, channel: str, **kwargs) -> None:
        super().__init__(channel=channel, **kwargs)
        self._buffer = self.queue
        self.listeners: list | None = None
        self._stop = threading.Event()
        with channels_lock:
            self.channel[self.channel.index(self._buffer)] = self.queue = _Inbox(self)
            self._delivery = _deliveries.setdefault(self.channel_id, _Delivery())

    def attach(self, listeners: list) -> None:
        """Deliver every frame from now on to ``listeners`` (``on_message_received``)."""
        while not self._buffer.empty():  # what arrived before, first
            msg = self._buffer.get_nowait()
            for listener in list(listeners):
                listener.on_message_received(msg)
        self.listeners = listeners

    def _receive(self, msg: can.Message) -> None:
        if not self._open:
            return
        if self.listeners is None:
            self._buffer.put(msg)
        else:
            self._delivery.deliver(self, msg)

    def recv(self, timeout: float | None = None) -> can.Message | None:
        if self.listeners is None:
            return super().recv(timeout)
        self._check_if_open()
        # Attached, nothing ever waits here: return soon, so a notifier's thread sees its stop.
        self._stop.wait(self.IDLE_S if timeout is None else min(timeout, self.IDLE_S))
        return None

    def _recv_internal(self, timeout: float | None):
        self._check_if_open()
        try:
            return self._buffer.get(block=True, timeout=timeout), False
        except queue.Empty:
            return None, False

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """As python-can's virtual bus, but ordinary receivers (traces, taps) get the
        frame first, so a reply sent by a lock-step listener never precedes it there."""
        self._check_if_open()
        stamp = msg.timestamp if self.preserve_timestamps else time.time()
        own = self.queue
        inboxes = []
        for q in self.channel:
            if q is own and not self.receive_own_messages:
                continue
            if isinstance(q, _Inbox):
                inboxes.append(q)  # after the ordinary receivers (a stable order)
            else:
                q.put(_clone(msg, stamp, self.channel_id, q is not own), True, timeout)
        for q in inboxes:
            q.put(_clone(msg, stamp, self.channel_id, q is not own), True, timeout)

    def shutdown(self) -> None:
        self._stop.set()
        super().shutdown()
        with channels_lock:
            if self.channel_id not in can.interfaces.virtual.channels:
                _deliveries.pop(self.channel_id, None)
