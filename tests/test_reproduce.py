"""The committed results folders are what their runscripts write: ``python code/run_<name>.py``.

A runscript runs ``youbot-capstone run results/<name>`` from the repository root, and log.txt and
README.txt record that command and folder.  So each runscript runs here from a temporary copy of
the repository's layout (``code/run_<name>.py``, ``results/<name>/task.toml``) with the working
directory at its root, and every file it writes is compared with the committed one:

* the CSVs (youbot.csv, Xerr.csv, reference.csv) and task files: byte for byte (numpy and Python
  floats only);
* log.txt and README.txt: byte for byte, except the physics replay's line of results/throw (the
  landing point, its distance from the target, the flight and the resting point come from MuJoCo),
  which is compared by value (tests/committed.py: ±0.5 mm, ±0.2°, its words exactly);
* the figures (Xerr.pdf, Xerr.png, top_view.png: matplotlib's bytes): byte for byte under the lock.

Under the lock (installed versions = .ci/lock.txt, the environment that wrote results/*) every file
is byte for byte, the engine's line too: regenerating results there changes nothing.  The videos
(youbot.mp4, youbot_still.png) are written by ``replay --video``, not by the runscripts.
"""

import importlib.util
import runpy
import shutil

import pytest

from committed import after_marker, assert_reproduces, engine_values_differ, locked
from conftest import RESULTS, ROOT

THROW_REPLAY = "physics replay ("  # results/throw's log.txt and README.txt: the MuJoCo replay's line
VIDEO_FILES = {"youbot.mp4", "youbot_still.png"}  # replay --video's
FIGURES = {".pdf", ".png"}

NO_SIM = importlib.util.find_spec("mujoco") is None  # a core-only install: a throw's README has no landing
NO_PLAN = importlib.util.find_spec("ompl") is None
RUNSCRIPTS = ["best", "overshoot", "newTask", "milestone1", "milestone2",
              pytest.param("throw", marks=pytest.mark.skipif(NO_SIM, reason="needs the sim extra")),
              # its text files and CSVs: tests/test_obstacles_run.py in every environment; here under the
              # lock (for its figures, top_view.png too), where its planning (~5 s) adds what no other test does
              pytest.param("obstacles", marks=pytest.mark.skipif(NO_PLAN or not locked(),
                                                                 reason="needs the plan extra and the lock"))]


@pytest.mark.parametrize("name", RUNSCRIPTS)
def test_a_runscript_rewrites_its_committed_results_folder(tmp_path, monkeypatch, capsys, name):
    (tmp_path / "code").mkdir()
    script = shutil.copy(ROOT / "code" / f"run_{name}.py", tmp_path / "code")
    folder = tmp_path / "results" / name
    folder.mkdir(parents=True)
    if (RESULTS / name / "task.toml").exists():
        shutil.copyfile(RESULTS / name / "task.toml", folder / "task.toml")
    monkeypatch.chdir(tmp_path)
    assert runpy.run_path(script, run_name="not_main")["main"]([]) == 0
    committed = sorted(p for p in (RESULTS / name).iterdir() if p.name not in VIDEO_FILES)
    assert sorted(p.name for p in folder.iterdir()) == [p.name for p in committed]
    for path in committed:
        if path.suffix in FIGURES and not locked():
            continue
        assert_reproduces(folder / path.name, path, after_marker(THROW_REPLAY) if path.suffix == ".txt" else None)


COMMITTED_LANDING = ("physics replay (MuJoCo, 2 ms step): the cube first touches the floor at (0.3005, -1.1975), "
                     "2.6 mm from the target, after 0.834 m of flight; it comes to rest at (0.2970, -1.2154)")


@pytest.mark.parametrize("fresh", [
    COMMITTED_LANDING.replace("2.6 mm", "2.5 mm"),  # mujoco 4.2.0's last digit
    COMMITTED_LANDING.replace("(0.3005, -1.1975)", "(0.3009, -1.1971)"),  # 0.4 mm each way
    COMMITTED_LANDING.replace("0.834 m", "0.8344 m").replace("2.6 mm", "3.1 mm"),
    COMMITTED_LANDING.replace("cube first", "cube  first"),  # a column width
])
def test_an_engine_figure_within_its_tolerance_agrees(fresh):
    assert engine_values_differ(fresh, COMMITTED_LANDING) is None


@pytest.mark.parametrize("fresh, why", [
    (COMMITTED_LANDING.replace("2.6 mm", "3.2 mm"), "beyond ±0.5 mm"),
    (COMMITTED_LANDING.replace("(0.3005,", "(0.3011,"), "beyond ±0.0005 m"),
    (COMMITTED_LANDING.replace("2 ms step", "1 ms step"), "compared exactly"),
    (COMMITTED_LANDING.replace("first touches", "never touches"), "the words differ"),
    ("cube NOT at the goal (0.3 mm off)", "the words differ"),
])
def test_a_real_change_of_an_engine_figure_or_verdict_still_fails(fresh, why):
    committed = COMMITTED_LANDING if fresh.startswith("physics") else "cube at the goal (0.3 mm off)"
    assert why in engine_values_differ(fresh, committed)


def test_the_engine_line_by_value_and_a_changed_kinematic_digit_fails(tmp_path):
    committed = (RESULTS / "throw" / "log.txt").read_text()
    fresh = tmp_path / "log.txt"
    fresh.write_text(committed.replace("2.6 mm", "2.5 mm"))
    if locked():  # the lock's environment wrote the committed file: not even the engine's last digit moves
        with pytest.raises(AssertionError, match="byte for byte"):
            assert_reproduces(fresh, RESULTS / "throw" / "log.txt", after_marker(THROW_REPLAY))
    else:
        assert_reproduces(fresh, RESULTS / "throw" / "log.txt", after_marker(THROW_REPLAY))
    fresh.write_text(committed.replace("at 2.09 m/s", "at 2.08 m/s"))  # the kinematic check's release speed
    with pytest.raises(AssertionError, match=r"log\.txt"):
        assert_reproduces(fresh, RESULTS / "throw" / "log.txt", after_marker(THROW_REPLAY))
