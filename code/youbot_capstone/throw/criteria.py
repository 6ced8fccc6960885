"""The throw's check criteria: the release mid-air, judged from {e}'s motion (no physics).

A throw task's rule set (``check.RULES["throw"]``) is the project's with the release criteria
(cube at the goal, upright, at resting height, {e} still while the gripper opens) swapped for
``release_in_flight``: at the open the carried cube is off the floor and moving, and the cube, rigid
at {e} and let go with {e}'s velocity, would come down within ``THROW_LIMITS["predicted_landing"]``
of the target.  That kinematic prediction ignores the gripper's opening time and the cube's
offset and spin in the fingers: in the replay it is 10-32 mm off the first touch-down (docs/throw.md),
the calibrated planner's prediction 0-3 mm.
"""

from __future__ import annotations

import math

import numpy as np

from ..check.core import Facts, Limit, Result, judge
from ..youbot import DT
from .swing import ballistic_landing

__all__ = ["THROW_LIMITS", "release_in_flight"]

THROW_LIMITS = {
    "predicted_landing": Limit(0.10, "mm", "at the open the cube, rigid at {{e}} and let go with its velocity, "
                               "would land within {limit} of the throw's target (ballistics from {{e}}'s motion)"),
    "release_speed": Limit(1.0, "", "... moving at least {limit} m/s (a throw, not a drop)"),
}


def release_in_flight(f: Facts) -> Result | None:
    """The ballistic landing of the carried cube let go at the open, against the throw's target."""
    target = getattr(f.task, "throw_target", None)
    if f.open is None or target is None or f.open < 1:
        return None
    T = f.poses[f.open - 1 : f.open + 1] @ f.T_ec  # the carried cube at the line before and at the open
    p = T[1, :3, 3]
    v = (T[1, :3, 3] - T[0, :3, 3]) / DT
    xy = ballistic_landing(p, v)
    err = 1000.0 * float(math.hypot(xy[0] - target[0], xy[1] - target[1]))
    speed = float(np.linalg.norm(v))
    figures = {"predicted_landing": [float(xy[0]), float(xy[1])], "predicted_landing_error_mm": err,
               "release_speed_m_s": speed, "release_line": int(f.open)}
    slow = speed < THROW_LIMITS["release_speed"].value
    result = judge("release_in_flight", err, THROW_LIMITS["predicted_landing"],
                   f"released at {speed:.2f} m/s; ballistic landing ({xy[0]:.3f}, {xy[1]:.3f}) is "
                   "{figure} mm from the target", failing=None, figures=figures)
    if slow:
        return Result(result.name, "fail", result.message + f"; slower than "
                      f"{THROW_LIMITS['release_speed'].value:g} m/s: a drop, not a throw",
                      result.figure, result.limit, result.unit, result.figures)
    return result
