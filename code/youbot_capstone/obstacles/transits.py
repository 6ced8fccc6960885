"""Grasp and place among obstacles, and the two planned transits of the capstone.

For the pick and for the place, each of the cube's four symmetric grasps fixes a chassis pose: the
arm in its grasp-ready posture (J1 = J5 = 0, {e} at the nominal reach ahead of J1) puts the chassis
behind the cube, facing along the grasp's approach.  A candidate counts when the robot keeps the
clearance there all the way from the standoff down to the grasp (carrying the cube on the way up at
the pick and down at the place).  Candidates are tried in the order the obstacle-free planner would
prefer them (least rotation: from ``Tse_initial`` at the pick, from the pick grasp at the place), and
the first whose transits can be planned is taken — so a cube 20 cm from a wall is picked from the
open side, and an obstacle-free task makes the same choice as without the planner.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ..collision import min_clearance
from ..inverse_kinematics import planar_arm_ik
from ..lie import rot_z, rotation_angle, se3_inv, so3_exp_many
from ..settling import error_transition
from ..youbot import ARM_BASE_X, CUBE_SIZE, JointLimits, arm_plane, end_effector_poses, lines_for
from .geometry import DEFAULT_ITERATIONS, Obstacle, min_obstacle_distance
from .planner import (
    PLANNING_MARGIN,
    NoPathError,
    TransitPath,
    path_costs,
    plan_path,
    time_parametrise,
)

__all__ = ["GraspCandidate", "ObstaclePlan", "plan_obstacle_transits", "transit_reference", "error_offsets"]

#: Candidates whose transit fails to plan, per segment, before the planner says no: each failure costs
#: the whole iteration budget, and a fourth grasp rarely opens a way the first three did not.
MAX_FAILED_PLANS = 4
#: Points checked along each vertical standoff-grasp motion.
_VERTICAL_SAMPLES = 6


@dataclass(frozen=True)
class GraspCandidate:
    """One of the cube's symmetric grasps and the whole-robot configurations that make it."""

    symmetry: int  #: j of Rz(jπ/2)
    Tsc: NDArray[np.float64]  #: the rotated cube frame
    standoff: NDArray[np.float64]  #: (8,) configuration at the standoff
    grasp: NDArray[np.float64]  #: (8,) configuration at the grasp
    vertical: NDArray[np.float64]  #: (S, 8) configurations from the grasp up to the standoff
    rotation: float  #: rotation [rad] from where the gripper comes from (the ordering criterion)


@dataclass
class ObstaclePlan:
    """The choices and the two planned transits."""

    pick: GraspCandidate
    place: GraspCandidate
    transit1: TransitPath  #: robot start -> pick standoff
    transit5: TransitPath  #: pick standoff -> place standoff (carrying the cube)
    cube_in_e: NDArray[np.float64]  #: the carried cube's centre in {e} [m]
    planning_time: float = 0.0  #: [s] wall time (reported, never a stopping criterion)
    notes: list[str] = field(default_factory=list)


def _arm_ik(radius: float, height: float, pitch: float) -> NDArray[np.float64]:
    th = planar_arm_ik(radius, height, pitch)
    if th is None:  # the nominal reach was chosen so that both heights are reachable
        raise NoPathError(f"the arm cannot reach {height:.3f} m at {radius:.3f} m")
    return th


#: Arm yaws J1 [rad] tried at each grasp, in this order: straight ahead first; beside the chassis
#: when an obstacle leaves no room behind the cube (the chassis then parks at an angle to the approach;
#: at ±1.0 the capsule model has the forearm over the chassis corner, at ±1.4 beside it).
ARM_YAWS = (0.0, 0.5, -0.5, 1.4, -1.4)


def candidates(
    Tsc: NDArray[np.float64], grasp: NDArray[np.float64], T_from: NDArray[np.float64], *, radius: float,
    pitch: float, grasp_height: float, standoff_height: float, arm_yaws: tuple[float, ...] = ARM_YAWS,
) -> list[GraspCandidate]:
    """The cube's four symmetric grasps, each with the chassis poses of the arm yaws ``arm_yaws``: in
    order of the yaw's place in ``arm_yaws``, then of least rotation from ``T_from``."""
    low = CUBE_SIZE / 2 + grasp_height
    high = low + standoff_height
    heights = np.linspace(low, high, _VERTICAL_SAMPLES)
    arms = np.array([_arm_ik(radius, float(h), pitch) for h in heights])
    out = []
    for level, j1 in enumerate(arm_yaws):
        for j in range(4):
            Rz = np.eye(4)
            Rz[:3, :3] = rot_z(j * math.pi / 2)
            cand = Tsc @ Rz
            Te = cand @ grasp
            approach = math.atan2(cand[1, 0], cand[0, 0])  # {e}'s yaw φ + J1: along x_c
            phi = approach - j1
            base = (Te[0, 3] - ARM_BASE_X * math.cos(phi) - radius * math.cos(approach),
                    Te[1, 3] - ARM_BASE_X * math.sin(phi) - radius * math.sin(approach))
            vertical = np.empty((_VERTICAL_SAMPLES, 8))
            vertical[:, 0], vertical[:, 1], vertical[:, 2] = phi, base[0], base[1]
            vertical[:, 3:8] = arms
            vertical[:, 3] = j1
            angle = rotation_angle(T_from[:3, :3].T @ Te[:3, :3])
            out.append((level, round(angle, 9), j,
                        GraspCandidate(j, cand, vertical[-1].copy(), vertical[0].copy(), vertical, angle)))
    out.sort(key=lambda c: c[:3])
    return [c[-1] for c in out]


