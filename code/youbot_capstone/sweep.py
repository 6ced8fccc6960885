"""Random tasks from the envelope the program must handle, run and checked: ``youbot-capstone sweep``.

The envelope:

* the robot starts at any heading with its chassis within 0.3 m of the origin, wheels at any angle,
  the arm anywhere in J1 ∈ [-0.5, 0.5], J2 ∈ [-0.4, 0.4], J3, J4 ∈ [-1.2, -0.3], J5 ∈ [-0.5, 0.5];
* the cube's start and goal anywhere on the floor 0.4-2.5 m from the robot's start (uniform in
  area), at any yaw; one task in ten turns the goal by exactly π from the start;
* ``Tse_initial`` and the gains are the defaults (the course's Tse_initial), as a user who only
  moves the cube would leave them.

Each task is a pure function of ``(seed, index, options)`` (``run_one``): it is generated from
``numpy.random.default_rng([seed, i])``, run with ``simulate``, judged by ``check_csv`` and, with
``physics``, replayed.  So task i of a seed is the same whatever N, the number of processes, or the
machine that runs it: the sweep can run in a local process pool (the default) or on a Dask
distributed cluster (``scheduler``), and both give the same summary, failure files and exit status.

Results stream into a ``Summary`` as they arrive: it keeps counts, the worst value of each figure and
the failures, never a task's CSV, so memory does not grow with N beyond a few bytes a task.  A
worker sends back only what the summary and tasks.jsonl need (verdict, problems, figures: about
0.75 kB pickled); the task file of a failure is generated again where it is reported
(``task_toml``), and tasks.jsonl is written line by line as the records arrive, in task order.
"""

from __future__ import annotations

import contextlib
import gc
import json
import math
import os
import sys
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import files
from .cluster import CLUSTER_HINT, SchedulerError, connect, parse_address
from .envelope import ENVELOPE, random_task_dict
from .errors import safe_text
from .task import dumps_toml, parse_task

__all__ = [
    "ENVELOPE",
    "SweepOptions",
    "SweepOutcome",
    "Summary",
    "random_task_dict",
    "run_one",
    "run_sweep",
    "task_toml",
    "SchedulerError",
    "CLUSTER_HINT",
    "parse_address",
    "MAX_TASKS",
    "MAX_SEED",
]

#: Tasks a sweep may run: at 0.05-0.15 s a task, 10⁶ is a day of one core, and the summary keeps a
#: few bytes a task (the indices seen); more is a typo.
MAX_TASKS = 1_000_000
#: The largest --seed: numpy's seed sequence takes any integer, but a task file names the seed and
#: a 64-bit one is more than any sweep needs.
MAX_SEED = 2**63 - 1
#: Tasks in flight at once per worker (local processes or Dask workers): work is submitted as
#: results come back, so memory does not grow with N (a list of N tasks of 10⁹ is gigabytes).
IN_FLIGHT = 8
#: [s] how often a cluster sweep looks at its connection while it waits for results.
POLL_S = 5.0
#: [s] a scheduler unreachable this long ends a cluster sweep (the client reconnects meanwhile:
#: Dask's default connect timeout is 30 s).
LOST_SCHEDULER_S = 60.0
#: Failures printed in full after the summary (all of them are saved with --out).
PRINTED_FAILURES = 20
#: The garbage collector's thresholds while tasks run: a control loop allocates about a container a
#: step that lives until the run ends, so the default (700, 10, 10) collects ~25 times a task and
#: walks every object of the process (numpy's, the modules') at each full collection.  A task's
#: lists and tuples hold no cycles (reference counting frees them), so collecting rarely only saves
#: time (3-4 % of a task); the modules' objects are also frozen out of the collector (``gc.freeze``)
#: once the imports are done.
GC_THRESHOLDS = (50_000, 20, 20)


@dataclass(frozen=True)
class SweepOptions:
    """What each task of a sweep does beyond run + check (picklable: it travels to the workers)."""

    physics: bool = False  #: also replay the CSV in the physics stand-in
    obstacles: int = 0  #: random boxes and cylinders added to each task (planned around with OMPL)
    throw: bool = False  #: throw tasks (``throw.sweep``): random targets, replayed (physics implied)
    engine: str = "mujoco"  #: with physics: "mujoco", "bullet", "ode", "both" or "all" (replayed in each, compared)


