"""Sweep throughput and memory: N random envelope tasks run and checked, as `youbot-capstone sweep N`.

    python code/benchmarks/bench_sweep.py [--n 1000] [--jobs 2] [--physics]
    python code/benchmarks/bench_sweep.py --n 10000          # the memory figure
    python code/benchmarks/bench_sweep.py --n 200 --against main --repeat 2   # CPU ratio, side by side
    python code/benchmarks/bench_sweep.py --stages 40        # CPU per task by stage, in one process

Prints the wall time beside the target (1,000 tasks without physics in ≤ 30 s on 2 cores), the CPU
time per task (the sweep process and its workers: wall time on a shared machine says little), and
the peak resident memory of the sweep's own process and of its largest worker (target ≤ 400 MB for
10,000 tasks: outcomes stream into the summary and no task's CSV is kept once it is judged).
Peak memory comes from ``getrusage`` (``ru_maxrss``, the high-water mark of each process).

``--against REV`` runs the same sweep with this tree and with git revision REV (``git archive`` into
a temporary folder), each as a `youbot-capstone sweep` subprocess, alternately ``--repeat`` times,
and prints CPU per task of each and their ratio (best of the repeats), with the load average.
``--stages K`` times K tasks stage by stage (task generation and parsing, planning, the control
loop, the rest of ``simulate``, the check and its self-collision criterion, the outcome's pickle).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import pickle
import resource
import subprocess
import sys
import tempfile
import time
import types
from pathlib import Path

import numpy as np

import youbot_capstone
from youbot_capstone.sweep import run_sweep

TARGET_SECONDS_PER_1000 = 30.0  # [s] issue "fast and scalable": sweep 1000, no physics, 2 cores
TARGET_MEMORY_MB = 400.0  # [MB] sweep 10000, peak
CODE = Path(youbot_capstone.__file__).resolve().parents[1]  # the code/ folder this package is in


def _peak_mb(who: int) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0  # Linux reports KiB


def _cpu() -> float:
    """CPU seconds of this process and of every child it has waited for (with their children)."""
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def _load() -> str:
    return "load average " + " ".join(f"{x:.1f}" for x in os.getloadavg())


def in_process(args: argparse.Namespace) -> None:
    before = _peak_mb(resource.RUSAGE_SELF)
    cpu0, t0 = _cpu(), time.perf_counter()
    report = io.StringIO()
    with contextlib.redirect_stdout(report):
        status = run_sweep(args.n, seed=args.seed, jobs=args.jobs, physics=args.physics, progress=False)
    wall, cpu = time.perf_counter() - t0, _cpu() - cpu0
    print(report.getvalue().splitlines()[0])
    target = TARGET_SECONDS_PER_1000 * args.n / 1000
    print(f"{args.n} tasks on {args.jobs} processes{' with physics' if args.physics else ''}: {wall:.1f} s wall "
          f"({wall / args.n * 1000:.1f} ms a task); target without physics {target:.0f} s "
          f"({wall / target:.2f}× the target); exit status {status}")
    print(f"CPU {cpu:.1f} s: {cpu / args.n * 1000:.1f} ms a task (sweep process and workers); {_load()}")
    print(f"peak memory: sweep process {_peak_mb(resource.RUSAGE_SELF):.0f} MB (after imports {before:.0f} MB), "
          f"largest worker {_peak_mb(resource.RUSAGE_CHILDREN):.0f} MB; target {TARGET_MEMORY_MB:.0f} MB "
          "for 10,000 tasks")


def _run_tree(code: Path, args: argparse.Namespace) -> tuple[float, float]:
    """CPU and wall seconds of one `youbot-capstone sweep` subprocess using the package in ``code``."""
    cmd = [sys.executable, "-m", "youbot_capstone.cli", "sweep", str(args.n), "--seed", str(args.seed),
           "--jobs", str(args.jobs), "--quiet"] + (["--physics"] if args.physics else [])
    env = dict(os.environ, PYTHONPATH=str(code), PYTHONDONTWRITEBYTECODE="1")
    cpu0, t0 = _cpu(), time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - t0, _cpu() - cpu0
    if done.returncode not in (0, 1):
        raise SystemExit(f"sweep with {code} failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    return cpu, wall


def export_tree(rev: str, dest: str | Path) -> Path:
    """Git revision ``rev``'s ``code`` folder written into ``dest`` (``git archive``: this clone is not
    touched); returns it, to put on PYTHONPATH.  Exits with a one-line message without that revision."""
    repo = Path(__file__).resolve().parents[2]
    done = subprocess.run(["git", "-C", str(repo), "archive", rev, "code"], capture_output=True)
    if done.returncode:
        raise SystemExit(f"error: cannot export {rev} from {repo} (a full git clone with that revision is needed): "
                         f"{done.stderr.decode(errors='replace').strip()}")
    subprocess.run(["tar", "-x", "-C", str(dest)], input=done.stdout, check=True)
    return Path(dest) / "code"


def against(args: argparse.Namespace) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        trees = {"this tree": CODE, args.against: export_tree(args.against, tmp)}
        runs: dict[str, list[tuple[float, float]]] = {name: [] for name in trees}
        print(f"sweep {args.n} --seed {args.seed} --jobs {args.jobs}, alternately; {_load()}")
        for _ in range(args.repeat):
            for name, code in trees.items():
                cpu, wall = _run_tree(code, args)
                runs[name].append((cpu, wall))
                print(f"  {name:12s} CPU {cpu / args.n * 1000:6.1f} ms a task, wall {wall:6.1f} s; {_load()}")
    best = {name: min(cpu for cpu, _ in r) / args.n * 1000 for name, r in runs.items()}
    new, old = best["this tree"], best[args.against]
    print(f"best CPU per task: this tree {new:.1f} ms, {args.against} {old:.1f} ms: {new / old:.2f}× "
          f"({old / new:.2f}× faster)")


def stages(args: argparse.Namespace) -> None:
    from youbot_capstone import check, simulation
    from youbot_capstone.check import criteria
    from youbot_capstone.check.core import Facts
    from youbot_capstone.planning import plan_task
    from youbot_capstone.simulation import simulate
    from youbot_capstone.sweep import SweepOptions, _tuned_gc, random_task_dict, run_one
    from youbot_capstone.task import dumps_toml, parse_task

    clock = time.process_time
    # simulate() times its loop with time.perf_counter (Result.elapsed): read the CPU clock instead
    simulation.time = types.SimpleNamespace(perf_counter=clock)  # type: ignore[attr-defined]
    names = ["generate + toml + parse", "plan_task", "control loop", "simulate: the rest",
             "round to 8 decimals", "check_csv", "  of which self_collision", "outcome pickle", "run_one (all)"]
    total = dict.fromkeys(names, 0.0)
    run_one((args.seed, 0, SweepOptions()))  # warm up
    with _tuned_gc():
        for i in range(args.stages):
            t = clock()
            data = random_task_dict(args.seed, i)
            task = parse_task(data, source="bench", text=dumps_toml(data))
            total[names[0]] += clock() - t
            t = clock()
            plan_task(task)
            plan = clock() - t
            total[names[1]] += plan
            t = clock()
            result = simulate(task)
            sim = clock() - t
            total[names[2]] += result.elapsed
            total[names[3]] += sim - plan - result.elapsed
            t = clock()
            configs = np.round(result.configs, 8)
            total[names[4]] += clock() - t
            t = clock()
            check.check_csv(task, configs)
            total[names[5]] += clock() - t
            t = clock()
            criteria.self_collision(Facts(task, configs))
            total[names[6]] += clock() - t
            t = clock()
            outcome = run_one((args.seed, i, SweepOptions()))
            total[names[8]] += clock() - t
            t = clock()
            pickle.loads(pickle.dumps(outcome))
            total[names[7]] += clock() - t
    print(f"CPU per task by stage, {args.stages} tasks of seed {args.seed} in one process; {_load()}")
    for name in names:
        print(f"  {name:28s} {total[name] / args.stages * 1000:7.2f} ms")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n", type=int, default=1000, help="tasks (default 1000)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--physics", action="store_true", help="also replay each CSV")
    parser.add_argument("--against", metavar="REV", help="also run git revision REV's sweep, alternately")
    parser.add_argument("--repeat", type=int, default=2, help="with --against: runs of each (default 2)")
    parser.add_argument("--stages", type=int, metavar="K", help="CPU per task by stage over K tasks")
    args = parser.parse_args(argv)
    if args.stages:
        stages(args)
    elif args.against:
        against(args)
    else:
        in_process(args)


if __name__ == "__main__":
    main()
