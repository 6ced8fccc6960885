"""The throw: after the pick, wind up, swing, let go mid-swing, stop — aimed with one speed.

A throw task picks the cube as usual (segments 1-4) and then, instead of carrying it to a goal,
throws it at ``[throw] target``.  The throw phase is planned in *configuration space*:

1. **wind-up**: a quintic move from the lift's end to the wind-up configuration — the chassis
   turned toward the target (and driven along the line to it when the target is nearer or farther
   than the swing reaches), the arm leaning back (``WINDUP_POSTURE``) — then ``WINDUP_HOLD`` s of stillness;
2. **swing**: J2 swings the arm forward while the chassis drives forward along its x axis, both with
   the speed profile ``swing_profile`` (sin² ramp-up, cruise, cos² ramp-down) scaled by ONE speed
   parameter ``s``;
3. **release**: the gripper column goes to 0 ``RELEASE_AFTER`` s into the cruise; the cube leaves
   the fingers 10-14 ms later (measured), while {e} moves at constant speed;
4. **stop**: the robot holds still while the gripper finishes opening.

Why aim with a speed and not with the release line: the release happens at a fixed line of the
swing, so everything about it (finger opening, creep of the cube in the grasp, separation delay) is
the same for every throw except for a smooth dependence on ``s``.  One CSV line more or less would
move the landing by 1-4 cm.  Because the swing is the same in the chassis frame at its start (the
*swing frame*), and the floor is the same everywhere, the landing point in that frame is a smooth
function ``L(s)`` of the speed alone: ``CALIBRATION`` holds it as measured in the MuJoCo replay
(``python code/benchmarks/calibrate_throw.py`` re-measures and prints the table).  Aiming is then
geometry: put the swing frame so that ``L(s)`` falls on the target.

Chassis lines come from odometry: every step's wheel increments are the exact inverse of
``next_state``'s constant-twist arc, so the planned configurations satisfy the CSV's odometry
check by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ..ballistics import GRAVITY, ballistic_landing
from ..inverse_kinematics import planar_arm_ik
from ..next_state import next_state_floats
from ..youbot import ARM_BASE_X, DT, F_PINV, GRIPPER_LINES, end_effector_poses, jacobian, lines_for

__all__ = [
    "WINDUP_POSTURE",
    "SWING_JOINT_RATES",
    "SWING_CHASSIS_SPEED",
    "SPEED_RANGE",
    "CALIBRATION",
    "GRAVITY",
    "ThrowPlan",
    "ThrowRangeError",
    "swing_profile",
    "chassis_step",
    "windup_configs",
    "swing_configs",
    "landing_in_swing_frame",
    "aim",
    "plan_throw_configs",
    "ballistic_landing",
    "predicted_landing",
    "to_swing_frame",
    "lift_end_config",
    "planned_rates",
]

#: Arm posture (J1..J5) at the end of the wind-up: the arm leans back, nearly straight, so J2 swings
#: {e} forward and up.  J3 = J4 = -0.3 stays 0.1 rad inside the default ≤ -0.2 limit; J2 = 1.1
#: leaves 0.1 rad to its 1.2 limit.  The capsule model gives 27.5 mm of clearance throughout.
WINDUP_POSTURE = (0.0, 1.1, -0.3, -0.3, 0.0)
#: Peak joint rates (J1..J5) [rad/s] of the swing at s = 1: J2 alone, forward (decreasing).  2.8, not
#: 3.0, so the controller's feedback has 0.2 rad/s of room below the default 3 rad/s limit.
SWING_JOINT_RATES = (0.0, -2.8, 0.0, 0.0, 0.0)
#: Peak forward chassis speed [m/s] of the swing at s = 1: 1.1 m/s = 23.2 rad/s of every wheel,
#: inside the default 25 rad/s.
SWING_CHASSIS_SPEED = 1.1
RAMP_UP = 0.3  # [s] sin² ramp from rest to the cruise speed
CRUISE = 0.2  # [s] constant speed
RELEASE_AFTER = 0.1  # [s] into the cruise, the gripper column goes to 0 (mid-cruise: {e} not accelerating)
RAMP_DOWN = 0.3  # [s] cos² ramp back to rest
WINDUP_HOLD = 0.3  # [s] still at the wind-up before the swing (the cube settles in the fingers)
STOP_LINES = GRIPPER_LINES  # lines still after the swing: the gripper finishes opening
#: Wind-up speeds: peak chassis speed [m/s], chassis turn rate [rad/s], arm joint rate [rad/s] of
#: the quintic move, and its shortest duration [s].  Slow, because the cube creeps in the fingers
#: under sustained acceleration (throw-findings: a 1.5 s wind-up let it creep 27 mm and drop).
WINDUP_SPEEDS = (0.3, 0.6, 1.0)
WINDUP_MIN_TIME = 3.0
#: The speed parameter's supported range: s = 0.55 flies ~0.53 m, s = 1.0 ~1.0 m (CALIBRATION).
SPEED_RANGE = (0.55, 1.0)
#: Farthest the chassis drives during the wind-up [m] to bring a near or far target into reach.
MAX_REPOSITION = 2.5
#: When the chassis has to drive anyway, it drives to where this speed reaches the target: a gentle
#: swing (the landing moves 1-3 mm between a 2 ms and a 1 ms physics step here, up to 6-7 mm at s = 1).
DRIVE_SPEED = 0.75

#: Landing point of the cube's centre at first floor contact, in the swing frame (the chassis frame
#: at the swing's start: x ahead, y left) [m], against s: measured in the MuJoCo replay (2 ms step,
#: default physics) of the default task's pick followed by a throw straight ahead (the chassis does not
#: drive), by ``python code/benchmarks/calibrate_throw.py``, which prints these rows.  Rows (s, x, y).
#: ``landing_in_swing_frame`` fits a cubic in s to each column (residuals ≤ 2 mm: docs/throw.md).
CALIBRATION: tuple[tuple[float, float, float], ...] = (
    (0.55, 0.7148, 0.0061),
    (0.60, 0.8004, 0.0069),
    (0.65, 0.8869, 0.0068),
    (0.70, 0.9737, 0.0059),
    (0.75, 1.0587, 0.0091),
    (0.80, 1.1426, 0.0088),
    (0.85, 1.2247, 0.0084),
    (0.90, 1.3047, 0.0081),
    (0.95, 1.3820, 0.0078),
    (1.00, 1.4571, 0.0087),
)


class ThrowRangeError(ValueError):
    """The target cannot be reached by the supported throws; ``str()`` says why."""


@dataclass(frozen=True)
class ThrowPlan:
    """The planned throw phase: configurations after the lift, and the choices behind them.

    ``configs`` (M, 13) are the lines after the lift's last line (φ, x, y, J1..J5, W1..W4, gripper);
    ``release`` indexes the first line of ``configs`` with the gripper column at 0.
    """

    configs: NDArray[np.float64]
    release: int
    speed: float  #: the speed parameter s
    swing_start: NDArray[np.float64]  #: (φ, x, y) of the chassis when the swing starts
    predicted_landing: NDArray[np.float64]  #: (x, y) from the calibration [m]
    windup_lines: int  #: lines of the quintic wind-up move
    hold_lines: int
    swing_lines: int  #: from the swing's start to the release line
    throw_lines: int  #: from the release line to the end of the ramp-down
    stop_lines: int


# --- the swing's speed profile -----------------------------------------------------------------


def swing_profile(t: float) -> float:
    """Speed factor in [0, 1] at time ``t`` [s] after the swing starts (0 before and after).

    Examples
    --------
    Halfway up the ramp, sin²(π/4):

    >>> round(swing_profile(RAMP_UP / 2), 12)
    0.5
    """
    if t <= 0.0:
        return 0.0
    if t < RAMP_UP:
        return math.sin(math.pi * t / (2.0 * RAMP_UP)) ** 2
    if t <= RAMP_UP + CRUISE:
        return 1.0
    t -= RAMP_UP + CRUISE
    if t < RAMP_DOWN:
        return math.cos(math.pi * t / (2.0 * RAMP_DOWN)) ** 2
    return 0.0


def _line_factor(i: int) -> float:
    """The profile's mean over line i of the swing (Simpson: exact for the cruise, ~1e-6 elsewhere)."""
    t0 = i * DT
    return (swing_profile(t0) + 4.0 * swing_profile(t0 + DT / 2) + swing_profile(t0 + DT)) / 6.0


