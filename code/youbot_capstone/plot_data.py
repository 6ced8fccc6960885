"""What the error plot shows, as plain values: ``PlotData``, built from a run by ``plot_data``.

``outputs`` builds it and ``plot`` draws it (in the plot's process, ``plot_process``: it is picklable);
the file names and resolution of the two plot files live here, beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .lie import TWIST_COMPONENTS
from .simulation import Result
from .youbot import DT

__all__ = ["PlotData", "plot_data", "PLOT_NAME", "PNG_NAME", "PLOT_DPI", "COMPONENTS"]

PLOT_NAME = "Xerr.pdf"
PNG_NAME = "Xerr.png"
PLOT_DPI = 80  #: Xerr.png is 720 × 640 pixels

COMPONENTS = TWIST_COMPONENTS  #: X_err's six columns


@dataclass(frozen=True)
class PlotData:
    """What the error plot shows, as plain values: ``plot.error_plot`` draws it.  Picklable, so that
    ``run`` can hand it to the process that draws the plot (``plot_process``)."""

    times: np.ndarray  #: [s], one per CSV line
    xerr: np.ndarray  #: (N, 6) X_err
    marks: tuple[tuple[float, str, str, str], ...]  #: vertical marks: (time [s], label, colour, line style)
    title: str = ""


def plot_data(result: Result, title: str = "") -> PlotData:
    """The ``PlotData`` of a run: X_err against time, the end of segment 1 and the gripper events."""
    plan = result.plan
    marks = [(plan.line_ranges()[0][1] * DT, "end of segment 1", "0.35", ":")]
    marks += [(line * DT, "gripper closes", "tab:green", "--") for line in plan.event_lines("close")]
    marks += [(line * DT, "gripper opens", "tab:red", "--") for line in plan.event_lines("open")]
    return PlotData(times=result.times, xerr=result.xerr, marks=tuple(marks), title=title)
