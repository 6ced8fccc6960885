"""The singularity term's effect and cost: the same tasks with ``singularity_gain`` 0 and 1, side by side.

For each task: the smallest arm manipulability μ = L2·L3·|sin θ3| along the run, the largest |X_err|
over segments 2-8, the speed-scaled steps, how many steps the term acted in, and the µs per control
step of ``simulate``'s kernel (CPU time, best of R runs, the two gains alternating so both see the
same machine load; absolute figures drift with the load, the differences are the point).

    python code/benchmarks/bench_singularity.py [--repeat R]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from youbot_capstone.lie import relative_twists
from youbot_capstone.manipulability import ACTIVE_BELOW, elbow_manipulability
from youbot_capstone.planning import plan_task
from youbot_capstone.simulation import control_constants, control_step_floats, simulate
from youbot_capstone.task import parse_task
from youbot_capstone.trajectory_generator import rows_to_transforms

TASKS = {
    "default task": {},
    "plain pseudoinverse (joint_weight 1, posture 0, limits off)": {
        "controller": {"joint_weight": 1.0, "posture_gain": 0.0}, "limits": {"joint_limits": False}},
    "joint_weight 10, posture 0, limits off": {
        "controller": {"joint_weight": 10.0, "posture_gain": 0.0}, "limits": {"joint_limits": False}},
}


def with_gain(data: dict, gain: float) -> dict:
    out = {k: dict(v) for k, v in data.items()}
    out.setdefault("controller", {})["singularity_gain"] = gain
    return out


def kernel_seconds(task) -> float:
    """CPU seconds per control step of ``simulate``'s kernel over the whole reference of ``task``."""
    plan = plan_task(task)
    c = control_constants(task, plan)
    T = rows_to_transforms(plan.reference(task.k))
    Vd, Tl = relative_twists(T, c.dt).tolist(), T[:, :3].tolist()
    still = plan.base_still_steps(task.k)
    targets = plan.configuration_targets(task.k) or [None] * len(Vd)
    cfg, integral, qdot = task.robot_initial[:12].tolist(), [0.0] * 6, None
    t0 = time.process_time()
    for i in range(len(Vd)):
        cfg, _, integral, qdot, _, _ = control_step_floats(c, cfg, Tl[i], Vd[i], integral, targets[i], still[i], qdot)
    return (time.process_time() - t0) / len(Vd)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5, help="runs of each (default 5); the best counts")
    args = parser.parse_args(argv)
    print(f"{'task':60s} {'gain':>4s} {'μ_min [m²]':>11s} {'Xerr 2-8':>9s} {'scaled':>6s} {'active':>6s} "
          f"{'µs/step':>8s}")
    for name, data in TASKS.items():
        tasks = {g: parse_task(with_gain(data, g)) for g in (0.0, 1.0)}
        results = {g: simulate(task) for g, task in tasks.items()}
        best = {0.0: np.inf, 1.0: np.inf}
        for _ in range(args.repeat):  # alternate, so that both gains see the same load
            for g, task in tasks.items():
                best[g] = min(best[g], kernel_seconds(task))
        for g, r in results.items():
            mu = elbow_manipulability(r.configs[:, 5])
            seg2 = r.segment_lines[1][0]
            xerr = float(np.linalg.norm(r.xerr[seg2:], axis=1).max())
            active = int(np.sum(mu[:-1] < ACTIVE_BELOW)) if g else 0
            print(f"{name:60s} {g:4g} {mu.min():11.3g} {xerr:9.2e} {r.scaled_steps:6d} {active:6d} "
                  f"{best[g] * 1e6:8.1f}")
        print(f"{'':60s} added per step: {(best[1.0] - best[0.0]) * 1e6:+.1f} µs "
              f"({100 * (best[1.0] / best[0.0] - 1):+.0f} %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
