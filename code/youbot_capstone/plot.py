"""Xerr.pdf and Xerr.png: the error plot of a run.

The one module of ``run``'s path that imports matplotlib.  Its import is most of what ``run`` costs
(~0.65 s of ~1.4 s), so ``run`` draws the plot in a second process that imports this module while
the first plans and simulates (``plot_process``); ``plot_files`` is what that process computes, and
what ``outputs.render_outputs`` computes itself when there is no such process.
"""

from __future__ import annotations

import contextlib
import io
import math

import matplotlib
import numpy as np
import numpy.typing as npt
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

from . import __version__
from .errors import safe_text
from .plot_data import COMPONENTS, PLOT_DPI, PLOT_NAME, PNG_NAME, PlotData, plot_data
from .settling import SETTLE_TOLERANCE
from .simulation import Result

__all__ = ["error_plot", "figure_bytes", "log_limits", "plot_files"]

#: [-] the smallest |X_err| a log axis shows: below it a float64 pose difference is rounding noise
LOG_FLOOR = 1e-16


def log_limits(values: npt.ArrayLike) -> tuple[float, float]:
    """The y limits of a log axis that shows every value of ``values``: from the decade below half
    the smallest positive value (at least ``LOG_FLOOR``; zeros are drawn on that floor) to three
    times the largest.  Every phase of a run shows, however far its error falls.

    Example Input: ``log_limits([1.0, 3e-11, 1e-4])``
    Output: ``(1e-11, 3.0)``
    """
    v = np.asarray(values, dtype=float).ravel()
    positive = v[np.isfinite(v) & (v > 0.0)]
    if positive.size == 0:
        return LOG_FLOOR, 1.0
    floor = max(LOG_FLOOR, 10.0 ** math.floor(math.log10(positive.min() / 2.0)))
    return floor, max(3.0 * float(positive.max()), 10.0 * floor)


def plot_files(data: PlotData) -> dict[str, bytes]:
    """``{"Xerr.pdf": ..., "Xerr.png": ...}`` of one error plot (the PNG drawn first: its draw also
    widens the left margin if a label needs it, for both)."""
    fig = error_plot(data)
    png = figure_bytes(fig, "png")
    return {PLOT_NAME: figure_bytes(fig, "pdf"), PNG_NAME: png}


def error_plot(data: PlotData | Result, title: str = "") -> Figure:
    """X_err against time: angular and linear components, segment 1's end and the gripper events.

    ``data`` is a ``PlotData`` (``plot_data.plot_data``), or a ``Result``, with ``title`` (a
    ``PlotData`` carries its own).
    """
    if not isinstance(data, PlotData):
        data = plot_data(data, title)
    t, e = data.times, data.xerr
    fig = Figure(figsize=(9.0, 8.0))
    axes = fig.subplots(3, 1, sharex=True, gridspec_kw={"height_ratios": [3, 3, 2]})
    for ax, sl, unit in ((axes[0], slice(0, 3), "rad"), (axes[1], slice(3, 6), "m")):
        for i in range(sl.start, sl.stop):
            ax.plot(t, e[:, i], label=COMPONENTS[i], linewidth=1.4)
        ax.axhline(0.0, color="0.5", linewidth=0.6)
        ax.set_ylabel(f"{'angular' if unit == 'rad' else 'linear'} error [{unit}]")
        ax.legend(loc="lower right", ncol=3, fontsize=9)
    norm = np.linalg.norm(e, axis=1)
    lo, hi = log_limits(norm)
    axes[2].semilogy(t, np.maximum(norm, lo), color="k", linewidth=1.2, label="|X_err|")
    # decade labels as plain text (10⁻³): matplotlib's default writes them in mathtext, whose parser
    # costs more than the rest of the plot
    axes[2].yaxis.set_major_formatter(FuncFormatter(_decade_label))
    axes[2].yaxis.set_minor_formatter(NullFormatter())
    axes[2].axhline(SETTLE_TOLERANCE, color="0.4", linestyle="-.", linewidth=0.9, label=f"{SETTLE_TOLERANCE:g}")
    axes[2].set_ylim(lo, hi)
    axes[2].set_ylabel("|X_err|  (log)")
    axes[2].legend(loc="upper right", fontsize=9)
    marks = data.marks
    for ax in axes:  # within the data's time range: no limits to update, one artist for the three
        ax.add_collection(LineCollection([[(x, 0.0), (x, 1.0)] for x, *_ in marks], colors=[m[2] for m in marks],
                                         linestyles=[m[3] for m in marks], linewidths=1.0, zorder=2,
                                         transform=ax.get_xaxis_transform()), autolim=False)
    for x, label, color, _ in marks:
        axes[0].annotate(label, (x, 0.98), xycoords=("data", "axes fraction"), rotation=90, va="top",
                         ha="left", fontsize=8, color=color,
                         bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8})
    axes[2].set_xlabel("time [s]")
    fig.suptitle(safe_text(data.title, plot=True) if data.title else "End-effector error X_err")
    # the margins tight_layout finds for this figure, fixed (it would measure every label twice)
    fig.subplots_adjust(**_MARGINS)
    for ax, alpha, minor in ((axes[0], 0.3, False), (axes[1], 0.3, False), (axes[2], 0.25, True)):
        _grid(ax, alpha, minor)
    return fig


