"""How long segment 1 must last for the PI feedback to remove the initial error before the grasp.

The linearised error dynamics of Eq. 13.37 when the commanded twist is achieved are, per axis,
``ė = -kp e - ki ∫e``: the state (e, ∫e) evolves by the transition matrix ``Φ = exp(A Δt)`` of
``A = [[-kp, -ki], [1, 0]]``.  ``error_transition`` is that matrix exponential (scaling and squaring:
the package's one, also for all six axes at once); ``error_response`` samples |e(t)|/|e(0)|;
``settle_time`` is the segment-1 duration the planner asks for.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from .feedback_control import gain_diagonal

__all__ = ["SETTLE_TOLERANCE", "SETTLE_FACTOR", "MAX_SETTLE", "error_transition", "gain_modes", "error_response",
           "settle_time"]

#: |X_err| below this counts as settled (the course's "very little error") when sizing segment 1.
SETTLE_TOLERANCE = 1e-3
#: Segment 1 lasts at least this many times as long as the feedback needs to bring |X_err| below
#: SETTLE_TOLERANCE, so the error is gone by about halfway through it, well before the grasp.
SETTLE_FACTOR = 2.0
#: ... but never longer than this [s]: a slower controller is the user's choice and shows in X_err.
MAX_SETTLE = 60.0


def gain_modes(Kp: NDArray[np.float64], Ki: NDArray[np.float64]) -> list[tuple[float, float]]:
    """(kp, ki) of each independent axis of ``ė = -Kp e - Ki ∫e``.

    Diagonal gains: their diagonals.  Commuting symmetric gains: the eigenvalues in a common
    eigenbasis.  Otherwise (no common basis) every pairing of the extreme eigenvalues, which brackets
    the slowest behaviour.
    """
    dp, di = gain_diagonal(Kp), gain_diagonal(Ki)
    if dp is not None and di is not None:
        return list(zip(dp.tolist(), di.tolist()))
    lam, U = np.linalg.eigh(Kp)
    Ki_u = U.T @ Ki @ U
    if np.abs(Ki_u - np.diag(np.diag(Ki_u))).max() <= 1e-9 * max(1.0, np.abs(Ki).max()):
        return list(zip(lam.tolist(), np.diag(Ki_u).tolist()))
    mu = np.linalg.eigvalsh(Ki)
    return [(float(a), float(b)) for a in (lam.min(), lam.max()) for b in (mu.min(), mu.max())]


def error_transition(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """exp(M) of a square matrix by scaling and squaring: exact (to rounding) for any ‖M‖.

    The transition matrix of the linear error dynamics over one step, for one axis (2×2) or all six
    at once (12×12, ``obstacles.transits.error_offsets``).  M is halved until its ∞-norm is ≤ 1/2
    (where 18 Taylor terms are exact to 1e-20), the series summed, then squared back.  A plain Taylor
    series of a large M (a fast mode over 0.01 s: kp = 5000 gives ‖M‖ = 50) has not converged after
    30 terms and overflows when powered.

    Example Input: ``error_transition(np.array([[-1.0, 0.0], [1.0, 0.0]]) * 0.01)``
    Output: ``[[0.99005, 0], [0.00995, 1]]`` (e decays by e^-0.01, its integral grows by the rest)
    """
    norm = float(np.abs(M).sum(axis=1).max())
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    A = M / 2.0**squarings
    I = np.eye(len(M))
    Phi, term = I, I
    for n in range(1, 18):
        term = term @ A / n
        Phi = Phi + term
    for _ in range(squarings):
        Phi = Phi @ Phi
    return Phi


def error_response(kp: float, ki: float, t_end: float = MAX_SETTLE, h: float = 0.01,
                   k: int = 1) -> NDArray[np.float64]:
    """|e(t)| / |e(0)| on t = 0, h/k, 2h/k, ... for one axis of PI feedback, ``ė = -kp e - ki ∫e``.

    The state (e, ∫e) evolves by the exact transition matrix Φ = exp(A h/k) of
    ``A = [[-kp, -ki], [1, 0]]`` from (1, 0): the linearised error dynamics of Eq. 13.37 when the
    commanded twist is achieved, sampled at every control step (k per 0.01 s line).  Exact for every
    damping (no closed-form case split to blow up near critical damping) and every speed of mode
    (Φ by scaling and squaring).
    """
    step = h / k
    Phi = error_transition(np.array([[-kp, -ki], [1.0, 0.0]]) * step)
    # Powers Φ^0..Φ^(k-1) within a line, then one Φ^k jump a line: a loop over lines, not steps.
    within = np.empty((k, 2, 2))
    within[0] = np.eye(2)
    for j in range(1, k):
        within[j] = Phi @ within[j - 1]
    jump = Phi @ within[k - 1]
    n_steps = int(round(t_end / step))
    n_lines = n_steps // k + 1
    starts = np.empty((n_lines, 2))
    x = np.array([1.0, 0.0])
    for i in range(n_lines):
        starts[i] = x
        x = jump @ x
    # e at step i·k + j is (Φ^j x_i)[0]
    e = np.einsum("jb,ib->ij", within[:, 0, :], starts).reshape(-1)
    return np.abs(e[: n_steps + 1])


def settle_time(Kp: NDArray[np.float64], Ki: NDArray[np.float64], initial_error: float,
                k: int = 1) -> tuple[float, bool]:
    """Minimum duration [s] of segment 1 for the feedback to remove an initial error of that norm.

    ``SETTLE_FACTOR`` times the first time after which the error of every fed-back axis stays below
    ``SETTLE_TOLERANCE`` for good (the supremum of ``error_response`` over all later control steps, k per
    0.01 s).  Axes without proportional feedback are skipped (nothing would make them converge), so
    pure feedforward gives 0.  Returns (time, capped) with capped True when even ``MAX_SETTLE`` is
    not enough.
    """
    if initial_error <= SETTLE_TOLERANCE:
        return 0.0, False
    ratio = SETTLE_TOLERANCE / initial_error
    worst = 0.0
    h = 0.01
    for kp, ki in sorted(set(gain_modes(Kp, Ki))):
        if kp <= 1e-9:
            continue
        tail = _response_tail(kp, max(ki, 0.0), h, k)
        below = np.flatnonzero(tail <= ratio)
        if len(below) == 0:
            return MAX_SETTLE, True
        worst = max(worst, SETTLE_FACTOR * below[0] * h / k)
    return min(worst, MAX_SETTLE), False


@functools.lru_cache(maxsize=64)
def _response_tail(kp: float, ki: float, h: float, k: int) -> NDArray[np.float64]:
    """sup over later steps of ``error_response`` (read-only), kept per gain mode: it depends on the
    gains and k only, so a sweep of tasks with the same gains computes it once per process."""
    response = error_response(kp, ki, MAX_SETTLE / SETTLE_FACTOR, h, k)
    tail = np.maximum.accumulate(response[::-1])[::-1]
    tail.setflags(write=False)
    return tail
