"""Whole-robot transit planning among obstacles with OMPL, and its time parametrisation.

The two transits of the capstone (segment 1: the start to the pick standoff; segment 5: the pick
standoff to the place standoff) are planned in the robot's configuration space: the chassis pose
(x, y, φ) and an arm-progress coordinate λ ∈ [0, 1] whose arm posture blends linearly from the
transit's first posture to its last.  A state is valid when the whole robot (``geometry``: chassis
box with its wheels, arm capsules, fingers, the carried cube) keeps ``clearance`` plus a small margin
from every obstacle, the arm does not meet the chassis or itself, and in segment 1 the chassis keeps
off the cube resting at its start.

Reproducible by construction: OMPL's generator is seeded from ``[planner] seed`` before anything
random is made, the planner (RRT-Connect, single-threaded) stops at the first exact solution or after
a fixed number of iterations — never on wall-clock time — and the simplification is a fixed sequence
(vertex reduction, collapse, B-spline smoothing), itself validity-checked.  Every OMPL object lives
inside ``plan_path`` so that nothing of nanobind's is alive at interpreter exit (it would print
"leaked instance" lines on stderr).

Nothing here imports OMPL at module level: ``import_ompl`` is the one place it is loaded, so a task
without obstacles never needs the ``plan`` extra.
"""

from __future__ import annotations

import importlib
import math
from dataclasses import dataclass
from types import ModuleType

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ..collision import min_clearance
from ..errors import EXIT_FAILED, PlanningError, UserError
from ..lie import rotation_angles
from ..trajectory_generator import _time_scaling
from ..youbot import (
    ARM_BASE_X,
    CHASSIS_HEIGHT,
    F_PINV,
    J2_OFFSET_X,
    L2,
    L3,
    L4,
    end_effector_poses,
)
from .geometry import (
    CARRIED_CUBE_RADIUS,
    DEFAULT_ITERATIONS,
    Obstacle,
    ObstacleSet,
    arm_points_in_b,
    min_obstacle_distance,
    to_world,
)

__all__ = [
    "PLAN_HINT",
    "MissingPlanDependency",
    "NoPathError",
    "import_ompl",
    "plan_path",
    "path_costs",
    "time_parametrise",
    "TransitPath",
]

PLAN_HINT = 'a task with obstacles needs the motion planner OMPL: pip install -e ".[plan]"'

#: [m] the planner keeps this much more than the clearance: the controller tracks the planned path
#: to well under a millimetre, and the validity of a motion is checked at a finite resolution.
PLANNING_MARGIN = 0.01
#: State-space weights: a radian of chassis yaw counts as this many metres (the arm's reach from
#: the chassis centre is 0.5-0.7 m, so a yaw moves the gripper that far per radian) ...
YAW_WEIGHT = 0.5
#: ... and the whole arm blend counts as this many metres.
BLEND_WEIGHT = 0.3
#: [m] a motion is checked for validity at least every this far (in the weighted state space).
CHECK_RESOLUTION = 0.02
#: Rounds of corner cutting after the shortcutting.
SMOOTHING_ROUNDS = 3
#: [m] the dense path handed on is sampled at this spacing (weighted state space).
DENSE_STEP = 0.005
#: Fraction of the wheel and joint speed limits the planned motion may use: the feedback needs the
#: rest (segment 1 removes the initial error on top of the planned motion).
SPEED_SHARE = 0.5
#: [m] the robot's reach from {b}: no part of it (arm stretched, carried cube) is farther away.
ROBOT_REACH = math.hypot(0.30, 0.20) + ARM_BASE_X + J2_OFFSET_X + L2 + L3 + L4 + 2 * CARRIED_CUBE_RADIUS


class MissingPlanDependency(UserError, ImportError):
    """OMPL is not installed: a user error (exit 2) whose ``str()`` is the one-line fix."""


class NoPathError(PlanningError):
    """No collision-free transit was found: exit 1, ``str()`` says which segment."""

    def __init__(self, message: str) -> None:
        super().__init__("", message, kind="no_path", exit_status=EXIT_FAILED)

    def __reduce__(self):  # picklable (sweep workers send errors back)
        return type(self), (self.problem,), self.__dict__


def import_ompl() -> tuple[ModuleType, ModuleType, ModuleType]:
    """``(ompl.base, ompl.geometric, ompl.util)`` or ``MissingPlanDependency`` with the fix."""
    try:
        ob = importlib.import_module("ompl.base")
        og = importlib.import_module("ompl.geometric")
        ou = importlib.import_module("ompl.util")
    except ImportError as exc:
        raise MissingPlanDependency(PLAN_HINT) from exc
    return ob, og, ou


