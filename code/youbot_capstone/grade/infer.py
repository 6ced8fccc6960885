"""What a Scene 6 CSV says about its task, read off the CSV alone.

Scene 6 knows nothing of the program that wrote a CSV; neither does a grader.  From the 13 numbers
a line:

* **gripper events**: each change of column 13; the *grasp* is the first 0 → 1, the *release* the
  first 1 → 0 after it.
* **cube start** (x, y, θ): where {e} is at the grasp line.  {e} is midway between the finger tips
  and the cube is taken between them, so the cube's centre is under {e}'s origin: x, y are {e}'s;
  the closing axis y_e is normal to a pair of faces, so θ is the yaw of y_e's horizontal part
  (modulo the cube's 90° symmetry; x_e's when y_e is within 30° of vertical).
* **cube goal** (x, y, θ): the cube carried rigidly from the grasp ({e}'s pose at the grasp and
  the cube resting at the start fix the cube in {e}, centred between the fingers), read off at the
  release line.
* **initial error**: {e} at the first line against ``T_se,initial`` (the reference's first pose).

The events, the cube start and the cube goal are ``gripper.infer_cube_poses``'s: ``check --scene6``
reads a CSV the same way, by the same function.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from ..gripper import gripper_events, infer_cube_poses
from ..lie import rotation_angle, wrap_quarter_turn
from ..task import COURSE_TSE_INITIAL
from ..youbot import DT, end_effector_pose

__all__ = [
    "CsvFacts",
    "infer_csv",
    "initial_error",
    "pose_distance",
    "DEFAULT_CUBE_INITIAL",
    "DEFAULT_CUBE_GOAL",
    "PAGE_TSE_INITIAL",
]

#: The page's default cube poses (x, y, θ) [m, m, rad] and the reference's initial {e}.
DEFAULT_CUBE_INITIAL = (1.0, 0.0, 0.0)
DEFAULT_CUBE_GOAL = (0.0, -1.0, -math.pi / 2)
PAGE_TSE_INITIAL = np.array(COURSE_TSE_INITIAL, dtype=float)


@dataclass
class CsvFacts:
    """The events and poses read off one CSV (lines count from 0; times are line × 0.01 s)."""

    lines: int
    events: list[tuple[int, int]]  #: (line, new gripper state) for each change
    grasp_line: int | None  #: first 0 → 1
    release_line: int | None  #: first 1 → 0 after the grasp
    cube_start: tuple[float, float, float] | None  #: inferred (x, y, θ) where the cube is taken
    cube_goal: tuple[float, float, float] | None  #: inferred (x, y, θ) where it is put
    grasp_height_m: float | None  #: {e}'s origin above the floor at the grasp [m]
    release_height_m: float | None  #: the carried cube's centre above the floor at the release [m]
    release_tilt_deg: float | None  #: the carried cube's tilt at the release [°]

    @property
    def grasp_time(self) -> float | None:
        return None if self.grasp_line is None else self.grasp_line * DT

    @property
    def release_time(self) -> float | None:
        return None if self.release_line is None else self.release_line * DT


def infer_csv(configs: npt.ArrayLike) -> CsvFacts:
    """Events and cube poses of an (N, 13) CSV (see the module docstring).

    Example Input: ``infer_csv(read_csv("results/best/youbot.csv"))``
    Output: ``CsvFacts(grasp_line=1011, cube_start≈(1.0, 0.0, 0.0), cube_goal≈(0.0, -1.0, 0.0), ...)``
    (θ modulo 90°: the goal's −π/2 reads as 0)
    """
    C = np.asarray(configs, dtype=float)
    found = infer_cube_poses(C)  # the one reading of a CSV's cube, shared with check --scene6
    if found is None:
        return CsvFacts(len(C), [tuple(e) for e in gripper_events(C)], None, None, None, None, None, None, None)
    facts = CsvFacts(len(C), [tuple(e) for e in found.events], found.grasp, found.release, found.taken, None,
                     float(found.T_se_grasp[2, 3]), None, None)
    if found.T_sc_release is None:
        return facts
    Tr = found.T_sc_release
    facts.cube_goal = found.put
    facts.release_height_m = float(Tr[2, 3])
    facts.release_tilt_deg = math.degrees(math.acos(max(-1.0, min(1.0, float(Tr[2, 2])))))
    return facts


def pose_distance(a: npt.ArrayLike, b: npt.ArrayLike) -> tuple[float, float]:
    """(horizontal distance [m], yaw difference modulo 90° [rad]) between two (x, y, θ) cube poses.

    Example Input: ``pose_distance((1, 0, 0), (1.03, 0.04, math.pi / 2 + 0.1))``
    Output: ``(0.05, 0.1)``
    """
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(math.hypot(a[0] - b[0], a[1] - b[1])), float(wrap_quarter_turn(a[2] - b[2]))


def initial_error(first_line: npt.ArrayLike, Tse_initial: npt.ArrayLike = PAGE_TSE_INITIAL) -> tuple[float, float]:
    """(position error [m], orientation error [rad]) of {e} at a CSV's first line from ``Tse_initial``.

    Example Input: ``initial_error([0.5, -0.2, 0.1, 0, -0.3, -0.6, -1.3, 0.2, 0, 0, 0, 0, 0])``
    Output: ``(0.464, 0.783)`` (0.46 m and 44.8°)
    """
    X = end_effector_pose(np.asarray(first_line, dtype=float))
    Xd = np.asarray(Tse_initial, dtype=float)
    return float(np.linalg.norm(Xd[:3, 3] - X[:3, 3])), float(rotation_angle(X[:3, :3].T @ Xd[:3, :3]))