@dataclass
class SweepOutcome:
    """One task's result: small (figures and the task file's text, never the CSV)."""

    index: int
    ok: bool
    problems: list[str] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)
    toml: str = ""
    seconds: float = 0.0
    planning_failed: bool = False  #: no collision-free path was found (reported apart from wrong CSVs)

    def record(self) -> dict[str, Any]:
        """The outcome as one JSON-ready record (a line of tasks.jsonl); no timing, so it reproduces."""
        def plain(v: Any) -> Any:
            if isinstance(v, (float, np.floating)):
                return float(v) if math.isfinite(v) else None
            return int(v) if isinstance(v, np.integer) else v

        figures = {k: plain(v) for k, v in self.figures.items()}
        return {"index": self.index, "ok": self.ok, "problems": self.problems, "figures": figures}


def _task_dict(seed: int, index: int, options: SweepOptions) -> dict[str, Any]:
    if options.throw:
        from .throw.sweep import random_throw_task_dict

        return random_throw_task_dict(seed, index)
    return random_task_dict(seed, index, options.obstacles)


def task_toml(seed: int, index: int, options: SweepOptions | bool = False) -> str:
    """The task file of task ``(seed, index)`` with ``options`` (what a failure is saved as)."""
    if isinstance(options, bool):
        options = SweepOptions(physics=options)
    return dumps_toml(_task_dict(seed, index, options))


def run_one(args: tuple[int, int, SweepOptions | bool]) -> SweepOutcome:
    """Generate, run and check task ``(seed, index)`` with ``options`` (a bool means ``physics``).

    A pure function of its argument, top-level so worker processes (and Dask workers) can call it.
    The outcome carries the task file's text only if the task failed (``task_toml`` makes it again).
    """
    from .check import check_csv
    from .simulation import simulate

    seed, index, options = args
    if isinstance(options, bool):
        options = SweepOptions(physics=options)
    t0 = time.perf_counter()
    data = _task_dict(seed, index, options)
    toml = dumps_toml(data)
    try:
        task = parse_task(data, source=f"sweep:{seed}:{index}", text=toml)
        result = simulate(task)
        configs = np.round(result.configs, 8)  # the values the CSV's 8 decimals hold
        verdict = check_csv(task, configs)
        problems, figures = list(verdict.problems), dict(verdict.figures)
        figures["lines"] = len(configs)
        transits = getattr(result.plan, "transits", None)
        if transits is not None:
            figures["planning_s"] = transits.planning_time
        if options.throw:
            from .throw.sweep import replay_throw

            problems += replay_throw(task, configs, figures, result.plan)
        elif options.physics:
            from .physics.agreement import replay_figures

            more, trouble = replay_figures(task, configs, options.engine)  # "both", "all": compared too
            figures.update(more)
            problems.extend(trouble)
    except Exception as exc:  # a task the program refuses or crashes on is a failure to report
        problems, figures = [f"{type(exc).__name__}: {exc}"], {}
        if type(exc).__name__ == "NoPathError":
            return SweepOutcome(index, False, problems, figures, toml, time.perf_counter() - t0, True)
    return SweepOutcome(index, not problems, problems, figures, "" if not problems else toml,
                        time.perf_counter() - t0)


# --- the summary ---------------------------------------------------------------------------------

