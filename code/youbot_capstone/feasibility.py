"""Can this task be done, at a bounded cost?  The checks ``parse_task`` runs on a well-formed task.

``task.py`` says what a task file may contain (each key, its type, its range); this module says
whether the task it describes makes sense as a whole: {e} and the arm above the floor, the arm
clear of the chassis, the start inside the joint limits — and the bounds on the *work* the inputs
multiply to, which no single key's range can bound:

* a run simulates ``k × lines`` control steps (``lines`` = the reference's CSV lines): at most
  ``MAX_CONTROL_STEPS`` (about 1.5 KiB of memory each, so about 1.5 GiB at the bound);
* a replay takes ``lines × substeps`` physics steps: at most ``MAX_REPLAY_STEPS`` (``replay
  --margins`` counts all its replays, ``MARGIN_REPLAYS`` of them, against it);
* a task holds at most ``MAX_OBSTACLES`` obstacles, and its planner at most ``MAX_ITERATIONS``
  iterations and ``MAX_PLANNER_WORK`` obstacle-iterations (each iteration checks every obstacle).

Every refusal is a ``TaskError`` (or, for the planned length, ``PlanningError``) naming the field.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from .collision import min_clearance
from .errors import PlanningError, TaskError
from .youbot import JointLimits, end_effector_pose


class TaskFacts(Protocol):
    """What ``check_feasible`` reads of a ``task.Task`` (which calls it while it is being made)."""

    Tse_initial: NDArray[np.float64]
    robot_initial: NDArray[np.float64]
    joint_limits: JointLimits | None
    obstacles: Sequence[Any]
    clearance: float
    cube_initial: NDArray[np.float64]
    cube_goal: NDArray[np.float64]

__all__ = ["check_feasible", "check_control_work", "check_replay_work", "check_planner_work", "MIN_E_HEIGHT",
           "MAX_CONTROL_STEPS", "MAX_REPLAY_STEPS", "MAX_LINES", "MAX_OBSTACLES", "MAX_ITERATIONS",
           "MAX_PLANNER_WORK", "MARGIN_REPLAYS"]

#: {e} may not start below this height [m]: the fingers reach 3.5 cm behind {e} and the gripper
#: body more, so an {e} under 2 cm would put the gripper into the floor.
MIN_E_HEIGHT = 0.02

MAX_LINES = 200_000  # CSV lines (2,000 s) a reference may have
#: Control steps (k × CSV lines) a run may take: the loop keeps ~1.5 KiB per step, so 10⁶ steps is
#: ~1.5 GiB and a few minutes; k = 100 still allows 10,000 lines (100 s), k = 1 the full MAX_LINES.
MAX_CONTROL_STEPS = 1_000_000
#: Physics steps (CSV lines × steps per line) a replay may take: MAX_LINES lines at the default
#: 2 ms step (5 a line), or 10,000 lines at the finest 0.1 ms.  ~25 µs each: under a minute.
MAX_REPLAY_STEPS = 1_000_000
#: Replays ``replay --margins`` runs at most (the nominal one, then bisections of the cube's start
#: along two axes and of the friction): its work is this many times one replay's.
MARGIN_REPLAYS = 40
#: Obstacles a task (or ``sweep --obstacles``) may have.  A room holds a few to a few dozen; at 64
#: placing them at random (every new one checked against the task, 200 tries each) takes ~2.5 s,
#: and the distances of every CSV line to every obstacle stay a bounded amount of work.
MAX_OBSTACLES = 64
#: RRT-Connect iterations a transit may take.  The default 3,000 finds the paths here in tens to
#: hundreds; an iteration costs ~45 µs per obstacle (measured: 5,000 iterations around a ring of 40
#: cylinders, 9 s), so 10⁵ iterations is already minutes with a dozen obstacles.
MAX_ITERATIONS = 100_000
#: Iterations × obstacles a transit may take: ~45 s at the measured ~45 µs per obstacle-iteration
#: (two transits a task).  3,000 iterations with 64 obstacles is 192,000.
MAX_PLANNER_WORK = 1_000_000


def check_feasible(task: TaskFacts) -> None:
    """Refuse tasks that cannot be done, with the reason (``TaskError``)."""
    if task.Tse_initial[2, 3] < MIN_E_HEIGHT:
        raise TaskError(
            "trajectory.Tse_initial",
            f"{{e}} would start {task.Tse_initial[2, 3]:.3f} m high: below the floor clearance "
            f"of {MIN_E_HEIGHT} m",
        )
    start = end_effector_pose(task.robot_initial)
    if start[2, 3] < MIN_E_HEIGHT:
        raise TaskError("robot.initial", f"the arm puts {{e}} {start[2, 3]:.3f} m high: into the floor")
    clearance = float(min_clearance(task.robot_initial[3:8])[0])
    if clearance < 0.0:
        raise TaskError("robot.initial", f"the arm starts inside the chassis or itself (capsule model: "
                        f"{1000 * clearance:.0f} mm of overlap)")
    if task.joint_limits is not None:
        th = task.robot_initial[3:8]
        for j in range(5):
            lo, hi = task.joint_limits.lower[j], task.joint_limits.upper[j]
            if not lo <= th[j] <= hi:
                raise TaskError(
                    f"robot.initial[{j + 3}]",
                    f"J{j + 1} = {th[j]:.4g} is outside its joint limits [{lo:.4g}, {hi:.4g}] "
                    f"(set [limits] J{j + 1} or limits.joint_limits = false)",
                )
    check_planner_work(len(task.obstacles), task.planner_iterations)
    if task.obstacles:  # the cube's start and goal free, the robot's start clear of every obstacle
        from .obstacles.geometry import check_obstacle_task

        check_obstacle_task(task.obstacles, task.clearance, task.cube_initial, task.cube_goal, task.robot_initial)


def check_planner_work(obstacles: int, iterations: int) -> None:
    """Refuse more than ``MAX_OBSTACLES`` obstacles, ``MAX_ITERATIONS`` iterations or ``MAX_PLANNER_WORK``
    obstacle-iterations (``TaskError``), before any obstacle is placed or checked."""
    if obstacles > MAX_OBSTACLES:
        raise TaskError("obstacles", f"{obstacles:,} obstacles: more than {MAX_OBSTACLES}")
    if iterations > MAX_ITERATIONS:
        raise TaskError("planner.iterations", f"{iterations:,}: more than {MAX_ITERATIONS:,}")
    if obstacles and iterations * obstacles > MAX_PLANNER_WORK:
        raise TaskError("planner.iterations", f"{iterations:,} iterations × {obstacles} obstacles is "
                        f"{iterations * obstacles:,}: more than {MAX_PLANNER_WORK:,} (fewer iterations or obstacles)")


def check_control_work(lines: int, k: int) -> None:
    """Refuse a planned reference of ``lines`` CSV lines at ``k`` steps a line that is too long.

    Called by the planner once it knows the segment durations, before anything is allocated.
    """
    if lines > MAX_LINES:
        raise PlanningError("cube", f"the reference would be {lines:,} lines ({lines / 100:,.0f} s) long: more "
                            f"than {MAX_LINES:,}; bring the cube, its goal and the robot closer or raise the "
                            "speeds", kind="too long")
    if lines * k > MAX_CONTROL_STEPS:
        raise PlanningError("trajectory.k", f"{lines:,} lines × k = {k} is {lines * k:,} control steps: more than "
                            f"{MAX_CONTROL_STEPS:,} (lower k, trajectory.settle or the distances)", kind="too long")


def check_replay_work(lines: int, substeps: int, replays: int = 1) -> str | None:
    """None if ``replays`` replays of ``lines`` CSV lines at ``substeps`` physics steps a line are
    allowed, else why not (``replay --margins`` asks for ``MARGIN_REPLAYS``)."""
    total = lines * substeps * replays
    if total > MAX_REPLAY_STEPS:
        times = f" × {replays} replays (--margins)" if replays > 1 else ""
        return (f"{lines:,} lines × {substeps} physics steps a line{times} is {total:,} steps: more than "
                f"{MAX_REPLAY_STEPS:,} (replay a shorter CSV or use a coarser --timestep)")
    return None