SWING_LINES = lines_for(RAMP_UP + CRUISE + RAMP_DOWN)  # lines of the whole swing
RELEASE_LINE = lines_for(RAMP_UP + RELEASE_AFTER)  # swing line at which the gripper column is 0


# --- chassis motion by odometry ----------------------------------------------------------------



def chassis_step(q: npt.ArrayLike, q_next: npt.ArrayLike) -> list[float]:
    """Wheel-angle increments [rad] that move the chassis from ``q`` to ``q_next`` (φ, x, y) in one step.

    ``next_state`` moves the chassis by the exact arc of the constant body twist ``F Δθ``; this
    inverts that arc, so ``odometry(q, chassis_step(q, q_next)) == q_next`` to rounding.

    Examples
    --------
    All wheels one radian forward (r = 0.0475 m):

    >>> np.round(chassis_step([0, 0, 0], [0, 0.0475, 0]), 12)
    array([1., 1., 1., 1.])
    """
    phi, x, y = (float(v) for v in np.asarray(q, dtype=float)[:3])
    phi1, x1, y1 = (float(v) for v in np.asarray(q_next, dtype=float)[:3])
    wz = phi1 - phi
    c, s = math.cos(phi), math.sin(phi)
    bx, by = c * (x1 - x) + s * (y1 - y), -s * (x1 - x) + c * (y1 - y)  # displacement in {b}
    if abs(wz) < 1e-12:
        vx, vy = bx, by
    else:
        # next_state: (bx, by) = M (vx, vy) with M = [[sin w, cos w - 1], [1 - cos w, sin w]] / w
        sw, cw = math.sin(wz), math.cos(wz)
        det = (sw * sw + (1.0 - cw) ** 2) / (wz * wz)
        vx = (sw * bx + (1.0 - cw) * by) / wz / det
        vy = (-(1.0 - cw) * bx + sw * by) / wz / det
    return (F_PINV @ np.array([wz, vx, vy])).tolist()


