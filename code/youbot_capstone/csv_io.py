"""The Scene 6 CSV, once: one reader, one validator, one writer, one error type.

A Scene 6 CSV has one line per 0.01 s, thirteen numbers a line: ``φ, x, y, J1..J5, W1..W4, gripper``
(the course page).  ``read_csv`` reads a file, ``validate_configs`` checks rows already in memory (the
same rules), ``csv_text`` writes them.  Every problem is a ``CSVError`` whose ``str()`` is one line
naming the file (or ``configs``), the line and the problem.  ``run``, ``check``, ``replay`` and
``grade`` all go through here; nothing in this module imports matplotlib or MuJoCo.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import NoReturn

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .errors import MAX_ECHO, UserError, read_user_file, safe_text, user_input_errors

_NEGATIVE_ZERO = re.compile(r"(^|,)-(0\.0+)(?=,|$)", re.MULTILINE)

__all__ = ["CSVError", "read_csv", "validate_configs", "csv_text", "MIN_CSV_LINES", "CSV_BOUNDS",
           "MAX_CSV_LINES", "MAX_CSV_BYTES"]

#: One number as Scene 6 reads it: ASCII digits, an optional sign, point and exponent — nothing else
#: (``float`` would also take "1_0", "١", "１", "infinity").
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NONFINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)
#: A line made only of the characters numbers, commas and blanks use (the fast path; ``float`` then
#: rejects "1e", "1.2.3", ...).
_BLANKS = " \t\r"  # what may surround a value (CRLF files leave the \r)
_LINE_OK = re.compile(r"[0-9eE+\-., \t\r]*")

MIN_CSV_LINES = 2  # a CSV needs at least one 0.01 s interval
MAX_CSV_LINES = 200_000  # = the longest reference a run writes (2,000 s); a 10⁶-line file is refused
MAX_CSV_BYTES = 64 << 20  # 200,000 lines of 13 values at 8 decimals are ~30 MB
#: Largest |value| per CSV column: φ [rad], x, y [m], J1..J5 [rad], W1..W4 [rad].  Beyond them no
#: check or replay means anything (and float precision is gone).
CSV_BOUNDS = np.array([1e3, 1e3, 1e3] + [1e3] * 5 + [1e6] * 4)


class CSVError(UserError):
    """A CSV that is not a valid Scene 6 file; ``str()`` is one line naming the file, line and problem."""


def read_csv(path: str | Path) -> NDArray[np.float64]:
    """Read and validate a Scene-6 CSV: 13 numbers a line, gripper 0 or 1, at least 2 lines.

    Accepts what students write: spaces (or none) around the commas, one trailing comma, CRLF line
    ends, blank lines (skipped).  Numbers are ASCII decimals or scientific (``-0.25``, ``1.5e-3``):
    Python's ``float`` also takes ``1_000``, full-width and Arabic-Indic digits, Scene 6 does not.
    A header line, or a file of 12 values a line, is reported as such.  The file must be a regular
    file of at most ``MAX_CSV_BYTES`` and ``MAX_CSV_LINES`` lines.

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Returns
    -------
    ndarray, shape (N, 13)
        The rows ``(φ, x, y, J1..J5, W1..W4, gripper)``.

    Raises
    ------
    CSVError
        With a one-line message naming the file, the line and the problem.

    Examples
    --------
    From the repository root:

    >>> read_csv("results/best/youbot.csv").shape
    (2100, 13)
    >>> read_csv("results/best/Xerr.csv")
    Traceback (most recent call last):
    ...
    youbot_capstone.csv_io.CSVError: results/best/Xerr.csv line 1: expected 13 comma-separated values, got 6
    """
    p = Path(path)
    shown = safe_text(str(p), limit=MAX_ECHO)
    try:
        missing = not p.exists()
    except (OSError, ValueError):
        missing = False  # too long to look up: read_user_file says so
    if missing:
        raise CSVError(f"{shown}: no such CSV file")
    text = read_user_file(p, max_bytes=MAX_CSV_BYTES, error=CSVError)
    with user_input_errors(CSVError, shown):
        return _parse_csv(text, shown)


def _parse_csv(text: str, shown: str) -> NDArray[np.float64]:
    rows: list[list[float]] = []
    lines = text.split("\n")
    if len(lines) > MAX_CSV_LINES and sum(1 for line in lines if line.strip(_BLANKS)) > MAX_CSV_LINES:
        raise CSVError(f"{shown}: more than {MAX_CSV_LINES:,} lines ({MAX_CSV_LINES // 100:,} s): too long "
                       "for a Scene 6 CSV of this program")
    # split on "\n" only: str.splitlines also breaks at \x0c, \x1c, \u2028, ..., which would
    # shift the line numbers of the messages (and such characters are errors here anyway).
    for number, line in enumerate(lines, start=1):
        if not line.strip(_BLANKS):
            continue
        cells = line.split(",")
        if len(cells) == 14 and not cells[13].strip(_BLANKS):
            cells.pop()  # one trailing comma
        where = f"{shown} line {number}"
        if _LINE_OK.fullmatch(line) is None or len(cells) != 13:
            _line_problem(cells, where, first=not rows)
        try:
            row = [float(cell) for cell in cells]
        except ValueError:
            _line_problem(cells, where, first=not rows)
        for col, value in enumerate(row[:12], start=1):
            if abs(value) > CSV_BOUNDS[col - 1]:
                raise CSVError(f"{where} column {col}: {cells[col - 1].strip(_BLANKS)} is out of range "
                               f"(|value| <= {CSV_BOUNDS[col - 1]:g})")
        if row[12] not in (0.0, 1.0):
            raise CSVError(f"{where}: the gripper state (column 13) must be 0 or 1, got {cells[12].strip(_BLANKS)}")
        rows.append(row)
    if len(rows) < MIN_CSV_LINES:
        raise CSVError(f"{shown}: needs at least {MIN_CSV_LINES} lines (one per 0.01 s), got {len(rows)}")
    return np.array(rows)


def _line_problem(cells: list[str], where: str, *, first: bool) -> NoReturn:
    """Raise the ``CSVError`` that says what is wrong with a line that did not read as 13 numbers."""
    cells = [cell.strip(_BLANKS) for cell in cells]
    bad = [(col, cell) for col, cell in enumerate(cells, start=1) if not _NUMBER.fullmatch(cell)]
    if first and len(bad) >= max(2, len(cells) // 2) and not all(_NONFINITE.fullmatch(c) for _, c in bad):
        raise CSVError(f"{where}: looks like a header ({safe_text(', '.join(cells), limit=60)}): "
                       "a Scene 6 CSV has no header line; delete it")
    if len(cells) != 13:
        hint = ""
        if len(cells) == 12:
            hint = " (12: the gripper state, column 13, is missing)"
        elif len(cells) == 1 and (";" in cells[0] or "\t" in cells[0] or " " in cells[0]):
            hint = " (values must be separated by commas)"
        raise CSVError(f"{where}: expected 13 comma-separated values, got {len(cells)}{hint}")
    col, cell = bad[0] if bad else (1, cells[0])
    shown_cell = safe_text(repr(cell), limit=40)
    if _NONFINITE.fullmatch(cell):
        raise CSVError(f"{where} column {col}: {shown_cell} is not a finite number")
    raise CSVError(f"{where} column {col}: {shown_cell} is not a number (ASCII decimal or scientific, "
                   "like -0.25 or 1.5e-3)")


def csv_text(configs: npt.ArrayLike) -> str:
    """The Scene 6 CSV text: 13 comma-separated values per line, 8 decimals, the gripper as 0 or 1.

    Parameters
    ----------
    configs : array-like, shape (N, 13)
        The rows ``(φ, x, y, J1..J5, W1..W4, gripper)``.

    Returns
    -------
    str
        N lines, each ending in a newline; a value that rounds to zero is written without a sign.

    Examples
    --------
    >>> line = csv_text([[0.5, -0.2, 0.1, 0, -0.3, -0.6, -1.3, 0.2, 0, 0, 0, -1e-12, 1]])
    >>> line[:44]
    '0.50000000,-0.20000000,0.10000000,0.00000000'
    >>> line.split(",")[-2:]                    # -1e-12 is written as 0, the gripper as an integer
    ['0.00000000', '1\\n']
    """
    C = np.asarray(configs, dtype=float).reshape(-1, 13)
    # np.savetxt(fmt=["%.8f"] * 12 + ["%d"], delimiter=",")'s text, formatted in one % (faster)
    text = (("%.8f," * 12 + "%d\n") * len(C)) % tuple(C.ravel().tolist())
    # A value within 5e-9 of zero prints as 0.00000000 whatever the sign of its last bits (which
    # differ between BLAS builds): no "-0.00000000", so the file does not depend on the machine.
    return _NEGATIVE_ZERO.sub(r"\1\2", text) if "-0.00000000" in text else text


def validate_configs(configs: npt.ArrayLike) -> NDArray[np.float64]:
    """``configs`` as a float array of shape (N >= 2, 13), finite, gripper 0 or 1 (else ``CSVError``).

    Examples
    --------
    >>> validate_configs(np.zeros((3, 13))).shape
    (3, 13)
    >>> validate_configs(np.full((3, 13), 0.5))
    Traceback (most recent call last):
    ...
    youbot_capstone.csv_io.CSVError: configs: row 1: the gripper state must be 0 or 1, got 0.5
    """
    c = np.asarray(configs, dtype=float)
    if c.ndim != 2 or c.shape[1] != 13:
        raise CSVError(f"configs: need an N×13 array of CSV rows, got shape {c.shape}")
    if len(c) < MIN_CSV_LINES:
        raise CSVError(f"configs: need at least {MIN_CSV_LINES} rows, got {len(c)}")
    bad = ~np.isfinite(c)
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise CSVError(f"configs: row {i + 1} column {j + 1} is not finite")
    grip = c[:, 12]
    odd = (grip != 0.0) & (grip != 1.0)
    if odd.any():
        i = int(np.flatnonzero(odd)[0])
        raise CSVError(f"configs: row {i + 1}: the gripper state must be 0 or 1, got {grip[i]:g}")
    big = np.abs(c[:, :12]) > CSV_BOUNDS
    if big.any():
        i, j = np.argwhere(big)[0]
        raise CSVError(f"configs: row {i + 1} column {j + 1} is {c[i, j]:g}: out of range "
                       f"(|value| <= {CSV_BOUNDS[j]:g})")
    return c
