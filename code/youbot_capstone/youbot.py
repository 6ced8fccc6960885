"""The KUKA youBot, once: geometry, limits, end-effector pose T_se and the 6×9 Jacobian J_e.

All numbers are the course page's (Modern Robotics Exercise 13.33).  Lengths in metres, angles in
radians.  A *configuration* is the 12-vector ``(φ, x, y, J1..J5, W1..W4)``; the CSV line appends the
gripper state as a 13th value.

The product-of-exponentials model (``T_sb(q) T_b0 M_0e exp([B1]θ1)...exp([B5]θ5)``) is the reference;
``end_effector_pose`` and ``pose_and_jacobian`` evaluate the same map in closed form, because joints
2-4 are parallel: the arm is a yaw (J1), a planar three-link pitch chain, and a roll (J5).  Tests compare
both against modern_robotics on random configurations (agreement ~1e-15).
"""

from __future__ import annotations

import math
from math import cos, sin
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .lie import rot_z

# --- chassis -----------------------------------------------------------------------------------
r = 0.0475  # [m] wheel radius
l = 0.235  # [m] half the front-back distance between the wheels (2l = 0.47)  # noqa: E741
w = 0.15  # [m] half the side-to-side distance between the wheels (2w = 0.3)
CHASSIS_HEIGHT = 0.0963  # [m] height of {b} above the floor

#: F's two distinct factors: a wheel radian per second drives the chassis r/4 m/s forward (or
#: sideways) and turns it r/(4(l+w)) rad/s.  Defined once; F, the odometry and the Jacobian use them.
WHEEL_TO_SPEED = r / 4.0  # [m/rad]
WHEEL_TO_YAW = r / (4.0 * (l + w))  # [rad/rad]

#: F maps wheel speeds u (W1..W4) to the chassis body twist (ω_bz, v_bx, v_by): V_b = F u.
#: Wheel 1 front-left, 2 front-right, 3 rear-right, 4 rear-left; free-sliding angles ∓45°.
F = np.array(
    [
        [-WHEEL_TO_YAW, WHEEL_TO_YAW, WHEEL_TO_YAW, -WHEEL_TO_YAW],
        [WHEEL_TO_SPEED] * 4,
        [-WHEEL_TO_SPEED, WHEEL_TO_SPEED, -WHEEL_TO_SPEED, WHEEL_TO_SPEED],
    ]
)
#: H(0) = F⁺ (Eq. 13.33 at the chassis): the wheel speeds that give the body twist (ω_bz, v_bx, v_by).
H0 = (1.0 / r) * np.array([[-(l + w), 1.0, -1.0], [l + w, 1.0, 1.0], [l + w, 1.0, -1.0], [-(l + w), 1.0, 1.0]])
#: F⁺, the one pseudoinverse of F everywhere: the control loop (as H0) and the planners
#: (``throw.swing``, ``obstacles.planner``) turn chassis motions into wheel speeds with it.
F_PINV = H0
#: F6 embeds F in a 6-vector twist (0, 0, ω_bz, v_bx, v_by, 0).
F6 = np.vstack((np.zeros((2, 4)), F, np.zeros((1, 4))))