def _quintic(tau: float) -> float:
    return tau**3 * (10.0 + tau * (-15.0 + 6.0 * tau))


def windup_lines(start: npt.ArrayLike, pose0: npt.ArrayLike, posture: npt.ArrayLike | None = None) -> int:
    """Lines of the quintic wind-up move: long enough for ``WINDUP_SPEEDS`` (a quintic peaks at 15/8)."""
    posture = WINDUP_POSTURE if posture is None else posture
    start = np.asarray(start, dtype=float)
    pose0 = np.asarray(pose0, dtype=float)
    v, w, a = WINDUP_SPEEDS
    dist = math.hypot(pose0[1] - start[1], pose0[2] - start[2])
    turn = abs(pose0[0] - start[0])
    arm = float(np.abs(np.asarray(posture, dtype=float) - start[3:8]).max())
    t = max(WINDUP_MIN_TIME, 1.875 * max(dist / v, turn / w, arm / a))
    return lines_for(t)


def windup_configs(
    start: npt.ArrayLike, pose0: npt.ArrayLike, n: int, posture: npt.ArrayLike | None = None
) -> list[list[float]]:
    """The wind-up move's ``n`` configurations (12 values each) after ``start`` (12 or 13 values).

    Chassis from (φ, x, y) of ``start`` to ``pose0`` and the arm from its angles to ``posture``, both
    along one quintic time scaling; wheels by ``chassis_step``, so odometry holds on every line.
    """
    posture = WINDUP_POSTURE if posture is None else posture
    cfg = [float(v) for v in np.asarray(start, dtype=float)[:12]]
    c0, c1 = np.array(cfg[:3]), np.asarray(pose0, dtype=float)
    a0, a1 = np.array(cfg[3:8]), np.asarray(posture, dtype=float)
    out = []
    for i in range(1, n + 1):
        s = _quintic(i / n)
        dw = chassis_step(cfg[:3], c0 + s * (c1 - c0))
        u = [d / DT for d in dw] + ((a0 + s * (a1 - a0) - np.array(cfg[3:8])) / DT).tolist()
        cfg = next_state_floats(cfg, u, DT, None)
        out.append(cfg)
    return out


