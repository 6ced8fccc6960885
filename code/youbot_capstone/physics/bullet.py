"""The Bullet (PyBullet) stand-in for CoppeliaSim Scene 6: a second, independently built replay engine.

Built from the same sources as the MuJoCo scene (``youbot.py``'s constants, the finger, cube and floor
geometry of ``scene.py``), not converted from its MJCF, with the same Scene 6 semantics:

* the robot's joints follow the CSV kinematically.  Only the gripper matters to the cube, and the
  chassis and arm are not respondable in Scene 6, so they are not modelled: the *palm* is a heavy
  (``BulletParameters.palm_mass``) free-floating base at {e}.  Before every physics step its pose is
  set to the forward kinematics (``youbot.end_effector_pose``) of the prescribed configuration and its
  velocity to the finite difference towards the configuration one step later; gravity on it is
  cancelled.  A pose alone would teleport it (friction then has nothing to act on and the cube stays
  behind); with the velocity Bullet moves it, and the fingers and the cube with it, by contact.
* only the floor, the two finger pads and the cube collide (the palm has no collision shape).
* only the fingers and the cube are dynamic: each finger is a prismatic link of the palm driven by a
  force-limited velocity motor that tracks the gripper's ramped target; a gear constraint couples
  them (both open by the same amount, symmetric about {e}); the cube is a free 5 cm box.

Bullet *multiplies* the friction coefficients of a contact pair (MuJoCo takes the larger), so each
body gets the coefficient that makes every pair equal MuJoCo's (``pair_coefficients``).

``pybullet`` is imported only by ``import_pybullet`` (``pip install -e ".[bullet]"``); each scene has
its own DIRECT-mode physics client, so scenes in one process (or in worker processes) are independent.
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

from ..youbot import CUBE_SIZE, FINGER_LENGTH, end_effector_pose
from .core import CONTACTS, FINGER_MAX, FINGER_MIN, Observation, PalmPath, rotation_between
from .scene import FINGER_THICKNESS, FINGER_WIDTH, MissingSimDependency

__all__ = [
    "BULLET_HINT",
    "BulletParameters",
    "BulletBackend",
    "import_pybullet",
    "pair_coefficients",
]

BULLET_HINT = 'the Bullet replay needs pybullet: pip install -e ".[bullet]"'
GRAVITY = 9.81  # [m/s²]


def import_pybullet() -> ModuleType:
    """Import and return ``pybullet``, or raise ``MissingSimDependency`` naming the ``bullet`` extra.

    PyBullet's C module writes a "build time" line to stderr when it loads; that line is swallowed
    (file descriptor 2 points at the null device during the first import), so a replay's stderr
    holds only this program's messages.
    """
    module = sys.modules.get("pybullet")
    if module is not None:
        return module
    try:
        saved = os.dup(2)
    except OSError:  # no stderr descriptor at all: nothing to silence
        saved = -1
    try:
        if saved >= 0:
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, 2)
            os.close(null)
        return importlib.import_module("pybullet")
    except ImportError as exc:
        raise MissingSimDependency(BULLET_HINT) from exc
    finally:
        if saved >= 0:
            os.dup2(saved, 2)
            os.close(saved)


def pair_coefficients(pad_cube: float, cube_floor: float, pad_floor: float) -> tuple[float, float, float]:
    """Per-body coefficients (pad, cube, floor) whose pairwise *products* are the three pair values.

    Bullet combines two bodies' friction by multiplying; MuJoCo's scene gives pad-cube 1.0 and
    cube-floor 0.7 (the larger of each pair) and pad-floor 1.0.  Solving pad·cube, cube·floor,
    pad·floor for the three bodies reproduces every pair exactly.

    Examples
    --------
    >>> [round(mu, 4) for mu in pair_coefficients(1.0, 0.7, 1.0)]       # pad, cube, floor
    [1.1952, 0.8367, 0.8367]
    """
    cube = math.sqrt(pad_cube * cube_floor / pad_floor)
    return pad_cube / cube, cube, cube_floor / cube


@dataclass(frozen=True)
class BulletParameters:
    """Every physical number of the Bullet scene; the README ("The Bullet engine") gives each reason.

    Friction values are *pair* values (what a contact between the two bodies uses), the same numbers
    as the MuJoCo scene's pairs; ``friction_scale`` multiplies all of them (the margins' friction search).
    """

    cube_mass: float = 0.2  #: [kg] as in the MuJoCo scene
    pad_cube_friction: float = 1.0  #: pair μ finger pad - cube (MuJoCo: max(1.0, 0.7))
    cube_floor_friction: float = 0.7  #: pair μ cube - floor (MuJoCo: max(0.7, 0.7))
    pad_floor_friction: float = 1.0  #: pair μ finger pad - floor (MuJoCo: max(1.0, 0.7))
    friction_scale: float = 1.0  #: multiplies every pair μ
    spinning_friction: float = 0.005  #: [m] pair spinning (torsional) friction, MuJoCo's condim-4 value
    friction_anchor: bool = True  #: Bullet's friction drift correction on the cube's contacts (pads and floor)
    #: ... and on the pads' contacts with the floor too (False: a pad sliding on the floor has no anchor)
    pad_floor_anchor: bool = False
    finger_mass: float = 0.05  #: [kg] each finger
    grip_force: float = 15.0  #: [N] force limit of each finger's motor (MuJoCo: 30 N shared by two pads)
    stroke_time: float = 0.6  #: [s] the finger target crosses the 2.5 cm stroke in this time (as MuJoCo's)
    finger_gain: float = 100.0  #: [1/s] motor velocity = gain × (target - position), capped by the force
    gear_erp: float = 0.2  #: error reduction of the finger coupling (drift of one finger from the other)
    palm_mass: float = 1000.0  #: [kg] the free base carrying the fingers; velocities are set every step
    solver_iterations: int = 50  #: constraint solver iterations per step (Bullet's default)
    contact_erp: float = 0.2  #: error reduction of contact penetration per step (Bullet's default)
    contact_slop: float = 1e-5  #: [m] penetration allowed without correction (Bullet's default)
    contact_distance: float = 5e-4  #: [m] a reported contact point counts only if nearer than this

    @property
    def finger_speed(self) -> float:
        """[m/s] the ramp speed of the finger target (one finger): stroke / stroke_time."""
        return (FINGER_MAX - FINGER_MIN) / self.stroke_time

    def body_friction(self) -> tuple[float, float, float]:
        """Per-body lateral friction (pad, cube, floor) giving the scaled pair values."""
        s = self.friction_scale
        return pair_coefficients(
            s * self.pad_cube_friction, s * self.cube_floor_friction, s * self.pad_floor_friction
        )


class BulletBackend:
    """The Bullet scene of a task (``core.Backend``): floor, cube, and the palm with its two fingers.

    Parameters
    ----------
    task : Task
        Supplies ``cube_initial`` (x, y, θ) [m, m, rad]: the cube is placed there, resting on the floor.
    timestep : float
        Physics step [s].
    params : BulletParameters, optional

    The prescribed joints are the CSV's first 8 columns ``(φ, x, y, J1..J5)`` (``columns``; the
    wheels move nothing respondable).  Each finger's position is its inner face's distance from {e}
    along ±y_e [m], 0.01-0.035 (the opening is the sum).
    """

    name = "bullet"
    columns = np.arange(8)

    def __init__(self, task: Any, *, timestep: float = 0.002, params: BulletParameters | None = None) -> None:
        if getattr(task, "obstacles", ()):
            raise ValueError("the Bullet engine does not model obstacles yet: replay this task with engine='mujoco'")
        if params is not None and not isinstance(params, BulletParameters):
            raise ValueError(f"the Bullet engine takes BulletParameters, not {type(params).__name__}")
        pb = import_pybullet()
        self.pb = pb
        self.params = p = params or BulletParameters()
        self.timestep = float(timestep)
        self.finger_speed = p.finger_speed
        cube_initial = task.cube_initial
        self.client = cid = pb.connect(pb.DIRECT)
        self._closed = False
        pb.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=cid)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=self.timestep,
            numSubSteps=0,
            numSolverIterations=p.solver_iterations,
            contactERP=p.contact_erp,
            contactSlop=p.contact_slop,
            deterministicOverlappingPairs=1,
            physicsClientId=cid,
        )
        mu_pad, mu_cube, mu_floor = p.body_friction()
        spin = math.sqrt(p.spinning_friction)  # multiplied per pair too

        floor_shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=cid)
        self.floor = pb.createMultiBody(0.0, floor_shape, physicsClientId=cid)

        half = CUBE_SIZE / 2.0
        cx, cy, ct = (float(v) for v in cube_initial)
        cube_shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=[half] * 3, physicsClientId=cid)
        self.cube = pb.createMultiBody(
            p.cube_mass,
            cube_shape,
            basePosition=[cx, cy, half],
            baseOrientation=pb.getQuaternionFromEuler([0.0, 0.0, ct]),
            physicsClientId=cid,
        )

        # The palm: a free base at {e} without a collision shape; two prismatic finger links whose
        # frames sit at {e} (joint value 0), axes +y_e (left) and -y_e (right), pads offset so that
        # the inner face is at the joint value and the pad spans z_e in [-FINGER_LENGTH, 0].
        self.pad_half = np.array([FINGER_WIDTH / 2, FINGER_THICKNESS / 2, FINGER_LENGTH / 2])
        pads, offsets = [], []
        for sign in (1.0, -1.0):
            offset = [0.0, sign * FINGER_THICKNESS / 2, -FINGER_LENGTH / 2]
            offsets.append(offset)
            pads.append(
                pb.createCollisionShape(
                    pb.GEOM_BOX,
                    halfExtents=self.pad_half.tolist(),
                    collisionFramePosition=offset,
                    physicsClientId=cid,
                )
            )
        self.pad_offsets = np.array(offsets)
        self.palm = pb.createMultiBody(
            baseMass=p.palm_mass,
            baseCollisionShapeIndex=-1,
            basePosition=[0.0, 0.0, 1.0],
            linkMasses=[p.finger_mass, p.finger_mass],
            linkCollisionShapeIndices=pads,
            linkVisualShapeIndices=[-1, -1],
            linkPositions=[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
            linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * 2,
            linkInertialFramePositions=offsets,
            linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * 2,
            linkParentIndices=[0, 0],
            linkJointTypes=[pb.JOINT_PRISMATIC, pb.JOINT_PRISMATIC],
            linkJointAxis=[[0.0, 1.0, 0.0], [0.0, -1.0, 0.0]],
            physicsClientId=cid,
        )
        # A heavy, round palm: contacts cannot turn or push it within a step.
        pb.changeDynamics(
            self.palm, -1, localInertiaDiagonal=[p.palm_mass * 0.01] * 3,
            linearDamping=0.0, angularDamping=0.0, physicsClientId=cid,
        )
        for link in (0, 1):
            pb.changeDynamics(
                self.palm, link, lateralFriction=mu_pad, spinningFriction=spin, rollingFriction=0.0,
                frictionAnchor=int(p.pad_floor_anchor), jointLowerLimit=FINGER_MIN, jointUpperLimit=FINGER_MAX,
                jointLimitForce=1e4, restitution=0.0, physicsClientId=cid,
            )
        pb.changeDynamics(
            self.cube, -1, lateralFriction=mu_cube, spinningFriction=spin, rollingFriction=0.0,
            frictionAnchor=int(p.friction_anchor), restitution=0.0, linearDamping=0.0, angularDamping=0.0,
            physicsClientId=cid,
        )
        pb.changeDynamics(
            self.floor, -1, lateralFriction=mu_floor, spinningFriction=spin, rollingFriction=0.0,
            frictionAnchor=int(p.pad_floor_anchor), restitution=0.0, physicsClientId=cid,
        )
        # Gear: the right finger's speed equals the left's (both positive = opening).
        self.gear = pb.createConstraint(
            self.palm, 0, self.palm, 1, pb.JOINT_GEAR, [0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0],
            physicsClientId=cid,
        )
        pb.changeConstraint(self.gear, gearRatio=-1.0, maxForce=1e4, erp=p.gear_erp, physicsClientId=cid)
        self._g_dt = GRAVITY * self.timestep
        self._kp = p.finger_gain * self.timestep  # Bullet's position gain is per step
        self._target = math.nan  # the finger target the motors have now
        self._palm = PalmPath()  # T_se of each step and of the next

    # -- lifecycle -------------------------------------------------------------------------------

    def close(self) -> None:
        """Disconnect the physics client (also done when the scene is garbage-collected)."""
        if not self._closed:
            self._closed = True
            try:
                self.pb.disconnect(physicsClientId=self.client)
            except Exception:  # noqa: BLE001 - interpreter shutdown
                pass

    def __del__(self) -> None:
        if hasattr(self, "_closed"):  # not when __init__ refused the task before connecting
            self.close()

    # -- writing ---------------------------------------------------------------------------------

    def reset(self, joints: npt.ArrayLike, finger: float) -> None:
        """The palm at the {e} of ``joints`` (``columns`` order), at rest; both fingers at ``finger`` [m]."""
        pb, cid = self.pb, self.client
        T = end_effector_pose(joints)
        self._palm.reset()
        pb.resetBasePositionAndOrientation(self.palm, T[:3, 3].tolist(), _quat(T), physicsClientId=cid)
        pb.resetBaseVelocity(self.palm, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=cid)
        for link in (0, 1):
            pb.resetJointState(self.palm, link, float(finger), 0.0, physicsClientId=cid)
        self._target = math.nan
        pb.performCollisionDetection(physicsClientId=cid)

    def step(self, joints: npt.ArrayLike, rates: npt.ArrayLike, target: float) -> None:
        """One physics step with the prescribed ``joints`` (``columns`` order) moving at ``rates``.

        The palm is put at T_se(joints) and given the velocity that carries it to
        T_se(joints + rates·dt) within the step; each finger's motor drives it towards ``target`` [m].
        """
        pb, cid, p, dt = self.pb, self.client, self.params, self.timestep
        T0, T1 = self._palm.poses(joints, rates, dt)
        # Bullet integrates semi-implicitly (v += g·dt, then x += v·dt, contacts solved on the new v):
        # starting the step g·dt faster upwards cancels gravity on the palm and its fingers exactly.
        v = [(T1[0][3] - T0[0][3]) / dt, (T1[1][3] - T0[1][3]) / dt, (T1[2][3] - T0[2][3]) / dt + self._g_dt]
        w = [c / dt for c in rotation_between(T0, T1)]
        pb.resetBasePositionAndOrientation(self.palm, [T0[0][3], T0[1][3], T0[2][3]], _quat(T0), physicsClientId=cid)
        pb.resetBaseVelocity(self.palm, v, w, physicsClientId=cid)
        if target != self._target:
            # Bullet's position motor asks for the velocity gain·dt·(target - q)/dt = gain·(target - q)
            # (velocity gain 1, target velocity 0), within the force limit.
            self._target = target
            pb.setJointMotorControlArray(
                self.palm, [0, 1], pb.POSITION_CONTROL, targetPositions=[target, target],
                forces=[p.grip_force, p.grip_force], positionGains=[self._kp, self._kp],
                velocityGains=[1.0, 1.0], physicsClientId=cid,
            )
        pb.stepSimulation(physicsClientId=cid)

    # -- reading ---------------------------------------------------------------------------------

    def finger_position(self) -> float:
        """The left finger's position now [m from {e}]: where a new gripper ramp starts."""
        return self.fingers()[0][0]

    def observe(self) -> Observation:
        """The state now, read from the engine: one physics step after the state the last step was
        given (the palm has moved with its velocity), the cube and the palm at the same instant, and
        the contacts the last step's collision detection found."""
        cube_pos, cube_rot = self.cube_pose()
        T = self.ee_pose()
        (ql, vl), (qr, vr) = self.fingers()
        return Observation(
            cube_pos=cube_pos,
            cube_rot=cube_rot,
            ee_pos=T[:3, 3],
            ee_rot=T[:3, :3],
            fingers=np.array([ql, qr]),
            finger_speeds=np.array([vl, vr]),
            pad_clearance=self.pad_clearance(),
            contacts=dict(zip(CONTACTS, self.contacts(), strict=True)),
        )

    def refresh(self) -> None:
        """Run Bullet's collision detection on the current state (the contacts of ``observe``)."""
        self.pb.performCollisionDetection(physicsClientId=self.client)

    def cube_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(centre [m], R_sc) of the cube."""
        pos, quat = self.pb.getBasePositionAndOrientation(self.cube, physicsClientId=self.client)
        R = np.array(self.pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        return np.array(pos), R

    def cube_velocity(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(linear [m/s], angular [rad/s]) velocity of the cube, world frame."""
        v, w = self.pb.getBaseVelocity(self.cube, physicsClientId=self.client)
        return np.array(v), np.array(w)

    def ee_pose(self) -> NDArray[np.float64]:
        """T_se of the palm frame {e} (4×4) as the engine has it now."""
        pos, quat = self.pb.getBasePositionAndOrientation(self.palm, physicsClientId=self.client)
        T = np.eye(4)
        T[:3, :3] = np.array(self.pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        T[:3, 3] = pos
        return T

    def fingers(self) -> list[tuple[float, float]]:
        """[(position [m], velocity [m/s]) of the left finger, of the right]; + is opening."""
        states = self.pb.getJointStates(self.palm, [0, 1], physicsClientId=self.client)
        return [(float(s[0]), float(s[1])) for s in states]

    def pad_boxes(self) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """[(centre [m], R_s,pad)] of the left and right pads."""
        out = []
        for link in (0, 1):
            st = self.pb.getLinkState(self.palm, link, computeForwardKinematics=1, physicsClientId=self.client)
            R = np.array(self.pb.getMatrixFromQuaternion(st[5])).reshape(3, 3)
            out.append((np.array(st[4]) + R @ self.pad_offsets[link], R))
        return out

    def pad_clearance(self) -> float:
        """Height of the lowest finger-pad corner above the floor [m] (< 0: into it)."""
        return min(float(c[2] - np.abs(R[2]) @ self.pad_half) for c, R in self.pad_boxes())

    def contacts(self) -> tuple[bool, bool, bool]:
        """(both pads touch the cube, a pad touches the floor, the cube touches the floor).

        Bullet reports points within its contact margin as well; only points nearer than
        ``params.contact_distance`` count.
        """
        pb, cid, near = self.pb, self.client, self.params.contact_distance
        on_cube = {c[3] for c in pb.getContactPoints(self.palm, self.cube, physicsClientId=cid) if c[8] <= near}
        pad_floor = any(c[8] <= near for c in pb.getContactPoints(self.palm, self.floor, physicsClientId=cid))
        cube_floor = any(c[8] <= near for c in pb.getContactPoints(self.cube, self.floor, physicsClientId=cid))
        return {0, 1} <= on_cube, pad_floor, cube_floor


def _quat(m: Sequence[Sequence[float]] | NDArray[np.float64]) -> list[float]:
    """(x, y, z, w) unit quaternion of the rotation in the top-left 3×3 of ``m`` (Bullet's order)."""
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(m[2][1] - m[1][2]) / s, (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s, 0.25 * s]
    elif m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = 2.0 * math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2])
        q = [0.25 * s, (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s, (m[2][1] - m[1][2]) / s]
    elif m[1][1] > m[2][2]:
        s = 2.0 * math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2])
        q = [(m[0][1] + m[1][0]) / s, 0.25 * s, (m[1][2] + m[2][1]) / s, (m[0][2] - m[2][0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1])
        q = [(m[0][2] + m[2][0]) / s, (m[1][2] + m[2][1]) / s, 0.25 * s, (m[1][0] - m[0][1]) / s]
    n = math.sqrt(sum(v * v for v in q))
    return [float(v / n) for v in q]