def _limits_ok(cand: GraspCandidate, limits: JointLimits | None) -> bool:
    return joint_limits_ok(cand.vertical, limits)


def _vertical_ok(obstacles: tuple[Obstacle, ...], cand: GraspCandidate, threshold: float,
                 cube_in_e: NDArray[np.float64]) -> bool:
    """The robot keeps ``threshold`` from the standoff down to the grasp, with and without the cube."""
    if min_clearance(cand.vertical[:, 3:8]).min() < 0.0:
        return False
    if not obstacles:
        return True
    T = end_effector_poses(cand.vertical)
    centres = T[:, :3, :3] @ cube_in_e + T[:, :3, 3]
    d_empty = min_obstacle_distance(obstacles, cand.vertical)
    d_full = min_obstacle_distance(obstacles, cand.vertical, centres)
    return bool(min(d_empty.min(), d_full.min()) >= threshold)


def plan_obstacle_transits(
    obstacles: tuple[Obstacle, ...], *, clearance: float, seed: int, robot_initial: npt.ArrayLike,
    Tse_initial: npt.ArrayLike, Tsc_initial: NDArray[np.float64], Tsc_goal: NDArray[np.float64],
    Tce_grasp: NDArray[np.float64], posture: NDArray[np.float64], pitch: float, grasp_height: float,
    standoff_height: float, symmetric_grasps: bool = True, iterations: int = DEFAULT_ITERATIONS,
    limits: JointLimits | None = None,
) -> ObstaclePlan:
    """Choose the pick and place grasps and plan both transits (see the module docstring).

    ``posture`` is the grasp-ready arm posture (``planning.nominal_posture``); its reach sets the
    chassis poses.  Raises ``NoPathError`` with one line naming the segment when nothing works.
    """
    t0 = time.perf_counter()
    obstacles = tuple(obstacles)
    radius = float(arm_plane(np.asarray(posture)[None, :4])["rl"][0])
    cube_in_e = (se3_inv(Tce_grasp) @ np.array([0.0, 0.0, 0.0, 1.0]))[:3]
    threshold = clearance + PLANNING_MARGIN
    kw = dict(radius=radius, pitch=pitch, grasp_height=grasp_height, standoff_height=standoff_height)
    start = np.asarray(robot_initial, dtype=float)[:8]
    picks = candidates(Tsc_initial, Tce_grasp, np.asarray(Tse_initial, dtype=float), **kw)
    if not symmetric_grasps:
        picks = [c for c in picks if c.symmetry == 0]
    picks_ok = (c for c in picks if _limits_ok(c, limits) and _vertical_ok(obstacles, c, threshold, cube_in_e))
    resting = Obstacle("box", (float(Tsc_initial[0, 3]), float(Tsc_initial[1, 3])), CUBE_SIZE,
                       size=(CUBE_SIZE, CUBE_SIZE), yaw=math.atan2(Tsc_initial[1, 0], Tsc_initial[0, 0]))
    failures: list[str] = []
    failed = {1: 0, 5: 0}
    picked = False
    for pick in picks_ok:
        picked = True
        if failed[1] >= MAX_FAILED_PLANS or failed[5] >= MAX_FAILED_PLANS:
            break
        try:
            t1 = plan_path(start, pick.standoff, obstacles, clearance=clearance, seed=seed,
                           chassis_only=(resting,), name="1 (to pick standoff)", iterations=iterations)
        except NoPathError as exc:
            failures.append(str(exc))
            failed[1] += 1
            continue
        places = candidates(Tsc_goal, Tce_grasp, pick.Tsc @ Tce_grasp, **kw)
        if not symmetric_grasps:
            places = [c for c in places if c.symmetry == 0]
        places_ok = (c for c in places if _limits_ok(c, limits) and _vertical_ok(obstacles, c, threshold, cube_in_e))
        any_place = False
        for place in places_ok:
            any_place = True
            if failed[5] >= MAX_FAILED_PLANS:
                break
            try:
                t5 = plan_path(pick.standoff, place.standoff, obstacles, clearance=clearance, seed=seed,
                               cube_in_e=cube_in_e, name="5 (to place standoff)", iterations=iterations)
            except NoPathError as exc:
                failures.append(str(exc))
                failed[5] += 1
                continue
            return ObstaclePlan(pick, place, t1, t5, cube_in_e, time.perf_counter() - t0)
        if not any_place:
            failures.append("segment 6 (down to place): no grasp at the goal keeps the clearance from the obstacles")
            break  # the same for every pick
    if not picked:
        raise NoPathError("segment 2 (down to grasp): no grasp of the cube keeps the clearance from the obstacles")
    # the most informative failure: the latest segment any candidate reached
    failures.sort(key=lambda s: s.split(":")[0], reverse=True)
    raise NoPathError(failures[0])