@dataclass(frozen=True)
class TransitPath:
    """A planned transit: dense whole-robot configurations ``(φ, x, y, J1..J5)`` from start to goal."""

    configs: NDArray[np.float64]  #: (M, 8)
    min_distance: float  #: smallest robot-obstacle distance along it [m]
    iterations: int  #: planner iterations used (0: the straight line was free)
    vertices: int  #: vertices after simplification


def _footprint_distance(ob: Obstacle, x: float, y: float) -> float:
    """Distance from the point (x, y) to the obstacle's footprint (plain floats: the fast pre-check)."""
    dx, dy = x - ob.center[0], y - ob.center[1]
    if ob.kind == "cylinder":
        return math.hypot(dx, dy) - ob.radius
    c, s = math.cos(ob.yaw), math.sin(ob.yaw)
    qx = abs(c * dx + s * dy) - ob.size[0] / 2
    qy = abs(-s * dx + c * dy) - ob.size[1] / 2
    return math.hypot(max(qx, 0.0), max(qy, 0.0)) + min(max(qx, qy), 0.0)


class _Checker:
    """Validity of whole-robot configurations for one transit (OMPL calls ``valid`` once per state).

    The arm posture depends only on the blend λ, so the arm's sample points in {b} (and the carried
    cube's centre) are tabulated on a grid of λ once; a state then costs one rigid motion of those
    points and one vectorised signed-distance evaluation.  Between grid values the points are
    interpolated (the dense check of the final path is exact).
    """

    GRID = 65

    def __init__(self, obstacles: tuple[Obstacle, ...], arm0: NDArray[np.float64], arm1: NDArray[np.float64],
                 threshold: float, cube_in_e: NDArray[np.float64] | None,
                 chassis_only: tuple[Obstacle, ...], chassis_threshold: float) -> None:
        self.obstacles = obstacles
        self.oset = ObstacleSet(obstacles)
        self.arm0, self.arm1 = arm0, arm1
        self.threshold = threshold
        self.cube_in_e = cube_in_e
        self.chassis_only = ObstacleSet(chassis_only)
        self.chassis_threshold = chassis_threshold
        self.calls = 0
        lam = np.linspace(0.0, 1.0, self.GRID)
        arms = arm0 + lam[:, None] * (arm1 - arm0)
        pts, sub, _ = arm_points_in_b(arms)
        if cube_in_e is not None:
            zero = np.zeros((self.GRID, 8))
            zero[:, 3:8] = arms
            T = end_effector_poses(zero)  # {e} in {b} shifted up by the chassis height
            centre = T[:, :3, :3] @ cube_in_e + T[:, :3, 3]
            centre[:, 2] -= CHASSIS_HEIGHT
            pts = np.concatenate((pts, centre[:, None, :]), axis=1)
            sub = np.concatenate((sub, np.full((self.GRID, 1), CARRIED_CUBE_RADIUS)), axis=1)
        self.pts, self.sub = pts, sub
        # how far from {b}'s origin any part reaches, per grid value: obstacles farther away cannot matter
        reach = (np.hypot(pts[..., 0], pts[..., 1]) + sub).max(axis=1)
        self.reach = np.maximum(reach, math.hypot(0.30, 0.20)) + threshold
        self._subsets: dict[tuple[int, ...], ObstacleSet] = {}
        self.self_free = min_clearance(arms) >= 0.0

    def config(self, x: float, y: float, phi: float, lam: float) -> NDArray[np.float64]:
        c = np.empty(8)
        c[0], c[1], c[2] = phi, x, y
        c[3:8] = self.arm0 + lam * (self.arm1 - self.arm0)
        return c

    def cube_centres(self, configs: NDArray[np.float64]) -> NDArray[np.float64] | None:
        if self.cube_in_e is None:
            return None
        T = end_effector_poses(configs)
        return T[:, :3, :3] @ self.cube_in_e + T[:, :3, 3]

    def valid(self, x: float, y: float, phi: float, lam: float) -> bool:
        self.calls += 1
        if len(self.chassis_only) and self.chassis_only.chassis_distance_1(phi, x, y) < self.chassis_threshold:
            return False
        u = min(max(lam, 0.0), 1.0) * (self.GRID - 1)
        i = min(int(u), self.GRID - 2)
        f = u - i
        if not (self.self_free[i] and self.self_free[i + 1]):
            return False
        if not len(self.oset):
            return True
        # obstacles out of the robot's reach cannot matter
        far = max(self.reach[i], self.reach[i + 1])
        near = tuple(j for j, ob in enumerate(self.obstacles) if _footprint_distance(ob, x, y) < far)
        if not near:
            return True
        oset = self._subsets.get(near)
        if oset is None:
            oset = self._subsets[near] = ObstacleSet([self.obstacles[j] for j in near])
        if oset.chassis_distance_1(phi, x, y) < self.threshold:
            return False
        q = np.array([[phi, x, y]])
        pts = self.pts[i] + f * (self.pts[i + 1] - self.pts[i])
        sub = self.sub[i] + f * (self.sub[i + 1] - self.sub[i])
        world = to_world(q, pts[None])[0]
        return bool((oset.point_sdf(world) - sub).min() >= self.threshold)

    def valid_many(self, states: NDArray[np.float64]) -> NDArray[np.bool_]:
        """``valid`` for many unweighted states (M, 4) = (x, y, φ, λ) at once."""
        x, y, phi = states[:, 0], states[:, 1], states[:, 2]
        u = np.clip(states[:, 3], 0.0, 1.0) * (self.GRID - 1)
        i = np.minimum(u.astype(int), self.GRID - 2)
        f = (u - i)[:, None]
        ok = self.self_free[i] & self.self_free[i + 1]
        q = np.stack((phi, x, y), axis=1)
        if len(self.chassis_only):
            ok &= self.chassis_only.chassis_distance(q) >= self.chassis_threshold
        if not len(self.oset):
            return ok
        ok &= self.oset.chassis_distance(q) >= self.threshold
        pts = self.pts[i] + f[:, :, None] * (self.pts[i + 1] - self.pts[i])
        sub = self.sub[i] + f * (self.sub[i + 1] - self.sub[i])
        d = self.oset.point_sdf(to_world(q, pts)) - sub
        return ok & (d.min(axis=1) >= self.threshold)

    def distances(self, configs: NDArray[np.float64]) -> NDArray[np.float64]:
        """Robot-obstacle distance of many configurations (inf without obstacles)."""
        if not self.obstacles:
            return np.full(len(configs), np.inf)
        return min_obstacle_distance(self.oset, configs, self.cube_centres(configs))


