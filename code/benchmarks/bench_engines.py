"""Replay speed of the three engines side by side: results/best (2,100 lines), no video.

    python code/benchmarks/bench_engines.py [--repeat 4]

Needs the sim and bullet extras and the system's libode.  After a warm-up (imports, the first model)
the engines are alternated in one process, forwards and backwards in turn, and each is reported
as the best and the median of ``--repeat`` replays (the machine is shared: read the ratios).  An
ODE replay's time includes the child process it runs in.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from youbot_capstone.physics.replay import read_csv, replay
from youbot_capstone.task import load_task

RESULTS = Path(__file__).resolve().parents[2] / "results" / "best"
RUNS = (("mujoco", 0.002), ("bullet", 0.002), ("ode", 0.01), ("ode", 0.005), ("ode", 0.002))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=4, help="replays of each engine (default 4)")
    args = parser.parse_args(argv)
    task, configs = load_task(RESULTS), read_csv(RESULTS / "youbot.csv")
    for engine, step in RUNS:
        replay(task, configs[:200], engine=engine, timestep=step)
    times: dict[tuple[str, float], list[float]] = {run: [] for run in RUNS}
    for k in range(args.repeat):
        for run in RUNS if k % 2 == 0 else RUNS[::-1]:
            t0 = time.perf_counter()
            replay(task, configs, engine=run[0], timestep=run[1])
            times[run].append(time.perf_counter() - t0)
    for (engine, step), ts in times.items():
        ts = sorted(ts)
        print(f"{engine:6s} {1000 * step:4g} ms: best {ts[0]:.2f} s, median {ts[len(ts) // 2]:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
