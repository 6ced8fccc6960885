"""The criteria: one small function each, ``(Facts) -> CriterionResult | None``.

Each compares one figure with one ``Limit`` (from ``PROJECT_LIMITS`` or ``SCENE6_LIMITS``, or the
task's own speed and joint limits) and writes its message from that limit.  Criteria that only some
rule sets judge take ``required``: ``functools.partial(odometry, required=False)`` reports the same
figure without judging it.  A rule set (``RULES`` in ``__init__``) is a list of these.
"""

from __future__ import annotations

import math

import numpy as np

from ..collision import lowest_clearance, min_clearance
from ..lie import rotation_angle
from ..next_state import odometry_many
from ..youbot import (
    CUBE_SIZE,
    DEFAULT_JOINT_LIMITS,
    GRIPPER_LINES,
    GRIPPER_MAX_OPENING,
)
from .core import FAIL, PASS, CriterionResult, Facts, Limit, judge, report, wrap_quarter_turn

#: Both rule sets: a gripper change needs 63 lines (0.625 s) to finish (the course page).
GRIPPER_HOLD = Limit(GRIPPER_LINES, "lines", "after a change the gripper keeps its new state for at least "
                     "{limit} (0.625 s: a shorter close may not finish)")

#: This project's planning rules (SI values; ``TOLERANCES`` gives the plain numbers).
PROJECT_LIMITS = {
    "start": Limit(1e-6, "", "the first line is robot.initial (to {limit})"),
    "odometry": Limit(1e-6, "", "every line's chassis motion is the odometry of its wheel motion (to {limit})"),
    "grasp_horizontal": Limit(0.010, "mm", "at the close {{e}} is within {limit} of the cube's grasp pose "
                              "horizontally"),
    "grasp_vertical": Limit(0.015, "mm", "... and within {limit} of the grasp height vertically"),
    "grasp_axis": Limit(math.radians(10.0), "°", "the closing axis y_e within {limit} of a pair of cube faces"),
    "grasp_pitch": Limit(math.radians(10.0), "°", "the approach axis z_e within {limit} of the planned pitch"),
    "hold_motion": Limit(0.005, "mm", "{{e}} moves at most {limit} during each 63-line gripper hold"),
    "floor_penetration": Limit(0.002, "mm", "the carried cube (centred between the fingers) never dips more "
                               "than {limit} into the floor"),
    "release_position": Limit(0.010, "mm", "at the open the carried cube is within {limit} of the goal "
                              "horizontally"),
    "release_yaw": Limit(math.radians(5.0), "°", "... within {limit} of the goal's yaw (modulo 90°)"),
    "release_height": Limit(0.005, "mm", "... within {limit} of its resting height"),
    "release_tilt": Limit(math.radians(5.0), "°", "... and upright to {limit}"),
    "gripper_hold": GRIPPER_HOLD,
}

#: Scene 6's looser rules: the cube must lie between the fingers at the close, and be put down where
#: the replay would call it arrived.  The finger geometry is the course page's (youbot.py).
SCENE6_LIMITS = {
    "between_fingers_y": Limit(GRIPPER_MAX_OPENING / 2, "mm",
                               "at the close the cube fits between the open fingers: |offset along the "
                               "closing axis y_e| + the cube's half-width along y_e ≤ {limit} (half the 7 cm "
                               "opening; square-on, |offset| ≤ 10 mm)"),
    "between_fingers_x": Limit(CUBE_SIZE / 2, "mm",
                               "the fingers' centre line meets the cube: |offset along x_e| ≤ the cube's "
                               "half-extent along x_e ({limit} square-on)"),
    "finger_overlap": Limit(0.0, "mm",
                            "the fingers (3.5 cm long, {{e}} at their tips) overlap the cube along the "
                            "approach axis z_e by more than {limit}"),
    "put_down_position": Limit(0.020, "mm", "at the open the carried cube is within {limit} of the goal "
                               "horizontally (the replay's success tolerance)"),
    "put_down_yaw": Limit(math.radians(10.0), "°", "... and within {limit} of the goal's yaw, modulo 90° "
                          "(the replay's)"),
    "gripper_hold": GRIPPER_HOLD,
}

