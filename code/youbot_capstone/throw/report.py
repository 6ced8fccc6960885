"""The throw's lines in README.txt and log.txt: the plan, the release model, the replay's landing."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..youbot import DT
from .swing import (
    RELEASE_AFTER,
    SWING_CHASSIS_SPEED,
    SWING_JOINT_RATES,
    WINDUP_HOLD,
    WINDUP_POSTURE,
    to_swing_frame,
)

__all__ = ["check_sentence", "throw_lines", "replay_lines"]


def check_sentence(verdict: Any) -> str:
    """The kinematic check's sentence for a throw: grasp offsets and the release mid-air."""
    f = verdict.figures
    return (f"grasp {f['grasp_horizontal_mm']:.1f} mm / {f['grasp_vertical_mm']:.1f} mm from the grasp pose; "
            f"released at {f['release_speed_m_s']:.2f} m/s, the ballistic landing from {{e}}'s motion "
            f"{f['predicted_landing_error_mm']:.0f} mm from the target.")


def throw_lines(result: Any) -> list[str]:
    """What the planner chose for the throw phase (no physics)."""
    task, plan = result.task, result.plan
    P = plan.throw
    start = plan.segments[4].configs[0]
    turn = math.degrees(math.remainder(P.swing_start[0] - start[0], 2 * math.pi))
    drive = float(np.hypot(*(P.swing_start[1:3] - start[1:3])))
    release = plan.event_lines("open")[0]
    target = task.throw_target
    L = to_swing_frame(P.predicted_landing, P.swing_start)
    j2 = abs(SWING_JOINT_RATES[1]) * P.speed
    posture = ", ".join(f"{v:g}" for v in WINDUP_POSTURE[1:4])
    return [
        f"Throw at the target ({target[0]:.3f}, {target[1]:.3f}) m, planned in configuration space "
        "(docs/throw.md):",
        f"  wind-up {P.windup_lines * DT:.2f} s: the chassis turns {turn:+.1f}° and drives {drive:.2f} m to "
        f"(φ, x, y) = ({P.swing_start[0]:.3f}, {P.swing_start[1]:.3f}, {P.swing_start[2]:.3f}), the arm leans back "
        f"to J2, J3, J4 = {posture}; then {WINDUP_HOLD:g} s still",
        f"  swing: speed parameter s = {P.speed:.4f} — J2 forward at {j2:.2f} rad/s and the chassis forward at "
        f"{SWING_CHASSIS_SPEED * P.speed:.2f} m/s at the cruise; the gripper column goes to 0 at line {release} "
        f"({RELEASE_AFTER:g} s into the cruise), then both slow to a stop",
        f"  release model: the landing in the swing frame as a function of s, calibrated in the replay "
        f"(cubic fit): ({L[0]:.4f}, {L[1]:.4f}) m ahead/left of the swing's start -> predicted landing "
        f"({P.predicted_landing[0]:.4f}, {P.predicted_landing[1]:.4f})",
    ]


def replay_lines(rep: Any | None, missing: str | None = None) -> list[str]:
    """The physics replay's landing of a throw (or why it was not run)."""
    if rep is None:
        return [f"  physics replay: not run ({missing})"] if missing else []
    engine = rep.engine_label  # which engine judged: "MuJoCo", "Bullet", "ODE"
    if rep.landing_point is None:
        return [f"  physics replay ({engine}, {1000 * rep.timestep_s:g} ms step): FAILURE — " + "; ".join(rep.reasons)]
    x, y = rep.landing_point
    rx, ry = rep.rest_point
    lines = [
        f"  physics replay ({engine}, {1000 * rep.timestep_s:g} ms step): the cube first touches the floor at "
        f"({x:.4f}, {y:.4f}), {1000 * rep.landing_error_m:.1f} mm from the target, after "
        f"{rep.flight_distance_m:.3f} m of flight; it comes to rest at ({rx:.4f}, {ry:.4f})",
        "  verdict: " + ("SUCCESS (left the fingers in flight, flew ≥ 0.5 m, landed within 50 mm)" if rep.success
                         else "FAILURE — " + "; ".join(rep.reasons)),
    ]
    return lines
