"""grade's 5 mm margin probe (grade.probe): it stops once the cube's fate is decided, and agrees with
the same probe replayed on the whole CSV."""

import numpy as np
import pytest

from conftest import RESULTS
from youbot_capstone.csv_io import read_csv
from youbot_capstone.grade.infer import DEFAULT_CUBE_GOAL, DEFAULT_CUBE_INITIAL, infer_csv
from youbot_capstone.grade.items import task_for
from youbot_capstone.grade.probe import carry_check, probe_replay
from youbot_capstone.grade.replays import DIRECTIONS, ReplayJob, probe_start, run_replays
from youbot_capstone.physics.margins import DIRECTIONS as AXES
from youbot_capstone.physics.margins import grasp_axes
from youbot_capstone.physics.replay import replay

pytest.importorskip("mujoco")


def _case(name, moved=None):
    """(task, CSV) of a results folder; ``moved`` (axis, metres) moves the task's cube, the CSV kept."""
    C = read_csv(RESULTS / name / "youbot.csv")
    if name == "newTask":
        f = infer_csv(C)
        task = task_for(f.cube_start, f.cube_goal)
    else:
        task = task_for(DEFAULT_CUBE_INITIAL, DEFAULT_CUBE_GOAL)
    if moved is not None:
        approach, closing = grasp_axes(task, C)
        axis, d = moved
        start = np.array(task.cube_initial, dtype=float)
        start[:2] += d * (approach if axis == "approach" else closing)
        task = task.with_changes(cube_initial=start)
    return task, C


def _shifted(task, C, direction, d=0.005):
    approach, closing = grasp_axes(task, C)
    which, sign = AXES[direction]
    start = np.array(task.cube_initial, dtype=float)
    start[:2] += d * sign * (approach if which == "approach" else closing)
    return task.with_changes(cube_initial=start)


@pytest.mark.parametrize("name, moved, expect", [
    ("best", None, {}),
    ("overshoot", None, {}),
    ("newTask", None, {}),
    # grasped 16 mm off-centre along the approach: it arrives 15 mm from the goal, 5 mm further misses it
    ("best", ("approach", 0.016), {"approach+": (False, "carried")}),
    # 26 mm off along the closing axis: the fingers push it onto the goal, 5 mm more and they close beside it
    ("best", ("closing", 0.026), {"closing+": (False, "never grasped"), "approach+": (False, "never grasped"),
                                  "closing-": (True, "replayed to the end")}),
])
def test_the_probe_agrees_with_the_same_probe_on_the_whole_csv(name, moved, expect):
    task, C = _case(name, moved)
    plain = replay(task, C)
    assert plain.success and carry_check(plain, C) is True
    cut = probe_start(C)
    assert cut > 0
    for d in DIRECTIONS:
        t = _shifted(task, C, d)
        probe, whole = probe_replay(t, C[cut:]), replay(t, C)
        assert probe.success == whole.success, (name, moved, d, probe, whole.reasons)
        assert (probe.lines < len(C) - cut) == (probe.how != "replayed to the end"), (d, probe)
        if d in expect:
            assert (probe.success, probe.how) == expect[d]
        else:
            assert probe.success and probe.how == "carried"
            x, y, _ = probe.predicted
            assert np.hypot(x - whole.cube_final[0], y - whole.cube_final[1]) < 0.002


def test_a_probe_is_replayed_to_the_end_when_the_plain_replay_does_not_confirm_the_carry(monkeypatch):
    import youbot_capstone.grade.probe as probe

    task, C = _case("best")
    job = dict(folder=0, task=task, configs=C)
    got = run_replays([ReplayJob(**job), ReplayJob(**job, direction="approach+")])
    assert got[0].carry_confirmed is True and [o.how for o in got[1].outcomes] == ["carried"]
    monkeypatch.setattr(probe, "carry_check", lambda result, configs: False)
    got = run_replays([ReplayJob(**job), ReplayJob(**job, direction="approach+")])
    assert got[0].carry_confirmed is False and [o.how for o in got[1].outcomes] == ["replayed to the end"]
    assert got[1].shifts["approach+"].holds_m == 0.005


class _Done:
    def __init__(self, value):
        self.value = value

    def result(self):
        return self.value


class _Client:
    """A stand-in for a Dask client: runs each job here, as the workers would, all before any result is read."""

    def map(self, fn, jobs, pure=False):
        return [_Done(fn(job)) for job in jobs]

    def cancel(self, futures):
        pass


def test_probes_run_beside_an_unconfirmed_plain_replay_are_replayed_to_the_end(monkeypatch):
    import youbot_capstone.grade.probe as probe

    task, C = _case("best")
    job = dict(folder=0, task=task, configs=C)
    monkeypatch.setattr(probe, "carry_check", lambda result, configs: False)
    got = run_replays([ReplayJob(**job), ReplayJob(**job, direction="closing-")], client=_Client())
    assert got[0].carry_confirmed is False and [o.how for o in got[1].outcomes] == ["replayed to the end"]
