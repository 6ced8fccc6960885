"""The engine-neutral replay: plays a Scene-6 CSV through a physics backend and judges the cube.

What Scene 6 does with a CSV does not depend on the engine, so it lives here once:

* **CSV interpolation** — per 0.01 s line there are ``n = 0.01 / timestep`` physics steps.  Before
  each step the prescribed joints (chassis, arm, wheels) get the line's values linearly interpolated
  towards the next line, and the line's finite-difference velocity.
* **the gripper** — a change of the gripper column starts a close or an open: the finger target
  ramps from where the fingers are at ``Backend.finger_speed`` and stops at the travel limits.
* **pre-roll and final hold** — the robot waits ``PREROLL`` at the first line (the cube settles on
  the floor) and holds still at the last line for ``hold`` seconds before the verdict.
* **the per-line trace, the verdict, the grasp and slip metrics, ``ReplayResult`` and its JSON.**

A backend only builds the scene, steps it, and reads it (``Backend`` below): ``ENGINES`` names the
module of each, imported when it is first used, so a new engine is one module and one line there.

The verdict (``ReplayResult.success``): the cube rests flat on the floor, settled and released,
within ``POSITION_TOLERANCE`` and ``YAW_TOLERANCE`` (modulo the cube's 90° symmetry) of the goal.
"""

from __future__ import annotations

import importlib
import json
import math
import operator
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple, Protocol

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ..csv_io import validate_configs
from ..lie import rotation_angle, wrap_quarter_turn
from ..youbot import CUBE_SIZE, DT, GRIPPER_MAX_OPENING, GRIPPER_MIN_OPENING, pose_floats
from .landing import LANDING_TOLERANCE, MIN_FLIGHT, FlightRecorder, throw_verdict

__all__ = [
    "Backend",
    "CONTACTS",
    "ENGINES",
    "ENGINE_LABELS",
    "FINGER_MAX",
    "FINGER_MIN",
    "HOLD",
    "Observation",
    "POSITION_TOLERANCE",
    "PREROLL",
    "Player",
    "ReplayResult",
    "ReplayTrace",
    "YAW_TOLERANCE",
    "backend_class",
    "engine_fact",
    "make_backend",
    "replay",
    "substeps_per_line",
    "yaw_error",
]

POSITION_TOLERANCE = 0.02  # [m] success: cube centre within 2 cm of the goal (horizontally)
YAW_TOLERANCE = math.radians(10.0)  # [rad] success: yaw within 10° of the goal, modulo 90°
TILT_TOLERANCE = math.radians(5.0)  # [rad] "flat on the floor": the most vertical cube axis within 5°
FLOOR_TOLERANCE = 0.003  # [m] "on the floor": centre within 3 mm of half an edge (soft contacts sink ~0.1 mm)
LIFT_HEIGHT = 0.01  # [m] "lifted": the cube's bottom 1 cm clear of the floor while held
SETTLED_SPEED = 0.01  # [m/s] "settled": slower than this ...
SETTLED_SPIN = 0.1  # [rad/s] ... and spinning slower than this at the end
FINGER_STILL = 1e-3  # [m/s] the grasp is established when the held fingers move slower than this
PREROLL = 0.2  # [s] the robot waits at the first line so the cube settles on the floor (Scene 6 pauses 1 s)
HOLD = 1.0  # [s] default final hold at the last line before the verdict (not the planner's "settle")

#: Finger travel: each finger's inner face from the {e} plane [m] (the opening is twice this).
FINGER_MIN = GRIPPER_MIN_OPENING / 2.0  # 0.01 m
FINGER_MAX = GRIPPER_MAX_OPENING / 2.0  # 0.035 m

#: The contact queries every backend answers (``Backend.contacts``), in this order.  A backend may
#: answer more (e.g. "robot_on_obstacle"); the trace keeps every name it reports.
CONTACTS = ("held", "pad_on_floor", "cube_on_floor")

#: The ReplayResult fields only a throw task has (``physics.landing``).
THROW_KEYS = ("throw_target", "landing_point", "landing_error_m", "flight_distance_m", "rest_point")

#: More physics steps per CSV line than this would only cost time (0.1 ms already agrees with 2 ms).
MAX_SUBSTEPS = 100
#: The per-engine facts a backend class may state (``engine_fact``), and their values when it does not:
MIN_SUBSTEPS = 5  #: fewest physics steps a line (MuJoCo's and Bullet's contacts need >= 5)
DEFAULT_TIMESTEP = 0.002  # [s] the step a replay takes when none is given

#: engine name -> "module:class" of its backend, relative to this package; imported on first use.
ENGINES: dict[str, str] = {
    "mujoco": ".mujoco_backend:MujocoBackend",
    "bullet": ".bullet:BulletBackend",
    "ode": ".ode_backend:OdeBackend",
}

#: engine name -> how reports write it ("physics replay (MuJoCo, 2 ms step)")
ENGINE_LABELS: dict[str, str] = {"mujoco": "MuJoCo", "bullet": "Bullet", "ode": "ODE"}

#: fact name -> its value for a backend class that does not set it (see ``Backend``)
ENGINE_FACTS: dict[str, Any] = {
    "min_substeps": MIN_SUBSTEPS,
    "default_timestep": DEFAULT_TIMESTEP,
    "isolated": False,
}


