"""The reader: MCAP runs to one tidy, time-aligned table.

One row per IMU sample, with the latest (at or before its log time) measured
motor angles, commanded motor angles and commanded pose of the same run, and
the inclination/orientation derived from the IMU quaternion as in thesis
Section 6.2.2: the platform normal n = R(q) e_z, then
alpha = atan2(|n_xy|, n_z), beta = atan2(n_y, n_x). Rows before the first
command of a run have no label and are left out (counted in ``files``).

Files are scanned by :mod:`neckid.logs.salvage`: CRCs are validated, and from
a truncated or damaged file every complete message is kept and a warning says
how many bytes and messages were lost. An unknown schema on a used topic, a
schema encoding other than ros2msg, or a missing topic is a
:class:`~neckid.errors.ConfigError`; so is a file too short to hold the MCAP
header ("truncated") and a log with no messages ("empty").

A run that stopped early (its end record says ``complete: false``) or that the
recorder never closed is read as it is, with an :class:`IncompleteLogWarning`
and its status in ``files[i]["recording"]`` (:func:`recording_status`).
"""

from __future__ import annotations

import json
import os
import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from neckid.errors import ConfigError, InputError
from neckid.kinematics.imu import pose_from_quaternion
from neckid.logs import messages as m
from neckid.logs.salvage import ScanResult, scan_mcap_bytes

__all__ = ["DamagedLogWarning", "IncompleteLogWarning", "LogData", "read_log", "read_logs",
           "recording_status", "scan_file", "salvage_summary"]


class DamagedLogWarning(UserWarning):
    """A log was truncated or damaged; its complete messages were salvaged."""


class IncompleteLogWarning(UserWarning):
    """A recording stopped before the end of its trajectory (or was never closed)."""


def recording_status(name: str, start: dict[str, Any], end: dict[str, Any] | None,
                     poses_found: int) -> dict[str, Any]:
    """Whether a run is complete, from its metadata records (:mod:`neckid.logs.recorder`).

    ``complete`` is True or False from the recorder's end record; False for a log
    the recorder opened and never closed (start record ``status: recording``, no
    end record); None for a log of another writer, which says nothing. ``summary``
    is a plain line for a run that is not complete, else None.
    """
    trajectory = start.get("trajectory")
    planned = trajectory.get("n_poses") if isinstance(trajectory, dict) else None
    status: dict[str, Any] = {"complete": None, "closed": None, "poses_recorded": None,
                              "poses_planned": planned, "poses_found": int(poses_found),
                              "reason": None, "summary": None}
    if end is not None:
        status.update(closed=True, complete=bool(end.get("complete")),
                      poses_recorded=end.get("poses_recorded"), reason=end.get("reason"))
        if end.get("poses_planned") is not None:
            status["poses_planned"] = end["poses_planned"]
    elif start.get("status") == "recording":
        status.update(closed=False, complete=False,
                      reason="never closed by the recorder: a crash, a kill or a power cut")
    if status["complete"] is False:
        recorded = status["poses_recorded"]
        got = (f"{recorded} of {planned} poses recorded" if recorded is not None and planned is not None
               else f"{recorded} poses recorded" if recorded is not None
               else f"{poses_found} of {planned} poses found" if planned is not None
               else f"{poses_found} poses found")
        status["summary"] = f"{name}: short log, {got}; {status['reason']}"
    return status


@dataclass
class LogData:
    """What the reader returns.

    Attributes:
        frame: one row per IMU sample (columns ``source``, ``t_s``, ``qx..qw``,
            ``inclination_deg``, ``orientation_deg``, ``theta1..3_rad``,
            ``velocity1..3_rad_s``, ``effort1..3``, ``cmd_theta1..3_rad``,
            ``cmd_inclination_deg``, ``cmd_orientation_deg``, ``payload_kg``,
            ``pose_index``, ``segment``).
        segments: one row per commanded pose of each run (``segment``,
            ``source``, ``pose_index``, ``t_cmd_s``, ``duration_s``): the
            segment starts at its first command message and lasts until the next
            (the last one until the run's last IMU sample). ``lost_before``,
            ``lost_inside``, ``lost_after``: command messages were lost just
            before it (its true start is earlier than ``t_cmd_s``), inside it, or
            just after it; ``last``: the last segment of its run.
        metadata: the ``neckid.run`` metadata of each file, JSON-decoded.
        files: per file: message counts per topic and the salvage report, if any.
    """

    frame: pd.DataFrame
    segments: pd.DataFrame
    metadata: list[dict[str, Any]] = field(default_factory=list)
    files: list[dict[str, Any]] = field(default_factory=list)