def _densify(states: NDArray[np.float64], step: float) -> NDArray[np.float64]:
    """Points every ≤ ``step`` along a polyline of weighted states (K, 4)."""
    out = [states[:1]]
    for a, b in zip(states[:-1], states[1:]):
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step))
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + t * (b - a))
    return np.concatenate(out)


def plan_path(
    start: npt.ArrayLike,
    goal: npt.ArrayLike,
    obstacles: tuple[Obstacle, ...] | list[Obstacle],
    *,
    clearance: float,
    seed: int,
    cube_in_e: npt.ArrayLike | None = None,
    chassis_only: tuple[Obstacle, ...] = (),
    name: str = "transit",
    iterations: int = DEFAULT_ITERATIONS,
) -> TransitPath:
    """A collision-free whole-robot path from ``start`` to ``goal`` (each ``(φ, x, y, J1..J5)``).

    The arm blends linearly from ``start``'s posture to ``goal``'s along the arm-progress coordinate
    the planner moves freely; ``cube_in_e`` is the carried cube's centre in {e} (None: nothing
    carried); ``chassis_only`` are obstacles only the chassis must keep off (by 1 cm).  Raises
    ``NoPathError`` naming ``name`` when no path is found within ``iterations`` of RRT-Connect, and
    ``MissingPlanDependency`` without OMPL.
    """
    q0, q1 = np.asarray(start, dtype=float)[:8], np.asarray(goal, dtype=float)[:8]
    obstacles = tuple(obstacles)
    cube = None if cube_in_e is None else np.asarray(cube_in_e, dtype=float)
    checker = _Checker(obstacles, q0[3:8].copy(), q1[3:8].copy(), clearance + PLANNING_MARGIN, cube,
                       tuple(chassis_only), 0.01)
    # An end that keeps the clearance but not the margin (a robot start 5.5 cm from an obstacle) is
    # fine: the transit then keeps what its ends keep (never less than the clearance).
    ends = float(checker.distances(np.stack((q0, q1))).min())
    if clearance <= ends < clearance + PLANNING_MARGIN:
        checker = _Checker(obstacles, q0[3:8].copy(), q1[3:8].copy(), max(clearance, ends - 1e-6), cube,
                           tuple(chassis_only), 0.01)
    w = np.array([1.0, 1.0, YAW_WEIGHT, BLEND_WEIGHT])

    def to_state(q: NDArray[np.float64], lam: float) -> NDArray[np.float64]:
        return np.array([q[1], q[2], q[0], lam]) * w

    s0, s1 = to_state(q0, 0.0), to_state(q1, 1.0)

    def finish(states: NDArray[np.float64], iterations: int) -> TransitPath | None:
        dense = _densify(states, DENSE_STEP) / w
        configs = np.empty((len(dense), 8))
        configs[:, 0], configs[:, 1], configs[:, 2] = dense[:, 2], dense[:, 0], dense[:, 1]
        lam = dense[:, 3:4]
        configs[:, 3:8] = checker.arm0 + lam * (checker.arm1 - checker.arm0)
        configs[0], configs[-1] = q0, q1
        d = checker.distances(configs)
        if d.min() < clearance or min_clearance(configs[:, 3:8]).min() < 0.0:
            return None
        return TransitPath(configs, float(d.min()), iterations, len(states))

    def free(*points: NDArray[np.float64]) -> bool:  # the polyline through the points (weighted states)
        return bool(checker.valid_many(_densify(np.stack(points), CHECK_RESOLUTION) / w).all())

    # A free straight line needs no planner (and no OMPL).
    if free(s0, s1):
        done = finish(np.stack((s0, s1)), 0)
        if done is not None:
            return done
    for label, q, lam in (("start", q0, 0.0), ("goal", q1, 1.0)):
        if not checker.valid(q[1], q[2], q[0], lam):
            raise NoPathError(f"segment {name}: the {label} configuration is closer than the clearance "
                              f"to an obstacle")
    states = _solve(s0, s1, w, checker, obstacles, seed, iterations)
    if states is None:
        raise NoPathError(f"segment {name}: no collision-free path found in {iterations} planner iterations")
    path = finish(_smooth(_shortcut(states[0], free), free), states[1])
    if path is None:
        raise NoPathError(f"segment {name}: the planned path does not keep the clearance when checked densely")
    return path