def swing_configs(start: npt.ArrayLike, speed: float) -> list[list[float]]:
    """The swing's ``SWING_LINES`` configurations after ``start`` (the still wind-up configuration).

    Every line moves the arm by ``SWING_JOINT_RATES·s·f̄·Δt`` and the chassis forward along its own
    x axis by ``SWING_CHASSIS_SPEED·s·f̄·Δt`` (f̄: the profile's mean over the line).
    """
    cfg = [float(v) for v in np.asarray(start, dtype=float)[:12]]
    rates = np.asarray(SWING_JOINT_RATES) * speed
    wheel = (F_PINV @ np.array([0.0, SWING_CHASSIS_SPEED * speed, 0.0])).tolist()
    out = []
    for i in range(SWING_LINES):
        f = _line_factor(i)
        u = [f * v for v in wheel] + (f * rates).tolist()
        cfg = next_state_floats(cfg, u, DT, None)
        out.append(cfg)
    return out


# --- calibration and aiming --------------------------------------------------------------------


def _fit() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    table = np.array(CALIBRATION, dtype=float)
    return np.polyfit(table[:, 0], table[:, 1], 3), np.polyfit(table[:, 0], table[:, 2], 3)


def landing_in_swing_frame(speed: float) -> NDArray[np.float64]:
    """Landing point (x ahead, y left) [m] in the swing frame for speed ``s``: cubic fits of ``CALIBRATION``.

    Parameters
    ----------
    speed : float
        The swing's speed parameter s, in ``SPEED_RANGE``.

    Returns
    -------
    NDArray[np.float64], shape (2,)
        The landing point's (x ahead, y left) in the swing frame [m].

    Examples
    --------
    The fastest swing lands about 1.46 m ahead (the calibration table's last row: 1.4571, 0.0087):

    >>> landing_in_swing_frame(1.0).round(3)
    array([1.457, 0.008])
    """
    cx, cy = _fit()
    return np.array([np.polyval(cx, speed), np.polyval(cy, speed)])


def to_swing_frame(point: npt.ArrayLike, swing_start: npt.ArrayLike) -> NDArray[np.float64]:
    """A floor point (x, y) in the swing frame of the chassis pose ``swing_start`` (φ, x, y)."""
    phi, x, y = (float(v) for v in swing_start)
    dx, dy = float(point[0]) - x, float(point[1]) - y
    c, s = math.cos(phi), math.sin(phi)
    return np.array([c * dx + s * dy, -s * dx + c * dy])


def _reach(speed: float) -> float:
    return float(np.hypot(*landing_in_swing_frame(speed)))


