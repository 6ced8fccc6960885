"""`check`: one criterion per function, two rule sets (this project's and Scene 6's), CSVs from other solvers."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from conftest import RESULTS
from youbot_capstone.check import (
    FAIL,
    PASS,
    PROJECT_LIMITS,
    REPORTED,
    RULES,
    SCENE6_LIMITS,
    Limit,
    check_csv,
    cube_poses_from_csv,
    thresholds_text,
)
from youbot_capstone.check import CriterionResult as Result
from youbot_capstone.cli import CHECK_HELP, check_help, main
from youbot_capstone.csv_io import csv_text, read_csv
from youbot_capstone.simulation import simulate
from youbot_capstone.task import default_task, dumps_toml

#: Every figure key the verdict had before the criteria split (outputs.py, sweep.py, the JSON read them).
LEGACY_FIGURES = {
    "lines", "start_error", "odometry_error", "max_joint_speed", "max_wheel_speed", "joint_limit_excess_rad",
    "self_clearance_mm", "grasp_line", "grasp_horizontal_mm", "grasp_vertical_mm", "grasp_axis_deg",
    "grasp_pitch_deg", "grasp_hold_mm", "release_line", "carry_lowest_corner_mm", "release_position_mm",
    "release_height_mm", "release_tilt_deg", "release_yaw_deg", "release_hold_mm", "rotation_at_release_deg",
}


@pytest.fixture(scope="module")
def written(default_result):
    """The default task's CSV as written (8 decimals)."""
    return np.loadtxt(csv_text(default_result.configs).splitlines(), delimiter=",")


def test_project_rules_give_one_result_per_criterion_and_keep_every_figure(written):
    v = check_csv(default_task(), written)
    assert v.ok and v.rules == "project" and v.problems == []
    assert len(v.results) == len(RULES["project"])  # every criterion applies to a right CSV
    assert [r.name for r in v.results][:2] == ["first_line", "odometry"]
    assert all(r.verdict == PASS for r in v.results if r.name != "joint_limits")
    assert LEGACY_FIGURES <= set(v.figures)
    assert v.figures["grasp_line"] == 1011 and v.figures["release_line"] == 1937
    g = v.result("grasp_horizontal")
    assert g.unit == "mm" and g.limit == pytest.approx(10.0) and g.figure == v.figures["grasp_horizontal_mm"]
    assert g.message.endswith("(≤ 10 mm)")


def test_messages_are_written_from_the_limit_table(written, monkeypatch):
    monkeypatch.setitem(PROJECT_LIMITS, "grasp_horizontal", Limit(0.0000001, "mm", "within {limit}"))
    monkeypatch.setitem(PROJECT_LIMITS, "release_yaw", Limit(math.radians(2.5), "°", "within {limit}"))
    v = check_csv(default_task(), written)
    # 1.2 µm > 0.1 µm: the tightened limit fails, and the message says the new number
    assert not v.ok and v.problems == [v.result("grasp_horizontal").message]
    assert v.problems[0].endswith("(> 0.0001 mm)")
    assert v.result("release_yaw").message.endswith("(≤ 2.5°)")
    assert "within 0.0001 mm" in thresholds_text("project")


def test_check_help_is_generated_from_the_same_tables(monkeypatch):
    flat = " ".join(check_help().split())
    for rules in ("project", "scene6"):
        for line in thresholds_text(rules):
            assert line in flat
    monkeypatch.setitem(SCENE6_LIMITS, "put_down_position", Limit(0.025, "mm", "put within {limit}"))
    assert "put within 25 mm" in " ".join(check_help().split())
    assert not re.search(r"\d\s*(mm|°|rad)", CHECK_HELP)  # the template repeats no threshold by hand


def test_json_has_the_per_criterion_list(written):
    d = json.loads(json.dumps(check_csv(default_task(), written, rules="scene6").to_dict(), allow_nan=False))
    assert d["ok"] is True and d["rules"] == "scene6"
    names = [c["name"] for c in d["criteria"]]
    assert names[:3] == ["csv_values", "gripper_events", "held_closed"]
    verdicts = {c["name"]: c["verdict"] for c in d["criteria"]}
    assert verdicts["joint_speed"] == verdicts["odometry"] == REPORTED
    assert verdicts["put_down_position"] == PASS
    assert all({"figure", "limit", "unit", "message", "required"} <= set(c) for c in d["criteria"])
    assert d["gripper_events"] == [[1011, 1], [1937, 0]]
    assert any("physics replay" in n for n in d["notes"])


def test_unknown_rule_set_is_refused(written):
    with pytest.raises(ValueError, match="rules: must be one of project, scene6"):
        check_csv(default_task(), written, rules="coppelia")


