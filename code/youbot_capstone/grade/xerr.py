"""The X_err data file: its time base, and the figures the page's wording asks about.

The file holds the 6-vector X_err = (ωx, ωy, ωz, vx, vy, vz) per row: 6 columns, or 7 with a leading
time column [s].  Without a time column the rows are mapped to time from the CSV: one row per CSV
line (N or N − 1 rows: 0.01 s apart), or one per control step (about k·N rows for an integer k ≥ 2:
0.01/k s apart).  Any other count is spread over the CSV's duration (and said so).

Figures (all on rows up to the first grasp, the only boundary the files give away for sure), read
the way a reviewer reads the plot:

* ``|X_err|`` is the Euclidean norm of the 6-vector (rad and m, as the page's twist mixes them).
* **the start**: row 0 is not trusted alone.  When its norm is unlike the next rows' (more than
  ``START_JUMP`` relative off the median of rows 1-5: a zero row written before the loop, a stray
  first value), it is set aside (and said so); the start is the next row.
* **converged**: the first time from which ``|X_err| <= CONVERGED`` (0.01) holds until the grasp.
* **the transient**: from the start until ``|X_err|`` first enters the band ``<= CONVERGED`` and
  stays there ``SETTLE_HOLD`` (a passage through zero on the way to overshoot is not an entry).  A
  bump later is not overshoot: on the plot it is a flat line at zero, or a separate disturbance.
* **overshoot** of component i: its largest excursion past zero during the transient, away from its
  initial sign, divided by the error's initial magnitude ``|X_err(start)|`` (not by the component's
  own start: a component starting near zero is on the scale of the whole error).  Components that
  start below ``SMALL_START`` of the largest initial one have no sign to overshoot and are left out.
  The figure is the largest over the others.
* **oscillation**: the zero crossings of the most overshooting component until convergence, each
  counted only when the component gets beyond ``±2 %`` of the initial magnitude on the other side
  (so noise around zero is not counted).

Tables with a time column must advance in plausible steps (``TIME_STEP_RANGE``); every value of
a table is finite and below ``tables.MAX_MAGNITUDE`` (else the table is unreadable, with the reason).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ..lie import TWIST_COMPONENTS
from ..youbot import DT

__all__ = ["XerrSeries", "time_base", "analyse", "robust_start", "CONVERGED", "COMPONENTS"]

CONVERGED = 0.01  # |X_err| at or below this counts as "the error is gone" (1 cm / 0.57°)
SMALL_START = 0.1  # a component's overshoot scale is at least this fraction of the largest initial one
CROSSING_BAND = 0.02  # a zero crossing counts once the component is 2 % of its scale past zero
SETTLE_HOLD = 0.25  # [s] in the band this long counts as having entered it
START_JUMP = 0.5  # row 0 set aside when its norm is more than 50 % off the median of rows 1-5 (+ CONVERGED)
TIME_STEP_RANGE = (1e-5, 1.0)  # [s] median step of a time column: 10 µs (k = 1000) to 1 s
COMPONENTS = TWIST_COMPONENTS  #: X_err's six columns


@dataclass
class XerrSeries:
    """X_err against time, with how the time base was found."""

    t: NDArray[np.float64]  #: (M,) [s]
    E: NDArray[np.float64]  #: (M, 6)
    time_source: str  #: "time column", "one row per CSV line", "k rows per CSV line", "spread over the CSV"
    rows_per_line: float  #: rows per 0.01 s
    notes: list[str] = field(default_factory=list)  #: what is odd about the file (empty if nothing)


def time_base(values: npt.ArrayLike, csv_lines: int | None) -> XerrSeries:
    """Split a 6- or 7-column table into time and X_err (see the module docstring).

    Raises ValueError (one line) for another column count or a time column that goes backwards.

    Example Input: ``time_base(np.zeros((2100, 6)), 2100)``
    Output: ``XerrSeries(t=[0, 0.01, ..., 20.99], time_source="one row per CSV line", ...)``
    """
    V = np.asarray(values, dtype=float)
    m, c = V.shape
    notes: list[str] = []
    if m < 2:
        raise ValueError(f"{m} row: an X_err log needs at least 2")
    if not np.all(np.isfinite(V)):
        raise ValueError("a value that is not a finite number")
    index = ""
    if c == 7 and (np.array_equal(V[:, 0], np.arange(m)) or np.array_equal(V[:, 0], np.arange(1, m + 1))):
        V, c, index = V[:, 1:], 6, ", its first column a row index (dropped)"  # pandas' to_csv writes one
    if c == 7:
        t = V[:, 0].copy()
        with np.errstate(all="ignore"):
            steps = np.diff(t)
            if np.any(steps < 0):
                raise ValueError("7 columns, but the first (time) goes backwards: expected t, then the 6 components")
            if t[-1] - t[0] <= 0:
                raise ValueError("7 columns, but the first (time) does not advance")
            step = float(np.median(steps))
            if not (TIME_STEP_RANGE[0] <= step <= TIME_STEP_RANGE[1]) or not math.isfinite(t[-1] - t[0]):
                raise ValueError(f"7 columns, but the first advances {step:.3g} s a row: not a time in seconds")
            rate = (m - 1) / (t[-1] - t[0]) * DT
        return XerrSeries(t - t[0], V[:, 1:], "time column", float(rate), notes)
    if c != 6:
        raise ValueError(f"{c} columns: expected 6 (ωx, ωy, ωz, vx, vy, vz) or 7 (time first)")
    if csv_lines is None or csv_lines < 2:
        return XerrSeries(np.arange(m) * DT, V, "one row per 0.01 s (no CSV to compare with)" + index, 1.0, notes)
    n = csv_lines
    k = max(1, round(m / n))
    if abs(m - k * n) <= k or abs(m - k * (n - 1)) <= k:
        source = "one row per CSV line" if k == 1 else f"{k} rows per CSV line (one per control step)"
        return XerrSeries(np.arange(m) * DT / k, V, source + index, float(k), notes)
    rate = (m - 1) / max(1, n - 1)
    notes.append(f"{m} rows for {n} CSV lines: rows spread evenly over the CSV's {(n - 1) * DT:.2f} s")
    return XerrSeries(np.arange(m) / rate * DT, V, "spread over the CSV" + index, float(rate), notes)


def _crossings(x: NDArray[np.float64], band: float) -> int:
    """Zero crossings of x that reach ``band`` past zero on the other side (hysteresis)."""
    state = 0
    count = 0
    for v in x:
        s = 1 if v > band else (-1 if v < -band else 0)
        if s and s != state:
            if state:
                count += 1
            state = s
    return count


def _entered(t: NDArray[np.float64], norm: NDArray[np.float64]) -> int | None:
    """The first row from which the norm stays in the band for SETTLE_HOLD (or to the end), or None."""
    ok = norm <= CONVERGED
    if not ok.any():
        return None
    bad_after = np.cumsum((~ok)[::-1])[::-1]  # rows out of the band from i on
    for i in np.flatnonzero(ok):
        j = int(np.searchsorted(t, t[i] + SETTLE_HOLD, side="right"))
        if bad_after[i] - (bad_after[j] if j < len(t) else 0) == 0:
            return int(i)
    return None


def robust_start(norm: NDArray[np.float64]) -> int:
    """The first row to trust: 0, or 1 when row 0's norm is unlike rows 1-5 (see the module docstring)."""
    if len(norm) < 3:
        return 0
    ref = float(np.median(norm[1:6]))
    return 1 if abs(float(norm[0]) - ref) > START_JUMP * ref + CONVERGED else 0


