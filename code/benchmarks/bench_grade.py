"""grade speed: the project's own results assembled as a submission, graded with and without physics.

    python code/benchmarks/bench_grade.py [--repeat 3] [--jobs 2] [--class-size 0] [--check-probes]

Builds the submission (README.txt, code/, results/{best,overshoot,newTask}) and its zip in a
temporary folder, then times side by side in one run, alternated, the best of ``--repeat`` each:

* the folder and the zip with ``--no-physics``;
* **plain**: the three plain replays alone (``--no-margins``, one process): the physics any grade needs;
* **full**: physics with the margin probes (3 plain replays + 12 probes), in ``--jobs`` processes;
* **full, 1 process**: the same one after another.

and prints full / plain (the target: within 2×) beside the load average, with the CPU time of each
(this process and its workers): on a shared machine the wall time of J processes says little.  ``--class-size N`` also
grades a folder of N copies of the submission in ``--jobs`` processes.  ``--check-probes`` replays
each folder's four 5 mm probes on the whole CSV too and prints whether they agree with the probes
``grade`` runs (``grade.probe.probe_replay``: from a line shortly before the grasp, stopping once the
cube's fate is decided), and how each of those stopped.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import tempfile
import time
import zipfile
from pathlib import Path

from youbot_capstone.grade import grade

ROOT = Path(__file__).resolve().parents[2]


def build(dest: Path) -> tuple[Path, Path]:
    sub = dest / "sub"
    (sub / "code").mkdir(parents=True)
    (sub / "README.txt").write_text("youbot-capstone: feedforward + PI control; see results/*/README.txt\n")
    for f in (ROOT / "code").glob("run_*.py"):
        shutil.copy(f, sub / "code" / f.name)
    for name in ("best", "overshoot", "newTask"):
        shutil.copytree(ROOT / "results" / name, sub / "results" / name)
    zpath = dest / "sub.zip"
    with zipfile.ZipFile(zpath, "w", zipfile.ZIP_DEFLATED) as zf:
        for p in sorted(sub.rglob("*")):
            zf.write(p, p.relative_to(sub).as_posix())
    return sub, zpath


def _cpu() -> float:
    """CPU seconds of this process and its finished children (the pool's workers once shut down)."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def check_probes(sub: Path) -> None:
    """Each 5 mm probe on the whole CSV against the one grade runs (``probe_replay`` from probe_start on)."""
    from youbot_capstone.csv_io import read_csv
    from youbot_capstone.grade.infer import DEFAULT_CUBE_GOAL, DEFAULT_CUBE_INITIAL, infer_csv
    from youbot_capstone.grade.items import task_for
    from youbot_capstone.grade.probe import probe_replay
    from youbot_capstone.grade.replays import DIRECTIONS, probe_start
    from youbot_capstone.physics.margins import DIRECTIONS as AXES
    from youbot_capstone.physics.margins import grasp_axes
    from youbot_capstone.physics.replay import replay

    for name in ("best", "overshoot", "newTask"):
        C = read_csv(sub / "results" / name / "youbot.csv")
        if name == "newTask":
            f = infer_csv(C)
            task = task_for(f.cube_start, f.cube_goal)
        else:
            task = task_for(DEFAULT_CUBE_INITIAL, DEFAULT_CUBE_GOAL)
        cut = probe_start(C)
        approach, closing = grasp_axes(task, C)
        same, how, lines = [], [], 0
        for d in DIRECTIONS:
            which, sign = AXES[d]
            u = sign * (approach if which == "approach" else closing)
            moved = list(task.cube_initial)
            moved[0] += 0.005 * u[0]
            moved[1] += 0.005 * u[1]
            t = task.with_changes(cube_initial=moved)
            probe = probe_replay(t, C[cut:])
            same.append(replay(t, C).success == probe.success)
            how.append(probe.how)
            lines += probe.lines
        print(f"probes of {name}: from line {cut} of {len(C)}, {lines / len(how):.0f} lines each ({', '.join(how)}); "
              f"agree with the whole CSV in {sum(same)}/{len(same)}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3, help="runs of each; the best is reported")
    parser.add_argument("--jobs", type=int, default=2, help="processes for the replays (default 2)")
    parser.add_argument("--class-size", type=int, default=0, help="also grade a folder of N submissions")
    parser.add_argument("--check-probes", action="store_true", help="compare the probes with whole-CSV probes")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        sub, zpath = build(Path(tmp))
        cases = [("folder, --no-physics", dict(path=sub, physics=False)),
                 ("zip, --no-physics", dict(path=zpath, physics=False)),
                 ("plain: 3 replays, 1 process", dict(path=sub, margins=False, jobs=1)),
                 (f"full: + 12 probes, {args.jobs} processes", dict(path=sub, jobs=args.jobs)),
                 ("full: + 12 probes, 1 process", dict(path=sub, jobs=1))]
        best: dict[str, float] = {}
        cpu: dict[str, float] = {}
        for _ in range(args.repeat):
            for label, kw in cases:
                c0, t0 = _cpu(), time.perf_counter()
                report = grade(**kw)
                dt, dc = time.perf_counter() - t0, _cpu() - c0
                best[label] = min(best.get(label, dt), dt)
                cpu[label] = min(cpu.get(label, dc), dc)
                assert report.verdict == "PASS", report.verdict
        for label, dt in best.items():
            print(f"grade {label:34s} best {dt:6.2f} s wall, {cpu[label]:6.2f} s CPU (with its workers)")
        plain = best["plain: 3 replays, 1 process"]
        full = best[f"full: + 12 probes, {args.jobs} processes"]
        print(f"full / plain = {full / plain:.2f} (target ≤ 2); load average {os.getloadavg()[0]:.1f}")
        if args.class_size:
            from youbot_capstone.grade.many import grade_class

            cls = Path(tmp) / "class"
            cls.mkdir()
            for i in range(args.class_size):
                shutil.copytree(sub, cls / f"student{i:02d}")
            t0 = time.perf_counter()
            cr = grade_class(cls, jobs=args.jobs)
            dt = time.perf_counter() - t0
            print(f"grade a class of {args.class_size}: {dt:.2f} s ({dt / args.class_size:.2f} s a submission, "
                  f"{args.jobs} processes); {sum(r.verdict == 'PASS' for r in cr.reports)} PASS")
        if args.check_probes:
            check_probes(sub)


if __name__ == "__main__":
    main()
