"""The physics item of a results folder: the replay to run, and the verdict from its result.

``physics_plan`` says which replay a folder needs (or gives the item at once: SKIP, nothing to
replay, too long); ``grading.resolve_physics`` runs every plan of a grade together
(``replays.run_replays``); ``physics_item`` turns a replay and its margin probes into the item, in
tiers from the cube's size and the goal's outline (docs/grading.md, "Physics tiers").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..youbot import CUBE_SIZE
from .infer import DEFAULT_CUBE_GOAL, DEFAULT_CUBE_INITIAL, CsvFacts
from .items import FAIL, MARGIN_WARN, MAX_REPLAY_LINES, PASS, SKIP, WARN, Item, task_for, worst

__all__ = ["PhysicsPlan", "physics_plan", "physics_item", "goal_offset", "ENGINE_NAMES", "ON_GOAL", "ON_GOAL_YAW",
           "NEAR_GOAL", "NEAR_GOAL_YAW"]

ENGINE_NAMES = {"mujoco": "MuJoCo", "bullet": "Bullet", "ode": "ODE"}
#: Physics tiers, from the cube (5 cm) and the goal's outline (the cube's footprint at the goal):
ON_GOAL = CUBE_SIZE / 2  # [m] PASS: the cube's centre inside the outline (it covers the goal's centre) ...
ON_GOAL_YAW = math.radians(10.0)  # [rad] ... turned at most this (the replay's own yaw rule), modulo 90°
NEAR_GOAL = CUBE_SIZE  # [m] WARN: the footprints still overlap (the cube sits on the outline's edge) ...
NEAR_GOAL_YAW = math.radians(20.0)  # [rad] ... turned at most this; beyond either: FAIL (beside the goal)


@dataclass
class PhysicsPlan:
    """A replay to run for one folder's physics item (``physics_plan``)."""

    task: Any
    configs: NDArray[np.float64]
    source: str  #: which cube poses: "the default cube poses" or "the cube poses inferred from the CSV"
    engine: str = "mujoco"


def physics_plan(kind: str | None, configs: NDArray[np.float64] | None, why: str | None, facts: CsvFacts | None,
                 *, run: bool, engine: str = "mujoco") -> Item | PhysicsPlan:
    """The physics item when no replay is needed (SKIP, FAIL, too long), else the replay to run."""
    if not run:
        return Item("physics", SKIP, "not replayed (--no-physics)")
    if configs is None:
        return Item("physics", FAIL, f"nothing to replay: {why}")
    if len(configs) > MAX_REPLAY_LINES:
        return Item("physics", WARN, f"not replayed: {len(configs)} lines (more than {MAX_REPLAY_LINES})")
    if kind in ("best", "overshoot") or facts is None or facts.cube_goal is None:
        start, goal, source = DEFAULT_CUBE_INITIAL, DEFAULT_CUBE_GOAL, "the default cube poses"
    else:
        start, goal, source = facts.cube_start, facts.cube_goal, "the cube poses inferred from the CSV"
    from ..task import TaskError

    try:
        task = task_for(start, goal)
    except TaskError as exc:
        return Item("physics", FAIL, f"cannot replay with {source}: {exc}")
    return PhysicsPlan(task, configs, source, engine)


def goal_offset(r: Any) -> tuple[float, float]:
    """(largest offset of the cube's centre along the goal's own axes [m], yaw error [rad]) of a replay."""
    gx, gy, gth = r.cube_goal
    dx, dy = r.cube_final[0] - gx, r.cube_final[1] - gy
    c, s = math.cos(gth), math.sin(gth)
    return max(abs(c * dx + s * dy), abs(-s * dx + c * dy)), float(r.yaw_error_rad)