# --- arm ---------------------------------------------------------------------------------------
#: {0} (arm base) in {b}.
T_b0 = np.array(
    [[1.0, 0.0, 0.0, 0.1662], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0026], [0.0, 0.0, 0.0, 1.0]]
)
#: {e} in {0} at the home configuration (all joint angles zero).
M_0e = np.array(
    [[1.0, 0.0, 0.0, 0.033], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.6546], [0.0, 0.0, 0.0, 1.0]]
)
#: Body screw axes B1..B5 (columns, (ω, v)) in {e} at home.
B_LIST = np.array(
    [
        [0.0, 0.0, 1.0, 0.0, 0.033, 0.0],
        [0.0, -1.0, 0.0, -0.5076, 0.0, 0.0],
        [0.0, -1.0, 0.0, -0.3526, 0.0, 0.0],
        [0.0, -1.0, 0.0, -0.2176, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
    ]
).T

# The same arm as a chain, read off B_LIST and M_0e (v = -ω × q for each axis):
ARM_BASE_X = float(T_b0[0, 3])  # [m] J1 axis ahead of {b} (a Python float: numpy scalars are slow)
ARM_BASE_Z = float(T_b0[2, 3])  # [m] {0} above {b}
_ARM_BASE_HEIGHT = CHASSIS_HEIGHT + ARM_BASE_Z  # [m] {0} above the floor (summed once, as T_se's z did)
J2_OFFSET_X = 0.033  # [m] J2 axis ahead of the J1 axis
J2_HEIGHT = 0.147  # [m] J2 axis above {0}   (0.6546 - 0.5076)
L2 = 0.155  # [m] J2 -> J3                  (0.5076 - 0.3526)
L3 = 0.135  # [m] J3 -> J4                  (0.3526 - 0.2176)
L4 = 0.2176  # [m] J4 -> {e} (J5 axis passes through {e})

# --- gripper and cube --------------------------------------------------------------------------
GRIPPER_MIN_OPENING = 0.02  # [m] d1,min
GRIPPER_MAX_OPENING = 0.07  # [m] d1,max
FINGER_LENGTH = 0.035  # [m] d2, interior length of the fingers
FINGER_BASE_TO_E = 0.043  # [m] d3, base of the fingers to {e}
GRIPPER_LINES = 63  # CSV lines a gripper change needs (0.625 s of travel, rounded up)
CUBE_SIZE = 0.05  # [m] edge of the cube
DT = 0.01  # [s] one CSV line

#: Default speed limits.  Wheels: 25 rad/s ≈ 1.2 m/s of rim speed; arm: 3 rad/s per joint.  The
#: default task's reference needs at most ~1.6 rad/s of any arm joint, so the limits bind only on
#: large initial errors.
MAX_WHEEL_SPEED = 25.0  # [rad/s]
MAX_JOINT_SPEED = 3.0  # [rad/s]


def cube_pose(xytheta: npt.ArrayLike) -> NDArray[np.float64]:
    """T_sc of a cube resting on the floor at ``(x, y, θ)``: its centre half an edge up.

    Example Input: ``cube_pose([0, -1, -np.pi / 2])``
    Output: ``[[0, 1, 0, 0], [-1, 0, 0, -1], [0, 0, 1, 0.025], [0, 0, 0, 1]]``
    """
    x, y, theta = (float(v) for v in xytheta)
    T = np.eye(4)
    T[:3, :3] = rot_z(theta)
    T[:3, 3] = (x, y, CUBE_SIZE / 2)
    return T


def lines_for(seconds: float) -> int:
    """CSV lines (of ``DT`` = 0.01 s) that cover ``seconds``: rounded up, after rounding away the last
    bits of the division (0.3 / 0.01 is 29.999999999999996: 30 lines, not 31).

    Example Input: ``lines_for(0.3)``, ``lines_for(0.301)``
    Output: ``30``, ``31``
    """
    return math.ceil(round(seconds / DT, 9))


class JointLimits(NamedTuple):
    """Lower and upper limits [rad] for J1..J5 (shape (5,) each)."""

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]


#: Default arm joint limits (docs/how-it-works.md, "Joint limits and self-collision").  J3, J4 <= -0.2 keep the arm
#: clear of the straight-arm singularity (the course's suggestion).  Each other bound lies inside the
#: interval in which that joint alone, the arm otherwise at the centre of the course's start box,
#: cannot bring the capsule model of ``collision.py`` into contact with the chassis or itself
#: (J1 any, J2 [-2.08, 2.11], J3 >= -2.20, J4 >= -2.36), and the box contains every posture the
#: controller used in the sweeps; J5 only rolls the gripper (±2.9: the real arm's cable stop).  No
#: box can exclude every colliding *combination* while allowing floor grasps, so ``check`` tests the
#: capsule model on every CSV line as well.
DEFAULT_JOINT_LIMITS = JointLimits(
    lower=np.array([-1.6, -1.2, -2.0, -1.9, -2.9]),
    upper=np.array([1.6, 1.2, -0.2, -0.2, 2.9]),
)


