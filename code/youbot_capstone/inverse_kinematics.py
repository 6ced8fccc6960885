"""Closed-form inverse kinematics: a youBot configuration whose {e} is exactly a given T_se.

The course's feedforward test ("Testing feedforward control") starts the robot with {e} exactly at
the reference's first pose.  The youBot's map from (φ, x, y, J1..J5) to T_se factors as

    R_se = Rz(ψ) Ry(-a4) Rz(θ5),   ψ = φ + θ1,   a4 = θ2 + θ3 + θ4,

(a yaw of the arm plane, the pitch of the last link, a roll), and the position of {e} is the J1 axis
plus a planar three-link chain in the arm plane.  So a pose fixes ψ, a4 and θ5 from its rotation;
its position fixes, in the arm plane, the radius and height of {e}, which the planar chain reaches
with J2..J4 (elbow with J3 < 0).  With the chassis given, the radius follows from where the J1 axis
is (and {e} must lie in the arm's vertical plane, else there is no solution); with the chassis free,
θ1 = 0 and the radius is chosen where J2..J4 are farthest from their limits.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .errors import PlanningError
from .youbot import (
    ARM_BASE_X,
    ARM_BASE_Z,
    CHASSIS_HEIGHT,
    CUBE_SIZE,
    DEFAULT_JOINT_LIMITS,
    J2_HEIGHT,
    J2_OFFSET_X,
    L2,
    L3,
    L4,
    JointLimits,
    end_effector_pose,
)

__all__ = ["IKError", "configuration_for_pose", "planar_arm_ik", "nominal_posture"]

#: A pose whose z_e is this close to vertical (|horizontal part| below it) is treated as vertical:
#: its yaw ψ and roll θ5 then only matter through ψ + θ5 (or ψ - θ5).
_VERTICAL = 1e-9
#: {e} may be this far [m] out of the arm's vertical plane when the chassis is given (rounding only).
_PLANE_TOLERANCE = 1e-6
#: Radii [m] of {e} ahead of the J1 axis tried when the chassis is free (negative: {e} behind the
#: J1 axis, as when the gripper points up and back).
_RADII = np.arange(-0.30, 0.60, 0.0025)


class IKError(ValueError):
    """No configuration puts {e} at the pose (within the joint limits); ``str()`` says why."""


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _nearest_turns(theta: NDArray[np.float64], lim: JointLimits | None) -> NDArray[np.float64]:
    """J1, J4 and J5 shifted by whole turns to lie nearest the middle of their limits (same pose)."""
    out = theta.copy()
    for j in (0, 3, 4):
        centre = 0.0 if lim is None else 0.5 * (lim.lower[j] + lim.upper[j])
        out[j] = centre + _wrap(out[j] - centre)
    return out


def _yaw_pitch_roll(R: NDArray[np.float64], psi_hint: float | None) -> tuple[float, float, float]:
    """(ψ, a4, θ5) with R = Rz(ψ) Ry(-a4) Rz(θ5) and a4 ∈ [-π, 0] (the gripper faces outward)."""
    z = R[:, 2]
    horizontal = math.hypot(z[0], z[1])
    if horizontal > _VERTICAL:
        psi = math.atan2(z[1], z[0])  # z_e = (sin(pitch) cos ψ, sin(pitch) sin ψ, cos(pitch))
    elif psi_hint is not None:
        psi = psi_hint
    else:
        psi = math.atan2(R[1, 0], R[0, 0])  # z_e vertical: put the roll in ψ, θ5 = 0
    c, s = math.cos(psi), math.sin(psi)
    M = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ R  # Ry(-a4) Rz(θ5)
    theta5 = math.atan2(M[1, 0], M[1, 1])
    a4 = math.atan2(-M[0, 2], M[2, 2])
    return psi, a4, theta5


def configuration_for_pose(
    T_se: npt.ArrayLike,
    chassis: npt.ArrayLike | None = None,
    limits: JointLimits | None = DEFAULT_JOINT_LIMITS,
) -> NDArray[np.float64]:
    """A 13-vector configuration (wheels and gripper 0) whose end-effector pose is ``T_se``.

    Parameters
    ----------
    T_se : array-like, shape (4, 4)
        The pose of {e} to reach.
    chassis : array-like, shape (3,), optional
        ``(φ, x, y)`` of the chassis.  If omitted the chassis is solved too: it faces the gripper's
        direction (θ1 = 0) at the distance that keeps J2..J4 farthest from their limits.
    limits : JointLimits or None
        Joint limits the solution must respect (None: no limits; J3 < 0 still picks the elbow).

    Returns
    -------
    ndarray, shape (13,)

    Raises
    ------
    IKError
        If no configuration reaches the pose (out of reach, out of the arm's plane for the given
        chassis, or only outside the joint limits).

    Examples
    --------
    The course's T_se,initial: φ = 0, J1 = J5 = 0 and J2 + J3 + J4 = -π/2:

    >>> from youbot_capstone.youbot import end_effector_pose
    >>> T = [[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0.5], [0, 0, 0, 1]]
    >>> q = configuration_for_pose(T)
    >>> q[:8].round(4) + 0.0
    array([ 0.    , -0.4287,  0.    ,  0.    ,  0.4175, -1.0043, -0.984 ,  0.    ])
    >>> bool(np.abs(end_effector_pose(q) - T).max() < 1e-12)
    True
    """
    T = np.asarray(T_se, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise IKError("the pose must be a finite 4x4 transform")
    R, p = T[:3, :3], T[:3, 3]
    hint = None
    if chassis is not None:
        phi, x, y = (float(v) for v in np.asarray(chassis, dtype=float).reshape(3))
        axis = np.array([x + ARM_BASE_X * math.cos(phi), y + ARM_BASE_X * math.sin(phi)])
        d = p[:2] - axis
        if math.hypot(*d) > _PLANE_TOLERANCE:
            hint = math.atan2(d[1], d[0])
    lim = limits

    def margin(theta: NDArray[np.float64]) -> float:
        """Smallest distance of the joints to their limits [rad] (negative: outside)."""
        if lim is None:
            return math.inf
        return float(min(np.min(theta - lim.lower), np.min(lim.upper - theta)))

    psi0, a40, roll0 = _yaw_pitch_roll(R, hint)
    # The same rotation two ways: Rz(ψ) Ry(-a4) Rz(θ5) = Rz(ψ + π) Ry(a4) Rz(θ5 + π), i.e. the arm
    # plane turned by a half-turn with the last link pitched the other way (reaching back over).
    branches = [(psi0, a40, roll0), (_wrap(psi0 + math.pi), -a40, _wrap(roll0 + math.pi))]
    best, best_margin, reasons = None, -math.inf, []
    for psi, a4, theta5 in branches:
        u = np.array([math.cos(psi), math.sin(psi)])
        if chassis is not None:
            off_plane = abs(float(d[0] * u[1] - d[1] * u[0]))
            if off_plane > _PLANE_TOLERANCE:
                reasons.append(f"with the chassis at (φ, x, y) = ({phi:.4g}, {x:.4g}, {y:.4g}), {{e}} is "
                               f"{1000 * off_plane:.1f} mm out of the arm's vertical plane")
                continue
            radii = [float(d @ u)]
        else:
            radii = [float(v) for v in _RADII]
        for radius in radii:
            arm = planar_arm_ik(radius, float(p[2]), -a4)
            if arm is None:
                continue
            if chassis is not None:
                phi_c, xy = phi, (x, y)
                theta1 = _wrap(psi - phi)
            else:
                phi_c, theta1 = psi, 0.0
                xy = tuple(p[:2] - (ARM_BASE_X + radius) * u)
            theta = _nearest_turns(np.array([theta1, arm[1], arm[2], arm[3], theta5]), lim)
            m = margin(theta)
            if m > best_margin:
                best, best_margin = (phi_c, xy, theta), m
    if best is None:
        raise IKError(reasons[0] if len(reasons) == len(branches) else "{e} is out of the arm's reach"
                      + ("" if chassis is None else f" from the chassis at ({phi:.4g}, {x:.4g}, {y:.4g})"))
    phi, (x, y), theta = best
    if lim is not None and best_margin < 0.0:
        out = [j for j in range(5) if not lim.lower[j] <= theta[j] <= lim.upper[j]]
        names = ", ".join(f"J{j + 1} = {theta[j]:.3f} outside [{lim.lower[j]:g}, {lim.upper[j]:g}]" for j in out)
        raise IKError(f"every arm posture reaching {{e}} leaves the joint limits (the closest: {names})")
    config = np.concatenate(([phi, float(x), float(y)], theta, np.zeros(5)))
    reached = end_effector_pose(config)
    if np.abs(reached - T).max() > 1e-9:  # a pose the factorisation cannot represent exactly
        raise IKError("no configuration of the youBot has exactly this {e} pose")
    return config


# --- the planar arm chain, and the posture the null-space term pulls toward ---------------------------


def planar_arm_ik(radius: float, height: float, pitch: float) -> NDArray[np.float64] | None:
    """Arm angles (J1 = J5 = 0, elbow with J3 < 0) putting {e} at ``radius`` ahead of the J1 axis,
    ``height`` above the floor, with z_e pitched by ``pitch`` from straight up (π: pointing down).

    Returns None when the point is out of reach.

    Example Input: ``planar_arm_ik(0.28, 0.075, math.radians(165))``
    Output: ``[0, -0.607, -1.675, -0.598, 0]`` (the pitches sum to -165°)
    """
    a4 = -pitch  # cumulative pitch of the last link: z_e = (-sin a4, cos a4) in (radial, up)
    er = radius - J2_OFFSET_X
    ez = height - (CHASSIS_HEIGHT + ARM_BASE_Z + J2_HEIGHT)
    wr, wz = er + L4 * math.sin(a4), ez - L4 * math.cos(a4)  # the J4 axis
    c3 = (wr * wr + wz * wz - L2 * L2 - L3 * L3) / (2.0 * L2 * L3)
    if abs(c3) > 1.0:
        return None
    j3 = -math.acos(c3)
    A, B = L2 + L3 * math.cos(j3), L3 * math.sin(j3)
    j2 = math.atan2(-wr, wz) - math.atan2(B, A)
    return np.array([0.0, j2, j3, a4 - j2 - j3, 0.0])


def nominal_posture(
    pitch: float,
    grasp_height: float,
    standoff_height: float,
    limits: JointLimits | None = DEFAULT_JOINT_LIMITS,
) -> NDArray[np.float64]:
    """The arm posture the null-space term pulls toward: ready to grasp, far from the limits.

    {e} at the grasp pitch, halfway between the grasp and standoff heights, at the reach (distance
    ahead of J1) that maximises the smallest distance of J2..J4 to their limits at both the grasp
    and the standoff height.  The base then parks so that the cube lies at that reach.  Raises
    ``PlanningError`` (``trajectory.grasp_pitch``) when no reach keeps both postures within the limits.
    """
    key = None if limits is None else (tuple(np.asarray(limits.lower, float).tolist()),
                                       tuple(np.asarray(limits.upper, float).tolist()))
    return _nominal_posture(float(pitch), float(grasp_height), float(standoff_height), key).copy()


@functools.lru_cache(maxsize=64)
def _nominal_posture(pitch: float, grasp_height: float, standoff_height: float,
                     limits_key: tuple[tuple[float, ...], tuple[float, ...]] | None) -> NDArray[np.float64]:
    """``nominal_posture`` on hashable inputs, kept: a sweep's tasks share their arm settings."""
    limits = None if limits_key is None else JointLimits(np.array(limits_key[0]), np.array(limits_key[1]))
    lim = limits if limits is not None else DEFAULT_JOINT_LIMITS  # off: still choose away from them
    low = CUBE_SIZE / 2 + grasp_height
    high = low + standoff_height
    best, best_margin = None, -math.inf
    for radius in np.arange(0.12, 0.55, 0.0025):
        margin = math.inf
        for h in (low, high):
            th = planar_arm_ik(float(radius), h, pitch)
            if th is None:
                margin = -math.inf
                break
            margin = min(margin, float(np.min(th[1:4] - lim.lower[1:4])), float(np.min(lim.upper[1:4] - th[1:4])))
        if margin > best_margin:
            best, best_margin = float(radius), margin
    if best is None or (limits is not None and best_margin < 0.0):
        where = "within the joint limits" if limits is not None else "at all"
        raise PlanningError(
            "trajectory.grasp_pitch",
            f"at {math.degrees(pitch):.0f}° the arm cannot reach the grasp and standoff heights {where} "
            f"(best margin {best_margin:.2f} rad); pitches of 150-180° work with the default limits",
        )
    th = planar_arm_ik(best, 0.5 * (low + high), pitch)
    assert th is not None
    return th