def _speed_for_reach(distance: float) -> float:
    """The s in SPEED_RANGE whose landing lies ``distance`` from the swing start (reach rises with s)."""
    lo, hi = SPEED_RANGE
    for _ in range(60):  # bisection to ~1e-18 of s
        mid = 0.5 * (lo + hi)
        if _reach(mid) < distance:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def aim(target: npt.ArrayLike, chassis: npt.ArrayLike) -> tuple[float, NDArray[np.float64]]:
    """Speed s and swing-start chassis pose (φ0, x0, y0) that land the cube on ``target``.

    ``chassis`` is (φ, x, y) at the end of the lift.  When the target lies within the swing's reach
    of it, the chassis only turns; otherwise it drives along the line to the target to where the
    gentle ``DRIVE_SPEED`` reaches it (at most ``MAX_REPOSITION``).  φ0 is wrapped to the turn of
    least magnitude.  Raises ``ThrowRangeError`` when the target needs more driving than that.
    """
    tx, ty = (float(v) for v in target)
    phi, x, y = (float(v) for v in chassis)
    near, far = _reach(SPEED_RANGE[0]), _reach(SPEED_RANGE[1])
    dx, dy = tx - x, ty - y
    d = math.hypot(dx, dy)
    ux, uy = (dx / d, dy / d) if d > 1e-9 else (math.cos(phi), math.sin(phi))
    # (1 µm of slack: a target placed exactly at an end of the reach stays a throw without driving)
    reach = min(max(d, near), far) if near - 1e-6 <= d <= far + 1e-6 else _reach(DRIVE_SPEED)
    drive = abs(d - reach)
    if drive > MAX_REPOSITION:
        raise ThrowRangeError(
            f"the target is {d:.2f} m from where the lift ends: out of range (the swing reaches "
            f"{near:.2f}-{far:.2f} m and the chassis drives at most {MAX_REPOSITION:.1f} m to bring a "
            f"target to {_reach(DRIVE_SPEED):.2f} m)"
        )
    speed = _speed_for_reach(reach)
    x0, y0 = tx - reach * ux, ty - reach * uy
    L = landing_in_swing_frame(speed)
    phi0 = math.atan2(uy, ux) - math.atan2(L[1], L[0])
    phi0 = phi + math.remainder(phi0 - phi, 2.0 * math.pi)
    return speed, np.array([phi0, x0, y0])


def plan_throw_configs(
    lift_end: npt.ArrayLike, target: npt.ArrayLike, speed: float | None = None,
    swing_start: npt.ArrayLike | None = None,
) -> ThrowPlan:
    """The throw phase after the configuration ``lift_end`` (12-13 values): aimed at ``target``.

    ``speed`` and ``swing_start`` override the aim (calibration runs use them).
    """
    lift_end = np.asarray(lift_end, dtype=float)
    if speed is None or swing_start is None:
        s, pose0 = aim(target, lift_end[:3])
        speed = s if speed is None else float(speed)
        swing_start = pose0 if swing_start is None else swing_start
    pose0 = np.asarray(swing_start, dtype=float)
    n_w = windup_lines(lift_end, pose0)
    wind = windup_configs(lift_end, pose0, n_w)
    hold = [wind[-1]] * lines_for(WINDUP_HOLD)
    swing = swing_configs(wind[-1], float(speed))
    stop = [swing[-1]] * STOP_LINES
    lines = wind + hold + swing + stop
    C = np.empty((len(lines), 13))
    C[:, :12] = lines
    release = len(wind) + len(hold) + RELEASE_LINE
    C[:release, 12] = 1.0
    C[release:, 12] = 0.0
    landing = np.full(2, np.nan)
    if CALIBRATION:
        L = landing_in_swing_frame(float(speed))
        c, s = math.cos(pose0[0]), math.sin(pose0[0])
        landing = pose0[1:3] + np.array([c * L[0] - s * L[1], s * L[0] + c * L[1]])
    return ThrowPlan(
        configs=C, release=release, speed=float(speed), swing_start=pose0, predicted_landing=landing,
        windup_lines=n_w, hold_lines=len(hold), swing_lines=RELEASE_LINE,
        throw_lines=SWING_LINES - RELEASE_LINE, stop_lines=STOP_LINES,
    )


# --- the configuration the throw starts from, and its feedforward ------------------------------


