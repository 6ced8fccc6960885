"""Rigid-body numerics: SO(3)/SE(3) exponentials, logarithms and adjoints.

These replace modern_robotics' ``MatrixLog3`` / ``MatrixLog6`` on every code path of the package.
modern_robotics 1.1.1 decides the branch of the logarithm from ``acos((tr R - 1)/2)`` alone: for a
rotation a hair short of a half-turn it divides by ``sin θ ≈ 1e-8`` (losing every digit of the axis),
and when rounding pushes ``(tr R - 1)/2`` just below -1 its π branch is taken with an axis built from a
column that may be near zero.  Here the axis of a rotation past 90° is read from the *symmetric* part of
``R`` (well conditioned at π), its sign from the skew part, and the angle from ``atan2`` — exact at and
near θ = π (see ``tests/test_lie.py::test_log_at_half_turn``).

Twists are 6-vectors ``(ω, v)`` in the book's order.  Everything is plain numpy / math.
"""

from __future__ import annotations

import math
from math import atan2, sqrt

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

__all__ = [
    "TWIST_COMPONENTS",
    "skew",
    "so3_exp",
    "so3_log",
    "se3_exp",
    "se3_log",
    "se3_inv",
    "adjoint",
    "rotation_angle",
    "rotation_angles",
    "rot_z",
    "so3_exp_many",
    "so3_log_many",
    "se3_log_many",
    "relative_twists",
    "wrap_quarter_turn",
]

#: The names of a twist's six components in the book's order (ω, v), as X_err's columns are labelled.
TWIST_COMPONENTS = ("ωx", "ωy", "ωz", "vx", "vy", "vz")

# Below this angle the series expansions are used: their truncation error (θ⁴/120 relative) is
# below 1e-17 there, while the closed forms lose digits to cancellation (1 - cos θ ≈ θ²/2).
_SMALL_ANGLE = 1e-4
# Below this angle β(θ), the [Ω]² coefficient of the left Jacobian's inverse, is taken from its series
# 1/12 + θ²/720: the next term (θ⁴/30240) is < 4e-17 there, while the closed form
# (1 - (θ/2) cot(θ/2)) / θ² loses about log10(12/θ²) digits to cancellation (7 at θ = 1e-3).
_BETA_SERIES_ANGLE = 1e-3