def substeps_per_line(timestep: float, minimum: int = MIN_SUBSTEPS) -> int:
    """Physics steps per CSV line (0.01 s) for ``timestep`` [s]; must divide 0.01 into >= ``minimum`` steps.

    ``minimum`` is the engine's ``Backend.min_substeps`` (``engine_fact``): 5 for MuJoCo and Bullet,
    1 for ODE, which runs at Scene 6's own 10 ms step too.

    Example Input: ``substeps_per_line(0.002)``
    Output: ``5``
    """
    if not (isinstance(timestep, (int, float)) and math.isfinite(timestep) and timestep > 0.0):
        raise ValueError(f"timestep must be a positive number of seconds, got {timestep!r}")
    n = round(DT / timestep) if timestep >= DT / MAX_SUBSTEPS else MAX_SUBSTEPS + 1
    if n < minimum or n > MAX_SUBSTEPS or abs(n * timestep - DT) > 1e-9 * DT:
        examples = ", ".join(f"{t:g}" for t in (0.01, 0.005, 0.002, 0.001, 0.0005) if DT / t >= minimum - 1e-9)
        raise ValueError(
            f"timestep must divide the 0.01 s CSV line into {minimum} to {MAX_SUBSTEPS} equal steps "
            f"({', '.join(examples.split(', ')[:3])}, ...), got {timestep:g}"
        )
    return n


# --- the backend interface ---------------------------------------------------------------------


class Observation(NamedTuple):
    """What a backend reports of the scene after a step (world frame {s}, SI units).

    The arrays may be views into the engine's state, valid until its next step: copy what you keep.
    """

    cube_pos: NDArray[np.float64]  #: (3,) cube centre [m]
    cube_rot: NDArray[np.float64]  #: (3, 3) R_sc
    ee_pos: NDArray[np.float64]  #: (3,) origin of {e} [m]
    ee_rot: NDArray[np.float64]  #: (3, 3) R_se
    fingers: NDArray[np.float64]  #: (2,) each finger's inner face from {e} [m] (opening = sum)
    finger_speeds: NDArray[np.float64]  #: (2,) their rates [m/s] (closing < 0)
    pad_clearance: float  #: height of the lowest finger-pad corner above the floor [m] (< 0: into it)
    contacts: Mapping[str, bool]  #: at least every name of ``CONTACTS`` (and "obstacle" with obstacles)
    obstacle_depth: float = 0.0  #: deepest penetration of a robot part or the cube into an obstacle [m]


