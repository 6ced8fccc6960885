"""The physics replays a grade needs, run together: in this process, in J local processes, or on Dask.

Grading one submission takes three plain replays (one a results folder) and, with margins, four
probes a folder that arrives: the cube's start moved ``items.MARGIN_WARN`` (5 mm) each way along the
gripper's approach and closing axes (``physics.margins.replay_margins``, one direction a probe, with
its own short bisection when the 5 mm shift fails).  Every replay is independent of the others, so
``run_replays`` hands all of them out at once: with more than one worker the probes start beside the
plain replays (and are dropped when their folder's plain replay fails).

A probe replays the CSV from ``probe_start`` on: the last line, at least ``PROBE_LEAD`` lines before
the first close, where {e} is ``PROBE_CLEARANCE`` or more above the floor.  Until then only the
robot moves (in Scene 6 it touches nothing but the cube), so the cube's fate is decided after that
line.  It stops once that fate is decided (``grade.probe.probe_replay``): the cube never grasped or
dropped away from the goal (fail), or held, lifted and still in the fingers for 0.5 s, when the put-down
is computed from that carried pose and the CSV's {e} at the release.  The computed put-down is kept
only when the folder's plain replay confirms it on its own cube (``grade.probe.carry_check``);
otherwise the probe is replayed to the end.  The plain replay, which gives the verdict, always
replays the whole CSV.
"""

from __future__ import annotations

import dataclasses
import importlib
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["ReplayJob", "run_job", "run_replays", "probe_start", "PROBE_LEAD", "PROBE_CLEARANCE", "DIRECTIONS"]

PROBE_LEAD = 100  # [lines] a probe starts at least 1 s before the first close ...
PROBE_CLEARANCE = 0.10  # [m] ... with {e} this high above the floor (the fingers clear of a 5 cm cube)
DIRECTIONS = ("approach+", "approach-", "closing+", "closing-")


@dataclass
class ReplayJob:
    """One replay: the plain one of a folder (``direction`` None) or one margin probe."""

    folder: int  #: index of the folder it belongs to
    task: Any
    configs: NDArray[np.float64]
    engine: str = "mujoco"
    direction: str | None = None  #: a key of ``physics.margins.DIRECTIONS`` for a probe
    shift: float = 0.005  #: [m] the probe's shift
    tolerance: float = 0.001  #: [m] the probe's bisection resolution when the shift fails
    predict: bool = True  #: a probe may stop once the cube sits still in the fingers (``grade.probe``)


def probe_start(configs: NDArray[np.float64]) -> int:
    """The first line a margin probe replays (see the module docstring); 0 when no later line qualifies."""
    from ..youbot import end_effector_poses

    C = np.asarray(configs, dtype=float)
    closes = np.flatnonzero((C[1:, 12] == 1.0) & (C[:-1, 12] == 0.0)) + 1
    if len(closes) == 0 or closes[0] <= PROBE_LEAD:
        return 0
    last = int(closes[0]) - PROBE_LEAD
    heights = end_effector_poses(C[: last + 1])[:, 2, 3]
    ok = np.flatnonzero(heights >= PROBE_CLEARANCE)
    return int(ok[-1]) if len(ok) else 0


def run_job(job: ReplayJob) -> Any:
    """Run one job: a ``ReplayResult`` (plain) or a ``Margins`` of one direction (probe)."""
    if job.direction is None:
        from ..physics.replay import replay
        from .probe import carry_check

        r = replay(job.task, job.configs, engine=job.engine)
        r.carry_confirmed = carry_check(r, job.configs)  # may the probes of this CSV stop at the carry?
        r.trace = None
        return r
    from .probe import probe_margins

    cut = probe_start(job.configs)
    return probe_margins(job.task, job.configs[cut:], job.direction, engine=job.engine, shift=job.shift,
                         tolerance=job.tolerance, predict=job.predict)


def _carried(result: Any) -> bool:
    """A probe's result used the carried prediction somewhere."""
    return any(o.how == "carried" for o in getattr(result, "outcomes", ()))


def _confirmed(plain: Any) -> bool:
    return plain is not None and not isinstance(plain, Exception) and getattr(plain, "carry_confirmed", None) is True


def _worker_start() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")


def _preload(jobs: Sequence[ReplayJob]) -> None:
    """Import the physics code (and the engine) here first: forked workers then start with it loaded."""
    try:
        from ..physics import margins, replay  # noqa: F401
        from ..physics.core import ENGINES
        from . import probe  # noqa: F401

        for engine in {job.engine for job in jobs}:
            if engine in ENGINES:
                importlib.import_module(ENGINES[engine].partition(":")[0], "youbot_capstone.physics")
    except ImportError:  # a missing extra: each job reports it as its result
        pass


def run_replays(jobs: Sequence[ReplayJob], *, workers: int = 1, client: Any = None,
                keep: Callable[[ReplayJob, dict[int, Any]], bool] | None = None) -> list[Any]:
    """Every job's result, in order (None for a job ``keep`` dropped).

    ``workers`` local processes (1: in this process, one after another), or the Dask ``client``.
    ``keep(job, plain)`` is asked before a probe runs (serially) or once its folder's plain replay is
    known (in parallel): False drops it.  An exception of a job is returned as its result.
    """
    plain: dict[int, Any] = {}
    results: list[Any] = [None] * len(jobs)

    def call(job: ReplayJob) -> Any:
        try:
            return run_job(job)
        except Exception as exc:  # noqa: BLE001 - a replay's failure is that folder's item, not the grade's
            return exc

    if client is None and (workers <= 1 or len(jobs) <= 1):
        for i, job in enumerate(jobs):
            if job.direction is not None and keep is not None and not keep(job, plain):
                continue
            if job.direction is not None and not _confirmed(plain.get(job.folder)):
                job = dataclasses.replace(job, predict=False)
            results[i] = call(job)
            if job.direction is None:
                plain[job.folder] = results[i]
        return results
    if client is not None:
        futures = client.map(run_job, list(jobs), pure=False)
        try:
            for i, fut in enumerate(futures):
                try:
                    results[i] = fut.result()
                except Exception as exc:  # noqa: BLE001 - a lost worker, a job's own error: that folder's
                    results[i] = exc
        finally:
            client.cancel(futures)
    else:
        _preload(jobs)
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), initializer=_worker_start) as pool:
            futures = [pool.submit(run_job, job) for job in jobs]
            for i, fut in enumerate(futures):
                try:
                    results[i] = fut.result()
                except Exception as exc:  # noqa: BLE001
                    results[i] = exc
    for i, job in enumerate(jobs):
        if job.direction is None:
            plain[job.folder] = results[i]
    for i, job in enumerate(jobs):
        if job.direction is None:
            continue
        if keep is not None and not keep(job, plain):
            results[i] = None
        elif _carried(results[i]) and not _confirmed(plain.get(job.folder)):
            results[i] = call(dataclasses.replace(job, predict=False))  # the plain replay did not confirm it
    return results