def test_a_rule_set_is_a_list_edit(written, monkeypatch):
    """A throw swaps the release criteria for a mid-air one: a new list, no other change."""
    def release_mid_air(f):
        return None if f.open is None else Result("release_mid_air", FAIL, f"opens at line {f.open}")

    release = {"release_position", "release_yaw", "release_height", "release_tilt", "carry_above_floor"}
    throw = [c for c in RULES["project"] if getattr(c, "__name__", "") not in release] + [release_mid_air]
    monkeypatch.setitem(RULES, "throw", throw)
    v = check_csv(default_task(), written, rules="throw")
    assert v.problems == ["opens at line 1937"]
    assert "release_position_mm" not in v.figures and "grasp_horizontal_mm" in v.figures


# --- gripper events ----------------------------------------------------------------------------


def test_every_gripper_change_is_reported_and_the_open_follows_the_close(written):
    C = written.copy()
    C[:5, 12] = 1.0  # closed at the start, opened at line 5: the open before the close is not "the open"
    C[2050:, 12] = 1.0  # ... and closed again after the release
    project = check_csv(default_task(), C)
    assert "the gripper changes again at line 2050 after the release" in project.problems
    assert "the first line" not in " ".join(project.problems)
    s6 = check_csv(default_task(), C, rules="scene6")
    events = s6.result("gripper_events")
    assert events.verdict == PASS
    assert "gripper closed at line 0" in events.message
    assert "opens at line 5 (0.05 s), closes at line 1011 (10.11 s), opens at line 1937 (19.37 s), closes at " \
           "line 2050 (20.50 s)" in events.message
    assert s6.figures["grasp_line"] == 1011 and s6.figures["release_line"] == 1937
    assert s6.ok  # Scene 6 judges the cube's fate; a later close of the empty gripper is reported


def test_a_close_shorter_than_63_lines_fails_both_rule_sets(written):
    C = written.copy()
    C[1011 + 40 : 1937, 12] = 0.0  # opens 40 lines after closing
    for rules in ("project", "scene6"):
        v = check_csv(default_task(), C, rules=rules)
        held = v.result("held_closed")
        assert held.verdict == FAIL and held.figure == 40 and held.message.endswith("(< 63 lines)"), rules


def test_no_close_or_no_open_fails_and_skips_what_needs_them(written):
    C = written.copy()
    C[:, 12] = 0.0
    v = check_csv(default_task(), C, rules="scene6")
    assert v.problems == ["the gripper never closes (gripper open at line 0; changes: none)"]
    assert v.result("finger_overlap") is None and "grasp_line" not in v.figures
    C = written[:1500].copy()
    v = check_csv(default_task(), C, rules="scene6")
    assert v.problems[0].startswith("the gripper never opens after the grasp")
    assert v.result("between_fingers_y").verdict == PASS and v.result("put_down_position") is None


def test_gripper_values_other_than_0_and_1_stop_the_check(written):
    C = written.copy()
    C[3, 12] = 0.5
    for rules in ("project", "scene6"):
        v = check_csv(default_task(), C, rules=rules)
        assert v.problems == ["gripper values other than 0 and 1"]
        assert v.results[-1].name == "csv_values"


# --- Scene 6's rules -----------------------------------------------------------------------------


def test_scene6_fails_a_cube_beside_the_fingers_and_a_close_in_mid_air(written):
    task = default_task()
    beside = task.with_changes(cube_initial=task.cube_initial + [0.0, 0.03, 0.0])  # 3 cm along y_e
    v = check_csv(beside, written, rules="scene6")
    assert [r.name for r in v.results if r.failed] == ["between_fingers_y"]
    assert v.result("between_fingers_y").figure == pytest.approx(30.0, abs=0.5)
    ahead = task.with_changes(cube_initial=task.cube_initial + [0.04, 0.0, 0.0])  # 4 cm along x_e
    assert [r.name for r in check_csv(ahead, written, rules="scene6").results if r.failed] == [
        "between_fingers_x", "put_down_position"]
    C = written.copy()
    C[925:1937, 12] = 1.0  # closes 15 lines into the descent: {e} about 9 cm above the grasp
    v = check_csv(task, C, rules="scene6")
    overlap = v.result("finger_overlap")
    assert overlap.verdict == FAIL and overlap.figure < 0 and overlap.message.endswith("(≤ 0 mm)")


