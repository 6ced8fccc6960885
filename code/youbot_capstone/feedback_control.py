"""Milestone 3: feedforward + PI task-space control and the commanded wheel/joint speeds (pure).

``feedback_control`` is Eq. (13.37) of Modern Robotics,

    V(t) = [Ad_{X⁻¹X_d}] V_d(t) + K_p X_err(t) + K_i ∫ X_err dt,

with ``[X_err] = log(X⁻¹X_d)`` and ``[V_d] = log(X_d⁻¹ X_d,next) / Δt``.  ``commanded_speeds`` turns
the twist into ``(u, θ̇) = J_e⁺(θ) V`` through a singular-value-truncated pseudoinverse, optionally
weighted, with the course's joint-limit column zeroing, a null-space posture term and a uniform speed
scaling.  Nothing here keeps state: the integral goes in and comes out.

Each public function is a thin wrapper over a kernel on plain lists (``feedback_lists``,
``speeds_lists``) that the control loop calls directly: at this size a numpy call costs more than
the arithmetic it does, and the loop's cost per step is what the benchmark measures.
"""

from __future__ import annotations

from operator import truediv
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .lie import _adjoint_apply, _inv_mul, _se3_log_floats
from .youbot import JointLimits, kinematics_rows

__all__ = [
    "FeedbackResult",
    "feedback_control",
    "feedback_lists",
    "feedforward_twist",
    "gain_matrix",
    "gain_rows",
    "commanded_speeds",
    "speeds_lists",
    "truncated_pinv",
    "weight_scale",
    "SV_TOLERANCE",
]

#: Singular values below this are treated as zero by the pseudoinverse.  It applies to the Jacobian
#: the pseudoinverse inverts: J_e itself without weights, J_e S (S = diag(w)^-½) with them.  Away from
#: the arm's singularities the smallest singular values are 0.017-0.025 for J_e and 0.005-0.014 for
#: J_e S at the default weights (the default task's run), the chassis directions (a wheel radian moves
#: {e} by about r/4 = 0.012 m); 1e-3 keeps those and drops only directions that would need more than
#: ~1000 rad/s of wheel or joint speed per unit of (weighted) twist.
SV_TOLERANCE = 1e-3


class FeedbackResult(NamedTuple):
    """Output of ``feedback_control``."""

    V: NDArray[np.float64]  #: commanded end-effector twist in {e}, shape (6,)
    Xerr: NDArray[np.float64]  #: error twist (ω, v) taking X to X_d in unit time, shape (6,)
    integral: NDArray[np.float64]  #: ∫X_err dt including this step, shape (6,)


# --- gains -------------------------------------------------------------------------------------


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


def gain_rows(K: float | npt.ArrayLike) -> list[float] | list[list[float]] | None:
    """A gain for ``feedback_lists``: None if zero, its 6 diagonal entries if diagonal, else its rows."""
    M = gain_matrix(K)
    if not M.any():
        return None
    if np.array_equal(M, np.diag(np.diag(M))):
        return np.diag(M).tolist()
    return M.tolist()


def _apply(K: list[float] | list[list[float]], x: list[float] | tuple[float, ...]) -> list[float]:
    if isinstance(K[0], float):
        return [k * v for k, v in zip(K, x)]
    return [sum(k * v for k, v in zip(row, x)) for row in K]


def _add(a: list[float], K: list[float] | list[list[float]] | None, x) -> list[float]:
    """a + K x (a unchanged when K is None, i.e. zero)."""
    if K is None:
        return a
    return [ai + bi for ai, bi in zip(a, _apply(K, x))]


# --- feedback control --------------------------------------------------------------------------


def _rows(T: npt.ArrayLike) -> list[list[float]]:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"a transform must be 4x4, not shape {T.shape}")
    return T.tolist()


def feedforward_twist(Xd: list[list[float]], Xd_next: list[list[float]], dt: float) -> list[float]:
    """V_d with [V_d] = log(X_d⁻¹ X_d,next) / Δt (``lie.relative_twists`` does a whole reference)."""
    inv_dt = 1.0 / dt
    return [c * inv_dt for c in _se3_log_floats(_inv_mul(Xd, Xd_next))]