def scan_file(path: str | os.PathLike) -> ScanResult:
    """Scan one file (CRC-checked, damage-tolerant); ConfigError if it is not MCAP."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"log {str(path)!r}: is a folder, expected an MCAP file")
    if not path.is_file():
        raise InputError(f"log {str(path)!r} does not exist")
    buf = path.read_bytes()
    try:
        return scan_mcap_bytes(buf)
    except ValueError as exc:
        raise ConfigError(f"log {path.name}: {exc}") from None


def salvage_summary(name: str, scan: ScanResult) -> str:
    """One line: what was salvaged and what was lost."""
    r = scan.report()
    est = " (estimated from the truncated chunk's time span)" if r["lost_messages_estimated"] else ""
    return (f"{name}: damaged log, salvaged {r['salvaged_messages']} complete messages; "
            f"lost {r['lost_bytes']} bytes and {r['lost_messages']} messages{est}")


def _topic_messages(name: str, scan: ScanResult) -> dict[str, list[tuple[int, int, bytes]]]:
    by_topic: dict[str, list] = {}
    for cid, msgs in scan.messages.items():
        ch = scan.channels.get(cid)
        if ch is None:
            raise ConfigError(f"log {name}: messages on channel {cid}, whose definition was lost or never written")
        topic = ch["topic"]
        if topic not in m.TOPICS:
            continue  # other topics are allowed and ignored
        schema = scan.schemas.get(ch["schema_id"])
        want = m.TOPICS[topic]
        if schema is None or schema["name"] != want or schema["encoding"] != "ros2msg" \
                or ch["message_encoding"] != "cdr":
            got = None if schema is None else f"{schema['name']} ({schema['encoding']}/{ch['message_encoding']})"
            raise ConfigError(f"log {name}: topic {topic} has schema {got}, expected {want} (ros2msg/cdr)")
        by_topic.setdefault(topic, []).extend(msgs)
    counts = {t: len(v) for t, v in by_topic.items() if v}
    if not counts:
        cut = "; the file is truncated or damaged" if scan.damaged else ""
        raise ConfigError(f"log {name}: empty, no messages on any of the {len(m.TOPICS)} topics "
                          f"({scan.size_bytes} bytes{cut})")
    declared = {c["topic"] for c in scan.channels.values()}
    for topic in m.TOPICS:
        if topic not in counts:
            what = ("is missing (its channel is declared but holds no messages)" if topic in declared
                    else "is missing (no channel)")
            found = ", ".join(f"{t} ({n} message{'s' if n != 1 else ''})" for t, n in sorted(counts.items()))
            raise ConfigError(f"log {name}: topic {topic} ({m.TOPICS[topic]}) {what}; "
                              f"topics with messages: {found}")
    for msgs in by_topic.values():
        msgs.sort(key=lambda x: (x[0], x[1]))
    return by_topic


def _decode_fixed(datas: list[bytes], fmt: str, what: str) -> np.ndarray:
    """Decode many messages of one layout: header, then ``fmt`` at the first 8-aligned offset."""
    out = np.empty((len(datas), struct.calcsize(fmt) // 8), dtype=float)
    for i, d in enumerate(datas):
        (n,) = struct.unpack_from("<I", d, 12)
        off = 16 + n
        off += -(off - 4) % 8
        out[i] = struct.unpack_from(fmt, d, off)
    return out


def _joint_arrays(datas: list[bytes]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pos = np.full((len(datas), 3), np.nan)
    vel = np.full((len(datas), 3), np.nan)
    eff = np.full((len(datas), 3), np.nan)
    decode = m.decode_joint_state
    for i, d in enumerate(datas):
        _, names, p, v, e = decode(d)
        if len(p) != 3:
            raise ConfigError(f"joint state with {len(p)} positions, expected 3 ({names})")
        pos[i] = p
        if len(v) == 3:
            vel[i] = v
        if len(e) == 3:
            eff[i] = e
    return pos, vel, eff


def _command_losses(seq: np.ndarray, t_ns: np.ndarray, starts: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per segment: were command messages lost just before it, inside it, just after it?

    The recorder numbers each channel's messages 0, 1, 2, ... (the MCAP message
    ``sequence``), so a jump in the commanded-pose sequence is a loss, and the
    first message of a run is number 0. A writer whose sequence is not such a
    counter is judged by time instead: a gap longer than 1.5 times the median
    spacing of its commands. A loss between two segments is counted for both,
    since the lost messages may belong to either.
    """
    n = seq.size
    counter = n > 1 and bool((np.diff(seq) > 0).all())
    if counter:
        gap = np.diff(seq) > 1
        lost_at_start = bool(seq[0] != 0)
    else:
        dt = np.diff(t_ns)
        gap = dt > 1.5 * np.median(dt) if dt.size else np.zeros(0, bool)
        lost_at_start = False
    ends = np.r_[starts[1:] - 1, n - 1]
    before = np.array([lost_at_start if a == 0 else bool(gap[a - 1]) for a in starts], dtype=bool)
    inside = np.array([bool(gap[a:b].any()) for a, b in zip(starts, ends)], dtype=bool)
    after = np.r_[before[1:], False]
    return before, inside, after


