"""Planning choices the trajectory generator leaves to its caller.

* the grasp and standoff poses ``T_ce`` from the task's pitch, height and standoff;
* which of the cube's four symmetric grasps (rotations by multiples of 90° about its vertical axis)
  to use at the pick and at the place: the one needing the least rotation from where the gripper
  comes from (``Tse_initial`` for the pick, the pick grasp for the place);
* how long segment 1 must last for the feedback to remove the initial error before the grasp.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .lie import rot_z, rotation_angle, se3_inv, se3_log
from .task import Task
from .trajectory_generator import Segment, plan_segments, segment_steps
from .youbot import (
    ARM_BASE_Z,
    CHASSIS_HEIGHT,
    CUBE_SIZE,
    DEFAULT_JOINT_LIMITS,
    DT,
    J2_HEIGHT,
    J2_OFFSET_X,
    L2,
    L3,
    L4,
    JointLimits,
    end_effector_pose,
)

__all__ = [
    "cube_pose",
    "grasp_transforms",
    "choose_symmetric",
    "settle_time",
    "error_envelope",
    "planar_arm_ik",
    "nominal_posture",
    "Plan",
    "plan_task",
    "SETTLE_ERROR",
]

#: Segment 1 is made long enough for the initial error to decay to this norm (100× below the 1e-3
#: that counts as converged), so the error is gone well before the gripper reaches the cube.
SETTLE_ERROR = 1e-5
#: ... but never longer than this [s]: a slower controller is the user's choice and shows in X_err.
MAX_SETTLE = 60.0


def cube_pose(xytheta: npt.ArrayLike) -> NDArray[np.float64]:
    """T_sc of a cube resting on the floor at ``(x, y, θ)``: its centre half an edge up.

    Example Input: ``cube_pose([0, -1, -np.pi / 2])``
    Output: ``[[0, 1, 0, 0], [-1, 0, 0, -1], [0, 0, 1, 0.025], [0, 0, 0, 1]]``
    """
    x, y, theta = (float(v) for v in xytheta)
    T = np.eye(4)
    T[:3, :3] = rot_z(theta)
    T[:3, 3] = (x, y, CUBE_SIZE / 2)
    return T


def grasp_transforms(
    pitch: float, standoff_height: float, grasp_height: float = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(Tce_grasp, Tce_standoff)``: {e} pitched by ``pitch`` about the cube's y axis.

    ``pitch = π`` points the gripper straight down, ``3π/4`` 45° forward of straight down.  {e} is
    ``grasp_height`` above the cube's centre when grasping and ``standoff_height`` higher still at the
    standoff.  The fingers close along y_e = y_c: on a pair of faces.
    """
    c, s = math.cos(pitch), math.sin(pitch)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    grasp = np.eye(4)
    grasp[:3, :3] = R
    grasp[2, 3] = grasp_height
    standoff = grasp.copy()
    standoff[2, 3] = grasp_height + standoff_height
    return grasp, standoff


def choose_symmetric(
    T_from: npt.ArrayLike, Tsc: npt.ArrayLike, Tce: npt.ArrayLike
) -> tuple[NDArray[np.float64], int]:
    """The cube frame ``Tsc·Rz(jπ/2)`` (j = 0..3) whose grasp ``·Tce`` is the least rotation from T_from.

    Returns the rotated cube frame and j.  Ties go to the smallest j.
    """
    T_from = np.asarray(T_from, dtype=float)
    Tsc = np.asarray(Tsc, dtype=float)
    Tce = np.asarray(Tce, dtype=float)
    best, best_j, best_angle = Tsc, 0, math.inf
    for j in range(4):
        Rz = np.eye(4)
        Rz[:3, :3] = rot_z(j * math.pi / 2)
        cand = Tsc @ Rz
        angle = rotation_angle(T_from[:3, :3].T @ (cand @ Tce)[:3, :3])
        if angle < best_angle - 1e-9:
            best, best_j, best_angle = cand, j, angle
    return best, best_j


def error_envelope(kp: float, ki: float, t: float) -> float:
    """Bound on |e(t)|/|e(0)| for one axis of PI feedback, ``ė = -kp e - ki ∫e`` from ∫e(0) = 0.

    Differentiating gives ``ë + kp ė + ki e = 0`` with ``ė(0) = -kp e(0)``.  With roots
    ``-s1, -s2`` (overdamped) the solution is ``A e^{-s1 t} + B e^{-s2 t}``, ``A = -s1/(s2 - s1)``,
    ``B = s2/(s2 - s1)``; critically damped ``(1 - σt) e^{-σt}``; underdamped (``-σ ± iω``)
    ``e^{-σt}(cos ωt - (σ/ω) sin ωt)``, whose envelope is ``√(1 + σ²/ω²) e^{-σt}``.
    """
    if ki <= 0.0:
        return math.exp(-kp * t)
    disc = kp * kp - 4.0 * ki
    if disc > 1e-12:
        r = math.sqrt(disc)
        s1, s2 = (kp - r) / 2.0, (kp + r) / 2.0
        return (s1 * math.exp(-s1 * t) + s2 * math.exp(-s2 * t)) / (s2 - s1)
    sigma = kp / 2.0
    if disc >= -1e-12:
        return (1.0 + sigma * t) * math.exp(-sigma * t)
    omega = math.sqrt(-disc) / 2.0
    return math.sqrt(1.0 + (sigma / omega) ** 2) * math.exp(-sigma * t)


