"""The ODE stand-in for CoppeliaSim Scene 6: Scene 6's default engine, with CoppeliaSim's ODE defaults.

Built from the same sources as the other two scenes (``youbot.py``'s constants, the finger, cube and
floor geometry of ``scene.py``), with the same Scene 6 semantics, through ``odelib`` (the project's
ctypes layer over the system's ``libode``):

* the robot follows the CSV kinematically; the chassis and arm are not respondable in Scene 6, so
  only the *palm* at {e} is modelled: a kinematic body (``dBodySetKinematic``, no collision shape),
  put at the forward kinematics (``youbot.end_effector_pose``) of the prescribed configuration
  before every step and given the velocity that carries it to the next step's pose, as CoppeliaSim
  moves its non-dynamic shapes.  A kinematic body ignores gravity and contact forces.
* only the floor, the two finger pads and the cube collide (``dCollide`` on those five pairs).
* the fingers are 2 × 1 × 3.5 cm boxes on slider joints to the palm along ±y_e, each a joint motor
  (``dParamVel`` with ``dParamFMax``).  The left finger (+y_e) tracks the gripper's ramped target
  and the right one tracks the left one's position, as Scene 6's script drives its second gripper
  joint from its first; the follower is the stronger motor (``OdeParameters.follower_force_ratio``),
  which centres the cube between them (equal forces leave it floating, see docs/engines.md).
* the world: QuickStep with CoppeliaSim's iterations, ERP and CFM, its contact surface layer and
  maximum angular speed; contacts with the friction pyramid (``dContactApprox1``) and CoppeliaSim's
  soft ERP / CFM; QuickStep's random constraint order seeded per scene (``dRandSetSeed``), so a replay
  is the same in any process and in any order.

ODE ends the process on an internal error (``dError`` → ``exit(1)``, ``dDebug`` → ``abort()``), so
the class states ``isolated = True`` and ``core.replay`` runs an ODE replay in a child process
(``isolate.call_in_child``): a crash there is an ``EngineCrashed`` exception here.
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ..youbot import CUBE_SIZE, FINGER_LENGTH, pose_floats
from . import odelib
from .core import CONTACTS, FINGER_MAX, FINGER_MIN, FINGER_STILL, Observation, PalmPath, rotation_between
from .scene import FINGER_THICKNESS, FINGER_WIDTH

__all__ = ["ODE_HINT", "OdeBackend", "OdeParameters", "import_ode"]

ODE_HINT = odelib.ODE_HINT
GRAVITY = 9.81  # [m/s²]


def import_ode() -> odelib.Library:
    """The loaded ODE library, or ``MissingSimDependency`` naming what to install (``ODE_HINT``)."""
    return odelib.load()


@dataclass(frozen=True)
class OdeParameters:
    """Every number of the ODE scene; docs/engines.md gives each one's source.

    CoppeliaSim's ODE defaults where CoppeliaSim has one (its "precise" ODE settings and its joint
    and material defaults); this project's own choice where Scene 6's scene file would decide (the
    finger masses and force limits, the follower's force ratio).  Friction values are *pair* values:
    CoppeliaSim multiplies its two materials' coefficients, so a pair value is what a contact uses.
    """

    cube_mass: float = 0.2  #: [kg] as in the other two scenes
    pad_cube_friction: float = 1.0  #: pair μ finger pad - cube
    cube_floor_friction: float = 0.7  #: pair μ cube - floor
    pad_floor_friction: float = 1.0  #: pair μ finger pad - floor
    friction_scale: float = 1.0  #: multiplies every pair μ (the margins' friction search)
    finger_mass: float = 0.05  #: [kg] each finger (this project's choice, as Bullet's)
    grip_force: float = 15.0  #: [N] force limit of the leading finger's motor (as Bullet's)
    follower_force_ratio: float = 2.0  #: the following finger's force limit is this × grip_force
    stroke_time: float = 0.6  #: [s] the finger target crosses the 2.5 cm stroke in this time
    finger_gain: float = 100.0  #: [1/s] motor velocity = gain × (target - position)
    limit_margin: float = 0.001  #: [m] the travel stops sit this far outside the ramp's 0.01-0.035 m
    quickstep: bool = True  #: QuickStep (iterative); False: dWorldStep (the big-matrix LCP)
    iterations: int = 100  #: QuickStep iterations a step (CoppeliaSim's "precise" ODE setting)
    erp: float = 0.6  #: world ERP (CoppeliaSim's ODE default; ODE's own is 0.2)
    cfm: float = 1e-5  #: world CFM (CoppeliaSim's ODE default)
    soft_erp: float = 0.2  #: contact ERP (CoppeliaSim's material default)
    soft_cfm: float = 0.0  #: contact CFM (CoppeliaSim's material default)
    approx1: bool = True  #: the friction pyramid (μ a coefficient); False: μ a force limit in N
    surface_layer: float = 2e-4  #: [m] contact surface layer (CoppeliaSim: 0.0002 × its scaling 1)
    max_angular_speed: float = 200.0  #: [rad/s] (CoppeliaSim's cap on every body)
    max_contacts: int = 64  #: contact points a pair (CoppeliaSim's material default)
    joint_cfm: float = 1e-5  #: slider CFM (CoppeliaSim's joint default)
    stop_erp: float = 0.6  #: slider stop ERP (CoppeliaSim's joint default)
    stop_cfm: float = 1e-5  #: slider stop CFM (CoppeliaSim's joint default)
    fudge_factor: float = 1.0  #: slider motor fudge factor (CoppeliaSim's joint default; ODE's too)
    seed: int = 0  #: QuickStep's random constraint order, seeded per scene
    auto_disable: bool = False  #: ODE puts resting bodies to sleep (CoppeliaSim: on, 10 samples averaged)

    @property
    def finger_speed(self) -> float:
        """[m/s] the ramp speed of the finger target (one finger): stroke / stroke_time."""
        return (FINGER_MAX - FINGER_MIN) / self.stroke_time

    def pair_friction(self) -> tuple[float, float, float]:
        """(pad-cube, cube-floor, pad-floor) μ, scaled."""
        s = self.friction_scale
        return s * self.pad_cube_friction, s * self.cube_floor_friction, s * self.pad_floor_friction


class OdeBackend:
    """The ODE scene of a task (``core.Backend``): floor, cube, and the kinematic palm with two fingers.

    Parameters
    ----------
    task : Task
        Supplies ``cube_initial`` (x, y, θ) [m, m, rad]: the cube is placed there, resting on the floor.
    timestep : float
        Physics step [s] (5 ms by default; 10 ms, Scene 6's simulation step, works too).
    params : OdeParameters, optional

    The prescribed joints are the CSV's first 8 columns ``(φ, x, y, J1..J5)`` (``columns``).  Each
    finger's position is its inner face's distance from {e} along ±y_e [m] (the opening is the sum).
    """

    name = "ode"
    columns = np.arange(8)
    min_substeps = 1  #: Scene 6's own 10 ms step is one ODE step a line
    default_timestep = 0.005  #: [s] CoppeliaSim's ODE step
    isolated = True  #: ODE may end its process: ``core.replay`` runs it in a child

    def __init__(self, task: Any, *, timestep: float = 0.005, params: OdeParameters | None = None) -> None:
        if getattr(task, "obstacles", ()):
            raise ValueError("the ODE engine does not model obstacles yet: replay this task with engine='mujoco'")
        if params is not None and not isinstance(params, OdeParameters):
            raise ValueError(f"the ODE engine takes OdeParameters, not {type(params).__name__}")
        self.lib = lib = import_ode()
        self.params = p = params or OdeParameters()
        self.timestep = float(timestep)
        self.finger_speed = p.finger_speed
        #: Up to 5 ms the held fingers are still to FINGER_STILL a line after the close ends; at 10 ms
        #: (one step a line) the force-limited motors keep chattering at 2.5-9 mm/s on the default CSV.
        self.grasp_still_speed = FINGER_STILL if self.timestep <= 0.005 + 1e-12 else 0.01
        self._messages_at_start = lib.messages.count
        self._closed = False
        lib.dRandSetSeed(p.seed)
        self.world = w = lib.dWorldCreate()
        lib.dWorldSetGravity(w, 0.0, 0.0, -GRAVITY)
        lib.dWorldSetERP(w, p.erp)
        lib.dWorldSetCFM(w, p.cfm)
        lib.dWorldSetQuickStepNumIterations(w, p.iterations)
        lib.dWorldSetContactSurfaceLayer(w, p.surface_layer)
        lib.dWorldSetMaxAngularSpeed(w, p.max_angular_speed)
        if p.auto_disable:
            lib.dWorldSetAutoDisableFlag(w, 1)
            lib.dWorldSetAutoDisableAverageSamplesCount(w, 10)
        self._world_step = lib.dWorldQuickStep if p.quickstep else lib.dWorldStep
        self.group = lib.dJointGroupCreate(0)
        self._geoms: list[Any] = []  # the boxes (cube, left pad, right pad)

        self.floor = lib.dCreatePlane(None, 0.0, 0.0, 1.0, 0.0)
        half = CUBE_SIZE / 2.0
        self.cube = self._box_body(p.cube_mass, (CUBE_SIZE,) * 3)
        self.cube_geom = self._geoms[-1]
        cx, cy, ct = (float(v) for v in task.cube_initial)
        lib.dBodySetPosition(self.cube, cx, cy, half)
        c, s = math.cos(ct), math.sin(ct)
        lib.dBodySetRotation(self.cube, ctypes.byref(odelib.dMatrix3(c, -s, 0, 0, s, c, 0, 0, 0, 0, 1, 0)))

        # The palm at the origin, identity rotation; each finger body's origin is its pad's centre,
        # (0, ±(q + thickness/2), -length/2) in {e}, here at q = 0, where its slider reads 0.
        self.palm = lib.dBodyCreate(w)
        lib.dBodySetKinematic(self.palm)
        self.pad_half = np.array([FINGER_WIDTH / 2, FINGER_THICKNESS / 2, FINGER_LENGTH / 2])
        self.fingers_ = []  # (body, geom, slider) of the left (+y_e) and right (-y_e) finger
        for sign in (1.0, -1.0):
            body = self._box_body(p.finger_mass, tuple(2 * self.pad_half))
            lib.dBodySetPosition(body, 0.0, sign * FINGER_THICKNESS / 2, -FINGER_LENGTH / 2)
            slider = lib.dJointCreateSlider(w, None)
            lib.dJointAttach(slider, body, self.palm)  # position = axis · (finger - palm): + is opening
            lib.dJointSetSliderAxis(slider, 0.0, sign, 0.0)
            for param, value in (
                (odelib.PARAM_LO_STOP, FINGER_MIN - p.limit_margin),
                (odelib.PARAM_HI_STOP, FINGER_MAX + p.limit_margin),
                (odelib.PARAM_STOP_ERP, p.stop_erp),
                (odelib.PARAM_STOP_CFM, p.stop_cfm),
                (odelib.PARAM_CFM, p.joint_cfm),
                (odelib.PARAM_FUDGE, p.fudge_factor),
                (odelib.PARAM_FMAX, p.grip_force * (1.0 if sign > 0 else p.follower_force_ratio)),
            ):
                lib.dJointSetSliderParam(slider, param, value)
            self.fingers_.append((body, self._geoms[-1], slider))
        self.signs = (1.0, -1.0)

        # One contact array a pair, its surface written once (dCollide fills only the geometry).
        mu_pad_cube, mu_cube_floor, mu_pad_floor = p.pair_friction()
        (_, pad_l, _), (_, pad_r, _) = self.fingers_
        self._pairs = []  # (geom 1, geom 2, contact array, element addresses, geom-part address)
        for g1, g2, mu in ((pad_l, self.cube_geom, mu_pad_cube), (pad_r, self.cube_geom, mu_pad_cube),
                           (self.cube_geom, self.floor, mu_cube_floor), (pad_l, self.floor, mu_pad_floor),
                           (pad_r, self.floor, mu_pad_floor)):
            array = (odelib.dContact * p.max_contacts)()
            for contact in array:
                sf = contact.surface
                sf.mode = odelib.CONTACT_BOUNCE | odelib.CONTACT_SOFT_ERP | odelib.CONTACT_SOFT_CFM | (
                    odelib.CONTACT_APPROX1 if p.approx1 else 0)
                sf.mu, sf.mu2, sf.bounce, sf.bounce_vel = mu, mu, 0.0, 0.0
                sf.soft_erp, sf.soft_cfm = p.soft_erp, p.soft_cfm
            base, size = ctypes.addressof(array), ctypes.sizeof(odelib.dContact)
            self._pairs.append((g1, g2, array, [base + k * size for k in range(p.max_contacts)],
                                base + odelib.dContact.geom.offset))
        self._bodies = {self.cube_geom: self.cube, pad_l: self.fingers_[0][0], pad_r: self.fingers_[1][0],
                        self.floor: None}
        self._touching = [0, 0, 0, 0, 0]  # contact points of each pair at the last collision pass

        # Views of the bodies' state (ODE keeps these arrays in place for the body's life).
        view = odelib.as_array
        self._cube_pos, self._cube_rot = view(lib.dBodyGetPosition(self.cube), 3), view(
            lib.dBodyGetRotation(self.cube), 12)
        self._cube_v, self._cube_w = view(lib.dBodyGetLinearVel(self.cube), 3), view(
            lib.dBodyGetAngularVel(self.cube), 3)
        self._palm_pos, self._palm_rot = view(lib.dBodyGetPosition(self.palm), 3), view(
            lib.dBodyGetRotation(self.palm), 12)
        self._finger_pos = [view(lib.dBodyGetPosition(b), 3) for b, _, _ in self.fingers_]
        self._finger_rot = [view(lib.dBodyGetRotation(b), 12) for b, _, _ in self.fingers_]
        self._R = odelib.dMatrix3()
        self._palm = PalmPath()  # T_se of each step and of the next

    def _box_body(self, mass: float, sides: tuple[float, ...]) -> Any:
        """A dynamic body with a box geom of ``sides`` [m] and ``mass`` [kg], its centre at the origin."""
        lib = self.lib
        body = lib.dBodyCreate(self.world)
        m = odelib.dMass()
        lib.dMassSetBoxTotal(ctypes.byref(m), mass, *sides)
        lib.dBodySetMass(body, ctypes.byref(m))
        geom = lib.dCreateBox(None, *sides)
        lib.dGeomSetBody(geom, body)
        self._geoms.append(geom)
        return body

    # -- lifecycle -------------------------------------------------------------------------------

    @property
    def messages(self) -> int:
        """ODE's non-fatal messages (e.g. LCP errors) since this scene was built: counted, not printed."""
        return self.lib.messages.count - self._messages_at_start

    def close(self) -> None:
        """Free the scene's ODE objects (also done when the scene is garbage-collected)."""
        if not self._closed:
            self._closed = True
            lib = self.lib
            lib.dJointGroupDestroy(self.group)
            for geom in [*self._geoms, self.floor]:
                lib.dGeomDestroy(geom)
            lib.dWorldDestroy(self.world)  # its bodies and joints with it

    def __del__(self) -> None:
        if hasattr(self, "_closed"):
            self.close()

    # -- writing ---------------------------------------------------------------------------------

    def _place_palm(self, T: Any, v: tuple[float, float, float], w: tuple[float, float, float]) -> None:
        lib, palm, R = self.lib, self.palm, self._R
        (r00, r01, r02, x), (r10, r11, r12, y), (r20, r21, r22, z) = T[:3]
        R[:] = (r00, r01, r02, 0.0, r10, r11, r12, 0.0, r20, r21, r22, 0.0)
        lib.dBodySetPosition(palm, x, y, z)
        lib.dBodySetRotation(palm, R)
        lib.dBodySetLinearVel(palm, *v)
        lib.dBodySetAngularVel(palm, *w)

    def reset(self, joints: npt.ArrayLike, finger: float) -> None:
        """The palm at the {e} of ``joints`` (``columns`` order), at rest; both fingers at ``finger`` [m]."""
        lib = self.lib
        T = pose_floats(np.asarray(joints, dtype=float)[:8].tolist())
        self._palm.reset()
        self._place_palm(T, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        Tm = np.array(T)
        for (body, _, _), sign in zip(self.fingers_, self.signs, strict=True):
            c = Tm @ np.array([0.0, sign * (finger + FINGER_THICKNESS / 2), -FINGER_LENGTH / 2, 1.0])
            lib.dBodySetPosition(body, *c.tolist())
            lib.dBodySetRotation(body, self._R)
            lib.dBodySetLinearVel(body, 0.0, 0.0, 0.0)
            lib.dBodySetAngularVel(body, 0.0, 0.0, 0.0)
        self._collide(create=False)

    def step(self, joints: npt.ArrayLike, rates: npt.ArrayLike, target: float) -> None:
        """One physics step with the prescribed ``joints`` (``columns`` order) moving at ``rates``.

        The palm is put at T_se(joints) with the velocity that carries it to T_se(joints + rates·dt)
        within the step; the left finger's motor drives it towards ``target`` [m], the right one's
        towards the left finger's position.
        """
        lib, p, dt = self.lib, self.params, self.timestep
        T0, T1 = self._palm.poses(joints, rates, dt)
        v = ((T1[0][3] - T0[0][3]) / dt, (T1[1][3] - T0[1][3]) / dt, (T1[2][3] - T0[2][3]) / dt)
        wx, wy, wz = rotation_between(T0, T1)
        self._place_palm(T0, v, (wx / dt, wy / dt, wz / dt))
        (_, _, lead), (_, _, follow) = self.fingers_
        q_lead = lib.dJointGetSliderPosition(lead)
        lib.dJointSetSliderParam(lead, odelib.PARAM_VEL, p.finger_gain * (target - q_lead))
        lib.dJointSetSliderParam(follow, odelib.PARAM_VEL,
                                 p.finger_gain * (q_lead - lib.dJointGetSliderPosition(follow)))
        self._collide(create=True)
        self._world_step(self.world, dt)
        lib.dJointGroupEmpty(self.group)

    def _collide(self, create: bool) -> None:
        """Find the contacts of the five pairs (and, with ``create``, make their contact joints)."""
        lib, world, group, bodies = self.lib, self.world, self.group, self._bodies
        collide, make, attach = lib.dCollide, lib.dJointCreateContact, lib.dJointAttach
        flags, stride = self.params.max_contacts, ctypes.sizeof(odelib.dContact)
        touching = self._touching
        for k, (g1, g2, _, addresses, geom_part) in enumerate(self._pairs):
            n = collide(g1, g2, flags, geom_part, stride)
            touching[k] = n
            if create and n:
                b1, b2 = bodies[g1], bodies[g2]
                for a in addresses[:n]:
                    attach(make(world, group, a), b1, b2)

    # -- reading ---------------------------------------------------------------------------------

    def finger_position(self) -> float:
        """The leading (left) finger's position now [m from {e}]: where a new gripper ramp starts."""
        return float(self.lib.dJointGetSliderPosition(self.fingers_[0][2]))

    def fingers(self) -> list[tuple[float, float]]:
        """[(position [m], velocity [m/s]) of the left finger, of the right]; + is opening."""
        lib = self.lib
        return [(float(lib.dJointGetSliderPosition(j)), float(lib.dJointGetSliderPositionRate(j)))
                for _, _, j in self.fingers_]

    def observe(self) -> Observation:
        """The state now: one physics step after the state the last step was given (the palm has
        moved with its velocity), and the contacts the last step's collision pass found."""
        (ql, vl), (qr, vr) = self.fingers()
        t = self._touching
        return Observation(
            cube_pos=self._cube_pos,
            cube_rot=self._cube_rot.reshape(3, 4)[:, :3],
            ee_pos=self._palm_pos,
            ee_rot=self._palm_rot.reshape(3, 4)[:, :3],
            fingers=np.array([ql, qr]),
            finger_speeds=np.array([vl, vr]),
            pad_clearance=self.pad_clearance(),
            contacts=dict(zip(CONTACTS, (bool(t[0] and t[1]), bool(t[3] or t[4]), bool(t[2])), strict=True)),
        )

    def refresh(self) -> None:
        """Find the contacts of the current state (those ``observe`` reports)."""
        self._collide(create=False)

    def cube_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(centre [m], R_sc) of the cube (copies)."""
        return self._cube_pos.copy(), self._cube_rot.reshape(3, 4)[:, :3].copy()

    def cube_velocity(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(linear [m/s], angular [rad/s]) velocity of the cube, world frame."""
        return self._cube_v.copy(), self._cube_w.copy()

    def ee_pose(self) -> NDArray[np.float64]:
        """T_se of the palm frame {e} (4×4) as the engine has it now."""
        T = np.eye(4)
        T[:3, :3] = self._palm_rot.reshape(3, 4)[:, :3]
        T[:3, 3] = self._palm_pos
        return T

    def pad_boxes(self) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """[(centre [m], R_s,pad)] of the left and right pads."""
        return [(pos.copy(), rot.reshape(3, 4)[:, :3].copy()) for pos, rot in zip(self._finger_pos, self._finger_rot)]

    def pad_clearance(self) -> float:
        """Height of the lowest finger-pad corner above the floor [m] (< 0: into it)."""
        hx, hy, hz = self.pad_half.tolist()
        low = math.inf
        for pos, rot in zip(self._finger_pos, self._finger_rot):
            z, r8, r9, r10 = float(pos[2]), float(rot[8]), float(rot[9]), float(rot[10])
            low = min(low, z - (abs(r8) * hx + abs(r9) * hy + abs(r10) * hz))
        return low

