"""The full program: task -> reference trajectory -> control loop -> ``Result``.

Each pass of the loop (N-1 passes for an N-row reference, each 0.01/k s):

1. X = T_se(config) and J_e(config)                                  (youbot.pose_and_jacobian)
2. V, X_err, ∫X_err = feedback_control(X, X_d[i], X_d[i+1], Kp, Ki)   (milestone 3)
3. (u, θ̇) = J_e⁺ V  with joint limits, weights, speed scaling        (feedback_control)
4. config = next_state(config, (u, θ̇), Δt, limits)                   (milestone 1)

Every k-th configuration is kept for the CSV, with the gripper state of the reference at that
instant, and the X_err of the same instant.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from .feedback_control import feedback_lists, gain_rows, speeds_lists, weight_scale
from .lie import relative_twists, se3_inv, se3_log
from .next_state import next_state_list
from .planning import Plan, plan_task
from .task import Task
from .trajectory_generator import rows_to_transforms, trajectory_rows
from .youbot import DT, end_effector_pose, kinematics_rows

__all__ = ["Result", "simulate", "segment_line_ranges"]


@dataclass
class Result:
    """What a run produced.  ``configs`` are exactly the CSV rows."""

    task: Task
    plan: Plan
    reference: NDArray[np.float64]  #: (N, 13) reference rows at 100·k Hz
    configs: NDArray[np.float64]  #: (M, 13) CSV rows, one per 0.01 s
    xerr: NDArray[np.float64]  #: (M, 6) X_err (ω, v) at each CSV line
    #: (M-1, 9) wheel/joint speeds of the last control step before each line (with k > 1 the speeds
    #: change k times between lines; the CSV holds the resulting configurations)
    speeds: NDArray[np.float64]
    limited_steps: int = 0  #: control steps in which a joint-limit column was zeroed
    scaled_steps: int = 0  #: control steps whose speeds were scaled down to the limits
    elapsed: float = 0.0  #: wall time of the control loop [s]
    notes: list[str] = field(default_factory=list)

    @property
    def times(self) -> NDArray[np.float64]:
        """Time of each CSV line [s]."""
        return np.arange(len(self.configs)) * DT

    @property
    def segment_lines(self) -> list[tuple[int, int]]:
        """For each of the 8 segments, the CSV line range ``(first, last)`` it spans (inclusive)."""
        return segment_line_ranges(self.plan.segments)


def segment_line_ranges(segments) -> list[tuple[int, int]]:
    """CSV line ranges of the segments: segment i runs from the line where it starts to where it ends."""
    out, start = [], 0
    for seg in segments:
        out.append((start, start + seg.steps))
        start += seg.steps
    return out


def simulate(task: Task) -> Result:
    """Plan the reference for ``task`` and track it with the feedback controller.

    Example Input: ``simulate(load_task("results/best"))``
    Output: a ``Result`` whose ``configs`` is the CSV (about 2,000 × 13) and ``xerr`` the error log.
    """
    plan = plan_task(task)
    k = task.k
    dt = DT / k
    ref = trajectory_rows(plan.segments, k, method=task.method, time_scaling=task.time_scaling)
    n_steps = len(ref) - 1

    scale = weight_scale([task.wheel_weight] * 4 + [task.joint_weight] * 5)
    max_speed = task.max_speeds.tolist()
    limits = None
    if task.joint_limits is not None:
        limits = (task.joint_limits.lower.tolist(), task.joint_limits.upper.tolist())
    Kp, Ki = gain_rows(task.Kp), gain_rows(task.Ki)
    tol2 = task.sv_tolerance**2
    # Wheels frozen during the straight up/down segments when the base is to keep still.
    base_frozen = np.array([True] * 4 + [False] * 5)
    still = [False] * n_steps
    if task.base_still:
        start = 0
        for i, seg in enumerate(plan.segments):
            if i in (1, 3, 5, 7):
                still[start : start + seg.steps * k] = [True] * (seg.steps * k)
            start += seg.steps * k
    posture = plan.posture.tolist() if task.posture_gain > 0.0 else None
    gain = task.posture_gain

    cfg = task.robot_initial[:12].astype(float).tolist()
    integral = [0.0] * 6
    info = [0, 0]
    t0 = time.perf_counter()
    Tref_arr = rows_to_transforms(ref)
    Vd_all = relative_twists(Tref_arr, dt).tolist()  # feedforward of every step, in one pass
    Tref = Tref_arr.tolist()
    lines, errors, applied = [cfg], [], []
    for i in range(n_steps):
        # The milestone functions' list kernels: the same arithmetic without per-call conversions.
        X, J = kinematics_rows(cfg)
        V, Xerr, integral = feedback_lists(X, Tref[i], Vd_all[i], Kp, Ki, dt, integral)
        null = None
        if posture is not None:
            null = [0.0, 0.0, 0.0, 0.0] + [gain * (p - t) for p, t in zip(posture, cfg[3:8])]
        qdot = speeds_lists(
            np.array(J).reshape(6, 9), cfg[3:8], V, limits, dt, tol2, scale, max_speed, null,
            base_frozen if still[i] else None, info,
        )
        # speeds_lists already scaled q̇ into the limits, so next_state's clip would be a no-op
        cfg = next_state_list(cfg, qdot, dt, None)
        if i % k == 0:
            errors.append(Xerr)
        if (i + 1) % k == 0:
            lines.append(cfg)
            applied.append(qdot)
    elapsed = time.perf_counter() - t0
    configs = np.empty((len(lines), 13))
    configs[:, :12] = lines
    configs[:, 12] = ref[::k, 12]
    configs[0, 12] = task.robot_initial[12]
    xerr = np.empty((len(lines), 6))
    xerr[:-1] = errors
    xerr[-1] = se3_log(se3_inv(end_effector_pose(cfg)) @ Tref_arr[-1])
    speeds = np.array(applied).reshape(-1, 9)
    return Result(
        task=task, plan=plan, reference=ref, configs=configs, xerr=xerr, speeds=speeds,
        limited_steps=info[0], scaled_steps=info[1], elapsed=elapsed,
    )