class Backend(Protocol):
    """A physics engine behind ``replay``: build the scene for a task, step it, read it.

    Constructed as ``Backend(task, timestep=..., params=...)``: the scene of ``task`` (its cube start
    and goal now; obstacles later), with the cube resting at its start.  ``params`` is the backend's
    own parameter object (None: its defaults).  The core then calls, in this order:

    1. ``reset(joints, finger)`` once: the robot at ``joints`` (the first line), both fingers at
       ``finger`` [m] from {e}, the finger target there too, velocities zero.
    2. ``step(joints, rates, target)`` for every physics step: set the prescribed joints to
       ``joints`` and their velocities to ``rates`` (both in ``columns`` order), drive the fingers
       towards ``target`` [m] (force-limited), then advance ``timestep``.
    3. ``observe()`` right after the first step of each line: the state that step acted on — the
       robot exactly at the line's joints — with the contacts of that state.
    4. ``refresh()`` once after the final hold, then ``observe()`` and ``cube_velocity()`` for the verdict.
    """

    name: str  #: the engine's name in ``ENGINES`` (``ReplayResult.engine``)
    timestep: float  #: physics step [s]
    #: [m/s] the grasp is established (the slip's reference line) once the held fingers move slower
    #: than this; ``FINGER_STILL`` for MuJoCo and Bullet.  An engine whose fingers never come that
    #: still at its step (ODE at 10 ms) states its own.
    grasp_still_speed: float
    columns: NDArray[np.intp]  #: the CSV columns (of 0..11) of the prescribed joints, in ``step``'s order
    finger_speed: float  #: [m/s] how fast the finger target ramps on a gripper change

    def reset(self, joints: NDArray[np.float64], finger: float) -> None: ...

    def step(self, joints: NDArray[np.float64], rates: NDArray[np.float64], target: float) -> None: ...

    def finger_position(self) -> float:
        """One finger's position now [m from {e}]: where a new gripper ramp starts."""
        ...

    def observe(self) -> Observation: ...

    def refresh(self) -> None:
        """Bring what ``observe`` reads up to date with the current state (after the last step)."""
        ...

    def cube_velocity(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(v, ω): the cube's linear [m/s] and angular [rad/s] velocity now (any frame for ω)."""
        ...

    def close(self) -> None: ...

    # Facts of the engine, read from the class before a scene is built (``engine_fact``; optional,
    # ``ENGINE_FACTS`` holds the values of a class that does not set them):
    #   min_substeps: int        fewest physics steps a CSV line (``substeps_per_line``'s minimum)
    #   default_timestep: float  [s] the step of a replay that names none
    #   isolated: bool           the engine can end its process on an internal error: ``replay``
    #                            runs it in a child process (``isolate.call_in_child``)


def backend_class(engine: str) -> type:
    """The backend class of ``engine`` (a key of ``ENGINES``); imports its module, not its engine.

    Raises ``ValueError`` for an unknown engine.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(sorted(ENGINES))}, got {engine!r}")
    module_name, _, class_name = ENGINES[engine].partition(":")
    module = importlib.import_module(module_name, __package__)
    cls: type = getattr(module, class_name)
    return cls


def engine_fact(engine: str, fact: str) -> Any:
    """A fact of ``engine``'s backend class (a key of ``ENGINE_FACTS``), or its default.

    Example Input: ``engine_fact("mujoco", "min_substeps")``
    Output: ``5``
    """
    return getattr(backend_class(engine), fact, ENGINE_FACTS[fact])


def make_backend(engine: str, task: Any, *, timestep: float, params: Any = None) -> Backend:
    """The backend of ``engine`` (a key of ``ENGINES``) for ``task``; imports its module now.

    Raises ``ValueError`` for an unknown engine; a missing optional dependency raises the backend's
    own ``ImportError`` subclass with the one-line fix (MuJoCo: ``MissingSimDependency``).
    """
    backend: Backend = backend_class(engine)(task, timestep=timestep, params=params)
    return backend


# --- result ------------------------------------------------------------------------------------


@dataclass
class ReplayTrace:
    """Per-line record of a replay (index i is CSV line i, time i·0.01 s); not part of the JSON."""

    cube_pos: NDArray[np.float64]  #: (N, 3) cube centre [m]
    cube_rot: NDArray[np.float64]  #: (N, 3, 3) R_sc
    ee_pos: NDArray[np.float64]  #: (N, 3) origin of {e} [m]
    ee_rot: NDArray[np.float64]  #: (N, 3, 3) R_se
    opening: NDArray[np.float64]  #: (N,) distance between the finger pads [m]
    finger_speed: NDArray[np.float64]  #: (N,) closing (-) / opening (+) speed of one finger [m/s]
    pad_clearance: NDArray[np.float64]  #: (N,) height of the lowest finger-pad corner above the floor [m]
    contacts: dict[str, NDArray[np.bool_]]  #: name -> (N,) that contact, for every name the backend reports
    obstacle_depth: NDArray[np.float64] | None = None  #: (N,) deepest penetration into an obstacle [m]

    @classmethod
    def empty(cls, n: int) -> ReplayTrace:
        return cls(
            cube_pos=np.empty((n, 3)),
            cube_rot=np.empty((n, 3, 3)),
            ee_pos=np.empty((n, 3)),
            ee_rot=np.empty((n, 3, 3)),
            opening=np.empty(n),
            finger_speed=np.empty(n),
            pad_clearance=np.empty(n),
            contacts={name: np.zeros(n, bool) for name in CONTACTS},
            obstacle_depth=np.zeros(n),
        )

    def store(self, i: int, obs: Observation) -> None:
        """Record line i."""
        self.cube_pos[i] = obs.cube_pos  # (copies: an observation may be views into the engine)
        self.cube_rot[i] = obs.cube_rot
        self.ee_pos[i] = obs.ee_pos
        self.ee_rot[i] = obs.ee_rot
        self.opening[i] = obs.fingers[0] + obs.fingers[1]
        self.finger_speed[i] = obs.finger_speeds[0]
        self.pad_clearance[i] = obs.pad_clearance
        if self.obstacle_depth is not None:
            self.obstacle_depth[i] = obs.obstacle_depth
        for name, value in obs.contacts.items():
            column = self.contacts.get(name)
            if column is None:
                column = self.contacts[name] = np.zeros(len(self.opening), bool)
            column[i] = value

    @property
    def held(self) -> NDArray[np.bool_]:
        """(N,) both pads touch the cube."""
        return self.contacts["held"]

    @property
    def pad_on_floor(self) -> NDArray[np.bool_]:
        """(N,) a pad touches the floor."""
        return self.contacts["pad_on_floor"]

    @property
    def cube_on_floor(self) -> NDArray[np.bool_]:
        """(N,) the cube touches the floor."""
        return self.contacts["cube_on_floor"]

    @property
    def times(self) -> NDArray[np.float64]:
        """Time of each line [s]."""
        return np.arange(len(self.opening)) * DT


@dataclass
class ReplayResult:
    """What the physics did with a CSV, and the verdict.  ``to_dict``/``to_json`` give the JSON form.

    Times are from the first CSV line [s]; None where the event never happened.
    """

    success: bool  #: the cube rests flat, settled and released, within the tolerances of the goal
    cube_final: list[float]  #: [x, y, θ] [m, m, rad] at the end; θ modulo 90°, the value nearest the goal's
    cube_goal: list[float]  #: [x, y, θ] the task's goal
    cube_initial: list[float]  #: [x, y, θ] the task's start
    position_error_m: float  #: horizontal distance of the final centre from the goal [m]
    yaw_error_rad: float  #: yaw error modulo 90°, in [0, π/4] [rad]
    tilt_rad: float  #: angle of the cube's most vertical axis from vertical [rad]
    height_m: float  #: final height of the cube's centre [m] (0.025 resting)
    resting_on_floor: bool  #: touching the floor, centre within 3 mm of 0.025 m, tilt <= 5°
    settled: bool  #: speed < 1 cm/s and spin < 0.1 rad/s at the end
    held_at_end: bool  #: both fingers still touch the cube at the end
    grasped: bool  #: both fingers touched the cube while the gripper was closed
    lifted: bool  #: the cube's bottom rose >= 1 cm off the floor while held
    max_height_m: float  #: highest the cube's bottom got above the floor while held [m]
    max_slip_m: float  #: largest drift of the cube centre relative to {e} once the grasp was established [m]
    max_slip_rad: float  #: largest rotation of the cube relative to {e} over the same lines [rad]
    grasp_time_s: float | None  #: first line at which both fingers touched the cube with the gripper closed
    lift_time_s: float | None  #: first line at which the held cube was lifted
    release_time_s: float | None  #: the line after the last held one
    grasp_opening_m: float | None  #: finger opening once the grasp was established [m] (0.05 on a 5 cm cube)
    finger_floor_contact_s: float  #: how long a finger pad touched the floor [s]
    min_finger_clearance_m: float  #: lowest a finger-pad corner came to the floor (< 0: into it) [m]
    lines: int  #: CSV lines replayed
    duration_s: float  #: the CSV's duration, lines × 0.01 s
    timestep_s: float  #: physics step [s]
    substeps: int  #: physics steps per CSV line
    hold_s: float  #: final hold at the last line before the verdict [s] (JSON key until 0.x: settle_s)
    wall_time_s: float  #: time the replay took [s]
    engine: str = "mujoco"  #: the physics engine (a key of ``ENGINES``)
    #: CSV lines during which a robot part (chassis, wheels, arm, fingers) or the cube touched an obstacle
    obstacle_contacts: list[int] = field(default_factory=list)
    max_obstacle_penetration_m: float = 0.0  #: deepest such penetration [m]
    reasons: list[str] = field(default_factory=list)  #: why not a success (empty on success)
    # A throw task's (``[throw] target``; None otherwise, and not in the JSON): see ``physics.landing``.
    throw_target: list[float] | None = None  #: [x, y] where the cube should first touch down [m]
    landing_point: list[float] | None = None  #: [x, y] the cube's centre at its first floor contact in flight
    landing_error_m: float | None = None  #: horizontal distance of the landing point from the target [m]
    flight_distance_m: float | None = None  #: horizontal distance from where it left the fingers [m]
    rest_point: list[float] | None = None  #: [x, y] where it came to rest (the end of the replay) [m]
    trace: ReplayTrace | None = field(default=None, repr=False)  #: per-line record (not in the JSON)

    @property
    def engine_label(self) -> str:
        """The engine as reports name it ("MuJoCo", "Bullet", "ODE")."""
        return ENGINE_LABELS.get(self.engine, self.engine)

    def to_dict(self) -> dict[str, Any]:
        """The result as JSON-ready values (no trace)."""
        d = asdict(self)
        d.pop("trace")
        if self.throw_target is None:  # a pick-and-place: the JSON keeps its keys
            for key in THROW_KEYS:
                d.pop(key)
        # Strict JSON has no NaN/inf; none is expected, but a broken state must not break the line.
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}

    def to_json(self) -> str:
        """The result as one line of JSON (``to_dict``)."""
        return json.dumps(self.to_dict(), allow_nan=False)

    def summary(self) -> list[str]:
        """A few human-readable lines: verdict, final pose, errors, grasp."""
        x, y, th = self.cube_final
        lines = [
            f"cube final: x {x:.4f} m, y {y:.4f} m, θ {math.degrees(th):.2f}°, height {self.height_m:.4f} m, "
            f"tilt {math.degrees(self.tilt_rad):.2f}°"
            + (" (resting on the floor)" if self.resting_on_floor else " (not resting on the floor)"),
            f"goal error: position {1000 * self.position_error_m:.1f} mm, "
            f"yaw {math.degrees(self.yaw_error_rad):.2f}° "
            f"(limits {1000 * POSITION_TOLERANCE:.0f} mm, {math.degrees(YAW_TOLERANCE):.0f}°)",
        ]
        if self.grasped:
            grasp = f"grasp: held at {self.grasp_time_s:.2f} s"
            if self.grasp_opening_m is not None:
                grasp += f" (opening {1000 * self.grasp_opening_m:.1f} mm)"
            grasp += (
                f", lifted {1000 * self.max_height_m:.0f} mm" if self.lifted else ", never lifted"
            ) + f", max slip {1000 * self.max_slip_m:.2f} mm / {math.degrees(self.max_slip_rad):.2f}°"
            if self.release_time_s is not None:
                grasp += f", released at {self.release_time_s:.2f} s"
        else:
            grasp = "grasp: the fingers never held the cube (slip: n/a)"
        lines.append(grasp)
        lines.append(
            f"fingers: lowest {1000 * self.min_finger_clearance_m:.1f} mm above the floor"
            + (
                f", touching it for {self.finger_floor_contact_s:.2f} s"
                if self.finger_floor_contact_s > 0
                else ""
            )
        )
        if self.throw_target is not None:
            lines[1] = f"rest point: {1000 * self.position_error_m:.1f} mm from the throw's target"
            if self.landing_point is not None:
                lines.append(
                    f"throw: first touched the floor at ({self.landing_point[0]:.4f}, {self.landing_point[1]:.4f}), "
                    f"{1000 * self.landing_error_m:.1f} mm from the target ({self.throw_target[0]:.3f}, "
                    f"{self.throw_target[1]:.3f}), after {self.flight_distance_m:.3f} m of flight "
                    f"(limits {1000 * LANDING_TOLERANCE:.0f} mm, ≥ {MIN_FLIGHT:g} m)"
                )
        verdict = (
            ("SUCCESS: the cube landed on the target" if self.throw_target is not None
             else "SUCCESS: the cube rests at the goal") if self.success else "FAILURE: " + "; ".join(self.reasons)
        )
        lines.append(verdict)
        return lines


# --- the replay --------------------------------------------------------------------------------


def yaw_error(theta: float, goal: float) -> float:
    """|θ - goal| modulo the cube's 90° symmetry, in [0, π/4] [rad].

    Examples
    --------
    >>> round(yaw_error(math.pi / 2 + 0.1, 0.0), 12)         # a quarter turn more is the same cube
    0.1
    """
    return wrap_quarter_turn(theta - goal)


def _cube_yaw_tilt(R: NDArray[np.float64]) -> tuple[float, float]:
    """(yaw, tilt) of a cube rotation R_sc: yaw of a horizontal edge, tilt of the most vertical axis [rad]."""
    k = int(np.argmax(np.abs(R[2])))  # the axis closest to vertical
    tilt = math.acos(min(1.0, abs(float(R[2, k]))))
    j = 0 if k != 0 else 1  # a horizontal edge: x when z (or y) is up
    return math.atan2(R[1, j], R[0, j]), tilt


class Player:
    """Steps a backend through a CSV; ``replay`` and ``render_video`` drive it.

    Parameters
    ----------
    backend : Backend
        A freshly built scene (``make_backend``).
    configs : ndarray, shape (N, 13)
        The CSV rows (validated).
    cube_initial, cube_goal : array-like, shape (3,)
        (x, y, θ) of the cube's start and goal (for the result).
    """

    def __init__(
        self,
        backend: Backend,
        configs: NDArray[np.float64],
        cube_initial: npt.ArrayLike,
        cube_goal: npt.ArrayLike,
        throw_target: npt.ArrayLike | None = None,
    ) -> None:
        self.backend = backend
        #: a throw's target (x, y): the cube is then followed every physics step from the gripper's
        #: opening until it first touches the floor (``flight``)
        self.throw_target = None if throw_target is None else np.asarray(throw_target, dtype=float)
        self.flight: FlightRecorder | None = None
        self.timestep = float(backend.timestep)
        self.substeps = n = substeps_per_line(self.timestep, getattr(backend, "min_substeps", MIN_SUBSTEPS))
        self.grasp_still_speed = float(getattr(backend, "grasp_still_speed", FINGER_STILL))
        self.configs = configs
        self.cube_initial = np.asarray(cube_initial, dtype=float)
        self.cube_goal = np.asarray(cube_goal, dtype=float)
        pos = configs[:, np.asarray(backend.columns)]  # prescribed joints, in the backend's order
        step = np.zeros_like(pos)  # change from each line to the next (0 after the last)
        step[:-1] = np.diff(pos, axis=0)
        #: (N, n, J) the prescribed positions of every physics step (line i, step k of n), in
        #: ``backend.columns`` order: the line's values moved k/n of the way to the next line's
        fractions = np.array([k / n for k in range(n)])
        self.joints = pos[:, None, :] + fractions[None, :, None] * step[:, None, :]
        self._rates = step / DT  # [m/s, rad/s] the finite-difference velocity of each interval
        self._grip = configs[:, 12]
        self.trace = ReplayTrace.empty(len(configs))
        self._reset()

    # -- gripper ---------------------------------------------------------------------------------
    #
    # The finger target of every physics step is precomputed: ``_clock`` holds the CSV time at the
    # end of each step (accumulated step by step from -PREROLL, restarting at 0 at the first line),
    # and a gripper change rewrites the targets from its step on.

    def _ramp(self, t_end: NDArray[np.float64]) -> list[float]:
        """The finger target at the ends ``t_end`` [s] of steps: the ramp, stopped at the travel limits."""
        q = self._ramp_from + self._ramp_dir * self.backend.finger_speed * (t_end - self._ramp_t0)
        return np.minimum(FINGER_MAX, np.maximum(FINGER_MIN, q)).tolist()

    def _start_gripper(self, closed: bool, line: int) -> None:
        """A change of the gripper column at ``line``: ramp the target from where the finger is now."""
        j = self._preroll + line * self.substeps  # the line's first step
        self._ramp_from = self.backend.finger_position()
        self._ramp_t0 = self._clock[j - 1]  # the time at the line's start
        self._ramp_dir = -1.0 if closed else 1.0
        self._targets[j:] = self._ramp(np.array(self._clock[j:]))

    # -- stepping --------------------------------------------------------------------------------

    def _reset(self) -> None:
        finger = FINGER_MIN if self._grip[0] == 1.0 else FINGER_MAX
        self.backend.reset(self.joints[0, 0], finger)
        self._ramp_from, self._ramp_t0, self._ramp_dir = finger, 0.0, 0.0
        self._preroll = round(PREROLL / self.timestep)
        clock, t, dt = [], -PREROLL, self.timestep
        for _ in range(self._preroll):
            t += dt
            clock.append(t)
        t = 0.0  # the first line is at t = 0
        for _ in range(len(self.configs) * self.substeps):
            t += dt
            clock.append(t)
        self._clock = clock
        self._targets = self._ramp(np.array(clock))
        joints, still, step = self.joints[0, 0], np.zeros_like(self._rates[0]), self.backend.step
        for j in range(self._preroll):
            step(joints, still, self._targets[j])
        self.line = 0  # the next line to play

    def play_line(self, before: Callable[[int], None] | None = None) -> int:
        """Play the next CSV line: its ``substeps`` physics steps towards the following line.

        Returns the index i of the line played.  Line i's state is recorded in ``trace`` right after
        the first step, whose kinematics are exactly line i's.  ``before(i)`` is called before that
        first step (a renderer records the state there).
        """
        i, n = self.line, self.substeps
        if i > 0 and self._grip[i] != self._grip[i - 1]:
            self._start_gripper(self._grip[i] == 1.0, i)
            if self.throw_target is not None and self._grip[i] == 0.0:
                self.flight = FlightRecorder(i * DT)  # the last open is the one that counts
        if self._following():
            return self._play_followed(i, before)
        if before is not None:
            before(i)
        backend, j = self.backend, self._preroll + i * n
        step, joints, rates, targets = backend.step, self.joints[i], self._rates[i], self._targets
        step(joints[0], rates, targets[j])
        self.trace.store(i, backend.observe())
        for k in range(1, n):
            step(joints[k], rates, targets[j + k])
        self.line += 1
        return i

    def _following(self) -> bool:
        return self.flight is not None and self.flight.landing_point is None

    def _follow(self, j: int) -> None:
        """Record the cube after physics step j for the flight (the observed state is the step's start)."""
        obs = self.backend.observe()
        assert self.flight is not None
        self.flight.add(self._clock[j - 1], obs.cube_pos, obs.cube_rot, bool(obs.contacts["held"]))

    def _play_followed(self, i: int, before: Callable[[int], None] | None) -> int:
        """``play_line`` while a thrown cube is in flight: observed after every step."""
        if before is not None:
            before(i)
        backend, n, j = self.backend, self.substeps, self._preroll + i * self.substeps
        joints, rates, targets = self.joints[i], self._rates[i], self._targets
        for k in range(n):
            backend.step(joints[k], rates, targets[j + k])
            if k == 0:
                self.trace.store(i, backend.observe())
            if self._following():
                self._follow(j + k)
        self.line += 1
        return i

    def run(self, before: Callable[[int], None] | None = None) -> None:
        """Play every remaining line (``play_line``)."""
        while self.line < len(self.configs):
            self.play_line(before)

    def hold(self, seconds: float) -> None:
        """Hold the robot at the last line for ``seconds`` (the gripper keeps doing what it was doing)."""
        clock, t, dt = [], self._clock[-1], self.timestep
        for _ in range(round(seconds / self.timestep)):
            t += dt
            clock.append(t)
        joints, still, step = self.joints[-1, 0], np.zeros_like(self._rates[0]), self.backend.step
        start = len(self._clock)
        self._clock = self._clock + clock  # (the flight record reads the time of each step)
        for k, target in enumerate(self._ramp(np.array(clock))):
            step(joints, still, target)
            if self._following():
                self._follow(start + k)

    # -- verdict ---------------------------------------------------------------------------------

    def result(self, hold: float, wall_time: float) -> ReplayResult:
        """Judge the final state (call after ``run`` and ``hold``)."""
        backend, tr = self.backend, self.trace
        backend.refresh()
        final = backend.observe()
        R = np.array(final.cube_rot, dtype=float)
        p = np.array(final.cube_pos, dtype=float)
        yaw, tilt = _cube_yaw_tilt(R)
        goal = self.cube_goal
        pos_err = float(math.hypot(p[0] - goal[0], p[1] - goal[1]))
        yaw_err = yaw_error(yaw, float(goal[2]))
        # The cube looks the same turned by 90°: report the yaw that is nearest the goal's.
        offset = (yaw - goal[2] + math.pi / 4) % (math.pi / 2) - math.pi / 4
        yaw = float(goal[2] + offset)
        held_end, on_floor_contact = bool(final.contacts["held"]), bool(final.contacts["cube_on_floor"])
        v, w = backend.cube_velocity()
        half = CUBE_SIZE / 2.0
        resting = on_floor_contact and abs(p[2] - half) <= FLOOR_TOLERANCE and tilt <= TILT_TOLERANCE
        settled = float(np.linalg.norm(v)) < SETTLED_SPEED and float(np.linalg.norm(w)) < SETTLED_SPIN

        grasp = self._grasp_metrics()
        success = bool(
            resting
            and settled
            and not held_end
            and pos_err <= POSITION_TOLERANCE
            and yaw_err <= YAW_TOLERANCE
        )
        reasons = []
        if not grasp["grasped"]:
            reasons.append("the fingers never held the cube")
        elif not grasp["lifted"]:
            reasons.append("the cube was never lifted")
        if held_end:
            reasons.append("the gripper still holds the cube at the end")
        if not resting:
            reasons.append("the cube does not rest flat on the floor")
        elif not settled:
            reasons.append("the cube is still moving")
        if pos_err > POSITION_TOLERANCE:
            reasons.append(
                f"{1000 * pos_err:.0f} mm from the goal (limit {1000 * POSITION_TOLERANCE:.0f} mm)"
            )
        if yaw_err > YAW_TOLERANCE:
            reasons.append(
                f"yaw {math.degrees(yaw_err):.1f}° off the goal (limit {math.degrees(YAW_TOLERANCE):.0f}°)"
            )
        throw: dict[str, Any] = {}
        if self.throw_target is not None:  # a throw is judged by its landing, not by where it rests
            success, figures, throw_reasons = throw_verdict(self.flight, self.throw_target, p)
            reasons = reasons[:1] if not grasp["lifted"] else []
            reasons += throw_reasons
            success = success and grasp["lifted"]
            throw = {key: figures[key] for key in THROW_KEYS}
        touched = tr.contacts.get("obstacle")
        obstacle_lines = [int(i) for i in np.flatnonzero(touched)] if touched is not None else []
        depth = float(tr.obstacle_depth.max()) if obstacle_lines and tr.obstacle_depth is not None else 0.0
        if obstacle_lines:  # any contact with an obstacle is a failure, whatever the cube did
            success = False
            reasons.append(f"the robot or the cube touched an obstacle on {len(obstacle_lines)} lines (from line "
                           f"{obstacle_lines[0]}, {obstacle_lines[0] * DT:.2f} s), up to {1000 * depth:.1f} mm deep")
        if success:
            reasons = []
        n = len(self.configs)
        return ReplayResult(
            success=success,
            cube_final=[float(p[0]), float(p[1]), float(yaw)],
            cube_goal=[float(v) for v in goal],
            cube_initial=[float(v) for v in self.cube_initial],
            position_error_m=pos_err,
            yaw_error_rad=float(yaw_err),
            tilt_rad=float(tilt),
            height_m=float(p[2]),
            resting_on_floor=bool(resting),
            settled=bool(settled),
            held_at_end=held_end,
            finger_floor_contact_s=float(tr.pad_on_floor.sum() * DT),
            min_finger_clearance_m=float(tr.pad_clearance.min()),
            lines=n,
            duration_s=n * DT,
            timestep_s=self.timestep,
            substeps=self.substeps,
            hold_s=float(hold),
            wall_time_s=float(wall_time),
            engine=str(backend.name),
            obstacle_contacts=obstacle_lines,
            max_obstacle_penetration_m=depth,
            reasons=reasons,
            trace=tr,
            **grasp,
            **throw,
        )

    def _grasp_metrics(self) -> dict[str, Any]:
        """Grasp, lift, slip and release figures from the trace."""
        tr, grip = self.trace, self._grip
        closed = grip == 1.0
        held = tr.held & closed
        half = CUBE_SIZE / 2.0
        bottom = tr.cube_pos[:, 2] - half  # [m] height of the cube's bottom above the floor
        lifted_lines = held & (bottom >= LIFT_HEIGHT)
        out: dict[str, Any] = {
            "grasped": bool(held.any()),
            "lifted": bool(lifted_lines.any()),
            "max_height_m": float(bottom[held].max()) if held.any() else 0.0,
            "grasp_time_s": float(np.argmax(held) * DT) if held.any() else None,
            "lift_time_s": float(np.argmax(lifted_lines) * DT) if lifted_lines.any() else None,
            "release_time_s": None,
            "grasp_opening_m": None,
            "max_slip_m": 0.0,
            "max_slip_rad": 0.0,
        }
        if not held.any():
            return out
        last_held = int(np.flatnonzero(tr.held)[-1])
        if last_held + 1 < len(held):
            out["release_time_s"] = (last_held + 1) * DT
        # The cube in {e}: p_ec = R_se^T (p_sc - p_se), R_ec = R_se^T R_sc.
        p_e = np.einsum("nji,nj->ni", tr.ee_rot, tr.cube_pos - tr.ee_pos)
        R_e = np.einsum("nji,njk->nik", tr.ee_rot, tr.cube_rot)
        # Each run of closed lines is one grasp; its reference is the first held line whose fingers
        # have stopped (the close has ended at the force limit), so centring the cube is not slip.
        edges = np.flatnonzero(np.diff(np.concatenate(([0], closed.astype(int), [0]))))
        for a, b in zip(edges[::2], edges[1::2], strict=True):
            settled_grip = held[a:b] & (np.abs(tr.finger_speed[a:b]) < self.grasp_still_speed)
            if not settled_grip.any():
                continue
            ref = a + int(np.argmax(settled_grip))
            if out["grasp_opening_m"] is None:
                out["grasp_opening_m"] = float(tr.opening[ref])
            sel = np.flatnonzero(held[ref:b]) + ref
            drift = np.linalg.norm(p_e[sel] - p_e[ref], axis=1).max()
            turn = max(rotation_angle(R_e[ref].T @ R_e[j]) for j in sel)
            out["max_slip_m"] = max(out["max_slip_m"], float(drift))
            out["max_slip_rad"] = max(out["max_slip_rad"], float(turn))
        return out


def check_hold(hold: float) -> float:
    """``hold`` as a float, or ``ValueError`` unless it is a finite number of seconds >= 0."""
    if not (isinstance(hold, (int, float)) and math.isfinite(hold) and hold >= 0.0):
        raise ValueError(f"hold must be >= 0 s, got {hold!r}")
    return float(hold)


def replay(
    task: Any,
    configs: npt.ArrayLike,
    *,
    engine: str = "mujoco",
    timestep: float | None = None,
    hold: float = HOLD,
    params: Any = None,
) -> ReplayResult:
    """Play CSV rows in a physics stand-in for Scene 6 and judge where the cube ended.

    Parameters
    ----------
    task : Task
        Supplies ``cube_initial`` and ``cube_goal``, each (x, y, θ) [m, m, rad]; the backend builds
        its scene from the whole task.
    configs : array-like, shape (N, 13)
        CSV rows ``(φ, x, y, J1..J5, W1..W4, gripper)``, one per 0.01 s.
    engine : str
        The physics engine, a key of ``ENGINES`` ("mujoco", "bullet", "ode").
    timestep : float, optional
        Physics step [s]: 0.01 divided by an integer from the engine's ``min_substeps`` (5; ODE 1)
        to 100.  None: the engine's ``default_timestep`` (2 ms; ODE 5 ms).
    hold : float
        How long the robot holds still after the last line before the verdict [s].
    params : optional
        The engine's physical parameters (MuJoCo: ``PhysicsParameters``, Bullet: ``BulletParameters``,
        ODE: ``OdeParameters``; each number and its source: docs/engines.md).

    Returns
    -------
    ReplayResult

    Raises
    ------
    CsvError
        If ``configs`` is not N×13 (N >= 2), finite, with gripper values 0 or 1.
    ValueError
        If ``timestep`` does not divide 0.01 s into the engine's range of steps, ``hold`` is negative,
        or the engine is unknown.
    MissingSimDependency
        If the engine's package (or library) is not installed.
    EngineCrashed
        If an isolated engine (ODE) ended the child process it ran in (``isolate``).

    Examples
    --------
    >>> from youbot_capstone.simulation import simulate
    >>> from youbot_capstone.task import default_task
    >>> task = default_task()
    >>> result = replay(task, simulate(task).configs)
    >>> result.success, result.engine, bool(result.position_error_m < 0.001)
    (True, 'mujoco', True)
    """
    c = validate_configs(configs)
    hold = check_hold(hold)
    cls = backend_class(engine)
    if timestep is None:
        timestep = float(getattr(cls, "default_timestep", DEFAULT_TIMESTEP))
    substeps_per_line(timestep, getattr(cls, "min_substeps", MIN_SUBSTEPS))
    if getattr(cls, "isolated", False):
        from .isolate import call_in_child

        return call_in_child(_replay, task, c, engine, timestep, hold, params)
    return _replay(task, c, engine, timestep, hold, params)


def _replay(task: Any, c: NDArray[np.float64], engine: str, timestep: float, hold: float,
            params: Any) -> ReplayResult:
    """``replay`` on validated arguments, in this process."""
    start = time.perf_counter()
    backend = make_backend(engine, task, timestep=timestep, params=params)
    try:
        player = Player(backend, c, task.cube_initial, task.cube_goal, getattr(task, "throw_target", None))
        player.run()
        player.hold(hold)
        return player.result(hold, time.perf_counter() - start)
    finally:
        backend.close()


class PalmPath:
    """T_se of a kinematic palm at each physics step and one step on, as the Bullet and ODE backends
    move it (pose at the step's start, velocity that carries it to the next pose within the step).

    The pose one step on is usually the next step's pose, so it is kept (forward kinematics is most
    of the Python cost of a step; scalar kinematics per step beat vectorising a line's steps, whose
    small arrays cost more).
    """

    __slots__ = ("_q", "_T")

    def __init__(self) -> None:
        self._q: list[float] | None = None  # the configuration one step on, and its T_se rows
        self._T: Sequence[Sequence[float]] = ()

    def reset(self) -> None:
        """Forget the kept pose (the palm was placed anew)."""
        self._q = None

    def poses(self, joints: npt.ArrayLike, rates: npt.ArrayLike,
              dt: float) -> tuple[Sequence[Sequence[float]], Sequence[Sequence[float]]]:
        """(T_se(joints), T_se(joints + rates·dt)) as rows (``youbot.pose_floats``), first 8 columns."""
        q0 = np.asarray(joints, dtype=float)[:8].tolist()
        r = np.asarray(rates, dtype=float)[:8].tolist()
        if self._q is not None and sum(map(abs, map(operator.sub, q0, self._q))) < 1e-12:
            T0 = self._T
        else:
            T0 = pose_floats(q0)
        if any(r):
            q1 = [a + dt * b for a, b in zip(q0, r)]
            T1 = pose_floats(q1)
        else:  # the robot holds still (pre-roll, gripper changes, final hold)
            q1, T1 = q0, T0
        self._q, self._T = q1, T1
        return T0, T1


def rotation_between(T0: Sequence[Sequence[float]], T1: Sequence[Sequence[float]]) -> tuple[float, float, float]:
    """Exponential coordinates (world frame) of R1 R0ᵀ, a small rotation (one physics step of the palm).

    The skew-part formula is exact for angles well below π; a step turns the palm by far less than a
    radian (it would take > 300 rad/s), so the near-half-turn care of ``lie.so3_log`` is not needed.
    """
    (a00, a01, a02, _), (a10, a11, a12, _), (a20, a21, a22, _) = T1[:3]
    (b00, b01, b02, _), (b10, b11, b12, _), (b20, b21, b22, _) = T0[:3]

    def m(i0: float, i1: float, i2: float, j0: float, j1: float, j2: float) -> float:
        return i0 * j0 + i1 * j1 + i2 * j2  # entry (i, j) of R1 R0ᵀ: row i of R1 · row j of R0

    ax = m(a20, a21, a22, b10, b11, b12) - m(a10, a11, a12, b20, b21, b22)
    ay = m(a00, a01, a02, b20, b21, b22) - m(a20, a21, a22, b00, b01, b02)
    az = m(a10, a11, a12, b00, b01, b02) - m(a00, a01, a02, b10, b11, b12)
    trace = m(a00, a01, a02, b00, b01, b02) + m(a10, a11, a12, b10, b11, b12) + m(a20, a21, a22, b20, b21, b22)
    s = 0.5 * math.sqrt(ax * ax + ay * ay + az * az)
    c = 0.5 * (trace - 1.0)
    theta = math.atan2(s, c)
    f = 0.5 if s < 1e-12 else 0.5 * theta / s
    return f * ax, f * ay, f * az
