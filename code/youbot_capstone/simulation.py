"""The full program: task -> reference trajectory -> control loop -> ``Result``.

Each pass of the loop (N-1 passes for an N-row reference, each 0.01/k s) is one call of the kernel
``control_step_floats``:

1. X = T_se(config)                                                     (youbot.pose_floats)
   and the Jacobian's numbers in the arm-plane frame at the step's
   predicted midpoint θ + ½ θ̇_prev Δt (or at θ: jacobian_at = "start")  (youbot.arm_floats)
2. V, X_err, ∫X_err = Eq. 13.37 for X, X_d[i], V_d[i], Kp, Ki         (_control_kernels.feedback_floats)
3. (u, θ̇) = J_e⁺ V with joint limits, weights, null motion, scaling    (_control_kernels.speeds_floats)
4. config = next_state(config, (u, θ̇), Δt)                             (next_state.next_state_floats)

The public milestone functions reproduce it: ``commanded_speeds`` and ``next_state`` are views of the
same kernels and ``feedback_control`` is Eq. 13.37 as the book writes it; chaining them gives
``simulate``'s configurations step for step (a test checks it).
Every k-th configuration is kept for the CSV, with the gripper state of the reference at that
instant, and the X_err of the same instant.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from itertools import chain

import numpy as np
from numpy.typing import NDArray

from ._control_kernels import NO_GAIN, ControlConstants, feedback_floats, null_motion_floats, speeds_floats
from .lie import se3_inv, se3_log
from .next_state import next_state_floats
from .planning import Plan, plan_task
from .task import Task
from .trajectory_generator import rows_to_transforms, trajectory_rows
from .youbot import DT, arm_floats, end_effector_pose, pose_floats

__all__ = ["Result", "simulate", "reference_of", "control_constants", "loop_inputs", "control_step_floats"]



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
        """For each segment, the CSV line range ``(first, last)`` it spans (``Plan.line_ranges``)."""
        return self.plan.line_ranges()


def reference_of(task: Task) -> NDArray[np.float64]:
    """The (N, 13) reference rows the control loop tracks for ``task`` (Milestone 2's CSV)."""
    return trajectory_rows(plan_task(task).segments, task.k)


def control_constants(task: Task, plan: Plan) -> ControlConstants:
    """The loop's fixed inputs for a task and its plan."""
    return ControlConstants.make(
        dt=DT / task.k,
        Kp=task.Kp,
        Ki=task.Ki,
        feedforward=task.feedforward,
        weights=[task.wheel_weight] * 4 + [task.joint_weight] * 5,
        tolerance=task.sv_tolerance,
        joint_limits=task.joint_limits,
        max_speed=task.max_speeds,
        posture=plan.posture,
        posture_gain=task.posture_gain,
        singularity_gain=task.singularity_gain,
        midpoint=task.jacobian_at == "midpoint",
    )


def loop_inputs(task: Task, plan: Plan, ref: NDArray[np.float64]) -> tuple[
        ControlConstants, list[list[float]], list[list[float]], list, list[bool], list[float] | None]:
    """What ``simulate`` feeds ``control_step_floats``, step by step, for the reference rows ``ref``:
    ``(c, Xd, Vd, targets, still, integral)`` — the constants, each step's X_d (its reference row's
    first 12 values), feedforward twist (all in one vectorised pass) and configuration target (None
    without a plan's targets), whether the base keeps still, and the starting ∫X_err (None without an
    integral gain: nothing reads it then).  One place, so that the benchmarks drive the kernel exactly
    as ``simulate`` does."""
    c = control_constants(task, plan)
    k = task.k
    Vd = plan.feedforward(rows_to_transforms(ref), k, c.midpoint).tolist()
    targets = plan.configuration_targets(k) or [None] * (len(ref) - 1)
    integral = None if c.Ki is NO_GAIN else [0.0] * 6
    return c, ref[:, :12].tolist(), Vd, targets, plan.base_still_steps(k), integral


def control_step_floats(
    c: ControlConstants,
    cfg: list[float],
    Xd: list[float],
    Vd: list[float] | None,
    integral: list[float] | None,
    target: list[float] | None = None,
    base_still: bool = False,
    rate: list[float] | None = None,
) -> tuple[list[float], tuple[float, ...], list[float], list[float], bool, bool]:
    """One control step on plain floats: the kernel the loop runs, and the only one.

    Inputs
    ------
    c : ControlConstants
        The fixed inputs (gains, feedforward on/off, weights, tolerance, joint and speed limits,
        nominal posture and its gain, where J_e is evaluated, the step Δt), built once per run.
    cfg : 12 floats
        The configuration (φ, x, y, J1..J5, W1..W4) at the start of the step.
    Xd : 12 floats
        The reference pose X_d at the start of the step: the first 12 values of its reference row
        (r11, r12, ..., r33, px, py, pz; Milestone 2's CSV layout).
    Vd : 6 floats or None
        The feedforward twist ``log(X_d⁻¹ X_d,next)/Δt`` (``lie.relative_twists``); ignored (no
        feedforward term) when ``c.feedforward`` is False.
    integral : 6 floats or None
        ∫X_err dt before this step; None when it is not kept (no integral gain: ``feedback_floats``).
    target : 8 (or 16) floats or None
        A planned configuration (φ, x, y, J1..J5) for this step (``Plan.configuration_targets``): the
        null-space motion pulls toward it instead of the nominal posture (16 floats: and its rates, a
        feedforward of the planned motion: ``obstacles.integrate``).  Further null-space terms
        (e.g. a manipulability gradient) belong in ``null_motion_floats``, not in a second loop.
    base_still : bool
        Freeze the wheels for this step.
    rate : 9 floats or None
        The speeds of the step before (None for the first).  With ``c.midpoint`` the Jacobian is
        evaluated at the step's predicted midpoint ``θ + ½ θ̇ Δt`` instead of at θ: the joints then
        move so that the end effector's twist over the step is right to second order in Δt (the
        midpoint rule), where J_e(θ) of the start is right to first order only (the Euler step).

    Returns ``(cfg, Xerr, integral, speeds, limited, scaled)``: the next configuration, X_err and
    ∫X_err of this step, the nine speeds applied, whether a joint-limit column was zeroed and
    whether the speeds were scaled down to the limits.

    It is the milestone kernels in sequence — ``pose_floats``, ``arm_floats``, ``feedback_floats``,
    ``null_motion_floats``, ``speeds_floats``, ``next_state_floats`` — the same functions the public
    ``end_effector_pose``, ``feedback_control``, ``commanded_speeds`` and ``next_state`` call
    (``tests/test_kernel.py``).
    """
    theta = cfg[3:8]
    if rate is None or not c.midpoint:
        arm = arm_floats(*theta)
    else:
        h = c.half_dt
        t1, t2, t3, t4, t5 = theta
        _, _, _, _, r1, r2, r3, r4, r5 = rate
        arm = arm_floats(t1 + h * r1, t2 + h * r2, t3 + h * r3, t4 + h * r4, t5 + h * r5)
    V, Xerr, integral = feedback_floats(pose_floats(cfg), Xd, Vd if c.feedforward else None, c.Kp, c.Ki, c.dt,
                                        integral)
    null = null_motion_floats(c, cfg, target)
    qdot, limited, scaled = speeds_floats(c, theta, arm, V, null, base_still)
    # speeds_floats already scaled q̇ into the limits, so next_state's clip would be a no-op
    return next_state_floats(cfg, qdot, c.dt, None), Xerr, integral, qdot, limited, scaled


def _stack(rows: list, width: int) -> NDArray[np.float64]:
    """The loop's rows (lists or tuples of ``width`` floats) as an (N, width) array.

    ``np.fromiter`` over the chained values: ``np.array(rows)`` inspects every row's type and length
    first, which for the ~2,100 rows of the default run costs 40 % more (3.1 ms against 2.2 ms for
    the three arrays).
    """
    return np.fromiter(chain.from_iterable(rows), float, len(rows) * width).reshape(-1, width)


def simulate(task: Task) -> Result:
    """Plan the reference for ``task`` and track it with the feedback controller: the whole program.

    Parameters
    ----------
    task : Task
        A validated task (``load_task``, ``parse_task`` or ``default_task``).

    Returns
    -------
    Result
        ``configs`` (N, 13): the Scene 6 CSV rows, one per 0.01 s; ``xerr`` (N, 6): X_err at each
        row; ``reference`` (100·k·T, 13): the reference rows the loop tracked; ``plan``: the segments.

    Examples
    --------
    >>> from youbot_capstone.task import default_task
    >>> result = simulate(default_task())
    >>> result.configs.shape, result.xerr.shape
    ((2100, 13), (2100, 6))
    >>> bool(np.abs(result.xerr[-1]).max() < 1e-4)        # on the reference at the end
    True
    """
    plan = plan_task(task)
    k = task.k
    ref = trajectory_rows(plan.segments, k)  # the segments make their own poses
    n_steps = len(ref) - 1
    cfg = task.robot_initial[:12].astype(float).tolist()
    limited_steps = scaled_steps = 0
    t0 = time.perf_counter()
    c, Xd_all, Vd_all, targets, still, integral = loop_inputs(task, plan, ref)
    start, after, errors, applied = cfg, [], [], []
    step, qdot = control_step_floats, None
    for i in range(n_steps):
        cfg, Xerr, integral, qdot, limited, scaled = step(c, cfg, Xd_all[i], Vd_all[i], integral, targets[i], still[i],
                                                          qdot)
        limited_steps += limited
        scaled_steps += scaled
        after.append(cfg)
        errors.append(Xerr)
        applied.append(qdot)
    # every step is kept and every k-th taken afterwards (cheaper than two modulo tests a step): the
    # CSV lines are the configurations after steps k-1, 2k-1, ..., with the X_err at their start
    lines = [start, *after[k - 1 :: k]]
    errors, applied = errors[::k], applied[k - 1 :: k]
    elapsed = time.perf_counter() - t0
    configs = np.empty((len(lines), 13))
    configs[:, :12] = _stack(lines, 12)
    configs[:, 12] = ref[::k, 12]
    configs[0, 12] = task.robot_initial[12]
    xerr = np.empty((len(lines), 6))
    xerr[:-1] = _stack(errors, 6)
    xerr[-1] = se3_log(se3_inv(end_effector_pose(cfg)) @ rows_to_transforms(ref[-1:])[0])
    speeds = _stack(applied, 9)
    return Result(
        task=task, plan=plan, reference=ref, configs=configs, xerr=xerr, speeds=speeds,
        limited_steps=limited_steps, scaled_steps=scaled_steps, elapsed=elapsed,
    )