def feedback_lists(
    X: list[list[float]],
    Xd: list[list[float]],
    Vd: list[float],
    Kp: list[float] | list[list[float]] | None,
    Ki: list[float] | list[list[float]] | None,
    dt: float,
    integral: list[float],
) -> tuple[list[float], tuple[float, ...], list[float]]:
    """The kernel of ``feedback_control``: transforms as nested lists (≥ 3 rows), the feedforward
    twist ``Vd`` (``feedforward_twist``), gains from ``gain_rows``.  Returns lists
    ``(V, Xerr, integral)``."""
    E = _inv_mul(X, Xd)  # X⁻¹ X_d
    Xerr = _se3_log_floats(E)
    new_integral = [a + e * dt for a, e in zip(integral, Xerr)]
    V = _adjoint_apply(E, Vd)  # feedforward [Ad_{X⁻¹X_d}] V_d
    V = _add(_add(V, Kp, Xerr), Ki, new_integral)
    return V, Xerr, new_integral


def feedback_control(
    X: npt.ArrayLike,
    Xd: npt.ArrayLike,
    Xd_next: npt.ArrayLike,
    Kp: float | npt.ArrayLike,
    Ki: float | npt.ArrayLike,
    dt: float,
    integral: npt.ArrayLike | None = None,
) -> FeedbackResult:
    """Feedforward-plus-PI task-space control, Eq. (13.37).

    Parameters
    ----------
    X : array-like, shape (4, 4)
        Actual end-effector configuration T_se.
    Xd, Xd_next : array-like, shape (4, 4)
        Reference configuration now and ``dt`` later.
    Kp, Ki : float, array-like of shape (6,) or (6, 6)
        Proportional and integral gains [1/s], [1/s²].
    dt : float
        Time between ``Xd`` and ``Xd_next`` [s].
    integral : array-like, shape (6,), optional
        ∫X_err dt before this step (zero if omitted).

    Returns
    -------
    FeedbackResult
        ``V`` (6,), ``Xerr`` (6,) and the updated ``integral`` (6,) = integral + Xerr·dt.

    Example Input (the course's Milestone 3 test)::

        Xd      = [[0, 0, 1, 0.5], [0, 1, 0, 0], [-1, 0, 0, 0.5], [0, 0, 0, 1]]
        Xd_next = [[0, 0, 1, 0.6], [0, 1, 0, 0], [-1, 0, 0, 0.3], [0, 0, 0, 1]]
        X       = end_effector_pose([0, 0, 0, 0, 0, 0.2, -1.6, 0])   # the page prints it to 3 decimals:
                  # [[0.170, 0, 0.985, 0.387], [0, 1, 0, 0], [-0.985, 0, 0.170, 0.570], [0, 0, 0, 1]]
        feedback_control(X, Xd, Xd_next, Kp=0, Ki=0, dt=0.01)

    Output: ``V = (0, 0, 0, 21.409, 0, 6.455)``, ``Xerr = (0, 0.171, 0, 0.080, 0, 0.107)``;
    with ``Kp = 1``: ``V = (0, 0.171, 0, 21.488, 0, 6.562)``.  (With the 3-decimal X instead,
    V = (0, 0, 0, 21.400, 0, 6.450): the page's values are those of the exact X.)
    """
    prior = [0.0] * 6 if integral is None else np.asarray(integral, dtype=float).reshape(6).tolist()
    Xd_rows = _rows(Xd)
    Vd = feedforward_twist(Xd_rows, _rows(Xd_next), dt)
    V, Xerr, new_integral = feedback_lists(_rows(X), Xd_rows, Vd, gain_rows(Kp), gain_rows(Ki), dt, prior)
    return FeedbackResult(V=np.array(V), Xerr=np.array(Xerr), integral=np.array(new_integral))


# --- pseudoinverse and commanded speeds --------------------------------------------------------


def truncated_pinv(J: npt.ArrayLike, tolerance: float = SV_TOLERANCE) -> NDArray[np.float64]:
    """Moore-Penrose pseudoinverse of J with singular values below ``tolerance`` treated as zero.

    For a wide J (6×n) it is computed from the eigen-decomposition of the 6×6 ``J Jᵀ``
    (eigenvalues σ²): ``J⁺ = Jᵀ U diag(1/σ²) Uᵀ`` over the kept σ — the same matrix as
    ``numpy.linalg.pinv`` with an absolute cut-off (tests compare them).
    """
    J = np.asarray(J, dtype=float)
    lam, U = np.linalg.eigh(J @ J.T)
    tol2 = tolerance * tolerance
    inv = np.where(lam > tol2, 1.0 / np.maximum(lam, tol2), 0.0)
    return J.T @ ((U * inv) @ U.T)


