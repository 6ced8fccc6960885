"""The committed results folders reproduce: log.txt and README.txt of a fresh run are the committed ones.

The runscripts run ``youbot-capstone run results/<name>`` from the repository root, and log.txt and
README.txt record that command and folder.  So the fresh run happens the same way, in a temporary
copy of the layout (``results/<name>/task.toml``) with the working directory at its root.

Byte for byte, except the physics replay's line of results/throw (the landing point, its distance
from the target, the flight and the resting point come from MuJoCo): that line is compared by value
(tests/committed.py: ±0.5 mm, ±0.2°, its words exactly) unless the installed versions are
.ci/lock.txt's, the environment that wrote the committed files, where it too is byte for byte.
"""

import importlib.util
import shutil

import pytest

from committed import after_marker, assert_reproduces, engine_values_differ, locked
from conftest import RESULTS
from youbot_capstone.cli import main

THROW_REPLAY = "physics replay ("  # results/throw's log.txt and README.txt: the MuJoCo replay's line


NO_SIM = importlib.util.find_spec("mujoco") is None  # a core-only install: a throw's README has no landing
THROW = pytest.param("throw", marks=pytest.mark.skipif(NO_SIM, reason="needs the sim extra"))


@pytest.mark.parametrize("name", ["best", "overshoot", "newTask", THROW])  # throw: README.txt holds its replay
def test_a_fresh_run_reproduces_the_committed_text_files(tmp_path, monkeypatch, capsys, name):
    folder = tmp_path / "results" / name
    folder.mkdir(parents=True)
    shutil.copyfile(RESULTS / name / "task.toml", folder / "task.toml")
    monkeypatch.chdir(tmp_path)
    assert main(["run", f"results/{name}"]) == 0
    assert "Done." in capsys.readouterr().out
    for file in ("log.txt", "README.txt"):  # (the CSV: test_simulation.py)
        assert_reproduces(folder / file, RESULTS / name / file, after_marker(THROW_REPLAY))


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