def chassis_pose(q: npt.ArrayLike) -> NDArray[np.float64]:
    """T_sb(q) for the chassis configuration q = (φ, x, y).

    Examples
    --------
    >>> chassis_pose([np.pi / 2, 1.0, 2.0]).round(4) + 0.0
    array([[ 0.    , -1.    ,  0.    ,  1.    ],
           [ 1.    ,  0.    ,  0.    ,  2.    ],
           [ 0.    ,  0.    ,  1.    ,  0.0963],
           [ 0.    ,  0.    ,  0.    ,  1.    ]])
    """
    phi, x, y = np.asarray(q, dtype=float)[:3].tolist()
    c, s = math.cos(phi), math.sin(phi)
    return np.array(
        [[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, CHASSIS_HEIGHT], [0.0, 0.0, 0.0, 1.0]]
    )


def _pose_rows(x, y, cphi, sphi, cpsi, spsi, c4, s4, c5, s5, radius, height):
    """The top three rows of T_se = T_sb T_b0 T_0e with R_se = Rz(ψ) Ry(-a4) Rz(θ5), ψ = φ + θ1.

    Plain arithmetic on the sines and cosines, so the same formula serves one configuration (floats)
    and many (numpy arrays, element-wise): ``radius`` is {e} ahead of the J1 axis, ``height`` above {0}.
    """
    m00, m01 = c4 * c5, -c4 * s5  # Ry(-a4) Rz(θ5), first row (third entry -s4); second row (s5, c5, 0)
    return (
        (cpsi * m00 - spsi * s5, cpsi * m01 - spsi * c5, -cpsi * s4, x + ARM_BASE_X * cphi + radius * cpsi),
        (spsi * m00 + cpsi * s5, spsi * m01 + cpsi * c5, -spsi * s4, y + ARM_BASE_X * sphi + radius * spsi),
        (s4 * c5, -s4 * s5, c4, _ARM_BASE_HEIGHT + height),
    )


def pose_floats(c: list[float]) -> tuple[tuple[float, ...], ...]:
    """The top three rows of T_se (3×4, nested tuples) for ``c`` = ``(φ, x, y, J1..J5, ...)``, on floats."""
    phi, x, y, t1, t2, t3, t4, t5 = c[:8]
    a3 = t2 + t3
    a4 = a3 + t4
    s4, c4 = sin(a4), cos(a4)
    psi = phi + t1
    # {e} ahead of the J1 axis and above J2 (positive J2..J4 pitch about -y: see arm_floats)
    radius = J2_OFFSET_X + (-L4 * s4 - L3 * sin(a3) - L2 * sin(t2))
    height = J2_HEIGHT + (L4 * c4 + L3 * cos(a3) + L2 * cos(t2))
    return _pose_rows(x, y, cos(phi), sin(phi), cos(psi), sin(psi), c4, s4, cos(t5), sin(t5), radius, height)


class ArmFrame(NamedTuple):
    """The 19 numbers that define the Jacobian of joint angles J1..J5 in the arm-plane frame
    A = Rz(φ + θ1) (axes radial, tangential, up; origin at {e}); they do not depend on the chassis.

    In A the Jacobian is sparse (``arm_frame_jacobian``): wheels ``(0, 0, ·, ·, ·, 0)``, J1
    ``(0, 0, 1, 0, radius, 0)``, Jk ``(0, -1, 0, -dz_k, 0, dr_k)``, J5 ``(xa2, 0, za2, 0, 0, 0)``; the
    control loop solves in A without ever forming J_e (``_control_kernels.speeds_floats``).

    The loop's kernel ``arm_floats`` returns the plain tuple of these fields in this order and the
    kernels unpack it under these names (a tuple subclass would cost the control step 4 %: its
    unpacking leaves CPython's fast path); ``arm_frame`` gives the named view.
    """

    xa0: float  #: x_A in {e} (the first row of R_Ae)
    xa1: float
    xa2: float  #: also J5's axis in A is (xa2, 0, za2)
    ya0: float  #: y_A in {e}: (ya0, ya1, 0)
    ya1: float
    za0: float  #: z_A in {e}
    za1: float
    za2: float
    dx: float  #: {e} relative to {b}, in A [m]
    dy: float
    c1: float  #: cos θ1
    s1: float  #: sin θ1
    radius: float  #: {e} ahead of the J1 axis [m]
    dr2: float  #: (radial, up) offset of {e} from joint 2 [m]
    dz2: float
    dr3: float  #: ... from joint 3
    dz3: float
    dr4: float  #: ... from joint 4
    dz4: float


