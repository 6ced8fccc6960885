"""The MuJoCo stand-in for CoppeliaSim Scene 6, built as an MJCF string from ``youbot.py``'s constants.

What Scene 6 does, and how this model mirrors it (the course page, "Rigid Bodies/Joints in Scene 6"):

* the chassis (x, y, φ), the arm joints J1..J5 and the four wheels are *passive* joints that follow the
  CSV exactly.  Here they are ordinary joints with a huge armature (``PhysicsParameters.armature``),
  written every substep by ``replay``; no contact can push them.
* only the floor, the two fingers and the cube are respondable: every other geom has
  ``contype = conaffinity = 0``, so the chassis may drive through the cube.
* only the fingers and the cube are dynamic: the fingers are slide joints closed by a force-limited
  position servo, the cube is a free body.

The arm is the chain the product-of-exponentials model describes (``youbot.B_LIST``, ``M_0e``):
J1 about +z at {0}; J2 about -y at (J2_OFFSET_X, 0, J2_HEIGHT) in {0}; J3 and J4 about -y, L2 and L3
above the previous joint; J5 about +z at J4; {e} (the site ``ee``) L4 above J5 with the identity
rotation.  ``tests/test_physics.py`` checks that the site equals ``youbot.end_effector_pose`` to 1e-9.

Nothing here imports MuJoCo at module level: ``build_mjcf`` returns text, and ``import_mujoco`` is
the one place the dependency is loaded.
"""

from __future__ import annotations

import importlib
import math
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ..youbot import (
    ARM_BASE_X,
    ARM_BASE_Z,
    CHASSIS_HEIGHT,
    CUBE_SIZE,
    FINGER_BASE_TO_E,
    FINGER_LENGTH,
    J2_HEIGHT,
    J2_OFFSET_X,
    L2,
    L3,
    L4,
    l,
    r,
    w,
)
from .core import FINGER_MAX, FINGER_MIN, substeps_per_line

__all__ = [
    "INSTALL_HINT",
    "MissingSimDependency",
    "PhysicsParameters",
    "SceneIndex",
    "build_mjcf",
    "build_model",
    "import_mujoco",
    "substeps_per_line",
]

INSTALL_HINT = 'the physics replay needs MuJoCo: pip install -e ".[sim]"'

#: Names of the prescribed joints in CSV order of their columns: (joint name, CSV column).
PRESCRIBED_JOINTS: tuple[tuple[str, int], ...] = (
    ("chassis_x", 1),
    ("chassis_y", 2),
    ("chassis_phi", 0),
    ("J1", 3),
    ("J2", 4),
    ("J3", 5),
    ("J4", 6),
    ("J5", 7),
    ("W1", 8),
    ("W2", 9),
    ("W3", 10),
    ("W4", 11),
)

FINGER_THICKNESS = 0.01  # [m] pad thickness along y_e (not on the course page: a plausible finger)
FINGER_WIDTH = 0.02  # [m] pad width along x_e (ditto)

#: Wheel placement in {b} [m]: W1 front-left, W2 front-right, W3 rear-right, W4 rear-left.
WHEEL_POSITIONS = ((l, w), (l, -w), (-l, -w), (-l, w))


class MissingSimDependency(ImportError):
    """MuJoCo (or imageio for videos) is not installed; ``str()`` is the one-line fix."""


