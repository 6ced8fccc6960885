"""The obstacle-clearance figure of a CSV: the smallest robot-obstacle distance over every line.

On every line the distance from every obstacle to the chassis box with its wheels, each arm capsule,
the fingers and — between the gripper's close and its open — the carried cube is evaluated
(``geometry.robot_obstacle_distances``, conservative by the capsules' sampling error).  The carried
cube rides where it was grasped (``gripper.carried_cube``, as ``check`` carries it to the release).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..gripper import carried_cube, cube_in_gripper, grasp_and_release, gripper_events
from ..youbot import cube_pose, end_effector_poses
from .geometry import PART_NAMES, Obstacle, robot_obstacle_distances

__all__ = ["ObstacleClearance", "obstacle_clearance"]


@dataclass(frozen=True)
class ObstacleClearance:
    """The smallest distance [m], where it occurs and to which robot part."""

    distance: float  #: smallest signed distance over every line and part [m] (inf: no obstacles)
    line: int  #: CSV line (0-based) of that distance
    part: str  #: robot part: one of geometry.PART_NAMES

    def message(self, clearance: float) -> str:
        """One line naming the figure against the limit."""
        return (f"the {self.part} comes {1000 * self.distance:.1f} mm from an obstacle at line {self.line} "
                f"(clearance {1000 * clearance:.0f} mm)")


def _cube_centres(C: np.ndarray, cube_initial: npt.ArrayLike) -> np.ndarray:
    """Centre of the carried cube on each line (NaN where the gripper does not hold it)."""
    out = np.full((len(C), 3), np.nan)
    close, release = grasp_and_release(gripper_events(C))
    if close is None:
        return out
    release = len(C) if release is None else release
    T = end_effector_poses(C[close:release])
    out[close:release] = carried_cube(T, cube_in_gripper(T[0], cube_pose(cube_initial)))[:, :3, 3]
    return out


def obstacle_clearance(
    obstacles: tuple[Obstacle, ...] | list[Obstacle], configs: npt.ArrayLike, cube_initial: npt.ArrayLike
) -> ObstacleClearance:
    """The smallest robot-obstacle distance of a CSV (N × 13), its line and part.

    Examples
    --------
    ``results/obstacles`` keeps 75.5 mm (its clearance: 50 mm), nearest at the chassis on line 774:

    >>> from youbot_capstone.csv_io import read_csv
    >>> from youbot_capstone.task import load_task
    >>> task = load_task("results/obstacles")
    >>> c = obstacle_clearance(task.obstacles, read_csv("results/obstacles/youbot.csv"), task.cube_initial)
    >>> round(c.distance, 4), c.line, c.part
    (0.0755, 774, 'chassis')
    """
    C = np.atleast_2d(np.asarray(configs, dtype=float))
    if not obstacles:
        return ObstacleClearance(float("inf"), 0, "chassis")
    d = robot_obstacle_distances(obstacles, C, _cube_centres(C, cube_initial))
    stack = np.stack([d[name] for name in PART_NAMES])
    part, line = np.unravel_index(int(np.argmin(stack)), stack.shape)
    return ObstacleClearance(float(stack[part, line]), int(line), PART_NAMES[int(part)])