#: (figure key, label, unit, badness): the summary reports the task where badness is largest.
_WORST = [
    ("grasp_horizontal_mm", "grasp, horizontal", "mm", abs),
    ("grasp_vertical_mm", "grasp, vertical", "mm", abs),
    ("grasp_axis_deg", "closing axis", "°", abs),
    ("grasp_hold_mm", "motion during close", "mm", abs),
    ("release_position_mm", "release position", "mm", abs),
    ("release_yaw_deg", "release yaw", "°", abs),
    ("release_height_mm", "release height", "mm", abs),
    ("release_hold_mm", "motion during open", "mm", abs),
    ("max_wheel_speed", "wheel speed", "rad/s", abs),
    ("max_joint_speed", "joint speed", "rad/s", abs),
    ("joint_limit_excess_rad", "joint-limit excess", "rad", abs),
    ("odometry_error", "odometry error", "", abs),
    ("self_clearance_mm", "self-clearance (smallest)", "mm", lambda v: -v),
    ("obstacle_clearance_mm", "obstacle clearance (smallest)", "mm", lambda v: -v),
    ("planning_s", "planning time", "s", abs),
    ("physics_position_mm", "physics: cube position error", "mm", abs),
    ("physics_yaw_deg", "physics: cube yaw error", "°", abs),
    ("physics_slip_mm", "physics: slip in the grasp", "mm", abs),
    ("landing_error_mm", "throw: landing error", "mm", abs),
    ("landing_dt_shift_mm", "throw: landing shift at 1 ms", "mm", abs),
    ("bullet_position_mm", "bullet: cube position error", "mm", abs),
    ("bullet_yaw_deg", "bullet: cube yaw error", "°", abs),
    ("bullet_slip_mm", "bullet: slip in the grasp", "mm", abs),
    ("ode_position_mm", "ode: cube position error", "mm", abs),
    ("ode_yaw_deg", "ode: cube yaw error", "°", abs),
    ("ode_slip_mm", "ode: slip in the grasp", "mm", abs),
    ("gap_mujoco_bullet_mm", "engines: mujoco-bullet apart", "mm", abs),
    ("gap_mujoco_ode_mm", "engines: mujoco-ode apart", "mm", abs),
    ("gap_bullet_ode_mm", "engines: bullet-ode apart", "mm", abs),
    ("engines_gap_mm", "engines: landing points apart", "mm", abs),
]


class Summary:
    """Streaming summary of a sweep: feed outcomes in any order with ``add``; ``lines`` reports.

    Keeps the count, for each figure the worst value and its task, and the failures (their problems
    and task files: a few hundred bytes each).  Ties go to the lowest task index, so the report does
    not depend on the order in which workers finish.
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.done = 0
        self.ok = 0
        self.worst: dict[str, tuple[float, float, int]] = {}
        self.failures: list[SweepOutcome] = []
        self.no_path = 0  #: failures that are "no collision-free path" (not a wrong CSV)
        self.throws: list[dict[str, Any]] = []  #: each throw's few landing figures (for percentiles)
        self._seen: set[int] = set()
        self.compared = self.agreed = 0  #: tasks replayed in several engines, and how many verdicts agreed

    def add(self, o: SweepOutcome) -> None:
        if o.index in self._seen:  # a rescheduled task reported twice counts once
            return
        self._seen.add(o.index)
        self.done += 1
        self.ok += o.ok
        for key, _, _, badness in _WORST:
            if key in o.figures:
                v = float(o.figures[key])
                cand = (badness(v), v, o.index)
                best = self.worst.get(key)
                if best is None or (cand[0], -cand[2]) > (best[0], -best[2]):
                    self.worst[key] = cand
        if "engines_agree" in o.figures:
            self.compared += 1
            self.agreed += bool(o.figures["engines_agree"])
        if not o.ok:
            self.failures.append(o)
            self.no_path += o.planning_failed
        if "throw_speed" in o.figures:
            self.throws.append({k: o.figures.get(k) for k in ("landing_error_mm", "flight_m", "throw_speed",
                                                              "landing_dt_shift_mm")})

    def lines(self, elapsed: float | None = None) -> list[str]:
        """The report: success rate, worst figures (timing only if ``elapsed`` is given)."""
        n = max(1, self.done)
        head = f"{self.ok}/{self.done} tasks right ({100.0 * self.ok / n:.1f} %)"
        if elapsed is not None:
            head += f" in {elapsed:.1f} s ({elapsed / n * 1000:.0f} ms a task of wall time)"
        out = [head]
        if self.no_path:
            out.append(f"  of the failures: {self.no_path} planning failures (no collision-free path found), "
                       f"{self.done - self.ok - self.no_path} wrong CSVs or errors")
        out.append("worst figures over all tasks:")
        for key, label, unit, badness in _WORST:
            if key in self.worst:
                _, v, i = self.worst[key]
                out.append(f"  {label:30s} {abs(v) if badness is abs else v:10.4g} {unit:6s} (task {i})")
        if self.throws:
            from .throw.sweep import throw_summary

            out += throw_summary(self.throws, self.done)
        if self.compared:
            out.append(f"engines: the verdicts agree on {self.agreed}/{self.compared} tasks")
        return out


# --- executors -------------------------------------------------------------------------------------


def _worker_start() -> None:
    """Each local worker process, once: the imports a task needs done, then the collector tuned."""
    from . import check, simulation  # noqa: F401  (imported once, before the first task's clock)

    gc.freeze()
    gc.set_threshold(*GC_THRESHOLDS)


@contextlib.contextmanager
def _tuned_gc() -> Iterator[None]:
    """``_worker_start``'s collector settings in this process, restored afterwards."""
    before = gc.get_threshold()
    gc.freeze()
    gc.set_threshold(*GC_THRESHOLDS)
    try:
        yield
    finally:
        gc.set_threshold(*before)
        gc.unfreeze()


