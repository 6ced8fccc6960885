"""Control-step cost: youbot-capstone's fast path against a straightforward modern_robotics loop.

Both loops track the same reference (the default task's) from the same start with the same gains.
The MR loop is the straightforward implementation with the course's function boundaries, as public
solutions write it, without waste: the reference row -> T_se,d; T_0e from one FKinBody a step, which
gives both X = T_sb T_b0 T_0e and the base Jacobian Ad(T_0e⁻¹ T_b0⁻¹) F6; JacobianBody for the arm;
FeedbackControl with TransInv / MatrixLog6 / Adjoint; ``numpy.linalg.pinv(J_e, 1e-3)`` (the
course's tolerance option, one SVD); NextState with numpy odometry; each step's configuration is
kept.  (It has no joint limits, weights or posture term, which the fast loop does all of.)  A
loop that evaluates FKinBody twice a step and a second SVD for an absolute cut-off is about 1.4×
slower still: the lean one is the fair reference.  Prints µs per step of both side by side and the
ratio.

The two loops run alternately, R times each, and the best of each is reported, so on a shared
machine both see the same load; by default they are timed by the CPU time of this process
(``--clock wall`` for wall time), which other users of a shared machine disturb less.  The fast loop
is ``simulate``'s own kernel (``control_step_floats``) driven over the default task's whole reference,
checked to end where ``simulate`` ends.  Targets: ≤ 15 µs a step (on the reference machine, about 2.4×
faster than this one: ``bench_baseline.py``) and ≥ 60× the MR loop.

    python code/benchmarks/bench_control_loop.py [--steps N] [--repeat R] [--clock cpu|wall]
"""

from __future__ import annotations

import argparse
import time

import modern_robotics as mr
import numpy as np

from youbot_capstone import youbot as yb
from youbot_capstone.planning import plan_task
from youbot_capstone.simulation import control_step_floats, loop_inputs, simulate
from youbot_capstone.task import default_task

CLOCKS = {"cpu": time.process_time, "wall": time.perf_counter}

# --- the straightforward modern_robotics implementation, with the course's function boundaries ---


def mr_next_state(config, controls, dt, max_speed):
    """Milestone 1 as usually written: clip, Euler step, odometry with numpy."""
    speeds = np.clip(controls, -max_speed, max_speed)
    new = config.copy()
    new[3:8] = config[3:8] + speeds[4:9] * dt
    new[8:12] = config[8:12] + speeds[0:4] * dt
    Vb = yb.F @ (speeds[0:4] * dt)
    wz, vx, vy = Vb
    if abs(wz) < 1e-12:
        dqb = np.array([0.0, vx, vy])
    else:
        dqb = np.array([wz, (vx * np.sin(wz) + vy * (np.cos(wz) - 1)) / wz,
                        (vy * np.sin(wz) + vx * (1 - np.cos(wz))) / wz])
    phi = config[0]
    R = np.array([[1, 0, 0], [0, np.cos(phi), -np.sin(phi)], [0, np.sin(phi), np.cos(phi)]])
    new[0:3] = config[0:3] + R @ dqb
    return new


def mr_pose_and_jacobian(config):
    """X = T_se and J_e = [J_base | J_arm] from one FKinBody."""
    phi, x, y = config[0:3]
    T0e = mr.FKinBody(yb.M_0e, yb.B_LIST, config[3:8])
    Tsb = np.array([[np.cos(phi), -np.sin(phi), 0, x], [np.sin(phi), np.cos(phi), 0, y],
                    [0, 0, 1, yb.CHASSIS_HEIGHT], [0, 0, 0, 1]])
    J_base = mr.Adjoint(mr.TransInv(T0e) @ mr.TransInv(yb.T_b0)) @ yb.F6
    J_arm = mr.JacobianBody(yb.B_LIST, config[3:8])
    return Tsb @ yb.T_b0 @ T0e, np.hstack((J_base, J_arm))


def mr_feedback_control(X, Xd, Xd_next, Kp, Ki, dt, integral):
    X_inv_Xd = mr.TransInv(X) @ Xd
    Xerr = mr.se3ToVec(mr.MatrixLog6(X_inv_Xd))
    Vd = mr.se3ToVec(mr.MatrixLog6(mr.TransInv(Xd) @ Xd_next) / dt)
    integral = integral + Xerr * dt
    V = mr.Adjoint(X_inv_Xd) @ Vd + Kp @ Xerr + Ki @ integral
    return V, Xerr, integral


def row_to_T(row):
    return np.array([[row[0], row[1], row[2], row[9]], [row[3], row[4], row[5], row[10]],
                     [row[6], row[7], row[8], row[11]], [0, 0, 0, 1]])


def fast_loop(task, clock=time.process_time) -> tuple[float, int, list[float]]:
    """Seconds for the whole reference of ``task`` through ``simulate``'s kernel, the step count and
    the final configuration."""
    plan = plan_task(task)
    c, Xd, Vd, targets, still, integral = loop_inputs(task, plan, plan.reference(task.k))  # as simulate
    cfg, qdot = task.robot_initial[:12].tolist(), None
    lines = []
    t0 = clock()
    for i in range(len(Vd)):
        cfg, _, integral, qdot, _, _ = control_step_floats(c, cfg, Xd[i], Vd[i], integral, targets[i], still[i], qdot)
        lines.append(cfg)
    return clock() - t0, len(Vd), cfg


def mr_loop(task, ref: np.ndarray, steps: int, clock=time.process_time) -> float:
    """Seconds for ``steps`` passes of the straightforward modern_robotics control loop."""
    dt = 0.01
    config = task.robot_initial[:12].copy()
    integral = np.zeros(6)
    max_speed = task.max_speeds
    lines, errors = [], []
    t0 = clock()
    for i in range(steps):
        Xd, Xd_next = row_to_T(ref[i]), row_to_T(ref[i + 1])
        X, Je = mr_pose_and_jacobian(config)
        V, Xerr, integral = mr_feedback_control(X, Xd, Xd_next, task.Kp, task.Ki, dt, integral)
        speeds = np.linalg.pinv(Je, 1e-3) @ V
        config = mr_next_state(config, speeds, dt, max_speed)
        lines.append(np.append(config, ref[i + 1, 12]))
        errors.append(Xerr)
    return clock() - t0


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=2000, help="control steps per MR run (default 2000)")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each; the best is reported")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="cpu", help="cpu (default) or wall time")
    args = parser.parse_args(argv)
    clock = CLOCKS[args.clock]
    task = default_task()
    result = simulate(task)
    ref = result.reference
    fast, slow = [], []
    for _ in range(args.repeat):  # alternate, so that both loops see the same load
        seconds, n_fast, last = fast_loop(task, clock)
        fast.append(seconds / n_fast)
        steps = min(args.steps, n_fast)
        slow.append(mr_loop(task, ref, steps, clock) / steps)
    assert np.abs(np.array(last) - result.configs[-1, :12]).max() < 1e-12  # the loop simulate runs
    fast_us, mr_us = min(fast) * 1e6, min(slow) * 1e6
    print(f"{'loop (' + args.clock + ' time)':28s} {'µs/step':>9s}")
    print(f"{'youbot-capstone simulate':28s} {fast_us:9.1f}   ({n_fast} steps, default task; target <= 15 on the "
          "reference machine: bench_baseline.py)")
    print(f"{'modern_robotics loop':28s} {mr_us:9.1f}   ({steps} steps, one FKinBody and one SVD a step)")
    print(f"speed-up: {mr_us / fast_us:.1f}x   (target >= 60x; best of {args.repeat} alternating runs each)")


if __name__ == "__main__":
    main()
