"""The course's milestone deliverables as files: Milestone 1's constant-control CSV, Milestone 2's
reference trajectory CSV.

Milestone 1 asks for a program that drives ``next_state`` with constant controls for one second and
writes a Scene 6 CSV (13 values a line, gripper 0), with three sample wheel controls whose results
the page states: forward 0.475 m, sideways 0.475 m, a counter-clockwise spin of 1.234 rad (half of
each with a speed limit of 5).  Milestone 2 asks for the whole eight-segment reference as a CSV that
Scene 8 animates: ``r11, r12, r13, r21, r22, r23, r31, r32, r33, px, py, pz, gripper`` a line.
"""

from __future__ import annotations

import io

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .csv_io import csv_text
from .next_state import next_state
from .youbot import DT

__all__ = ["SAMPLE_WHEEL_CONTROLS", "SAMPLE_ARM_SPEEDS", "sample_controls", "drive", "reference_text"]

#: The page's sample wheel controls u (W1..W4) [rad/s] and what one second of each does.
SAMPLE_WHEEL_CONTROLS = {
    "forward": (10.0, 10.0, 10.0, 10.0),  # +x_b by 0.475 m
    "sideways": (-10.0, 10.0, -10.0, 10.0),  # +y_b by 0.475 m
    "spin": (-10.0, 10.0, 10.0, -10.0),  # counter-clockwise by 1.234 rad
}
#: Arm speeds θ̇1..θ̇5 [rad/s] for the samples (the page leaves them free): every joint moves, each at
#: a different speed, so a glance at Scene 6 shows that each joint column is updated; in one second
#: the arm stays clear of the chassis and the floor from the zero start.
SAMPLE_ARM_SPEEDS = (0.2, -0.2, -0.3, -0.4, 0.5)


def sample_controls(name: str) -> NDArray[np.float64]:
    """The 9 controls ``(u1..u4, θ̇1..θ̇5)`` of a sample: ``forward``, ``sideways`` or ``spin``.

    Examples
    --------
    >>> sample_controls("spin")
    array([-10. ,  10. ,  10. , -10. ,   0.2,  -0.2,  -0.3,  -0.4,   0.5])
    """
    if name not in SAMPLE_WHEEL_CONTROLS:
        raise ValueError(f"unknown sample {name!r} (known: {', '.join(SAMPLE_WHEEL_CONTROLS)})")
    return np.array(SAMPLE_WHEEL_CONTROLS[name] + SAMPLE_ARM_SPEEDS)


def drive(
    start: npt.ArrayLike,
    controls: npt.ArrayLike,
    seconds: float = 1.0,
    max_speed: float | None = None,
) -> NDArray[np.float64]:
    """Milestone 1: constant ``controls`` through ``next_state`` for ``seconds``, as CSV rows.

    Parameters
    ----------
    start : array-like, shape (12,) or (13,)
        The first configuration ``(φ, x, y, J1..J5, W1..W4[, gripper])``; it is line 1.
    controls : array-like, shape (9,)
        Wheel and arm joint speeds [rad/s].
    seconds : float
        Duration [s]: ``round(seconds / 0.01)`` steps, so ``round(seconds / 0.01) + 1`` lines.
    max_speed : float, optional
        The speed limit of ``next_state`` [rad/s] (None: none).

    Returns
    -------
    ndarray, shape (steps + 1, 13)
        The rows of the Scene 6 CSV, gripper 0 (open) throughout.

    Examples
    --------
    >>> rows = drive(np.zeros(12), sample_controls("forward"))
    >>> rows.shape, rows[-1, :3].round(4) + 0.0
    ((101, 13), array([0.   , 0.475, 0.   ]))
    """
    config = np.asarray(start, dtype=float).ravel()[:12]
    steps = int(round(seconds / DT))
    rows = np.zeros((steps + 1, 13))
    rows[0, :12] = config
    for i in range(1, steps + 1):
        config = next_state(config, controls, DT, max_speed)
        rows[i, :12] = config
    return rows


def drive_text(rows: npt.ArrayLike) -> str:
    """The Scene 6 CSV text of ``drive``'s rows (the writer of every CSV of this package)."""
    return csv_text(rows)


def reference_text(reference: npt.ArrayLike) -> str:
    """Milestone 2: reference rows ``(N, 13)`` as the CSV Scene 8 plays, 10 decimals, gripper 0/1."""
    ref = np.asarray(reference, dtype=float)
    buf = io.StringIO()
    np.savetxt(buf, ref, delimiter=",", fmt=["%.10f"] * 12 + ["%d"])
    return buf.getvalue().replace("-0.0000000000,", "0.0000000000,")