def lift_end_config(T_standoff: npt.ArrayLike, radius: float, pitch: float) -> NDArray[np.float64] | None:
    """A configuration (φ, x, y, J1..J5, wheels 0) whose {e} is ``T_standoff``, with J1 = 0.

    The arm reaches ``radius`` ahead of the J1 axis at the pitch ``pitch`` (the planner's nominal
    reach), the chassis faces the gripper's heading and stands behind it.  The control loop ends
    the lift near this configuration (the null-space term pulls it there); the throw phase is
    planned from it, and its configuration targets pull the rest of the way in the wind-up.
    Returns None when the arm cannot reach the standoff height at that radius.
    """
    T = np.asarray(T_standoff, dtype=float)
    z = T[:3, 2]
    psi = math.atan2(z[1], z[0])  # z_e leans forward along the arm's heading (pitch > 90°)
    a4 = -pitch
    c, s = math.cos(psi), math.sin(psi)
    # R_se = Rz(ψ) Ry(-a4) Rz(θ5)  =>  Rz(θ5) = Ry(a4) Rz(-ψ) R_se
    Rz_m = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    ca, sa = math.cos(a4), math.sin(a4)
    Ry = np.array([[ca, 0.0, sa], [0.0, 1.0, 0.0], [-sa, 0.0, ca]])
    R5 = Ry @ Rz_m @ T[:3, :3]
    theta5 = math.atan2(R5[1, 0], R5[0, 0])
    arm = planar_arm_ik(radius, float(T[2, 3]), pitch)
    if arm is None:
        return None
    reach = ARM_BASE_X + radius
    q = np.zeros(12)
    q[0:3] = (psi, T[0, 3] - reach * c, T[1, 3] - reach * s)
    q[3:8] = arm
    q[7] = theta5
    return q


def planned_rates(
    configs: npt.ArrayLike, midpoint: bool = False, before: npt.ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per step of a planned configuration path (N+1, ≥12): the 9 speeds (wheels, joints) and the twist.

    Returns ``(speeds (N, 9), twists (N, 6))`` with ``twist_i = J_e(q) speeds_i`` at the configuration
    the control loop evaluates J_e at: the step's start q_i, or with ``midpoint`` its predicted
    midpoint q_i + ½ speeds_(i-1) Δt, as ``control_step_floats`` does (speeds_(-1) = ``before``, the 9
    speeds of the step before the path, or 0).  Fed forward
    with the speeds as the null-space motion, the control loop's step then reproduces the planned
    step exactly (next_state is Euler in the joints and wheels, exact odometry in the chassis); the
    chord twist log(X_i⁻¹X_i+1)/Δt differs from it at second order, which the near-straight arm of
    the swing amplifies into chassis drift: 7 mm at s = 0.6, 5 cm and saturated speeds at s = 1.
    """
    C = np.asarray(configs, dtype=float)
    d = np.diff(C[:, :12], axis=0) / DT
    speeds = np.concatenate((d[:, 8:12], d[:, 3:8]), axis=1)
    at = C[:-1, :8].copy()
    if midpoint:
        at[1:, 3:8] += 0.5 * DT * speeds[:-1, 4:]
        if before is not None:
            at[0, 3:8] += 0.5 * DT * np.asarray(before, dtype=float)[4:9]
    twists = np.empty((len(speeds), 6))
    for i in range(len(speeds)):
        twists[i] = jacobian(at[i]) @ speeds[i]
    return speeds, twists


# --- ballistics --------------------------------------------------------------------------------


def predicted_landing(configs: npt.ArrayLike, release: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The kinematic prediction: the cube rigid at {e}, let go at line ``release`` with {e}'s velocity.

    Returns ((x, y) landing of the cube's centre, {e}'s velocity [m/s] over the release line).  It
    ignores the gripper's opening time and the cube's offset and spin in the fingers (the README
    gives its measured error).
    """
    C = np.asarray(configs, dtype=float)
    T = end_effector_poses(C[release - 1 : release + 1])
    v = (T[1, :3, 3] - T[0, :3, 3]) / DT
    return ballistic_landing(T[1, :3, 3], v), v