@dataclass(frozen=True)
class PhysicsParameters:
    """Every physical number of the scene; docs/physics.md ("MuJoCo's parameters, and why") explains each.

    Masses in kg, lengths in m, forces in N, times in s.  Friction coefficients are MuJoCo's: a
    contact uses the larger coefficient of its two geoms (CoppeliaSim multiplies them instead).
    """

    cube_mass: float = 0.2  #: [kg] 5 cm cube; Scene 6 does not state one we could read off
    cube_friction: float = 0.7  #: sliding μ of the cube
    floor_friction: float = 0.7  #: sliding μ of the floor (cube-floor contacts: max(0.7, 0.7))
    finger_friction: float = 1.0  #: sliding μ of the finger pads (finger-cube contacts use this)
    torsional_friction: float = 0.005  #: [m] condim-4 spin friction of every respondable geom
    finger_mass: float = 0.05  #: [kg] each finger
    grip_force: float = 30.0  #: [N] force limit of the finger servo (the "force limit" of Scene 6)
    finger_kp: float = 4000.0  #: [N/m] finger servo stiffness
    finger_kv: float = 30.0  #: [N·s/m] finger servo damping
    stroke_time: float = 0.6  #: [s] the servo target crosses the 2.5 cm stroke in this time; the finger,
    #: lagging ~0.3 mm behind it, ends a full stroke within Scene 6's 0.625 s
    armature: float = 1.0e6  #: [kg or kg·m²] added inertia of every prescribed joint
    solref_contact: tuple[float, float] = (0.01, 1.0)  #: (time constant [s], damping ratio)
    solimp_contact: tuple[float, float, float] = (0.95, 0.99, 0.001)  #: (d0, dwidth, width [m])
    solref_limit: tuple[float, float] = (0.004, 1.0)  #: finger travel limits: stiff
    solref_equality: tuple[float, float] = (0.004, 1.0)  #: the finger coupling: stiff
    impratio: float = 10.0  #: frictional-to-normal impedance ratio (elliptic cones): firm sticking
    iterations: int = 100  #: Newton solver iterations per step (at most)
    tolerance: float = 1e-10  #: solver tolerance
    #: the chassis and its wheels also collide with the cube (they push it), as the course page suggests;
    #: off: Scene 6's ghost chassis that drives through the cube
    respondable_chassis: bool = False
    obstacle_friction: float = 0.7  #: sliding μ of the obstacles

    @property
    def finger_speed(self) -> float:
        """[m/s] the ramp speed of the servo target (one finger): stroke / stroke_time."""
        return (FINGER_MAX - FINGER_MIN) / self.stroke_time


def import_mujoco() -> ModuleType:
    """Import and return ``mujoco``, or raise ``MissingSimDependency`` with the one-line fix.

    On Linux without a display, selects the EGL backend for offscreen rendering (``MUJOCO_GL=egl``)
    unless the user chose one: the backend is read when MuJoCo is first imported.
    """
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        mujoco = importlib.import_module("mujoco")
    except ImportError as exc:
        raise MissingSimDependency(INSTALL_HINT) from exc
    _no_log_file(mujoco)
    return mujoco


def _no_log_file(mujoco: ModuleType) -> None:
    """Stop MuJoCo writing MUJOCO_LOG.TXT into the working directory on a warning (a violent CSV).

    The warning still counts in ``MjData.warning``; MuJoCo ≥ 4 has ``MjLogConfig``, older versions
    take a warning handler instead of their default (print and append to the file).
    """
    config = getattr(mujoco, "MjLogConfig", None)
    if config is not None:
        current = config.get()
        if current.logto_file:
            current.logto_file = False
            current.set()
    elif hasattr(mujoco, "set_mju_user_warning"):
        mujoco.set_mju_user_warning(lambda message: None)


def _v(*values: float) -> str:
    """Numbers as an MJCF attribute value (``repr`` keeps every digit of a float)."""
    return " ".join(repr(float(v)) for v in values)


def _square_outline(name: str, x: float, y: float, theta: float, side: float, rgba: str) -> str:
    """Four thin visual-only boxes outlining a square of ``side`` centred at (x, y), yawed by θ."""
    half, line, height = side / 2.0, 0.005, 0.0005  # [m] half side, stroke width, half thickness
    parts = []
    for k, (cx, cy, hx, hy) in enumerate(
        (
            (half, 0.0, line / 2, half + line / 2),
            (-half, 0.0, line / 2, half + line / 2),
            (0.0, half, half - line / 2, line / 2),
            (0.0, -half, half - line / 2, line / 2),
        )
    ):
        parts.append(
            f'<geom name="{name}_{k}" type="box" pos="{_v(cx, cy, 0.0)}" size="{_v(hx, hy, height)}" '
            f'rgba="{rgba}" contype="0" conaffinity="0" group="2"/>'
        )
    return (
        f'<body name="{name}" pos="{_v(x, y, height + 0.0002)}" euler="{_v(0.0, 0.0, math.degrees(theta))}">'
        + "".join(parts)
        + "</body>"
    )


#: Contact bits: the robot's geoms touch obstacles (bit 2); with a respondable chassis its base also
#: touches the cube (bit 4).  Floor, fingers and cube keep Scene 6's bit 1.
ROBOT_BIT, CHASSIS_BIT = 2, 4
OBSTACLE_PREFIX = "obstacle"


