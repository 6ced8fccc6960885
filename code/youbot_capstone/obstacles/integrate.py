"""The plan of a task with obstacles: segments 1 and 5 become planned whole-robot transits.

``plan_with_obstacles(task, plan)`` takes the obstacle-free plan (its grasp transforms, settle time
and nominal posture) and returns one whose

* pick and place grasps are chosen among the cube's symmetric grasps so that the robot keeps the
  clearance (``transits``);
* segments 1 and 5 are ``PlannedSegment``s: their {e} reference is the forward kinematics of the
  planned whole-robot path, time-parametrised within the speed limits, and their planned
  configurations are the control loop's configuration targets (the null-space pull);
* segment 1's reference is the planned path offset by the initial error as the feedback removes it
  (``transits.error_offsets``), so the robot absorbs the initial error while staying on the path;
* the vertical segments (2, 4, 6, 8) and the gripper holds get configuration targets too: the
  chassis stays where the grasp was planned and the arm follows the planar IK of each pose.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from ..trajectory_generator import MIN_MOTION_TIME, Segment, plan_segments
from ..youbot import DT, cube_pose, end_effector_poses
from .planner import NoPathError, import_ompl
from .transits import (
    GraspCandidate,
    ObstaclePlan,
    error_offsets,
    offset_poses,
    plan_obstacle_transits,
    transit_reference,
)

__all__ = ["PLANNED_KIND", "NoPathError", "PlannedSegment", "plan_with_obstacles"]

#: The kind of an obstacle-planned transit segment (``Plan.line_ranges(PLANNED_KIND)``).
PLANNED_KIND = "planned_transit"


@dataclasses.dataclass(frozen=True, kw_only=True, eq=False)
class PlannedSegment(Segment):
    """A segment whose poses were planned, not interpolated: ``planned`` holds them for the ``k`` it
    was planned at (one per 0.01/k s after the start)."""

    planned: NDArray[np.float64]  #: (steps·k, 4, 4)
    planned_k: int = 1

    def poses(self, k: int = 1) -> NDArray[np.float64]:
        """The planned poses at ``k`` per 0.01 s: as planned, or every (planned_k / k)-th of them."""
        if k == self.planned_k:
            return self.planned.copy()
        if k < 1 or self.planned_k % k:
            raise ValueError(f"this segment was planned at k = {self.planned_k}: poses at k = {k} need a divisor")
        step = self.planned_k // k
        return self.planned[step - 1 :: step].copy()


def _with_rates(targets: NDArray[np.float64], before: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per-line targets (L, 8) and their rates over each line [1/s], (L, 16); ``before`` is the planned
    configuration at the segment's start."""
    rates = np.diff(np.concatenate((before[None, :8], targets[:, :8])), axis=0) / DT
    return np.concatenate((targets[:, :8], rates), axis=1)


def _vertical_targets(seg: Segment, cand: GraspCandidate, k: int) -> NDArray[np.float64]:
    """Per-line configuration targets of a straight up/down segment (or a hold) at a grasp: the chassis
    where the grasp was planned, the arm interpolated between the planned grasp and standoff postures
    by the height of each line's {e}."""
    z = seg.poses(k)[k - 1 :: k, 2, 3]
    T = end_effector_poses(cand.vertical[[0, -1]])
    low, high = float(T[0, 2, 3]), float(T[1, 2, 3])
    frac = np.clip((z - low) / max(high - low, 1e-12), 0.0, 1.0)
    samples = np.linspace(0.0, 1.0, len(cand.vertical))
    return np.stack([np.interp(frac, samples, cand.vertical[:, j]) for j in range(8)], axis=1)


def plan_with_obstacles(task, plan):
    """The plan of ``task`` (which has obstacles) from its obstacle-free ``plan``; see the module
    docstring.  Raises ``NoPathError`` naming the segment that could not be planned."""
    import_ompl()  # a task with obstacles needs the plan extra, even when straight lines happen to be free
    k = task.k
    op: ObstaclePlan = plan_obstacle_transits(
        tuple(task.obstacles), clearance=task.clearance, seed=task.planner_seed, robot_initial=task.robot_initial,
        Tse_initial=task.Tse_initial, Tsc_initial=cube_pose(task.cube_initial), Tsc_goal=cube_pose(task.cube_goal),
        Tce_grasp=plan.Tce_grasp, posture=plan.posture, pitch=task.grasp_pitch, grasp_height=task.grasp_height,
        standoff_height=task.standoff_height, symmetric_grasps=task.symmetric_grasps,
        iterations=task.planner_iterations, limits=task.joint_limits,
    )
    speeds = dict(max_linear_speed=task.max_linear_speed, max_angular_speed=task.max_angular_speed,
                  max_wheel_speed=task.max_wheel_speed, max_joint_speed=task.max_joint_speed)
    lines1, cfg1, poses1 = transit_reference(op.transit1, k=k, time_scaling=task.time_scaling,
                                             min_time=max(plan.settle, MIN_MOTION_TIME), **speeds)
    lines5, cfg5, poses5 = transit_reference(op.transit5, k=k, time_scaling=task.time_scaling,
                                             min_time=MIN_MOTION_TIME, **speeds)
    poses1 = offset_poses(poses1, error_offsets(plan.initial_error, task.Kp, task.Ki, lines1 * k, DT / k))
    base = plan_segments(
        task.Tse_initial, op.pick.Tsc, op.place.Tsc, plan.Tce_grasp, plan.Tce_standoff,
        max_linear_speed=task.max_linear_speed, max_angular_speed=task.max_angular_speed, method=task.method,
        time_scaling=task.time_scaling, hold_lines=task.gripper_lines,
        durations=[lines1 * DT, None, None, None, lines5 * DT, None, None, None], base_still=task.base_still,
    )
    segments = []
    for i, seg in enumerate(base):
        fields = {f.name: getattr(seg, f.name) for f in dataclasses.fields(Segment)}
        if i in (0, 4):
            poses, cfg, lines = (poses1, cfg1, lines1) if i == 0 else (poses5, cfg5, lines5)
            poses[-1] = seg.end
            before = op.transit1.configs[0] if i == 0 else op.transit5.configs[0]
            fields.update(kind=PLANNED_KIND, name=seg.name + " (planned around the obstacles)", steps=lines,
                          targets=_with_rates(cfg[k - 1 :: k], before))
            segments.append(PlannedSegment(**fields, planned=poses, planned_k=k))
        else:
            cand = op.pick if i < 4 else op.place
            targets = _vertical_targets(seg, cand, k)
            before = segments[-1].targets[-1, :8]
            segments.append(dataclasses.replace(seg, targets=_with_rates(targets, before)))
    from ..feasibility import check_control_work

    check_control_work(1 + sum(seg.steps for seg in segments), k)
    return dataclasses.replace(
        plan, segments=tuple(segments), Tsc_pick=op.pick.Tsc, Tsc_place=op.place.Tsc,
        pick_symmetry=op.pick.symmetry, place_symmetry=op.place.symmetry, transits=op,
    )
