"""The random tasks of the envelope the program must handle (``youbot-capstone sweep``'s tasks).

* the robot starts at any heading with its chassis within 0.3 m of the origin, wheels at any angle,
  the arm anywhere in J1 ∈ [-0.5, 0.5], J2 ∈ [-0.4, 0.4], J3, J4 ∈ [-1.2, -0.3], J5 ∈ [-0.5, 0.5];
* the cube's start and goal anywhere on the floor 0.4-2.5 m from the robot's start (uniform in
  area), at any yaw; one task in ten turns the goal by exactly π from the start;
* ``Tse_initial`` and the gains are the defaults (the course's Tse_initial).

Task ``index`` of a seed is generated from ``numpy.random.default_rng([seed, index])`` alone, so it is
the same whatever the number of tasks or processes.  ``throw.sweep`` derives its throw tasks from these.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["ENVELOPE", "random_task_dict"]

ENVELOPE = {
    "chassis_radius": 0.3,  # [m]
    "arm_box": [(-0.5, 0.5), (-0.4, 0.4), (-1.2, -0.3), (-1.2, -0.3), (-0.5, 0.5)],  # [rad]
    "cube_distance": (0.4, 2.5),  # [m] from the robot's start
    "half_turn_share": 0.1,
}


def _floor_point(rng: np.random.Generator, centre: np.ndarray) -> list[float]:
    lo, hi = ENVELOPE["cube_distance"]
    d = math.sqrt(rng.uniform(lo * lo, hi * hi))  # uniform in area
    bearing = rng.uniform(-math.pi, math.pi)
    return [float(centre[0] + d * math.cos(bearing)), float(centre[1] + d * math.sin(bearing))]


def random_task_dict(seed: int, index: int, obstacles: int = 0) -> dict[str, Any]:
    """Task ``index`` of the sweep with ``seed``, as the dict of a task file; with ``obstacles`` = K > 0
    the same task plus K random boxes and cylinders (``obstacles.scenes.random_obstacles``)."""
    rng = np.random.default_rng([seed, index])
    rho = ENVELOPE["chassis_radius"] * math.sqrt(rng.uniform())
    ang = rng.uniform(-math.pi, math.pi)
    chassis = np.array([rng.uniform(-math.pi, math.pi), rho * math.cos(ang), rho * math.sin(ang)])
    arm = [rng.uniform(lo, hi) for lo, hi in ENVELOPE["arm_box"]]
    wheels = rng.uniform(-math.pi, math.pi, 4).tolist()
    start_yaw = rng.uniform(-math.pi, math.pi)
    if rng.uniform() < ENVELOPE["half_turn_share"]:
        goal_yaw = start_yaw + math.pi
    else:
        goal_yaw = rng.uniform(-math.pi, math.pi)
    data: dict[str, Any] = {
        "description": f"sweep seed {seed} task {index}",
        "cube": {
            "initial": _floor_point(rng, chassis[1:]) + [float(start_yaw)],
            "goal": _floor_point(rng, chassis[1:]) + [float(goal_yaw)],
        },
        "robot": {"initial": chassis.tolist() + arm + wheels + [0.0]},
    }
    if obstacles > 0:
        from .obstacles.scenes import random_obstacles

        cube = data["cube"]
        data["obstacles"] = random_obstacles(np.random.default_rng([seed, index, 1]), obstacles, cube["initial"],
                                             cube["goal"], data["robot"]["initial"])
    return data