# CSV values carry 8 decimals: speeds computed from them are exact to ~1e-6 rad/s and angles to 1e-8.
SPEED_SLACK = 1e-5  # [rad/s]
LIMIT_SLACK = 1e-7  # [rad]
_P = PROJECT_LIMITS
_S = SCENE6_LIMITS


def to_mm(v: float) -> float:
    return 1000 * float(v)


# --- every line ----------------------------------------------------------------------------------


def csv_values(f: Facts) -> CriterionResult:
    """13 finite numbers a line, the gripper 0 or 1 (a gate: nothing else is judged without it)."""
    C = f.C
    if not np.all(np.isin(C[:, 12], (0.0, 1.0))):
        return report("csv_values", "gripper values other than 0 and 1", verdict=FAIL)
    if not np.all(np.isfinite(C)):
        return report("csv_values", "values that are not finite", verdict=FAIL)
    return report("csv_values", f"{len(C)} lines of 13 finite numbers, gripper 0 or 1", verdict=PASS)


csv_values.gate = True  # type: ignore[attr-defined]


def first_line(f: Facts, *, required: bool = True) -> CriterionResult:
    err = float(np.abs(f.C[0, :12] - f.task.robot_initial[:12]).max())
    return judge("first_line", err, _P["start"], "the first line is {figure} from robot.initial", fmt=".2e",
                 required=required, figures={"start_error": err})


def odometry(f: Facts, *, required: bool = True) -> CriterionResult:
    C = f.C
    q = odometry_many(C[:-1, 0:3], np.diff(C[:, 8:12], axis=0))
    err = float(np.abs(q - C[1:, 0:3]).max())
    return judge("odometry", err, _P["odometry"], "chassis motion differs from the wheels' odometry by {figure}",
                 fmt=".2e", required=required, figures={"odometry_error": err})


def joint_speed(f: Facts, *, required: bool = True) -> CriterionResult:
    v, top = float(f.rates[:, 0:5].max()), f.task.max_joint_speed
    return judge("joint_speed", v, top, "an arm joint moves at up to {figure} rad/s", unit="rad/s", fmt=".3f",
                 failing=not v <= top + SPEED_SLACK, required=required, figures={"max_joint_speed": v})


def wheel_speed(f: Facts, *, required: bool = True) -> CriterionResult:
    v, top = float(f.rates[:, 5:9].max()), f.task.max_wheel_speed
    return judge("wheel_speed", v, top, "a wheel turns at up to {figure} rad/s", unit="rad/s", fmt=".3f",
                 failing=not v <= top + SPEED_SLACK, required=required, figures={"max_wheel_speed": v})


def joint_limits(f: Facts, *, required: bool = True) -> CriterionResult:
    """Joints within the task's limits; reported against the youBot's default ones when they are off."""
    limits = f.task.joint_limits
    if limits is None and required:
        return report("joint_limits", "the task has joint limits off: not checked",
                      figures={"joint_limit_excess_rad": 0.0})
    which = "the task's limits" if limits is not None else "the default limits (the task has them off)"
    limits = limits if limits is not None else DEFAULT_JOINT_LIMITS
    th = f.C[:, 3:8]
    excess = float(max(0.0, (limits.lower - th).max(), (th - limits.upper).max()))
    return judge("joint_limits", excess, LIMIT_SLACK, f"a joint leaves {which} by {{figure}} rad",
                 unit="rad", fmt=".3e", failing=excess > LIMIT_SLACK, required=required,
                 figures={"joint_limit_excess_rad": excess})


def self_collision(f: Facts, *, required: bool = True) -> CriterionResult:
    low = lowest_clearance(f.C[:, 3:8])  # min_clearance(...).min(), without every pair on every line
    where = ""
    if low < 0.0:
        where = f"; they meet from line {int(np.flatnonzero(min_clearance(f.C[:, 3:8]) < 0.0)[0])}"
    return judge("self_collision", to_mm(low), 0.0,
                 "the arm keeps {figure} mm from the chassis and itself (capsule model" + where + ")",
                 unit="mm", fmt=".0f", at_least=True, required=required,
                 figures={"self_clearance_mm": to_mm(low)})


