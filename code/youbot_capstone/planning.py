"""Planning choices the trajectory generator leaves to its caller.

* the grasp and standoff poses ``T_ce`` from the task's pitch, height and standoff;
* which of the cube's four symmetric grasps (rotations by multiples of 90° about its vertical axis)
  to use at the pick and at the place: the one needing the least rotation from where the gripper
  comes from (``Tse_initial`` for the pick, the pick grasp for the place);
* how long segment 1 must last for the feedback to remove the initial error before the grasp.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .errors import PlanningError
from .feasibility import check_control_work
from .feedback_control import gain_diagonal
from .lie import relative_twists, rot_z, rotation_angle, se3_inv, se3_log
from .task import Task
from .trajectory_generator import Segment, plan_segments, segment_steps, trajectory_rows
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
    "error_response",
    "planar_arm_ik",
    "nominal_posture",
    "Plan",
    "plan_task",
    "CONVERGED",
    "SETTLE_FACTOR",
]

#: |X_err| below this counts as converged (the course's "very little error").
CONVERGED = 1e-3
#: Segment 1 lasts at least this many times as long as the feedback needs to bring |X_err| below
#: CONVERGED, so the error is gone by about halfway through it, well before the grasp.
SETTLE_FACTOR = 2.0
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


def _gain_modes(Kp: NDArray[np.float64], Ki: NDArray[np.float64]) -> list[tuple[float, float]]:
    """(kp, ki) of each independent axis of ``ė = -Kp e - Ki ∫e``.

    Diagonal gains: their diagonals.  Commuting symmetric gains: the eigenvalues in a common
    eigenbasis.  Otherwise (no common basis) every pairing of the extreme eigenvalues, which brackets
    the slowest behaviour.
    """
    dp, di = gain_diagonal(Kp), gain_diagonal(Ki)
    if dp is not None and di is not None:
        return list(zip(dp.tolist(), di.tolist()))
    lam, U = np.linalg.eigh(Kp)
    Ki_u = U.T @ Ki @ U
    if np.abs(Ki_u - np.diag(np.diag(Ki_u))).max() <= 1e-9 * max(1.0, np.abs(Ki).max()):
        return list(zip(lam.tolist(), np.diag(Ki_u).tolist()))
    mu = np.linalg.eigvalsh(Ki)
    return [(float(a), float(b)) for a in (lam.min(), lam.max()) for b in (mu.min(), mu.max())]


def _expm2(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """exp(M) of a 2×2 matrix by scaling and squaring: exact (to rounding) for any ‖M‖.

    M is halved until ‖M‖ ≤ 1/2 (where 18 Taylor terms are exact to 1e-20), the series summed, then
    squared back.  A plain Taylor series of a large M (a fast mode over 0.01 s: kp = 5000 gives
    ‖M‖ = 50) has not converged after 30 terms and overflows when powered.
    """
    norm = float(np.abs(M).sum(axis=1).max())
    squarings = max(0, math.ceil(math.log2(norm / 0.5))) if norm > 0.5 else 0
    A = M / 2.0**squarings
    Phi, term = np.eye(2), np.eye(2)
    for n in range(1, 18):
        term = term @ A / n
        Phi = Phi + term
    for _ in range(squarings):
        Phi = Phi @ Phi
    return Phi


def error_response(kp: float, ki: float, t_end: float = MAX_SETTLE, h: float = 0.01,
                   k: int = 1) -> NDArray[np.float64]:
    """|e(t)| / |e(0)| on t = 0, h/k, 2h/k, ... for one axis of PI feedback, ``ė = -kp e - ki ∫e``.

    The state (e, ∫e) evolves by the exact transition matrix Φ = exp(A h/k) of
    ``A = [[-kp, -ki], [1, 0]]`` from (1, 0): the linearised error dynamics of Eq. 13.37 when the
    commanded twist is achieved, sampled at every control step (k per 0.01 s line).  Exact for every
    damping (no closed-form case split to blow up near critical damping) and every speed of mode
    (Φ by scaling and squaring).
    """
    step = h / k
    Phi = _expm2(np.array([[-kp, -ki], [1.0, 0.0]]) * step)
    # Powers Φ^0..Φ^(k-1) within a line, then one Φ^k jump a line: a loop over lines, not steps.
    within = np.empty((k, 2, 2))
    within[0] = np.eye(2)
    for j in range(1, k):
        within[j] = Phi @ within[j - 1]
    jump = Phi @ within[k - 1]
    n_steps = int(round(t_end / step))
    n_lines = n_steps // k + 1
    starts = np.empty((n_lines, 2))
    x = np.array([1.0, 0.0])
    for i in range(n_lines):
        starts[i] = x
        x = jump @ x
    # e at step i·k + j is (Φ^j x_i)[0]
    e = np.einsum("jb,ib->ij", within[:, 0, :], starts).reshape(-1)
    return np.abs(e[: n_steps + 1])


def settle_time(Kp: NDArray[np.float64], Ki: NDArray[np.float64], initial_error: float,
                k: int = 1) -> tuple[float, bool]:
    """Minimum duration [s] of segment 1 for the feedback to remove an initial error of that norm.

    ``SETTLE_FACTOR`` times the first time after which the error of every fed-back axis stays below
    ``CONVERGED`` for good (the supremum of ``error_response`` over all later control steps, k per
    0.01 s).  Axes without proportional feedback are skipped (nothing would make them converge), so
    pure feedforward gives 0.  Returns (time, capped) with capped True when even ``MAX_SETTLE`` is
    not enough.
    """
    if initial_error <= CONVERGED:
        return 0.0, False
    ratio = CONVERGED / initial_error
    worst = 0.0
    h = 0.01
    for kp, ki in sorted(set(_gain_modes(Kp, Ki))):
        if kp <= 1e-9:
            continue
        tail = _response_tail(kp, max(ki, 0.0), h, k)
        below = np.flatnonzero(tail <= ratio)
        if len(below) == 0:
            return MAX_SETTLE, True
        worst = max(worst, SETTLE_FACTOR * below[0] * h / k)
    return min(worst, MAX_SETTLE), False


@functools.lru_cache(maxsize=64)
def _response_tail(kp: float, ki: float, h: float, k: int) -> NDArray[np.float64]:
    """sup over later steps of ``error_response`` (read-only), kept per gain mode: it depends on the
    gains and k only, so a sweep of tasks with the same gains computes it once per process."""
    response = error_response(kp, ki, MAX_SETTLE / SETTLE_FACTOR, h, k)
    tail = np.maximum.accumulate(response[::-1])[::-1]
    tail.setflags(write=False)
    return tail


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
    and the standoff height.  The base then parks so that the cube lies at that reach.  Raises
    ``PlanningError`` (``trajectory.grasp_pitch``) when no reach keeps both postures within the limits.
    """
    key = None if limits is None else (tuple(np.asarray(limits.lower, float).tolist()),
                                       tuple(np.asarray(limits.upper, float).tolist()))
    return _nominal_posture(float(pitch), float(grasp_height), float(standoff_height), key).copy()


