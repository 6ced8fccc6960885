"""The Bullet engine: its geometry, its verdicts, its agreement with MuJoCo, the margins, the extra."""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np
import pytest

pytest.importorskip("pybullet")

from conftest import RESULTS  # noqa: E402
from youbot_capstone import load_task  # noqa: E402
from youbot_capstone.physics.bullet import (  # noqa: E402
    BulletBackend,
    BulletParameters,
    pair_coefficients,
)
from youbot_capstone.physics.cli import add_replay_arguments, run_replay  # noqa: E402
from youbot_capstone.physics.margins import grasp_axes, replay_margins  # noqa: E402
from youbot_capstone.physics.replay import read_csv, replay  # noqa: E402
from youbot_capstone.physics.scene import FINGER_MAX, FINGER_MIN, FINGER_THICKNESS  # noqa: E402
from youbot_capstone.youbot import FINGER_LENGTH, end_effector_pose  # noqa: E402

SHIFT = np.array([0.0, 0.08, 0.0])  # [m] the cube 8 cm sideways (along the closing axis)


@pytest.fixture(scope="module")
def task():
    return load_task(RESULTS / "best")


@pytest.fixture(scope="module")
def configs():
    return read_csv(RESULTS / "best" / "youbot.csv")


@pytest.fixture(scope="module")
def good(task, configs):
    return replay(task, configs, engine="bullet")


def cli(*argv: str) -> int:
    return run_replay(add_replay_arguments(argparse.ArgumentParser()).parse_args(list(argv)))


# --- the scene -----------------------------------------------------------------------------------


def test_pair_coefficients_multiply_to_mujocos_pairs():
    pad, cube, floor = pair_coefficients(1.0, 0.7, 1.0)
    assert pad * cube == pytest.approx(1.0) and cube * floor == pytest.approx(0.7)
    assert pad * floor == pytest.approx(1.0)
    pad2, cube2, _ = BulletParameters(friction_scale=0.25).body_friction()
    assert pad2 * cube2 == pytest.approx(0.25)  # the scale multiplies the pair, not each body


def test_palm_and_pads_follow_end_effector_pose_on_random_configurations(task):
    backend = BulletBackend(task.with_changes(cube_initial=np.array([9.0, 9.0, 0.0])))
    pb, cid = backend.pb, backend.client
    rng = np.random.default_rng(3)
    dt, checked = backend.timestep, 0
    try:
        while checked < 20:
            q = np.concatenate((rng.uniform(-2, 2, 3), rng.uniform(-math.pi, math.pi, 5)))
            finger = rng.uniform(FINGER_MIN, FINGER_MAX)
            backend.reset(q, finger)
            if backend.pad_clearance() < 0.01:  # a pad in the floor would be pushed: not a geometry case
                continue
            checked += 1
            T = end_effector_pose(q)
            np.testing.assert_allclose(backend.ee_pose(), T, rtol=0, atol=1e-6)
            assert [f for f, _ in backend.fingers()] == pytest.approx([finger, finger], abs=1e-9)
            for (centre, R), sign in zip(backend.pad_boxes(), (1.0, -1.0)):
                local = np.array([0.0, sign * (finger + FINGER_THICKNESS / 2), -FINGER_LENGTH / 2, 1.0])
                np.testing.assert_allclose(centre, (T @ local)[:3], rtol=0, atol=1e-6)
                np.testing.assert_allclose(R, T[:3, :3], rtol=0, atol=1e-6)
            # One step with the robot moving: the palm arrives where the kinematics say.
            rates = rng.uniform(-1.0, 1.0, 8)
            backend.step(q, rates, finger)
            np.testing.assert_allclose(backend.ee_pose(), end_effector_pose(q + dt * rates), rtol=0, atol=1e-6)
        # Only the pads carry collision shapes on the palm; the cube and the floor have theirs.
        assert pb.getCollisionShapeData(backend.palm, -1, physicsClientId=cid) == ()
        assert all(len(pb.getCollisionShapeData(backend.palm, k, physicsClientId=cid)) == 1 for k in (0, 1))
    finally:
        backend.close()


