"""How far a CSV is from failing: ``replay_margins``, by bisection over a few replays each.

A replay says whether the cube arrives; the margins say by how much.  For one CSV, in one engine:

* **shifts** — the largest shift of the cube's *start* along the gripper's approach direction and
  along its closing axis, each sign, for which the cube still arrives (the CSV unchanged: as if the
  cube had been put down that far from where the planner expected it).  The axes are horizontal and
  taken at the line where the gripper first closes: *closing* is y_e projected on the floor (+ is the
  +y_e side), *approach* the horizontal direction perpendicular to it that points from the chassis
  towards the cube (+ is further from the robot).
* **friction** — the smallest friction scale (every contact pair's coefficient multiplied by it:
  floor, pads and cube together) for which the cube still arrives, reported as the pad-cube μ.

Each figure comes from a bisection between a shift (or scale) that succeeded and one that failed,
down to ``tolerance``; it assumes one edge in the searched range.  Right at an edge the outcome is
chaotic (a finger landing on the cube's top edge), so the figure is where this bisection found the
edge, good to the tolerance, and the two engines may put it in different places: information, not a
bug.  ``grade`` warns when ``Margins.smallest_shift_m`` is below 5 mm.

Example::

    from youbot_capstone import load_task
    from youbot_capstone.physics.replay import read_csv
    from youbot_capstone.physics.margins import replay_margins
    m = replay_margins(load_task("results/best"), read_csv("results/best/youbot.csv"), engine="bullet")
    print("\\n".join(m.table()), m.smallest_shift_m)
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ..csv_io import validate_configs
from ..youbot import end_effector_pose
from .core import engine_fact
from .replay import ReplayResult, replay

__all__ = ["DIRECTIONS", "Margins", "ShiftMargin", "grasp_axes", "replay_margins", "scale_friction"]

#: The four shift directions: name -> (axis, sign).
DIRECTIONS: dict[str, tuple[str, float]] = {
    "approach+": ("approach", 1.0),
    "approach-": ("approach", -1.0),
    "closing+": ("closing", 1.0),
    "closing-": ("closing", -1.0),
}
SHIFT_LIMIT = 0.05  # [m] the largest shift tried (the 5 cm cube is missed by the 2-7 cm gripper well before)
SHIFT_TOLERANCE = 0.001  # [m] bisect until the success/failure bracket is this narrow
FRICTION_RANGE = (0.02, 1.0)  # friction scales searched (1.0 = the engine's own coefficients)
FRICTION_TOLERANCE = 0.1  # bisect (geometrically) until failed/held scales are within 10 %


@dataclass
class ShiftMargin:
    """The edge along one direction: ``holds_m`` succeeded, ``fails_m`` failed (None: none up to the limit)."""

    direction: str  #: "approach+", "approach-", "closing+" or "closing-"
    axis: list[float]  #: unit (x, y) of the shift on the floor (sign included)
    holds_m: float  #: the largest shift that still succeeded [m] (0 when the CSV fails as it is)
    fails_m: float | None  #: the smallest shift that failed [m]; None if even ``limit`` succeeded


@dataclass
class Margins:
    """The margins of one CSV in one engine (``replay_margins``); ``to_dict`` is the JSON form.

    ``smallest_shift_m`` is the figure a grader compares with 5 mm.
    """

    engine: str  #: the physics engine
    success: bool  #: the CSV as it is succeeds (otherwise every margin is 0)
    approach_axis: list[float]  #: unit (x, y): the gripper's approach direction on the floor at the grasp
    closing_axis: list[float]  #: unit (x, y): its closing axis (+y_e) on the floor at the grasp
    shifts: dict[str, ShiftMargin]  #: direction name -> its edge
    min_friction: float | None  #: the smallest pad-cube μ that still held (the scale × the engine's pad-cube μ)
    friction_fails: float | None  #: the largest pad-cube μ found to fail (None: even the lowest held)
    shift_tolerance_m: float  #: the bisection's resolution for shifts [m]
    friction_tolerance: float  #: ... and for the friction (ratio - 1)
    replays: int  #: replays run, the nominal one included
    wall_time_s: float  #: time all of them took [s]
    timestep_s: float  #: physics step of every replay [s]
    notes: list[str] = field(default_factory=list)  #: why a figure is missing, if one is

    @property
    def smallest_shift_m(self) -> float:
        """The smallest shift margin of the four [m] (0 when the CSV fails as it is)."""
        return min((s.holds_m for s in self.shifts.values()), default=0.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values (``smallest_shift_m`` included)."""
        d = dataclasses.asdict(self)
        d["smallest_shift_m"] = self.smallest_shift_m
        return d

    def table(self) -> list[str]:
        """A short human-readable table: one line a direction, then the friction."""
        lines = [
            f"margins ({self.engine}, {self.replays} replays, {self.wall_time_s:.1f} s): how far the cube's "
            f"start may move and the friction drop before the cube no longer arrives"
        ]
        if not self.success:
            return lines + ["  the CSV fails as it is: no margins", *(f"  {n}" for n in self.notes)]
        ax, ay = self.approach_axis
        cx, cy = self.closing_axis
        lines.append(f"  approach axis ({ax:+.3f}, {ay:+.3f}), closing axis ({cx:+.3f}, {cy:+.3f}) on the floor")
        tol = 1000 * self.shift_tolerance_m
        for s in self.shifts.values():
            if s.fails_m is None:
                edge = f"holds up to the {1000 * s.holds_m:.0f} mm searched"
            else:
                edge = f"holds {1000 * s.holds_m:5.1f} mm, fails {1000 * s.fails_m:5.1f} mm"
            lines.append(f"  shift {s.direction:10s} {edge}  (±{tol:.1f} mm)")
        if self.min_friction is not None:
            fails = "none dropped" if self.friction_fails is None else f"drops at μ {self.friction_fails:.3f}"
            lines.append(f"  friction    holds down to pad-cube μ {self.min_friction:.3f}, {fails}")
        lines.append(f"  smallest shift margin: {1000 * self.smallest_shift_m:.1f} mm")
        lines.extend(f"  {n}" for n in self.notes)
        return lines


