"""Numeric tables the way students write them: the Scene 6 CSV and the X_err data file.

``read_table`` accepts commas (with or without spaces), semicolons, spaces or tabs between values,
a trailing delimiter, CRLF line ends, blank lines, comment lines (``#``, ``%``, ``//``) and header
lines before the data (counted, reported).  Every data line must have the same number of values.
An array printed by numpy (``[[ 0.  0.5236 ...]`` with rows wrapped over several lines) is read row
by row from its brackets, a NumPy ``.npy`` file (no pickles) as its array, and a table written with
one row per component (6 or 7 rows of many values, as ``dlmwrite`` of a 6 × N matrix gives) is
turned round (and said so).  A value that is not finite or larger than ``MAX_MAGNITUDE`` makes the
table unreadable: nothing a capstone writes is that large.
Files are read only up to ``MAX_TABLE_BYTES``: a submission is untrusted.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import read_regular_bytes

__all__ = ["Table", "TableError", "read_table", "read_bytes", "MAX_TABLE_BYTES"]

MAX_TABLE_BYTES = 64 * 2**20  # [bytes] a 200,000-line CSV is about 30 MB
MAX_MAGNITUDE = 1e6  # no angle [rad], position [m], time [s] or error of a capstone run comes near this
_SPLIT = re.compile(r"[,;\s]+")
_COMMENT = ("#", "%", "//")


class TableError(ValueError):
    """Not a numeric table; ``str()`` is one line naming the file, the line and the problem."""


@dataclass
class Table:
    """A numeric table read from a file."""

    values: NDArray[np.float64]  #: (rows, columns)
    header_lines: int  #: non-numeric lines skipped before the first data line
    comment_lines: int  #: comment lines skipped anywhere
    delimiter: str  #: "comma", "semicolon", "whitespace", "numpy brackets", "npy", ... as found
    transposed: bool = False  #: the file held one row per column (turned round when read)

    @property
    def columns(self) -> int:
        return int(self.values.shape[1])


def read_bytes(path: str | Path, max_bytes: int) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``; OSError otherwise (never blocks on a FIFO).

    Text is decoded by the caller leniently (a student's file may be Latin-1): unlike
    ``errors.read_user_file``, which insists on UTF-8.
    """
    return read_regular_bytes(path, max_bytes=max_bytes)


def _delimiter(line: str) -> str:
    if "," in line:
        return "comma"
    if ";" in line:
        return "semicolon"
    return "tab" if "\t" in line else "whitespace"


def read_table(path: str | Path, *, max_bytes: int = MAX_TABLE_BYTES) -> Table:
    """Read a numeric table (see the module docstring).

    Parameters
    ----------
    path : str or Path
    max_bytes : int
        Larger files are refused without being read.

    Returns
    -------
    Table

    Raises
    ------
    TableError
        No data, ragged rows, a non-numeric value after the data started, a non-finite value.

    Example Input: ``read_table("results/best/Xerr.csv")``
    Output: ``Table(values=<2100×6>, header_lines=0, comment_lines=0, delimiter="comma")``
    """
    p = Path(path)
    try:
        raw = read_bytes(p, max_bytes)
    except OSError as exc:
        raise TableError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if raw.startswith(b"\x93NUMPY"):
        return _checked(p, _npy(p, raw), 0, 0, "npy")
    if b"\x00" in raw[:4096]:
        raise TableError(f"{p}: a binary file, not a text table" + (
            " (a MATLAB .mat file: export it as text)" if raw.startswith(b"MATLAB") else ""))
    text = raw.decode("utf-8", errors="replace").lstrip("\ufeff")
    if text.lstrip().startswith("[") and "]" in text:
        return _checked(p, _bracketed(p, text), 0, 0, "numpy brackets")
    rows: list[list[float]] = []
    header = comments = 0
    width = None
    delimiter = "comma"
    for number, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith(_COMMENT):
            comments += 1
            continue
        if not rows and s.startswith((",", ";")):  # pandas' header: an empty first cell, the column names
            header += 1
            continue
        cells = [c for c in _SPLIT.split(s.strip(",; \t")) if c]
        try:
            row = [float(c) for c in cells]
        except ValueError:
            if not rows:
                header += 1
                if header > 100:
                    raise TableError(f"{p}: no numeric data in the first 100 lines") from None
                continue
            bad = next(c for c in cells if not _is_float(c))
            raise TableError(f"{p} line {number}: {bad[:40]!r} is not a number") from None
        if not all(math.isfinite(v) and abs(v) <= MAX_MAGNITUDE for v in row):
            raise TableError(f"{p} line {number}: a value that is not a finite number of sensible size")
        if width is None:
            width = len(row)
            delimiter = _delimiter(s)
        elif len(row) != width:
            raise TableError(f"{p} line {number}: {len(row)} values, but the first data line has {width}")
        rows.append(row)
    if not rows:
        raise TableError(f"{p}: no numeric data")
    return _checked(p, np.array(rows, dtype=float), header, comments, delimiter)


def _checked(p: Path, values: NDArray[np.float64], header: int, comments: int, delimiter: str) -> Table:
    """The Table, turned round when it holds 6 or 7 rows of many values; TableError for absurd values."""
    if values.ndim != 2 or values.size == 0:
        raise TableError(f"{p}: not a two-dimensional table")
    if not np.all(np.isfinite(values)):
        raise TableError(f"{p}: a value that is not a finite number")
    if float(np.abs(values).max()) > MAX_MAGNITUDE:
        raise TableError(f"{p}: a value beyond ±{MAX_MAGNITUDE:g} (no capstone figure is that large)")
    transposed = values.shape[0] in (6, 7, 13) and values.shape[1] > 20
    if transposed:
        values = values.T.copy()
    return Table(values, header, comments, delimiter, transposed)


def _bracketed(p: Path, text: str) -> NDArray[np.float64]:
    """Rows of an array printed by numpy or written as nested lists: the numbers between brackets."""
    rows: list[list[float]] = []
    width = None
    body = text.replace("[", " ")
    for number, chunk in enumerate(body.split("]")[:-1], start=1):
        cells = [c for c in _SPLIT.split(chunk.strip(",; \t\r\n")) if c]
        if not cells:
            continue
        try:
            row = [float(c) for c in cells]
        except ValueError:
            raise TableError(f"{p}: row {number} of the bracketed array is not numbers") from None
        if width is None:
            width = len(row)
        elif len(row) != width:
            raise TableError(f"{p}: row {number} of the bracketed array has {len(row)} values, the first {width}")
        rows.append(row)
    if not rows:
        raise TableError(f"{p}: no numeric data")
    return np.array(rows, dtype=float)


def _npy(p: Path, raw: bytes) -> NDArray[np.float64]:
    import io

    try:
        a = np.load(io.BytesIO(raw), allow_pickle=False)
        return np.asarray(a, dtype=float).reshape(a.shape[0], -1) if a.ndim else np.empty((0, 0))
    except (ValueError, TypeError, OSError, EOFError) as exc:
        raise TableError(f"{p}: not a readable .npy array ({str(exc)[:80]})") from None


def _is_float(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True