def arm_frame(t1: float, t2: float, t3: float, t4: float, t5: float) -> ArmFrame:
    """The ``ArmFrame`` of joint angles J1..J5, its fields named."""
    return ArmFrame._make(arm_floats(t1, t2, t3, t4, t5))


def arm_floats(t1: float, t2: float, t3: float, t4: float, t5: float) -> tuple[float, ...]:
    """The ``ArmFrame`` of joint angles J1..J5 as the plain tuple of its 19 fields, in their order (the
    control loop's kernel).  Scalar arithmetic: a dozen small numpy calls would cost more than all of it."""
    a3 = t2 + t3
    a4 = a3 + t4
    s4, c4 = sin(a4), cos(a4)
    c1, s1 = cos(t1), sin(t1)
    c5, s5 = cos(t5), sin(t5)
    # Positive J2..J4 rotate about -y: a link at cumulative pitch a has (Δradial, Δz) = L(-sin a, cos a).
    # Offsets (dr, dz) from joints 4, 3, 2 to {e} in the arm plane:
    dr4, dz4 = -L4 * s4, L4 * c4
    dr3, dz3 = dr4 - L3 * sin(a3), dz4 + L3 * cos(a3)
    dr2, dz2 = dr3 - L2 * sin(t2), dz3 + L2 * cos(t2)
    radius = J2_OFFSET_X + dr2  # {e} ahead of the J1 axis
    # A's axes in {e} (rows of R_Ae = Ry(-a4) Rz(θ5)); p_e - p_b in A is (ARM_BASE_X c1 + radius, -ARM_BASE_X s1).
    c4c5 = c4 * c5
    return (c4c5, -c4 * s5, -s4, s5, c5, s4 * c5, -s4 * s5, c4, ARM_BASE_X * c1 + radius, -ARM_BASE_X * s1,
            c1, s1, radius, dr2, dz2, dr3, dz3, dr4, dz4)


def kinematics_floats(c: list[float]) -> tuple[tuple[tuple[float, ...], ...], tuple[float, ...]]:
    """``(pose_floats(c), arm_floats(J1..J5))``: T_se's top rows and the Jacobian's numbers of one
    configuration ``c`` = ``(φ, x, y, J1..J5, ...)``, the kernel of ``end_effector_pose`` and
    ``pose_and_jacobian``.  (The control loop evaluates the two at different joint angles: the pose
    at the step's start, the Jacobian at its midpoint.)"""
    return pose_floats(c), arm_floats(*c[3:8])


def chassis_frame_map(arm: ArmFrame) -> NDArray[np.float64]:
    """P (6×3): the end-effector twist in A caused by a chassis body twist (ω_bz, v_bx, v_by).

    x_b, y_b in A are (c1, -s1), (s1, c1) and ẑ × (dx, dy) = (-dy, dx); the wheel columns of the
    Jacobian in A are ``P F``.
    """
    dx, dy, c1, s1 = arm.dx, arm.dy, arm.c1, arm.s1
    return np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0],
                     [-dy, c1, s1], [dx, -s1, c1], [0.0, 0.0, 0.0]])


def arm_frame_jacobian(arm: ArmFrame) -> NDArray[np.float64]:
    """The 6×9 Jacobian with twists in the arm-plane frame A (see ``ArmFrame``)."""
    radius, dr2, dz2, dr3, dz3, dr4, dz4 = arm.radius, arm.dr2, arm.dz2, arm.dr3, arm.dz3, arm.dr4, arm.dz4
    J = np.zeros((6, 9))
    J[:, :4] = chassis_frame_map(arm) @ F
    J[2, 4], J[4, 4] = 1.0, radius
    for col, (dr, dz) in zip((5, 6, 7), ((dr2, dz2), (dr3, dz3), (dr4, dz4))):
        J[1, col], J[3, col], J[5, col] = -1.0, -dz, dr
    J[0, 8], J[2, 8] = arm.xa2, arm.za2
    return J


