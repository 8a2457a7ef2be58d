"""Record-level MCAP scanning that survives truncated and damaged files.

The MCAP format (mcap.dev/spec) is a magic, then records ``opcode (u8), length
(u64), content``. This scanner walks the records itself, validates every
chunk's CRC-32 of its uncompressed records, and keeps every message of every
chunk that validates. Damage is handled, not raised:

* a chunk whose CRC fails (or that does not decompress) is dropped; the message
  index records that follow it in the file say exactly how many messages it
  held, so the loss is counted;
* bytes that do not parse as a record are skipped up to the next position where
  a plausible record starts (a chunk there must pass its CRC);
* a file that ends inside a record (a crash, a cut) loses that record; when it
  is a chunk, its header (still present) gives its time span, and the number of
  messages lost is estimated from each channel's rate.

The whole file is read into memory: the recorder's runs are tens of MB at most.

It is kept beside the mcap library's reader because it is more robust, not
faster: on a file cut in half or with a flipped byte the library's reader stops
with an exception at the first damaged record, where this scanner keeps every
chunk whose CRC validates, also after the damage, and counts the rest (``tests/logs/test_mcap_salvage.py`` checks its counts against
the library's own chunk index).
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from typing import Any

import zstandard

__all__ = ["MAGIC", "ScanResult", "scan_mcap_bytes"]

MAGIC = b"\x89MCAP0\r\n"
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
_MESSAGE_INDEX, _CHUNK_INDEX, _ATTACHMENT, _ATTACHMENT_INDEX = 0x07, 0x08, 0x09, 0x0A
_STATISTICS, _METADATA, _METADATA_INDEX, _SUMMARY_OFFSET, _DATA_END = 0x0B, 0x0C, 0x0D, 0x0E, 0x0F
_KNOWN = frozenset(range(0x01, 0x10))


@dataclass
class ScanResult:
    """What a scan found: definitions, messages per channel, metadata, and the loss."""

    size_bytes: int
    schemas: dict[int, dict[str, Any]] = field(default_factory=dict)
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)
    #: channel id -> list of (log_time_ns, sequence, data)
    messages: dict[int, list[tuple[int, int, bytes]]] = field(default_factory=dict)
    metadata: list[tuple[str, dict[str, str]]] = field(default_factory=list)
    statistics: dict[str, Any] | None = None
    footer_found: bool = False
    header_found: bool = False
    lost_bytes: int = 0
    lost_messages: int = 0           # counted exactly (damaged chunks with intact indexes)
    lost_messages_estimated: int = 0  # estimated from the time span of a truncated chunk
    damage: list[dict[str, Any]] = field(default_factory=list)

    @property
    def message_count(self) -> int:
        return sum(len(v) for v in self.messages.values())

    @property
    def damaged(self) -> bool:
        return bool(self.damage)

    def report(self) -> dict[str, Any]:
        return {
            "size_bytes": self.size_bytes,
            "salvaged_messages": self.message_count,
            "lost_bytes": self.lost_bytes,
            "lost_messages": self.lost_messages + self.lost_messages_estimated,
            "lost_messages_exact": self.lost_messages,
            "lost_messages_estimated": self.lost_messages_estimated,
            "summary_found": self.footer_found and self.statistics is not None,
            "damage": self.damage,
        }


def _string(buf: bytes, off: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, off)
    end = off + 4 + n
    if end > len(buf):
        raise ValueError("string runs past its record")
    return buf[off + 4:end].decode("utf-8"), end


def _str_map(buf: bytes, off: int) -> tuple[dict[str, str], int]:
    (n,) = struct.unpack_from("<I", buf, off)
    off += 4
    end = off + n
    out = {}
    while off < end:
        k, off = _string(buf, off)
        v, off = _string(buf, off)
        out[k] = v
    return out, end


class _Scanner:
    def __init__(self, buf: bytes) -> None:
        self.buf = buf
        self.res = ScanResult(size_bytes=len(buf))
        # Chunks dropped as damaged, waiting for their message indexes to be counted.
        self.pending_bad_chunk: dict[str, Any] | None = None

    # -- records ----------------------------------------------------------------------
    def _schema(self, c: bytes) -> None:
        (sid,) = struct.unpack_from("<H", c, 0)
        name, off = _string(c, 2)
        enc, off = _string(c, off)
        (n,) = struct.unpack_from("<I", c, off)
        self.res.schemas[sid] = {"name": name, "encoding": enc, "data": c[off + 4:off + 4 + n]}

    def _channel(self, c: bytes) -> None:
        cid, sid = struct.unpack_from("<HH", c, 0)
        topic, off = _string(c, 4)
        enc, off = _string(c, off)
        meta, _ = _str_map(c, off)
        self.res.channels[cid] = {"topic": topic, "schema_id": sid, "message_encoding": enc,
                                  "metadata": meta}

    def _metadata(self, c: bytes) -> None:
        name, off = _string(c, 0)
        meta, _ = _str_map(c, off)
        self.res.metadata.append((name, meta))

    def _statistics(self, c: bytes) -> None:
        count, = struct.unpack_from("<Q", c, 0)
        start, end = struct.unpack_from("<QQ", c, 26)
        self.res.statistics = {"message_count": count, "message_start_time": start,
                               "message_end_time": end}

    def _inner(self, records: bytes, into: dict[int, list]) -> None:
        off, n = 0, len(records)
        unpack = struct.unpack_from
        while off < n:
            op, length = unpack("<BQ", records, off)
            start, end = off + 9, off + 9 + length
            if end > n:
                raise ValueError("record runs past the end of its chunk")
            if op == _MESSAGE:
                cid, seq, log_time = unpack("<HIQ", records, start)
                into.setdefault(cid, []).append((log_time, seq, records[start + 22:end]))
            elif op == _SCHEMA:
                self._schema(records[start:end])
            elif op == _CHANNEL:
                self._channel(records[start:end])
            off = end

    def _chunk(self, c: bytes) -> bool:
        """Parse a chunk; False if it fails its checks (nothing of it is kept)."""
        start_t, end_t, usize, crc = struct.unpack_from("<QQQI", c, 0)
        compression, off = _string(c, 28)
        (n,) = struct.unpack_from("<Q", c, off)
        data = c[off + 8:off + 8 + n]
        if len(data) != n:
            return False
        try:
            if compression == "zstd":
                raw = zstandard.ZstdDecompressor().decompress(data, max_output_size=usize)
            elif compression == "":
                raw = data
            elif compression == "lz4":
                import lz4.frame  # optional, as in the mcap library

                raw = lz4.frame.decompress(data)
            else:
                return False
        except Exception:  # noqa: BLE001 - any decompression failure is damage
            return False
        if len(raw) != usize or (crc != 0 and zlib.crc32(raw) != crc):
            return False
        into: dict[int, list] = {}
        try:
            self._inner(raw, into)
        except (ValueError, struct.error, UnicodeDecodeError):
            return False
        for cid, msgs in into.items():
            self.res.messages.setdefault(cid, []).extend(msgs)
        return True

    # -- resynchronisation --------------------------------------------------------------
    def _plausible(self, pos: int) -> bool:
        buf, size = self.buf, len(self.buf)
        if pos + 9 > size or buf[pos] not in _KNOWN:
            return False
        (length,) = struct.unpack_from("<Q", buf, pos + 1)
        end = pos + 9 + length
        if end > size:
            return False
        if buf[pos] == _CHUNK:
            return self._chunk_ok(buf[pos + 9:end])
        # Another record (or the closing magic) must follow.
        if buf[end:end + 8] == MAGIC and buf[pos] == _FOOTER:
            return True
        if end + 9 > size or buf[end] not in _KNOWN:
            return False
        (nxt,) = struct.unpack_from("<Q", buf, end + 1)
        return end + 9 + nxt <= size

    def _chunk_ok(self, c: bytes) -> bool:
        saved = {k: list(v) for k, v in self.res.messages.items()}
        ok = False
        try:
            ok = self._chunk(c)
        except (ValueError, struct.error, UnicodeDecodeError):
            ok = False
        self.res.messages = saved  # a probe keeps nothing
        return ok

    def _resync(self, pos: int) -> int | None:
        for p in range(pos, len(self.buf) - 8):
            if self.buf[p] in _KNOWN and self._plausible(p):
                return p
        return None

    # -- main loop ----------------------------------------------------------------------
    def _lose(self, start: int, end: int, what: str, **extra: Any) -> None:
        self.res.lost_bytes += end - start
        self.res.damage.append({"offset": start, "bytes": end - start, "what": what, **extra})

    def run(self) -> ScanResult:
        buf, size = self.buf, len(self.buf)
        pos = len(MAGIC)
        while pos < size:
            if buf[pos:pos + 8] == MAGIC and self.res.footer_found:
                pos += 8
                break
            if pos + 9 > size:
                self._lose(pos, size, "truncated record header at the end of the file")
                break
            op, length = struct.unpack_from("<BQ", buf, pos)
            end = pos + 9 + length
            if op not in _KNOWN or end > size:
                nxt = self._resync(pos + 1)
                if nxt is None:
                    self._truncated(pos, op)
                    break
                self._lose(pos, nxt, "unparseable bytes skipped")
                pos = nxt
                continue
            content = buf[pos + 9:end]
            try:
                if op == _CHUNK:
                    if not self._chunk(content):
                        self._lose(pos, end, "chunk failed its CRC or decompression")
                        self.pending_bad_chunk = self.res.damage[-1]
                        self.pending_bad_chunk["messages"] = 0
                    else:
                        self.pending_bad_chunk = None
                elif op == _MESSAGE_INDEX:
                    if self.pending_bad_chunk is not None:
                        (n,) = struct.unpack_from("<I", content, 2)
                        self.pending_bad_chunk["messages"] += n // 16
                        self.res.lost_messages += n // 16
                elif op == _MESSAGE:
                    cid, seq, log_time = struct.unpack_from("<HIQ", content, 0)
                    self.res.messages.setdefault(cid, []).append((log_time, seq, content[22:]))
                elif op == _SCHEMA:
                    self._schema(content)
                elif op == _CHANNEL:
                    self._channel(content)
                elif op == _METADATA:
                    self._metadata(content)
                elif op == _STATISTICS:
                    self._statistics(content)
                elif op == _FOOTER:
                    self.res.footer_found = True
                elif op == _HEADER:
                    self.res.header_found = True
                if op not in (_CHUNK, _MESSAGE_INDEX):
                    self.pending_bad_chunk = None
            except (ValueError, struct.error, UnicodeDecodeError):
                self._lose(pos, end, f"record with opcode 0x{op:02x} does not parse")
            pos = end
        self._count_with_summary()
        return self.res

    def _truncated(self, pos: int, op: int) -> None:
        """The file ends inside the record at ``pos``: estimate what a chunk there held."""
        size = len(self.buf)
        estimate = 0
        span = None
        if op == _CHUNK and pos + 9 + 16 <= size:
            start_t, end_t = struct.unpack_from("<QQ", self.buf, pos + 9)
            span = (end_t - start_t) / 1e9
            for msgs in self.res.messages.values():
                if len(msgs) < 2:
                    continue
                t0, t1 = msgs[0][0], msgs[-1][0]
                if t1 <= t0:
                    continue
                period = (t1 - t0) / (len(msgs) - 1)
                # Messages of this channel with log times in (last kept, chunk end].
                estimate += max(0, int(round((end_t - max(t1, start_t - period)) / period)))
        self.res.lost_messages_estimated += estimate
        self._lose(pos, size, "file ends inside a record (truncated)",
                   **({"chunk_span_s": span, "messages_estimated": estimate} if span is not None else {}))

    def _count_with_summary(self) -> None:
        """With the summary's statistics, the exact loss is what the summary counts more."""
        stats = self.res.statistics
        if stats is None:
            return
        missing = stats["message_count"] - self.message_count_now()
        if missing > self.res.lost_messages + self.res.lost_messages_estimated:
            self.res.damage.append({"what": "summary counts more messages than were found",
                                    "messages": missing - self.res.lost_messages})
            self.res.lost_messages = missing
            self.res.lost_messages_estimated = 0

    def message_count_now(self) -> int:
        return sum(len(v) for v in self.res.messages.values())


def scan_mcap_bytes(buf: bytes) -> ScanResult:
    """Scan an MCAP file's bytes (see the module docstring).

    Raises:
        ValueError: if the bytes do not start with the MCAP magic ("not an MCAP
            file"), or end before the header record is complete ("truncated":
            nothing after it could be read).
    """
    if len(buf) < len(MAGIC) and MAGIC.startswith(buf):
        raise ValueError(f"truncated: {len(buf)} byte{'s' if len(buf) != 1 else ''}, too short to hold "
                         f"the MCAP magic ({len(MAGIC)} bytes) and header record")
    if not buf.startswith(MAGIC):
        raise ValueError(f"not an MCAP file (it does not start with the MCAP magic {MAGIC!r})")
    res = _Scanner(buf).run()
    if not res.header_found and not res.channels and not res.messages:
        raise ValueError(f"truncated: {len(buf)} bytes, too short to hold the MCAP magic and a "
                         "complete header record")
    return res
