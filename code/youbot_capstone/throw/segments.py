"""The throw phase as plan segments: wind-up, swing, throw (the gripper opens), stop.

Each is a ``ConfigurationSegment``: a segment planned in configuration space.  Its reference poses
are the forward kinematics of the planned configurations, its feedforward twist is the planned
motion's own twist ``J_e(q_i) q̇_i`` (``swing.planned_rates``), and its configuration targets lead
the plan by ``1/g`` s along the planned velocity (g: the task's ``posture_gain``), so that the control
loop's null-space pull ``g (target − q)`` is exactly the planned speeds plus ``g`` times the tracking
error.  On the plan the one control kernel then reproduces the planned step to rounding (the
throw's configurations are consistent with next_state by construction), and off it the errors decay
at ``g``.  With the chord twist log(X_i⁻¹X_i+1)/Δt instead, the near-straight arm of the swing turned
the chord's second-order difference into chassis drift: 7 mm at s = 0.6, 5 cm and saturated speeds at s = 1.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ..trajectory_generator import Segment
from ..youbot import DT, F, arm_plane, end_effector_poses
from .swing import (
    RELEASE_LINE,
    SWING_LINES,
    ThrowPlan,
    ThrowRangeError,
    lift_end_config,
    plan_throw_configs,
    planned_rates,
)

__all__ = ["ConfigurationSegment", "THROW_KINDS", "throw_segments", "lead_targets", "plan_throw_phase"]

#: The kinds of the throw phase's segments, in order (they replace segments 5-8).
THROW_KINDS = ("windup", "swing", "throw", "stop")


@dataclass(frozen=True, kw_only=True, eq=False)
class ConfigurationSegment(Segment):
    """A segment planned in configuration space: ``configs`` (steps + 1, 12) from its start on.

    ``poses`` are their forward kinematics; ``twists`` the planned motion's twist per step.
    Only ``k = 1`` (one control step per CSV line) is supported.
    """

    configs: NDArray[np.float64]

    def poses(self, k: int = 1) -> NDArray[np.float64]:
        if k != 1:
            raise ValueError("a configuration-space segment needs trajectory.k = 1")
        return end_effector_poses(self.configs[1:])

    def twists(self, k: int = 1, midpoint: bool = False, before: NDArray[np.float64] | None = None
               ) -> NDArray[np.float64]:
        """The feedforward twist of each step, (steps, 6): ``J_e(q) q̇_i`` of the plan, J_e at the
        step's start or (``midpoint``) its predicted midpoint (``swing.planned_rates``; ``before``: the
        9 speeds of the step before the segment)."""
        if k != 1:
            raise ValueError("a configuration-space segment needs trajectory.k = 1")
        return planned_rates(self.configs, midpoint, before)[1]

    def last_speeds(self) -> NDArray[np.float64]:
        """The 9 planned speeds (wheels, joints) of the segment's last step."""
        d = (self.configs[-1, :12] - self.configs[-2, :12]) / DT
        return np.concatenate((d[8:12], d[3:8]))


def lead_targets(configs: npt.ArrayLike, gain: float) -> NDArray[np.float64]:
    """Configuration targets (steps, 8) for the steps of ``configs`` (steps + 1, 12): q_i + q̇_i / g.

    The chassis part leads along the planned body twist ``F Δθ_wheels`` rotated into {s} at the
    step's start (its tangent, the velocity the control loop's null-space term turns back into wheel
    speeds with F⁺), the arm part along the planned joint rates.
    """
    C = np.asarray(configs, dtype=float)
    d = np.diff(C[:, :12], axis=0)  # per step (one 0.01 s line)
    body = d[:, 8:12] @ F.T  # (wz, vx, vy)·Δt of each step
    phi = C[:-1, 0]
    c, s = np.cos(phi), np.sin(phi)
    lead = np.empty((len(d), 8))
    dt_lead = 1.0 / (gain * 0.01)  # (1/g) in units of steps
    lead[:, 0] = C[:-1, 0] + dt_lead * body[:, 0]
    lead[:, 1] = C[:-1, 1] + dt_lead * (c * body[:, 1] - s * body[:, 2])
    lead[:, 2] = C[:-1, 2] + dt_lead * (s * body[:, 1] + c * body[:, 2])
    lead[:, 3:8] = C[:-1, 3:8] + dt_lead * d[:, 3:8]
    return lead


