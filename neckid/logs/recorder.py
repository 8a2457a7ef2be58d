"""The recorder: one MCAP file per run, in ROS 2 message types.

Writes the topics of :mod:`neckid.logs.messages` through the ``mcap`` library's
writer: zstd-compressed chunks with CRCs, closed (written and flushed to the
file) at least once a second of log time and of wall-clock time, so a crash
loses about 1 s at most. The run's metadata record (neck geometry, payload, the
IK model and its id, trajectory, software version, seed) is written first,
before any chunk, so even a cut file keeps it; it says ``status: recording`` and
``complete: false``, which stays true whatever happens next.

When the recorder closes, a second metadata record ``neckid.run.end`` says what
was recorded: ``complete`` (true only for a normal close), ``poses_recorded``,
``poses_planned``, ``samples_recorded``, the message counts, and the ``reason``
of an early stop. Leaving the ``with`` block by an exception (Ctrl-C, a plant
fault, a bad value) closes the log with ``complete: false`` and the exception as
the reason; a log without the end record was never closed (a crash, a kill, a
power cut), and the reader says so. The caller that knows where a pose ends sets
:attr:`Recorder.poses_recorded`; otherwise it is the number of poses started
(on a normal close) or that number less one (the last pose is taken as cut).

Log times are integer nanoseconds: ``start_ns`` (by default the wall clock when
the recorder opens) plus the plant's time. Each channel's log times must not go
backwards; each message carries a per-channel sequence number.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType, Writer

import neckid
from neckid.errors import InputError
from neckid.logs import messages as m

__all__ = ["REQUIRED_METADATA", "Recorder", "interruption_reason"]

#: Keys the run's metadata record must have (values are JSON-encoded strings).
REQUIRED_METADATA = ("neck", "geometry", "payload_kg", "ik_model", "ik_model_id", "trajectory",
                     "software_version", "seed")


def interruption_reason(exc: BaseException) -> str:
    """One plain line saying why a recording stopped early."""
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted by the user (KeyboardInterrupt, Ctrl-C)"
    text = " ".join(str(exc).split())
    text = text if len(text) <= 300 else text[:297] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class Recorder:
    """Write one run to ``path``; use as a context manager or call :meth:`close`.

    Args:
        path: the ``.mcap`` file to create (its folder must exist).
        metadata: the run's metadata; must have every key of
            :data:`REQUIRED_METADATA` (``software_version`` defaults to neckid's).
        start_ns: log time of t = 0, ns since the Unix epoch; None: now.
        flush_interval_s: the longest time between chunk flushes, s (<= 1).
    """

    def __init__(self, path: str | os.PathLike, metadata: Mapping[str, Any], *,
                 start_ns: int | None = None, flush_interval_s: float = 1.0,
                 chunk_size: int = 4 * 1024 * 1024) -> None:
        if not 0.0 < flush_interval_s <= 1.0:
            raise InputError(f"flush_interval_s={flush_interval_s}: out of range, must be in (0, 1] s")
        meta = dict(metadata)
        meta.setdefault("software_version", f"neckid {neckid.__version__}")
        missing = [k for k in REQUIRED_METADATA if k not in meta]
        if missing:
            raise InputError(f"recorder metadata: missing keys {missing}")
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(f"recorder: {str(self.path)!r} is a folder, expected the path of a .mcap file")
        if not self.path.parent.is_dir():
            raise InputError(f"recorder: folder {str(self.path.parent)!r} of the log does not exist")
        self.start_ns = time.time_ns() if start_ns is None else int(start_ns)
        self._flush_ns = int(flush_interval_s * 1e9)
        self._file = open(self.path, "wb")
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD,
                              enable_crcs=True)
        self._writer.start(profile="ros2", library=f"neckid {neckid.__version__}")
        meta.update(status="recording", complete=False)
        self._writer.add_metadata(m.METADATA_NAME, {k: json.dumps(v, sort_keys=True)
                                                    for k, v in meta.items()})
        trajectory = meta.get("trajectory")
        self.poses_planned = trajectory.get("n_poses") if isinstance(trajectory, Mapping) else None
        schema_ids = {name: self._writer.register_schema(name, SchemaEncoding.ROS2, text.encode())
                      for name, text in m.MSGDEFS.items()}
        self._channels = {topic: self._writer.register_channel(topic, MessageEncoding.CDR,
                                                               schema_ids[typ])
                          for topic, typ in m.TOPICS.items()}
        self._seq = dict.fromkeys(self._channels, 0)
        self._last_ns = dict.fromkeys(self._channels, -1)
        self._last_flush_log_ns = self.start_ns
        self._last_flush_wall_ns = time.monotonic_ns()
        self.counts = dict.fromkeys(self._channels, 0)
        #: poses fully recorded, set by the caller that drives the poses (None: unknown)
        self.poses_recorded: int | None = None
        self.poses_started = 0
        self._last_pose_index: int | None = None
        self._last_log_ns = self.start_ns
        self.end_metadata: dict[str, Any] | None = None
        self._closed = False

    # -- writing ----------------------------------------------------------------------
    def _stamp(self, t_s: float) -> int:
        if not (t_s == t_s) or t_s < 0.0:  # NaN or negative
            raise InputError(f"recorder: time {t_s} s must be a number >= 0")
        return self.start_ns + int(round(t_s * 1e9))

    def _write(self, topic: str, log_ns: int, data: bytes) -> None:
        if self._closed:
            raise InputError(f"recorder {self.path}: already closed")
        if log_ns < self._last_ns[topic]:
            raise InputError(f"recorder {topic}: log time {log_ns} ns goes back from {self._last_ns[topic]} ns")
        self._writer.add_message(self._channels[topic], log_time=log_ns, data=data,
                                 publish_time=log_ns, sequence=self._seq[topic])
        self._seq[topic] += 1
        self.counts[topic] += 1
        self._last_ns[topic] = log_ns
        self._last_log_ns = max(self._last_log_ns, log_ns)
        wall = time.monotonic_ns()
        if log_ns - self._last_flush_log_ns >= self._flush_ns or wall - self._last_flush_wall_ns >= self._flush_ns:
            self.flush()
            self._last_flush_log_ns, self._last_flush_wall_ns = log_ns, wall

    def write_imu(self, t_s: float, quaternion_xyzw: Sequence[float], stamp_s: float | None = None) -> None:
        """IMU sample at plant time ``t_s``; ``stamp_s``: the sensor's own time (default t_s)."""
        ns = self._stamp(t_s)
        stamp = ns if stamp_s is None else self._stamp(stamp_s)
        self._write(m.TOPIC_IMU, ns, m.encode_imu(stamp, quaternion_xyzw))

    def write_joint_state(self, t_s: float, position_rad: Sequence[float],
                          velocity_rad_s: Sequence[float] | None = None,
                          effort: Sequence[float] | None = None) -> None:
        """Measured motor angles (rad), with velocity (rad/s) and effort where known."""
        ns = self._stamp(t_s)
        self._write(m.TOPIC_JOINT_STATES, ns,
                    m.encode_joint_state(ns, position_rad, velocity_rad_s, effort, topic=m.TOPIC_JOINT_STATES))

    def write_joint_command(self, t_s: float, position_rad: Sequence[float]) -> None:
        """Commanded motor angles, rad."""
        ns = self._stamp(t_s)
        self._write(m.TOPIC_JOINT_COMMANDS, ns,
                    m.encode_joint_state(ns, position_rad, topic=m.TOPIC_JOINT_COMMANDS))

    def write_commanded_pose(self, t_s: float, inclination_deg: float, orientation_deg: float,
                             payload_kg: float, pose_index: int) -> None:
        """The commanded pose (deg), payload (kg) and its index in the trajectory."""
        ns = self._stamp(t_s)
        self._write(m.TOPIC_COMMANDED_POSE, ns,
                    m.encode_commanded_pose(ns, inclination_deg, orientation_deg, payload_kg, pose_index))
        if pose_index != self._last_pose_index:
            self.poses_started += 1
            self._last_pose_index = int(pose_index)

    # -- closing ----------------------------------------------------------------------
    def flush(self) -> None:
        """Close the chunk in progress and flush it to the file."""
        self._writer.flush()

    def close(self, *, complete: bool = True, reason: str | None = None) -> None:
        """Write the end record (see the module docstring), the summary, and close the file.

        Args:
            complete: False when the run stopped before its end.
            reason: why it stopped early, one line (default: "stopped before the end of the run").
        """
        if self._closed:
            return
        if self.poses_recorded is not None:
            poses = int(self.poses_recorded)
        else:
            poses = self.poses_started if complete else max(self.poses_started - 1, 0)
        end = {
            "status": "closed",
            "complete": bool(complete),
            "poses_recorded": poses,
            "poses_planned": self.poses_planned,
            "samples_recorded": self.counts.get(m.TOPIC_IMU, 0),
            "messages": dict(self.counts),
            "end_time_s": (self._last_log_ns - self.start_ns) * 1e-9,
            "reason": None if complete else (reason or "stopped before the end of the run"),
        }
        self.end_metadata = end
        try:
            self._writer.add_metadata(m.END_METADATA_NAME, {k: json.dumps(v, sort_keys=True)
                                                            for k, v in end.items()})
            self._writer.finish()
        finally:
            self._file.close()
            self._closed = True

    def abandon(self) -> None:
        """Close the file without an end record or summary, as a crash would (for tests of the reader)."""
        if not self._closed:
            self._writer.flush()
            self._file.close()
            self._closed = True

    def __enter__(self) -> "Recorder":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        # An exception (Ctrl-C included) still closes the log, saying what it holds;
        # the exception then goes on to the caller.
        if exc is None:
            self.close()
        else:
            self.close(complete=False, reason=interruption_reason(exc))
