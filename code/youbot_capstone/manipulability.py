"""Active singularity avoidance (course page, "Other Things to Try"): the arm's manipulability and a
null-space term that keeps it up.

The youBot arm loses rank when its elbow straightens (θ3 = 0, or folds to θ3 = ±π): the planar chain
J2-J3 can then no longer move the wrist centre (the J4 axis) along the line through J2.  Its
manipulability is the square root of det(J_w J_wᵀ) of the 2×2 Jacobian of the wrist centre in the arm
plane with respect to θ2, θ3:

    μ(θ) = L2 · L3 · |sin θ3|          [m²],  largest L2·L3 = 0.0209 m² at a right-angled elbow.

The pseudoinverse drives the arm toward μ = 0 whenever stretching the arm is the cheapest way to
produce a twist (the course's "why does the arm always approach a singularity?").  The null-space
term here is a secondary task in the null space of J_e (the task-priority method): below
``ACTIVE_BELOW`` it asks for

    d(ln μ)/dt ≥ g · ln(μ₀ / μ)        (g = ``[controller] singularity_gain`` [1/s], μ₀ = ACTIVE_BELOW)

and meets it, as far as the null space allows, by moving along the *projected* gradient of μ: the
motion z = e₃ − S (J_e S)⁺ J_e e₃ (a push on θ3 with the part that would disturb {e} removed, in the
weighted metric of the pseudoinverse), scaled by β so that ∇μ · (q̇ + β z) reaches the wanted rate.
So the term both cancels what the tracking motion q̇ does to μ and climbs back.  A plain gradient
push g ∇μ is weak here: far from the singularity the null space holds only ~9 % of a θ3 push
(bending the elbow moves the wrist, which only the chassis can undo), and near it the tracking
motion straightens the arm at the joint speed limit (measured: docs/how-it-works.md, "Active
singularity avoidance").  Above μ₀ the term is exactly zero, so runs that never come near the singularity are
unchanged bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .youbot import L2, L3

__all__ = ["ELBOW_AREA", "ACTIVE_BELOW", "elbow_manipulability", "singularity_rate", "singularity_step"]

#: L2·L3 [m²]: the largest manipulability, at a right-angled elbow.
ELBOW_AREA = L2 * L3
#: The term acts below this manipulability [m²]: half the largest, an elbow within 30° of straight
#: (or of folded).  The default task's arm stays above it (its smallest is 0.565·L2·L3, the start's
#: J3 = -0.6), so the committed results are the same with and without the term.
ACTIVE_BELOW = 0.5 * ELBOW_AREA
#: Below this share of a θ3 push surviving the null-space projection the term gives up for the step:
#: the push would have to be more than 50 times the θ3 rate it buys, and the uniform speed scaling
#: would then stall the tracking (shares met on the plain-pseudoinverse task: 0.09-0.66).
MIN_SHARE = 0.02


def elbow_manipulability(theta3: float | npt.ArrayLike) -> float | NDArray[np.float64]:
    """μ = L2·L3·|sin θ3| [m²] of one θ3 (a float) or many (an array).

    Examples
    --------
    A right-angled elbow gives the largest, L2·L3; a straight one 0:

    >>> round(elbow_manipulability(-math.pi / 2), 6), elbow_manipulability(0.0)
    (0.020925, 0.0)
    """
    if isinstance(theta3, (int, float)):
        return ELBOW_AREA * abs(math.sin(theta3))
    return ELBOW_AREA * np.abs(np.sin(np.asarray(theta3, dtype=float)))


def singularity_rate(theta3: float, gain: float) -> tuple[float, float] | None:
    """``(wanted dμ/dt, dμ/dθ3)`` when the term is active at ``theta3``, else None (μ ≥ μ₀ or g = 0)."""
    if gain <= 0.0:
        return None
    s = math.sin(theta3)
    mu = ELBOW_AREA * abs(s)
    if mu >= ACTIVE_BELOW:
        return None
    dmu = ELBOW_AREA * math.cos(theta3) * (1.0 if s >= 0.0 else -1.0)
    wanted = gain * mu * math.log(ACTIVE_BELOW / max(mu, 1e-300))
    return wanted, dmu


def singularity_step(rate: tuple[float, float], theta3_speed: float, share: float) -> float:
    """β: how much of the projected push z to add so that dμ/dt reaches the wanted rate (0: none).

    ``rate`` from ``singularity_rate``; ``theta3_speed`` the θ̇3 the tracking (and posture) motion
    asks for; ``share`` z's θ3 component (1 minus the part of a θ3 push the projection removes).
    Then ∇μ · (q̇ + β z) = dμ/dθ3 · (θ̇3 + β share) = the wanted rate.
    """
    wanted, dmu = rate
    if share < MIN_SHARE or dmu == 0.0:
        return 0.0
    missing = wanted - dmu * theta3_speed  # what the tracking motion leaves short of the wanted rate
    if missing <= 0.0:
        return 0.0  # the tracking motion already raises μ fast enough
    return missing / (dmu * share)