def physics_item(plan: PhysicsPlan, r: Any, probes: list[Any] | None) -> Item:
    """The physics item from the plain replay ``r`` (or its exception) and the margin probes (or None).

    Tiers (``ON_GOAL``, ``NEAR_GOAL``): the cube must be grasped, lifted, released, resting flat and
    settled; then PASS with its centre inside the goal's outline (turned ≤ 10°), WARN while its
    footprint still overlaps the goal's (≤ 20°), FAIL beside it.  The replay's own verdict (its 20 mm
    rule, ``replay``'s exit status) is reported with it.
    """
    from ..physics.scene import MissingSimDependency

    name = ENGINE_NAMES.get(plan.engine, plan.engine)
    if isinstance(r, MissingSimDependency):
        return Item("physics", SKIP, f"not replayed: {r}", {"engine": plan.engine})
    if isinstance(r, Exception):
        return Item("physics", FAIL, f"the {name} replay failed: {str(r).splitlines()[0][:200] if str(r) else r!r}",
                    {"engine": plan.engine})
    fig = {"cube_initial": list(plan.task.cube_initial), "cube_goal": list(plan.task.cube_goal), **r.to_dict(),
           "engine": plan.engine, "replay_success": bool(r.success)}
    off, yaw = goal_offset(r)
    fig.update(goal_offset_mm=1000 * off, goal_yaw_deg=math.degrees(yaw))
    said = (f"replayed in {name} with {plan.source}: the cube ends {1000 * r.position_error_m:.1f} mm and "
            f"{math.degrees(yaw):.1f}° from the goal ({1000 * off:.1f} mm along its axes)"
            + (f", slip {1000 * r.max_slip_m:.1f} mm" if r.grasped else "") + f" ({r.wall_time_s:.2f} s)"
            + f"; replay's own verdict: {'arrives' if r.success else 'misses'}")
    not_put = [why for bad, why in (
        (not r.grasped, "the fingers never held the cube"), (r.grasped and not r.lifted, "the cube was never lifted"),
        (r.held_at_end, "the gripper still holds the cube at the end"),
        (not r.resting_on_floor, "the cube does not rest flat on the floor"),
        (r.resting_on_floor and not r.settled, "the cube is still moving"),
        (bool(getattr(r, "obstacle_contacts", [])), "the robot or the cube touched an obstacle")) if bad]
    if not_put:
        return Item("physics", FAIL, f"{said}: " + "; ".join(not_put), fig)
    if off <= ON_GOAL and yaw <= ON_GOAL_YAW:
        verdict, where = PASS, (f"on the goal (its centre inside the goal's {1000 * CUBE_SIZE:.0f} mm outline, "
                                f"≤ {math.degrees(ON_GOAL_YAW):.0f}°)")
    elif off < NEAR_GOAL and yaw <= NEAR_GOAL_YAW:
        verdict, where = WARN, (f"on the goal's edge (more than {1000 * ON_GOAL:.0f} mm or "
                                f"{math.degrees(ON_GOAL_YAW):.0f}° off, the footprints still overlap)")
    else:
        return Item("physics", FAIL, f"{said}: beside the goal (its footprint does not overlap the goal's, or "
                    f"turned more than {math.degrees(NEAR_GOAL_YAW):.0f}°)", fig)
    if probes is None:
        return Item("physics", verdict, f"{said} — {where}", fig)
    mv, text, extra = _margins_from(probes)
    fig.update(extra)
    return Item("physics", worst([verdict, mv]), f"{said} — {where}; {text}", fig)


def _margins_from(probes: list[Any]) -> tuple[str, str, dict[str, Any]]:
    """(verdict, text, figures) of the 5 mm robustness probe from one ``Margins`` per direction."""
    errors = [p for p in probes if isinstance(p, Exception)]
    if errors:
        return WARN, f"the margin probe failed ({str(errors[0])[:120]})", {}
    shifts = {k: v for p in probes for k, v in p.shifts.items()}
    replays = sum(p.replays for p in probes)
    carried = sum(o.how == "carried" for p in probes for o in getattr(p, "outcomes", ()))
    how = (f"{replays} probe replays" + (f", {carried} of them stopped once the cube sat still in the fingers, "
                                          f"the put-down computed from that carried pose" if carried else ""))
    fig = {"margins": {"shifts_m": {k: v.holds_m for k, v in shifts.items()}, "replays": replays, "carried": carried,
                       "smallest_shift_m": min((v.holds_m for v in shifts.values()), default=None),
                       "fails_m": {k: v.fails_m for k, v in shifts.items()},
                       "notes": sorted({n for p in probes for n in p.notes})}}
    if not shifts:
        notes = sorted({n for p in probes for n in p.notes})
        return PASS, "; ".join(notes) or "no shift margins", fig
    worst_dir = min(shifts.values(), key=lambda sm: sm.holds_m)
    smallest = worst_dir.holds_m
    if smallest < MARGIN_WARN:
        edge = f", {1000 * worst_dir.fails_m:.0f} mm fails" if worst_dir.fails_m is not None else ""
        return WARN, (f"it arrives, but only just: the cube's start may move only {1000 * smallest:.0f} mm along "
                      f"{worst_dir.direction}{edge} (a margin below {1000 * MARGIN_WARN:.0f} mm; "
                      f"{how})"), fig
    return PASS, (f"the cube still arrives with its start moved {1000 * MARGIN_WARN:.0f} mm along the approach and "
                  f"closing axes, each way ({how})"), fig