def transit_reference(
    path: TransitPath, *, k: int, time_scaling: int, min_time: float, max_linear_speed: float,
    max_angular_speed: float, max_wheel_speed: float, max_joint_speed: float,
) -> tuple[int, NDArray[np.float64], NDArray[np.float64]]:
    """Time-parametrise a transit: ``(lines, configs (lines·k, 8), poses (lines·k, 4, 4))`` after its start.

    The duration is the smallest multiple of 0.01 s at which {e} stays within the reference speeds and
    the wheels and joints within ``SPEED_SHARE`` of their limits under the time scaling, and at least
    ``min_time``; the poses are the forward kinematics of the configurations.
    """
    peak = {3: 1.5, 5: 1.875}[time_scaling]
    poses = end_effector_poses(path.configs)
    costs = path_costs(
        path.configs, poses, max_linear_speed=max_linear_speed, max_angular_speed=max_angular_speed,
        max_wheel_speed=max_wheel_speed, max_joint_speed=max_joint_speed,
    )
    need = peak * float(costs.sum())
    lines = max(1, lines_for(max(need, min_time)))
    configs = time_parametrise(path.configs, costs, lines * k, time_scaling)
    return lines, configs, end_effector_poses(configs)


def error_offsets(e0: npt.ArrayLike, Kp: NDArray[np.float64], Ki: NDArray[np.float64], n: int,
                  dt: float) -> NDArray[np.float64]:
    """e(t_i), i = 1..n: the initial error as the feedback removes it, ``ė = -Kp e - Ki ∫e``, exactly
    stepped (the 12-state transition matrix ``settling.error_transition``); the last value is pulled linearly to zero.

    Segment 1's reference is the planned path offset by this error: with the feedforward of Eq. 13.37
    the commanded twist is then exactly the planned path's twist (the error term and the offset's rate
    cancel), so the robot absorbs the initial error while staying on its collision-free path.
    """
    A = np.zeros((12, 12))
    A[:6, :6], A[:6, 6:] = -np.asarray(Kp), -np.asarray(Ki)
    A[6:, :6] = np.eye(6)
    Phi = error_transition(A * dt)
    z = np.concatenate((np.asarray(e0, dtype=float), np.zeros(6)))
    out = np.empty((n, 6))
    for i in range(n):
        z = Phi @ z
        out[i] = z[:6]
    out -= (np.arange(1, n + 1) / n)[:, None] * out[-1]
    return out


def offset_poses(poses: NDArray[np.float64], offsets: NDArray[np.float64]) -> NDArray[np.float64]:
    """``poses[i] · exp([offsets[i]])`` (n, 4, 4), the exponential of each twist (ω, v) in closed form:
    R = exp([ω]), p = (I + a[ω] + b[ω]²) v with a = (1 - cos θ)/θ², b = (θ - sin θ)/θ³ (their series
    below θ = 1e-4)."""
    w, v = offsets[:, :3], offsets[:, 3:]
    th = np.linalg.norm(w, axis=1)
    small = th < 1e-4
    ts = np.where(small, 1.0, th)
    a = np.where(small, 0.5 - th**2 / 24.0, (1.0 - np.cos(ts)) / ts**2)
    b = np.where(small, 1.0 / 6.0 - th**2 / 120.0, (ts - np.sin(ts)) / ts**3)
    wxv = np.cross(w, v)
    p = v + a[:, None] * wxv + b[:, None] * np.cross(w, wxv)
    E = np.zeros((len(offsets), 4, 4))
    E[:, :3, :3] = so3_exp_many(w)
    E[:, :3, 3] = p
    E[:, 3, 3] = 1.0
    return poses @ E


def joint_limits_ok(configs: NDArray[np.float64], limits: JointLimits | None) -> bool:
    """Every arm angle of the configurations within the limits (blends of valid postures are)."""
    if limits is None:
        return True
    th = configs[:, 3:8]
    return bool(np.all(th >= limits.lower - 1e-9) and np.all(th <= limits.upper + 1e-9))
