"""The criteria of the task variants: an obstacle course's clearance and a throw's release mid-air.

* ``obstacle_criterion`` — a task with ``[[obstacles]]``: the smallest robot-obstacle distance over
  every line (``obstacles.clearance``, the geometry the task file describes) against
  ``[planner] clearance``; None for a task without obstacles.
* ``release_in_flight`` — a throw task's rule set (``RULES["throw"]``) is the project's with the
  release criteria (cube at the goal, upright, at resting height, {e} still while the gripper opens)
  swapped for this one: at the open the carried cube is off the floor and moving, and the cube, rigid
  at {e} and let go with {e}'s velocity, would come down (``ballistics.ballistic_landing``) within
  ``THROW_LIMITS["predicted_landing"]`` of the target.  That kinematic prediction ignores the gripper's
  opening time and the cube's offset and spin in the fingers: in the replay it is 10-32 mm off the
  first touch-down (docs/throw.md), the calibrated planner's prediction 0-3 mm.
"""

from __future__ import annotations

import math

import numpy as np

from ..ballistics import ballistic_landing
from ..gripper import carried_cube
from ..obstacles.clearance import obstacle_clearance
from ..youbot import DT
from .core import CriterionResult, Facts, Limit, judge

__all__ = ["THROW_LIMITS", "obstacle_criterion", "release_in_flight"]


def obstacle_criterion(f: Facts, *, required: bool = True) -> CriterionResult | None:
    """The smallest robot-obstacle distance over every line against ``[planner] clearance``; None for a
    task without obstacles."""
    task = f.task
    if not task.obstacles:
        return None
    oc = obstacle_clearance(task.obstacles, f.C, task.cube_initial)
    limit = Limit(task.clearance, "mm", "every line keeps the chassis, wheels, arm, fingers and carried cube "
                  "{limit} from every obstacle (planner.clearance; capsule sampling error subtracted)")
    mm = 1000 * oc.distance
    return judge("obstacle_clearance", mm, limit,
                 f"the robot keeps {{figure}} mm from every obstacle (nearest: the {oc.part} at line {oc.line})",
                 fmt=".1f", at_least=True, required=required,
                 figures={"obstacle_clearance_mm": mm, "obstacle_clearance_line": oc.line,
                          "obstacle_clearance_part": oc.part})


THROW_LIMITS = {
    "predicted_landing": Limit(0.10, "mm", "at the open the cube, rigid at {{e}} and let go with its velocity, "
                               "would land within {limit} of the throw's target (ballistics from {{e}}'s motion)"),
    "release_speed": Limit(1.0, "", "... moving at least {limit} m/s (a throw, not a drop)"),
}


def release_in_flight(f: Facts) -> CriterionResult | None:
    """The ballistic landing of the carried cube let go at the open, against the throw's target."""
    target = getattr(f.task, "throw_target", None)
    if f.open is None or target is None or f.open < 1:
        return None
    T = carried_cube(f.poses[f.open - 1 : f.open + 1], f.T_ec)  # the carried cube at the line before and at the open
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
        return CriterionResult(result.name, "fail", result.message + f"; slower than "
                      f"{THROW_LIMITS['release_speed'].value:g} m/s: a drop, not a throw",
                      result.figure, result.limit, result.unit, result.figures)
    return result
