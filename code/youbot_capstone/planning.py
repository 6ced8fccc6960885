"""``plan_task``: from a task to the plan the control loop follows.

It puts together what the floors below provide: the grasp frames and the symmetric-grasp choice
(``grasps``), the segment-1 duration the feedback needs (``settling``), the segments
(``trajectory_generator``), the nominal arm posture (``inverse_kinematics``), and, for the task
variants, the throw phase (``throw``) and transits planned around obstacles (``obstacles.integrate``).
"""

from __future__ import annotations

import numpy as np

from .feasibility import check_control_work
from .grasps import choose_symmetric, grasp_transforms
from .inverse_kinematics import nominal_posture, planar_arm_ik  # noqa: F401  (planar_arm_ik: importable from here too)
from .lie import se3_inv, se3_log
from .plan import Plan
from .settling import MAX_SETTLE, SETTLE_FACTOR, error_response, settle_time  # noqa: F401  (importable from here too)
from .task import Task
from .trajectory_generator import plan_segments, segment_steps
from .youbot import DT, cube_pose, end_effector_pose

__all__ = ["plan_task", "Plan"]


def plan_task(task: Task) -> Plan:
    """Grasp poses, symmetric-grasp choice and segment durations for a task."""
    grasp, standoff = grasp_transforms(task.grasp_pitch, task.standoff_height, task.grasp_height)
    Tsc0, Tsc1 = cube_pose(task.cube_initial), cube_pose(task.cube_goal)
    j0 = j1 = 0
    if task.symmetric_grasps:
        Tsc0, j0 = choose_symmetric(task.Tse_initial, Tsc0, grasp)
        Tsc1, j1 = choose_symmetric(Tsc0 @ grasp, Tsc1, grasp)
    X0 = end_effector_pose(task.robot_initial)
    e0 = se3_log(se3_inv(X0) @ task.Tse_initial)
    capped = False
    if task.settle is not None:
        settle = task.settle
    else:
        settle, capped = settle_time(task.Kp, task.Ki, float(np.linalg.norm(e0)), task.k)
    auto1 = segment_steps(
        task.Tse_initial, Tsc0 @ standoff, task.max_linear_speed, task.max_angular_speed,
        method=task.method, time_scaling=task.time_scaling,
    ) * DT
    segments = plan_segments(
        task.Tse_initial, Tsc0, Tsc1, grasp, standoff,
        max_linear_speed=task.max_linear_speed,
        max_angular_speed=task.max_angular_speed,
        method=task.method,
        time_scaling=task.time_scaling,
        hold_lines=task.gripper_lines,
        durations=[max(auto1, settle)] + [None] * 7,
        base_still=task.base_still,
    )
    check_control_work(sum(seg.steps for seg in segments) + 1, task.k)  # before anything is allocated
    posture = nominal_posture(task.grasp_pitch, task.grasp_height, task.standoff_height, task.joint_limits)
    throw = None
    if task.throw_target is not None:  # segments 5-8 become the throw phase
        from .throw.segments import plan_throw_phase

        segments, throw = plan_throw_phase(task, segments[:4], posture)
    plan = Plan(
        segments=segments, Tsc_pick=Tsc0, Tsc_place=Tsc1, Tce_grasp=grasp, Tce_standoff=standoff,
        pick_symmetry=j0, place_symmetry=j1, initial_error=e0, settle=settle, posture=posture,
        motion_time=auto1, settle_capped=capped, throw=throw,
    )
    if task.obstacles:  # segments 1 and 5 planned around them (the plan extra: OMPL)
        from .obstacles.integrate import plan_with_obstacles

        plan = plan_with_obstacles(task, plan)
    return plan
