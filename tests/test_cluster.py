"""Sweeps on a real Dask cluster: a scheduler and two workers on 127.0.0.1, started and stopped here.

The same seed must give the same per-task figures, summary and exit status as a local run, and a
worker killed in the middle of a sweep must not lose or duplicate a task.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

pytest.importorskip("distributed")

from youbot_capstone.cli import main  # noqa: E402
from youbot_capstone.sweep import SweepOptions, run_sweep  # noqa: E402


def _start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """(address, [worker processes]) of a scheduler and two single-threaded workers on loopback."""
    folder = tmp_path_factory.mktemp("cluster")
    sched_file = folder / "scheduler.json"
    procs = [_start(["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0",
                     "--no-dashboard", "--scheduler-file", str(sched_file)])]
    try:
        for _ in range(300):
            if sched_file.exists() and sched_file.stat().st_size:
                break
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        workers = [_start(["distributed.cli.dask_worker", address, "--nthreads", "1", "--nworkers", "1",
                           "--no-dashboard", "--name", f"w{i}"]) for i in range(2)]
        procs += workers
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for p in reversed(procs):
            _stop(p)


def _records(folder):
    return [json.loads(line) for line in (folder / "tasks.jsonl").read_text().splitlines()]


#: Tasks of the physics sweep: enough for both workers to take several (each task is a run, a check and
#: a replay, about a second on one core), few enough to keep the two sweeps of the comparison short.
PHYSICS_TASKS = 8


def test_cluster_sweep_with_physics_matches_a_local_run(cluster, tmp_path, capsys):
    address, _ = cluster
    local, remote = tmp_path / "local", tmp_path / "remote"
    n = str(PHYSICS_TASKS)
    assert main(["sweep", n, "--seed", "3", "--physics", "--jobs", "2", "--out", str(local), "--quiet"]) == 0
    assert main(["sweep", n, "--seed", "3", "--physics", "--scheduler", address, "--out", str(remote),
                 "--quiet"]) == 0
    a, b = _records(local), _records(remote)
    assert [r["index"] for r in b] == list(range(PHYSICS_TASKS))
    assert a == b  # every per-task figure, bit for bit (each task is a pure function of seed and index)
    assert "physics_position_mm" in b[0]["figures"]
    assert (local / "sweep.txt").read_text() == (remote / "sweep.txt").read_text()


def test_a_worker_killed_mid_sweep_loses_and_duplicates_nothing(cluster, tmp_path):
    address, workers = cluster
    seen: list[int] = []
    killed = threading.Event()

    def watch(outcome):
        seen.append(outcome.index)
        if len(seen) == 5 and not killed.is_set():
            os.killpg(workers[0].pid, signal.SIGKILL)  # the nanny and its worker, mid-sweep
            killed.set()

    status = run_sweep(24, seed=9, scheduler=address, out=tmp_path, progress=False,
                       options=SweepOptions(physics=False), on_outcome=watch)
    assert killed.is_set()
    assert sorted(seen) == list(range(24))  # each task reported exactly once
    local = tmp_path / "local"
    local.mkdir()
    assert run_sweep(24, seed=9, jobs=1, out=local, progress=False) == status
    assert _records(tmp_path) == _records(local)


def test_unreachable_scheduler_is_one_line_and_exit_2_within_10_s(tmp_path, capsys):
    t0 = time.perf_counter()
    assert main(["sweep", "3", "--scheduler", "tcp://127.0.0.1:9", "--out", str(tmp_path / "o")]) == 2
    assert time.perf_counter() - t0 < 10.0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tcp://127.0.0.1:9" in err
    assert not (tmp_path / "o").exists()  # nothing written
