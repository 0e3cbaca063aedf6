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


def read_numeric_csv(
    path: str | Path,
    required: tuple[str, ...],
    optional: tuple[str, ...] = (),
    *,
    min_rows: int = 2,
    increasing: str | None = None,
    allow_reversed: bool = True,
    allow_nan: tuple[str, ...] = (),
) -> NumericTable:
    """Read a numeric CSV and check its columns.

    Parameters
    ----------
    path : str or Path
        The file.
    required, optional : tuple of str
        Column names (matched case-insensitively). A missing required column is an error;
        other unknown columns are ignored.
    min_rows : int
        Fewest data rows accepted.
    increasing : str, optional
        A column that must be strictly increasing (time or altitude), or, if
        ``allow_reversed``, strictly decreasing, in which case the whole table is reversed so
        that it increases.
    allow_nan : tuple of str
        Optional columns in which empty cells are allowed; they become NaN.

    Returns
    -------
    NumericTable

    Raises
    ------
    DataFileError
        With a one-line message naming the file, column and row of the first problem.
    """
    p = Path(path)
    name = str(p)
    if not p.is_file():
        raise DataFileError(f"{name}: file not found")
    metadata: dict[str, str] = {}
    body: list[tuple[int, str]] = []
    try:
        text = p.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise DataFileError(f"{name}: not a text CSV file (it is not UTF-8)") from None
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            content = stripped.lstrip("#").strip()
            if ":" in content:
                key, _, value = content.partition(":")
                key = key.strip().lower()
                if key and " " not in key:
                    metadata.setdefault(key, value.strip())
            continue
        body.append((lineno, line))
    if not body:
        raise DataFileError(f"{name}: no header row; expected columns {', '.join(required)}")
    rows = list(csv.reader([line for _, line in body]))
    header = [h.strip() for h in rows[0]]
    lower = [h.lower() for h in header]
    wanted = list(required) + [c for c in optional]
    index: dict[str, int] = {}
    for col in wanted:
        if col.lower() in lower:
            index[col] = lower.index(col.lower())
    missing = [c for c in required if c not in index]
    if missing:
        raise DataFileError(
            f"{name}: missing column '{missing[0]}' (header has: {', '.join(header)}); "
            f"required columns are {', '.join(required)}"
        )
    data = rows[1:]
    if len(data) < min_rows:
        raise DataFileError(f"{name}: needs at least {min_rows} data rows, found {len(data)}")
    columns: dict[str, np.ndarray] = {}
    for col, j in index.items():
        values = np.empty(len(data))
        for i, row in enumerate(data):
            lineno = body[i + 1][0]
            cell = row[j].strip() if j < len(row) else ""
            if cell == "" and col in allow_nan:
                values[i] = math.nan
                continue
            try:
                v = float(cell)
            except ValueError:
                shown = cell if cell else "(empty)"
                raise DataFileError(
                    f"{name}: column '{col}', line {lineno}: '{shown}' is not a number"
                ) from None
            if not math.isfinite(v):
                raise DataFileError(
                    f"{name}: column '{col}', line {lineno}: '{cell}' is not a finite number"
                )
            values[i] = v
        columns[col] = values
    if increasing is not None:
        x = columns[increasing]
        d = np.diff(x)
        if allow_reversed and np.all(d < 0):
            columns = {k: v[::-1].copy() for k, v in columns.items()}
        elif not np.all(d > 0):
            bad = int(np.argmax(d <= 0)) + 1
            lineno = body[bad + 1][0]
            raise DataFileError(
                f"{name}: column '{increasing}', line {lineno}: values must be strictly "
                f"{'monotonic' if allow_reversed else 'increasing'} "
                f"({x[bad - 1]:g} then {x[bad]:g})"
            )
    for v in columns.values():
        v.setflags(write=False)
    return NumericTable(name, MappingProxyType(metadata), MappingProxyType(columns))
