"""Physics replay speed: seconds for the default task's CSV (about 2,000 lines) without video.

    python code/benchmarks/bench_replay.py [--timestep 0.002] [--repeat 3]

Needs the sim extra.  The requirement is ≤ 2 s for a 2,000-line replay.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from youbot_capstone.physics.replay import replay
from youbot_capstone.simulation import simulate
from youbot_capstone.task import default_task


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timestep", type=float, default=0.002, help="physics step [s] (default 0.002)")
    parser.add_argument("--repeat", type=int, default=3, help="replays; the best is reported")
    args = parser.parse_args(argv)
    task = default_task()
    configs = np.round(simulate(task).configs, 8)
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        result = replay(task, configs, timestep=args.timestep)
        times.append(time.perf_counter() - t0)
    print(f"replay of {len(configs)} lines at {args.timestep * 1000:g} ms: best {min(times):.2f} s, "
          f"worst {max(times):.2f} s ({min(times) / len(configs) * 1e6:.0f} µs a line); "
          f"success {result.success}, {result.position_error_m * 1000:.2f} mm from the goal")


if __name__ == "__main__":
    main()
