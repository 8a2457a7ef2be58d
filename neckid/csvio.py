"""Strict reading of numeric CSV files: the one CSV reader of neckid's inputs.

Every CSV that can become a motor command or a training sample (``neckid ik
--poses``, the HumaSoft recordings in data/humasoft) is read here, by the rules
of RFC 4180 plus these, so that a damaged file is refused instead of being
quietly reinterpreted:

* the first line is the header: non-empty, unique column names; every required
  column present; with ``extra="refuse"`` no column other than the required and
  the declared optional ones;
* every data row has exactly as many fields as the header (a row with one field
  too many is refused: a general CSV reader such as pandas would take the first
  field as an index and shift the others into the wrong columns);
* every used field is a decimal number (``12``, ``-0.5``, ``1e-3``), finite in
  float64; ``nan``, ``inf``, empty fields, ``1_000`` and ``0x10`` are refused;
* blank lines are refused, except at the end of the file;
* the text is UTF-8 (a byte-order mark is allowed).

Errors are :class:`~neckid.errors.InputError` and name the file, the line (1-based,
counting the header as line 1, as an editor shows it), the column and the value.
Ranges belong to the caller, who knows the physics; :meth:`CsvTable.check_range`
and :meth:`CsvTable.wrap_angle_deg` raise errors that name the line as well.
"""

from __future__ import annotations

import csv
import io
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Sequence

import numpy as np

from neckid.errors import InputError
from neckid.units import MAX_ANGLE_DEG, wrap_deg

__all__ = ["CsvTable", "read_numeric_csv"]

# A decimal number as people write them in CSV files; Python's float() would also
# take "nan", "inf", "1_000" and non-ASCII digits, which are not data here.
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


@dataclass(frozen=True)
class CsvTable:
    """The numeric columns of one strictly read CSV file.

    Attributes:
        path: the file.
        header: the column names, in the file's order.
        columns: used column name -> float64 array (n_rows,).
        lines: the file line (1-based, header = line 1) of each row, int array (n_rows,).
        label: how errors name the file (e.g. ``--poses 'a.csv'``).
    """

    path: Path
    header: tuple[str, ...]
    columns: dict[str, np.ndarray]
    lines: np.ndarray
    label: str

    def __len__(self) -> int:
        return int(self.lines.size)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def where(self, column: str, row: int) -> str:
        """``"<label>: line L, column C"`` of a row index."""
        return f"{self.label}: line {int(self.lines[row])}, column {column}"

    def check_range(self, column: str, lo: float, hi: float, unit: str = "") -> np.ndarray:
        """The column, after checking ``lo <= value <= hi``; InputError names the first bad line."""
        values = self.columns[column]
        bad = (values < lo) | (values > hi)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            u = f" {unit}" if unit else ""
            raise InputError(f"{self.where(column, i)}: {float(values[i]):g}{u} is out of range "
                             f"[{lo:g}, {hi:g}]{u}")
        return values

    def wrap_angle_deg(self, column: str) -> np.ndarray:
        """The column wrapped exactly into [0, 360) deg (:func:`neckid.units.wrap_deg`).

        A magnitude above :data:`neckid.units.MAX_ANGLE_DEG` is refused naming its line.
        """
        values = self.columns[column]
        big = np.abs(values) > MAX_ANGLE_DEG
        if big.any():
            i = int(np.flatnonzero(big)[0])
            raise InputError(f"{self.where(column, i)}: {float(values[i]):g} deg is out of range: "
                             f"magnitude above {MAX_ANGLE_DEG:.0f} deg, too large to keep 1e-6 deg precision")
        return wrap_deg(values, column)


def _open_text(path: Path, label: str) -> str:
    if path.is_dir():
        raise InputError(f"{label}: is a folder, expected a CSV file")
    if not path.exists():
        raise InputError(f"{label}: file not found")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{label}: cannot be read ({exc.strerror or exc})") from None
    if b"\x00" in data:
        raise InputError(f"{label}: holds NUL bytes, not a CSV text file")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        raise InputError(f"{label}: line {line} is not UTF-8 text") from None


