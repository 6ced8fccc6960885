"""Absolute targets measured on a reference machine, carried over to this one through a reference commit.

The targets (a control step ≤ 15 µs, ``sweep 1000`` ≤ 30 s) are absolute times on a reference
machine, where commit ``ce37cb1`` took 47.5 µs a control step of the default task and 77-98 s for
``sweep 1000``.  A figure taken here cannot be compared with those directly: this machine's speed is
not the reference machine's.  What can be measured here is the speed-up over that commit, with both
versions side by side in one run, on the same machine and load.  The reference machine's figure
divided by that speed-up estimates this package's figure there, as far as the two machines' ratio is
the same for both versions (both are plain Python over numpy; the old kernel used more numpy, so the
ratio is an estimate: see docs/performance.md).

Measured for each version, alternately (subprocesses with that version's ``code`` on PYTHONPATH):

- the control step: ``simulate(default_task())``'s own loop time (``Result.elapsed``, the wall
  time that version's loop reports) over its steps, best of ``--rounds`` × ``--repeat`` runs;
- the sweep: wall and CPU time of ``youbot-capstone sweep N --quiet`` (no physics, all cores,
  seed 0; ``bench_sweep.py``'s subprocess), best of ``--sweep-repeat``.

The old version is exported with ``git archive`` into a temporary folder (``bench_sweep.export_tree``:
nothing in this clone changes), so this needs a git clone with that commit.

    python code/benchmarks/bench_baseline.py [--rev ce37cb1] [--rounds 3] [--repeat 5] [--tasks 200] [--sweep-repeat 1]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from bench_sweep import CODE, _run_tree, export_tree

#: the reference commit, and its figures on the reference machine
ISSUE_REV = "ce37cb1"
ISSUE_STEP_US = 47.5
ISSUE_SWEEP_S = (77.0, 98.0)
TARGET_STEP_US, TARGET_SWEEP_S = 15.0, 30.0

STEP_SCRIPT = """
import json, sys
from youbot_capstone.simulation import simulate
from youbot_capstone.task import default_task
task = default_task()
runs = [simulate(task) for _ in range(int(sys.argv[1]))]
n = len(runs[0].reference) - 1
print(json.dumps(min(r.elapsed for r in runs) / n * 1e6))
"""


def step_us(code: Path, repeat: int) -> float:
    """Best ``Result.elapsed`` per step of ``repeat`` runs of the default task with the package in ``code``."""
    env = dict(os.environ, PYTHONPATH=str(code))
    out = subprocess.run([sys.executable, "-c", STEP_SCRIPT, str(repeat)], env=env, check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--rev", default=ISSUE_REV, help=f"the old version (default {ISSUE_REV}, the reference commit)")
    parser.add_argument("--repeat", type=int, default=5, help="simulate runs per version and round (best is kept)")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds of the control-step measure")
    parser.add_argument("--tasks", type=int, default=200, help="tasks per sweep (default 200)")
    parser.add_argument("--sweep-repeat", type=int, default=1, help="sweeps per version (best is kept)")
    args = parser.parse_args(argv)
    sweep_args = argparse.Namespace(n=args.tasks, seed=0, jobs=os.cpu_count(), physics=False)
    with tempfile.TemporaryDirectory(prefix="youbot-baseline-") as tmp:
        old = export_tree(args.rev, tmp)
        steps: dict[str, list[float]] = {"old": [], "now": []}
        for _ in range(args.rounds):  # alternate, so that both see the same load
            steps["old"].append(step_us(old, args.repeat))
            steps["now"].append(step_us(CODE, args.repeat))
        sweeps: dict[str, list[tuple[float, float]]] = {"old": [], "now": []}  # (wall, CPU)
        for _ in range(args.sweep_repeat):
            for name, code in (("old", old), ("now", CODE)):
                cpu, wall = _run_tree(code, sweep_args)
                sweeps[name].append((wall, cpu))
    s_old, s_now = min(steps["old"]), min(steps["now"])
    w_old, c_old = min(sweeps["old"])
    w_now, c_now = min(sweeps["now"])
    k_step, k_sweep = s_old / s_now, w_old / w_now
    scale = 1000 / args.tasks
    lo, hi = (t / k_sweep for t in ISSUE_SWEEP_S)
    print(f"this machine, {os.cpu_count()} cores; old = {args.rev}, now = this clone's code")
    print(f"{'measure':34s} {'old':>10s} {'now':>10s} {'speed-up':>9s}   "
          f"reference machine's figure at {args.rev} -> now (estimate)")
    print(f"{'control step, default task (µs)':34s} {s_old:10.1f} {s_now:10.1f} {k_step:8.2f}x"
          f"   {ISSUE_STEP_US} µs -> {ISSUE_STEP_US / k_step:.1f} µs   (target <= {TARGET_STEP_US:g})")
    print(f"{f'sweep {args.tasks}, wall (s)':34s} {w_old:10.1f} {w_now:10.1f} {k_sweep:8.2f}x"
          f"   {ISSUE_SWEEP_S[0]:g}-{ISSUE_SWEEP_S[1]:g} s for 1000 -> {lo:.1f}-{hi:.1f} s"
          f"   (target <= {TARGET_SWEEP_S:g})")
    print(f"{f'sweep {args.tasks}, CPU (s)':34s} {c_old:10.1f} {c_now:10.1f} {c_old / c_now:8.2f}x"
          f"   (here: {1e3 * c_now / args.tasks:.1f} ms CPU a task now; 1000 tasks ≈ {w_now * scale:.0f} s wall)")
    print(f"this machine against the reference machine at {args.rev}: {s_old / ISSUE_STEP_US:.2f}x slower on the "
          "control step, "
          f"{w_old * scale / ISSUE_SWEEP_S[1]:.2f}-{w_old * scale / ISSUE_SWEEP_S[0]:.2f}x on the sweep")


if __name__ == "__main__":
    main()