def _one_file(path: Path, scan: ScanResult) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    name = path.name
    topics = _topic_messages(name, scan)
    t0 = min(msgs[0][0] for msgs in topics.values() if msgs)

    def times(topic: str) -> np.ndarray:
        return np.array([x[0] for x in topics[topic]], dtype=np.int64)

    imu_t = times(m.TOPIC_IMU)
    try:
        q = _decode_fixed([x[2] for x in topics[m.TOPIC_IMU]], "<4d", "imu")
        js_t = times(m.TOPIC_JOINT_STATES)
        pos, vel, eff = _joint_arrays([x[2] for x in topics[m.TOPIC_JOINT_STATES]])
        jc_t = times(m.TOPIC_JOINT_COMMANDS)
        cmd, _, _ = _joint_arrays([x[2] for x in topics[m.TOPIC_JOINT_COMMANDS]])
        cp_t = times(m.TOPIC_COMMANDED_POSE)
        cp_raw = [x[2] for x in topics[m.TOPIC_COMMANDED_POSE]]
        cp = _decode_fixed(cp_raw, "<3d", "commanded pose")
        idx = np.array([m.decode_commanded_pose(d)[1][3] for d in cp_raw], dtype=np.int64)
    except (struct.error, ValueError, UnicodeDecodeError) as exc:
        raise ConfigError(f"log {name}: a message does not decode as its type ({exc})") from None

    alpha, beta = pose_from_quaternion(q)
    # Measurements: the latest at or before each IMU sample. Commands: the latest
    # strictly before it, since a sample taken at the instant of a command cannot
    # have seen it yet (the recorder stamps a pose's last sample and the next
    # command with the same time).
    def latest(t: np.ndarray, side: str) -> np.ndarray:
        return np.searchsorted(t, imu_t, side=side) - 1

    i_js, i_jc, i_cp = latest(js_t, "right"), latest(jc_t, "left"), latest(cp_t, "left")
    ok = (i_js >= 0) & (i_jc >= 0) & (i_cp >= 0)
    i_js, i_jc, i_cp = i_js[ok], i_jc[ok], i_cp[ok]
    frame = pd.DataFrame({
        "source": name,
        "t_s": (imu_t[ok] - t0) * 1e-9,
        "qx": q[ok, 0], "qy": q[ok, 1], "qz": q[ok, 2], "qw": q[ok, 3],
        "inclination_deg": np.degrees(alpha[ok]),
        "orientation_deg": np.degrees(beta[ok]),
        **{f"theta{k + 1}_rad": pos[i_js, k] for k in range(3)},
        **{f"velocity{k + 1}_rad_s": vel[i_js, k] for k in range(3)},
        **{f"effort{k + 1}": eff[i_js, k] for k in range(3)},
        **{f"cmd_theta{k + 1}_rad": cmd[i_jc, k] for k in range(3)},
        "cmd_inclination_deg": cp[i_cp, 0],
        "cmd_orientation_deg": cp[i_cp, 1],
        "payload_kg": cp[i_cp, 2],
        "pose_index": idx[i_cp],
    })
    # Segments: runs of equal pose_index in the command stream.
    starts = np.flatnonzero(np.r_[True, np.diff(idx) != 0])
    seg_t = (cp_t[starts] - t0) * 1e-9
    # The last segment lasts until the run's last IMU sample: the recorder takes a
    # pose's last sample at the instant the next pose would be commanded.
    end_t = frame["t_s"].iloc[-1] if len(frame) else seg_t[-1]
    lost_before, lost_inside, lost_after = _command_losses(
        np.array([x[1] for x in topics[m.TOPIC_COMMANDED_POSE]], dtype=np.int64), cp_t, starts)
    segments = pd.DataFrame({"source": name, "pose_index": idx[starts], "t_cmd_s": seg_t,
                             "duration_s": np.diff(np.r_[seg_t, max(end_t, seg_t[-1])]),
                             "lost_before": lost_before, "lost_inside": lost_inside,
                             "lost_after": lost_after,
                             "last": np.arange(starts.size) == starts.size - 1})
    frame["segment"] = np.searchsorted(starts, i_cp, side="right") - 1
    info = {"messages": {t: len(v) for t, v in topics.items()},
            "imu_before_first_command": int((~ok).sum())}
    return frame, segments, info


