"""The float kernels of milestone 3 that the control loop runs (private: ``feedback_control`` is the
readable, public face; tests hold the two together).

At this size a numpy call costs more than the arithmetic it does, so the loop's fixed inputs are
gathered once in a ``ControlConstants`` and each step runs ``feedback_floats`` (Eq. 13.37 on floats)
and ``speeds_floats`` (``(u, θ̇) = J_e⁺ V`` with weights, joint limits, null motion and scaling).  The
pseudoinverse is solved in the arm-plane frame A, where J_e is sparse (``youbot.ArmFrame``), by an
LDLᵀ factorisation of the 6×6 weighted Gram matrix ``G = J S² Jᵀ`` written out on floats (no BLAS:
results are the same on every machine); only when ``G`` may have an eigenvalue below the tolerance
does numpy's eigen-decomposition decide which directions to drop.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import cos, remainder, sin, tau
from operator import truediv

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .lie import _se3_log_floats
from .manipulability import singularity_rate, singularity_step
from .youbot import H0, WHEEL_TO_SPEED, WHEEL_TO_YAW, JointLimits, outside_limits_floats

__all__ = [
    "SV_TOLERANCE", "Gain", "NO_GAIN", "gain_matrix", "gain_diagonal", "gain_entries", "feedback_floats",
    "weight_scale", "ControlConstants", "null_motion_floats", "truncated_gram_inverse", "speeds_floats",
]

#: Singular values below this are treated as zero by the pseudoinverse.  It applies to the Jacobian
#: the pseudoinverse inverts: J_e itself without weights, J_e S (S = diag(w)^-½) with them.  Away from
#: the arm's singularities the smallest singular values are 0.017-0.025 for J_e and 0.005-0.014 for
#: J_e S at the default weights (the default task's run), the chassis directions (a wheel radian moves
#: {e} by about r/4 = 0.012 m); 1e-3 keeps those and drops only directions that would need more than
#: ~1000 rad/s of wheel or joint speed per unit of (weighted) twist.
SV_TOLERANCE = 1e-3


#: A gain as the kernels use it, one form for every gain: its diagonal (6 floats) and its nonzero
#: off-diagonal entries ``(row, column, value)`` — none for a scalar, diagonal or zero gain.
Gain = tuple[tuple[float, ...], tuple[tuple[int, int, float], ...]]


def gain_matrix(K: float | npt.ArrayLike) -> NDArray[np.float64]:
    """A 6×6 gain from a scalar, a 6-vector (the diagonal) or a 6×6 matrix.

    Example Input: ``gain_matrix(2.0)``
    Output: ``2 * np.eye(6)``
    """
    K = np.asarray(K, dtype=float)
    if K.ndim == 0:
        return float(K) * np.eye(6)
    if K.shape == (6,):
        return np.diag(K)
    if K.shape == (6, 6):
        return K.copy()
    raise ValueError(f"a gain must be a scalar, 6 values or a 6x6 matrix, not shape {K.shape}")


def gain_diagonal(K: float | npt.ArrayLike) -> NDArray[np.float64] | None:
    """The diagonal of a gain if it is diagonal (every off-diagonal entry exactly zero), else None.

    Example Input: ``gain_diagonal([1, 1, 1, 2, 2, 2])``
    Output: ``[1, 1, 1, 2, 2, 2]``; ``gain_diagonal(np.ones((6, 6)))`` is None.
    """
    M = gain_matrix(K)
    d = np.diag(M)
    return d.copy() if np.array_equal(M, np.diag(d)) else None


#: The zero gain, one object: the kernels skip its terms (``Ki is NO_GAIN``).
NO_GAIN: Gain = ((0.0,) * 6, ())


def gain_entries(K: float | npt.ArrayLike) -> Gain:
    """The ``Gain`` of a scalar, 6-vector or 6×6 gain: ``(diagonal, off-diagonal entries (i, j, K_ij))``;
    ``NO_GAIN`` itself for a zero gain."""
    M = gain_matrix(K)
    if not M.any():
        return NO_GAIN
    off = M - np.diag(np.diag(M))
    return tuple(np.diag(M).tolist()), tuple((int(i), int(j), float(M[i, j])) for i, j in zip(*np.nonzero(off)))


# --- Eq. 13.37 on floats ------------------------------------------------------------------------


def feedback_floats(
    X: tuple[tuple[float, ...], ...],
    Xd: list[float],
    Vd: list[float] | None,
    Kp: Gain,
    Ki: Gain,
    dt: float,
    integral: list[float] | None,
) -> tuple[list[float], tuple[float, ...], list[float] | None]:
    """The kernel of ``feedback_control`` on floats: the top three rows of X (nested sequences of 4,
    as ``youbot.pose_floats``), X_d as the first 12 values of its reference row (r11, r12, ..., r33,
    px, py, pz: Milestone 2's CSV layout, so the loop reads the reference without reshaping it), the
    feedforward twist ``Vd`` (None: no feedforward term), gains as ``gain_entries``, and ∫X_err dt
    before the step.  Returns ``(V, Xerr, integral)``.

    ``integral`` None means "not kept": without an integral gain nothing reads ∫X_err, so the loop
    passes None and saves its update (six multiply-adds a step); it comes back None.  A nonzero
    ``Ki`` needs it.
    """
    (a00, a01, a02, ax), (a10, a11, a12, ay), (a20, a21, a22, az) = X
    b00, b01, b02, b10, b11, b12, b20, b21, b22, bx, by, bz = Xd
    # E = X⁻¹ X_d = [R_Xᵀ R_d, R_Xᵀ (p_d - p_X)]
    dx, dy, dz = bx - ax, by - ay, bz - az
    e00, e01 = a00 * b00 + a10 * b10 + a20 * b20, a00 * b01 + a10 * b11 + a20 * b21
    e02 = a00 * b02 + a10 * b12 + a20 * b22
    e10, e11 = a01 * b00 + a11 * b10 + a21 * b20, a01 * b01 + a11 * b11 + a21 * b21
    e12 = a01 * b02 + a11 * b12 + a21 * b22
    e20, e21 = a02 * b00 + a12 * b10 + a22 * b20, a02 * b01 + a12 * b11 + a22 * b21
    e22 = a02 * b02 + a12 * b12 + a22 * b22
    px, py, pz = a00 * dx + a10 * dy + a20 * dz, a01 * dx + a11 * dy + a21 * dz, a02 * dx + a12 * dy + a22 * dz
    Xerr = _se3_log_floats(e00, e01, e02, px, e10, e11, e12, py, e20, e21, e22, pz)
    e0, e1, e2, e3, e4, e5 = Xerr
    (p0, p1, p2, p3, p4, p5), p_off = Kp
    if Vd is None:
        V = [p0 * e0, p1 * e1, p2 * e2, p3 * e3, p4 * e4, p5 * e5]
    else:  # feedforward [Ad_E] V_d = (R ω, p × (R ω) + R v), plus K_p X_err
        w0, w1, w2, v0, v1, v2 = Vd
        f0, f1, f2 = e00 * w0 + e01 * w1 + e02 * w2, e10 * w0 + e11 * w1 + e12 * w2, e20 * w0 + e21 * w1 + e22 * w2
        V = [f0 + p0 * e0, f1 + p1 * e1, f2 + p2 * e2,
             py * f2 - pz * f1 + e00 * v0 + e01 * v1 + e02 * v2 + p3 * e3,
             pz * f0 - px * f2 + e10 * v0 + e11 * v1 + e12 * v2 + p4 * e4,
             px * f1 - py * f0 + e20 * v0 + e21 * v1 + e22 * v2 + p5 * e5]
    if integral is None:
        new_integral = None
    else:
        i0, i1, i2, i3, i4, i5 = integral
        new_integral = [i0 + e0 * dt, i1 + e1 * dt, i2 + e2 * dt, i3 + e3 * dt, i4 + e4 * dt, i5 + e5 * dt]
    for i, j, k in p_off:  # full gains: the off-diagonal part
        V[i] += k * Xerr[j]
    if Ki is not NO_GAIN:  # + K_i ∫X_err dt (skipped, not multiplied by zero, for the zero gain)
        (k0, k1, k2, k3, k4, k5), k_off = Ki
        i0, i1, i2, i3, i4, i5 = new_integral
        V[0] += k0 * i0
        V[1] += k1 * i1
        V[2] += k2 * i2
        V[3] += k3 * i3
        V[4] += k4 * i4
        V[5] += k5 * i5
        for i, j, k in k_off:
            V[i] += k * new_integral[j]
    return V, Xerr, new_integral


# --- the fixed inputs of the speed computation and the loop -------------------------------------


def weight_scale(weights: npt.ArrayLike | None) -> NDArray[np.float64]:
    """Column scale S = diag(w)^-½ of the weighted pseudoinverse (ones for no weights)."""
    if weights is None:
        return np.ones(9)
    w = np.asarray(weights, dtype=float)
    if w.shape != (9,) or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise ValueError("weights must be 9 positive numbers (4 wheels, 5 joints)")
    return 1.0 / np.sqrt(w)


@dataclass(frozen=True, slots=True)
class ControlConstants:
    """The control loop's fixed inputs, built once (``ControlConstants.make``) and shared by every step.

    ``dt`` control step [s]; ``Kp``, ``Ki`` gains (``gain_entries``); ``feedforward`` whether V has
    the ``[Ad_{X⁻¹X_d}] V_d`` term; ``s2`` the nine squared column scales S² = 1/w of the weighted
    pseudoinverse; ``wheel_gram`` F S_w² Fᵀ, the chassis part of the Gram matrix, as
    ``(k00, k01, k02, k11, k12)`` (its k22 equals k11 for any wheel weights: F's last two rows have
    entries ±r/4); ``tol2`` the squared singular-value tolerance; ``lower``/``upper`` the joint
    limits (None: off); ``max_speed`` the nine speed limits (None: off); ``posture`` the nominal
    J1..J5 of the null-space term and ``posture_gain`` its gain [1/s] (also the gain toward a
    configuration target; 0: no null motion); ``singularity_gain`` the gain [1/s] of the null-space term
    that keeps the elbow away from straight (``manipulability``; 0: off); ``midpoint`` whether the
    loop evaluates J_e at each step's predicted midpoint (``simulation.control_step_floats``) and
    ``half_dt`` ½Δt for it; ``max_speed2`` the squared speed limits (these two derived, not passed).
    """

    dt: float
    Kp: Gain
    Ki: Gain
    feedforward: bool
    s2: tuple[float, ...]
    wheel_gram: tuple[float, ...]
    tol2: float
    lower: tuple[float, ...] | None
    upper: tuple[float, ...] | None
    max_speed: tuple[float, ...] | None
    posture: tuple[float, ...] | None
    posture_gain: float
    singularity_gain: float = 0.0
    midpoint: bool = True
    half_dt: float = field(init=False)  # derived from dt and max_speed (__post_init__), never passed
    max_speed2: tuple[float, ...] | None = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "half_dt", 0.5 * self.dt)
        object.__setattr__(self, "max_speed2", None if self.max_speed is None else tuple(m * m for m in self.max_speed))

    @classmethod
    def make(
        cls,
        *,
        dt: float,
        Kp: float | npt.ArrayLike = 0.0,
        Ki: float | npt.ArrayLike = 0.0,
        feedforward: bool = True,
        weights: npt.ArrayLike | None = None,
        tolerance: float = SV_TOLERANCE,
        joint_limits: JointLimits | None = None,
        max_speed: float | npt.ArrayLike | None = None,
        posture: npt.ArrayLike | None = None,
        posture_gain: float = 0.0,
        singularity_gain: float = 0.0,
        midpoint: bool = True,
    ) -> ControlConstants:
        """Build the constants from the public parameters (see ``commanded_speeds``)."""
        S = weight_scale(weights)
        s2 = S * S
        a0, a1, a2, a3 = s2[:4].tolist()
        # F S_w² Fᵀ entry by entry (F's rows are g(-1, 1, 1, -1), r/4 (1, 1, 1, 1), r/4 (-1, 1, -1, 1)):
        # with equal wheel weights its off-diagonal entries are exactly zero
        g, r4 = WHEEL_TO_YAW, WHEEL_TO_SPEED
        wheel_gram = (g * g * (a0 + a1 + a2 + a3), g * r4 * (-a0 + a1 + a2 - a3), g * r4 * (a0 + a1 - a2 - a3),
                      r4 * r4 * (a0 + a1 + a2 + a3), r4 * r4 * (-a0 + a1 - a2 + a3))
        lower = upper = None
        if joint_limits is not None:
            lower = tuple(np.asarray(joint_limits.lower, dtype=float).tolist())
            upper = tuple(np.asarray(joint_limits.upper, dtype=float).tolist())
        speed = None
        if max_speed is not None:
            speed = tuple(np.broadcast_to(np.asarray(max_speed, dtype=float), (9,)).tolist())
        return cls(
            dt=float(dt), Kp=gain_entries(Kp), Ki=gain_entries(Ki), feedforward=bool(feedforward),
            s2=tuple(s2.tolist()),
            wheel_gram=wheel_gram,
            tol2=float(tolerance) ** 2, lower=lower, upper=upper, max_speed=speed,
            posture=None if posture is None or posture_gain == 0.0 else tuple(np.asarray(posture, float).tolist()),
            posture_gain=float(posture_gain),
            singularity_gain=float(singularity_gain),
            midpoint=bool(midpoint),
        )


_NO_RATE = (0.0,) * 8


def null_motion_floats(c: ControlConstants, cfg: list[float], target: list[float] | None) -> list[float] | None:
    """The null-space motion n (9 speeds) of one step: toward ``target`` (φ, x, y, J1..J5) if given
    (16 values: followed by the planned rates, added as a feedforward), else the arm toward
    ``c.posture`` (wheels 0); None when there is nothing to pull toward.

    The chassis part asks for the wheel speeds ``H(0) V_b`` of the body twist that moves (φ, x, y)
    by ``posture_gain`` × its distance to the target per second (H(0) = F⁺, Eq. 13.33).
    """
    g = c.posture_gain
    if target is None:
        if c.posture is None:
            return None
        p1, p2, p3, p4, p5 = c.posture
        t1, t2, t3, t4, t5 = cfg[3:8]
        return [0.0, 0.0, 0.0, 0.0, g * (p1 - t1), g * (p2 - t2), g * (p3 - t3), g * (p4 - t4), g * (p5 - t5)]
    if g == 0.0:
        return None
    phi = cfg[0]
    cs, sn = cos(phi), sin(phi)
    # a target of 16 values also carries the planned rates (φ̇, ẋ, ẏ, θ̇1..θ̇5): a feedforward, so the
    # configuration follows a moving plan instead of lagging it by rate / posture_gain
    rate = target[8:16] if len(target) == 16 else _NO_RATE
    # a heading is the same a full turn later: pull through the smaller angle (a lift may end with φ
    # several turns from a planner's wrapped value)
    wz = rate[0] + g * remainder(target[0] - phi, tau)
    ex, ey = rate[1] + g * (target[1] - cfg[1]), rate[2] + g * (target[2] - cfg[2])
    vb = (wz, cs * ex + sn * ey, -sn * ex + cs * ey)  # the {s}-frame velocity in {b}
    wheels = [h0 * vb[0] + h1 * vb[1] + h2 * vb[2] for h0, h1, h2 in H0]
    return wheels + [r + g * (p - t) for r, p, t in zip(rate[3:8], target[3:8], cfg[3:8])]


_NO_LIMITS = ((0.0,) * 5, (0.0,) * 5)  # placeholders when the joint limits are off (never compared)


# --- the pseudoinverse and the commanded speeds on floats -------------------------------------


def truncated_gram_inverse(G: NDArray[np.float64], tol2: float) -> NDArray[np.float64]:
    """``G⁺`` of a symmetric positive semi-definite Gram matrix ``G = J Jᵀ`` with its eigenvalues
    (σ² of J) at or below ``tol2`` dropped: ``U diag(1/σ²) Uᵀ`` over the kept ones."""
    lam, U = np.linalg.eigh(G)
    inv = np.where(lam > tol2, 1.0 / np.maximum(lam, tol2), 0.0)
    return (U * inv) @ U.T


def _gram_solve_floats(g: tuple[float, ...], b: list[float], tol2: float) -> list[float]:
    """``y = G⁺ b`` for the weighted Gram matrix ``G = J_A S² J_Aᵀ`` in the arm-plane frame A.

    ``g`` holds G's 13 structural nonzeros ``(g00, g02, g11, g13, g15, g22, g23, g24, g33, g34, g35,
    g44, g55)`` (indices ωx, ωy, ωz, vx, vy, vz).  In the elimination order (ωx, ωy, vz, ωz, vy, vx)
    G's LDLᵀ factor has no fill-in, so the factorisation is a dozen lines of arithmetic.

    Exactness: when every pivot d is positive G is positive definite, G⁻¹ = L⁻ᵀD⁻¹L⁻¹ too, and
    ``tr G⁻¹ = Σ_i ‖row i of L⁻¹‖² / d_i`` bounds its largest eigenvalue 1/λ_min(G); if it is below
    1/tol2, no singular value of J_A S is below the tolerance and ``G⁻¹ b`` is the truncated
    pseudoinverse's answer.  Otherwise (a singular or nearly singular G, e.g. the four wheel columns
    frozen: rank ≤ 5) the eigen-decomposition drops the directions below the tolerance.

    One right-hand side per call: a step that needs two (the singularity term's push, only with the
    elbow near straight) factors twice, so that the other steps do not pay for a loop over
    right-hand sides (~0.3 µs a step; a push step pays 1-2 µs for its second factorisation).
    """
    g00, g02, g11, g13, g15, g22, g23, g24, g33, g34, g35, g44, g55 = g
    d0, d1 = g00, g11
    if d0 > 0.0 and d1 > 0.0:
        l20, l31, l51 = g02 / d0, g13 / d1, g15 / d1
        d5 = g55 - l51 * g15
        d2 = g22 - l20 * g02
        if d5 > 0.0 and d2 > 0.0:
            l35, l32, l42 = (g35 - l31 * g15) / d5, g23 / d2, g24 / d2
            d4 = g44 - l42 * g24
            if d4 > 0.0:
                l34 = (g34 - l32 * g24) / d4
                d3 = g33 - l31 * g13 - l35 * l35 * d5 - l32 * g23 - l34 * l34 * d4
                if d3 > 0.0:
                    r0, r1, r2, r3, r4, r5 = 1.0 / d0, 1.0 / d1, 1.0 / d2, 1.0 / d3, 1.0 / d4, 1.0 / d5
                    # L⁻¹'s off-diagonal entries (its rows follow the elimination tree 0-2-4-3, 1-5-3)
                    # are -l20, -l51, -l42, l42 l20, -l34, -l35 and the three below, up to sign
                    # (only their squares enter the trace)
                    m40 = l42 * l20
                    m32, m31, m30 = l32 - l34 * l42, l31 - l35 * l51, l34 * m40 - l32 * l20
                    trace = (r0 + r1 + (1.0 + l51 * l51) * r5 + (1.0 + l20 * l20) * r2
                             + (1.0 + l42 * l42 + m40 * m40) * r4
                             + (1.0 + l34 * l34 + m32 * m32 + l35 * l35 + m31 * m31 + m30 * m30) * r3)
                    if trace * tol2 < 1.0:
                        b0, b1, b2, b3, b4, b5 = b
                        z5 = b5 - l51 * b1
                        z2 = b2 - l20 * b0
                        z4 = b4 - l42 * z2
                        y3 = (b3 - l31 * b1 - l35 * z5 - l32 * z2 - l34 * z4) * r3
                        y4 = z4 * r4 - l34 * y3
                        y2 = z2 * r2 - l42 * y4 - l32 * y3
                        y5 = z5 * r5 - l35 * y3
                        return [b0 * r0 - l20 * y2, b1 * r1 - l51 * y5 - l31 * y3, y2, y3, y4, y5]
    G = np.zeros((6, 6))
    G[0, 0], G[1, 1], G[2, 2], G[3, 3], G[4, 4], G[5, 5] = g00, g11, g22, g33, g44, g55
    for i, j, v in ((0, 2, g02), (1, 3, g13), (1, 5, g15), (2, 3, g23), (2, 4, g24), (3, 4, g34), (3, 5, g35)):
        G[i, j] = G[j, i] = v
    return (truncated_gram_inverse(G, tol2) @ np.array(b)).tolist()


def speeds_floats(
    c: ControlConstants,
    theta: list[float],
    arm: tuple[float, ...],
    V: list[float],
    null: list[float] | None,
    base_still: bool,
) -> tuple[list[float], bool, bool]:
    """The kernel of ``commanded_speeds``: ``(q̇, limited, scaled)`` for the twist ``V`` (in {e}).

    ``theta`` is J1..J5, ``arm`` from ``youbot.arm_floats`` (the fields of ``youbot.ArmFrame``, unpacked
    below under their names), ``null`` the null-space motion
    (9 speeds or None), ``base_still`` freezes the four wheels.  ``limited`` says a joint-limit column
    was zeroed, ``scaled`` that the speeds were scaled down to ``c.max_speed``.

    Weighted pseudoinverse: minimise Σ wᵢ q̇ᵢ² subject to J q̇ = V, i.e. q̇ = S (J S)⁺ V with
    S = diag(w)^-½ (frozen or limit-blocked columns get S = 0), plus the null motion:
    ``q̇ = S² J_Aᵀ G⁺ (V_A - J_A n) + n``, all in the arm-plane frame A (``_gram_solve_floats``).
    """
    # A's axes in {e}: x_A = (xa0, xa1, xa2), y_A = (ya0, ya1, 0), z_A = (za0, za1, za2); J5's axis in A is
    # (xa2, 0, za2)
    xa0, xa1, xa2, ya0, ya1, za0, za1, za2, dx, dy, c1, s1, radius, dr2, dz2, dr3, dz3, dr4, dz4 = arm
    w0, w1, w2, v0, v1, v2 = V
    # V in A: R_Ae V (the rows of R_Ae are A's axes in {e})
    b0, b1, b2 = xa0 * w0 + xa1 * w1 + xa2 * w2, ya0 * w0 + ya1 * w1, za0 * w0 + za1 * w1 + za2 * w2
    b3, b4, b5 = xa0 * v0 + xa1 * v1 + xa2 * v2, ya0 * v0 + ya1 * v1, za0 * v0 + za1 * v1 + za2 * v2
    if base_still:
        k00 = k23 = k24 = k33 = k34 = k44 = 0.0
        if null is not None:
            null = [0.0, 0.0, 0.0, 0.0] + null[4:]
    else:
        # chassis part of G: P K Pᵀ, P's rows ωz (1, 0, 0), vx (-dy, c1, s1), vy (dx, -s1, c1), K = F S_w² Fᵀ;
        # K's (1, 1) and (2, 2) entries are equal, and with equal wheel weights K is diagonal
        k00, k01, k02, k11, k12 = c.wheel_gram
        k23, k24 = -dy * k00, dx * k00
        k33, k34, k44 = k11 - dy * k23, -dy * k24, k11 + dx * k24
        if k01 or k02 or k12:  # unequal wheel weights
            m, mp, cs2 = c1 * k01 + s1 * k02, c1 * k02 - s1 * k01, 2.0 * c1 * s1 * k12
            k23, k24 = k23 + m, k24 + mp
            k33 += cs2 - 2.0 * dy * m
            k44 += 2.0 * dx * mp - cs2
            k34 += dx * m - dy * mp + (c1 * c1 - s1 * s1) * k12
    if null is None:
        n0 = n1 = n2 = n3 = n4 = n5 = n6 = n7 = n8 = 0.0
        rhs = [b0, b1, b2, b3, b4, b5]
    else:
        n0, n1, n2, n3, n4, n5, n6, n7, n8 = null
        if n0 or n1 or n2 or n3:  # the chassis twist F n_w, seen at {e} through P
            tw = WHEEL_TO_YAW * (-n0 + n1 + n2 - n3)
            tx = WHEEL_TO_SPEED * (n0 + n1 + n2 + n3)
            ty = WHEEL_TO_SPEED * (-n0 + n1 - n2 + n3)
            b2 -= tw
            b3 -= -dy * tw + c1 * tx + s1 * ty
            b4 -= dx * tw - s1 * tx + c1 * ty
    aw0, aw1, aw2, aw3, a1, a2, a3, a4, a5 = c.s2
    lo0, lo1, lo2, lo3, lo4 = c.lower or _NO_LIMITS[0]
    hi0, hi1, hi2, hi3, hi4 = c.upper or _NO_LIMITS[1]
    t0, t1, t2, t3, t4 = theta
    dt = c.dt
    limited = scaled = False
    # The singularity term (manipulability.py): active only with the elbow near straight; None here
    # leaves every step of the loop exactly as without it.
    rate = singularity_rate(t2, c.singularity_gain) if c.singularity_gain else None
    while True:  # each pass blocks at least one more of the five joints: at most 6 passes
        if null is not None:  # V_A - J_A n for the arm's part of n (columns in A: see youbot.arm_floats)
            rhs = [b0 - xa2 * n8, b1 + (n5 + n6 + n7), b2 - (n4 + za2 * n8),
                   b3 + (dz2 * n5 + dz3 * n6 + dz4 * n7), b4 - radius * n4, b5 - (dr2 * n5 + dr3 * n6 + dr4 * n7)]
        ad2, ad3, ad4, ar2, ar3, ar4 = a2 * dz2, a3 * dz3, a4 * dz4, a2 * dr2, a3 * dr3, a4 * dr4
        a5w = a5 * xa2
        gram = (
            a5w * xa2, a5w * za2, a2 + a3 + a4, ad2 + ad3 + ad4, -(ar2 + ar3 + ar4),
            k00 + a1 + a5 * za2 * za2, k23, k24 + a1 * radius, k33 + ad2 * dz2 + ad3 * dz3 + ad4 * dz4, k34,
            -(ad2 * dr2 + ad3 * dr3 + ad4 * dr4), k44 + a1 * radius * radius, ar2 * dr2 + ar3 * dr3 + ar4 * dr4,
        )
        push = rate is not None and a3 > 0.0
        if push:  # also solve for z = e₃ - S (J S)⁺ J e₃, a unit θ3 push less what would move {e}
            p0, p1, p2, p3, p4, p5 = _gram_solve_floats(gram, [0.0, 1.0, 0.0, dz3, 0.0, -dr3], c.tol2)  # -J_A e₃
        y0, y1, y2, y3, y4, y5 = _gram_solve_floats(gram, rhs, c.tol2)
        # q̇ = S² J_Aᵀ y + n
        if base_still:
            u0 = u1 = u2 = u3 = 0.0
        else:
            # wheel j: S_j² F[:, j] · Pᵀ y, F's columns being (∓g, r/4, ∓r/4) in the signs of F
            f0 = WHEEL_TO_YAW * (y2 - dy * y3 + dx * y4)
            f1, f2 = WHEEL_TO_SPEED * (c1 * y3 - s1 * y4), WHEEL_TO_SPEED * (s1 * y3 + c1 * y4)
            u0 = aw0 * (f1 - f0 - f2) + n0
            u1 = aw1 * (f0 + f1 + f2) + n1
            u2 = aw2 * (f0 + f1 - f2) + n2
            u3 = aw3 * (f1 - f0 + f2) + n3
        q1 = a1 * (y2 + radius * y4) + n4
        q2 = a2 * (dr2 * y5 - dz2 * y3 - y1) + n5
        q3 = a3 * (dr3 * y5 - dz3 * y3 - y1) + n6
        q4 = a4 * (dr4 * y5 - dz4 * y3 - y1) + n7
        q5 = a5 * (xa2 * y0 + za2 * y2) + n8
        qdot = [u0, u1, u2, u3, q1, q2, q3, q4, q5]
        if push:  # z = S² J_Aᵀ p + e₃, as q̇ from y above
            if base_still:
                z = [0.0, 0.0, 0.0, 0.0]
            else:
                f0 = WHEEL_TO_YAW * (p2 - dy * p3 + dx * p4)
                f1, f2 = WHEEL_TO_SPEED * (c1 * p3 - s1 * p4), WHEEL_TO_SPEED * (s1 * p3 + c1 * p4)
                z = [aw0 * (f1 - f0 - f2), aw1 * (f0 + f1 + f2), aw2 * (f0 + f1 - f2), aw3 * (f1 - f0 + f2)]
            z += [a1 * (p2 + radius * p4), a2 * (dr2 * p5 - dz2 * p3 - p1), a3 * (dr3 * p5 - dz3 * p3 - p1) + 1.0,
                  a4 * (dr4 * p5 - dz4 * p3 - p1), a5 * (xa2 * p0 + za2 * p2)]
            beta = singularity_step(rate, q3, z[6])
            if beta:
                qdot = [q + beta * zi for q, zi in zip(qdot, z)]
                u0, u1, u2, u3, q1, q2, q3, q4, q5 = qdot
        if c.max_speed is not None:
            # every |q̇ᵢ| <= its limit mᵢ, tested as q̇ᵢ² <= mᵢ² (rounding is monotonic, so a speed within
            # its limit always passes; one above it by less than an ulp may pass too)
            m0, m1, m2, m3, m4, m5, m6, m7, m8 = c.max_speed2
            if not (q1 * q1 <= m4 and q2 * q2 <= m5 and q3 * q3 <= m6 and q4 * q4 <= m7 and q5 * q5 <= m8
                    and u0 * u0 <= m0 and u1 * u1 <= m1 and u2 * u2 <= m2 and u3 * u3 <= m3):
                ratio = max(map(truediv, map(abs, qdot), c.max_speed))  # > 1
                qdot = [q / ratio for q in qdot]  # scale all alike: the twist keeps its direction
                _, _, _, _, q1, q2, q3, q4, q5 = qdot
                scaled = True
        if c.lower is None or (lo0 <= t0 + q1 * dt <= hi0 and lo1 <= t1 + q2 * dt <= hi1 and lo2 <= t2 + q3 * dt
                               <= hi2 and lo3 <= t3 + q4 * dt <= hi3 and lo4 <= t4 + q5 * dt <= hi4):
            break  # (the common case, tested first: every joint stays inside its limits)
        # The course's method: a joint whose next step would leave (or go further outside) its limits
        # has its column zeroed and the rest re-solve.
        over = outside_limits_floats(theta, c.lower, c.upper, qdot[4:], dt)
        if not over:
            break
        s2 = [a1, a2, a3, a4, a5]
        for j in over:
            s2[j] = 0.0
        a1, a2, a3, a4, a5 = s2
        if null is not None:  # the blocked joints' null motion goes too
            n4, n5, n6, n7, n8 = (0.0 if j in over else n for j, n in enumerate((n4, n5, n6, n7, n8)))
        limited = True
    return qdot, limited, scaled