def _config_list(config: npt.ArrayLike) -> list[float]:
    c = np.asarray(config, dtype=float).ravel()
    if c.shape[0] < 8:
        raise ValueError("a configuration needs at least (φ, x, y, J1..J5)")
    return c[:8].tolist()


def end_effector_pose(config: npt.ArrayLike) -> NDArray[np.float64]:
    """T_se of a configuration ``(φ, x, y, J1..J5, ...)`` (extra entries are ignored).

    Parameters
    ----------
    config : array-like, shape (≥ 8,)
        ``(φ, x, y, J1..J5, ...)`` [rad, m, m, rad × 5].

    Returns
    -------
    NDArray[np.float64], shape (4, 4)

    Examples
    --------
    The configuration of the course's Milestone 3 test, and the page's X:

    >>> end_effector_pose([0, 0, 0, 0, 0, 0.2, -1.6, 0, 0, 0, 0, 0]).round(3) + 0.0
    array([[ 0.17 ,  0.   ,  0.985,  0.387],
           [ 0.   ,  1.   ,  0.   ,  0.   ],
           [-0.985,  0.   ,  0.17 ,  0.57 ],
           [ 0.   ,  0.   ,  0.   ,  1.   ]])
    """
    T = pose_floats(_config_list(config))
    return np.array([*T, (0.0, 0.0, 0.0, 1.0)])


