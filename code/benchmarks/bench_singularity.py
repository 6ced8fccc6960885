"""The singularity term's effect and cost: the same tasks with ``singularity_gain`` 0 and 1, side by side.

For each task: the smallest arm manipulability μ = L2·L3·|sin θ3| along the run, the largest |X_err|
over segments 2-8, the speed-scaled steps, how many steps the term acted in, and the µs per control
step of ``simulate``'s kernel (CPU time, best of R runs, the two gains alternating so both see the
same machine load; absolute figures drift with the load, the differences are the point).

    python code/benchmarks/bench_singularity.py [--repeat R]
"""

from __future__ import annotations

import argparse

import numpy as np
from bench_control_loop import fast_loop  # this folder's kernel driver (the script's directory is on sys.path)

from youbot_capstone.manipulability import ACTIVE_BELOW, elbow_manipulability
from youbot_capstone.simulation import simulate
from youbot_capstone.task import parse_task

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
    seconds, steps, _ = fast_loop(task)
    return seconds / steps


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
