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

from .youbot import WHEEL_TO_SPEED, WHEEL_TO_YAW

__all__ = ["next_state", "next_state_floats", "odometry", "odometry_many"]

# Below this chassis rotation per step the exact arc formula's 1/Δφ is replaced by its limit
# (straight line); the arc's deviation from the chord there is < Δφ·|v|/2 ≈ 1e-12 m.
_STRAIGHT = 1e-12


def odometry(q: npt.ArrayLike, d_wheels: npt.ArrayLike) -> NDArray[np.float64]:
    """The chassis configuration after the wheels turn by ``d_wheels`` [rad] from ``q = (φ, x, y)``.

    Example Input: ``odometry([0, 0, 0], [1, 1, 1, 1])``
    Output: ``[0, 0.0475, 0]``  (all wheels forward one radian: the chassis drives r forward)
    """
    # one unit of time at speeds d_wheels: the loop's kernel, arm at rest
    cfg = np.asarray(q, dtype=float)[:3].tolist() + [0.0] * 9
    return np.array(next_state_floats(cfg, [*np.asarray(d_wheels, dtype=float).tolist(), 0, 0, 0, 0, 0], 1.0, None)[:3])


def odometry_many(q: npt.ArrayLike, d_wheels: npt.ArrayLike) -> NDArray[np.float64]:
    """Vectorised ``odometry``: chassis configurations (N, 3) and wheel-angle changes (N, 4)."""
    q = np.asarray(q, dtype=float)
    d = np.asarray(d_wheels, dtype=float)
    wz = WHEEL_TO_YAW * (-d[:, 0] + d[:, 1] + d[:, 2] - d[:, 3])
    vx = WHEEL_TO_SPEED * d.sum(axis=1)
    vy = WHEEL_TO_SPEED * (-d[:, 0] + d[:, 1] - d[:, 2] + d[:, 3])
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

    Examples
    --------
    All four wheels at 10 rad/s for 0.01 s: the chassis moves r/4 · 0.1 = 0.00475 m forward (a
    hundred such steps are the course's first test, 0.475 m).

    >>> import numpy as np
    >>> q = next_state(np.zeros(12), [10, 10, 10, 10, 0, 0, 0, 0, 0], 0.01, 12.3)
    >>> round(float(q[1]), 5), q[8:].tolist()
    (0.00475, [0.1, 0.1, 0.1, 0.1])
    """
    cfg = np.asarray(config, dtype=float).ravel().tolist()
    u = np.asarray(controls, dtype=float).ravel().tolist()
    if len(cfg) < 12 or len(u) != 9:
        raise ValueError("next_state needs a 12-vector configuration and 9 controls")
    lim = None if max_speed is None else np.broadcast_to(np.asarray(max_speed, dtype=float), (9,)).tolist()
    return np.array(next_state_floats(cfg[:12], u, dt, lim))


def next_state_floats(cfg: list[float], u: list[float], dt: float, lim: list[float] | None) -> list[float]:
    """``next_state`` on plain floats (the control loop's kernel): 12 values, 9 speeds, 9 limits or None."""
    if lim is not None:
        u = [min(max(v, -m), m) for v, m in zip(u, lim)]
    u0, u1, u2, u3, u4, u5, u6, u7, u8 = u
    d0, d1, d2, d3 = u0 * dt, u1 * dt, u2 * dt, u3 * dt
    phi, x, y, t1, t2, t3, t4, t5, w1, w2, w3, w4 = cfg
    # chassis: body twist × Δt, V_b Δt = F Δθ (the scalar form of F @ Δθ), integrated exactly
    wz = WHEEL_TO_YAW * (-d0 + d1 + d2 - d3)
    vx = WHEEL_TO_SPEED * (d0 + d1 + d2 + d3)
    vy = WHEEL_TO_SPEED * (-d0 + d1 - d2 + d3)
    if abs(wz) < _STRAIGHT:
        dqx, dqy = vx, vy
    else:
        # exact integral of a constant body twist: an arc
        s, c = sin(wz), cos(wz)
        dqx = (vx * s + vy * (c - 1.0)) / wz
        dqy = (vy * s + vx * (1.0 - c)) / wz
    cf, sf = cos(phi), sin(phi)
    return [
        phi + wz, x + cf * dqx - sf * dqy, y + sf * dqx + cf * dqy,
        t1 + u4 * dt, t2 + u5 * dt, t3 + u6 * dt, t4 + u7 * dt, t5 + u8 * dt,
        w1 + d0, w2 + d1, w3 + d2, w4 + d3,
    ]
