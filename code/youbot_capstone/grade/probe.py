"""The 5 mm margin probe of ``grade``: a physics replay that stops once the cube's fate is decided.

A probe asks whether the cube still arrives with its start moved: ``probe_replay`` plays the CSV
(from ``replays.probe_start`` on) in the engine, line by line, through the Player of ``physics.core``,
and stops at the first of:

* **carried** — the cube is held, lifted, and has sat still in the fingers for ``SETTLE_LINES``
  (its pose in {e} moved less than ``STILL_M`` and ``STILL_RAD``), the gripper stays closed until
  the CSV's one release, and the carried pose put through the CSV's {e} at the release line sets the
  cube down flat (its centre within ``PUT_DOWN_HEIGHT`` of resting, tilted at most 5°) without
  touching the floor before.  The rest is computed, not replayed: the cube ends where that carried
  pose puts it, judged by ``replay``'s own rule (20 mm, 10°).  It is used only when the folder's plain
  replay, which plays the whole CSV, confirms it: the same prediction from its own grasp ends within
  ``CONFIRM_M`` and ``CONFIRM_RAD`` of where its cube came to rest (``carry_check``).  Otherwise
  ``replays.run_replays`` replays the probe to the end.
* **never grasped** — the fingers have closed fully without holding the cube, and there is no second
  close: the cube is left on the floor away from the goal (fail).
* **dropped** — a lifted cube has left the closed fingers for ``DROP_LINES`` lines and lies on the
  floor more than ``DECIDED_FAR`` from the goal, and there is no second close (fail).
* otherwise the end of the CSV and ``replay``'s final hold: ``replay``'s verdict.

A CSV without exactly one close and one release after it, a task with obstacles or a throw, and an
isolated engine (ODE, played in a child process) replay every probe whole.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["ProbeOutcome", "probe_replay", "carry_check", "probe_margins", "SETTLE_LINES", "STILL_M", "STILL_RAD",
           "PUT_DOWN_HEIGHT", "CONFIRM_M", "CONFIRM_RAD", "DROP_LINES", "DECIDED_FAR"]

SETTLE_LINES = 50  # [lines] the held cube sits still in the fingers this long (0.5 s) ...
STILL_M = 0.5e-3  # [m] ... its centre in {e} moving less than this ...
STILL_RAD = math.radians(0.5)  # [rad] ... and turning less than this
PUT_DOWN_HEIGHT = 0.003  # [m] the carried pose at the release puts the cube's centre this near resting height
CONFIRM_M = 0.003  # [m] the plain replay's own prediction ends this near its cube's rest ...
CONFIRM_RAD = math.radians(2.0)  # [rad] ... and turned this little from it
DROP_LINES = 10  # [lines] a lifted cube out of the closed fingers this long is dropped ...
DECIDED_FAR = 0.10  # [m] ... and decided (fail) when it is this far from the goal


@dataclass
class ProbeOutcome:
    """What one probe replay found."""

    success: bool  #: the cube arrives (``replay``'s rule)
    how: str  #: "replayed to the end", "carried", "never grasped" or "dropped"
    lines: int  #: CSV lines played in the engine
    predicted: list[float] | None = None  #: [x, y, θ] where the carried pose puts the cube ("carried")


def _one_grasp(c: NDArray[np.float64]) -> tuple[int, int] | None:
    """(close, release): the lines of the CSV's one close and the one open after it, or None."""
    g = c[:, 12]
    closes = np.flatnonzero((g[1:] == 1.0) & (g[:-1] == 0.0)) + 1
    opens = np.flatnonzero((g[1:] == 0.0) & (g[:-1] == 1.0)) + 1
    if len(closes) != 1:
        return None
    after = opens[opens > closes[0]]
    return (int(closes[0]), int(after[0])) if len(after) == 1 else None


def _in_e(ee_pos: NDArray, ee_rot: NDArray, cube_pos: NDArray, cube_rot: NDArray) -> tuple[NDArray, NDArray]:
    """(p_ec, R_ec) of every line given: the cube in {e}."""
    p = np.einsum("nji,nj->ni", ee_rot, cube_pos - ee_pos)
    R = np.einsum("nji,njk->nik", ee_rot, cube_rot)
    return p, R


def _still(p: NDArray, R: NDArray) -> bool:
    """The cube's pose in {e} over these lines stays within ``STILL_M`` and ``STILL_RAD`` of the last."""
    if float(np.linalg.norm(p - p[-1], axis=1).max()) >= STILL_M:
        return False
    cos = (np.einsum("nij,ij->n", R, R[-1]) - 1.0) / 2.0  # trace(R_k^T R_last) = 1 + 2 cos(angle)
    return float(np.arccos(np.clip(cos.min(), -1.0, 1.0))) < STILL_RAD