def _obstacle_geom(i: int, ob: Any, p: PhysicsParameters, solref: str, solimp: str) -> str:
    """One obstacle as a static geom of the world body: touched by the floor's, the fingers' and the
    cube's bit 1 and the robot's bit 2; world geoms never collide with each other."""
    cx, cy = ob.center
    h = ob.height / 2.0
    common = (f'material="obstacle" contype="0" conaffinity="{1 | ROBOT_BIT}" condim="3" '
              f'friction="{_v(p.obstacle_friction, p.torsional_friction, 0.0001)}" solref="{solref}" '
              f'solimp="{solimp}"')
    if ob.kind == "cylinder":
        return (f'<geom name="{OBSTACLE_PREFIX}{i}" type="cylinder" pos="{_v(cx, cy, h)}" '
                f'size="{_v(ob.radius, h)}" {common}/>')
    return (f'<geom name="{OBSTACLE_PREFIX}{i}" type="box" pos="{_v(cx, cy, h)}" '
            f'size="{_v(ob.size[0] / 2, ob.size[1] / 2, h)}" euler="{_v(0.0, 0.0, math.degrees(ob.yaw))}" '
            f'{common}/>')


def build_mjcf(
    cube_initial: npt.ArrayLike,
    cube_goal: npt.ArrayLike,
    *,
    timestep: float = 0.002,
    params: PhysicsParameters | None = None,
    offscreen: tuple[int, int] = (640, 480),
    obstacles: Sequence[Any] = (),
) -> str:
    """The Scene-6 stand-in as MJCF text.

    With ``obstacles`` (``obstacles.Obstacle`` boxes and cylinders standing on the floor) they are
    static, respondable geoms, and the robot's chassis, wheels and arm links become respondable
    against them only (contact bits: robot geoms ``contype`` 2, obstacles ``conaffinity`` 1 | 2), so
    the robot still passes through the cube and itself as in Scene 6.  With
    ``params.respondable_chassis`` the chassis and wheels (``contype`` bit 4) also collide with the
    cube (``conaffinity`` bit 4).  Without either, the text is the Scene-6 stand-in unchanged.

    Parameters
    ----------
    cube_initial, cube_goal : array-like, shape (3,)
        The cube's (x, y, θ) [m, m, rad] at the start (where the dynamic cube is placed, resting on
        the floor) and at the goal (marked on the floor by a translucent green outline).
    timestep : float
        Physics step [s]; ``substeps_per_line`` checks it.
    params : PhysicsParameters, optional
        The physical numbers; the defaults when omitted.
    offscreen : (int, int)
        Offscreen framebuffer (width, height) [px]; must be at least the video's size.

    Returns
    -------
    str
        The MJCF document.
    """
    p = params or PhysicsParameters()
    substeps_per_line(timestep)
    cx, cy, ct = (float(v) for v in cube_initial)
    gx, gy, gt = (float(v) for v in cube_goal)
    half_cube = CUBE_SIZE / 2.0
    mu = p.torsional_friction
    solref_c, solimp_c = _v(*p.solref_contact), _v(*p.solimp_contact)

    def respondable(friction: float) -> str:
        # condim 4: sliding + torsional friction, so a squeezed cube cannot spin about the closing axis.
        return (
            f'contype="1" conaffinity="1" condim="4" friction="{_v(friction, mu, 0.0001)}" '
            f'solref="{solref_c}" solimp="{solimp_c}"'
        )

    visual = 'contype="0" conaffinity="0" density="0"'  # seen, never touched, no mass
    # the robot's own geoms: visual only in Scene 6; respondable against obstacles (bit 2) when there are
    # some, and the chassis and wheels against the cube too (bit 4) with a respondable chassis
    arm_geom = base_geom = visual
    cube_affinity = "1"
    if obstacles or p.respondable_chassis:
        touch = (f'conaffinity="0" density="0" condim="3" friction="{_v(p.obstacle_friction, mu, 0.0001)}" '
                 f'solref="{solref_c}" solimp="{solimp_c}"')
        arm_geom = f'contype="{ROBOT_BIT}" {touch}'
        base_geom = f'contype="{ROBOT_BIT | (CHASSIS_BIT if p.respondable_chassis else 0)}" {touch}'
        if p.respondable_chassis:
            cube_affinity = str(1 | CHASSIS_BIT)
    cube_geom = respondable(p.cube_friction).replace('conaffinity="1"', f'conaffinity="{cube_affinity}"')
    obstacle_xml = "".join(_obstacle_geom(i, ob, p, solref_c, solimp_c) for i, ob in enumerate(obstacles))
    obstacle_material = '<material name="obstacle" rgba="0.45 0.47 0.52 1"/>' if obstacles else ""

    wheel_xml = []
    for k, (wx, wy) in enumerate(WHEEL_POSITIONS, start=1):
        # Wheel axle along y_b: a positive wheel angle rolls the chassis forward (+x_b), as F assumes.
        wheel_xml.append(
            f'<body name="wheel{k}" pos="{_v(wx, wy, r - CHASSIS_HEIGHT)}">'
            f'<inertial pos="0 0 0" mass="1" diaginertia="0.001 0.001 0.001"/>'
            f'<joint name="W{k}" type="hinge" axis="0 1 0" armature="{p.armature!r}"/>'
            f'<geom type="cylinder" size="{_v(r, 0.025)}" euler="90 0 0" material="wheel" {base_geom}/>'
            f'<geom type="box" size="{_v(0.8 * r, 0.026, 0.006)}" material="spoke" {visual}/>'
            f"</body>"
        )

    # The gripper on the J5 body: {e} is L4 above J5.  Each finger is a slide along ±y_e whose
    # position is its inner face's distance from {e}; the pads span z_e in [-FINGER_LENGTH, 0].
    fz = L4 - FINGER_LENGTH / 2.0  # pad centre, in the J5 body
    root = FINGER_BASE_TO_E - FINGER_LENGTH  # [m] the finger root below the pad (not respondable)
    root_z = fz - FINGER_LENGTH / 2 - root / 2  # its centre, in the J5 body
    fingers = []
    for side, sign in (("left", 1.0), ("right", -1.0)):
        fingers.append(
            f'<body name="finger_{side}" pos="{_v(0.0, 0.0, 0.0)}">'
            f'<inertial pos="{_v(0.0, sign * FINGER_THICKNESS / 2, fz)}" mass="{p.finger_mass!r}" '
            f'diaginertia="1e-5 1e-5 1e-5"/>'
            f'<joint name="finger_{side}" type="slide" axis="{_v(0.0, sign, 0.0)}" limited="true" '
            f'range="{_v(FINGER_MIN, FINGER_MAX)}" solreflimit="{_v(*p.solref_limit)}"/>'
            f'<geom name="pad_{side}" type="box" pos="{_v(0.0, sign * FINGER_THICKNESS / 2, fz)}" '
            f'size="{_v(FINGER_WIDTH / 2, FINGER_THICKNESS / 2, FINGER_LENGTH / 2)}" material="finger" '
            f"{respondable(p.finger_friction)}/>"
            f'<geom type="box" pos="{_v(0.0, sign * FINGER_THICKNESS / 2, root_z)}" '
            f'size="{_v(FINGER_WIDTH / 2, FINGER_THICKNESS / 2, root / 2)}" material="finger" {arm_geom}/>'
            f"</body>"
        )
    palm_half_z = 0.01  # [m]
    palm_z = L4 - FINGER_BASE_TO_E - palm_half_z
    palm_half_y = FINGER_MAX + FINGER_THICKNESS

    offw, offh = (int(v) for v in offscreen)
    return f"""<mujoco model="youbot_scene6">
  <compiler angle="degree" autolimits="true"/>
  <option timestep="{timestep!r}" integrator="implicitfast" solver="Newton" iterations="{p.iterations}"
          tolerance="{p.tolerance!r}" cone="elliptic" impratio="{p.impratio!r}" gravity="0 0 -9.81"/>
  <visual>
    <global offwidth="{offw}" offheight="{offh}"/>
    <quality shadowsize="2048"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.55 0.55 0.55" specular="0.1 0.1 0.1"/>
  </visual>
  <asset>
    <texture name="checker" type="2d" builtin="checker" rgb1="0.80 0.80 0.78" rgb2="0.72 0.72 0.70"
             width="256" height="256"/>
    <material name="floor" texture="checker" texrepeat="120 120" texuniform="false" reflectance="0.0"/>
    <material name="chassis" rgba="0.95 0.6 0.1 1"/>
    <material name="wheel" rgba="0.15 0.15 0.15 1"/>
    <material name="spoke" rgba="0.75 0.75 0.75 1"/>
    <material name="arm" rgba="0.9 0.5 0.05 1"/>
    <material name="joint" rgba="0.2 0.2 0.2 1"/>
    <material name="finger" rgba="0.25 0.25 0.3 1"/>
    <material name="cube" rgba="0.85 0.1 0.1 1"/>{obstacle_material}
  </asset>
  <worldbody>
    <light name="sun" directional="true" pos="0 0 5" dir="-0.3 -0.2 -1" diffuse="0.5 0.5 0.5"
           castshadow="true"/>
    <geom name="floor" type="plane" size="30 30 0.05" material="floor" {respondable(p.floor_friction)}/>
    {_square_outline("goal_marker", gx, gy, gt, CUBE_SIZE + 0.01, "0.1 0.75 0.2 0.55")}
    {_square_outline("start_marker", cx, cy, ct, CUBE_SIZE + 0.01, "0.2 0.3 0.9 0.35")}{obstacle_xml}
    <body name="chassis" pos="{_v(0.0, 0.0, CHASSIS_HEIGHT)}">
      <inertial pos="0 0 0" mass="20" diaginertia="0.5 0.5 0.5"/>
      <joint name="chassis_x" type="slide" axis="1 0 0" armature="{p.armature!r}"/>
      <joint name="chassis_y" type="slide" axis="0 1 0" armature="{p.armature!r}"/>
      <joint name="chassis_phi" type="hinge" axis="0 0 1" armature="{p.armature!r}"/>
      <geom type="box" pos="0 0 -0.04" size="{_v(l + 0.05, w - 0.035, 0.04)}" material="chassis" {base_geom}/>
      {"".join(wheel_xml)}
      <body name="arm_base" pos="{_v(ARM_BASE_X, 0.0, ARM_BASE_Z)}">
        <inertial pos="0 0 0.05" mass="1" diaginertia="0.01 0.01 0.01"/>
        <joint name="J1" type="hinge" axis="0 0 1" armature="{p.armature!r}"/>
        <geom type="cylinder" pos="0 0 0.035" size="0.06 0.035" material="joint" {arm_geom}/>
        <geom type="capsule" fromto="{_v(0.0, 0.0, 0.07, J2_OFFSET_X, 0.0, J2_HEIGHT)}" size="0.04"
              material="arm" {arm_geom}/>
        <body name="link2" pos="{_v(J2_OFFSET_X, 0.0, J2_HEIGHT)}">
          <inertial pos="{_v(0.0, 0.0, L2 / 2)}" mass="1" diaginertia="0.01 0.01 0.01"/>
          <joint name="J2" type="hinge" axis="0 -1 0" armature="{p.armature!r}"/>
          <geom type="cylinder" size="0.04 0.045" euler="90 0 0" material="joint" {arm_geom}/>
          <geom type="capsule" fromto="{_v(0.0, 0.0, 0.0, 0.0, 0.0, L2)}" size="0.03" material="arm"
                {arm_geom}/>
          <body name="link3" pos="{_v(0.0, 0.0, L2)}">
            <inertial pos="{_v(0.0, 0.0, L3 / 2)}" mass="1" diaginertia="0.01 0.01 0.01"/>
            <joint name="J3" type="hinge" axis="0 -1 0" armature="{p.armature!r}"/>
            <geom type="cylinder" size="0.035 0.04" euler="90 0 0" material="joint" {arm_geom}/>
            <geom type="capsule" fromto="{_v(0.0, 0.0, 0.0, 0.0, 0.0, L3)}" size="0.027" material="arm"
                  {arm_geom}/>
            <body name="link4" pos="{_v(0.0, 0.0, L3)}">
              <inertial pos="0 0 0.05" mass="0.5" diaginertia="0.005 0.005 0.005"/>
              <joint name="J4" type="hinge" axis="0 -1 0" armature="{p.armature!r}"/>
              <geom type="cylinder" size="0.03 0.035" euler="90 0 0" material="joint" {arm_geom}/>
              <body name="link5" pos="0 0 0">
                <inertial pos="0 0 0.1" mass="0.5" diaginertia="0.005 0.005 0.005"/>
                <joint name="J5" type="hinge" axis="0 0 1" armature="{p.armature!r}"/>
                <geom type="capsule" fromto="{_v(0.0, 0.0, 0.0, 0.0, 0.0, palm_z - palm_half_z)}" size="0.025"
                      material="arm" {arm_geom}/>
                <geom type="box" pos="{_v(0.0, 0.0, palm_z)}" size="{_v(0.022, palm_half_y, palm_half_z)}"
                      material="joint" {arm_geom}/>
                <site name="ee" pos="{_v(0.0, 0.0, L4)}" size="0.004" rgba="0.1 0.9 0.9 0.8" group="3"/>
                {"".join(fingers)}
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="cube" pos="{_v(cx, cy, half_cube)}" euler="{_v(0.0, 0.0, math.degrees(ct))}">
      <freejoint name="cube"/>
      <geom name="cube" type="box" size="{_v(half_cube, half_cube, half_cube)}" mass="{p.cube_mass!r}"
            material="cube" {cube_geom}/>
    </body>
  </worldbody>
  <contact>
    <exclude body1="finger_left" body2="finger_right"/>
  </contact>
  <equality>
    <!-- the fingers move together, symmetric about {{e}}: without it the cube floats between them -->
    <joint joint1="finger_right" joint2="finger_left" polycoef="0 1 0 0 0" solref="{_v(*p.solref_equality)}"/>
  </equality>
  <actuator>
    <position name="gripper" joint="finger_left" kp="{p.finger_kp!r}" kv="{p.finger_kv!r}"
              forcerange="{_v(-p.grip_force, p.grip_force)}"/>
  </actuator>
</mujoco>
"""