def test_gripper_stroke_ends_within_0625_s_both_ways(task):
    # Arm up high and still; the gripper closes on nothing at line 10 and opens at line 150.
    row = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -0.5, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    rows = np.tile(row, (300, 1))
    rows[10:150, 12] = 1.0
    far = task.with_changes(cube_initial=np.array([3.0, 3.0, 0.0]))
    trace = replay(far, rows, engine="bullet", hold=0.0).trace
    opening = trace.opening
    assert opening[9] == pytest.approx(2 * FINGER_MAX, abs=1e-4)
    assert opening[10 + 62] == pytest.approx(2 * FINGER_MIN, abs=5e-4)  # closed by 0.62 s
    assert opening[150 + 62] == pytest.approx(2 * FINGER_MAX, abs=5e-4)
    assert opening[10 + 30] > 0.04  # and not instantly: about halfway at 0.3 s


# --- verdicts ------------------------------------------------------------------------------------


def test_default_csv_places_the_cube_at_the_goal(good):
    assert good.success, good.reasons
    assert good.engine == "bullet"
    assert good.position_error_m < 0.002 and good.lifted and good.max_slip_m < 0.002
    assert good.grasp_opening_m == pytest.approx(0.05, abs=0.001)
    assert json.loads(good.to_json())["engine"] == "bullet"


@pytest.mark.parametrize("name", ["overshoot", "newTask"])
def test_the_other_results_succeed_in_bullet(name):
    result = replay(load_task(RESULTS / name), read_csv(RESULTS / name / "youbot.csv"), engine="bullet")
    assert result.success, result.reasons


def test_cube_moved_8cm_sideways_fails_in_bullet(task, configs):
    moved = task.with_changes(cube_initial=task.cube_initial + SHIFT)
    result = replay(moved, configs, engine="bullet")
    assert not result.success and not result.grasped and not result.lifted
    np.testing.assert_allclose(result.cube_final[:2], moved.cube_initial[:2], rtol=0, atol=0.005)


def test_engines_land_the_cube_within_5mm_of_each_other(task, configs, good):
    pytest.importorskip("mujoco")
    other = replay(task, configs, engine="mujoco")
    assert other.success and other.engine == "mujoco"
    gap = math.dist(good.cube_final[:2], other.cube_final[:2])
    assert gap < 0.005, gap


# --- margins -------------------------------------------------------------------------------------


def test_grasp_axes_of_the_default_csv(task, configs):
    approach, closing = grasp_axes(task, configs)
    assert abs(float(approach @ closing)) < 1e-12
    assert np.linalg.norm(approach) == pytest.approx(1.0) and np.linalg.norm(closing) == pytest.approx(1.0)
    T = end_effector_pose(configs[int(np.argmax(configs[:, 12]))])
    assert float(closing @ T[:2, 1]) > 0.0  # + is the +y_e side
    assert grasp_axes(task, np.where(np.arange(13) == 12, 0.0, configs)) is None  # never closes


def test_friction_scaling_multiplies_every_pair_in_both_engines():
    from youbot_capstone.physics.margins import scale_friction
    from youbot_capstone.physics.scene import PhysicsParameters

    mj, mu = scale_friction("mujoco", None, 0.1)
    base = PhysicsParameters()
    assert mj.finger_friction == pytest.approx(0.1 * base.finger_friction) and mu == pytest.approx(0.1)
    assert mj.cube_friction == pytest.approx(0.07) and mj.floor_friction == pytest.approx(0.07)
    bt, mu = scale_friction("bullet", BulletParameters(friction_scale=0.5), 0.2)
    pad, cube, floor = bt.body_friction()
    assert mu == pytest.approx(0.1) and pad * cube == pytest.approx(0.1) and cube * floor == pytest.approx(0.07)
    with pytest.raises(ValueError):
        scale_friction("physx", None, 0.5)


