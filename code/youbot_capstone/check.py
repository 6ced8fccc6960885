"""The kinematic verdict on a CSV: is it right, without running physics?

A CSV is *right* for a task when (issue "core" §6, README "What makes a CSV right"):

* it starts at the task's robot configuration and every line's chassis motion is the odometry of that
  line's wheel-angle change;
* wheel and joint speeds stay within the task's limits, and joints within their limits (if on);
* no line puts the arm into the chassis or into itself (the capsule model of ``collision.py``);
* the gripper closes once with {e} at the cube's grasp pose — within 1 cm horizontally and 1.5 cm
  vertically, the closing axis y_e within 10° of a pair of cube faces, the approach axis z_e within
  10° of the planned pitch — and {e} stays within 5 mm for the 63-line hold;
* carried rigidly (the cube centred between the fingers), the cube never dips into the floor, and
  when the gripper opens it is within 1 cm and 5° (modulo 90°) of the goal, upright, at resting
  height (±5 mm); {e} then stays within 5 mm for 63 lines.

``check_csv`` computes every figure and lists what fails.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .collision import min_clearance
from .lie import rotation_angle, se3_inv
from .next_state import odometry_many
from .planning import cube_pose
from .task import Task
from .youbot import CUBE_SIZE, DT, GRIPPER_LINES, end_effector_poses

__all__ = ["Verdict", "check_csv", "wrap_quarter_turn", "TOLERANCES"]

#: The thresholds of a right CSV (metres, radians).
TOLERANCES = {
    "grasp_horizontal": 0.010,
    "grasp_vertical": 0.015,
    "grasp_axis": math.radians(10.0),
    "grasp_pitch": math.radians(10.0),
    "hold_motion": 0.005,
    "release_position": 0.010,
    "release_yaw": math.radians(5.0),
    "release_height": 0.005,
    "release_tilt": math.radians(5.0),
    "floor_penetration": 0.002,
    "odometry": 1e-6,
    "start": 1e-6,
}
# CSV values carry 8 decimals: speeds computed from them are exact to ~1e-6 rad/s and angles to 1e-8.
_SPEED_SLACK = 1e-5  # [rad/s]
_LIMIT_SLACK = 1e-7  # [rad]


def wrap_quarter_turn(angle: float) -> float:
    """|angle| modulo the cube's 90° symmetry, in [0, π/4]."""
    a = math.fmod(abs(angle), math.pi / 2)
    return min(a, math.pi / 2 - a)


