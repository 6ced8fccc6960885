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

# --- chassis -----------------------------------------------------------------------------------
r = 0.0475  # [m] wheel radius
l = 0.235  # [m] half the front-back distance between the wheels (2l = 0.47)  # noqa: E741
w = 0.15  # [m] half the side-to-side distance between the wheels (2w = 0.3)
CHASSIS_HEIGHT = 0.0963  # [m] height of {b} above the floor

#: F maps wheel speeds u (W1..W4) to the chassis body twist (ω_bz, v_bx, v_by): V_b = F u.
#: Wheel 1 front-left, 2 front-right, 3 rear-right, 4 rear-left; free-sliding angles ∓45°.
F = (r / 4.0) * np.array(
    [
        [-1.0 / (l + w), 1.0 / (l + w), 1.0 / (l + w), -1.0 / (l + w)],
        [1.0, 1.0, 1.0, 1.0],
        [-1.0, 1.0, -1.0, 1.0],
    ]
)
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
ARM_BASE_X = T_b0[0, 3]  # [m] J1 axis ahead of {b}
ARM_BASE_Z = T_b0[2, 3]  # [m] {0} above {b}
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


class JointLimits(NamedTuple):
    """Lower and upper limits [rad] for J1..J5 (shape (5,) each)."""

    lower: NDArray[np.float64]
    upper: NDArray[np.float64]