def _run_chunk(chunk: list[tuple[int, int, SweepOptions]]) -> list[SweepOutcome]:
    return [run_one(w) for w in chunk]


def _local(work: Iterable[tuple[int, int, SweepOptions]], jobs: int, n: int) -> Iterator[SweepOutcome]:
    if jobs <= 1:
        with _tuned_gc():
            for w in work:
                yield run_one(w)
        return
    # Chunks of a few tasks: each chunk is one round trip through the pool's pipes, and small chunks
    # keep every process busy to the end (a task takes 50-150 ms; 16-task chunks left up to 2 s of
    # one worker's tail alone).  At most IN_FLIGHT chunks a worker are submitted at once, more as
    # they finish (``pool.map`` would submit all N up front).
    size = max(1, min(4, n // (8 * jobs)))
    items = iter(work)
    with ProcessPoolExecutor(max_workers=jobs, initializer=_worker_start) as pool:
        pending: deque[Any] = deque()

        def submit() -> bool:
            chunk = [w for _, w in zip(range(size), items)]
            if chunk:
                pending.append(pool.submit(_run_chunk, chunk))
            return bool(chunk)

        while len(pending) < IN_FLIGHT * jobs and submit():
            pass
        try:
            while pending:
                outcomes = pending.popleft().result()
                submit()
                yield from outcomes
        finally:
            for fut in pending:
                fut.cancel()


def _dask(work: Iterable[tuple[int, int, SweepOptions]], client: Any) -> Iterator[SweepOutcome]:
    """Submit the tasks to the cluster and yield outcomes as they finish.

    At most ``IN_FLIGHT`` tasks a worker thread are submitted at once, more as they finish.  Each
    task is a pure function of its argument (``pure=True`` keys it by its value), so a task whose
    worker dies is simply recomputed elsewhere by the scheduler: nothing is lost, and
    ``Summary.add`` ignores a second report of the same index.  The wait for results is a poll of
    ``POLL_S``: a client that has lost its scheduler for ``LOST_SCHEDULER_S`` ends the sweep with
    ``SchedulerError`` instead of waiting forever.
    """
    from distributed import wait

    items = iter(work)
    threads = max(1, sum(client.nthreads().values()))
    live = {client.submit(run_one, w, pure=True, retries=2) for _, w in zip(range(IN_FLIGHT * threads), items)}
    lost_since: float | None = None
    try:
        while live:
            try:
                with client.as_current():  # wait() looks for the current client (this one is not the default)
                    done, _ = wait(list(live), timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            if not done:
                if client.status == "running":
                    lost_since = None
                elif lost_since is None:
                    lost_since = time.monotonic()
                elif time.monotonic() - lost_since > LOST_SCHEDULER_S:
                    raise SchedulerError(f"--scheduler: the connection to the Dask scheduler was lost for more "
                                         f"than {LOST_SCHEDULER_S:g} s")
                continue
            for fut in sorted(done, key=lambda f: f.key):
                live.discard(fut)
                outcome = fut.result()
                fut.release()
                w = next(items, None)
                if w is not None:
                    live.add(client.submit(run_one, w, pure=True, retries=2))
                yield outcome
    finally:
        client.cancel(list(live))


def _bar(done: int, total: int, failed: int, t0: float) -> str:
    width = 30
    filled = int(width * done / total)
    rate = done / max(1e-9, time.perf_counter() - t0)
    return (f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total}  failed {failed}  "
            f"{rate:.1f} tasks/s")


def _failure_name(seed: int, index: int) -> str:
    return f"task_{seed}_{index:05d}.toml"


def run_sweep(n: int, *, seed: int = 0, jobs: int = 1, physics: bool = False, out: Path | None = None,
              progress: bool = True, scheduler: str | None = None,
              options: SweepOptions | None = None,
              on_outcome: Callable[[SweepOutcome], None] | None = None) -> int:
    """Run ``n`` random tasks; print the report; 0 if all were right, else 1.

    ``scheduler`` (a Dask scheduler's address) runs the tasks on that cluster instead of ``jobs``
    local processes; ``SchedulerError`` if it cannot be reached.  With ``out``, writes there
    ``sweep.txt`` (the report), ``tasks.jsonl`` (one record per task, in task order) and
    ``failures/task_<seed>_<index>.toml`` for each failed task.  ``on_outcome`` is called with each
    outcome as it arrives (in completion order), e.g. to watch a long sweep from a notebook.
    """
    opts = options or SweepOptions(physics=physics)
    if not 1 <= n <= MAX_TASKS:
        raise ValueError(f"n must be from 1 to {MAX_TASKS:,}, got {n}")
    work = ((seed, i, opts) for i in range(n))  # made as the workers take them: memory does not grow with n
    client = connect(scheduler) if scheduler is not None else None
    t0 = time.perf_counter()
    summary = Summary(n)
    show = progress and n > 1
    with contextlib.ExitStack() as stack:
        records = stack.enter_context(_RecordWriter(out / "tasks.jsonl")) if out is not None else None
        try:
            source: Iterable[SweepOutcome] = _local(work, jobs, n) if client is None else _dask(work, client)
            for o in source:
                summary.add(o)
                if on_outcome is not None:
                    on_outcome(o)
                if records is not None:
                    records.add(o.index, o.record())
                if show:
                    print(_bar(summary.done, n, len(summary.failures), t0), end="", file=sys.stderr, flush=True)
        finally:
            if client is not None:
                client.close()
    if show:
        print(file=sys.stderr)
    elapsed = time.perf_counter() - t0
    failures = sorted(summary.failures, key=lambda o: o.index)
    for o in failures:
        if not o.toml:  # the worker sends a task file only with a failure it found itself
            o.toml = task_toml(seed, o.index, opts)
    report = summary.lines(elapsed)
    if out is not None:
        _write_outputs(out, seed, summary, failures)
    print("\n".join(report))
    for o in failures[:PRINTED_FAILURES]:
        where = f" (saved as {safe_text(out / 'failures' / _failure_name(seed, o.index))})" if out else ""
        print(f"\nFAILED task {o.index}{where}: " + "; ".join(o.problems))
        print(o.toml.rstrip())
    if len(failures) > PRINTED_FAILURES:
        print(f"\n... and {len(failures) - PRINTED_FAILURES} more failures"
              + (f" in {safe_text(out / 'failures')}" if out else ""))
    return 0 if not failures else 1


class _RecordWriter:
    """tasks.jsonl written as the records arrive, in task order (a record that arrives early waits
    for the ones before it), to a temporary name renamed into place when every task has reported
    (``files.staged``)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.next = 0
        self.waiting: dict[int, dict[str, Any]] = {}

    def __enter__(self) -> _RecordWriter:
        self._staged = files.staged(self.path, "--out")
        self.tmp = self._staged.__enter__()
        self.file = open(self.tmp, "w", encoding="utf-8")
        return self

    def add(self, index: int, record: dict[str, Any]) -> None:
        if index < self.next or index in self.waiting:  # a rescheduled task reported twice
            return
        self.waiting[index] = record
        while self.next in self.waiting:
            self.file.write(json.dumps(self.waiting.pop(self.next), sort_keys=True, allow_nan=False) + "\n")
            self.next += 1

    def __exit__(self, kind: object, *_: object) -> None:
        for i in sorted(self.waiting):  # only if some task never reported (an interrupted sweep)
            self.file.write(json.dumps(self.waiting[i], sort_keys=True, allow_nan=False) + "\n")
        self.file.close()
        self._staged.__exit__(kind, *_)  # renamed into place, or (on an exception) removed


def _write_outputs(out: Path, seed: int, summary: Summary, failures: list[SweepOutcome]) -> None:
    """sweep.txt without timings (it reproduces) and the failing task files (tasks.jsonl is streamed)."""
    if failures:
        files.write_files(out / "failures", {_failure_name(seed, o.index): o.toml.encode() for o in failures}, "--out")
    files.write_files(out, {"sweep.txt": ("\n".join(summary.lines()) + "\n").encode()}, "--out")


def _main(argv: list[str]) -> int:  # pragma: no cover - convenience
    return run_sweep(int(argv[0]) if argv else 10, jobs=os.cpu_count() or 1)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(_main(sys.argv[1:]))