# --- the gripper ---------------------------------------------------------------------------------


def gripper_events(f: Facts) -> CriterionResult:
    """Every change of the gripper; fails without a close, or without an open after it."""
    changes = ", ".join(f"{e.kind}s at line {e.line} ({e.time:.2f} s)" for e in f.events) or "none"
    start = "closed" if f.C[0, 12] == 1.0 else "open"
    figures = {"gripper_events": [[e.line, e.state] for e in f.events]}
    if f.close is not None:
        figures["grasp_line"] = f.close
    if f.open is not None:
        figures["release_line"] = f.open
    text = f"gripper {start} at line 0; changes: {changes}"
    if f.close is None:
        return report("gripper_events", f"the gripper never closes ({text})", verdict=FAIL, figures=figures)
    if f.open is None:
        return report("gripper_events", f"the gripper never opens after the grasp ({text})", verdict=FAIL,
                      figures=figures)
    return report("gripper_events", text, verdict=PASS, figures=figures)


def _hold(f: Facts, line: int | None, state: str, required: bool) -> CriterionResult | None:
    if line is None:
        return None
    n = f.held_lines(line)
    return judge(f"held_{state}", n, GRIPPER_HOLD, f"the gripper stays {state} for {{figure}} lines from "
                 f"line {line}", fmt=".0f", at_least=True, required=required)


def held_closed(f: Facts, *, required: bool = True) -> CriterionResult | None:
    return _hold(f, f.close, "closed", required)


def held_open(f: Facts, *, required: bool = True) -> CriterionResult | None:
    return _hold(f, f.open, "open", required)


def _still(f: Facts, line: int | None, what: str, name: str, key: str, required: bool) -> CriterionResult | None:
    if line is None:
        return None
    T = f.poses_of(line, min(len(f.C), line + GRIPPER_LINES))
    moved = to_mm(np.linalg.norm(T[:, :3, 3] - T[0, :3, 3], axis=1).max())
    return judge(name, moved, _P["hold_motion"], f"{{{{e}}}} moves {{figure}} mm while the "
                 f"gripper {what}", required=required, figures={key: moved})


def still_while_closing(f: Facts, *, required: bool = True) -> CriterionResult | None:
    return _still(f, f.close, "closes", "still_while_closing", "grasp_hold_mm", required)


def still_while_opening(f: Facts, *, required: bool = True) -> CriterionResult | None:
    return _still(f, f.open, "opens", "still_while_opening", "release_hold_mm", required)


def no_later_change(f: Facts) -> CriterionResult | None:
    if f.open is None:
        return None
    later = [e for e in f.events if e.line > f.open]
    if later:
        return report("no_later_change", f"the gripper changes again at line {later[0].line} after the release",
                      verdict=FAIL)
    return report("no_later_change", "no gripper change after the release", verdict=PASS)


# --- the grasp (this project's plan) -------------------------------------------------------------


def _grasp_offset(f: Facts) -> np.ndarray:
    return f.pose(f.close)[:3, 3] - f.cube_start[:3, 3]


def grasp_horizontal(f: Facts) -> CriterionResult | None:
    if f.close is None:
        return None
    d = _grasp_offset(f)
    v = to_mm(math.hypot(d[0], d[1]))
    return judge("grasp_horizontal", v, _P["grasp_horizontal"], "grasp {figure} mm from the cube horizontally",
                 figures={"grasp_horizontal_mm": v})


def grasp_vertical(f: Facts) -> CriterionResult | None:
    if f.close is None:
        return None
    v = to_mm(_grasp_offset(f)[2] - f.task.grasp_height)
    return judge("grasp_vertical", v, _P["grasp_vertical"], "grasp {figure} mm off the grasp height", signed=True,
                 figures={"grasp_vertical_mm": v})


