"""Whole-process cost of `youbot-capstone run results/best` against its floor, side by side.

The floor is a bare ``python -c`` that imports matplotlib (Agg) and saves one 3-panel figure (three
2,100-point lines, the size of the run's plot) as PDF and PNG: what any program that writes this
plot pays, before it plans or simulates anything.  The two run alternately as subprocesses, R times
each, and the best of each is reported, in CPU time (user + system of the child, from
``getrusage``: other users of a shared machine disturb it less) and in wall time.  The run works in
a temporary copy of ``results/best/task.toml`` laid out as the runscripts lay it (working directory
at the copy's root), so the committed folder is never touched.  Target: run ≤ 1.2 × the floor.

``run`` draws its plot in a second process that imports matplotlib while the first simulates
(``youbot_capstone.plot_process``; the CPU times include that process).  A third row gives the
same run drawing the plot in its own process, for the difference.

Both run with a bytecode cache, as an installed package does (pip compiles every module when it
installs; matplotlib's are compiled in the venv): the children get a fresh ``PYTHONPYCACHEPREFIX``
and one untimed run each fills it.  Without it (``PYTHONDONTWRITEBYTECODE=1`` in the environment,
as on the shared machine, and the package run from its source tree) every run compiled the
package's ~30 modules from source, ~80 ms that no user pays; ``--no-bytecode-cache`` measures that
way.

    python code/benchmarks/bench_run.py [--repeat R] [--no-bytecode-cache]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from youbot_capstone.plot_process import ENV

REPO = Path(__file__).resolve().parents[2]
TARGET = 1.2  # run / floor

FLOOR = """
import io
import matplotlib
matplotlib.use("Agg")
from matplotlib.figure import Figure
t = [i * 0.01 for i in range(2100)]
fig = Figure(figsize=(9.0, 8.0))
for ax in fig.subplots(3, 1, sharex=True):
    ax.plot(t, [x * x for x in t])
for fmt in ("pdf", "png"):
    fig.savefig(io.BytesIO(), format=fmt, dpi=80)
"""


def _timed(cmd: list[str], cwd: str, env: dict[str, str]) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of one subprocess run."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=cwd, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=5, help="runs of each; the best is reported")
    parser.add_argument("--no-bytecode-cache", action="store_true",
                        help="compile every module from source in every run (as the environment says)")
    args = parser.parse_args(argv)
    env = dict(os.environ, MPLBACKEND="Agg")
    code = str(REPO / "code")
    env["PYTHONPATH"] = code + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    with tempfile.TemporaryDirectory() as tmp:
        if not args.no_bytecode_cache:
            env.pop("PYTHONDONTWRITEBYTECODE", None)
            env["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pycache")
        folder = Path(tmp) / "results" / "best"
        folder.mkdir(parents=True)
        shutil.copyfile(REPO / "results" / "best" / "task.toml", folder / "task.toml")
        run_cmd = [sys.executable, "-m", "youbot_capstone.cli", "run", "results/best"]
        floor_cmd = [sys.executable, "-c", FLOOR]
        if not args.no_bytecode_cache:  # fill the cache
            _timed(floor_cmd, tmp, env)
            _timed(run_cmd, tmp, env)
        one_env = dict(env, **{ENV: "0"})  # the plot drawn by the run's own process
        runs, floors, ones = [], [], []
        for _ in range(args.repeat):  # alternate, so that all see the same load
            floors.append(_timed(floor_cmd, tmp, env))
            runs.append(_timed(run_cmd, tmp, env))
            ones.append(_timed(run_cmd, tmp, one_env))
    print(f"{'whole process':58s} {'CPU s':>7s} {'wall s':>7s}")
    for name, samples in (("floor: matplotlib, 3 panels, PDF + PNG", floors),
                          ("youbot-capstone run results/best", runs),
                          (f"  the same, one process ({ENV}=0)", ones)):
        print(f"{name:58s} {min(s[0] for s in samples):7.3f} {min(s[1] for s in samples):7.3f}")
    cpu = min(s[0] for s in runs) / min(s[0] for s in floors)
    wall = min(s[1] for s in runs) / min(s[1] for s in floors)
    cache = "no bytecode cache" if args.no_bytecode_cache else "bytecode cached"
    print(f"run / floor: {cpu:.2f}× CPU, {wall:.2f}× wall   (target <= {TARGET}×; best of {args.repeat} "
          f"alternating runs each; {cache}; load average {os.getloadavg()[0]:.1f})")


if __name__ == "__main__":
    main()