def scale_friction(engine: str, params: Any, scale: float) -> tuple[Any, float]:
    """(params with every contact pair's friction × ``scale``, the resulting pad-cube μ) for ``engine``.

    MuJoCo takes the larger coefficient of a pair, so scaling every geom's coefficient scales every
    pair; the Bullet and ODE parameters hold pair values and a ``friction_scale``.
    """
    if engine == "mujoco":
        from .scene import PhysicsParameters

        p = params or PhysicsParameters()
        scaled = dataclasses.replace(
            p,
            cube_friction=p.cube_friction * scale,
            floor_friction=p.floor_friction * scale,
            finger_friction=p.finger_friction * scale,
        )
        return scaled, max(scaled.finger_friction, scaled.cube_friction)
    if engine == "bullet":
        from .bullet import BulletParameters

        b = params or BulletParameters()
        scaled_b = dataclasses.replace(b, friction_scale=b.friction_scale * scale)
        return scaled_b, scaled_b.friction_scale * scaled_b.pad_cube_friction
    if engine == "ode":
        from .ode_backend import OdeParameters

        o = params or OdeParameters()
        scaled_o = dataclasses.replace(o, friction_scale=o.friction_scale * scale)
        return scaled_o, scaled_o.friction_scale * scaled_o.pad_cube_friction
    raise ValueError(f"no friction scaling known for engine {engine!r}")


def grasp_axes(task: Any, configs: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray] | None:
    """(approach, closing) unit (x, y) axes on the floor at the first close of the gripper, or None.

    None when the CSV never closes the gripper or {e}'s y axis is (nearly) vertical there.
    """
    c = np.asarray(configs, dtype=float)
    closes = np.flatnonzero((c[1:, 12] == 1.0) & (c[:-1, 12] == 0.0)) + 1
    if len(closes) == 0:
        if c[0, 12] != 1.0:
            return None
        closes = np.array([0])
    row = c[int(closes[0])]
    T = end_effector_pose(row)
    closing = T[:2, 1].copy()
    n = float(np.linalg.norm(closing))
    if n < 0.2:  # y_e within ~11° of vertical: no horizontal closing direction to speak of
        return None
    closing /= n
    approach = np.array([closing[1], -closing[0]])
    toward_cube = np.asarray(task.cube_initial[:2], dtype=float) - row[1:3]
    if float(approach @ toward_cube) < 0.0:
        approach = -approach
    return approach, closing


