"""Strict reader for the small numeric CSV files chuteviz takes as input.

Aerodynamic tables, tabulated atmospheres, wind profiles and drop-test overlays all share one
format: optional ``# key: value`` metadata lines, one header row of column names, then rows of
numbers. Every problem is reported as one line naming the file, the column and the row, so a
user can fix the file without reading a traceback.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from chuteviz.errors import DataFileError


@dataclass(frozen=True)
class NumericTable:
    """A parsed CSV: metadata from ``# key: value`` lines and float64 columns by name."""

    path: str
    metadata: Mapping[str, str]
    columns: Mapping[str, np.ndarray] = field(repr=False)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0


#: Fewest data rows a table may have (a table needs two points to interpolate).
MIN_ROWS = 2


def _lines(name: str, text: str) -> tuple[dict[str, str], list[tuple[int, str]]]:
    """``# key: value`` metadata, and the other non-blank lines with their line numbers."""
    metadata: dict[str, str] = {}
    body: list[tuple[int, str]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            key, sep, value = stripped.lstrip("#").strip().partition(":")
            key = key.strip().lower()
            if sep and key and " " not in key:
                metadata.setdefault(key, value.strip())
            continue
        body.append((lineno, line))
    return metadata, body


def _column_index(name: str, header: list[str], required, optional,
                  aliases: Mapping[str, str] = MappingProxyType({})) -> dict[str, int]:
    """Column name -> position in the header (case-insensitive); every required one. A
    column named by one of ``aliases`` (alias -> name) stands in for a name not in the
    header."""
    lower = [h.lower() for h in header]
    index = {col: lower.index(col.lower()) for col in (*required, *optional)
             if col.lower() in lower}
    for alias, col in aliases.items():
        if col not in index and alias.lower() in lower:
            index[col] = lower.index(alias.lower())
    missing = [c for c in required if c not in index]
    if missing:
        raise DataFileError(f"{name}: missing column '{missing[0]}' ({_header_words(header)}); "
                            f"required columns are {', '.join(required)}")
    return index


def _header_words(header: list[str]) -> str:
    """What the header holds, for an error message: its column names if they look like
    names, never the text of an arbitrary file (an error must not echo, say, /etc/passwd)."""
    import re

    word = re.compile(r"[A-Za-z][A-Za-z0-9_./-]{0,39}")
    names = [h for h in header if word.fullmatch(h.strip())]
    if len(header) == 1:  # a spreadsheet's export with another separator
        for sep, what in ((";", "semicolons"), ("\t", "tabs"), ("|", "bars")):
            parts = header[0].split(sep)
            if len(parts) > 1 and all(word.fullmatch(w.strip()) for w in parts):
                return f"its header is separated by {what}: separate the columns with commas"
    if not header or len(names) < len(header):
        return "its first line is not a row of column names"
    shown = ", ".join(names[:12]) + (", ..." if len(names) > 12 else "")
    return f"header has: {shown}"


def _parse_column(name: str, col: str, j: int, data: list[list[str]], linenos: list[int],
                  allow_nan: bool) -> np.ndarray:
    values = np.empty(len(data))
    for i, row in enumerate(data):
        cell = row[j].strip() if j < len(row) else ""
        if cell == "" and allow_nan:
            values[i] = math.nan
            continue
        try:
            v = float(cell)
        except ValueError:
            shown = cell if cell else "(empty)"
            raise DataFileError(
                f"{name}: column '{col}', line {linenos[i]}: '{shown}' is not a number"
            ) from None
        if not math.isfinite(v):
            raise DataFileError(
                f"{name}: column '{col}', line {linenos[i]}: '{cell}' is not a finite number"
            )
        values[i] = v
    return values


def _ordered(name: str, columns: dict[str, np.ndarray], key: str, linenos: list[int],
             allow_reversed: bool) -> dict[str, np.ndarray]:
    """The columns with ``key`` strictly increasing (reversed if it strictly decreases and
    that is allowed)."""
    x = columns[key]
    d = np.diff(x)
    if allow_reversed and np.all(d < 0):
        return {k: v[::-1].copy() for k, v in columns.items()}
    if not np.all(d > 0):
        bad = int(np.argmax(d <= 0)) + 1
        raise DataFileError(
            f"{name}: column '{key}', line {linenos[bad]}: values must be strictly "
            f"{'monotonic' if allow_reversed else 'increasing'} ({x[bad - 1]:g} then {x[bad]:g})"
        )
    return columns


def read_numeric_csv(
    path: str | Path,
    required: tuple[str, ...],
    optional: tuple[str, ...] = (),
    *,
    increasing: str | None = None,
    allow_reversed: bool = True,
    allow_nan: tuple[str, ...] = (),
    aliases: Mapping[str, str] = MappingProxyType({}),
) -> NumericTable:
    """Read a numeric CSV and check its columns.

    Parameters
    ----------
    path : str or Path
        The file.
    required, optional : tuple of str
        Column names (matched case-insensitively). A missing required column is an error;
        other unknown columns are ignored.
    increasing : str, optional
        A column that must be strictly increasing (time or altitude), or, if
        ``allow_reversed``, strictly decreasing, in which case the whole table is reversed so
        that it increases.
    allow_nan : tuple of str
        Optional columns in which empty cells are allowed; they become NaN.
    aliases : mapping of str to str
        Other names a column may have (alias -> name), used when the name itself is absent.

    Returns
    -------
    NumericTable
        At least :data:`MIN_ROWS` rows.

    Raises
    ------
    DataFileError
        With a one-line message naming the file, column and row of the first problem.
    """
    p = Path(path)
    name = str(p)
    if not p.is_file():
        raise DataFileError(f"{name}: file not found")
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise DataFileError(f"{name}: not a text CSV file (it is not UTF-8)") from None
    metadata, body = _lines(name, text)
    if not body:
        raise DataFileError(f"{name}: no header row; expected columns {', '.join(required)}")
    rows = list(csv.reader([line for _, line in body]))
    index = _column_index(name, [h.strip() for h in rows[0]], required, optional, aliases)
    data, linenos = rows[1:], [n for n, _ in body[1:]]
    if len(data) < MIN_ROWS:
        raise DataFileError(f"{name}: needs at least {MIN_ROWS} data rows, found {len(data)}")
    columns = {col: _parse_column(name, col, j, data, linenos, col in allow_nan)
               for col, j in index.items()}
    if increasing is not None:
        columns = _ordered(name, columns, increasing, linenos, allow_reversed)
    for v in columns.values():
        v.setflags(write=False)
    return NumericTable(name, MappingProxyType(metadata), MappingProxyType(columns))
