"""A conservative geometric model of the youBot for self-collision, and the check of a limit box.

The model (metres, in the chassis frame {b}; heights from the floor are z + 0.0963):

* chassis: the box x ∈ [-0.30, 0.30], y ∈ [-0.20, 0.20], from the floor up to 0.12 m (the youBot's
  base is 0.58 × 0.38 m with its top plate at about 0.10 m; wheels included);
* the arm's base column: a cylinder of radius 0.07 m about the J1 axis, from {0} up to J2;
* link 2 (J2 -> J3): a capsule of radius 0.045 m; link 3 (J3 -> J4): radius 0.04 m;
* link 4 (J4 -> the base of the fingers, 4.3 cm behind {e}): radius 0.05 m; the fingers (their base
  -> {e}): radius 0.045 m (a 7 cm opening plus the fingers' thickness).

Pairs checked: links 2-4 and the fingers against the chassis box; link 4 and the fingers against the
base column and link 2.  Radii are generous (the real links are 5-8 cm across), so a configuration
this model calls free is free.  The roll J5 moves nothing here (the fingers' capsule is symmetric
about z_e).  ``check`` asks ``lowest_clearance`` for the smallest clearance over every CSV line.

``lowest_clearance`` returns exactly ``min_clearance(θ).min()`` (the same float) without evaluating
every pair on every line: it evaluates all of them on every ``_ANCHOR_STRIDE``-th line, then only the
(line, pair, sample) whose proven lower bound is not above the smallest value found.  The bound is
Lipschitz in the joint angles: no point of the model moves farther than ``Σ_k R_k |Δθ_k|`` between
two configurations (``R_k`` the farthest any capsule point lies from joint k's axis), a distance to
the fixed box or column changes by at most that, a distance between two moving links by twice it.

The distances are written out coordinate by coordinate (x, y, z arrays of any shape) in a fixed
order of operations — ``(x² + y²) + z²`` for a squared length, ``(x·x' + z·z') + y·y'`` for a dot
product, the orders of ``numpy.linalg.norm`` and ``numpy.einsum`` on the machine this model was
first written on — so every path gives the same float for the same point, whatever the array's
shape or the SIMD kernels numpy picks.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .youbot import (
    ARM_BASE_X,
    ARM_BASE_Z,
    CHASSIS_HEIGHT,
    FINGER_BASE_TO_E,
    J2_HEIGHT,
    J2_OFFSET_X,
    L2,
    L3,
    L4,
    arm_plane,
)

__all__ = ["CHASSIS_BOX", "arm_segments", "clearances", "collides", "min_clearance", "lowest_clearance"]

#: (lower corner, upper corner) of the chassis box in {b}
CHASSIS_BOX = (np.array([-0.30, -0.20, -CHASSIS_HEIGHT]), np.array([0.30, 0.20, 0.12 - CHASSIS_HEIGHT]))
_LO = tuple(float(v) for v in CHASSIS_BOX[0])
_HI = tuple(float(v) for v in CHASSIS_BOX[1])
COLUMN_RADIUS = 0.07
RADII = {"link2": 0.045, "link3": 0.04, "link4": 0.05, "fingers": 0.045}
#: Points sampled along each capsule's axis.  A distance is 1-Lipschitz along the axis, so the true
#: minimum is at least the sampled one minus half the spacing; ``clearances`` subtracts that, which
#: keeps the check conservative (≤ 1.2 cm for the longest capsule).
_SAMPLES = 8
_S = np.linspace(0.0, 1.0, _SAMPLES)  # where the samples lie along each axis, 0 at its start
#: The capsules along the arm, in order: each runs from one of ``_axis_points`` to the next.
_LINKS = ("link2", "link3", "link4", "fingers")
_RAD = np.array([RADII[name] for name in _LINKS])

Coords = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


def _axis_points(theta: npt.ArrayLike) -> Coords:
    """x, y, z (in {b}), each (N, 5), of J2, J3, J4, the base of the fingers and {e} for θ (N, 5)."""
    th = np.atleast_2d(np.asarray(theta, dtype=float))
    c1, s1 = np.cos(th[:, :1]), np.sin(th[:, :1])
    c = arm_plane(th)  # J2, J3, J4 and {e}
    palm = L4 - FINGER_BASE_TO_E  # the base of the fingers, on the last link
    radial = np.stack((c["r2"], c["r3"], c["r4"], c["r4"] - palm * np.sin(c["a4"]), c["rl"]), axis=1)
    up = np.stack((c["z2"], c["z3"], c["z4"], c["z4"] + palm * np.cos(c["a4"]), c["zl"]), axis=1)
    return ARM_BASE_X + radial * c1, radial * s1, ARM_BASE_Z + up


def arm_segments(theta: npt.ArrayLike) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """End points (in {b}) of each capsule's axis for arm angles θ, shape (N, 5) -> each (N, 3)."""
    P = np.stack(_axis_points(theta), axis=2)
    return {name: (P[:, i], P[:, i + 1]) for i, name in enumerate(_LINKS)}