def replay_margins(
    task: Any,
    configs: npt.ArrayLike,
    *,
    engine: str = "mujoco",
    timestep: float | None = None,
    params: Any = None,
    directions: Sequence[str] = tuple(DIRECTIONS),
    friction: bool = True,
    shift_limit: float = SHIFT_LIMIT,
    tolerance: float = SHIFT_TOLERANCE,
    friction_range: tuple[float, float] = FRICTION_RANGE,
    friction_tolerance: float = FRICTION_TOLERANCE,
    nominal: ReplayResult | None = None,
    progress: Callable[[str], None] | None = None,
) -> Margins:
    """The margins of a CSV in one engine: shifts of the cube's start and the friction it tolerates.

    Parameters
    ----------
    task : Task
        The task the CSV was made for (its cube start is shifted, its goal kept).
    configs : array-like, shape (N, 13)
        The CSV rows.
    engine, timestep, params
        As for ``replay`` (None: the engine's default step); every replay uses them.
    directions : sequence of str
        Which of ``DIRECTIONS`` to search (default all four).
    friction : bool
        Also search the friction scale.
    shift_limit, tolerance : float
        The largest shift tried, and the bracket width to stop at [m].  Each direction costs
        1 + ceil(log2(shift_limit / tolerance)) replays (7 with the defaults).
    friction_range, friction_tolerance
        The friction scales searched (low, high) and the ratio - 1 to stop at (7 replays by default).
    nominal : ReplayResult, optional
        The replay of the CSV as it is, if already made (saves one replay).
    progress : callable, optional
        Called with a short text after every replay.

    Returns
    -------
    Margins
        Its ``smallest_shift_m`` [m] is the smallest of the four shift margins.

    Raises
    ------
    CsvError, ValueError, MissingSimDependency
        As ``replay`` (and ValueError for an unknown direction or a non-positive tolerance).
    """
    c = validate_configs(configs)
    unknown = [d for d in directions if d not in DIRECTIONS]
    if unknown:
        raise ValueError(f"unknown margin direction(s) {unknown}; choose from {list(DIRECTIONS)}")
    if not (0.0 < tolerance < shift_limit):
        raise ValueError(f"tolerance must be in (0, shift_limit), got {tolerance!r}")
    lo_mu, hi_mu = friction_range
    if not (0.0 < lo_mu < hi_mu and friction_tolerance > 0.0):
        raise ValueError(f"friction_range must be 0 < low < high, got {friction_range!r}")
    start = time.perf_counter()
    count = 0
    if timestep is None:
        timestep = float(engine_fact(engine, "default_timestep"))

    def run(label: str, t: Any, p: Any = params) -> bool:
        nonlocal count
        count += 1
        ok = replay(t, c, engine=engine, timestep=timestep, params=p).success
        if progress is not None:
            progress(f"{label}: {'arrives' if ok else 'fails'}")
        return ok

    success = run("as it is", task) if nominal is None else bool(nominal.success)
    axes = grasp_axes(task, c)
    notes: list[str] = []
    if axes is None:
        notes.append("no shift margins: the CSV never closes the gripper with y_e horizontal")
        approach = closing = np.zeros(2)
    else:
        approach, closing = axes
    shifts: dict[str, ShiftMargin] = {}
    min_mu: float | None = None
    fails_mu: float | None = None
    if success and axes is not None:
        base = np.asarray(task.cube_initial, dtype=float)
        for name in directions:
            which, sign = DIRECTIONS[name]
            u = sign * (approach if which == "approach" else closing)

            def ok_at(d: float, u: np.ndarray = u, name: str = name) -> bool:
                moved = base.copy()
                moved[:2] += d * u
                return run(f"shift {name} {1000 * d:.1f} mm", task.with_changes(cube_initial=moved))

            lo, hi = 0.0, float(shift_limit)
            if ok_at(hi):
                shifts[name] = ShiftMargin(name, u.tolist(), hi, None)
                continue
            while hi - lo > tolerance:
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if ok_at(mid) else (lo, mid)
            shifts[name] = ShiftMargin(name, u.tolist(), lo, hi)
    elif not success:
        notes.append("the CSV fails as it is")
        for name in directions:
            which, sign = DIRECTIONS[name]
            u = sign * (approach if which == "approach" else closing)
            shifts[name] = ShiftMargin(name, u.tolist(), 0.0, 0.0)
    if friction and success:

        def held(s: float) -> bool:
            scaled, _ = scale_friction(engine, params, s)
            return run(f"friction × {s:.3f}", task, scaled)

        lo_s, hi_s = float(lo_mu), float(hi_mu)
        if hi_s != 1.0 and not held(hi_s):
            notes.append(f"friction: even × {hi_s:g} drops the cube")
        elif held(lo_s):
            min_mu = scale_friction(engine, params, lo_s)[1]
        else:
            while hi_s / lo_s > 1.0 + friction_tolerance:
                mid = math.sqrt(lo_s * hi_s)
                lo_s, hi_s = (lo_s, mid) if held(mid) else (mid, hi_s)
            min_mu = scale_friction(engine, params, hi_s)[1]
            fails_mu = scale_friction(engine, params, lo_s)[1]
    return Margins(
        engine=engine,
        success=bool(success),
        approach_axis=[float(v) for v in approach],
        closing_axis=[float(v) for v in closing],
        shifts=shifts,
        min_friction=min_mu,
        friction_fails=fails_mu,
        shift_tolerance_m=float(tolerance),
        friction_tolerance=float(friction_tolerance),
        replays=count,
        wall_time_s=time.perf_counter() - start,
        timestep_s=float(timestep),
        notes=notes,
    )