def read_logs(paths: Sequence[str | os.PathLike] | str | os.PathLike, *,
              progress: bool = False) -> LogData:
    """Read one or many runs into one :class:`LogData` (segments numbered across files).

    Damaged files are salvaged with a :class:`DamagedLogWarning` naming the loss.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    paths = [Path(p) for p in paths]
    if not paths:
        raise InputError("read_logs: no files given")
    frames, segs, metas, files = [], [], [], []
    offset = 0
    iterator = paths
    if progress and len(paths) > 1:
        from tqdm import tqdm

        iterator = tqdm(paths, desc="reading logs", unit="file")
    for p in iterator:
        scan = scan_file(p)
        frame, seg, info = _one_file(p, scan)
        if scan.damaged:
            info["salvage"] = scan.report()
            info["salvage"]["summary"] = salvage_summary(p.name, scan)
            warnings.warn(info["salvage"]["summary"], DamagedLogWarning, stacklevel=2)
        frame["segment"] += offset
        seg.insert(0, "segment", np.arange(len(seg)) + offset)
        offset += len(seg)
        meta: dict[str, Any] = {}
        end: dict[str, Any] | None = None
        for mname, data in scan.metadata:
            if mname in (m.METADATA_NAME, m.END_METADATA_NAME):
                try:
                    decoded = {k: json.loads(v) for k, v in data.items()}
                except json.JSONDecodeError:
                    decoded = dict(data)
                if mname == m.METADATA_NAME:
                    meta = decoded
                else:
                    end = decoded
        info["recording"] = recording_status(p.name, meta, end, len(seg))
        if end is not None:
            meta = {**meta, **end}
        if info["recording"]["summary"]:
            warnings.warn(info["recording"]["summary"], IncompleteLogWarning, stacklevel=2)
        metas.append(meta)
        frames.append(frame)
        segs.append(seg)
        files.append(info)
    return LogData(pd.concat(frames, ignore_index=True), pd.concat(segs, ignore_index=True),
                   metas, files)


def read_log(path: str | os.PathLike) -> LogData:
    """:func:`read_logs` of one file."""
    return read_logs([path])
