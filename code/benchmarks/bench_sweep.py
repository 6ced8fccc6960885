"""Sweep throughput: N random envelope tasks run and checked, as `youbot-capstone sweep N`.

    python code/benchmarks/bench_sweep.py [--n 1000] [--jobs 2]

The requirement is 1,000 tasks without physics in ≤ 2 minutes on 2 cores.  Prints the wall time and
the sweep's own report.
"""

from __future__ import annotations

import argparse
import os
import time

from youbot_capstone.sweep import run_sweep


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=1000, help="tasks (default 1000)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    status = run_sweep(args.n, seed=args.seed, jobs=args.jobs, progress=False)
    wall = time.perf_counter() - t0
    print(f"\n{args.n} tasks on {args.jobs} processes: {wall:.1f} s wall ({wall / args.n * 1000:.0f} ms a task); "
          f"exit status {status}")


if __name__ == "__main__":
    main()