def _shortcut(states: NDArray[np.float64], free) -> NDArray[np.float64]:
    """Greedy shortcutting: from each kept vertex, jump to the farthest vertex in free line of sight."""
    keep, i = [0], 0
    while i < len(states) - 1:
        j = len(states) - 1
        while j > i + 1 and not free(states[i], states[j]):
            j -= 1
        keep.append(j)
        i = j
    return states[keep]


def _smooth(states: NDArray[np.float64], free, rounds: int = SMOOTHING_ROUNDS) -> NDArray[np.float64]:
    """Chaikin corner cutting: each corner is replaced by the points 1/4 and 3/4 along its edges when the
    cut keeps free (else the corner stays).  A fixed number of rounds: deterministic."""
    for _ in range(rounds):
        if len(states) < 3:
            return states
        out = [states[0]]
        for k in range(1, len(states) - 1):
            a, b, c = out[-1], states[k], states[k + 1]
            p, q = 0.75 * b + 0.25 * a, 0.75 * b + 0.25 * c
            if free(a, p, q, c):
                out += [p, q]
            else:
                out.append(b)
        out.append(states[-1])
        states = np.array(out)
    return states


def _solve(s0: NDArray[np.float64], s1: NDArray[np.float64], w: NDArray[np.float64], checker: _Checker,
           obstacles: tuple[Obstacle, ...], seed: int, iterations: int) -> tuple[NDArray[np.float64], int] | None:
    """Run RRT-Connect and the fixed simplification; every OMPL object is local to this call."""
    ob, og, ou = import_ompl()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed + 1)  # OMPL ignores a seed of 0
    lo = np.minimum(s0, s1).copy()
    hi = np.maximum(s0, s1).copy()
    for o in obstacles:
        ext = max(o.size) / 2 * math.sqrt(2) if o.kind == "box" else o.radius
        lo[:2] = np.minimum(lo[:2], np.array(o.center) - ext)
        hi[:2] = np.maximum(hi[:2], np.array(o.center) + ext)
    lo[:2] -= 1.5
    hi[:2] += 1.5
    lo[2] -= math.pi * w[2]
    hi[2] += math.pi * w[2]
    lo[3], hi[3] = 0.0, w[3]
    space = ob.RealVectorStateSpace(4)
    bounds = ob.RealVectorBounds(4)
    for i in range(4):
        bounds.setLow(i, float(lo[i]))
        bounds.setHigh(i, float(hi[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(lambda s: checker.valid(s[0] / w[0], s[1] / w[1], s[2] / w[2], s[3] / w[3]))
    si.setStateValidityCheckingResolution(CHECK_RESOLUTION / space.getMaximumExtent())
    si.setup()
    start, goal = space.allocState(), space.allocState()
    for i in range(4):
        start[i], goal[i] = float(s0[i]), float(s1[i])
    pdef = ob.ProblemDefinition(si)
    pdef.setStartAndGoalStates(start, goal)
    planner = og.RRTConnect(si)
    planner.setRange(0.5)
    planner.setProblemDefinition(pdef)
    planner.setup()
    count = [0]

    def out_of_iterations() -> bool:
        count[0] += 1
        return count[0] > iterations

    ptc = ob.plannerOrTerminationCondition(
        ob.PlannerTerminationCondition(out_of_iterations), ob.exactSolnPlannerTerminationCondition(pdef)
    )
    status = planner.solve(ptc)
    result = None
    if str(status) == "Exact solution":
        path = pdef.getSolutionPath()
        states = np.array([[path.getState(i)[j] for j in range(4)] for i in range(path.getStateCount())])
        result = (states, count[0])
        del path
    del ptc, planner, pdef, start, goal, si, space, bounds
    return result


# --- time parametrisation --------------------------------------------------------------------------


def _wheel_rates(configs: NDArray[np.float64]) -> NDArray[np.float64]:
    """Wheel angle changes (M-1, 4) that move the chassis between consecutive configurations
    (the inverse of F on the body-frame displacement, to first order)."""
    d = np.diff(configs[:, :3], axis=0)
    phi = 0.5 * (configs[:-1, 0] + configs[1:, 0])
    c, s = np.cos(phi), np.sin(phi)
    body = np.stack((d[:, 0], c * d[:, 1] + s * d[:, 2], -s * d[:, 1] + c * d[:, 2]), axis=1)
    return body @ F_PINV.T


def path_costs(
    configs: NDArray[np.float64], poses: NDArray[np.float64], *, max_linear_speed: float,
    max_angular_speed: float, max_wheel_speed: float, max_joint_speed: float,
) -> NDArray[np.float64]:
    """The least time [s] each interval of a dense path needs at the speed limits (M-1,): the largest of
    {e}'s distance / ``max_linear_speed``, its rotation / ``max_angular_speed``, and the wheel and
    joint angle changes / ``SPEED_SHARE`` of their limits."""
    dp = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    rel = np.einsum("nji,njk->nik", poses[:-1, :3, :3], poses[1:, :3, :3])
    dtheta = rotation_angles(rel)  # atan2 of the skew part and the trace: accurate at every angle
    wheels = np.abs(_wheel_rates(configs)).max(axis=1)
    joints = np.abs(np.diff(configs[:, 3:8], axis=0)).max(axis=1)
    return np.maximum.reduce([
        dp / max_linear_speed, dtheta / max_angular_speed,
        wheels / (SPEED_SHARE * max_wheel_speed), joints / (SPEED_SHARE * max_joint_speed),
    ])


def time_parametrise(configs: NDArray[np.float64], costs: NDArray[np.float64], n: int,
                     time_scaling: int) -> NDArray[np.float64]:
    """Configurations at n reference steps after the start (n, 8).

    The path parameter is the cumulative cost (``path_costs``), so under a time scaling s(τ) every
    interval is crossed at the same fraction of its limits, and a duration of ``peak · Σ costs``
    (peak = max ṡ: quintic 1.875, cubic 1.5) reaches the limits exactly at the fastest instant.
    Linear between the dense samples.
    """
    cum = np.concatenate(([0.0], np.cumsum(costs)))
    if cum[-1] <= 0.0:
        return np.repeat(configs[-1:], n, axis=0)
    s = _time_scaling(np.arange(1, n + 1) / n, time_scaling) * cum[-1]
    out = np.stack([np.interp(s, cum, configs[:, j]) for j in range(configs.shape[1])], axis=1)
    out[-1] = configs[-1]
    return out