def closing_axis_off_faces(f: Facts) -> float:
    """[°] the closing axis y_e at the close from the nearest pair of the cube's side faces."""
    ye, R = f.pose(f.close)[:3, 1], f.cube_start[:3, :3]
    face_cos = max(abs(float(ye @ R[:, 0])), abs(float(ye @ R[:, 1])))
    return math.degrees(math.acos(min(1.0, face_cos)))


def grasp_axis(f: Facts, *, required: bool = True) -> CriterionResult | None:
    if f.close is None:
        return None
    v = closing_axis_off_faces(f)
    return judge("grasp_axis", v, _P["grasp_axis"], "closing axis {figure}° off a pair of cube faces",
                 required=required, figures={"grasp_axis_deg": v})


def grasp_pitch(f: Facts) -> CriterionResult | None:
    if f.close is None:
        return None
    ze = f.pose(f.close)[:3, 2]
    pitch = math.acos(max(-1.0, min(1.0, float(ze[2]))))  # the approach axis's angle from straight up
    v = math.degrees(abs(pitch - f.task.grasp_pitch))
    return judge("grasp_pitch", v, _P["grasp_pitch"], "approach axis {figure}° off the planned pitch",
                 figures={"grasp_pitch_deg": v})


# --- the carry and the release -------------------------------------------------------------------

_CORNERS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * CUBE_SIZE / 2


def carry_above_floor(f: Facts, *, required: bool = True) -> CriterionResult | None:
    if f.open is None:
        return None
    carried = f.carried
    corner_z = np.einsum("nj,kj->nk", carried[:, 2, :3], _CORNERS) + carried[:, 2, 3][:, None]
    low = to_mm(corner_z.min())
    return judge("carry_above_floor", low, -_P["floor_penetration"].shown,
                 "the carried cube's lowest corner is {figure} mm above the floor", unit="mm",
                 at_least=True, required=required, figures={"carry_lowest_corner_mm": low})


def _released(f: Facts) -> tuple[np.ndarray, np.ndarray]:
    """The carried cube at the open, and its offset from the goal."""
    Tc = f.carried[-1]
    return Tc, Tc[:3, 3] - f.cube_goal[:3, 3]


def released_position(f: Facts, name: str, limit: Limit, required: bool) -> CriterionResult | None:
    if f.open is None:
        return None
    Tc, d = _released(f)
    v = to_mm(math.hypot(d[0], d[1]))
    rot = math.degrees(rotation_angle(Tc[:3, :3].T @ f.cube_goal[:3, :3]))
    return judge(name, v, limit, "cube released {figure} mm from the goal", required=required,
                 figures={"release_position_mm": v, "rotation_at_release_deg": rot})


def released_yaw(f: Facts, name: str, limit: Limit, required: bool) -> CriterionResult | None:
    if f.open is None:
        return None
    Tc, _ = _released(f)
    v = math.degrees(wrap_quarter_turn(math.atan2(Tc[1, 0], Tc[0, 0]) - float(f.task.cube_goal[2])))
    return judge(name, v, limit, "cube released {figure}° from the goal yaw", required=required,
                 figures={"release_yaw_deg": v})


def release_position(f: Facts) -> CriterionResult | None:
    return released_position(f, "release_position", _P["release_position"], True)


def release_yaw(f: Facts) -> CriterionResult | None:
    return released_yaw(f, "release_yaw", _P["release_yaw"], True)


def release_height(f: Facts, *, required: bool = True) -> CriterionResult | None:
    if f.open is None:
        return None
    v = to_mm(_released(f)[1][2])
    return judge("release_height", v, _P["release_height"], "cube released {figure} mm from resting height",
                 signed=True, required=required, figures={"release_height_mm": v})


def release_tilt(f: Facts, *, required: bool = True) -> CriterionResult | None:
    if f.open is None:
        return None
    Tc, _ = _released(f)
    v = math.degrees(math.acos(max(-1.0, min(1.0, float(Tc[2, 2])))))
    return judge("release_tilt", v, _P["release_tilt"], "cube released tilted {figure}°", required=required,
                 figures={"release_tilt_deg": v})