@dataclass
class Verdict:
    """Outcome of ``check_csv``: ``ok`` and the figures behind it; ``problems`` says what failed."""

    ok: bool
    problems: list[str] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> str:
        """A few human lines: the verdict, then the key figures."""
        f = self.figures
        lines = [f"check: {'RIGHT' if self.ok else 'WRONG'} ({f.get('lines', 0)} lines)"]
        if "grasp_line" in f:
            lines.append(
                f"  grasp at line {f['grasp_line']}: {f['grasp_horizontal_mm']:.2f} mm horizontal, "
                f"{f['grasp_vertical_mm']:.2f} mm vertical, closing axis {f['grasp_axis_deg']:.2f}° "
                f"off a face pair, pitch {f['grasp_pitch_deg']:.2f}° off; hold moves "
                f"{f['grasp_hold_mm']:.2f} mm"
            )
        if "release_line" in f:
            lines.append(
                f"  release at line {f['release_line']}: cube {f['release_position_mm']:.2f} mm and "
                f"{f['release_yaw_deg']:.2f}° from the goal, {f['release_height_mm']:+.2f} mm from resting "
                f"height; hold moves {f['release_hold_mm']:.2f} mm"
            )
        lines.append(
            f"  speeds: wheels ≤ {f.get('max_wheel_speed', 0):.2f} rad/s, joints ≤ "
            f"{f.get('max_joint_speed', 0):.2f} rad/s; odometry error {f.get('odometry_error', 0):.1e}; "
            f"joint-limit excess {f.get('joint_limit_excess_rad', 0):.1e} rad; self-clearance "
            f"{f.get('self_clearance_mm', 0):.0f} mm"
        )
        lines.extend(f"  problem: {p}" for p in self.problems)
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The verdict as plain JSON-safe values (non-finite figures become None)."""
        def plain(v: Any) -> Any:
            if isinstance(v, (float, np.floating)):
                return float(v) if math.isfinite(v) else None
            return int(v) if isinstance(v, np.integer) else v

        return {"ok": self.ok, "problems": list(self.problems), **{k: plain(v) for k, v in self.figures.items()}}


def _transitions(g: NDArray[np.float64]) -> list[tuple[int, int]]:
    """(line, new state) for each change of the gripper column."""
    idx = np.flatnonzero(np.diff(g) != 0) + 1
    return [(int(i), int(g[i])) for i in idx]


def check_csv(task: Task, configs: npt.ArrayLike) -> Verdict:
    """Check a CSV (N × 13 array) against a task.  See the module docstring for the criteria.

    Example Input: ``check_csv(task, simulate(task).configs)`` for any task in the envelope
    Output: ``Verdict(ok=True, ...)`` with figures such as ``grasp_horizontal_mm``.
    """
    C = np.asarray(configs, dtype=float)
    tol = TOLERANCES
    problems: list[str] = []
    fig: dict[str, Any] = {"lines": int(len(C))}
    if C.ndim != 2 or C.shape[1] != 13 or len(C) < 2:
        return Verdict(False, ["the CSV needs at least 2 lines of 13 values"], fig)

    # --- start, odometry, speeds, limits ---
    start_err = float(np.abs(C[0, :12] - task.robot_initial[:12]).max())
    fig["start_error"] = start_err
    if not start_err <= tol["start"]:  # (written so that NaN fails too)
        problems.append(f"the first line is not robot.initial (off by {start_err:.2e})")
    q = odometry_many(C[:-1, 0:3], np.diff(C[:, 8:12], axis=0))
    odo = float(np.abs(q - C[1:, 0:3]).max())
    fig["odometry_error"] = odo
    if not odo <= tol["odometry"]:
        problems.append(f"chassis motion differs from the wheels' odometry by {odo:.2e}")
    rates = np.abs(np.diff(C[:, 3:12], axis=0)) / DT
    fig["max_joint_speed"] = float(rates[:, 0:5].max())
    fig["max_wheel_speed"] = float(rates[:, 5:9].max())
    if not fig["max_joint_speed"] <= task.max_joint_speed + _SPEED_SLACK:
        problems.append(f"an arm joint moves at {fig['max_joint_speed']:.3f} rad/s > {task.max_joint_speed}")
    if not fig["max_wheel_speed"] <= task.max_wheel_speed + _SPEED_SLACK:
        problems.append(f"a wheel turns at {fig['max_wheel_speed']:.3f} rad/s > {task.max_wheel_speed}")
    excess = 0.0
    if task.joint_limits is not None:
        th = C[:, 3:8]
        excess = float(max(0.0, (task.joint_limits.lower - th).max(), (th - task.joint_limits.upper).max()))
        if excess > _LIMIT_SLACK:
            problems.append(f"a joint leaves its limits by {excess:.3e} rad")
    fig["joint_limit_excess_rad"] = excess
    clear = min_clearance(C[:, 3:8])
    fig["self_clearance_mm"] = 1000 * float(clear.min())
    if clear.min() < 0.0:
        first = int(np.flatnonzero(clear < 0.0)[0])
        problems.append(f"the arm meets the chassis or itself (capsule model) from line {first}, "
                        f"by up to {-1000 * clear.min():.0f} mm")
    if not np.all(np.isin(C[:, 12], (0.0, 1.0))):
        problems.append("gripper values other than 0 and 1")
        return Verdict(False, problems, fig)
    if not np.all(np.isfinite(C)):
        problems.append("values that are not finite")
        return Verdict(False, problems, fig)

    # --- gripper events ---
    events = _transitions(C[:, 12])
    closes = [i for i, s in events if s == 1]
    if not closes:
        problems.append("the gripper never closes")
        return Verdict(False, problems, fig)
    close = closes[0]
    opens = [i for i, s in events if s == 0 and i > close]
    T = end_effector_poses(C)
    Tsc0 = cube_pose(task.cube_initial)
    Tsc_goal = cube_pose(task.cube_goal)
    fig["grasp_line"] = close
    Te = T[close]
    offset = Te[:3, 3] - Tsc0[:3, 3]
    fig["grasp_horizontal_mm"] = 1000 * float(math.hypot(offset[0], offset[1]))
    fig["grasp_vertical_mm"] = 1000 * float(offset[2] - task.grasp_height)
    ye, ze = Te[:3, 1], Te[:3, 2]
    face_cos = max(abs(float(ye @ Tsc0[:3, 0])), abs(float(ye @ Tsc0[:3, 1])))
    fig["grasp_axis_deg"] = math.degrees(math.acos(min(1.0, face_cos)))
    # the approach axis: its angle from straight up must match the planned pitch
    pitch = math.acos(max(-1.0, min(1.0, float(ze[2]))))
    fig["grasp_pitch_deg"] = math.degrees(abs(pitch - task.grasp_pitch))
    hold_end = min(len(C) - 1, close + GRIPPER_LINES - 1)
    fig["grasp_hold_mm"] = 1000 * float(np.linalg.norm(T[close : hold_end + 1, :3, 3] - Te[:3, 3], axis=1).max())
    if fig["grasp_horizontal_mm"] > 1000 * tol["grasp_horizontal"]:
        problems.append(f"grasp {fig['grasp_horizontal_mm']:.1f} mm from the cube horizontally (> 10 mm)")
    if abs(fig["grasp_vertical_mm"]) > 1000 * tol["grasp_vertical"]:
        problems.append(f"grasp {fig['grasp_vertical_mm']:.1f} mm off the grasp height (> 15 mm)")
    if fig["grasp_axis_deg"] > math.degrees(tol["grasp_axis"]):
        problems.append(f"closing axis {fig['grasp_axis_deg']:.1f}° off a pair of cube faces (> 10°)")
    if fig["grasp_pitch_deg"] > math.degrees(tol["grasp_pitch"]):
        problems.append(f"approach axis {fig['grasp_pitch_deg']:.1f}° off the planned pitch (> 10°)")
    if np.any(C[close : hold_end + 1, 12] != 1.0) or hold_end - close + 1 < GRIPPER_LINES:
        problems.append(f"the gripper is not held closed for {GRIPPER_LINES} lines")
    if fig["grasp_hold_mm"] > 1000 * tol["hold_motion"]:
        problems.append(f"{{e}} moves {fig['grasp_hold_mm']:.1f} mm while the gripper closes (> 5 mm)")
    if not opens:
        problems.append("the gripper never opens after the grasp")
        return Verdict(False, problems, fig)
    release = opens[0]
    fig["release_line"] = release

    # --- carry: the cube rides rigidly in the gripper, centred between the fingers ---
    T_ec = se3_inv(Te) @ Tsc0
    T_ec[1, 3] = 0.0  # closing centres the cube along y_e
    carried = T[close : release + 1] @ T_ec
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * CUBE_SIZE / 2
    corner_z = np.einsum("nj,kj->nk", carried[:, 2, :3], corners) + carried[:, 2, 3][:, None]
    lowest = float(corner_z.min())
    fig["carry_lowest_corner_mm"] = 1000 * lowest
    if lowest < -tol["floor_penetration"]:
        problems.append(f"the carried cube goes {-1000 * lowest:.1f} mm into the floor")
    Tc = carried[-1]
    d = Tc[:3, 3] - Tsc_goal[:3, 3]
    fig["release_position_mm"] = 1000 * float(math.hypot(d[0], d[1]))
    fig["release_height_mm"] = 1000 * float(d[2])
    tilt = math.acos(max(-1.0, min(1.0, float(Tc[2, 2]))))
    fig["release_tilt_deg"] = math.degrees(tilt)
    yaw = math.atan2(Tc[1, 0], Tc[0, 0]) - float(task.cube_goal[2])
    fig["release_yaw_deg"] = math.degrees(wrap_quarter_turn(yaw))
    rel_end = min(len(C) - 1, release + GRIPPER_LINES - 1)
    fig["release_hold_mm"] = 1000 * float(
        np.linalg.norm(T[release : rel_end + 1, :3, 3] - T[release, :3, 3], axis=1).max()
    )
    if fig["release_position_mm"] > 1000 * tol["release_position"]:
        problems.append(f"cube released {fig['release_position_mm']:.1f} mm from the goal (> 10 mm)")
    if fig["release_yaw_deg"] > math.degrees(tol["release_yaw"]):
        problems.append(f"cube released {fig['release_yaw_deg']:.1f}° from the goal yaw (> 5°)")
    if abs(fig["release_height_mm"]) > 1000 * tol["release_height"]:
        problems.append(f"cube released {fig['release_height_mm']:+.1f} mm from resting height (> 5 mm)")
    if tilt > tol["release_tilt"]:
        problems.append(f"cube released tilted {fig['release_tilt_deg']:.1f}° (> 5°)")
    if np.any(C[release : rel_end + 1, 12] != 0.0) or rel_end - release + 1 < GRIPPER_LINES:
        problems.append(f"the gripper is not held open for {GRIPPER_LINES} lines")
    if fig["release_hold_mm"] > 1000 * tol["hold_motion"]:
        problems.append(f"{{e}} moves {fig['release_hold_mm']:.1f} mm while the gripper opens (> 5 mm)")
    later = [i for i, s in events if i > release]
    if later:
        problems.append(f"the gripper changes again at line {later[0]} after the release")
    fig["rotation_at_release_deg"] = math.degrees(rotation_angle(Tc[:3, :3].T @ Tsc_goal[:3, :3]))
    return Verdict(not problems, problems, fig)
