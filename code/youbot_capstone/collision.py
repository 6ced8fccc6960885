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
about z_e).  ``check`` evaluates ``min_clearance`` on every CSV line.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .youbot import ARM_BASE_X, ARM_BASE_Z, CHASSIS_HEIGHT, FINGER_BASE_TO_E, J2_HEIGHT, L4, arm_plane

__all__ = ["CHASSIS_BOX", "arm_segments", "clearances", "collides", "min_clearance"]

#: (lower corner, upper corner) of the chassis box in {b}
CHASSIS_BOX = (np.array([-0.30, -0.20, -CHASSIS_HEIGHT]), np.array([0.30, 0.20, 0.12 - CHASSIS_HEIGHT]))
COLUMN_RADIUS = 0.07
RADII = {"link2": 0.045, "link3": 0.04, "link4": 0.05, "fingers": 0.045}
#: Points sampled along each capsule's axis.  A distance is 1-Lipschitz along the axis, so the true
#: minimum is at least the sampled one minus half the spacing; ``clearances`` subtracts that, which
#: keeps the check conservative (≤ 1.2 cm for the longest capsule).
_SAMPLES = 8


def arm_segments(theta: npt.ArrayLike) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """End points (in {b}) of each capsule's axis for arm angles θ, shape (N, 5) -> each (N, 3)."""
    th = np.atleast_2d(np.asarray(theta, dtype=float))
    c1, s1 = np.cos(th[:, 0]), np.sin(th[:, 0])

    def point(radial: NDArray[np.float64], up: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.stack((ARM_BASE_X + radial * c1, radial * s1, ARM_BASE_Z + up), axis=1)

    c = arm_plane(th)  # J2, J3, J4 and {e}
    palm = arm_plane(th, along_last=L4 - FINGER_BASE_TO_E)  # the base of the fingers
    J2, J3, J4 = point(c["r2"], c["z2"]), point(c["r3"], c["z3"]), point(c["r4"], c["z4"])
    P, E = point(palm["rl"], palm["zl"]), point(c["rl"], c["zl"])
    return {"link2": (J2, J3), "link3": (J3, J4), "link4": (J4, P), "fingers": (P, E)}


def _samples(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Points along each segment (N, S, 3) and half their spacing (N,)."""
    s = np.linspace(0.0, 1.0, _SAMPLES)
    half_gap = 0.5 * np.linalg.norm(b - a, axis=1) / (_SAMPLES - 1)
    return a[:, None, :] + s[None, :, None] * (b - a)[:, None, :], half_gap


def _box_distance(p: NDArray[np.float64]) -> NDArray[np.float64]:
    lo, hi = CHASSIS_BOX
    d = np.maximum(np.maximum(lo - p, p - hi), 0.0)
    return np.linalg.norm(d, axis=-1)


def _column_distance(p: NDArray[np.float64]) -> NDArray[np.float64]:
    radial = np.hypot(p[..., 0] - ARM_BASE_X, p[..., 1])
    dz = np.maximum(np.maximum(ARM_BASE_Z - p[..., 2], p[..., 2] - (ARM_BASE_Z + J2_HEIGHT)), 0.0)
    return np.hypot(np.maximum(radial - COLUMN_RADIUS, 0.0), dz)


def _segment_distance(p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Distance from points p (N, S, 3) to segments a-b (N, 3)."""
    ab = (b - a)[:, None, :]
    t = np.clip(np.einsum("nsk,nsk->ns", p - a[:, None, :], ab) / np.maximum(np.einsum("nsk,nsk->ns", ab, ab), 1e-12),
                0.0, 1.0)
    return np.linalg.norm(p - (a[:, None, :] + t[..., None] * ab), axis=-1)


def clearances(theta: npt.ArrayLike) -> dict[str, NDArray[np.float64]]:
    """Clearance [m] of each checked pair for arm angles θ (N, 5); negative means collision."""
    seg = arm_segments(theta)
    out = {}
    for name in ("link2", "link3", "link4", "fingers"):
        pts, gap = _samples(*seg[name])
        out[f"{name}-chassis"] = _box_distance(pts).min(axis=1) - RADII[name] - gap
        if name in ("link4", "fingers"):
            out[f"{name}-column"] = _column_distance(pts).min(axis=1) - RADII[name] - gap
            out[f"{name}-link2"] = (_segment_distance(pts, *seg["link2"]).min(axis=1)
                                    - RADII[name] - RADII["link2"] - gap)
    return out


def collides(theta: npt.ArrayLike) -> NDArray[np.bool_]:
    """True for each configuration (N, 5) in which the model collides with itself."""
    c = clearances(theta)
    return np.any(np.stack(list(c.values())) < 0.0, axis=0)


def min_clearance(theta: npt.ArrayLike) -> NDArray[np.float64]:
    """Smallest clearance [m] over all checked pairs, per configuration (N, 5)."""
    return np.min(np.stack(list(clearances(theta).values())), axis=0)