@functools.lru_cache(maxsize=64)
def _nominal_posture(pitch: float, grasp_height: float, standoff_height: float,
                     limits_key: tuple[tuple[float, ...], tuple[float, ...]] | None) -> NDArray[np.float64]:
    """``nominal_posture`` on hashable inputs, kept: a sweep's tasks share their arm settings."""
    limits = None if limits_key is None else JointLimits(np.array(limits_key[0]), np.array(limits_key[1]))
    lim = limits if limits is not None else DEFAULT_JOINT_LIMITS  # off: still choose away from them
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
    if best is None or (limits is not None and best_margin < 0.0):
        where = "within the joint limits" if limits is not None else "at all"
        raise PlanningError(
            "trajectory.grasp_pitch",
            f"at {math.degrees(pitch):.0f}° the arm cannot reach the grasp and standoff heights {where} "
            f"(best margin {best_margin:.2f} rad); pitches of 150-180° work with the default limits",
        )
    th = planar_arm_ik(best, 0.5 * (low + high), pitch)
    assert th is not None
    return th


@dataclass(frozen=True, kw_only=True, eq=False)
class Plan:
    """The planner's output: the segments (data, see ``Segment``) plus the choices made.

    Code downstream asks the plan where things happen (``line_ranges("transit")``,
    ``event_lines("close")``, ``base_still_steps(k)``) instead of counting segments.
    """

    segments: tuple[Segment, ...]
    Tsc_pick: NDArray[np.float64]  #: cube frame used at the pick (a symmetric copy of the initial)
    Tsc_place: NDArray[np.float64]  #: cube frame used at the place
    Tce_grasp: NDArray[np.float64]
    Tce_standoff: NDArray[np.float64]
    pick_symmetry: int  #: j of Rz(jπ/2) chosen at the pick
    place_symmetry: int
    initial_error: NDArray[np.float64]  #: X_err at t = 0, (ω, v)
    settle: float  #: minimum segment-1 duration for convergence [s] (the task's, or settle_time's)
    posture: NDArray[np.float64]  #: nominal arm posture (J1..J5) of the null-space term
    motion_time: float = 0.0  #: segment 1's duration from the reference speeds alone [s]
    settle_capped: bool = False  #: the feedback needs more than MAX_SETTLE
    transits: Any = None  #: ``obstacles.transits.ObstaclePlan`` when segments 1 and 5 were planned around obstacles
    throw: Any = None  #: a throw task's ``throw.ThrowPlan`` (segments 5-8 are then the throw phase's)

    def line_ranges(self, kind: str | None = None) -> list[tuple[int, int]]:
        """CSV line ranges ``(first, last)`` of the segments of ``kind`` (all segments if None), in order.

        A segment runs from the line where it starts (the previous one's last) to its own last line.
        """
        out, start = [], 0
        for seg in self.segments:
            if kind is None or seg.kind == kind:
                out.append((start, start + seg.steps))
            start += seg.steps
        return out

    def event_lines(self, event: str) -> list[int]:
        """The CSV lines at which the gripper event ``"close"`` or ``"open"`` happens, in order."""
        lines, start = [], 0
        for seg in self.segments:
            if seg.event == event:
                lines.append(start + 1)  # the segment's first own line carries the new gripper state
            start += seg.steps
        return lines

    @property
    def lines(self) -> int:
        """CSV lines of the reference (one more than its 0.01 s steps)."""
        return 1 + sum(seg.steps for seg in self.segments)

    def reference(self, k: int = 1) -> NDArray[np.float64]:
        """The (N, 13) reference rows at 100·k Hz (``trajectory_rows``)."""
        return trajectory_rows(self.segments, k)

    def feedforward(self, T: NDArray[np.float64], k: int = 1, midpoint: bool = False) -> NDArray[np.float64]:
        """The feedforward twist of every control step along the reference poses ``T`` (N, 4, 4):
        ``log(X_d⁻¹ X_d,next)/Δt``, except in segments that know their own (``twists``: a
        configuration-space segment's planned motion ``J_e(q) q̇``, as for a throw, with J_e where the
        loop evaluates it: ``midpoint`` as ``ControlConstants.midpoint``)."""
        V = relative_twists(T, DT / k)
        start, before = 0, None  # the planned speeds of the step before (a midpoint needs them)
        for seg in self.segments:
            twists = getattr(seg, "twists", None)
            if twists is not None:
                V[start : start + seg.steps * k] = twists(k, midpoint, before)
            before = seg.last_speeds() if twists is not None else None
            start += seg.steps * k
        return V

    def base_still_steps(self, k: int = 1) -> list[bool]:
        """For each control step (0.01/k s), whether the wheels are frozen during it."""
        out: list[bool] = []
        for seg in self.segments:
            out += [seg.base_still] * (seg.steps * k)
        return out

    def configuration_targets(self, k: int = 1) -> list[list[float] | None] | None:
        """For each control step, the planned configuration (φ, x, y, J1..J5) the null-space motion
        pulls toward (None: the nominal posture), or None when no segment has targets."""
        if all(seg.targets is None for seg in self.segments):
            return None
        out: list[list[float] | None] = []
        for seg in self.segments:
            if seg.targets is None:
                out += [None] * (seg.steps * k)
            else:
                targets = np.asarray(seg.targets, dtype=float).reshape(seg.steps, -1)
                out += np.repeat(targets, k, axis=0).tolist()
        return out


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