def throw_segments(start: npt.ArrayLike, plan: ThrowPlan, gain: float) -> list[ConfigurationSegment]:
    """The four segments of the throw phase planned from the configuration ``start`` (12 values)."""
    if not (gain > 0.0 and math.isfinite(gain)):
        raise ValueError("the throw's configuration targets need a posture gain > 0")
    C = np.vstack((np.asarray(start, dtype=float)[:12], plan.configs[:, :12]))
    targets = lead_targets(C, gain)
    T = end_effector_poses(C)
    wind = plan.windup_lines + plan.hold_lines
    pieces = [
        ("windup", "wind up", wind, 1, None),
        ("swing", "swing", plan.swing_lines, 1, None),
        ("throw", "let go, slow down", plan.throw_lines, 0, "open"),
        ("stop", "stop", plan.stop_lines, 0, None),
    ]
    assert plan.swing_lines == RELEASE_LINE and plan.swing_lines + plan.throw_lines == SWING_LINES
    out, a = [], 0
    for kind, name, steps, grip, event in pieces:
        b = a + steps
        out.append(ConfigurationSegment(
            kind=kind, name=name, start=T[a], end=T[b], gripper=grip, steps=steps, event=event,
            method="configuration", configs=C[a : b + 1], targets=targets[a:b],
        ))
        a = b
    return out


def plan_throw_phase(
    task: Any, pick: Sequence[Segment], posture: npt.ArrayLike
) -> tuple[tuple[Segment, ...], ThrowPlan]:
    """Segments 1-4 (``pick``) followed by the throw phase at ``task.throw_target``, and its plan.

    The throw is planned from ``lift_end_config``: {e} at the lift's end pose with the nominal
    posture's reach.  Raises (exit 2) when the target is out of range, when the task's
    limits are tighter than the swing needs (``PlanningError``), or when the task has k > 1 or no
    posture gain (``TaskError``).
    """
    from ..errors import PlanningError, TaskError
    from ..feasibility import MAX_LINES

    if getattr(task, "obstacles", ()):
        raise TaskError("throw", "a throw task with [[obstacles]] is not supported (the throw phase is not "
                        "planned around them)")
    if task.k != 1:
        raise TaskError("trajectory.k", "a throw task needs k = 1 (its swing is planned per 0.01 s line)")
    if not task.posture_gain > 0.0:
        raise TaskError("controller.posture_gain", "a throw task needs a posture gain > 0: the throw's "
                        "configuration targets are tracked through it")
    reach = float(arm_plane(np.asarray(posture, dtype=float)[None, :4])["rl"][0])
    start = lift_end_config(pick[-1].end, reach, task.grasp_pitch)
    if start is None:
        raise PlanningError("trajectory.grasp_pitch", "the arm cannot hold the lift's end pose for the throw")
    try:
        plan = plan_throw_configs(start, task.throw_target)
    except ThrowRangeError as exc:
        raise PlanningError("throw.target", str(exc), kind="out of range") from None
    C = np.vstack((start, plan.configs[:, :12]))
    rates = np.abs(np.diff(C[:, 3:12], axis=0)) / DT
    if rates[:, :5].max() > task.max_joint_speed or rates[:, 5:].max() > task.max_wheel_speed:
        raise PlanningError("limits", f"the throw needs {rates[:, :5].max():.2f} rad/s of an arm joint and "
                        f"{rates[:, 5:].max():.2f} rad/s of a wheel: raise limits.max_joint_speed / "
                        f"max_wheel_speed or choose a nearer target")
    if task.joint_limits is not None:
        th = C[:, 3:8]
        if np.any(th < task.joint_limits.lower) or np.any(th > task.joint_limits.upper):
            raise PlanningError("limits", "the throw's wind-up and swing leave the task's joint limits "
                            f"(they need J2 in [{th[:, 1].min():.2f}, {th[:, 1].max():.2f}], J3, J4 ≤ "
                            f"{th[:, 2:4].max():.2f})")
    segments = tuple(pick) + tuple(throw_segments(start, plan, task.posture_gain))
    lines = 1 + sum(seg.steps for seg in segments)
    if lines > MAX_LINES:
        raise PlanningError("throw.target", f"the reference would be {lines:,} lines long: more than {MAX_LINES:,}")
    return segments, plan