def build_model(
    cube_initial: npt.ArrayLike,
    cube_goal: npt.ArrayLike,
    *,
    timestep: float = 0.002,
    params: PhysicsParameters | None = None,
    offscreen: tuple[int, int] = (640, 480),
    obstacles: Sequence[Any] = (),
) -> Any:
    """Compile ``build_mjcf``'s text into a ``mujoco.MjModel`` (same parameters)."""
    mujoco = import_mujoco()
    xml = build_mjcf(cube_initial, cube_goal, timestep=timestep, params=params, offscreen=offscreen,
                     obstacles=obstacles)
    return mujoco.MjModel.from_xml_string(xml)


class SceneIndex:
    """Addresses in a compiled scene: where each CSV column goes, and the ids replay looks at.

    Parameters
    ----------
    model : mujoco.MjModel
        A model from ``build_model``.
    """

    def __init__(self, model: Any) -> None:
        mujoco = import_mujoco()
        jid = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name) for name, _ in PRESCRIBED_JOINTS]
        #: qpos (= qvel: all 1-DOF) addresses of the prescribed joints, and their CSV columns
        self.qpos_adr = np.array([model.jnt_qposadr[j] for j in jid])
        self.dof_adr = np.array([model.jnt_dofadr[j] for j in jid])
        self.csv_cols = np.array([col for _, col in PRESCRIBED_JOINTS])
        finger = [
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"finger_{s}") for s in ("left", "right")
        ]
        self.finger_qpos = np.array([model.jnt_qposadr[j] for j in finger])
        self.finger_dof = np.array([model.jnt_dofadr[j] for j in finger])
        cube_joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "cube")
        self.cube_qpos = int(model.jnt_qposadr[cube_joint])  # 7: position, quaternion (w, x, y, z)
        self.cube_dof = int(model.jnt_dofadr[cube_joint])  # 6: linear (world), angular (body)
        self.cube_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "cube")
        self.chassis_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "chassis")
        self.ee_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "ee")
        self.geom_floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self.geom_cube = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "cube")
        self.geom_pads = tuple(
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"pad_{s}") for s in ("left", "right")
        )

    def set_robot(self, data: Any, row: npt.ArrayLike) -> None:
        """Write the prescribed joints of a CSV row (at least 12 values) into ``data.qpos``."""
        data.qpos[self.qpos_adr] = np.asarray(row, dtype=float)[self.csv_cols]

    def ee_pose(self, data: Any) -> NDArray[np.float64]:
        """T_se of the site {e} after ``mj_kinematics``/``mj_forward`` (4×4)."""
        T = np.eye(4)
        T[:3, :3] = data.site_xmat[self.ee_site].reshape(3, 3)
        T[:3, 3] = data.site_xpos[self.ee_site]
        return T
