"""Milestone 3: feedforward + PI task-space control and the commanded wheel/joint speeds (pure).

``feedback_control`` is Eq. (13.37) of Modern Robotics,

    V(t) = [Ad_{X⁻¹X_d}] V_d(t) + K_p X_err(t) + K_i ∫ X_err dt,

with ``[X_err] = log(X⁻¹X_d)`` and ``[V_d] = log(X_d⁻¹ X_d,next) / Δt`` (the feedforward term can be
left out: the page's "P only" and "PI only" variants), written here as the book writes it (the
logarithms are ``lie``'s, exact near θ = π where modern_robotics' are not).  ``commanded_speeds``
turns the twist into ``(u, θ̇) = J_e⁺(θ) V`` (Eq. 13.36's inverse, with J_e = [J_base J_arm] of
Section 13.5) through a singular-value-truncated pseudoinverse, optionally weighted, with the
course's joint-limit column zeroing, a null-space motion and a uniform speed scaling.  Nothing here
keeps state: the integral goes in and comes out.

The control loop does not call these: it runs the float kernels of ``_control_kernels``
(``feedback_floats``, ``speeds_floats``) on its fixed inputs gathered once; ``commanded_speeds``
is a view of ``speeds_floats``, and tests hold ``feedback_control`` and the loop together step for
step.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ._control_kernels import (
    SV_TOLERANCE,
    ControlConstants,
    gain_diagonal,
    gain_matrix,
    speeds_floats,
    truncated_gram_inverse,
)
from .lie import adjoint, se3_inv, se3_log
from .youbot import JointLimits, arm_floats

__all__ = [
    "FeedbackResult",
    "feedback_control",
    "commanded_speeds",
    "truncated_pinv",
    "gain_matrix",
    "gain_diagonal",
    "SV_TOLERANCE",
]


class FeedbackResult(NamedTuple):
    """Output of ``feedback_control``."""

    V: NDArray[np.float64]  #: commanded end-effector twist in {e}, shape (6,)
    Xerr: NDArray[np.float64]  #: error twist (ω, v) taking X to X_d in unit time, shape (6,)
    integral: NDArray[np.float64]  #: ∫X_err dt including this step, shape (6,)


def feedback_control(
    X: npt.ArrayLike,
    Xd: npt.ArrayLike,
    Xd_next: npt.ArrayLike,
    Kp: float | npt.ArrayLike,
    Ki: float | npt.ArrayLike,
    dt: float,
    integral: npt.ArrayLike | None = None,
    *,
    feedforward: bool = True,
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
    feedforward : bool
        False leaves out the ``[Ad_{X⁻¹X_d}] V_d`` term (P-only and PI-only control).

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

    Examples
    --------
    >>> import numpy as np
    >>> from youbot_capstone.youbot import end_effector_pose
    >>> X = end_effector_pose([0, 0, 0, 0, 0, 0.2, -1.6, 0])
    >>> Xd = [[0, 0, 1, 0.5], [0, 1, 0, 0], [-1, 0, 0, 0.5], [0, 0, 0, 1]]
    >>> Xd_next = [[0, 0, 1, 0.6], [0, 1, 0, 0], [-1, 0, 0, 0.3], [0, 0, 0, 1]]
    >>> fb = feedback_control(X, Xd, Xd_next, Kp=0, Ki=0, dt=0.01)
    >>> (np.round(fb.V, 3) + 0.0).tolist()
    [0.0, 0.0, 0.0, 21.409, 0.0, 6.455]
    >>> (np.round(fb.Xerr, 3) + 0.0).tolist()
    [0.0, 0.171, 0.0, 0.08, 0.0, 0.107]
    """
    X, Xd, Xd_next = _transform(X), _transform(Xd), _transform(Xd_next)
    E = se3_inv(X) @ Xd  # X⁻¹ X_d
    Xerr = se3_log(E)  # [X_err] = log(X⁻¹ X_d)
    new_integral = (np.zeros(6) if integral is None else np.asarray(integral, dtype=float).reshape(6)) + Xerr * dt
    V = gain_matrix(Kp) @ Xerr + gain_matrix(Ki) @ new_integral
    if feedforward:  # [Ad_{X⁻¹X_d}] V_d with [V_d] = log(X_d⁻¹ X_d,next) / Δt
        V = adjoint(E) @ (se3_log(se3_inv(Xd) @ Xd_next) / dt) + V
    return FeedbackResult(V=V, Xerr=Xerr, integral=new_integral)