def test_margin_is_monotone_inside_succeeds_beyond_fails(task, configs, good):
    # Coarse: 40 mm fails, 20 mm fails, 10 mm arrives; then one shift inside and one beyond the edge.
    m = replay_margins(
        task, configs, engine="bullet", directions=("approach+",), friction=False,
        shift_limit=0.04, tolerance=0.015, nominal=good,
    )
    edge = m.shifts["approach+"]
    assert m.success and m.replays == 3
    assert 0.005 <= edge.holds_m < edge.fails_m <= edge.holds_m + 0.015
    assert m.smallest_shift_m == edge.holds_m
    u = np.array(edge.axis)

    def arrives(d: float) -> bool:
        moved = task.cube_initial.copy()
        moved[:2] += d * u
        return replay(task.with_changes(cube_initial=moved), configs, engine="bullet").success

    assert arrives(0.5 * edge.holds_m)
    assert not arrives(edge.fails_m + 0.005)
    assert json.loads(json.dumps(m.to_dict()))["shifts"]["approach+"]["holds_m"] == edge.holds_m


# --- the command line ----------------------------------------------------------------------------


def test_cli_engine_bullet_json_and_margins_of_a_failing_csv(tmp_path, task, configs, capsys):
    # The 8 cm-shifted cube fails as it is, so --margins costs no replay beyond the verdict's.
    from youbot_capstone.task import dumps_toml

    (tmp_path / "task.toml").write_text(
        dumps_toml({"cube": {"initial": (task.cube_initial + SHIFT).tolist(), "goal": task.cube_goal.tolist()}}),
        encoding="utf-8",
    )
    csv = str(RESULTS / "best" / "youbot.csv")
    assert cli(str(tmp_path / "task.toml"), "--csv", csv, "--engine", "bullet", "--margins", "--json") == 1
    out = capsys.readouterr().out
    record = json.loads(out.strip().splitlines()[-1])
    assert record["engine"] == "bullet" and record["success"] is False
    margins = record["margins"]
    assert margins["engine"] == "bullet" and margins["success"] is False and margins["replays"] == 0
    assert margins["smallest_shift_m"] == 0.0 and margins["min_friction"] is None
    assert "margins (bullet" in out and "fails as it is" in out


def test_cli_engine_bullet_without_pybullet_exits_2_naming_the_extra(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "pybullet", None)  # `import pybullet` now raises ImportError
    assert cli(str(RESULTS / "best"), "--engine", "bullet") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and '".[bullet]"' in err[0]


def test_cli_refuses_an_unknown_engine(capsys):
    with pytest.raises(SystemExit) as exc:
        cli(str(RESULTS / "best"), "--engine", "physx")
    assert exc.value.code == 2


# --- the sweep -----------------------------------------------------------------------------------


def test_sweep_task_replayed_in_both_engines_agrees():
    pytest.importorskip("mujoco")
    from youbot_capstone.physics.agreement import engines_of, replay_figures
    from youbot_capstone.sweep import Summary, SweepOptions, run_one

    outcome = run_one((0, 3, SweepOptions(physics=True, engine="both")))
    assert outcome.ok, outcome.problems
    f = outcome.figures
    assert f["engines_agree"] is True and f["physics_success"] and f["bullet_success"]
    assert f["engines_gap_mm"] < 5.0 and f["bullet_position_mm"] < 20.0
    summary = Summary(1)
    summary.add(outcome)
    report = "\n".join(summary.lines())
    assert "verdicts agree on 1/1 tasks" in report and "engines: landing points apart" in report
    assert engines_of("both") == ("mujoco", "bullet")
    with pytest.raises(ValueError):
        replay_figures(None, np.zeros((2, 13)), "physx")