def _number_error(label: str, line: int, column: str, text: str) -> InputError:
    if text.strip() == "":
        return InputError(f"{label}: line {line}, column {column}: empty field, expected a number")
    if _NUMBER.fullmatch(text.strip()):
        return InputError(f"{label}: line {line}, column {column}: {text.strip()} is out of range "
                          "of a float64 number")
    try:
        float(text)
        hint = "expected a finite decimal number"
    except ValueError:
        hint = "wrong type, expected a number"
    return InputError(f"{label}: line {line}, column {column}: {text!r} is not a number ({hint})")


def read_numeric_csv(path: str | os.PathLike, *, required: Sequence[str],
                     optional: Sequence[str] = (), extra: Literal["refuse", "ignore"] = "refuse",
                     label: str | None = None, hint: str = "") -> CsvTable:
    """Read ``path`` by the rules of the module docstring.

    Args:
        path: the CSV file.
        required: columns that must be in the header (parsed as numbers).
        optional: columns that may be in the header (parsed as numbers when present).
        extra: "refuse": any other column is an error; "ignore": other columns are
            allowed and not parsed (their rows must still have the header's field count).
        label: how errors name the file; default ``CSV '<path>'``.
        hint: appended to the error of a missing column (what such a file is).

    Returns:
        a :class:`CsvTable` with the required and present optional columns.

    Raises:
        InputError: a folder, a missing or unreadable file, a bad header, a row
            with another field count, a blank line, a non-number or non-finite
            value, or no data rows.
    """
    path = Path(path)
    label = label or f"CSV {str(path)!r}"
    text = _open_text(path, label)
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    rows: list[list[str]] = []
    lines: list[int] = []
    header: list[str] | None = None
    blank_at: int | None = None
    try:
        for fields in reader:
            if not fields or (len(fields) == 1 and fields[0].strip() == ""):
                blank_at = blank_at or reader.line_num
                continue
            if blank_at is not None:
                raise InputError(f"{label}: line {blank_at} is blank (a blank line inside the data)")
            if header is None:
                header = [f.strip() for f in fields]
                continue
            rows.append(fields)
            lines.append(reader.line_num)
    except csv.Error as exc:
        raise InputError(f"{label}: line {reader.line_num}: not valid CSV ({exc})") from None
    if header is None:
        raise InputError(f"{label}: empty file, expected a header line with columns "
                         f"{', '.join(required)}")
    empty = [i + 1 for i, h in enumerate(header) if not h]
    if empty:
        raise InputError(f"{label}: line 1 (header): column {empty[0]} has no name")
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise InputError(f"{label}: line 1 (header): column {dup[0]} appears more than once")
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{label}: line 1 (header): missing column{'s' if len(missing) > 1 else ''} "
                         f"{', '.join(missing)}; found {', '.join(header)}" + (f" ({hint})" if hint else ""))
    if extra == "refuse":
        unknown = [h for h in header if h not in required and h not in optional]
        if unknown:
            allowed = ", ".join(list(required) + [f"[{c}]" for c in optional])
            raise InputError(f"{label}: line 1 (header): unknown column{'s' if len(unknown) > 1 else ''} "
                             f"{', '.join(unknown)}; expected {allowed}")
    if not rows:
        raise InputError(f"{label}: has a header but no data rows")
    width = len(header)
    for fields, line in zip(rows, lines):
        if len(fields) != width:
            raise InputError(f"{label}: line {line} has {len(fields)} field{'s' if len(fields) != 1 else ''}, "
                             f"the header (line 1) has {width}")
    used = [c for c in header if c in required or c in optional]
    columns: dict[str, np.ndarray] = {}
    fullmatch = _NUMBER.fullmatch
    for name in used:
        j = header.index(name)
        raw = [fields[j].strip() for fields in rows]
        for k, t in enumerate(raw):
            if fullmatch(t) is None:
                raise _number_error(label, lines[k], name, rows[k][j])
        values = np.array(raw, dtype=float)
        bad = ~np.isfinite(values)
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            raise _number_error(label, lines[k], name, rows[k][j])
        columns[name] = values
    return CsvTable(path=path, header=tuple(header), columns=columns,
                    lines=np.asarray(lines, dtype=np.int64), label=label)