def _squared(x: NDArray[np.float64], y: NDArray[np.float64], z: NDArray[np.float64]) -> NDArray[np.float64]:
    return (x * x + y * y) + z * z


def _box_distance(x: NDArray[np.float64], y: NDArray[np.float64], z: NDArray[np.float64]) -> NDArray[np.float64]:
    dx = np.maximum(np.maximum(_LO[0] - x, x - _HI[0]), 0.0)
    dy = np.maximum(np.maximum(_LO[1] - y, y - _HI[1]), 0.0)
    dz = np.maximum(np.maximum(_LO[2] - z, z - _HI[2]), 0.0)
    return np.sqrt(_squared(dx, dy, dz))


def _column_distance(x: NDArray[np.float64], y: NDArray[np.float64], z: NDArray[np.float64]) -> NDArray[np.float64]:
    radial = np.hypot(x - ARM_BASE_X, y)
    dz = np.maximum(np.maximum(ARM_BASE_Z - z, z - (ARM_BASE_Z + J2_HEIGHT)), 0.0)
    return np.hypot(np.maximum(radial - COLUMN_RADIUS, 0.0), dz)


def _segment_distance(p: Coords, a: Coords, b: Coords) -> NDArray[np.float64]:
    """Distance from points p to segments a-b (coordinates broadcast against each other)."""
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    apx, apy, apz = p[0] - a[0], p[1] - a[1], p[2] - a[2]
    t = np.clip(((apx * abx + apz * abz) + apy * aby) / np.maximum((abx * abx + abz * abz) + aby * aby, 1e-12),
                0.0, 1.0)
    return np.sqrt(_squared(p[0] - (a[0] + t * abx), p[1] - (a[1] + t * aby), p[2] - (a[2] + t * abz)))


def _half_gaps(P: Coords) -> NDArray[np.float64]:
    """Half the spacing of the samples along each link, (..., 4) for axis points (..., 5)."""
    dx, dy, dz = (c[..., 1:] - c[..., :-1] for c in P)
    return 0.5 * np.sqrt(_squared(dx, dy, dz)) / (_SAMPLES - 1)


def _samples(P: Coords) -> Coords:
    """The sampled points of every link, (..., 4, S) each, for axis points (..., 5)."""
    return tuple(c[..., :-1, None] + _S * (c[..., 1:] - c[..., :-1])[..., None] for c in P)


def _sample_values(P: Coords) -> NDArray[np.float64]:
    """Each pair's clearance at each sample, before the minimum over the samples: (..., pairs, S) for
    axis points (..., 5), the pairs in ``_PAIRS`` order.

    The minimum over the samples is ``clearances``'s figure to the last bit: subtracting a line's
    radii and gap is monotone, so it commutes with the minimum.
    """
    x, y, z = _samples(P)
    gap = _half_gaps(P)[..., None]
    out = np.empty(x.shape[:-2] + (len(_PAIRS), _SAMPLES))
    out[..., 0:4, :] = _box_distance(x, y, z) - _RAD[:, None] - gap
    end = (x[..., 2:, :], y[..., 2:, :], z[..., 2:, :])  # link 4 and the fingers
    out[..., 4:6, :] = _column_distance(*end) - _RAD[2:, None] - gap[..., 2:, :]
    a = tuple(c[..., 0, None, None] for c in P)
    b = tuple(c[..., 1, None, None] for c in P)
    out[..., 6:8, :] = _segment_distance(end, a, b) - _RAD[2:, None] - RADII["link2"] - gap[..., 2:, :]
    return out


#: The pairs checked: (index in ``_LINKS``, what that link is checked against), in the order of
#: ``_sample_values``; ``clearances`` names them "<link>-<other>".
_PAIRS = [(0, "chassis"), (1, "chassis"), (2, "chassis"), (3, "chassis"), (2, "column"), (3, "column"),
          (2, "link2"), (3, "link2")]


def clearances(theta: npt.ArrayLike) -> dict[str, NDArray[np.float64]]:
    """Clearance [m] of each checked pair for arm angles θ (N, 5); negative means collision."""
    v = _sample_values(_axis_points(theta)).min(axis=-1)
    return {f"{_LINKS[k]}-{other}": v[:, i] for i, (k, other) in enumerate(_PAIRS)}


def collides(theta: npt.ArrayLike) -> NDArray[np.bool_]:
    """True for each configuration (N, 5) in which the model collides with itself."""
    return min_clearance(theta) < 0.0


def min_clearance(theta: npt.ArrayLike) -> NDArray[np.float64]:
    """Smallest clearance [m] over all checked pairs, per configuration (N, 5)."""
    return _sample_values(_axis_points(theta)).min(axis=(1, 2))


# --- the smallest clearance over many configurations, without evaluating every pair on every line ----