def truncated_pinv(J: npt.ArrayLike, tolerance: float = SV_TOLERANCE) -> NDArray[np.float64]:
    """Moore-Penrose pseudoinverse of J with singular values below ``tolerance`` treated as zero.

    For a wide J (6×n) it is ``Jᵀ (J Jᵀ)⁺`` with the truncated eigen-decomposition of ``J Jᵀ``
    (eigenvalues σ²) — the same matrix as ``numpy.linalg.pinv`` with an absolute cut-off (tests
    compare them), and the same truncation the control loop falls back to near a singularity.
    """
    J = np.asarray(J, dtype=float)
    return J.T @ truncated_gram_inverse(J @ J.T, tolerance * tolerance)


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
    singularity_gain: float = 0.0,
    jacobian_at: npt.ArrayLike | None = None,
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
    singularity_gain : float
        Gain [1/s] of the null-space term that keeps the elbow from straightening
        (``manipulability``; 0: off).
    jacobian_at : array-like, shape (≥ 8,), optional
        The configuration at which J_e is evaluated (default: ``config``).  The control loop passes
        the step's predicted midpoint, ``config`` with ``θ + ½ θ̇_prev dt`` (``simulate``); the
        joint-limit test always starts from ``config``.

    Returns
    -------
    ndarray, shape (9,)
        ``(u1..u4, θ̇1..θ̇5)`` [rad/s].

    Example Input: the course's Milestone 3 test, configuration ``θ = (0, 0, 0.2, -1.6, 0)`` at the
    origin, ``V = (0, 0.171, 0, 21.488, 0, 6.562)``.
    Output: ``(157.5, 157.5, 157.5, 157.5, 0, -654.3, 1400.9, -746.8, 0)``.

    Examples
    --------
    The twist of ``feedback_control``'s example with ``Kp = 1`` (the page prints it to 3 decimals):

    >>> import numpy as np
    >>> from youbot_capstone.youbot import end_effector_pose
    >>> config = [0, 0, 0, 0, 0, 0.2, -1.6, 0, 0, 0, 0, 0]
    >>> Xd = [[0, 0, 1, 0.5], [0, 1, 0, 0], [-1, 0, 0, 0.5], [0, 0, 0, 1]]
    >>> Xd_next = [[0, 0, 1, 0.6], [0, 1, 0, 0], [-1, 0, 0, 0.3], [0, 0, 0, 1]]
    >>> V = feedback_control(end_effector_pose(config), Xd, Xd_next, Kp=1, Ki=0, dt=0.01).V
    >>> (np.round(commanded_speeds(config, V), 1) + 0.0).tolist()
    [157.5, 157.5, 157.5, 157.5, 0.0, -654.3, 1400.9, -746.8, 0.0]
    """
    cfg = np.asarray(config, dtype=float).ravel().tolist()
    c = ControlConstants.make(dt=dt, weights=weights, tolerance=tolerance, joint_limits=joint_limits,
                              max_speed=max_speed, singularity_gain=singularity_gain)
    at = cfg if jacobian_at is None else np.asarray(jacobian_at, dtype=float).ravel().tolist()
    arm = arm_floats(*at[3:8])
    null = None if null_motion is None else np.asarray(null_motion, dtype=float).reshape(9).tolist()
    q, _, _ = speeds_floats(c, cfg[3:8], arm, np.asarray(V, dtype=float).reshape(6).tolist(), null, False)
    return np.array(q)


# --- helpers ------------------------------------------------------------------------------------


def _transform(T: npt.ArrayLike) -> NDArray[np.float64]:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4):
        raise ValueError(f"a transform must be 4x4, not shape {T.shape}")
    return T