#: Default arm joint limits (README "Joint limits and self-collision").  J3, J4 <= -0.2 keep the arm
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

    Example Input: ``chassis_pose([np.pi / 2, 1.0, 2.0])``
    Output: ``[[0, -1, 0, 1], [1, 0, 0, 2], [0, 0, 1, 0.0963], [0, 0, 0, 1]]``
    """
    phi, x, y = np.asarray(q, dtype=float)[:3].tolist()
    c, s = math.cos(phi), math.sin(phi)
    return np.array(
        [[c, -s, 0.0, x], [s, c, 0.0, y], [0.0, 0.0, 1.0, CHASSIS_HEIGHT], [0.0, 0.0, 0.0, 1.0]]
    )


_R4 = r / 4.0  # F's wheel-speed-to-velocity factor
_R4G = r / (4.0 * (l + w))  # F's wheel-speed-to-yaw-rate factor


def kinematics_rows(c: list[float]) -> tuple[list[list[float]], list[float]]:
    """The kernel of ``end_effector_pose`` and ``pose_and_jacobian`` on plain floats.

    ``c`` holds at least ``(φ, x, y, J1..J5)``.  Returns the top three rows of T_se (3×4) as nested
    lists and J_e (6×9) as a flat row-major list of 54.  The control loop calls this directly; it is
    scalar arithmetic because a dozen small numpy calls would cost more than all of it.

    Joints 2-4 are parallel, so the arm is a yaw J1, a planar pitch chain and a roll J5.  The Jacobian
    columns are ``(ω, ω × (p_e - q))`` of each axis, simplest in the arm-plane frame A = Rz(φ + θ1)
    (axes radial, tangential, up), rotated into {e} at the end.
    """
    phi, x, y, t1, t2, t3, t4, t5 = c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]
    a3 = t2 + t3
    a4 = a3 + t4
    s2, c2 = sin(t2), cos(t2)
    s3, c3 = sin(a3), cos(a3)
    s4, c4 = sin(a4), cos(a4)
    c1, s1 = cos(t1), sin(t1)
    c5, s5 = cos(t5), sin(t5)
    # Positive J2..J4 rotate about -y: a link at cumulative pitch a has (Δradial, Δz) = L(-sin a, cos a).
    # Offsets (dr, dz) from joints 4, 3, 2 to {e} in the arm plane:
    dr4, dz4 = -L4 * s4, L4 * c4
    dr3, dz3 = dr4 - L3 * s3, dz4 + L3 * c3
    dr2, dz2 = dr3 - L2 * s2, dz3 + L2 * c2
    radius = J2_OFFSET_X + dr2  # {e} ahead of the J1 axis
    height = J2_HEIGHT + dz2  # {e} above {0}

    # --- T_se = T_sb T_b0 T_0e with R_se = Rz(ψ) Ry(-a4) Rz(θ5), ψ = φ + θ1 ---
    psi = phi + t1
    cp, sp = cos(psi), sin(psi)
    m00, m01 = c4 * c5, -c4 * s5  # Ry(-a4) Rz(θ5), first row (third entry -s4); second row (s5, c5, 0)
    T = [
        [cp * m00 - sp * s5, cp * m01 - sp * c5, -cp * s4, x + ARM_BASE_X * cos(phi) + radius * cp],
        [sp * m00 + cp * s5, sp * m01 + cp * c5, -sp * s4, y + ARM_BASE_X * sin(phi) + radius * sp],
        [s4 * c5, -s4 * s5, c4, CHASSIS_HEIGHT + ARM_BASE_Z + height],
    ]

    # --- J_e ---
    # Chassis twist (ω_bz, v_bx, v_by) of {b}: in A, x_b = (c1, -s1, 0), y_b = (s1, c1, 0) and
    # p_e - p_b = (ARM_BASE_X c1 + radius, -ARM_BASE_X s1); ẑ × (dx, dy) = (-dy, dx).  With
    # F = (r/4)[[-g, g, g, -g], [1, 1, 1, 1], [-1, 1, -1, 1]], g = 1/(l+w), wheel j moves {e} by
    # ω = (0, 0, fw_j) and v = (vx_j, vy_j, 0) in A.
    dx, dy = ARM_BASE_X * c1 + radius, -ARM_BASE_X * s1
    q, gx, g = _R4 * (c1 - s1), _R4 * (c1 + s1), _R4G
    vx0, vx1, vx2, vx3 = dy * g + q, -dy * g + gx, -dy * g + q, dy * g + gx
    vy0, vy1, vy2, vy3 = -dx * g - gx, dx * g + q, dx * g - gx, -dx * g + q
    # A's axes in {e} (rows of R_Ae = Ry(-a4) Rz(θ5)): x_A, y_A, z_A.
    xa = (m00, m01, -s4)
    ya = (s5, c5, 0.0)
    za = (s4 * c5, -s4 * s5, c4)
    J = []
    for i in range(3):  # ω rows: wheels fw_j z_A, J1 z_A, J2..J4 -y_A, J5 z_e
        zi, yi = za[i], ya[i]
        J += (-g * zi, g * zi, g * zi, -g * zi, zi, -yi, -yi, -yi, 1.0 if i == 2 else 0.0)
    for i in range(3):  # v rows: wheels, J1 radius·y_A, J2..J4 (-dz x_A + dr z_A), J5 none
        xi, yi, zi = xa[i], ya[i], za[i]
        J += (vx0 * xi + vy0 * yi, vx1 * xi + vy1 * yi, vx2 * xi + vy2 * yi, vx3 * xi + vy3 * yi,
              radius * yi, dr2 * zi - dz2 * xi, dr3 * zi - dz3 * xi, dr4 * zi - dz4 * xi, 0.0)
    return T, J


def _config_list(config: npt.ArrayLike) -> list[float]:
    c = np.asarray(config, dtype=float).ravel()
    if c.shape[0] < 8:
        raise ValueError("a configuration needs at least (φ, x, y, J1..J5)")
    return c[:8].tolist()


def end_effector_pose(config: npt.ArrayLike) -> NDArray[np.float64]:
    """T_se of a configuration ``(φ, x, y, J1..J5, ...)`` (extra entries are ignored).

    Example Input: ``end_effector_pose([0, 0, 0, 0, 0, 0.2, -1.6, 0, 0, 0, 0, 0])``
    Output: ``[[0.170, 0, 0.985, 0.387], [0, 1, 0, 0], [-0.985, 0, 0.170, 0.570], [0, 0, 0, 1]]``
    """
    T, _ = kinematics_rows(_config_list(config))
    return np.array(T + [[0.0, 0.0, 0.0, 1.0]])


def pose_and_jacobian(config: npt.ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """T_se and the mobile-manipulator Jacobian J_e = [J_base | J_arm] (6×9, twists in {e}).

    Columns 0-3 map wheel speeds u, columns 4-8 arm joint speeds θ̇, to the end-effector body twist:
    ``V_e = J_e (u, θ̇)``.  J_arm equals modern_robotics' ``JacobianBody(B_LIST, θ)`` and J_base
    equals ``Ad(T_0e⁻¹ T_b0⁻¹) F6`` (tests compare both on random configurations).

    Example Input: ``pose_and_jacobian([0, 0, 0, 0, 0, 0.2, -1.6, 0, 0, 0, 0, 0])[1][:, :4]``
    (the wheel columns at the course's Milestone 3 configuration)
    Output::

        [[ 0.0304, -0.0304, -0.0304,  0.0304],    ω: the chassis yaw ∓r/(4(l+w)) about z_s,
         [ 0.    ,  0.    ,  0.    ,  0.    ],       seen from {e}
         [-0.0052,  0.0052,  0.0052, -0.0052],
         [ 0.0020,  0.0020,  0.0020,  0.0020],    v: forward drive r/4 = 0.011875 m/s along x_s,
         [-0.0238,  0.0238,  0.0001, -0.0001],       mostly along z_e here
         [ 0.0117,  0.0117,  0.0117,  0.0117]]
    """
    T, J = kinematics_rows(_config_list(config))
    return np.array(T + [[0.0, 0.0, 0.0, 1.0]]), np.array(J).reshape(6, 9)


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
    phi, x, y, t1, t5 = C[:, 0], C[:, 1], C[:, 2], C[:, 3], C[:, 7]
    chain = arm_plane(C[:, 3:7])
    s4, c4 = np.sin(chain["a4"]), np.cos(chain["a4"])
    radius, height = chain["rl"], chain["zl"]
    psi = phi + t1
    cp, sp = np.cos(psi), np.sin(psi)
    c5, s5 = np.cos(t5), np.sin(t5)
    m00, m01 = c4 * c5, -c4 * s5
    T = np.zeros((len(C), 4, 4))
    T[:, 0, 0], T[:, 0, 1], T[:, 0, 2] = cp * m00 - sp * s5, cp * m01 - sp * c5, -cp * s4
    T[:, 1, 0], T[:, 1, 1], T[:, 1, 2] = sp * m00 + cp * s5, sp * m01 + cp * c5, -sp * s4
    T[:, 2, 0], T[:, 2, 1], T[:, 2, 2] = s4 * c5, -s4 * s5, c4
    T[:, 0, 3] = x + ARM_BASE_X * np.cos(phi) + radius * cp
    T[:, 1, 3] = y + ARM_BASE_X * np.sin(phi) + radius * sp
    T[:, 2, 3] = CHASSIS_HEIGHT + ARM_BASE_Z + height
    T[:, 3, 3] = 1.0
    return T


def jacobian(config: npt.ArrayLike) -> NDArray[np.float64]:
    """The 6×9 Jacobian J_e = [J_base | J_arm] of ``pose_and_jacobian``."""
    return pose_and_jacobian(config)[1]


def test_joint_limits(
    theta: npt.ArrayLike, limits: JointLimits | None = DEFAULT_JOINT_LIMITS, tol: float = 0.0
) -> list[int]:
    """Indices (0..4 for J1..J5) of the arm joints outside ``limits`` (the course's testJointLimits).

    Example Input: ``test_joint_limits([0, 0, 0.1, -1.0, 0])``
    Output: ``[2]``  (J3 = 0.1 > -0.2)
    """
    if limits is None:
        return []
    th = np.asarray(theta, dtype=float)[:5]
    bad = (th < limits.lower - tol) | (th > limits.upper + tol)
    return [int(i) for i in np.flatnonzero(bad)]


test_joint_limits.__test__ = False  # a library function, not a pytest test