def _solve_truncated(Js: NDArray[np.float64], rhs: NDArray[np.float64], tol2: float) -> NDArray[np.float64]:
    """``Js⁺ rhs`` with singular values of Js below √tol2 dropped (eigenvalues of ``G = Js Jsᵀ``).

    Fast path: for G positive definite, G⁻¹ is too and its trace bounds its largest eigenvalue; if
    ``0 < tr G⁻¹ < 1/tol2`` every eigenvalue of G exceeds tol2, nothing is truncated and
    ``Jsᵀ G⁻¹ rhs`` is the pseudoinverse solution (G⁻¹ accurate to ~cond(G)·1e-16 ≤ 1e-9 there).
    For a singular G (e.g. four wheel columns frozen: rank ≤ 5) ``inv`` returns garbage of either
    sign and astronomically large: the lower bound matters (regression:
    ``tests/test_robust.py::test_base_still_keeps_the_wheels_still_in_segments_2_4_6_8``).
    Otherwise the eigen-decomposition decides which directions to drop.
    """
    G = Js @ Js.T
    try:
        Gi = np.linalg.inv(G)
        if 0.0 < Gi.trace() < 1.0 / tol2:
            return Js.T @ (Gi @ rhs)
    except np.linalg.LinAlgError:
        pass  # exactly singular: the eigen-decomposition handles it
    lam, U = np.linalg.eigh(G)
    inv = np.where(lam > tol2, 1.0 / np.maximum(lam, tol2), 0.0)
    return Js.T @ (U @ (inv * (U.T @ rhs)))


def weight_scale(weights: npt.ArrayLike | None) -> NDArray[np.float64]:
    """Column scale S = diag(w)^-½ of the weighted pseudoinverse (ones for no weights)."""
    if weights is None:
        return np.ones(9)
    w = np.asarray(weights, dtype=float)
    if w.shape != (9,) or not np.all(np.isfinite(w)) or np.any(w <= 0.0):
        raise ValueError("weights must be 9 positive numbers (4 wheels, 5 joints)")
    return 1.0 / np.sqrt(w)


def _limit_blocked(theta: list[float], qdot: list[float], lower: list[float], upper: list[float],
                   dt: float) -> list[int]:
    """Arm joints (0..4) whose next Euler step would leave, or go further outside, their limits."""
    out = []
    for j in range(5):
        v = qdot[4 + j]
        nxt = theta[j] + v * dt
        if (v < 0.0 and nxt < lower[j]) or (v > 0.0 and nxt > upper[j]):
            out.append(j)
    return out


def speeds_lists(
    J: NDArray[np.float64],
    theta: list[float],
    V: list[float],
    limits: tuple[list[float], list[float]] | None,
    dt: float,
    tol2: float,
    scale: NDArray[np.float64],
    max_speed: list[float] | None = None,
    null_motion: list[float] | None = None,
    frozen: NDArray[np.bool_] | None = None,
    info: list[int] | None = None,
) -> list[float]:
    """The kernel of ``commanded_speeds`` (see there); returns the 9 speeds as a list.

    ``limits`` is (lower, upper) as lists, ``tol2`` the squared singular-value tolerance, ``scale``
    from ``weight_scale``, ``frozen`` 9 booleans for wheels/joints kept still.  If ``info`` is a
    list of two ints, ``info[0]`` counts calls in which a joint-limit column was zeroed and
    ``info[1]`` calls whose speeds were scaled down to ``max_speed``.
    """
    # Weighted pseudoinverse: minimise Σ wᵢ q̇ᵢ² subject to J q̇ = V, i.e. q̇ = S (J S)⁺ V with
    # S = diag(w)^-½; frozen or limit-blocked columns get S = 0.
    S = scale if frozen is None else np.where(frozen, 0.0, scale)
    Vv = np.array(V)
    null = None
    if null_motion is not None:
        null = np.array(null_motion) if frozen is None else np.where(frozen, 0.0, null_motion)
    limited = scaled = False
    for _ in range(6):  # each pass blocks at least one more of the five joints, so 6 always suffice
        Js = J * S
        if null is None:
            qdot = (S * _solve_truncated(Js, Vv, tol2)).tolist()
        else:
            # q̇ = S Js⁺ (V - J n) + n: the desired motion n moves in J's null space, so it does not
            # disturb the end-effector twist (to first order).  n is zero on blocked columns.
            qdot = (S * _solve_truncated(Js, Vv - J @ null, tol2) + null).tolist()
        if max_speed is not None:
            ratio = max(map(truediv, map(abs, qdot), max_speed))
            if ratio > 1.0:
                qdot = [q / ratio for q in qdot]  # scale all alike: the twist keeps its direction
                scaled = True
        if limits is None:
            break
        over = _limit_blocked(theta, qdot, limits[0], limits[1], dt)
        if not over:
            break
        # The course's method: the offending joint's column goes to zero and the rest re-solve.
        cols = [4 + j for j in over]
        S = S.copy()
        S[cols] = 0.0
        if null is not None:
            null = null.copy()
            null[cols] = 0.0
        limited = True
    if info is not None:
        info[0] += limited
        info[1] += scaled
    return qdot


