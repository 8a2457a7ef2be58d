"""The neck on the virtual CAN bus: simulated iPOS drives and the host, set up in one place.

``neckid deploy`` on the virtual bus and the closed-loop evaluation
(:mod:`neckid.pipeline.evaluate_closed_loop`) run the same host code as a real
neck (:class:`neckid.hardware.CanNeck`, canopen over python-can) against three
simulated drives (:class:`neckid.hardware.simulated.VirtualRig`) moving the
virtual neck, in lock-step with SYNC. :func:`open_virtual_neck` builds that set-up:
the drives first (they must hear the host's first frame), an optional trace, then
the host's bus and the neck.

By default both ends use :class:`neckid.hardware.bus.LockstepBus`: the same frames
and the same protocol on a python-can virtual channel, delivered in the sending
thread, so a SYNC period costs no thread hand-offs. ``lockstep=False`` gives the
threaded set-up (a notifier thread per bus), which delivers the same frames in the
same order; the two give identical runs.
"""

from __future__ import annotations

import contextlib
import uuid

__all__ = ["open_virtual_neck"]


def open_virtual_neck(stack: contextlib.ExitStack, geometry, simulator, *, channel: str | None = None,
                      config=None, mode: str = "pp", ik=None, strict_domain: bool = True,
                      faults=(), can_trace=None, lockstep: bool = True):
    """Three simulated iPOS drives moving ``simulator`` and the host's neck on one virtual channel.

    Args:
        stack: closes, in reverse, what this opens (the host's bus, the trace, the drives).
        geometry: the neck (its limits bound every target).
        simulator: the running virtual neck (:meth:`neckid.twin.VirtualNeck.simulator`).
        channel: the virtual channel's name (default a fresh one).
        config: the :class:`neckid.hardware.config.HardwareConfig` of drives and host.
        mode, ik, strict_domain: passed to :class:`neckid.hardware.CanNeck`.
        faults: :class:`neckid.hardware.simulated.FaultInjection` to inject, in neck time.
        can_trace: an ``.asc`` / ``.blf`` path that receives every frame
            (:class:`neckid.hardware.bus.CanTrace`), or None.
        lockstep: synchronous delivery (:class:`neckid.hardware.bus.LockstepBus`).

    Returns:
        (neck, rig): the host's :class:`neckid.hardware.CanNeck` in lock-step with SYNC,
        not started (enter it to start and enable the drives), and the
        :class:`neckid.hardware.simulated.VirtualRig` (the neck's IMU source).
    """
    import can

    from neckid.hardware.bus import BusSpec, CanTrace, LockstepBus
    from neckid.hardware.config import HardwareConfig
    from neckid.hardware.neck import CanNeck
    from neckid.hardware.simulated import VirtualRig

    config = config or HardwareConfig()
    # No trailing digits in the name: BLF would read them as a channel number.
    channel = channel or f"neckid-{uuid.uuid4().hex[:8]}-virtual"
    rig = stack.enter_context(VirtualRig(simulator, channel, config, list(faults), lockstep=lockstep))
    if can_trace is not None:
        stack.callback(CanTrace(can_trace, BusSpec("virtual", channel)).close)
    host_bus = LockstepBus(channel) if lockstep else can.Bus(interface="virtual", channel=channel)
    stack.callback(host_bus.shutdown)
    neck = CanNeck(geometry, host_bus, rig, config=config, mode=mode, ik=ik,
                   strict_domain=strict_domain, clock="sync")
    if lockstep:
        host_bus.attach(neck.network.listeners)
    return neck, rig