#: Every pair is evaluated on every this-many-th line (and the last); the others only where needed.
_ANCHOR_STRIDE = 16
#: [m] the farthest a capsule axis point lies from the axis of J1 (the whole reach ahead of it),
#: J2, J3 and J4 (the links beyond), rounded up by 1 %: |Δp| ≤ Σ_k R_k |Δθ_k| along any straight
#: path in joint space.  J5 moves no point of the model.
_REACH = 1.01 * np.array([J2_OFFSET_X + L2 + L3 + L4, L2 + L3 + L4, L3 + L4, L4])
#: [m] covers the rounding of both an anchor's value and the value it bounds (each ~1e-16 m).
_ROUNDING = 1e-9
#: How much a pair's clearance can change per metre of the largest point motion: both ends of a
#: link-link distance move, the chassis box and the column do not.
_FACTOR = np.array([2.0 if other == "link2" else 1.0 for _, other in _PAIRS])
_PAIR_LINK = np.array([k for k, _ in _PAIRS])


def _element_values(P: Coords, line: NDArray[np.intp], pair: NDArray[np.intp],
                    sample: NDArray[np.intp]) -> NDArray[np.float64]:
    """``_sample_values(P)[line, pair, sample]`` for single elements, computing only those."""
    out = np.empty(len(line))
    link = _PAIR_LINK[pair]
    a = tuple(c[line, link] for c in P)
    d = tuple(c[line, link + 1] - ca for c, ca in zip(P, a))
    gap = 0.5 * np.sqrt(_squared(*d)) / (_SAMPLES - 1)
    s = _S[sample]
    pts = tuple(ca + s * cd for ca, cd in zip(a, d))
    for lo, hi in ((0, 4), (4, 6), (6, 8)):
        sel = np.flatnonzero((pair >= lo) & (pair < hi))
        if not len(sel):
            continue
        p, r = tuple(c[sel] for c in pts), _RAD[link[sel]]
        if lo == 0:
            v = _box_distance(*p) - r
        elif lo == 4:
            v = _column_distance(*p) - r
        else:
            rows = line[sel]
            v = (_segment_distance(p, tuple(c[rows, 0] for c in P), tuple(c[rows, 1] for c in P)) - r
                 - RADII["link2"])
        out[sel] = v - gap[sel]
    return out


def lowest_clearance(theta: npt.ArrayLike) -> float:
    """``min_clearance(θ).min()`` — the same float — for arm angles θ (N, 5), at a fraction of its cost.

    Every pair is evaluated on the anchor lines (every ``_ANCHOR_STRIDE``-th and the last).  Between
    two anchors, a (line, pair, sample) is evaluated only if its lower bound — its value at an anchor
    less ``_FACTOR`` × the most any point can have moved since (``Σ_k R_k |Δθ_k|``), the larger of
    the two anchors' — is not above the smallest value found: every element left out is provably
    larger.  A first pass bounds whole intervals (by the range of θ over each), a second each line.

    Examples
    --------
    The default task's arm keeps 27.5 mm from the chassis and itself (negative when a line collides):

    >>> from youbot_capstone.simulation import simulate
    >>> from youbot_capstone.task import default_task
    >>> round(lowest_clearance(simulate(default_task()).configs[:, 3:8]), 4)
    0.0275
    """
    th = np.atleast_2d(np.asarray(theta, dtype=float))
    n, m = len(th), _ANCHOR_STRIDE
    if n <= 2 * m or not np.isfinite(th).all():  # (a NaN makes the minimum NaN: no bound holds)
        return float(min_clearance(th).min())
    P = _axis_points(th)
    anchors = np.arange(0, n, m)
    if anchors[-1] != n - 1:
        anchors = np.append(anchors, n - 1)
    at = _sample_values(tuple(c[anchors] for c in P))  # (anchors, pairs, samples)
    best = float(at.min())
    # first pass: the most any point can move between two anchors, from the range of θ1..θ4 there
    th4 = th[:, :4]
    top = np.maximum(np.maximum.reduceat(th4, anchors[:-1]), th4[anchors[1:]])
    bottom = np.minimum(np.minimum.reduceat(th4, anchors[:-1]), th4[anchors[1:]])
    move = (top - bottom) @ _REACH + _ROUNDING
    low = np.maximum(at[:-1], at[1:]) - move[:, None, None] * _FACTOR[None, :, None]
    iv, pair, k = np.nonzero(low <= best)
    count = anchors[iv + 1] - anchors[iv] - 1  # the lines strictly between the two anchors
    total = int(count.sum())
    if not total:
        return best
    # second pass: each of those lines, from its own motion since each anchor
    line = np.repeat(anchors[iv] + 1, count) + (np.arange(total) - np.repeat(np.cumsum(count) - count, count))
    iv, pair, k = np.repeat(iv, count), np.repeat(pair, count), np.repeat(k, count)
    interval = np.arange(n - 1) // m  # each line's interval (the last line is an anchor)
    from_below = np.abs(th4[:-1] - th4[anchors[interval]]) @ _REACH + _ROUNDING
    from_above = np.abs(th4[:-1] - th4[anchors[interval + 1]]) @ _REACH + _ROUNDING
    f = _FACTOR[pair]
    low = np.maximum(at[iv, pair, k] - f * from_below[line], at[iv + 1, pair, k] - f * from_above[line])
    keep = np.flatnonzero(low <= best)
    if len(keep):
        best = min(best, float(_element_values(P, line[keep], pair[keep], k[keep]).min()))
    return best