def commanded_speeds(
    config: npt.ArrayLike,
    V: npt.ArrayLike,
    joint_limits: JointLimits | None = None,
    *,
    dt: float = 0.01,
    tolerance: float = SV_TOLERANCE,
    weights: npt.ArrayLike | None = None,
    max_speed: float | npt.ArrayLike | None = None,
    null_motion: npt.ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Wheel and joint speeds ``(u, θ̇) = J_e⁺(θ) V`` for the end-effector twist ``V``.

    Parameters
    ----------
    config : array-like, shape (12,) or (13,)
        Robot configuration ``(φ, x, y, J1..J5, W1..W4[, gripper])``.
    V : array-like, shape (6,)
        Commanded end-effector twist in {e}.
    joint_limits : JointLimits or None
        ``None`` (default): unconstrained — this is how the course's test values are defined.
        Otherwise any arm joint that would leave its limits within ``dt`` has its Jacobian column set
        to zero and the speeds are recomputed (the course's testJointLimits method), repeatedly until
        none would.
    dt : float
        Step used to predict a limit violation [s].
    tolerance : float
        Singular values of J_e below this count as zero (see ``SV_TOLERANCE``).
    weights : array-like, shape (9,), optional
        Cost per unit speed² of each wheel/joint: the weighted pseudoinverse minimises Σ wᵢ q̇ᵢ².
        Larger weights on the arm make the chassis do more of the motion.
    max_speed : float or array-like of shape (9,), optional
        If any speed exceeds its limit, all nine are scaled down by the same factor.
    null_motion : array-like, shape (9,), optional
        A desired wheel/joint motion (e.g. toward a posture) added in the null space of J_e, so it
        does not disturb the end-effector twist to first order.

    Returns
    -------
    ndarray, shape (9,)
        ``(u1..u4, θ̇1..θ̇5)`` [rad/s].

    Example Input: the course's Milestone 3 test, configuration ``θ = (0, 0, 0.2, -1.6, 0)`` at the
    origin, ``V = (0, 0.171, 0, 21.488, 0, 6.562)``.
    Output: ``(157.5, 157.5, 157.5, 157.5, 0, -654.3, 1400.9, -746.8, 0)``.
    """
    cfg = np.asarray(config, dtype=float).ravel()
    _, J = kinematics_rows(cfg[:8].tolist())
    limits = None
    if joint_limits is not None:
        limits = (np.asarray(joint_limits.lower, float).tolist(), np.asarray(joint_limits.upper, float).tolist())
    speed = None
    if max_speed is not None:
        speed = np.broadcast_to(np.asarray(max_speed, dtype=float), (9,)).tolist()
    null = None if null_motion is None else np.asarray(null_motion, dtype=float).reshape(9).tolist()
    q = speeds_lists(
        np.array(J).reshape(6, 9), cfg[3:8].tolist(), np.asarray(V, dtype=float).reshape(6).tolist(), limits, dt,
        tolerance * tolerance, weight_scale(weights), speed, null,
    )
    return np.array(q)