def settle_time(Kp: NDArray[np.float64], Ki: NDArray[np.float64], initial_error: float) -> float:
    """Time [s] for PI feedback to shrink an error of norm ``initial_error`` below ``SETTLE_ERROR``.

    Uses ``error_envelope`` of the slowest axis (diagonal gains; the linearised error dynamics of
    Eq. 13.37 are exactly ``ė = -Kp e - Ki ∫e`` when the twist is tracked).  Returns 0 when there is
    no feedback or the error is already small, and at most ``MAX_SETTLE``.
    """
    if initial_error <= SETTLE_ERROR:
        return 0.0
    ratio = SETTLE_ERROR / initial_error
    worst = 0.0
    for kp, ki in zip(np.diag(Kp).tolist(), np.diag(Ki).tolist()):
        if kp <= 1e-9 and ki <= 1e-9:
            return 0.0  # feedforward only on this axis: no time makes it converge
        if kp <= 1e-9 or error_envelope(kp, ki, MAX_SETTLE) > ratio:
            return MAX_SETTLE  # pure I (undamped) or too slow
        lo, hi = 0.0, MAX_SETTLE
        for _ in range(60):  # bisection on the monotone envelope bound
            mid = 0.5 * (lo + hi)
            if error_envelope(kp, ki, mid) > ratio:
                lo = mid
            else:
                hi = mid
        worst = max(worst, hi)
    return worst


def planar_arm_ik(radius: float, height: float, pitch: float) -> NDArray[np.float64] | None:
    """Arm angles (J1 = J5 = 0, elbow with J3 < 0) putting {e} at ``radius`` ahead of the J1 axis,
    ``height`` above the floor, with z_e pitched by ``pitch`` from straight up (π: pointing down).

    Returns None when the point is out of reach.

    Example Input: ``planar_arm_ik(0.28, 0.075, math.radians(165))``
    Output: ``[0, -0.607, -1.675, -0.598, 0]`` (the pitches sum to -165°)
    """
    a4 = -pitch  # cumulative pitch of the last link: z_e = (-sin a4, cos a4) in (radial, up)
    er = radius - J2_OFFSET_X
    ez = height - (CHASSIS_HEIGHT + ARM_BASE_Z + J2_HEIGHT)
    wr, wz = er + L4 * math.sin(a4), ez - L4 * math.cos(a4)  # the J4 axis
    c3 = (wr * wr + wz * wz - L2 * L2 - L3 * L3) / (2.0 * L2 * L3)
    if abs(c3) > 1.0:
        return None
    j3 = -math.acos(c3)
    A, B = L2 + L3 * math.cos(j3), L3 * math.sin(j3)
    j2 = math.atan2(-wr, wz) - math.atan2(B, A)
    return np.array([0.0, j2, j3, a4 - j2 - j3, 0.0])


def nominal_posture(
    pitch: float,
    grasp_height: float,
    standoff_height: float,
    limits: JointLimits | None = DEFAULT_JOINT_LIMITS,
) -> NDArray[np.float64]:
    """The arm posture the null-space term pulls toward: ready to grasp, far from the limits.

    {e} at the grasp pitch, halfway between the grasp and standoff heights, at the reach (distance
    ahead of J1) that maximises the smallest distance of J2..J4 to their limits at both the grasp
    and the standoff height.  The base then parks so that the cube lies at that reach.
    """
    lim = limits if limits is not None else DEFAULT_JOINT_LIMITS
    low = CUBE_SIZE / 2 + grasp_height
    high = low + standoff_height
    best, best_margin = None, -math.inf
    for radius in np.arange(0.12, 0.55, 0.0025):
        margin = math.inf
        for h in (low, high):
            th = planar_arm_ik(float(radius), h, pitch)
            if th is None:
                margin = -math.inf
                break
            margin = min(margin, float(np.min(th[1:4] - lim.lower[1:4])), float(np.min(lim.upper[1:4] - th[1:4])))
        if margin > best_margin:
            best, best_margin = float(radius), margin
    if best is None:
        raise ValueError("no reach puts the gripper at the grasp height")  # pitch is validated
    th = planar_arm_ik(best, 0.5 * (low + high), pitch)
    assert th is not None
    return th


class Plan(NamedTuple):
    """The planner's output: segments plus the choices made."""

    segments: list[Segment]
    Tsc_pick: NDArray[np.float64]  #: cube frame used at the pick (a symmetric copy of the initial)
    Tsc_place: NDArray[np.float64]  #: cube frame used at the place
    Tce_grasp: NDArray[np.float64]
    Tce_standoff: NDArray[np.float64]
    pick_symmetry: int  #: j of Rz(jπ/2) chosen at the pick
    place_symmetry: int
    initial_error: NDArray[np.float64]  #: X_err at t = 0, (ω, v)
    settle: float  #: minimum segment-1 duration for convergence [s]
    posture: NDArray[np.float64]  #: nominal arm posture (J1..J5) of the null-space term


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
    settle = task.settle if task.settle is not None else settle_time(task.Kp, task.Ki, float(np.linalg.norm(e0)))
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
    )
    posture = nominal_posture(task.grasp_pitch, task.grasp_height, task.standoff_height, task.joint_limits)
    return Plan(segments, Tsc0, Tsc1, grasp, standoff, j0, j1, e0, settle, posture)