def skew(w: npt.ArrayLike) -> NDArray[np.float64]:
    """The 3×3 skew-symmetric matrix [w] with [w] x = w × x.

    Examples
    --------
    >>> skew([1, 2, 3])
    array([[ 0., -3.,  2.],
           [ 3.,  0., -1.],
           [-2.,  1.,  0.]])
    """
    x, y, z = np.asarray(w, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def rot_z(angle: float) -> NDArray[np.float64]:
    """Rotation matrix about +z by ``angle`` [rad]."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wrap_quarter_turn(angle: float) -> float:
    """|angle| modulo a quarter turn (the cube's 90° symmetry about its vertical axis), in [0, π/4].

    Example Input: ``wrap_quarter_turn(-math.pi / 2 - 0.1)``
    Output: ``0.1``
    """
    a = math.fmod(abs(angle), math.pi / 2)
    return min(a, math.pi / 2 - a)


def so3_exp(omega_theta: npt.ArrayLike) -> NDArray[np.float64]:
    """Rodrigues' formula: the rotation exp([ω̂θ]) for the exponential coordinates ``ω̂θ``.

    Examples
    --------
    A quarter turn about z:

    >>> so3_exp([0, 0, np.pi / 2]).round(12) + 0.0
    array([[ 0., -1.,  0.],
           [ 1.,  0.,  0.],
           [ 0.,  0.,  1.]])
    """
    w = np.asarray(omega_theta, dtype=float)
    theta2 = float(w @ w)
    W = skew(w)
    if theta2 < _SMALL_ANGLE**2:
        a = 1.0 - theta2 / 6.0
        b = 0.5 - theta2 / 24.0
    else:
        theta = math.sqrt(theta2)
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / theta2
    return np.eye(3) + a * W + b * (W @ W)


def so3_exp_many(omega_thetas: npt.ArrayLike) -> NDArray[np.float64]:
    """Vectorised Rodrigues' formula: shape (N, 3) exponential coordinates -> (N, 3, 3) rotations."""
    w = np.asarray(omega_thetas, dtype=float).reshape(-1, 3)
    theta2 = np.einsum("ij,ij->i", w, w)
    theta = np.sqrt(theta2)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    W = np.zeros((len(w), 3, 3))
    W[:, 0, 1], W[:, 0, 2] = -w[:, 2], w[:, 1]
    W[:, 1, 0], W[:, 1, 2] = w[:, 2], -w[:, 0]
    W[:, 2, 0], W[:, 2, 1] = -w[:, 1], w[:, 0]
    return np.eye(3) + a[:, None, None] * W + b[:, None, None] * (W @ W)


def so3_log(R: npt.ArrayLike) -> NDArray[np.float64]:
    """Exponential coordinates ``ω̂θ`` (θ ∈ [0, π]) of a rotation matrix, exact near θ = π.

    At exactly θ = π both ``±ω̂π`` are logarithms; the one returned has its largest component positive.

    Examples
    --------
    A third of a turn about (1, 1, 1)/√3:

    >>> so3_log([[0, 0, 1], [1, 0, 0], [0, 1, 0]])
    array([1.20919958, 1.20919958, 1.20919958])
    """
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(R, dtype=float)[:3, :3].tolist()
    # the rotation part of se3_log's kernel (ω does not depend on the translation)
    return np.array(_se3_log_floats(r00, r01, r02, 0.0, r10, r11, r12, 0.0, r20, r21, r22, 0.0)[:3])


def rotation_angle(R: npt.ArrayLike) -> float:
    """The angle θ ∈ [0, π] of a rotation matrix (atan2 form: accurate at 0 and at π)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(R, dtype=float)[:3, :3].tolist()
    ax, ay, az = r21 - r12, r02 - r20, r10 - r01
    s = 0.5 * math.sqrt(ax * ax + ay * ay + az * az)
    c = max(-1.0, min(1.0, 0.5 * (r00 + r11 + r22 - 1.0)))
    return math.atan2(s, c)


def rotation_angles(R: npt.ArrayLike) -> NDArray[np.float64]:
    """Vectorised ``rotation_angle``: (N, 3, 3) rotations -> (N,) angles in [0, π], the same atan2 form.

    Example Input: ``rotation_angles([np.eye(3), rot_z(3.0)])``
    Output: ``[0, 3]``
    """
    return _angles(np.asarray(R, dtype=float).reshape(-1, 3, 3))[0]


def _angles(R: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """(θ, the skew part's axis 2 sin θ ω̂, sin θ, cos θ) of (N, 3, 3) rotations."""
    a = np.stack((R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]), axis=1)
    s = 0.5 * np.sqrt(np.einsum("ij,ij->i", a, a))
    c = np.clip(0.5 * (np.trace(R, axis1=1, axis2=2) - 1.0), -1.0, 1.0)
    return np.arctan2(s, c), a, s, c


def _se3_log_floats(
    r00: float, r01: float, r02: float, px: float,
    r10: float, r11: float, r12: float, py: float,
    r20: float, r21: float, r22: float, pz: float,
) -> tuple[float, float, float, float, float, float]:
    """se3_log on the twelve entries of T's top three rows, row-major (scalar math, as the control loop
    calls it; ``so3_log`` takes its rotation part).

    The rotation's log is written out here rather than called: the v part reuses its angle and the
    sine and cosine it was read from, and a call with nine floats out and six back was a tenth of
    the logarithm's bytecodes in the control loop (202 → 182 a step).
    """
    # skew part: R - Rᵀ = 2 sin θ [ω̂]
    ax, ay, az = r21 - r12, r02 - r20, r10 - r01
    s = 0.5 * sqrt(ax * ax + ay * ay + az * az)
    c = 0.5 * (r00 + r11 + r22 - 1.0)
    c = c if c < 1.0 else 1.0  # clamp to [-1, 1] (as max(-1, min(1, c)), NaN -> 1, without two calls)
    c = c if c > -1.0 else -1.0
    theta = atan2(s, c)
    if c >= 0.0:
        # θ ≤ 90°: the skew part is well conditioned; θ / (2 sin θ) -> 1/2 as θ -> 0.
        f = 0.5 + theta * theta / 12.0 if theta < _SMALL_ANGLE else 0.5 * theta / s
        wx, wy, wz = f * ax, f * ay, f * az
    else:
        # θ > 90°: (R + Rᵀ)/2 = cos θ I + (1 - cos θ) ω̂ω̂ᵀ, so ω̂ω̂ᵀ is known to full precision up to
        # θ = π; take its best-conditioned row and fix the sign of ω̂ with the skew part.
        k = 1.0 / (1.0 - c)
        dxx, dyy, dzz = (r00 - c) * k, (r11 - c) * k, (r22 - c) * k
        sxy, sxz, syz = 0.5 * (r01 + r10) * k, 0.5 * (r02 + r20) * k, 0.5 * (r12 + r21) * k
        if dxx >= dyy and dxx >= dzz:
            wx, wy, wz = dxx, sxy, sxz
        elif dyy >= dzz:
            wx, wy, wz = sxy, dyy, syz
        else:
            wx, wy, wz = sxz, syz, dzz
        n = sqrt(wx * wx + wy * wy + wz * wz)
        wx, wy, wz = wx / n, wy / n, wz / n
        dot = wx * ax + wy * ay + wz * az
        if dot < 0.0 or (dot == 0.0 and max((wx, wy, wz), key=abs) < 0.0):
            wx, wy, wz = -wx, -wy, -wz
        wx, wy, wz = theta * wx, theta * wy, theta * wz
    # β(θ) = (1 - (θ/2) cot(θ/2)) / θ², the [Ω]² coefficient of G⁻¹ (-> 1/12 as θ -> 0), with
    # cot(θ/2) = (1 + cos θ)/sin θ = sin θ/(1 - cos θ) (the better-conditioned form on each side of 90°)
    if theta < _BETA_SERIES_ANGLE:
        beta = 1.0 / 12.0 + theta * theta / 720.0
    else:
        beta = (1.0 - 0.5 * theta * ((1.0 + c) / s if c >= 0.0 else s / (1.0 - c))) / (theta * theta)
    # v = p - ½ Ω×p + β Ω×(Ω×p)
    cx, cy, cz = wy * pz - wz * py, wz * px - wx * pz, wx * py - wy * px
    dx, dy, dz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx
    return (
        wx, wy, wz,
        px - 0.5 * cx + beta * dx,
        py - 0.5 * cy + beta * dy,
        pz - 0.5 * cz + beta * dz,
    )


def se3_log(T: npt.ArrayLike) -> NDArray[np.float64]:
    """The twist ``(ω, v)`` with exp([V]) = T: the matrix logarithm of SE(3) as a 6-vector.

    Exact for rotations at and near π (the Ω² coefficient of G⁻¹ is 1/π² there; G⁻¹ is singular
    only at θ = 2π, which a logarithm never returns).

    Examples
    --------
    >>> se3_log([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 3], [0, 0, 0, 1]])
    array([1.57079633, 0.        , 0.        , 0.        , 2.35619449,
           2.35619449])
    """
    return np.array(_se3_log_floats(*np.asarray(T, dtype=float)[:3].ravel().tolist()))


def so3_log_many(R: npt.ArrayLike) -> NDArray[np.float64]:
    """Vectorised ``so3_log``: (N, 3, 3) rotations -> (N, 3) exponential coordinates, same branches."""
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    theta, a, s, c = _angles(R)
    f = np.where(theta < _SMALL_ANGLE, 0.5 + theta * theta / 12.0, 0.5 * theta / np.where(s > 0, s, 1.0))
    out = f[:, None] * a
    big = c < 0.0
    for n in np.flatnonzero(big):  # rotations past 90° take the scalar π-safe branch
        out[n] = so3_log(R[n])
    return out


def se3_log_many(T: npt.ArrayLike) -> NDArray[np.float64]:
    """Vectorised ``se3_log``: (N, 4, 4) transforms -> (N, 6) twists (ω, v)."""
    T = np.asarray(T, dtype=float).reshape(-1, 4, 4)
    w = so3_log_many(T[:, :3, :3])
    p = T[:, :3, 3]
    theta = np.sqrt(np.einsum("ij,ij->i", w, w))
    small = theta < _BETA_SERIES_ANGLE
    safe = np.where(small, 1.0, theta)
    beta = np.where(
        small,
        1.0 / 12.0 + theta * theta / 720.0,
        (1.0 - 0.5 * safe * np.cos(0.5 * safe) / np.sin(0.5 * safe)) / (safe * safe),
    )
    wxp = np.cross(w, p)
    v = p - 0.5 * wxp + beta[:, None] * np.cross(w, wxp)
    return np.concatenate((w, v), axis=1)


def relative_twists(T: npt.ArrayLike, dt: float) -> NDArray[np.float64]:
    """Feedforward twists ``log(T_i⁻¹ T_{i+1}) / dt`` of a pose sequence (N, 4, 4) -> (N-1, 6)."""
    T = np.asarray(T, dtype=float)
    R0, R1 = T[:-1, :3, :3], T[1:, :3, :3]
    D = np.zeros((len(T) - 1, 4, 4))
    # R0ᵀ R1 of every step as three broadcast products summed in order (no fused multiply-add, as
    # matmul's BLAS may use): bit for bit the einsum "nji,njk->nik" it replaced on every results
    # task, in half its time (0.3 instead of 0.6 ms for a 2,100-step reference)
    D[:, :3, :3] = (R0[:, 0, :, None] * R1[:, 0, None, :] + R0[:, 1, :, None] * R1[:, 1, None, :]
                    + R0[:, 2, :, None] * R1[:, 2, None, :])
    D[:, :3, 3] = np.einsum("nji,nj->ni", R0, T[1:, :3, 3] - T[:-1, :3, 3])
    D[:, 3, 3] = 1.0
    return se3_log_many(D) / dt


def se3_exp(V: npt.ArrayLike) -> NDArray[np.float64]:
    """The transform exp([V]) of a twist ``V = (ω, v)`` (unnormalised: time already folded in).

    Examples
    --------
    >>> se3_exp([np.pi / 2, 0, 0, 0, 2.35619449, 2.35619449]).round(6) + 0.0
    array([[ 1.,  0.,  0.,  0.],
           [ 0.,  0., -1.,  0.],
           [ 0.,  1.,  0.,  3.],
           [ 0.,  0.,  0.,  1.]])
    """
    V = np.asarray(V, dtype=float)
    w, v = V[:3], V[3:]
    theta2 = float(w @ w)
    W = skew(w)
    if theta2 < _SMALL_ANGLE**2:
        b = 0.5 - theta2 / 24.0
        c = 1.0 / 6.0 - theta2 / 120.0
    else:
        theta = math.sqrt(theta2)
        b = (1.0 - math.cos(theta)) / theta2
        c = (theta - math.sin(theta)) / (theta2 * theta)
    T = np.eye(4)
    T[:3, :3] = so3_exp(w)
    T[:3, 3] = v + b * (W @ v) + c * (W @ (W @ v))
    return T


def se3_inv(T: npt.ArrayLike) -> NDArray[np.float64]:
    """Inverse of a rigid transform, using Rᵀ (no general matrix inverse)."""
    T = np.asarray(T, dtype=float)
    Ti = np.eye(4)
    Rt = T[:3, :3].T
    Ti[:3, :3] = Rt
    Ti[:3, 3] = -Rt @ T[:3, 3]
    return Ti


def adjoint(T: npt.ArrayLike) -> NDArray[np.float64]:
    """The 6×6 adjoint [Ad_T] = [[R, 0], [[p]R, R]] acting on twists (ω, v)."""
    T = np.asarray(T, dtype=float)
    R, p = T[:3, :3], T[:3, 3]
    Ad = np.zeros((6, 6))
    Ad[:3, :3] = R
    Ad[3:, 3:] = R
    Ad[3:, :3] = skew(p) @ R
    return Ad