def test_scene6_judges_the_put_down_as_loosely_as_the_replay(written):
    task = default_task()
    near = task.with_changes(cube_goal=task.cube_goal + [0.015, 0.0, math.radians(7)])
    assert not check_csv(near, written).ok  # this project: 15 mm > 10 mm, 7° > 5°
    assert check_csv(near, written, rules="scene6").ok  # Scene 6: within the replay's 2 cm and 10°
    far = task.with_changes(cube_goal=task.cube_goal + [0.0, 0.025, math.radians(12)])
    failed = [r.name for r in check_csv(far, written, rules="scene6").results if r.failed]
    assert failed == ["put_down_position", "put_down_yaw"]


def test_scene6_put_down_tolerances_are_the_replays():
    replay = pytest.importorskip("youbot_capstone.physics.replay")
    assert SCENE6_LIMITS["put_down_position"].value == replay.POSITION_TOLERANCE
    assert SCENE6_LIMITS["put_down_yaw"].value == replay.YAW_TOLERANCE


def test_cube_poses_from_the_csv_alone():
    taken, put = cube_poses_from_csv(read_csv(RESULTS / "best" / "youbot.csv"))
    np.testing.assert_allclose(taken, [1.0, 0.0, 0.0], atol=1e-3)
    np.testing.assert_allclose(put, [0.0, -1.0, 0.0], atol=1e-3)  # -π/2 ≡ 0 modulo the cube's 90°
    taken, put = cube_poses_from_csv(read_csv(RESULTS / "newTask" / "youbot.csv"))
    np.testing.assert_allclose(taken[:2], [-1.0, 0.8], atol=1e-3)
    assert math.remainder(taken[2] - 0.6, math.pi / 2) == pytest.approx(0.0, abs=1e-3)
    np.testing.assert_allclose(put[:2], [1.4, -0.6], atol=1e-3)
    assert math.remainder(put[2] - 2.0, math.pi / 2) == pytest.approx(0.0, abs=1e-3)
    assert cube_poses_from_csv(np.zeros((5, 13))) is None


# --- CSVs written the way other solvers write them -----------------------------------------------

FOREIGN = {
    "joint_limits_off": {"joint_limits": None},
    "pitch_45deg": {"joint_limits": None, "grasp_pitch": 3 * math.pi / 4},
    "k2": {"k": 2},
    "slow_8000_lines": {"max_linear_speed": 0.068, "max_angular_speed": 0.165},
}
#: What this project's rules say when the foreign CSV is checked against the default task.
PROJECT_PROBLEMS = {
    "joint_limits_off": [],  # (this task's arm happens to stay within the limits)
    "pitch_45deg": ["a joint leaves the task's limits", "approach axis 30.0° off the planned pitch"],
    "k2": [],
    "slow_8000_lines": [],
}


@pytest.fixture(scope="module")
def foreign(tmp_path_factory):
    """Each foreign-style CSV simulated once, written to a file as it would be handed in."""
    folder = tmp_path_factory.mktemp("foreign")
    (folder / "task.toml").write_text(dumps_toml({}), encoding="utf-8")  # the default task
    paths = {}
    for name, changes in FOREIGN.items():
        path = folder / f"{name}.csv"
        path.write_text(csv_text(simulate(default_task().with_changes(**changes)).configs), encoding="utf-8")
        paths[name] = path
    return folder, paths


@pytest.mark.parametrize("name", FOREIGN)
def test_foreign_csvs_are_right_by_scene6_rules(foreign, name, capsys):
    folder, paths = foreign
    configs = read_csv(paths[name])
    s6 = check_csv(default_task(), configs, rules="scene6")
    assert s6.ok, s6.problems
    assert s6.result("put_down_position").figure < 1.0 and s6.result("finger_overlap").figure > 25.0
    project = check_csv(default_task(), configs)
    assert len(project.problems) == len(PROJECT_PROBLEMS[name])
    for problem, start in zip(project.problems, PROJECT_PROBLEMS[name]):
        assert problem.startswith(start)
    # the same through the command line
    assert main(["check", str(folder), "--csv", str(paths[name]), "--scene6", "--json"]) == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert out[0] == f"check (Scene 6 rules): RIGHT ({len(configs)} lines)"
    assert any("physics replay" in line for line in out)
    assert json.loads(out[-1])["rules"] == "scene6"
    assert main(["check", str(folder), "--csv", str(paths[name])]) == (1 if PROJECT_PROBLEMS[name] else 0)
    if name == "slow_8000_lines":
        assert len(configs) >= 8000


def test_the_45deg_grasp_the_project_rejects_arrives_in_the_replay(foreign):
    pytest.importorskip("mujoco")
    from youbot_capstone.physics.replay import replay

    result = replay(default_task(), read_csv(foreign[1]["pitch_45deg"]))
    assert result.success, result.reasons
