"""Milestone 2: the eight-segment end-effector reference trajectory (pure).

Segments (course numbering):

1. ``Tse_initial`` -> standoff above the cube          5. pick standoff -> standoff above the goal
2. standoff -> grasp (straight down)                   6. standoff -> place pose (straight down)
3. close the gripper, hold still                       7. open the gripper, hold still
4. grasp -> standoff (straight up)                     8. place pose -> standoff (straight up)

Each ``Segment`` is data: its kind (``transit``, ``approach``, ``grasp``, ``lift``, ``transit``,
``place``, ``release``, ``retreat``), its gripper event (``close``/``open`` at its first line, or
None), whether the base keeps still during it, its own path and time scaling, optional planned
configuration targets for the control loop, and it produces its own poses (``Segment.poses``).

Motion segments are decoupled Cartesian paths (straight line for the origin, constant-axis rotation
``R₀ exp([ω̂θ] s)``) or constant-screw paths, time-scaled by a cubic or quintic polynomial (Chapter 9).
Each segment's duration is the smallest multiple of 0.01 s at which the peak speed of the origin and
the peak angular speed stay within the stated maxima (a quintic peaks at 15/8 of its mean speed, a
cubic at 3/2).  Gripper segments are ``hold_lines`` identical rows per 0.01 s (63 by default: the
gripper needs up to 0.625 s), the first of them carrying the new gripper state.

The function uses the poses it is given exactly: which of the cube's symmetric grasps to use is the
caller's choice (``youbot_capstone.planning``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .lie import rotation_angle, se3_exp, se3_inv, se3_log, so3_exp_many, so3_log
from .youbot import GRIPPER_LINES, lines_for

__all__ = [
    "Segment",
    "plan_segments",
    "segment_steps",
    "trajectory_generator",
    "trajectory_rows",
    "rows_to_transforms",
    "SEGMENT_NAMES",
    "SEGMENT_KINDS",
    "MAX_LINEAR_SPEED",
    "MAX_ANGULAR_SPEED",
]

MAX_LINEAR_SPEED = 0.4  # [m/s] default peak speed of {e}'s origin along the reference
MAX_ANGULAR_SPEED = 0.8  # [rad/s] default peak angular speed of {e} along the reference
MIN_MOTION_TIME = 1.0  # [s] no motion segment is shorter: the course's "reasonable amount of time (e.g., one second)"

#: peak ṡ · T for each time scaling: cubic 3/2, quintic 15/8
_PEAK = {3: 1.5, 5: 1.875}

SEGMENT_NAMES = (
    "to pick standoff",
    "down to grasp",
    "close gripper",
    "up to pick standoff",
    "to place standoff",
    "down to place",
    "open gripper",
    "up to place standoff",
)
#: What each of the eight segments is (an obstacle-planned transit or a throw is one more kind).
SEGMENT_KINDS = ("transit", "approach", "grasp", "lift", "transit", "place", "release", "retreat")
#: The gripper event at the first line of each segment kind that has one.
_EVENTS = {"grasp": "close", "release": "open"}
#: The straight up/down segments: the base keeps still during them when the task asks.
_VERTICAL = ("approach", "lift", "place", "retreat")



def trajectory_generator(
    Tse_initial: npt.ArrayLike,
    Tsc_initial: npt.ArrayLike,
    Tsc_final: npt.ArrayLike,
    Tce_grasp: npt.ArrayLike,
    Tce_standoff: npt.ArrayLike,
    k: int = 1,
    *,
    max_linear_speed: float = MAX_LINEAR_SPEED,
    max_angular_speed: float = MAX_ANGULAR_SPEED,
    method: str = "cartesian",
    time_scaling: int = 5,
    hold_lines: int = GRIPPER_LINES,
    durations: Sequence[float | None] | None = None,
) -> NDArray[np.float64]:
    """The eight-segment reference trajectory of {e}, as (N, 13) rows.

    Parameters
    ----------
    Tse_initial : array-like, shape (4, 4)
        Initial configuration of the reference.
    Tsc_initial, Tsc_final : array-like, shape (4, 4)
        Cube's initial and desired final configurations.
    Tce_grasp, Tce_standoff : array-like, shape (4, 4)
        {e} relative to {c} when grasping, and at the standoff before/after grasping (used at both
        the pick and the place).
    k : int
        Reference configurations per 0.01 s (controller rate 100·k Hz).
    max_linear_speed, max_angular_speed : float
        Peak speeds [m/s], [rad/s] of the reference; they set every motion segment's duration.
    method : {"cartesian", "screw"}
        Decoupled straight line + rotation, or constant screw motion.
    time_scaling : {3, 5}
        Cubic or quintic time scaling.
    hold_lines : int
        Lines (per 0.01 s) of each gripper segment; ≥ 63 for the gripper to finish.
    durations : sequence of 8 (float or None), optional
        Segment durations [s] to use instead of the automatic ones (motion segments) or of
        ``hold_lines`` (gripper segments, never shorter than it); ``None`` keeps the automatic one.

    Returns
    -------
    ndarray, shape (N, 13)
        Rows ``r11, r12, r13, r21, r22, r23, r31, r32, r33, px, py, pz, gripper``; N = 1 + k·Σ steps.
        The first row is ``Tse_initial``, the last ``Tsc_final @ Tce_standoff``.

    Example Input: the default capstone task (cube at (1, 0, 0), goal (0, -1, -π/2), ``Tse_initial``
    of the course, the default grasp pitched 165° (15° from straight down) with a 0.1 m standoff),
    ``k = 1``.
    Output: about 1,700 rows; rows 0 and -1 are the two poses named above, and rows right after each
    gripper change repeat the same pose 63 times.

    Examples
    --------
    >>> import math
    >>> from youbot_capstone.grasps import grasp_transforms
    >>> from youbot_capstone.youbot import cube_pose
    >>> Tce_grasp, Tce_standoff = grasp_transforms(math.radians(165), 0.1)
    >>> Tse_initial = [[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0.5], [0, 0, 0, 1]]
    >>> rows = trajectory_generator(Tse_initial, cube_pose([1, 0, 0]), cube_pose([0, -1, -math.pi / 2]),
    ...                             Tce_grasp, Tce_standoff)
    >>> rows.shape, rows[0, 9:].tolist()
    ((1691, 13), [0.0, 0.0, 0.5, 0.0])
    """
    if not (isinstance(k, (int, np.integer)) and k >= 1):
        raise ValueError("k must be a positive integer")
    segments = plan_segments(
        Tse_initial,
        Tsc_initial,
        Tsc_final,
        Tce_grasp,
        Tce_standoff,
        max_linear_speed=max_linear_speed,
        max_angular_speed=max_angular_speed,
        method=method,
        time_scaling=time_scaling,
        hold_lines=hold_lines,
        durations=durations,
    )
    return trajectory_rows(segments, int(k))


@dataclass(frozen=True, kw_only=True, eq=False)
class Segment:
    """One piece of the reference: from ``start`` to ``end`` in ``steps`` × 0.01 s.

    ``method`` is its path: ``"cartesian"`` (straight line + constant-axis rotation), ``"screw"``
    (constant screw) or ``"hold"`` (the pose stays at ``end``: a gripper segment).  ``targets``,
    if given, are planned configurations ``(φ, x, y, J1..J5)``, one per 0.01 s line of the segment
    (after its start; with k > 1 each holds for its line's k control steps), that the control loop
    pulls toward in J_e's null space instead of the nominal arm posture.
    """

    kind: str  #: one of SEGMENT_KINDS (or a kind a later planner adds)
    name: str  #: for the log
    start: NDArray[np.float64]  #: (4, 4) pose at the segment's start
    end: NDArray[np.float64]  #: (4, 4) pose at its end
    gripper: int  #: gripper state during the segment (0 open, 1 closed)
    steps: int  #: duration in 0.01 s steps (rows per k)
    event: str | None = None  #: "close" / "open": the gripper changes at the segment's first line
    base_still: bool = False  #: the wheels are frozen during this segment
    method: str = "cartesian"  #: "cartesian", "screw" or "hold"
    time_scaling: int = 5  #: 3 (cubic) or 5 (quintic)
    targets: NDArray[np.float64] | None = None  #: (steps, 8) configuration targets, or None

    @property
    def hold(self) -> bool:
        """True for a segment whose pose does not move (a gripper segment)."""
        return self.method == "hold"

    def poses(self, k: int = 1) -> NDArray[np.float64]:
        """The segment's poses after its start, shape (steps·k, 4, 4), one per 0.01/k s."""
        n = self.steps * k
        if self.hold:
            return np.broadcast_to(self.end, (n, 4, 4)).copy()
        s = _time_scaling(np.arange(1, n + 1) / n, self.time_scaling)
        T0, T1 = self.start, self.end
        out = np.empty((n, 4, 4))
        out[:, 3] = (0.0, 0.0, 0.0, 1.0)
        if self.method == "screw":
            V = se3_log(se3_inv(T0) @ T1)
            for i, si in enumerate(s):
                out[i] = T0 @ se3_exp(V * si)
        elif self.method == "cartesian":
            w = so3_log(T0[:3, :3].T @ T1[:3, :3])
            out[:, :3, :3] = T0[:3, :3] @ so3_exp_many(s[:, None] * w)
            out[:, :3, 3] = T0[:3, 3] + s[:, None] * (T1[:3, 3] - T0[:3, 3])
        else:
            raise ValueError("method must be 'cartesian', 'screw' or 'hold'")
        out[-1] = T1  # land exactly on the end pose
        return out


def _time_scaling(tau: NDArray[np.float64], order: int) -> NDArray[np.float64]:
    """s(τ) for τ = t/T ∈ [0, 1]: cubic 3τ² − 2τ³ or quintic 10τ³ − 15τ⁴ + 6τ⁵."""
    if order == 3:
        return tau * tau * (3.0 - 2.0 * tau)
    if order == 5:
        return tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    raise ValueError("time_scaling must be 3 (cubic) or 5 (quintic)")


def segment_steps(
    T_start: npt.ArrayLike,
    T_end: npt.ArrayLike,
    max_linear_speed: float = MAX_LINEAR_SPEED,
    max_angular_speed: float = MAX_ANGULAR_SPEED,
    *,
    method: str = "cartesian",
    time_scaling: int = 5,
    min_time: float = MIN_MOTION_TIME,
) -> int:
    """Duration of a motion segment in 0.01 s steps, from the distance and rotation it needs.

    ``T = peak · max(d / v_max, θ / ω_max)``, rounded up to 0.01 s and at least ``min_time``, where
    d is the straight-line distance of the origin (Cartesian) or the body-twist's linear magnitude
    (screw) and θ the rotation angle.

    Example Input: ``segment_steps(np.eye(4), T1, 0.25, 0.5)`` with T1 a pure 0.3 m translation
    Output: ``225`` (0.3 m at 0.25 m/s peak with a quintic: 1.875 · 1.2 s)
    """
    T0 = np.asarray(T_start, dtype=float)
    T1 = np.asarray(T_end, dtype=float)
    rel = se3_inv(T0) @ T1
    theta = rotation_angle(rel[:3, :3])
    if method == "screw":
        dist = float(np.linalg.norm(se3_log(rel)[3:]))
    else:
        dist = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
    t = _PEAK[time_scaling] * max(dist / max_linear_speed, theta / max_angular_speed)
    # round to 1e-9 first so that e.g. 0.75 s is 75 steps, not 76
    steps = lines_for(max(t, min_time))
    return max(steps, 1)


def plan_segments(
    Tse_initial: npt.ArrayLike,
    Tsc_initial: npt.ArrayLike,
    Tsc_final: npt.ArrayLike,
    Tce_grasp: npt.ArrayLike,
    Tce_standoff: npt.ArrayLike,
    *,
    max_linear_speed: float = MAX_LINEAR_SPEED,
    max_angular_speed: float = MAX_ANGULAR_SPEED,
    method: str = "cartesian",
    time_scaling: int = 5,
    hold_lines: int = GRIPPER_LINES,
    durations: Sequence[float | None] | None = None,
    base_still: bool = False,
) -> tuple[Segment, ...]:
    """The eight segments, with their end poses and durations (see ``trajectory_generator``);
    ``base_still`` freezes the wheels during the four straight up/down segments."""
    Tse0 = np.asarray(Tse_initial, dtype=float)
    Tsc0 = np.asarray(Tsc_initial, dtype=float)
    Tsc1 = np.asarray(Tsc_final, dtype=float)
    grasp = np.asarray(Tce_grasp, dtype=float)
    standoff = np.asarray(Tce_standoff, dtype=float)
    pick_standoff, pick = Tsc0 @ standoff, Tsc0 @ grasp
    place_standoff, place = Tsc1 @ standoff, Tsc1 @ grasp
    spec = [
        (Tse0, pick_standoff, 0),
        (pick_standoff, pick, 0),
        (pick, pick, 1),
        (pick, pick_standoff, 1),
        (pick_standoff, place_standoff, 1),
        (place_standoff, place, 1),
        (place, place, 0),
        (place, place_standoff, 0),
    ]
    if durations is not None and len(durations) != 8:
        raise ValueError("durations needs 8 entries (seconds or None)")
    segments = []
    for i, (A, B, grip) in enumerate(spec):
        kind = SEGMENT_KINDS[i]
        hold = kind in _EVENTS
        if hold:
            steps = hold_lines
        else:
            steps = segment_steps(
                A, B, max_linear_speed, max_angular_speed, method=method, time_scaling=time_scaling
            )
        if durations is not None and durations[i] is not None:
            steps = max(steps if hold else 1, lines_for(durations[i]))
        segments.append(Segment(
            kind=kind, name=SEGMENT_NAMES[i], start=A, end=B, gripper=grip, steps=steps, event=_EVENTS.get(kind),
            base_still=base_still and kind in _VERTICAL, method="hold" if hold else method,
            time_scaling=time_scaling,
        ))
    return tuple(segments)


def trajectory_rows(segments: Sequence[Segment], k: int = 1) -> NDArray[np.float64]:
    """Concatenate segments into the (N, 13) reference: ``1 + k·Σ steps`` rows."""
    blocks = [np.asarray(segments[0].start)[None]]
    grips = [np.zeros(1)]
    for seg in segments:
        poses = seg.poses(k)
        blocks.append(poses)
        grips.append(np.full(len(poses), float(seg.gripper)))
    T = np.concatenate(blocks)
    rows = np.empty((len(T), 13))
    rows[:, 0:9] = T[:, :3, :3].reshape(-1, 9)
    rows[:, 9:12] = T[:, :3, 3]
    rows[:, 12] = np.concatenate(grips)
    return rows


def rows_to_transforms(rows: npt.ArrayLike) -> NDArray[np.float64]:
    """(N, 13) rows ``r11..r33, px, py, pz, gripper`` -> (N, 4, 4) transforms."""
    rows = np.asarray(rows, dtype=float)
    T = np.zeros((len(rows), 4, 4))
    T[:, :3, :3] = rows[:, 0:9].reshape(-1, 3, 3)
    T[:, :3, 3] = rows[:, 9:12]
    T[:, 3, 3] = 1.0
    return T
