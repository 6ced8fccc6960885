"""The kinematic verdict on a CSV, without physics: one small function per criterion, two rule sets.

``check_csv(task, configs, rules="project")`` runs the criteria of ``RULES[rules]`` on a CSV (N × 13)
and returns a ``Verdict``: the list of their ``CriterionResult`` (name, figure, limit, unit, pass / fail /
reported, a message written from the limit), ``ok``, ``problems`` and every named ``figures``.

* ``"project"`` — this project's planning rules (docs/how-it-works.md, "What makes a CSV right"): the first line is
  ``robot.initial``, chassis motion is the wheels' odometry, speeds and joint limits within the
  task's, no self-collision (capsule model), the gripper closes with {e} at the planned grasp pose,
  holds still for 63 lines, carries the cube above the floor, opens with the cube at the goal, upright,
  at resting height, holds still again and never changes after.
* ``"scene6"`` — only what CoppeliaSim Scene 6 and the course page judge (``scene6.py``): the cube
  lies between the fingers at the close, the gripper stays closed 63 lines, the carried cube is put
  down near the goal; everything else is reported.  The physics replay judges arrival.

A rule set is a list: a task with obstacles adds a clearance criterion, a throw swaps the release
criteria for a "release mid-air" one (``RULES["throw"] = [...]``), without touching the others.
"""

from __future__ import annotations

from functools import partial

import numpy as np
import numpy.typing as npt

from ..task import Task
from . import criteria as c
from . import scene6 as s6
from .core import (
    FAIL,
    PASS,
    REPORTED,
    Criterion,
    CriterionResult,
    Facts,
    Limit,
    Verdict,
    generic_summary,
    wrap_quarter_turn,
)
from .criteria import PROJECT_LIMITS, SCENE6_LIMITS
from .scene6 import cube_poses_from_csv
from .variants import obstacle_criterion, release_in_flight

__all__ = [
    "check_csv", "Verdict", "CriterionResult", "Limit", "RULES", "TOLERANCES", "PROJECT_LIMITS", "SCENE6_LIMITS",
    "thresholds_text", "cube_poses_from_csv", "wrap_quarter_turn", "PASS", "FAIL", "REPORTED",
]

#: This project's thresholds as plain numbers (metres, radians; the hold in lines).
TOLERANCES = {name: limit.value for name, limit in PROJECT_LIMITS.items()}


def _reported(criterion: Criterion) -> Criterion:
    return partial(criterion, required=False)


#: The rule sets: each a list of criteria, evaluated in order; a failed gate (csv_values) stops the list.
RULES: dict[str, list[Criterion]] = {
    "project": [
        c.first_line, c.odometry, c.joint_speed, c.wheel_speed, c.joint_limits, c.self_collision, c.csv_values,
        c.gripper_events, c.grasp_horizontal, c.grasp_vertical, c.grasp_axis, c.grasp_pitch, c.held_closed,
        c.still_while_closing, c.carry_above_floor, c.release_position, c.release_yaw, c.release_height,
        c.release_tilt, c.held_open, c.still_while_opening, c.no_later_change,
    ],
    "scene6": [
        c.csv_values, c.gripper_events, c.held_closed, s6.between_fingers_y, s6.between_fingers_x,
        s6.finger_overlap, s6.grasp_pose, s6.put_down_position, s6.put_down_yaw, s6.put_down_pose,
        _reported(c.first_line), _reported(c.odometry), _reported(c.joint_speed), _reported(c.wheel_speed),
        _reported(c.joint_limits), _reported(c.still_while_closing), _reported(c.carry_above_floor),
        _reported(c.held_open), _reported(c.still_while_opening),
    ],
}
#: A throw task (``[throw] target``): the project's rules with the release criteria (at the goal,
#: upright, resting height, {e} still while opening) swapped for the release mid-air.
RULES["throw"] = [crit for crit in RULES["project"] if crit not in (
    c.release_position, c.release_yaw, c.release_height, c.release_tilt, c.still_while_opening)]
RULES["throw"].insert(RULES["throw"].index(c.carry_above_floor) + 1, release_in_flight)

#: Lines the summary of each rule set ends with.
NOTES = {"scene6": [s6.NOTE]}