def _in_view(axis, locs) -> list[float]:
    """The ticks of ``locs`` that ``axis`` draws: inside its view, compared where it compares them (on
    its scale, within 1e-10 of the view's length)."""
    to_scale = axis.get_transform().transform
    lo, hi = sorted(to_scale(np.asarray(axis.get_view_interval(), dtype=float)))
    tol = 1e-10 * (hi - lo)
    return [float(t) for t, u in zip(locs, to_scale(np.asarray(locs, dtype=float))) if lo - tol <= u <= hi + tol]


def _grid(ax, alpha: float, minor: bool) -> None:
    """``ax.grid(True, which="both" if minor else "major", alpha=alpha)`` drawn as one artist.

    The major ticks are fixed to those the locator gives inside the view (the same ticks, but no
    tick objects, 3 lines and 2 texts each, made for the ones outside); the grid lines are one
    ``LineCollection`` in the grid's style below the lines, where matplotlib draws each as a line
    of its own tick.  The same plot with fewer artists to draw twice (PDF and PNG): in the PNG only
    a few pixels where grid lines meet the top spine differ, by 1/255.
    """
    rc = matplotlib.rcParams
    segments = []
    for axis, line in ((ax.xaxis, lambda v: [(v, 0.0), (v, 1.0)]), (ax.yaxis, lambda v: [(0.0, v), (1.0, v)])):
        major = _in_view(axis, axis.get_major_locator()())
        axis.set_major_locator(FixedLocator(major))
        transform = ax.get_xaxis_transform() if axis is ax.xaxis else ax.get_yaxis_transform()
        at = major + (_in_view(axis, axis.get_minorticklocs()) if minor else [])
        segments.append((transform, [line(v) for v in at]))
    for transform, lines in segments:
        ax.add_collection(LineCollection(lines, colors=rc["grid.color"], linestyles=rc["grid.linestyle"],
                                         linewidths=rc["grid.linewidth"], alpha=alpha, zorder=1.5,
                                         transform=transform), autolim=False)


#: ``subplots_adjust`` of ``error_plot``: the figure's tight layout (9 × 8 in, 3 panels, title)
_MARGINS = {"left": 0.087, "right": 0.983, "bottom": 0.073, "top": 0.941, "hspace": 0.1}
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _decade_label(value: float, _pos: object = None) -> str:
    """``10ⁿ`` for a power of ten (Unicode superscripts, no mathtext), "" for any other tick."""
    if not value > 0.0:
        return ""
    exponent = math.log10(value)
    n = round(exponent)
    return "10" + str(n).translate(_SUPERSCRIPT) if abs(exponent - n) < 1e-9 else ""


def figure_bytes(fig: Figure, fmt: str) -> bytes:
    """The figure as a PDF or PNG file (80 dpi), with no date in it: the same run gives the same file."""
    creator = f"youbot-capstone {__version__}"
    buf = io.BytesIO()
    if fmt == "pdf":
        fig.savefig(buf, format="pdf", dpi=PLOT_DPI, metadata={"CreationDate": None, "Creator": creator})
        return buf.getvalue()
    # The PNG through Agg and Pillow directly: matplotlib would save the RGBA buffer at zlib level 6
    # (~40 ms for this plot).  The figure is opaque, so RGB holds the same pixels; at level 3 the
    # file is smaller than matplotlib's and takes a third of the time.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image, PngImagePlugin

    canvas = FigureCanvasAgg(fig)
    with _dpi(fig, PLOT_DPI):
        canvas.draw()
        if _widen_left_margin(fig, canvas.get_renderer()):
            canvas.draw()
        rgba = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba(), "raw", "RGBA", 0, 1)
    info = PngImagePlugin.PngInfo()
    for key, value in (("Software", f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"),
                       ("Creator", creator)):
        info.add_text(key, value)
    rgba.convert("RGB").save(buf, format="png", compress_level=3, pnginfo=info, dpi=(PLOT_DPI, PLOT_DPI))
    return buf.getvalue()


def _widen_left_margin(fig: Figure, renderer: object, pad: float = 3.0) -> bool:
    """Whether a y-axis label of the last draw stuck out of the figure's left edge (the fixed
    ``_MARGINS`` fit tick labels of up to two decimals; e.g. ``-0.015`` needs more); if so, the left
    margin is widened to keep ``pad`` pixels free, for the next draw.  Measured on the draw that was
    made anyway, so a plot that fits costs nothing more."""
    x0 = min(ax.yaxis.label.get_window_extent(renderer).x0 for ax in fig.axes)
    if x0 >= 0.0:
        return False
    fig.subplots_adjust(left=fig.subplotpars.left + (pad - x0) / fig.bbox.width)
    return True


@contextlib.contextmanager
def _dpi(fig: Figure, dpi: float):
    """``fig`` drawn at ``dpi`` inside the block (as ``savefig(dpi=...)`` does), its own dpi after."""
    before = fig.dpi
    fig.dpi = dpi
    try:
        yield
    finally:
        fig.dpi = before
