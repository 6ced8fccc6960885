"""The gripper column of a CSV and the cube it moves: the one reading of both that every judge shares.

* **gripper events** (``gripper_events``): each change of column 13, ``GripperEvent(line, state)``;
  the *grasp* is the first change to 1 (closed), the *release* the first change to 0 after it
  (``grasp_and_release``).
* **the cube in the gripper** (``cube_in_gripper``): ``T_ec = T_se⁻¹ T_sc`` at the grasp line, with
  its offset along the closing axis y_e set to 0: the closing fingers centre the cube between them.
  From the grasp on it rides rigidly: ``carried_cube(T_se, T_ec) = T_se T_ec`` on every line.
* **the cube's pose read off a grasp** (``cube_pose_at_grasp``), knowing nothing of the task: {e} is
  midway between the finger tips and the cube is taken between them, so the cube's centre is under
  {e}'s origin (x, y are {e}'s).  *The yaw rule*: the closing axis y_e is normal to a pair of faces,
  so θ is the yaw of y_e's horizontal part; when y_e is within 30° of vertical (its horizontal part
  too short to say), the yaw of x_e's.  θ is reduced modulo the cube's 90° symmetry into (-45°, 45°].
* **the cube poses a CSV implies** (``infer_cube_poses``): taken where the grasp is, put where the
  carried cube is at the release (its yaw that of the carried cube's x axis, reduced the same way).

``check --scene6`` (``check.scene6``) and ``grade`` (``grade.infer``) both call ``infer_cube_poses``;
``check``'s criteria and its obstacle clearance both carry the cube with ``carried_cube``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .lie import se3_inv
from .youbot import DT, cube_pose, end_effector_poses

__all__ = [
    "GripperEvent",
    "CubeFromCsv",
    "gripper_events",
    "grasp_and_release",
    "cube_in_gripper",
    "carried_cube",
    "cube_yaw_at_grasp",
    "cube_pose_at_grasp",
    "reduce_quarter_turn",
    "infer_cube_poses",
]

#: y_e this close to vertical (|z component| above cos 30°): the cube's yaw is read from x_e instead.
_VERTICAL_AXIS = math.cos(math.radians(30.0))


class GripperEvent(NamedTuple):
    """One change of the gripper column: the line whose value differs from the line before."""

    line: int
    state: int  #: 1 closes, 0 opens

    @property
    def time(self) -> float:
        """[s] from the first line."""
        return self.line * DT

    @property
    def kind(self) -> str:
        return "close" if self.state == 1 else "open"


def gripper_events(configs: npt.ArrayLike) -> list[GripperEvent]:
    """Every change of the gripper column (the 13th) of an (N, 13) CSV, in order.

    Example Input: ``gripper_events(np.array([[0] * 12 + [g] for g in (0, 1, 1, 0)]))``
    Output: ``[GripperEvent(line=1, state=1), GripperEvent(line=3, state=0)]``
    """
    g = np.asarray(configs, dtype=float)[:, 12]
    return [GripperEvent(int(i), int(g[i])) for i in np.flatnonzero(np.diff(g) != 0) + 1]


def grasp_and_release(events: list[GripperEvent]) -> tuple[int | None, int | None]:
    """(line of the grasp: the first close, line of the release: the first open after it), None where absent."""
    grasp = next((e.line for e in events if e.state == 1), None)
    release = None if grasp is None else next((e.line for e in events if e.state == 0 and e.line > grasp), None)
    return grasp, release


def cube_in_gripper(T_se: npt.ArrayLike, T_sc: npt.ArrayLike) -> NDArray[np.float64]:
    """T_ec, the cube in {e} from the grasp on: where it was (``T_sc``) seen from {e} at the grasp
    (``T_se``), centred along the closing axis y_e by the closing fingers."""
    T_ec = se3_inv(T_se) @ np.asarray(T_sc, dtype=float)
    T_ec[1, 3] = 0.0
    return T_ec


def carried_cube(T_se: NDArray[np.float64], T_ec: NDArray[np.float64]) -> NDArray[np.float64]:
    """T_sc of the rigidly carried cube on each line: ``T_se T_ec`` (T_se of shape (4, 4) or (N, 4, 4))."""
    return T_se @ T_ec


def reduce_quarter_turn(theta: float) -> float:
    """θ modulo 90° (the cube's symmetry), in (-π/4, π/4].

    Example Input: ``reduce_quarter_turn(-math.pi / 2 + 0.1)``
    Output: ``0.1``
    """
    return -((-theta + math.pi / 4) % (math.pi / 2) - math.pi / 4)


def cube_yaw_at_grasp(T_se: NDArray[np.float64]) -> float:
    """The cube's yaw implied by a grasp pose T_se (the yaw rule of the module docstring), in (-π, π]."""
    axis = T_se[:3, 1] if abs(T_se[2, 1]) < _VERTICAL_AXIS else T_se[:3, 0]
    return math.atan2(axis[1], axis[0])


def cube_pose_at_grasp(T_se: NDArray[np.float64]) -> tuple[float, float, float]:
    """(x, y, θ) of the cube a gripper at T_se closes on: centred under {e}, θ by the yaw rule, modulo 90°.

    Example Input: ``cube_pose_at_grasp(end_effector_pose(C[grasp]))`` for ``results/best``
    Output: ``(1.000, 0.000, 0.000)`` (to about 1 mm)
    """
    return float(T_se[0, 3]), float(T_se[1, 3]), reduce_quarter_turn(cube_yaw_at_grasp(T_se))


class CubeFromCsv(NamedTuple):
    """What a CSV alone says about the cube (lines count from 0)."""

    events: list[GripperEvent]  #: every change of the gripper column
    grasp: int  #: line of the grasp (first close)
    release: int | None  #: line of the release (first open after the grasp), None if it never opens
    T_se_grasp: NDArray[np.float64]  #: {e} at the grasp
    taken: tuple[float, float, float]  #: (x, y, θ) where the cube is taken (``cube_pose_at_grasp``)
    T_sc_release: NDArray[np.float64] | None  #: the carried cube at the release
    put: tuple[float, float, float] | None  #: (x, y, θ) of the carried cube at the release, θ modulo 90°


def infer_cube_poses(configs: npt.ArrayLike) -> CubeFromCsv | None:
    """The cube poses an (N, 13) CSV implies, knowing nothing of the task (see the module docstring).

    None when the gripper never closes; ``release``, ``T_sc_release`` and ``put`` are None when it
    does not open after the grasp.

    Example Input: ``infer_cube_poses(read_csv("results/best/youbot.csv"))``
    Output: ``CubeFromCsv(grasp=1011, taken≈(1.0, 0.0, 0.0), put≈(0.0, -1.0, 0.0), ...)`` (θ modulo 90°:
    the goal's -π/2 reads as 0)
    """
    C = np.asarray(configs, dtype=float)
    events = gripper_events(C)
    grasp, release = grasp_and_release(events)
    if grasp is None:
        return None
    if release is None:
        Tg = end_effector_poses(C[grasp : grasp + 1])[0]
        return CubeFromCsv(events, grasp, None, Tg, cube_pose_at_grasp(Tg), None, None)
    Tg, Tr = end_effector_poses(C[[grasp, release]])
    taken = cube_pose_at_grasp(Tg)
    T_sc = carried_cube(Tr, cube_in_gripper(Tg, cube_pose(taken)))
    put = (float(T_sc[0, 3]), float(T_sc[1, 3]), reduce_quarter_turn(math.atan2(T_sc[1, 0], T_sc[0, 0])))
    return CubeFromCsv(events, grasp, release, Tg, taken, T_sc, put)