def check_csv(task: Task, configs: npt.ArrayLike, rules: str = "project") -> Verdict:
    """Check a CSV against a task by the rule set ``rules``: the kinematic verdict, no physics.

    Parameters
    ----------
    task : Task
        The task the CSV was written for (its cube poses, start, limits, obstacles, throw target).
    configs : array-like, shape (N, 13)
        The CSV rows ``(φ, x, y, J1..J5, W1..W4, gripper)``, one per 0.01 s.
    rules : {"project", "scene6"}
        This project's planning rules (a throw task's are "throw"), or only what Scene 6 judges.

    Returns
    -------
    Verdict
        ``ok``, ``problems`` (one sentence each), ``results`` (one per criterion) and ``figures``
        (such as ``grasp_horizontal_mm``; with ``rules="scene6"`` also ``finger_overlap_mm``).

    Examples
    --------
    >>> from youbot_capstone.simulation import simulate
    >>> from youbot_capstone.task import default_task
    >>> task = default_task()
    >>> configs = simulate(task).configs
    >>> check_csv(task, configs).ok, check_csv(task, configs, rules="scene6").ok
    (True, True)
    >>> shifted = configs.copy(); shifted[:, 1] += 0.05          # the chassis 5 cm off all along
    >>> check_csv(task, shifted).problems
    ['the first line is 5.00e-02 from robot.initial (> 1e-06)', 'grasp 50.0 mm from the cube horizontally (> 10 mm)']
    """
    if rules not in RULES:
        raise ValueError(f"rules: must be one of {', '.join(RULES)}, got {rules!r}")
    C = np.asarray(configs, dtype=float)
    verdict = Verdict(figures={"lines": int(len(C))}, rules=rules, notes=list(NOTES.get(rules, [])),
                      summary_of=_project_summary if rules == "project" else _scene6_summary)
    if C.ndim != 2 or C.shape[1] != 13 or len(C) < 2:
        verdict.results.append(CriterionResult("csv_values", FAIL, "the CSV needs at least 2 lines of 13 values"))
        return verdict
    facts = Facts(task, C)
    if rules == "project" and getattr(task, "throw_target", None) is not None:
        verdict.rules = rules = "throw"
    criteria = list(RULES[rules])
    if getattr(task, "obstacles", ()):  # judged by this project's rules, reported by Scene 6's
        criteria.append(obstacle_criterion if rules in ("project", "throw") else _reported(obstacle_criterion))
    for criterion in criteria:
        result = criterion(facts)
        if result is None:
            continue
        verdict.results.append(result)
        verdict.figures.update(result.figures)
        if result.failed and getattr(criterion, "gate", False):
            break
    return verdict


def thresholds_text(rules: str = "project") -> list[str]:
    """Each rule of a rule set's table, its threshold filled in (for ``check --help`` and the README)."""
    table = PROJECT_LIMITS if rules == "project" else SCENE6_LIMITS
    return [limit.text() for limit in table.values()]


def _project_summary(v: Verdict) -> str:
    f = v.figures
    lines = [f"check: {'RIGHT' if v.ok else 'WRONG'} ({f.get('lines', 0)} lines)"]
    if "grasp_line" in f and "grasp_horizontal_mm" in f:
        lines.append(
            f"  grasp at line {f['grasp_line']}: {f['grasp_horizontal_mm']:.2f} mm horizontal, "
            f"{f['grasp_vertical_mm']:.2f} mm vertical, closing axis {f['grasp_axis_deg']:.2f}° "
            f"off a face pair, pitch {f['grasp_pitch_deg']:.2f}° off; hold moves "
            f"{f['grasp_hold_mm']:.2f} mm"
        )
    if "release_line" in f and "release_position_mm" in f:
        lines.append(
            f"  release at line {f['release_line']}: cube {f['release_position_mm']:.2f} mm and "
            f"{f['release_yaw_deg']:.2f}° from the goal, {f['release_height_mm']:+.2f} mm from resting "
            f"height; hold moves {f['release_hold_mm']:.2f} mm"
        )
    if "predicted_landing" in f:
        x, y = f["predicted_landing"]
        lines.append(
            f"  throw released at line {f['release_line']} at {f['release_speed_m_s']:.2f} m/s: ballistic "
            f"landing ({x:.3f}, {y:.3f}), {f['predicted_landing_error_mm']:.0f} mm from the target"
        )
    lines.append(
        f"  speeds: wheels ≤ {f.get('max_wheel_speed', 0):.2f} rad/s, joints ≤ "
        f"{f.get('max_joint_speed', 0):.2f} rad/s; odometry error {f.get('odometry_error', 0):.1e}; "
        f"joint-limit excess {f.get('joint_limit_excess_rad', 0):.1e} rad; self-clearance "
        f"{f.get('self_clearance_mm', 0):.0f} mm"
    )
    if "obstacle_clearance_mm" in f:
        lines.append(f"  obstacles: the {f['obstacle_clearance_part']} comes nearest, "
                     f"{f['obstacle_clearance_mm']:.1f} mm at line {f['obstacle_clearance_line']}")
    lines.extend(f"  problem: {p}" for p in v.problems)
    return "\n".join(lines)


def _scene6_summary(v: Verdict) -> str:
    return generic_summary(v, "check (Scene 6 rules)")