def analyse(series: XerrSeries, grasp_time: float | None) -> dict[str, Any]:
    """The figures of the module docstring, on rows up to ``grasp_time`` (all rows if None).

    Example Input: ``analyse(time_base(read_table("results/best/Xerr.csv").values, 2100), 10.11)``
    Output: ``{"initial_norm": 0.915, "converged_s": 2.99, "overshoot": 0.0, ...}``
    """
    t, E = series.t, series.E
    with np.errstate(all="ignore"):
        full = np.linalg.norm(E, axis=1)
        first = robust_start(full)
        upto = t <= grasp_time + 1e-9 if grasp_time is not None else np.ones(len(t), bool)
        upto[: first + 1] = True
        upto[:first] = False
        tw, Ew = t[upto], E[upto]
        norm = full[upto]
        e0 = Ew[0]
        n0 = float(norm[0])
        big = float(np.abs(e0).max())
        signed = np.abs(e0) >= SMALL_START * big if big > 0 else np.zeros(6, bool)
        inside = _entered(tw, norm)
        enter = inside if inside is not None else len(norm) - 1
        transient = Ew[: enter + 1]
        sign = np.sign(e0)
        past = -sign[None, :] * transient
        over = np.where(signed, np.maximum(0.0, past.max(axis=0)), 0.0) / (n0 if n0 > 0 else 1.0)
        worst = int(np.argmax(over))
        above = np.flatnonzero(norm > CONVERGED)
        if len(above) == 0:
            converged = float(tw[0])
        elif above[-1] + 1 < len(tw):
            converged = float(tw[above[-1] + 1])
        else:
            converged = None  # still above at the grasp
        settle = (above[-1] + 2) if len(above) else 1
        crossings = _crossings(Ew[:settle, worst] * (1 if sign[worst] >= 0 else -1), CROSSING_BAND * n0)
        after = full[len(t) - int((~upto[first:]).sum()):] if grasp_time is not None else full[:0]
        bump = float(norm[enter:].max()) if enter < len(norm) else n0
    return {
        "rows": int(len(t)),
        "duration_s": float(t[-1]),
        "start_row": first,
        "initial": [float(v) for v in e0],
        "initial_norm": n0,
        "norm_at_grasp": float(norm[-1]),
        "first_in_band_s": float(tw[enter]) if inside is not None else None,
        "converged_s": converged,
        "grasp_s": grasp_time,
        "overshoot": float(over[worst]),
        "overshoot_component": COMPONENTS[worst],
        "overshoot_per_component": {COMPONENTS[i]: float(over[i]) for i in range(6)},
        "crossings": crossings,
        "largest_after_transient": bump,
        "max_norm_after_grasp": float(after.max()) if len(after) else None,
        "final_norm": float(full[-1]),
        "time_source": series.time_source,
    }


def fmt_time(v: float | None) -> str:
    return "never" if v is None or not math.isfinite(v) else f"{v:.2f} s"