def _put_down(c: NDArray[np.float64], p_ec: NDArray, R_ec: NDArray, now: int, release: int,
              goal: NDArray) -> tuple[bool, list[float]] | None:
    """(arrives, [x, y, θ]) where the carried pose (p_ec, R_ec) puts the cube at ``release``, or None
    when it would not set the cube down flat (or would touch the floor on the way)."""
    from ..physics.core import POSITION_TOLERANCE, TILT_TOLERANCE, YAW_TOLERANCE, _cube_yaw_tilt, yaw_error
    from ..youbot import CUBE_SIZE, end_effector_poses

    T = end_effector_poses(c[now: release + 1])
    centres = T[:, :3, :3] @ p_ec + T[:, :3, 3]
    half = CUBE_SIZE / 2.0
    if float(centres[:-1, 2].min()) < half - PUT_DOWN_HEIGHT or abs(float(centres[-1, 2]) - half) > PUT_DOWN_HEIGHT:
        return None
    R = T[-1, :3, :3] @ R_ec
    yaw, tilt = _cube_yaw_tilt(R)
    if tilt > TILT_TOLERANCE:
        return None
    x, y = float(centres[-1, 0]), float(centres[-1, 1])
    ok = math.hypot(x - goal[0], y - goal[1]) <= POSITION_TOLERANCE and yaw_error(yaw, float(goal[2])) <= YAW_TOLERANCE
    return ok, [x, y, float(yaw)]


def _carried_at(c: NDArray[np.float64], tr: Any, i: int, release: int, grip: NDArray) -> bool:
    """Line i ends ``SETTLE_LINES`` lines of the cube held, closed, lifted and still in the fingers."""
    from ..physics.core import LIFT_HEIGHT
    from ..youbot import CUBE_SIZE

    a = i - SETTLE_LINES + 1
    if a < 0 or i >= release:
        return False
    held = tr.held[a: i + 1] & (grip[a: i + 1] == 1.0)
    if not held.all() or float((tr.cube_pos[a: i + 1, 2] - CUBE_SIZE / 2).min()) < LIFT_HEIGHT:
        return False
    p, R = _in_e(tr.ee_pos[a: i + 1], tr.ee_rot[a: i + 1], tr.cube_pos[a: i + 1], tr.cube_rot[a: i + 1])
    return _still(p, R)


def _predict(c: NDArray[np.float64], tr: Any, i: int, release: int, goal: NDArray) -> tuple[bool, list[float]] | None:
    p, R = _in_e(tr.ee_pos[i: i + 1], tr.ee_rot[i: i + 1], tr.cube_pos[i: i + 1], tr.cube_rot[i: i + 1])
    return _put_down(c, p[0], R[0], i, release, goal)


def probe_replay(task: Any, configs: NDArray[np.float64], *, engine: str = "mujoco",
                 predict: bool = True) -> ProbeOutcome:
    """One probe replay of ``configs`` for ``task`` (see the module docstring); ``predict`` False: whole."""
    from ..csv_io import validate_configs
    from ..physics.core import HOLD, LIFT_HEIGHT, Player, engine_fact, make_backend
    from ..physics.replay import replay
    from ..youbot import CUBE_SIZE, GRIPPER_MIN_OPENING

    c = validate_configs(configs)
    grasp = _one_grasp(c)
    other = bool(getattr(task, "obstacles", ())) or getattr(task, "throw_target", None) is not None
    if grasp is None or other or engine_fact(engine, "isolated"):
        return ProbeOutcome(bool(replay(task, c, engine=engine).success), "replayed to the end", len(c))
    close, release = grasp
    goal = np.asarray(task.cube_goal, dtype=float)
    backend = make_backend(engine, task, timestep=float(engine_fact(engine, "default_timestep")))
    try:
        player = Player(backend, c, task.cube_initial, task.cube_goal, getattr(task, "throw_target", None))
        tr, grip = player.trace, c[:, 12]
        lifted_seen, out_of_hand = False, 0
        while player.line < len(c):
            i = player.play_line()
            if i < close or i >= release:
                continue
            held = bool(tr.held[i])
            if held and tr.cube_pos[i, 2] - CUBE_SIZE / 2 >= LIFT_HEIGHT:
                lifted_seen = True
            far = math.hypot(tr.cube_pos[i, 0] - goal[0], tr.cube_pos[i, 1] - goal[1]) > DECIDED_FAR
            if not lifted_seen and not tr.held[close: i + 1].any() and tr.opening[i] <= GRIPPER_MIN_OPENING + 1e-3:
                if far:
                    return ProbeOutcome(False, "never grasped", i + 1)
            out_of_hand = 0 if held else out_of_hand + 1
            if lifted_seen and out_of_hand >= DROP_LINES and far and tr.cube_on_floor[i]:
                return ProbeOutcome(False, "dropped", i + 1)
            if predict and lifted_seen and _carried_at(c, tr, i, release, grip):
                guess = _predict(c, tr, i, release, goal)
                predict = False  # one attempt: a carried pose that would not set the cube down is replayed on
                if guess is not None:
                    return ProbeOutcome(guess[0], "carried", i + 1, guess[1])
        player.hold(HOLD)
        return ProbeOutcome(bool(player.result(HOLD, 0.0).success), "replayed to the end", len(c))
    finally:
        backend.close()


