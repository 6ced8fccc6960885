"""Obstacles on the floor and their distances to the robot, for many configurations at once.

An obstacle is a vertical prism standing on the floor: a box (centre, length × width, yaw, height)
or a cylinder (centre, radius, height).  The robot is the model of ``collision.py`` placed in the
world by its chassis pose, plus what it carries:

* the chassis: the box x ∈ [-0.30, 0.30], y ∈ [-0.20, 0.20] of {b}, from the floor up to 0.12 m.
  The wheels (axles at ±0.235, ±0.15, radius 0.0475, 5 cm wide) lie inside it, so it is the
  "chassis box with its wheels".  Both the chassis and every obstacle stand on the floor, so their
  distance is the distance of their footprints (a rectangle against a rectangle or a disc);
* the arm: the capsules of ``collision.arm_segments`` (links 2, 3, 4, the fingers) with their radii.
  The base column lies inside the chassis footprint and is therefore never nearer than the chassis;
* the carried cube: the sphere around its 5 cm cube (radius 4.33 cm), centred where the cube rides
  in {e}.

Distances are signed (negative: overlap, by the depth of the overlap).  A capsule's distance is
evaluated at ``OBSTACLE_SAMPLES`` points along its axis; a distance is 1-Lipschitz along the axis,
so the true minimum is at least the sampled one minus half the spacing, and that is what is
returned (conservative, as ``collision.clearances``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ..collision import CHASSIS_BOX, RADII, arm_segments
from ..errors import TaskError
from ..youbot import CHASSIS_HEIGHT, CUBE_SIZE

__all__ = [
    "Obstacle",
    "ObstacleInputError",
    "ObstacleSet",
    "arm_points_in_b",
    "to_world",
    "parse_obstacles",
    "parse_planner",
    "robot_obstacle_distances",
    "min_obstacle_distance",
    "cube_obstacle_distance",
    "check_obstacle_task",
    "obstacle_distance_2d",
    "PART_NAMES",
    "DEFAULT_CLEARANCE",
    "DEFAULT_ITERATIONS",
    "PLANNER_KEYS",
    "CARRIED_CUBE_RADIUS",
]

#: [m] default smallest distance kept between the robot (and the carried cube) and every obstacle
DEFAULT_CLEARANCE = 0.05
#: Points along each arm capsule: 16 keep the sampling error below 6 mm for the longest (17 cm) one.
OBSTACLE_SAMPLES = 16
#: [m] the carried cube as a sphere: half the cube's space diagonal contains it whatever its pose
CARRIED_CUBE_RADIUS = CUBE_SIZE * math.sqrt(3.0) / 2.0
#: Half extents of the chassis footprint in {b} and its centre offset (the box is centred on {b}).
_CHASSIS_HALF = 0.5 * (CHASSIS_BOX[1][:2] - CHASSIS_BOX[0][:2])
_CHASSIS_CENTRE = 0.5 * (CHASSIS_BOX[1][:2] + CHASSIS_BOX[0][:2])
PART_NAMES = ("chassis", "link2", "link3", "link4", "fingers", "cube")
#: Largest size of an obstacle [m] (a "reasonable" floor: anything larger is a typo).
MAX_OBSTACLE_SIZE = 20.0
MAX_OBSTACLE_COORD = 25.0
#: Point-obstacle distances evaluated at once [floats]: configurations are taken in chunks so that
#: lines × points × obstacles never allocates more than a few such arrays of 8 MiB.
DISTANCE_CHUNK = 1 << 20


class ObstacleInputError(TaskError):
    """A malformed obstacle or planner entry, or an obstacle where the cube or the robot must be free:
    a ``TaskError`` (exit 2) whose ``field`` names it."""


@dataclass(frozen=True)
class Obstacle:
    """A box or a cylinder standing on the floor.  Lengths in metres, yaw in radians."""

    kind: str  #: "box" or "cylinder"
    center: tuple[float, float]  #: (x, y) of its axis
    height: float  #: top above the floor
    size: tuple[float, float] = (0.0, 0.0)  #: box: length along its x, width along its y
    yaw: float = 0.0  #: box: rotation of its x axis from x_s
    radius: float = 0.0  #: cylinder

    def to_dict(self) -> dict[str, Any]:
        """The task-file table of this obstacle."""
        if self.kind == "box":
            return {"center": list(self.center), "size": list(self.size), "yaw": self.yaw, "height": self.height}
        return {"center": list(self.center), "radius": self.radius, "height": self.height}

    def footprint(self, samples: int = 48) -> NDArray[np.float64]:
        """Outline of the footprint, (K, 2) [m] (for drawings)."""
        cx, cy = self.center
        if self.kind == "cylinder":
            a = np.linspace(0.0, 2.0 * math.pi, samples)
            return np.stack((cx + self.radius * np.cos(a), cy + self.radius * np.sin(a)), axis=1)
        hx, hy = self.size[0] / 2, self.size[1] / 2
        local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy], [hx, hy]])
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return local @ np.array([[c, s], [-s, c]]) + (cx, cy)


# --- parsing -----------------------------------------------------------------------------------


def _num(v: Any, name: str, *, lo: float | None = None, hi: float | None = None, positive: bool = False) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ObstacleInputError(name, f"must be a number, not {v!r}")
    x = float(v)
    if not math.isfinite(x):
        raise ObstacleInputError(name, "must be finite (no nan or inf)")
    if positive and x <= 0.0:
        raise ObstacleInputError(name, f"must be > 0 m, got {x:g}")
    if lo is not None and x < lo:
        raise ObstacleInputError(name, f"must be >= {lo:g}, got {x:g}")
    if hi is not None and x > hi:
        raise ObstacleInputError(name, f"must be <= {hi:g}, got {x:g}")
    return x


def _pair(v: Any, name: str, **bounds: Any) -> tuple[float, float]:
    if not isinstance(v, list) or len(v) != 2:
        raise ObstacleInputError(name, "must be a list of 2 numbers")
    a, b = (_num(x, f"{name}[{i}]", **bounds) for i, x in enumerate(v))
    return (a, b)


def parse_obstacles(raw: Any) -> tuple[Obstacle, ...]:
    """The ``[[obstacles]]`` array of tables of a task file, validated.

    Each table has ``center = [x, y]`` and ``height`` and either ``size = [length, width]`` (with an
    optional ``yaw``, a box) or ``radius`` (a cylinder).  Errors name the field:
    ``obstacles[1].size[0]: must be > 0 m, got -0.1``.

    Examples
    --------
    >>> parse_obstacles([{"center": [1, 0.6], "radius": 0.15, "height": 0.4}])
    (Obstacle(kind='cylinder', center=(1.0, 0.6), height=0.4, size=(0.0, 0.0), yaw=0.0, radius=0.15),)
    """
    if raw is None:
        return ()
    if not isinstance(raw, list) or not all(isinstance(t, dict) for t in raw):
        raise ObstacleInputError("obstacles", "must be an array of tables: write [[obstacles]] above each one")
    out = []
    for i, table in enumerate(raw):
        name = f"obstacles[{i}]"
        known = {"center", "size", "yaw", "height", "radius"}
        for key in table:
            if key not in known:
                raise ObstacleInputError(f"{name}.{key}", f"unknown key (known: {', '.join(sorted(known))})")
        for key in ("center", "height"):
            if key not in table:
                raise ObstacleInputError(f"{name}.{key}", "is required")
        has_size, has_radius = "size" in table, "radius" in table
        if has_size == has_radius:
            raise ObstacleInputError(name, "needs either size = [length, width] (a box) or radius (a cylinder)")
        center = _pair(table["center"], f"{name}.center", lo=-MAX_OBSTACLE_COORD, hi=MAX_OBSTACLE_COORD)
        height = _num(table["height"], f"{name}.height", positive=True, hi=MAX_OBSTACLE_SIZE)
        if has_size:
            size = _pair(table["size"], f"{name}.size", positive=True, hi=MAX_OBSTACLE_SIZE)
            yaw = _num(table.get("yaw", 0.0), f"{name}.yaw", lo=-1000.0, hi=1000.0)
            out.append(Obstacle("box", center, height, size=size, yaw=yaw))
        else:
            if "yaw" in table:
                raise ObstacleInputError(f"{name}.yaw", "a cylinder has no yaw (only boxes do)")
            radius = _num(table["radius"], f"{name}.radius", positive=True, hi=MAX_OBSTACLE_SIZE)
            out.append(Obstacle("cylinder", center, height, radius=radius))
    return tuple(out)


#: Default planner iterations: RRT-Connect solves the tasks here in tens to hundreds; a budget that
#: runs out says "no path" after a few seconds instead of minutes.
DEFAULT_ITERATIONS = 3000


def parse_planner(raw: Any) -> tuple[float, int, int]:
    """The ``[planner]`` table: ``(clearance [m], seed, iterations)``; unknown keys are errors."""
    raw = {} if raw is None else raw
    if not isinstance(raw, dict):
        raise ObstacleInputError("planner", "must be a table: write [planner] above its keys")
    for key in raw:
        if key not in PLANNER_KEYS:
            raise ObstacleInputError(f"planner.{key}", f"unknown key (known in [planner]: {', '.join(PLANNER_KEYS)})")
    clearance = _num(raw.get("clearance", DEFAULT_CLEARANCE), "planner.clearance", lo=0.0, hi=1.0)
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**31 - 1:
        raise ObstacleInputError("planner.seed", f"must be an integer from 0 to {2**31 - 2}")
    iterations = raw.get("iterations", DEFAULT_ITERATIONS)
    if isinstance(iterations, bool) or not isinstance(iterations, int) or not 1 <= iterations <= 1_000_000:
        raise ObstacleInputError("planner.iterations", "must be an integer from 1 to 1000000")
    return clearance, int(seed), int(iterations)


#: The keys of ``[planner]`` with their defaults.
PLANNER_KEYS = {"clearance": DEFAULT_CLEARANCE, "seed": 0, "iterations": DEFAULT_ITERATIONS}


# --- signed distances ----------------------------------------------------------------------------


def _rect_sdf(px: NDArray[np.float64], py: NDArray[np.float64], half: tuple[float, float]) -> NDArray[np.float64]:
    qx, qy = np.abs(px) - half[0], np.abs(py) - half[1]
    return np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0)) + np.minimum(np.maximum(qx, qy), 0.0)


def obstacle_distance_2d(
    ob: Obstacle, x: npt.ArrayLike, y: npt.ArrayLike, phi: npt.ArrayLike, half: tuple[float, float]
) -> NDArray[np.float64]:
    """Signed distance between the footprint of ``ob`` and rectangles (half extents ``half``) centred at
    (x, y) with yaw φ, each shape (N,).  Exact when apart; minus the smallest overlap depth along the
    four separating axes when they overlap.
    """
    x, y, phi = (np.asarray(v, dtype=float) for v in (x, y, phi))
    c, s = np.cos(phi), np.sin(phi)
    dx, dy = ob.center[0] - x, ob.center[1] - y
    # the obstacle's centre in the rectangle's frame
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    if ob.kind == "cylinder":
        return _rect_sdf(lx, ly, half) - ob.radius
    hx, hy = ob.size[0] / 2, ob.size[1] / 2
    rel = ob.yaw - phi  # the obstacle's axes in the rectangle's frame
    rc, rs = np.cos(rel), np.sin(rel)
    # separating axes: the rectangle's x, y and the obstacle's x', y'
    gaps = [
        np.abs(lx) - half[0] - (hx * np.abs(rc) + hy * np.abs(rs)),
        np.abs(ly) - half[1] - (hx * np.abs(rs) + hy * np.abs(rc)),
        np.abs(rc * lx + rs * ly) - hx - (half[0] * np.abs(rc) + half[1] * np.abs(rs)),
        np.abs(-rs * lx + rc * ly) - hy - (half[0] * np.abs(rs) + half[1] * np.abs(rc)),
    ]
    sat = np.max(np.stack(gaps), axis=0)
    # apart: the nearest points include a corner of one of them
    best = np.full_like(lx, np.inf)
    for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        # corner of the obstacle in the rectangle's frame
        ox = lx + sx * hx * rc - sy * hy * rs
        oy = ly + sx * hx * rs + sy * hy * rc
        best = np.minimum(best, _rect_sdf(ox, oy, half))
        # corner of the rectangle in the obstacle's frame
        ax, ay = sx * half[0] - lx, sy * half[1] - ly
        best = np.minimum(best, _rect_sdf(rc * ax + rs * ay, -rs * ax + rc * ay, (hx, hy)))
    return np.where(sat > 0.0, np.maximum(best, sat), sat)


def _rect_sdf1(px: float, py: float, hx: float, hy: float) -> float:
    qx, qy = abs(px) - hx, abs(py) - hy
    return math.hypot(max(qx, 0.0), max(qy, 0.0)) + min(max(qx, qy), 0.0)


def chassis_distance_1(ob: Obstacle, x: float, y: float, phi: float, half: tuple[float, float]) -> float:
    """``obstacle_distance_2d`` for one rectangle, on plain floats (the planner's per-state check)."""
    c, s = math.cos(phi), math.sin(phi)
    dx, dy = ob.center[0] - x, ob.center[1] - y
    lx, ly = c * dx + s * dy, -s * dx + c * dy
    if ob.kind == "cylinder":
        return _rect_sdf1(lx, ly, half[0], half[1]) - ob.radius
    hx, hy = ob.size[0] / 2, ob.size[1] / 2
    rel = ob.yaw - phi
    rc, rs = math.cos(rel), math.sin(rel)
    arc, ars = abs(rc), abs(rs)
    sat = max(
        abs(lx) - half[0] - (hx * arc + hy * ars),
        abs(ly) - half[1] - (hx * ars + hy * arc),
        abs(rc * lx + rs * ly) - hx - (half[0] * arc + half[1] * ars),
        abs(-rs * lx + rc * ly) - hy - (half[0] * ars + half[1] * arc),
    )
    if sat <= 0.0:
        return sat
    best = math.inf
    for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        best = min(best, _rect_sdf1(lx + sx * hx * rc - sy * hy * rs, ly + sx * hx * rs + sy * hy * rc,
                                    half[0], half[1]))
        ax, ay = sx * half[0] - lx, sy * half[1] - ly
        best = min(best, _rect_sdf1(rc * ax + rs * ay, -rs * ax + rc * ay, hx, hy))
    return max(best, sat)


class ObstacleSet:
    """The obstacles as arrays, for signed distances to many points at once."""

    def __init__(self, obstacles: tuple[Obstacle, ...] | list[Obstacle]) -> None:
        self.obstacles = tuple(obstacles)
        boxes = [o for o in self.obstacles if o.kind == "box"]
        cyls = [o for o in self.obstacles if o.kind == "cylinder"]
        self.box_c = np.array([o.center for o in boxes], dtype=float).reshape(-1, 2)
        self.box_half = np.array([(o.size[0] / 2, o.size[1] / 2) for o in boxes], dtype=float).reshape(-1, 2)
        self.box_cos = np.cos([o.yaw for o in boxes])
        self.box_sin = np.sin([o.yaw for o in boxes])
        self.box_h = np.array([o.height for o in boxes], dtype=float)
        self.cyl_c = np.array([o.center for o in cyls], dtype=float).reshape(-1, 2)
        self.cyl_r = np.array([o.radius for o in cyls], dtype=float)
        self.cyl_h = np.array([o.height for o in cyls], dtype=float)

    def __len__(self) -> int:
        return len(self.obstacles)

    def point_sdf(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Smallest signed distance from each point p (..., 3) to any obstacle (inf: none)."""
        best = np.full(p.shape[:-1], np.inf)
        x, y, z = p[..., 0][..., None], p[..., 1][..., None], p[..., 2][..., None]
        if len(self.box_h):
            dx, dy = x - self.box_c[:, 0], y - self.box_c[:, 1]
            qx = np.abs(self.box_cos * dx + self.box_sin * dy) - self.box_half[:, 0]
            qy = np.abs(-self.box_sin * dx + self.box_cos * dy) - self.box_half[:, 1]
            qz = np.abs(z - self.box_h / 2) - self.box_h / 2
            out = np.sqrt(np.maximum(qx, 0.0) ** 2 + np.maximum(qy, 0.0) ** 2 + np.maximum(qz, 0.0) ** 2)
            d = out + np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)
            best = np.minimum(best, d.min(axis=-1))
        if len(self.cyl_h):
            qr = np.hypot(x - self.cyl_c[:, 0], y - self.cyl_c[:, 1]) - self.cyl_r
            qz = np.abs(z - self.cyl_h / 2) - self.cyl_h / 2
            d = np.hypot(np.maximum(qr, 0.0), np.maximum(qz, 0.0)) + np.minimum(np.maximum(qr, qz), 0.0)
            best = np.minimum(best, d.min(axis=-1))
        return best

    def chassis_distance(self, configs: NDArray[np.float64]) -> NDArray[np.float64]:
        """Smallest signed distance from the chassis footprint of each configuration (N, ≥3) to any obstacle."""
        phi = configs[:, 0]
        c, s = np.cos(phi), np.sin(phi)
        cx = configs[:, 1] + c * _CHASSIS_CENTRE[0] - s * _CHASSIS_CENTRE[1]
        cy = configs[:, 2] + s * _CHASSIS_CENTRE[0] + c * _CHASSIS_CENTRE[1]
        half = (float(_CHASSIS_HALF[0]), float(_CHASSIS_HALF[1]))
        best = np.full(len(configs), np.inf)
        for ob in self.obstacles:
            best = np.minimum(best, obstacle_distance_2d(ob, cx, cy, phi, half))
        return best

    def chassis_distance_1(self, phi: float, x: float, y: float) -> float:
        """``chassis_distance`` of one configuration, on plain floats."""
        c, s = math.cos(phi), math.sin(phi)
        cx = x + c * _CHASSIS_CENTRE[0] - s * _CHASSIS_CENTRE[1]
        cy = y + s * _CHASSIS_CENTRE[0] + c * _CHASSIS_CENTRE[1]
        half = (float(_CHASSIS_HALF[0]), float(_CHASSIS_HALF[1]))
        return min((chassis_distance_1(ob, cx, cy, phi, half) for ob in self.obstacles), default=math.inf)


def arm_points_in_b(theta: npt.ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], list[str]]:
    """Sample points along the arm capsules in {b}, (N, P, 3), with what to subtract from each point's
    distance (radius plus half the sample spacing), (N, P), and each point's part name (P)."""
    seg = arm_segments(theta)
    t = np.linspace(0.0, 1.0, OBSTACLE_SAMPLES)
    pts, sub, names = [], [], []
    for name, (a, b) in seg.items():
        pts.append(a[:, None, :] + t[None, :, None] * (b - a)[:, None, :])
        gap = 0.5 * np.linalg.norm(b - a, axis=1) / (OBSTACLE_SAMPLES - 1)
        sub.append(np.repeat((RADII[name] + gap)[:, None], OBSTACLE_SAMPLES, axis=1))
        names += [name] * OBSTACLE_SAMPLES
    return np.concatenate(pts, axis=1), np.concatenate(sub, axis=1), names


def to_world(configs: NDArray[np.float64], pts_b: NDArray[np.float64]) -> NDArray[np.float64]:
    """Points given in {b} (N, P, 3) into the world frame, by each configuration's chassis pose."""
    phi, x, y = configs[:, 0:1], configs[:, 1:2], configs[:, 2:3]
    c, s = np.cos(phi), np.sin(phi)
    out = np.empty_like(pts_b)
    out[..., 0] = x + c * pts_b[..., 0] - s * pts_b[..., 1]
    out[..., 1] = y + s * pts_b[..., 0] + c * pts_b[..., 1]
    out[..., 2] = pts_b[..., 2] + CHASSIS_HEIGHT
    return out


def robot_obstacle_distances(
    obstacles: tuple[Obstacle, ...] | list[Obstacle] | ObstacleSet,
    configs: npt.ArrayLike,
    cube_centres: npt.ArrayLike | None = None,
) -> dict[str, NDArray[np.float64]]:
    """Signed distance [m] from the nearest obstacle to each robot part, per configuration.

    Parameters
    ----------
    obstacles : sequence of Obstacle (or an ObstacleSet)
    configs : array-like, shape (N, ≥8)
        ``(φ, x, y, J1..J5, ...)`` per configuration (CSV rows work).
    cube_centres : array-like, shape (N, 3), optional
        Centre of the carried cube per configuration; rows of NaN where nothing is carried.

    Returns
    -------
    dict
        ``PART_NAMES`` -> (N,) (``inf`` where a part is absent or there are no obstacles).  The arm
        parts are conservative by their sampling error.

    Examples
    --------
    The chassis front at x = 0.3, the cylinder's side at x = 0.9:

    >>> cylinder = Obstacle("cylinder", (1.0, 0.0), 0.4, radius=0.1)
    >>> robot_obstacle_distances([cylinder], [[0, 0, 0, 0, 0, -0.5, -1.5, 0]])["chassis"]
    array([0.6])
    """
    C = np.atleast_2d(np.asarray(configs, dtype=float))
    n = len(C)
    out = {name: np.full(n, np.inf) for name in PART_NAMES}
    oset = obstacles if isinstance(obstacles, ObstacleSet) else ObstacleSet(obstacles)
    if not len(oset) or n == 0:
        return out
    out["chassis"] = oset.chassis_distance(C)
    rows = max(1, DISTANCE_CHUNK // (4 * OBSTACLE_SAMPLES * len(oset)))  # bounded memory whatever n
    for a in range(0, n, rows):
        pts_b, sub, names = arm_points_in_b(C[a : a + rows, 3:8])
        d = oset.point_sdf(to_world(C[a : a + rows], pts_b)) - sub
        for k, name in enumerate(("link2", "link3", "link4", "fingers")):
            out[name][a : a + rows] = d[:, k * OBSTACLE_SAMPLES : (k + 1) * OBSTACLE_SAMPLES].min(axis=1)
    if cube_centres is not None:
        cubes = np.asarray(cube_centres, dtype=float).reshape(n, 3)
        centres = np.nan_to_num(cubes, nan=0.0)
        step = max(1, DISTANCE_CHUNK // max(1, len(oset)))
        dc = np.concatenate([oset.point_sdf(centres[a : a + step]) for a in range(0, n, step)]) - CARRIED_CUBE_RADIUS
        out["cube"] = np.where(np.isnan(cubes[:, 0]), np.inf, dc)
    return out


def min_obstacle_distance(
    obstacles: tuple[Obstacle, ...] | list[Obstacle] | ObstacleSet,
    configs: npt.ArrayLike,
    cube_centres: npt.ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Smallest signed distance [m] from any obstacle to any robot part, per configuration (N,)."""
    d = robot_obstacle_distances(obstacles, configs, cube_centres)
    return np.min(np.stack(list(d.values())), axis=0)


def cube_obstacle_distance(ob: Obstacle, xytheta: npt.ArrayLike) -> float:
    """Signed distance [m] between ``ob`` and a cube resting on the floor at (x, y, θ)."""
    x, y, theta = (float(v) for v in xytheta)
    half = (CUBE_SIZE / 2, CUBE_SIZE / 2)
    return float(obstacle_distance_2d(ob, np.array([x]), np.array([y]), np.array([theta]), half)[0])


def check_obstacle_task(
    obstacles: tuple[Obstacle, ...], clearance: float, cube_initial: npt.ArrayLike, cube_goal: npt.ArrayLike,
    robot_initial: npt.ArrayLike,
) -> None:
    """Refuse, with the field to fix, a task whose cube start or goal lies inside an obstacle's
    clearance or whose robot starts in collision with (or closer than the clearance to) an obstacle."""
    for field_name, pose in (("cube.initial", cube_initial), ("cube.goal", cube_goal)):
        for i, ob in enumerate(obstacles):
            d = cube_obstacle_distance(ob, pose)
            if d < clearance:
                where = f"inside obstacles[{i}]" if d < 0 else f"{1000 * d:.0f} mm from obstacles[{i}]"
                raise ObstacleInputError(field_name, f"the cube is {where}: it must keep planner.clearance "
                                         f"({1000 * clearance:.0f} mm) from every obstacle")
    q = np.asarray(robot_initial, dtype=float)[None, :8]
    for i, ob in enumerate(obstacles):
        parts = robot_obstacle_distances([ob], q)
        part = min(parts, key=lambda k: parts[k][0])
        d = float(parts[part][0])
        if d < 0.0:
            raise ObstacleInputError("robot.initial", f"the robot starts in collision with obstacles[{i}] "
                                     f"(its {part} overlaps it by {-1000 * d:.0f} mm)")
        if d < clearance:
            raise ObstacleInputError("robot.initial", f"the robot starts {1000 * d:.0f} mm from obstacles[{i}] "
                                     f"(its {part}), closer than planner.clearance ({1000 * clearance:.0f} mm)")
