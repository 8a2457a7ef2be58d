"""Generators of damaged input files: CSV and MCAP bytes, for the bad-input tests.

Shared by tests/test_csvio.py, tests/datasets/, tests/logs/ and the CLI's
property suite (tests/cli/). Plain functions give named cases; the hypothesis
strategies draw from the same damage kinds. Each damaged CSV comes with the
file line (1-based, header = 1) that a strict reader must name, where one line
is to blame.

MCAP offsets follow the record layout of the format (mcap.dev/spec): the 8-byte
magic, then records ``opcode (u8), length (u64 LE), content``, then the magic again.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

from hypothesis import strategies as st

__all__ = [
    "DamagedCsv", "csv_bytes", "damaged_csv_cases", "damaged_csv", "huge_values",
    "mcap_records", "truncation_offsets", "damaged_mcap_cases", "damaged_mcap",
]

MCAP_MAGIC = b"\x89MCAP0\r\n"

#: Numbers that are numbers but no sane physical value; "1e400" overflows float64.
huge_values = ("1e308", "-1e308", "1.7976931348623157e308", "1e400", "-1e400", "1e20")


@dataclass(frozen=True)
class DamagedCsv:
    """A damaged CSV file: its bytes, what was done, and the line to blame (or None)."""

    kind: str
    data: bytes
    line: int | None


def csv_bytes(header: list[str], rows: list[list[object]]) -> bytes:
    """A well-formed CSV file: a header line and one line per row, "\\n" endings."""
    lines = [",".join(header)] + [",".join(str(v) for v in r) for r in rows]
    return ("\n".join(lines) + "\n").encode()


def _with_row(header, rows, k, row) -> bytes:
    rows = [list(r) for r in rows]
    rows[k] = row
    return csv_bytes(header, rows)


def damaged_csv_cases(header: list[str], rows: list[list[object]], k: int = 1) -> list[DamagedCsv]:
    """One case of every damage kind, applied to data row ``k`` (file line k + 2)."""
    line = k + 2
    good = list(rows[k])
    width = len(header)
    out = [
        DamagedCsv("extra field (shifted row)", _with_row(header, rows, k, [good[0]] + good), line),
        DamagedCsv("missing field", _with_row(header, rows, k, good[:-1]) if width > 1
                   else _with_row(header, rows, k, [""]), line),
        DamagedCsv("wrong type", _with_row(header, rows, k, ["abc"] + good[1:]), line),
        DamagedCsv("empty field", _with_row(header, rows, k, [""] + good[1:]), line),
        DamagedCsv("nan", _with_row(header, rows, k, ["nan"] + good[1:]), line),
        DamagedCsv("inf", _with_row(header, rows, k, ["inf"] + good[1:]), line),
        DamagedCsv("overflow 1e400", _with_row(header, rows, k, ["1e400"] + good[1:]), line),
        DamagedCsv("underscore number", _with_row(header, rows, k, ["1_000"] + good[1:]), line),
        DamagedCsv("hex number", _with_row(header, rows, k, ["0x10"] + good[1:]), line),
        DamagedCsv("unterminated quote", _with_row(header, rows, k, ['"1'] + good[1:]), None),
        DamagedCsv("blank line inside", csv_bytes(header, rows[:k]).rstrip(b"\n") + b"\n\n"
                   + csv_bytes(header, rows[k:]).split(b"\n", 1)[1], line),
        DamagedCsv("header only", csv_bytes(header, []), None),
        DamagedCsv("empty file", b"", None),
        DamagedCsv("misspelt column", csv_bytes([header[0] + "x"] + header[1:], rows), 1),
        DamagedCsv("duplicated column", csv_bytes(header + [header[0]], [list(r) + [r[0]] for r in rows]), 1),
        DamagedCsv("not UTF-8", csv_bytes(header, rows).replace(b",", b"\xff,", 1), 1),
        DamagedCsv("NUL byte", csv_bytes(header, rows) + b"\x00", None),
    ]
    return out


@st.composite
def damaged_csv(draw, header: list[str], rows: list[list[object]]) -> DamagedCsv:
    """A hypothesis strategy: a random damage of a random row (or a truncation)."""
    kinds = ("truncate", "shift", "drop", "wrong type", "huge", "non-finite", "blank")
    kind = draw(st.sampled_from(kinds))
    k = draw(st.integers(0, len(rows) - 1))
    line = k + 2
    good = [str(v) for v in rows[k]]
    j = draw(st.integers(0, len(good) - 1))
    if kind == "truncate":
        data = csv_bytes(header, rows)
        cut = draw(st.integers(0, len(data) - 1))
        return DamagedCsv(f"truncated at byte {cut}", data[:cut], None)
    if kind == "shift":
        bad = good[:j] + [draw(st.sampled_from(good))] + good[j:]
    elif kind == "drop":
        bad = good[:j] + good[j + 1:]
        if not bad:
            bad = [""]
    elif kind == "wrong type":
        bad = good[:j] + [draw(st.sampled_from(["abc", "1.2.3", "--1", "1e", "e5", "true", "0x1F",
                                                "1_0", " ", "١٢"]))] + good[j + 1:]
    elif kind == "huge":
        bad = good[:j] + [draw(st.sampled_from(huge_values))] + good[j + 1:]
        # Finite huge numbers are numbers: only a range check can refuse them.
        return DamagedCsv(f"huge value in row {k}", _with_row(header, rows, k, bad), line)
    elif kind == "non-finite":
        bad = good[:j] + [draw(st.sampled_from(["nan", "NaN", "inf", "-inf", "Infinity"]))] + good[j + 1:]
    else:
        data = csv_bytes(header, rows[:k]).rstrip(b"\n") + b"\n\n" + csv_bytes(header, rows[k:]).split(b"\n", 1)[1]
        return DamagedCsv("blank line", data, line)
    return DamagedCsv(f"{kind} in row {k}", _with_row(header, rows, k, bad), line)


# -- MCAP ------------------------------------------------------------------------------

def mcap_records(data: bytes) -> list[tuple[int, int, int]]:
    """(offset, opcode, end offset) of every top-level record of an intact MCAP file."""
    out, pos = [], len(MCAP_MAGIC)
    while pos + 9 <= len(data) - len(MCAP_MAGIC):
        op, length = struct.unpack_from("<BQ", data, pos)
        end = pos + 9 + length
        out.append((pos, op, end))
        pos = end
    return out


def truncation_offsets(data: bytes) -> dict[str, int]:
    """One cut offset per class: inside the magic, inside/after the header record,
    inside a record's 9-byte prefix, inside a chunk, at a record boundary, inside
    the summary, inside the footer, inside the closing magic."""
    recs = mcap_records(data)
    header = recs[0]
    chunks = [r for r in recs if r[1] == 0x06]
    footer = [r for r in recs if r[1] == 0x02][-1]
    summary = [r for r in recs if r[1] in (0x08, 0x0B, 0x0D, 0x0E)]
    mid = chunks[len(chunks) // 2] if chunks else recs[len(recs) // 2]
    out = {
        "nothing": 0,
        "inside the magic": 4,
        "magic only": 8,
        "inside the header prefix": 8 + 5,
        "inside the header": (header[0] + header[2]) // 2,
        "after the header": header[2],
        "inside a record prefix": mid[0] + 4,
        "inside a chunk": (mid[0] + mid[2]) // 2,
        "at a record boundary": mid[2],
        "inside the footer": (footer[0] + footer[2]) // 2,
        "inside the closing magic": len(data) - 3,
    }
    if summary:
        s = summary[len(summary) // 2]
        out["inside the summary"] = (s[0] + s[2]) // 2
    return out


def damaged_mcap_cases(data: bytes) -> dict[str, bytes]:
    """Named damaged copies of an intact MCAP file: every truncation class, plus
    a flipped byte in a chunk, a flipped length field and junk appended."""
    cases = {f"cut {name}": data[:off] for name, off in truncation_offsets(data).items()}
    recs = mcap_records(data)
    chunks = [r for r in recs if r[1] == 0x06]
    if chunks:
        s, _, e = chunks[len(chunks) // 2]
        flipped = bytearray(data)
        flipped[(s + e) // 2] ^= 0xFF
        cases["flipped byte in a chunk"] = bytes(flipped)
        length = bytearray(data)
        length[s + 5] ^= 0x40
        cases["flipped length field"] = bytes(length)
    cases["junk appended"] = data + b"\x06junkjunkjunk"
    cases["not MCAP"] = b"time,encoder1\n0,1\n"
    return cases


@st.composite
def damaged_mcap(draw, data: bytes) -> tuple[str, bytes]:
    """A hypothesis strategy: a truncation at any offset, or flipped bytes anywhere."""
    kind = draw(st.sampled_from(["truncate", "flip", "zero run"]))
    if kind == "truncate":
        cut = draw(st.integers(0, len(data) - 1))
        return f"cut at {cut}", data[:cut]
    buf = bytearray(data)
    i = draw(st.integers(0, len(data) - 1))
    if kind == "flip":
        buf[i] ^= draw(st.integers(1, 255))
        return f"byte {i} flipped", bytes(buf)
    n = draw(st.integers(1, 64))
    buf[i:i + n] = bytes(len(buf[i:i + n]))
    return f"{n} zero bytes at {i}", bytes(buf)
