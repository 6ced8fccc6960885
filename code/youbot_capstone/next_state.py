"""Milestone 1: the youBot's kinematic simulator, one Euler step with chassis odometry (pure).

Arm joints and wheels integrate their speeds by a first-order Euler step.  The chassis does not: its
motion is the *odometry* of the wheel-angle change (Modern Robotics Chapter 13.4): Δθ_wheels gives the
body twist V_b = F Δθ, integrated exactly as a constant twist over the step, then rotated into {s}.
That is why every CSV line this package writes satisfies Δq = odometry(ΔW) to rounding.
"""

from __future__ import annotations

from math import cos, sin

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .youbot import F

__all__ = ["next_state", "next_state_list", "odometry", "odometry_many"]

# Below this chassis rotation per step the exact arc formula's 1/Δφ is replaced by its limit
# (straight line); the arc's deviation from the chord there is < Δφ·|v|/2 ≈ 1e-12 m.
_STRAIGHT = 1e-12
_FW = float(F[0, 1])  # r / (4 (l + w))
_FX = float(F[1, 0])  # r / 4


def _odometry_floats(phi: float, x: float, y: float, d1: float, d2: float, d3: float, d4: float
                     ) -> tuple[float, float, float]:
    # body twist × Δt: V_b Δt = F Δθ (the scalar form of F @ Δθ)
    wz = _FW * (-d1 + d2 + d3 - d4)
    vx = _FX * (d1 + d2 + d3 + d4)
    vy = _FX * (-d1 + d2 - d3 + d4)
    if abs(wz) < _STRAIGHT:
        dqx, dqy = vx, vy
    else:
        # exact integral of a constant body twist: an arc
        s, c = sin(wz), cos(wz)
        dqx = (vx * s + vy * (c - 1.0)) / wz
        dqy = (vy * s + vx * (1.0 - c)) / wz
    cf, sf = cos(phi), sin(phi)
    return phi + wz, x + cf * dqx - sf * dqy, y + sf * dqx + cf * dqy


def odometry(q: npt.ArrayLike, d_wheels: npt.ArrayLike) -> NDArray[np.float64]:
    """The chassis configuration after the wheels turn by ``d_wheels`` [rad] from ``q = (φ, x, y)``.

    Example Input: ``odometry([0, 0, 0], [1, 1, 1, 1])``
    Output: ``[0, 0.0475, 0]``  (all wheels forward one radian: the chassis drives r forward)
    """
    phi, x, y = np.asarray(q, dtype=float)[:3].tolist()
    return np.array(_odometry_floats(phi, x, y, *np.asarray(d_wheels, dtype=float).tolist()))


def odometry_many(q: npt.ArrayLike, d_wheels: npt.ArrayLike) -> NDArray[np.float64]:
    """Vectorised ``odometry``: chassis configurations (N, 3) and wheel-angle changes (N, 4)."""
    q = np.asarray(q, dtype=float)
    d = np.asarray(d_wheels, dtype=float)
    wz = _FW * (-d[:, 0] + d[:, 1] + d[:, 2] - d[:, 3])
    vx = _FX * d.sum(axis=1)
    vy = _FX * (-d[:, 0] + d[:, 1] - d[:, 2] + d[:, 3])
    straight = np.abs(wz) < _STRAIGHT
    safe = np.where(straight, 1.0, wz)
    s, c = np.sin(wz), np.cos(wz)
    dqx = np.where(straight, vx, (vx * s + vy * (c - 1.0)) / safe)
    dqy = np.where(straight, vy, (vy * s + vx * (1.0 - c)) / safe)
    cf, sf = np.cos(q[:, 0]), np.sin(q[:, 0])
    return np.stack((q[:, 0] + wz, q[:, 1] + cf * dqx - sf * dqy, q[:, 2] + sf * dqx + cf * dqy), axis=1)


def next_state(
    config: npt.ArrayLike,
    controls: npt.ArrayLike,
    dt: float,
    max_speed: float | npt.ArrayLike | None,
) -> NDArray[np.float64]:
    """The configuration a time ``dt`` later under constant ``controls``.

    Parameters
    ----------
    config : array-like, shape (12,)
        ``(φ, x, y, J1..J5, W1..W4)`` [rad, m, m, rad..., rad...]; a 13th entry (gripper) is ignored.
    controls : array-like, shape (9,)
        ``(u1..u4, θ̇1..θ̇5)`` wheel and arm joint speeds [rad/s].
    dt : float
        Time step [s].
    max_speed : float or array-like of shape (9,) or None
        Speed limit [rad/s]; each control outside ``[-max, max]`` is set to the nearest bound.

    Returns
    -------
    ndarray, shape (12,)
        The new configuration.

    Example Input: ``next_state(np.zeros(12), [10, 10, 10, 10, 0, 0, 0, 0, 0], 0.01, 12.3)``
    Output: chassis x = 0.00475, wheels = 0.1, everything else 0.  A hundred such steps drive the
    chassis 0.475 m forward (the course's first test).
    """
    cfg = np.asarray(config, dtype=float).ravel().tolist()
    u = np.asarray(controls, dtype=float).ravel().tolist()
    if len(cfg) < 12 or len(u) != 9:
        raise ValueError("next_state needs a 12-vector configuration and 9 controls")
    lim = None if max_speed is None else np.broadcast_to(np.asarray(max_speed, dtype=float), (9,)).tolist()
    return np.array(next_state_list(cfg, u, dt, lim))


def next_state_list(cfg: list[float], u: list[float], dt: float, lim: list[float] | None) -> list[float]:
    """``next_state`` on plain lists (the control loop's kernel): 12 floats, 9 speeds, 9 limits."""
    if lim is not None:
        u = [min(max(v, -m), m) for v, m in zip(u, lim)]
    d0, d1, d2, d3, d4, d5, d6, d7, d8 = [v * dt for v in u]
    phi, x, y = _odometry_floats(cfg[0], cfg[1], cfg[2], d0, d1, d2, d3)
    return [
        phi, x, y,
        cfg[3] + d4, cfg[4] + d5, cfg[5] + d6, cfg[6] + d7, cfg[7] + d8,
        cfg[8] + d0, cfg[9] + d1, cfg[10] + d2, cfg[11] + d3,
    ]
