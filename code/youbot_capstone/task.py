"""The task file: its schema with defaults (the capstone's default task), its parsing, its writer.

Every key is optional.  Every error a user can make raises ``TaskError`` whose message starts with
the dotted name of the field (``controller.Kp: must be >= 0``); the CLI prints it as one line and
exits 2.  See docs/task-file.md for the full key list; ``TASK_KEYS`` below is the authority.

This module checks each key on its own (type, length, range); whether the task as a whole can be
done — and at what cost — is ``feasibility.check_feasible``, which ``parse_task`` calls last.
Reading the file goes through ``errors.read_user_file`` (regular files of at most
``MAX_TASK_BYTES``), and every exception of decoding it becomes a ``TaskError``.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .errors import TaskError, read_user_file, safe_text, user_input_errors
from .feasibility import MAX_LINES, MAX_OBSTACLES, check_feasible, check_planner_work
from .feedback_control import SV_TOLERANCE
from .inverse_kinematics import IKError, configuration_for_pose
from .obstacles.geometry import (
    PLANNER_KEYS,
    Obstacle,
    parse_obstacles,
    parse_planner,
)
from .trajectory_generator import MAX_ANGULAR_SPEED, MAX_LINEAR_SPEED
from .youbot import (
    DEFAULT_JOINT_LIMITS,
    GRIPPER_LINES,
    MAX_JOINT_SPEED,
    MAX_WHEEL_SPEED,
    JointLimits,
)

__all__ = ["Task", "TaskError", "load_task", "parse_task", "default_task", "task_path", "dumps_toml",
           "TASK_KEYS", "MAX_LINES", "MAX_TASK_BYTES"]

TASK_FILE = "task.toml"

#: The course's initial reference configuration of {e}.
COURSE_TSE_INITIAL = [[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.5], [0.0, 0.0, 0.0, 1.0]]

#: ``robot.initial`` may be this string: start with {e} exactly at Tse_initial (solved by IK).
ON_REFERENCE = "on_reference"
#: ``[controller] jacobian_at``: the midpoint of each step (default) or its start (the course's)
JACOBIAN_AT = ("midpoint", "start")

#: Default actual start: {e} 0.46 m and 45° from COURSE_TSE_INITIAL, every joint inside its limits.
DEFAULT_ROBOT_INITIAL = [0.5, -0.2, 0.1, 0.0, -0.3, -0.6, -1.3, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0]

#: Ranges of the numbers a task may hold: beyond them the task is not "reasonable" and the run would
#: overflow, take hours or give nonsense (cube 20 m away: ~10,000 CSV lines already).
MAX_DISTANCE = 20.0  # [m] |x|, |y| of the cube, the robot and Tse_initial
MAX_ANGLE = 1000.0  # [rad] |θ| of the cube, |φ| and |J| of the robot
MAX_WHEEL_ANGLE = 1e6  # [rad] wheel angles accumulate, but 1e6 rad keeps 1e-8 rad of float precision
MAX_GAIN_STEP = 0.5  # largest eigenvalue of Kp (and of Ki) times the control step Δt = 0.01/k
MAX_GAIN_ENTRY = 1e6  # |entry| of a gain matrix: beyond it the eigenvalues overflow, long before MAX_GAIN_STEP
MAX_TASK_BYTES = 1 << 20  # a task file is a few hundred bytes; 1 MiB is more than any hand writes

#: Every key the task file may contain, with its default.  Sections are TOML tables.
TASK_KEYS: dict[str, dict[str, Any]] = {
    "": {"description": ""},
    "cube": {"initial": [1.0, 0.0, 0.0], "goal": [0.0, -1.0, -math.pi / 2]},
    "robot": {"initial": DEFAULT_ROBOT_INITIAL, "chassis": "free"},
    "trajectory": {
        "Tse_initial": COURSE_TSE_INITIAL,
        "k": 1,
        "max_linear_speed": MAX_LINEAR_SPEED,
        "max_angular_speed": MAX_ANGULAR_SPEED,
        "method": "cartesian",
        "time_scaling": 5,
        "gripper_lines": GRIPPER_LINES,
        "standoff_height": 0.10,
        "grasp_pitch": math.radians(165.0),
        "grasp_height": 0.0,
        "symmetric_grasps": True,
        "settle": "auto",
    },
    "controller": {
        "Kp": 1.5,
        "Ki": 0.0,
        "feedforward": True,
        "sv_tolerance": SV_TOLERANCE,
        "wheel_weight": 1.0,
        "joint_weight": 100.0,
        "posture_gain": 3.0,
        "base_still": False,
        "singularity_gain": 0.0,
        "jacobian_at": "midpoint",
    },
    "limits": {
        "joint_limits": True,
        **{
            f"J{j + 1}": [float(DEFAULT_JOINT_LIMITS.lower[j]), float(DEFAULT_JOINT_LIMITS.upper[j])]
            for j in range(5)
        },
        "max_wheel_speed": MAX_WHEEL_SPEED,
        "max_joint_speed": MAX_JOINT_SPEED,
    },
    "planner": dict(PLANNER_KEYS),  # clearance, seed, iterations: planning around [[obstacles]]
}
#: Arrays of tables (``[[name]]``): each entry is validated by its own parser.
TASK_ARRAYS = ("obstacles",)


_TRAJECTORY, _CONTROLLER, _LIMITS = TASK_KEYS["trajectory"], TASK_KEYS["controller"], TASK_KEYS["limits"]


@dataclass(frozen=True)
class Task:
    """A validated task: everything ``simulate`` needs.  Build it with ``load_task``/``parse_task``.

    Each field's default is ``TASK_KEYS``'s (the task file's), so the two cannot disagree.
    """

    cube_initial: NDArray[np.float64]  #: (x, y, θ) [m, m, rad]
    cube_goal: NDArray[np.float64]  #: (x, y, θ)
    robot_initial: NDArray[np.float64]  #: 13-vector (φ, x, y, J1..J5, W1..W4, gripper)
    Tse_initial: NDArray[np.float64]  #: (4, 4) first reference pose
    k: int = _TRAJECTORY["k"]
    max_linear_speed: float = _TRAJECTORY["max_linear_speed"]
    max_angular_speed: float = _TRAJECTORY["max_angular_speed"]
    method: str = _TRAJECTORY["method"]
    time_scaling: int = _TRAJECTORY["time_scaling"]
    gripper_lines: int = _TRAJECTORY["gripper_lines"]
    standoff_height: float = _TRAJECTORY["standoff_height"]
    grasp_pitch: float = _TRAJECTORY["grasp_pitch"]
    grasp_height: float = _TRAJECTORY["grasp_height"]
    symmetric_grasps: bool = _TRAJECTORY["symmetric_grasps"]
    settle: float | None = None  #: None = automatic; else minimum segment-1 duration [s]
    Kp: NDArray[np.float64] = field(default_factory=lambda: _CONTROLLER["Kp"] * np.eye(6))
    Ki: NDArray[np.float64] = field(default_factory=lambda: _CONTROLLER["Ki"] * np.eye(6))
    feedforward: bool = _CONTROLLER["feedforward"]  #: False drops the [Ad_{X⁻¹X_d}] V_d term (P-only / PI-only control)
    sv_tolerance: float = _CONTROLLER["sv_tolerance"]
    wheel_weight: float = _CONTROLLER["wheel_weight"]
    joint_weight: float = _CONTROLLER["joint_weight"]
    posture_gain: float = _CONTROLLER["posture_gain"]
    base_still: bool = _CONTROLLER["base_still"]
    #: 1/s, null-space push away from the straight elbow (0: off)
    singularity_gain: float = _CONTROLLER["singularity_gain"]
    #: where each step evaluates J_e: "midpoint" (θ + ½ θ̇_prev Δt: second order in Δt) or "start"
    #: (J_e(θ) of the step's start: the course's first-order Euler step)
    jacobian_at: str = _CONTROLLER["jacobian_at"]
    joint_limits: JointLimits | None = DEFAULT_JOINT_LIMITS
    max_wheel_speed: float = _LIMITS["max_wheel_speed"]
    max_joint_speed: float = _LIMITS["max_joint_speed"]
    obstacles: tuple[Obstacle, ...] = ()  #: boxes and cylinders on the floor (``[[obstacles]]``)
    clearance: float = PLANNER_KEYS["clearance"]  #: [m] kept between every obstacle and the robot and carried cube
    planner_seed: int = PLANNER_KEYS["seed"]  #: OMPL's random seed (``[planner] seed``): the same task, the same CSV
    planner_iterations: int = PLANNER_KEYS["iterations"]  #: RRT-Connect iterations before "no path"
    description: str = TASK_KEYS[""]["description"]
    source: str = "<defaults>"  #: where the task came from (a path, or "<defaults>")
    text: str = ""  #: the task file's text, for the log
    #: (x, y) [m] a throw task's target (``[throw] target``): the cube is thrown there instead of placed
    #: at a goal; ``cube_goal`` is then (x, y, 0), where the replay marks the floor
    throw_target: NDArray[np.float64] | None = None
    #: True when ``robot_initial`` was computed for ``robot.initial = "on_reference"`` ({e} exactly
    #: at ``Tse_initial``: the course's feedforward test)
    initial_on_reference: bool = False

    @property
    def max_speeds(self) -> NDArray[np.float64]:
        """The 9 speed limits (4 wheels, 5 joints) [rad/s]."""
        return np.array([self.max_wheel_speed] * 4 + [self.max_joint_speed] * 5)

    def with_changes(self, **changes: Any) -> Task:
        """A copy with some fields replaced (no re-validation: for programmatic use)."""
        return replace(self, **changes)


# --- validation helpers ------------------------------------------------------------------------


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _number(v: Any, name: str, *, lo: float | None = None, hi: float | None = None,
            lo_open: bool = False) -> float:
    if not _is_number(v):
        raise TaskError(name, f"must be a number, not {_describe(v)}")
    try:
        x = float(v)
    except OverflowError:  # TOML integers are unbounded: 1 followed by 400 zeros
        raise TaskError(name, f"{_describe(v)} is too large for a number") from None
    if not math.isfinite(x):
        raise TaskError(name, "must be finite (no nan or inf)")
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise TaskError(name, f"must be {'>' if lo_open else '>='} {lo:g}")
    if hi is not None and x > hi:
        raise TaskError(name, f"must be <= {hi:g}")
    return x


def _vector(v: Any, name: str, lengths: tuple[int, ...], bounds: list[float] | None = None) -> NDArray[np.float64]:
    """A list of numbers; ``bounds[i]`` (if given) is the largest |value| entry i may have."""
    if not isinstance(v, list):
        raise TaskError(name, f"must be a list of {_lengths(lengths)} numbers, not {_describe(v)}")
    if len(v) not in lengths:
        raise TaskError(name, f"must have {_lengths(lengths)} values, got {len(v)}")
    out = np.array([_number(x, f"{name}[{i}]") for i, x in enumerate(v)])
    if bounds is not None:
        for i, (x, b) in enumerate(zip(out, bounds)):
            if abs(x) > b:
                raise TaskError(f"{name}[{i}]", f"{x:g} is out of range (|value| <= {b:g})")
    return out


def _lengths(lengths: tuple[int, ...]) -> str:
    return " or ".join(str(n) for n in lengths)


def _describe(v: Any) -> str:
    if isinstance(v, bool):
        return f"the boolean {str(v).lower()}"
    if isinstance(v, str):
        return f"the string {safe_text(repr(v), limit=60)}"
    if isinstance(v, list):
        return f"a list of {len(v)}"
    if isinstance(v, dict):
        return "a table"
    if isinstance(v, int) and v.bit_length() > 64:  # repr of a 5,000-digit integer raises ValueError
        return f"an integer of {int(v.bit_length() * math.log10(2)) + 1:,} digits"
    return safe_text(repr(v), limit=60)


def _gain(v: Any, name: str) -> NDArray[np.float64]:
    if _is_number(v):
        K = _number(v, name, lo=0.0, hi=MAX_GAIN_ENTRY) * np.eye(6)
    elif isinstance(v, list) and v and all(isinstance(row, list) for row in v):
        if len(v) != 6 or any(len(row) != 6 for row in v):
            raise TaskError(name, "a gain matrix must be 6x6")
        K = np.array([[_number(x, f"{name}[{i}][{j}]", lo=-MAX_GAIN_ENTRY, hi=MAX_GAIN_ENTRY)
                       for j, x in enumerate(row)] for i, row in enumerate(v)])
        if not np.allclose(K, K.T, atol=1e-12):
            raise TaskError(name, "a gain matrix must be symmetric")
        if np.linalg.eigvalsh(K).min() < -1e-12:
            raise TaskError(name, "must be >= 0 (positive semidefinite)")
    else:
        K = np.diag(_vector(v, name, (6,), [MAX_GAIN_ENTRY] * 6))
    if np.any(np.diag(K) < 0):
        raise TaskError(name, "must be >= 0")
    return K


def _rigid_transform(v: Any, name: str) -> NDArray[np.float64]:
    if not (isinstance(v, list) and len(v) == 4 and all(isinstance(r, list) and len(r) == 4 for r in v)):
        raise TaskError(name, "must be a 4x4 matrix (a list of 4 rows of 4 numbers)")
    T = np.array([[_number(x, f"{name}[{i}][{j}]") for j, x in enumerate(row)] for i, row in enumerate(v)])
    if np.abs(T[3] - [0.0, 0.0, 0.0, 1.0]).max() > 1e-9:
        raise TaskError(name, "the last row of a rigid transform must be [0, 0, 0, 1]")
    R = T[:3, :3]
    big = np.abs(R) > 1.0 + 1e-4  # checked first: RᵀR of a 1e308 entry would overflow
    if big.any():
        i, j = np.argwhere(big)[0]
        raise TaskError(f"{name}[{i}][{j}]", f"{R[i, j]:g} cannot be in a rotation (|entry| <= 1)")
    # 1e-4 admits rotations typed with 4-5 significant digits (0.7071); they are projected onto SO(3).
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-4:
        raise TaskError(name, "the rotation part is not orthonormal (RᵀR ≠ I)")
    if np.linalg.det(R) < 0:
        raise TaskError(name, "the rotation part is a reflection (det R = -1)")
    U, _, Vt = np.linalg.svd(R)
    T[:3, :3] = U @ Vt
    return T


def _bool(v: Any, name: str) -> bool:
    if not isinstance(v, bool):
        raise TaskError(name, f"must be true or false, not {_describe(v)}")
    return v


def _int(v: Any, name: str, *, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise TaskError(name, f"must be an integer, not {_describe(v)}")
    if not lo <= v <= hi:
        raise TaskError(name, f"must be an integer from {lo} to {hi}")
    return v


def _choice(v: Any, name: str, choices: tuple[Any, ...]) -> Any:
    if v not in choices or isinstance(v, bool):
        raise TaskError(name, f"must be one of {', '.join(repr(c) for c in choices)}")
    return v


#: Tables a task may add that have no default (their presence changes the task): ``[throw]`` throws
#: the cube at ``target`` (x, y) instead of placing it at ``[cube] goal``.
OPTIONAL_KEYS: dict[str, tuple[str, ...]] = {"throw": ("target",)}


def _check_keys(data: dict[str, Any]) -> None:
    """Unknown sections and keys are errors (a typo must not silently fall back to a default)."""
    sections = [s for s in TASK_KEYS if s] + list(OPTIONAL_KEYS)
    for key, value in data.items():
        if key in TASK_KEYS[""] or key in TASK_ARRAYS:
            continue
        if key not in sections:
            raise TaskError(safe_text(key, limit=60), f"unknown key (known: description, [{'], ['.join(sections)}])")
        if not isinstance(value, dict):
            raise TaskError(safe_text(key, limit=60), f"must be a table: write [{key}] above its keys")
        for sub in value:
            if sub not in TASK_KEYS.get(key, OPTIONAL_KEYS.get(key, ())):
                known = ", ".join(TASK_KEYS.get(key, OPTIONAL_KEYS.get(key, ())))
                raise TaskError(f"{key}.{safe_text(sub, limit=60)}", f"unknown key (known in [{key}]: {known})")


# --- parsing -----------------------------------------------------------------------------------


def task_path(path: str | Path) -> Path:
    """The task.toml a TASK argument names: the file itself, or ``task.toml`` in a folder.

    A path the system cannot look up (too long, a loop) is returned as it is: reading it then
    gives the error.
    """
    p = Path(path)
    try:
        return p / TASK_FILE if p.is_dir() else p
    except (OSError, ValueError):
        return p


def load_task(path: str | Path) -> Task:
    """Read and validate a task file (a ``task.toml`` or a folder holding one).

    Examples
    --------
    From the repository root:

    >>> task = load_task("results/best")
    >>> task.source, task.cube_initial, float(task.Kp[0, 0])
    ('results/best/task.toml', array([1., 0., 0.]), 1.5)
    """
    if str(path) == "":
        raise TaskError("task", "the task path is empty")
    p = task_path(path)
    shown = safe_text(str(p))

    def error(message: str) -> TaskError:
        return TaskError("task", message)

    try:
        missing = not p.exists()
    except (OSError, ValueError):
        missing = False  # too long to look up: read_user_file says so
    if missing:
        raise TaskError("task", f"no task file at {shown}")
    text = read_user_file(p, max_bytes=MAX_TASK_BYTES, error=error)
    with user_input_errors(error, shown):
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise TaskError("task", f"TOML syntax error in {shown}: {safe_text(exc)}") from None
        with np.errstate(all="ignore"):  # absurd values are refused by the checks, not warned about
            return parse_task(data, source=shown, text=text)


def parse_task(data: dict[str, Any], *, source: str = "<dict>", text: str = "") -> Task:
    """Validate a task given as a dict (the parsed TOML) and fill in the defaults."""
    _check_keys(data)

    def get(section: str, key: str) -> Any:
        return data.get(section, {}).get(key, TASK_KEYS[section][key])

    description = data.get("description", "")
    if not isinstance(description, str):
        raise TaskError("description", "must be a string")

    cube_bounds = [MAX_DISTANCE, MAX_DISTANCE, MAX_ANGLE]
    cube_initial = _vector(get("cube", "initial"), "cube.initial", (3,), cube_bounds)
    cube_goal = _vector(get("cube", "goal"), "cube.goal", (3,), cube_bounds)
    throw_target = None
    if "throw" in data:
        if "target" not in data["throw"]:
            raise TaskError("throw.target", "a [throw] table needs target = [x, y] (where the cube should land)")
        if "goal" in data.get("cube", {}):
            raise TaskError("cube.goal", "a throw task has no goal: the cube is thrown at [throw] target, "
                            "not placed (remove one of the two)")
        throw_target = _vector(data["throw"]["target"], "throw.target", (2,), [MAX_DISTANCE, MAX_DISTANCE])
        cube_goal = np.array([throw_target[0], throw_target[1], 0.0])  # where the replay marks the floor

    robot_raw = get("robot", "initial")
    on_reference = isinstance(robot_raw, str)
    if on_reference:
        if robot_raw != ON_REFERENCE:
            raise TaskError("robot.initial",
                            f'must be 12 or 13 numbers or "{ON_REFERENCE}", not {_describe(robot_raw)}')
        robot_raw = [0.0] * 13  # computed below, once Tse_initial and the limits are known
    robot = _vector(robot_raw, "robot.initial", (12, 13),
                    [MAX_ANGLE, MAX_DISTANCE, MAX_DISTANCE] + [MAX_ANGLE] * 5 + [MAX_WHEEL_ANGLE] * 4 + [1.0])
    if len(robot) == 12:
        robot = np.append(robot, 0.0)
    if robot[12] not in (0.0, 1.0):
        raise TaskError("robot.initial[12]", "the gripper state must be 0 (open) or 1 (closed)")
    chassis_raw = get("robot", "chassis")
    chassis = None
    if chassis_raw != "free":
        if not on_reference:
            raise TaskError("robot.chassis", f'only with robot.initial = "{ON_REFERENCE}" (else the 13-vector '
                            "robot.initial holds the chassis)")
        chassis = _vector(chassis_raw, "robot.chassis", (3,), [MAX_ANGLE, MAX_DISTANCE, MAX_DISTANCE])

    Tse_initial = _rigid_transform(get("trajectory", "Tse_initial"), "trajectory.Tse_initial")
    for i, b in enumerate((MAX_DISTANCE, MAX_DISTANCE, 5.0)):
        if abs(Tse_initial[i, 3]) > b:
            raise TaskError("trajectory.Tse_initial", f"the position's {'xyz'[i]} = {Tse_initial[i, 3]:g} m is out "
                            f"of range (|value| <= {b:g} m)")
    k = _int(get("trajectory", "k"), "trajectory.k", lo=1, hi=100)
    v_max = _number(get("trajectory", "max_linear_speed"), "trajectory.max_linear_speed", lo=0.01, hi=5.0)
    w_max = _number(get("trajectory", "max_angular_speed"), "trajectory.max_angular_speed", lo=0.01, hi=10.0)
    method = _choice(get("trajectory", "method"), "trajectory.method", ("cartesian", "screw"))
    scaling = _choice(get("trajectory", "time_scaling"), "trajectory.time_scaling", (3, 5))
    gripper_lines = _int(get("trajectory", "gripper_lines"), "trajectory.gripper_lines", lo=63, hi=1000)
    standoff = _number(get("trajectory", "standoff_height"), "trajectory.standoff_height", lo=0.03, hi=0.5)
    pitch = _number(get("trajectory", "grasp_pitch"), "trajectory.grasp_pitch", lo=math.pi / 2, hi=math.pi)
    grasp_height = _number(get("trajectory", "grasp_height"), "trajectory.grasp_height", lo=-0.015, hi=0.015)
    symmetric = _bool(get("trajectory", "symmetric_grasps"), "trajectory.symmetric_grasps")
    settle_raw = get("trajectory", "settle")
    if settle_raw == "auto":
        settle = None
    elif _is_number(settle_raw):
        settle = _number(settle_raw, "trajectory.settle", lo=0.0, hi=600.0)
    else:
        raise TaskError("trajectory.settle", 'must be "auto" or a duration in seconds')

    Kp = _gain(get("controller", "Kp"), "controller.Kp")
    Ki = _gain(get("controller", "Ki"), "controller.Ki")
    dt = 0.01 / k
    for K, name in ((Kp, "controller.Kp"), (Ki, "controller.Ki")):
        top = float(np.linalg.eigvalsh(K).max())
        if top * dt > MAX_GAIN_STEP:
            raise TaskError(name, f"too large for the control step: {top:g} × Δt = {top * dt:g} > {MAX_GAIN_STEP} "
                            f"makes the discrete loop ring or diverge (lower it or raise trajectory.k)")
    tol = _number(get("controller", "sv_tolerance"), "controller.sv_tolerance", lo=1e-9, hi=0.1)
    wheel_w = _number(get("controller", "wheel_weight"), "controller.wheel_weight", lo=1e-6, hi=1e6)
    joint_w = _number(get("controller", "joint_weight"), "controller.joint_weight", lo=1e-6, hi=1e6)
    posture = _number(get("controller", "posture_gain"), "controller.posture_gain", lo=0.0, hi=50.0)
    base_still = _bool(get("controller", "base_still"), "controller.base_still")
    feedforward = _bool(get("controller", "feedforward"), "controller.feedforward")
    sing_gain = _number(get("controller", "singularity_gain"), "controller.singularity_gain", lo=0.0, hi=100.0)
    jacobian_at = _choice(get("controller", "jacobian_at"), "controller.jacobian_at", JACOBIAN_AT)

    limits_on = _bool(get("limits", "joint_limits"), "limits.joint_limits")
    lower, upper = np.empty(5), np.empty(5)
    for j in range(5):
        name = f"limits.J{j + 1}"
        lo_hi = _vector(get("limits", f"J{j + 1}"), name, (2,), [MAX_ANGLE, MAX_ANGLE])
        if lo_hi[0] >= lo_hi[1]:
            raise TaskError(name, "needs [lower, upper] with lower < upper")
        lower[j], upper[j] = lo_hi
    max_wheel = _number(get("limits", "max_wheel_speed"), "limits.max_wheel_speed", lo=0.0, lo_open=True, hi=1e4)
    max_joint = _number(get("limits", "max_joint_speed"), "limits.max_joint_speed", lo=0.0, lo_open=True, hi=1e3)
    if on_reference:
        robot = _start_on_reference(Tse_initial, chassis, JointLimits(lower, upper) if limits_on else None)

    raw_obstacles = data.get("obstacles")
    if isinstance(raw_obstacles, list) and len(raw_obstacles) > MAX_OBSTACLES:  # counted before each is read
        check_planner_work(len(raw_obstacles), 1)
    obstacles = parse_obstacles(raw_obstacles)
    clearance, planner_seed, planner_iterations = parse_planner(data.get("planner"))
    task = Task(
        cube_initial=cube_initial,
        cube_goal=cube_goal,
        throw_target=throw_target,
        robot_initial=robot,
        Tse_initial=Tse_initial,
        k=k,
        max_linear_speed=v_max,
        max_angular_speed=w_max,
        method=method,
        time_scaling=scaling,
        gripper_lines=gripper_lines,
        standoff_height=standoff,
        grasp_pitch=pitch,
        grasp_height=grasp_height,
        symmetric_grasps=symmetric,
        settle=settle,
        Kp=Kp,
        Ki=Ki,
        feedforward=feedforward,
        sv_tolerance=tol,
        wheel_weight=wheel_w,
        joint_weight=joint_w,
        posture_gain=posture,
        base_still=base_still,
        singularity_gain=sing_gain,
        jacobian_at=jacobian_at,
        joint_limits=JointLimits(lower, upper) if limits_on else None,
        max_wheel_speed=max_wheel,
        max_joint_speed=max_joint,
        obstacles=obstacles,
        clearance=clearance,
        planner_seed=planner_seed,
        planner_iterations=planner_iterations,
        description=description,
        source=source,
        text=text,
        initial_on_reference=on_reference,
    )
    check_feasible(task)
    return task


def _start_on_reference(Tse_initial: NDArray[np.float64], chassis: NDArray[np.float64] | None,
                        limits: JointLimits | None) -> NDArray[np.float64]:
    """The start for ``robot.initial = "on_reference"``: {e} exactly at Tse_initial (closed-form IK)."""
    try:
        return configuration_for_pose(Tse_initial, chassis, limits)
    except IKError as exc:
        raise TaskError("robot.initial", f'"{ON_REFERENCE}": no configuration puts {{e}} at '
                        f"trajectory.Tse_initial: {exc}") from None


def default_task() -> Task:
    """The capstone's default task (all keys at their defaults)."""
    return parse_task({}, source="<defaults>")


# --- writing -----------------------------------------------------------------------------------


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        if v and isinstance(v[0], (list, tuple, np.ndarray)):
            return "[\n" + "".join(f"    {_toml_value(row)},\n" for row in v) + "]"
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps_toml(data: dict[str, Any]) -> str:
    """A small TOML writer for task dicts (top-level scalars, one table per section, then the arrays of
    tables such as ``[[obstacles]]``)."""
    arrays = {k: v for k, v in data.items() if k in TASK_ARRAYS}
    out = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict) and k not in arrays]
    for section, table in data.items():
        if isinstance(table, dict):
            out.append(f"\n[{section}]")
            out.extend(f"{k} = {_toml_value(v)}" for k, v in table.items())
    for name, tables in arrays.items():
        for table in tables:
            out.append(f"\n[[{name}]]")
            out.extend(f"{k} = {_toml_value(v)}" for k, v in table.items())
    return "\n".join(out).lstrip("\n") + "\n"