def carry_check(result: Any, configs: NDArray[np.float64]) -> bool | None:
    """Does the plain replay ``result`` (with its trace) of ``configs`` confirm the carried prediction?

    The same prediction ``probe_replay`` makes, from the plain replay's own grasp, must end within
    ``CONFIRM_M`` and ``CONFIRM_RAD`` of where its cube came to rest.  None: it makes no prediction.
    """
    from ..physics.core import yaw_error

    tr = result.trace
    c = np.asarray(configs, dtype=float)
    grasp = _one_grasp(c)
    if tr is None or grasp is None:
        return None
    (close, release), goal = grasp, np.asarray(result.cube_goal, dtype=float)
    for i in range(close, release):
        if _carried_at(c, tr, i, release, c[:, 12]):
            guess = _predict(c, tr, i, release, goal)
            if guess is None:
                return None
            x, y, th = guess[1]
            fx, fy, fth = result.cube_final
            return bool(math.hypot(x - fx, y - fy) <= CONFIRM_M and yaw_error(th, fth) <= CONFIRM_RAD)
    return None


def probe_margins(task: Any, configs: NDArray[np.float64], direction: str, *, engine: str = "mujoco",
                  shift: float = 0.005, tolerance: float = 0.001, predict: bool = True) -> Any:
    """A ``physics.margins.Margins`` of one direction: the cube's start moved ``shift`` along it
    (``probe_replay``), bisected down to ``tolerance`` when that fails.  Its notes say how many probes
    stopped early, and ``predicted`` (an attribute) how many were computed from the carried pose."""
    from ..physics.core import engine_fact
    from ..physics.margins import DIRECTIONS, Margins, ShiftMargin, grasp_axes

    start = time.perf_counter()
    c = np.asarray(configs, dtype=float)
    axes = grasp_axes(task, c)
    outcomes: list[ProbeOutcome] = []
    shifts: dict[str, ShiftMargin] = {}
    notes: list[str] = []
    approach, closing = axes if axes is not None else (np.zeros(2), np.zeros(2))
    if axes is None:
        notes.append("no shift margins: the CSV never closes the gripper with y_e horizontal")
    else:
        which, sign = DIRECTIONS[direction]
        u = sign * (approach if which == "approach" else closing)
        base = np.asarray(task.cube_initial, dtype=float)

        def ok_at(d: float) -> bool:
            moved = base.copy()
            moved[:2] += d * u
            outcomes.append(probe_replay(task.with_changes(cube_initial=moved), c, engine=engine, predict=predict))
            return outcomes[-1].success

        lo, hi = 0.0, float(shift)
        if ok_at(hi):
            shifts[direction] = ShiftMargin(direction, u.tolist(), hi, None)
        else:
            while hi - lo > tolerance:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if ok_at(mid) else (lo, mid)
            shifts[direction] = ShiftMargin(direction, u.tolist(), lo, hi)
    m = Margins(engine=engine, success=True, approach_axis=[float(v) for v in approach],
                closing_axis=[float(v) for v in closing], shifts=shifts, min_friction=None, friction_fails=None,
                shift_tolerance_m=float(tolerance), friction_tolerance=0.0, replays=len(outcomes),
                wall_time_s=time.perf_counter() - start, timestep_s=float(engine_fact(engine, "default_timestep")),
                notes=notes)
    m.outcomes = outcomes  # type: ignore[attr-defined]
    return m
