"""An X_err plot as inline SVG, drawn from the data by this code (no matplotlib, no script).

Six polylines against time and, below them, |X_err| on a log scale with the ``CONVERGED`` band
shaded green; the gripper's close and open marked on both.
Long series are thinned to at most ``MAX_POINTS`` per line keeping each bucket's minimum and
maximum, so peaks (the overshoot) survive.
"""

from __future__ import annotations

import math
from html import escape

import numpy as np
from numpy.typing import NDArray

from .xerr import COMPONENTS, CONVERGED

__all__ = ["xerr_svg", "COLOURS"]

MAX_POINTS = 1200
#: Okabe-Ito colours (distinguishable with colour-blindness), and not matplotlib's defaults, so the
#: report's own plot is told apart from a submission's matplotlib image beside it.
COLOURS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9")
_W, _H = 760, 470
_L, _R, _T, _B = 64, 120, 14, 40  # margins: room for tick labels and the legend
_PH, _GAP = 250, 26  # [px] height of the components' panel, gap above the |X_err| panel (log)
LOG_FLOOR = 1e-16  #: the log panel shows |X_err| down to at least this (rounding noise below)


def _thin(t: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    n = len(t)
    if n <= MAX_POINTS:
        return t, y
    buckets = np.array_split(np.arange(n), MAX_POINTS // 2)
    keep: list[int] = []
    for b in buckets:
        lo, hi = b[np.argmin(y[b])], b[np.argmax(y[b])]
        keep.extend(sorted({int(lo), int(hi)}))
    idx = np.array(keep)
    return t[idx], y[idx]


def _ticks(lo: float, hi: float, n: int = 6) -> list[float]:
    """About ``n`` round tick values (steps of 1, 2, 2.5 or 5 × 10ᵏ) from ``lo`` to ``hi``.

    Any finite pair works: the span is computed halved (±1e308 do not overflow), and a step too small
    to represent (subnormal spans, e.g. 5e-324) gives the two ends alone.

    Example Input: ``_ticks(0.0, 1.0)``
    Output: ``[0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]``
    """
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return []
    if hi <= lo:
        return [lo]
    raw = hi / n - lo / n  # not (hi - lo) / n: that overflows for hi = -lo = 1e308
    if not (math.isfinite(raw) and raw > 0.0):
        return [lo, hi]
    e = math.floor(math.log10(raw))
    if e < -300:  # 10**e would lose digits in subnormals: no round steps below this
        return [lo, hi]
    mag = 10.0 ** e
    step = next((m * mag for m in (1, 2, 2.5, 5, 10) if m * mag >= raw), 10 * mag)
    if not math.isfinite(step) or step <= 0.0:
        return [lo, hi]
    k0 = math.ceil(lo / step)  # ticks are k·step: no sum of two large numbers
    count = int(hi / step - k0 + 1e-9) + 1
    ticks = sorted({(k0 + i) * step for i in range(max(0, min(count, 4 * n)))})
    return [v for v in ticks if math.isfinite(v) and lo - 1e-9 * step <= v <= hi + 1e-9 * step] or [lo, hi]


def _scale(v0: float, v1: float, p0: float, p1: float):
    """The map from [v0, v1] onto pixels [p0, p1], computed halved so no difference overflows."""
    half = v1 / 2 - v0 / 2
    if not (math.isfinite(half) and half > 0.0):
        return lambda v: 0.5 * (p0 + p1)
    return lambda v: p0 + (v / 2 - v0 / 2) / half * (p1 - p0)


def _fmt(v: float) -> str:
    return f"{v:.4g}"


def xerr_svg(t: NDArray[np.float64], E: NDArray[np.float64], *, events: list[tuple[float, str]] | None = None,
             title: str = "", converged: float = CONVERGED) -> str:
    """An ``<svg>`` element plotting X_err against time [s]: the six components on a linear panel, and
    |X_err| on a log panel below it, where the band |X_err| ≤ ``converged`` is shaded green (on the
    linear panel the same band is a few pixels at most).

    Parameters
    ----------
    t : ndarray, shape (M,)
    E : ndarray, shape (M, 6)
    events : list of (time [s], label), optional
        Vertical markers (the gripper closes / opens).
    title : str
        The accessible title (``<title>``).
    converged : float
        The |X_err| below which the run counts as converged (the green band).

    Example Input: ``xerr_svg(np.arange(3) * 0.01, np.zeros((3, 6)))``
    Output: ``'<svg xmlns="http://www.w3.org/2000/svg" ...>...</svg>'``
    """
    t = np.asarray(t, float)
    E = np.asarray(E, float)
    finite = E[np.isfinite(E)]
    x0 = float(t[0])
    x1 = float(t[-1]) if t[-1] > t[0] else x0 + 1.0
    y0, y1 = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 0.0)
    pad = 0.05 * (y1 / 2 - y0 / 2) * 2 if y1 > y0 else 1.0
    y0, y1 = min(y0 - pad, -converged), max(y1 + pad, converged)
    if not math.isfinite(y0 - y1):
        y0, y1 = max(y0, -1.7e308), min(y1, 1.7e308)
    pw = _W - _L - _R
    X = _scale(x0, x1, _L, _L + pw)
    Y = _scale(y0, y1, _T + _PH, _T)
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.sqrt(np.sum((E / 2) ** 2, axis=1)) * 2  # halved: no overflow for values up to 1e308
    positive = norm[np.isfinite(norm) & (norm > 0)]
    n_lo = max(LOG_FLOOR, 10.0 ** math.floor(math.log10(positive.min() / 2))) if positive.size else LOG_FLOOR
    n_hi = max(float(positive.max()) * 3 if positive.size else 1.0, 10 * n_lo, 3 * converged)
    d0, d1 = math.floor(math.log10(n_lo)), math.ceil(math.log10(min(n_hi, 1.7e308)))
    top2 = _T + _PH + _GAP
    ph2 = _H - top2 - _B
    LY = _scale(float(d0), float(d1), top2 + ph2, top2)

    def Ylog(v: float) -> float:
        return LY(math.log10(min(max(v, 10.0 ** d0), 10.0 ** d1)))

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" class="xerr-plot" viewBox="0 0 {_W} {_H}" '
           f'width="{_W}" height="{_H}" role="img" aria-label="{escape(title)}">',
           f"<title>{escape(title)}</title>",
           f'<rect x="{_L}" y="{_T}" width="{pw}" height="{_PH}" fill="#ffffff" stroke="#888"/>',
           f'<rect x="{_L}" y="{Y(converged):.1f}" width="{pw}" '
           f'height="{max(Y(-converged) - Y(converged), 0.0):.1f}" fill="#e8f5e9"><title>|component| ≤ '
           f"{converged:g}</title></rect>",
           f'<rect x="{_L}" y="{top2}" width="{pw}" height="{ph2}" fill="#ffffff" stroke="#888"/>',
           f'<rect x="{_L}" y="{Ylog(converged):.1f}" width="{pw}" height="{top2 + ph2 - Ylog(converged):.1f}" '
           f'fill="#c8e6c9"><title>|X_err| ≤ {converged:g}</title></rect>',
           f'<line x1="{_L}" x2="{_L + pw}" y1="{Ylog(converged):.1f}" y2="{Ylog(converged):.1f}" stroke="#2e7d32" '
           f'stroke-dasharray="6 3"/>',
           f'<text x="{_L + pw - 4}" y="{Ylog(converged) - 4:.1f}" text-anchor="end" font-size="11" '
           f'fill="#2e7d32">|X_err| ≤ {converged:g}: converged</text>']
    for v in _ticks(y0, y1):
        out.append(f'<line x1="{_L}" x2="{_L + pw}" y1="{Y(v):.1f}" y2="{Y(v):.1f}" stroke="#eee"/>')
        out.append(f'<text x="{_L - 6}" y="{Y(v) + 4:.1f}" text-anchor="end" font-size="11">{_fmt(v)}</text>')
    step = max(1, math.ceil((d1 - d0) / 6))
    for d in range(d0, d1 + 1, step):
        out.append(f'<line x1="{_L}" x2="{_L + pw}" y1="{LY(d):.1f}" y2="{LY(d):.1f}" stroke="#eee"/>')
        out.append(f'<text x="{_L - 6}" y="{LY(d) + 4:.1f}" text-anchor="end" font-size="11">1e{d}</text>')
    for v in _ticks(x0, x1, 8):
        for a, b in ((_T, _T + _PH), (top2, top2 + ph2)):
            out.append(f'<line x1="{X(v):.1f}" x2="{X(v):.1f}" y1="{a}" y2="{b}" stroke="#f3f3f3"/>')
        out.append(f'<text x="{X(v):.1f}" y="{top2 + ph2 + 16}" text-anchor="middle" font-size="11">'
                   f"{_fmt(v)}</text>")
    if y0 <= 0.0 <= y1:
        out.append(f'<line x1="{_L}" x2="{_L + pw}" y1="{Y(0.0):.1f}" y2="{Y(0.0):.1f}" stroke="#555" '
                   f'stroke-width="0.8"/>')
    for te, label in events or []:
        if x0 <= te <= x1:
            for a, b in ((_T, _T + _PH), (top2, top2 + ph2)):
                out.append(f'<line x1="{X(te):.1f}" x2="{X(te):.1f}" y1="{a}" y2="{b}" stroke="#444" '
                           f'stroke-dasharray="4 3"/>')
            out.append(f'<text x="{X(te) + 3:.1f}" y="{_T + 12}" font-size="11" fill="#444">{escape(label)}</text>')
    for i in range(6):
        tt, yy = _thin(t, E[:, i])
        pts = " ".join(f"{X(a):.1f},{Y(min(max(b, y0), y1)):.1f}" for a, b in zip(tt, yy) if math.isfinite(b))
        out.append(f'<polyline fill="none" stroke="{COLOURS[i]}" stroke-width="1.6" points="{pts}"/>')
        ly = _T + 10 + 18 * i
        out.append(f'<line x1="{_L + pw + 10}" x2="{_L + pw + 40}" y1="{ly}" y2="{ly}" stroke="{COLOURS[i]}" '
                   f'stroke-width="4"/>')
        out.append(f'<text x="{_L + pw + 46}" y="{ly + 4}" font-size="12">{COMPONENTS[i]}</text>')
    tt, nn = _thin(t, np.where(np.isfinite(norm), norm, 10.0 ** d1))
    pts = " ".join(f"{X(a):.1f},{Ylog(b):.1f}" for a, b in zip(tt, nn))
    out.append(f'<polyline fill="none" stroke="#222" stroke-width="1.4" points="{pts}"/>')
    ly = top2 + 10
    out.append(f'<line x1="{_L + pw + 14}" x2="{_L + pw + 38}" y1="{ly}" y2="{ly}" stroke="#222" stroke-width="3"/>')
    out.append(f'<text x="{_L + pw + 44}" y="{ly + 4}" font-size="12">|X_err|</text>')
    out.append(f'<rect x="{_L + pw + 14}" y="{ly + 14}" width="24" height="10" fill="#c8e6c9" stroke="#2e7d32"/>')
    out.append(f'<text x="{_L + pw + 44}" y="{ly + 23}" font-size="12">≤ {converged:g}</text>')
    out.append(f'<text x="{_L + pw / 2:.0f}" y="{_H - 6}" text-anchor="middle" font-size="12">time [s]</text>')
    out.append(f'<text x="14" y="{_T + _PH / 2:.0f}" text-anchor="middle" font-size="12" '
               f'transform="rotate(-90 14 {_T + _PH / 2:.0f})">X_err [rad, m]</text>')
    out.append(f'<text x="14" y="{top2 + ph2 / 2:.0f}" text-anchor="middle" font-size="12" '
               f'transform="rotate(-90 14 {top2 + ph2 / 2:.0f})">|X_err| (log)</text>')
    out.append("</svg>")
    return "\n".join(out)