def pose_and_jacobian(config: npt.ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """T_se and the mobile-manipulator Jacobian J_e = [J_base | J_arm] (6×9, twists in {e}).

    Columns 0-3 map wheel speeds u, columns 4-8 arm joint speeds θ̇, to the end-effector body twist:
    ``V_e = J_e (u, θ̇)``.  J_arm equals modern_robotics' ``JacobianBody(B_LIST, θ)`` and J_base
    equals ``Ad(T_0e⁻¹ T_b0⁻¹) F6`` (tests compare both on random configurations).  It is
    ``arm_frame_jacobian`` rotated from A into {e}.

    Examples
    --------
    The wheel columns at the course's Milestone 3 configuration: ω rows, the chassis yaw
    ∓r/(4(l+w)) about z_s seen from {e}; v rows, the forward drive r/4 = 0.011875 m/s along x_s,
    mostly along z_e here:

    >>> T, J = pose_and_jacobian([0, 0, 0, 0, 0, 0.2, -1.6, 0, 0, 0, 0, 0])
    >>> J.shape
    (6, 9)
    >>> J[:, :4].round(4) + 0.0
    array([[ 0.0304, -0.0304, -0.0304,  0.0304],
           [ 0.    ,  0.    ,  0.    ,  0.    ],
           [-0.0052,  0.0052,  0.0052, -0.0052],
           [ 0.002 ,  0.002 ,  0.002 ,  0.002 ],
           [-0.0238,  0.0238,  0.0001, -0.0001],
           [ 0.0117,  0.0117,  0.0117,  0.0117]])
    """
    T, floats = kinematics_floats(_config_list(config))
    arm = ArmFrame._make(floats)
    # rows: A's axes in {e}, so a vector in A maps to {e} by R_Aeᵀ
    R_Ae = np.array([(arm.xa0, arm.xa1, arm.xa2), (arm.ya0, arm.ya1, 0.0), (arm.za0, arm.za1, arm.za2)])
    J_A = arm_frame_jacobian(arm)
    J = np.vstack((R_Ae.T @ J_A[:3], R_Ae.T @ J_A[3:]))
    return np.array([*T, (0.0, 0.0, 0.0, 1.0)]), J


def arm_plane(theta: npt.ArrayLike, along_last: float = L4) -> dict[str, NDArray[np.float64]]:
    """The planar pitch chain of many arm configurations (N, ≥4 angles J1..J4), vectorised.

    Returns the radial distance ahead of the J1 axis and the height above {0} of J2, J3, J4 and of
    the point ``along_last`` beyond J4 on the last link ({e} by default), as ``r2, z2, ..., rl, zl``,
    and the last link's cumulative pitch ``a4`` (shape (N,) each).
    """
    th = np.atleast_2d(np.asarray(theta, dtype=float))
    t2, a3 = th[:, 1], th[:, 1] + th[:, 2]
    a4 = a3 + th[:, 3]
    r2, z2 = np.full_like(t2, J2_OFFSET_X), np.full_like(t2, J2_HEIGHT)
    r3, z3 = r2 - L2 * np.sin(t2), z2 + L2 * np.cos(t2)
    r4, z4 = r3 - L3 * np.sin(a3), z3 + L3 * np.cos(a3)
    rl, zl = r4 - along_last * np.sin(a4), z4 + along_last * np.cos(a4)
    return {"r2": r2, "z2": z2, "r3": r3, "z3": z3, "r4": r4, "z4": z4, "rl": rl, "zl": zl, "a4": a4}


def end_effector_poses(configs: npt.ArrayLike) -> NDArray[np.float64]:
    """T_se of many configurations at once: (N, ≥8) -> (N, 4, 4) (vectorised ``end_effector_pose``)."""
    C = np.asarray(configs, dtype=float)
    phi, psi, t5 = C[:, 0], C[:, 0] + C[:, 3], C[:, 7]
    chain = arm_plane(C[:, 3:7])
    rows = _pose_rows(C[:, 1], C[:, 2], np.cos(phi), np.sin(phi), np.cos(psi), np.sin(psi),
                      np.cos(chain["a4"]), np.sin(chain["a4"]), np.cos(t5), np.sin(t5), chain["rl"], chain["zl"])
    T = np.zeros((len(C), 4, 4))
    T[:, :3] = np.moveaxis(np.array(rows), 2, 0)
    T[:, 3, 3] = 1.0
    return T


def jacobian(config: npt.ArrayLike) -> NDArray[np.float64]:
    """The 6×9 Jacobian J_e = [J_base | J_arm] of ``pose_and_jacobian``."""
    return pose_and_jacobian(config)[1]


def outside_limits_floats(
    theta: list[float], lower: list[float], upper: list[float], speeds: list[float] | None = None, dt: float = 0.0
) -> list[int]:
    """J1..J5 (0..4) outside ``[lower, upper]``: the course's testJointLimits on plain floats.

    With ``speeds`` (θ̇1..θ̇5) the test is one Euler step ``dt`` ahead and counts only the joints that
    leave (or go further outside) their limits, i.e. whose speed points outward: the control loop's
    rule for zeroing a Jacobian column.
    """
    out = []
    for j in range(5):
        if speeds is None:
            if theta[j] < lower[j] or theta[j] > upper[j]:
                out.append(j)
            continue
        v = speeds[j]
        t = theta[j] + v * dt
        if (v < 0.0 and t < lower[j]) or (v > 0.0 and t > upper[j]):
            out.append(j)
    return out


def joints_outside_limits(
    theta: npt.ArrayLike, limits: JointLimits | None = DEFAULT_JOINT_LIMITS, tol: float = 0.0
) -> list[int]:
    """Indices (0..4 for J1..J5) of the arm joints outside ``limits`` (by more than ``tol``).

    The course's ``testJointLimits``: the control loop applies the same test to the configuration
    one step ahead and zeroes the Jacobian columns of the joints it finds moving outward.

    Examples
    --------
    J3 = 0.1 is above its upper limit, -0.2 (indices count from J1 = 0):

    >>> joints_outside_limits([0, 0, 0.1, -1.0, 0])
    [2]
    """
    if limits is None:
        return []
    th = np.asarray(theta, dtype=float)[:5].tolist()
    lower = (np.asarray(limits.lower, dtype=float) - tol).tolist()
    upper = (np.asarray(limits.upper, dtype=float) + tol).tolist()
    return outside_limits_floats(th, lower, upper)
