"""The throw: the swing's configuration-space plan, aiming, ballistics, and (with MuJoCo) the landing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import RESULTS
from youbot_capstone.next_state import odometry
from youbot_capstone.physics.landing import FlightRecorder, lowest_corner, throw_verdict
from youbot_capstone.throw import swing
from youbot_capstone.youbot import DT

LIFT = np.array([0.0, 0.5288, 0.0, 0.0, -0.5923, -1.274, -1.0135, 0.0, 0.3, -0.2, 1.0, 2.0, 1.0])


# --- the plan (no physics) -------------------------------------------------------------------------


def test_chassis_step_inverts_next_state_odometry():
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = np.array([rng.uniform(-3, 3), rng.uniform(-2, 2), rng.uniform(-2, 2)])
        q1 = q + np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02)])
        np.testing.assert_allclose(odometry(q, swing.chassis_step(q, q1)), q1, atol=1e-12)


def test_swing_profile_ramps_cruises_and_stops():
    assert swing.swing_profile(0.0) == 0.0
    assert swing.swing_profile(swing.RAMP_UP / 2) == pytest.approx(0.5)
    assert swing.swing_profile(swing.RAMP_UP + swing.CRUISE / 2) == 1.0
    assert swing.swing_profile(swing.RAMP_UP + swing.CRUISE + swing.RAMP_DOWN + 0.01) == 0.0
    # the release line lies inside the cruise: {e} does not accelerate when the fingers open
    assert swing.RAMP_UP < swing.RELEASE_LINE * DT < swing.RAMP_UP + swing.CRUISE


@pytest.mark.parametrize("speed", [swing.SPEED_RANGE[0], 0.8, swing.SPEED_RANGE[1]])
def test_planned_throw_keeps_odometry_limits_and_releases_once(speed):
    target = LIFT[1:3] + 1.0 * np.array([math.cos(2.0), math.sin(2.0)])
    plan = swing.plan_throw_configs(LIFT, target, speed=speed, swing_start=[2.0, LIFT[1], LIFT[2]])
    C = np.vstack((LIFT, plan.configs))
    q = np.array([odometry(C[i, :3], C[i + 1, 8:12] - C[i, 8:12]) for i in range(len(C) - 1)])
    np.testing.assert_allclose(q, C[1:, :3], atol=1e-10)
    rates = np.abs(np.diff(C[:, 3:12], axis=0)) / DT
    assert rates[:, :5].max() <= 3.0 and rates[:, 5:].max() <= 25.0
    lower, upper = np.array([-1.6, -1.2, -2.0, -1.9, -2.9]), np.array([1.6, 1.2, -0.2, -0.2, 2.9])
    assert np.all(C[:, 3:8] >= lower) and np.all(C[:, 3:8] <= upper)
    changes = np.flatnonzero(np.diff(C[:, 12]))
    assert changes.tolist() == [plan.release]  # C's line plan.release + 1 is plan.configs[release]
    assert np.all(C[-swing.STOP_LINES:, 12] == 0.0)
    assert np.ptp(C[-swing.STOP_LINES:, :12], axis=0).max() == 0.0  # still at the end


def test_aim_turns_toward_the_target_and_drives_only_when_out_of_reach():
    near, far = (float(np.hypot(*swing.landing_in_swing_frame(s))) for s in swing.SPEED_RANGE)
    for bearing in (-2.5, -0.7, 0.0, 1.2, 3.0):
        for d in (0.3, 0.5 * (near + far), far + 1.0):
            target = LIFT[1:3] + d * np.array([math.cos(bearing), math.sin(bearing)])
            s, pose0 = swing.aim(target, LIFT[:3])
            landing = pose0[1:3] + _rot(pose0[0]) @ swing.landing_in_swing_frame(s)
            np.testing.assert_allclose(landing, target, atol=1e-9)
            drive = math.hypot(*(pose0[1:3] - LIFT[1:3]))
            gentle = float(np.hypot(*swing.landing_in_swing_frame(swing.DRIVE_SPEED)))
            assert drive == pytest.approx(0.0 if near <= d <= far else abs(d - gentle), abs=1e-9)
            assert swing.SPEED_RANGE[0] <= s <= swing.SPEED_RANGE[1]


def test_target_out_of_range_is_refused_with_the_reason():
    gentle = float(np.hypot(*swing.landing_in_swing_frame(swing.DRIVE_SPEED)))
    with pytest.raises(swing.ThrowRangeError, match="out of range"):
        swing.aim(LIFT[1:3] + [gentle + swing.MAX_REPOSITION + 0.01, 0.0], LIFT[:3])
    swing.aim(LIFT[1:3] + [gentle + swing.MAX_REPOSITION - 0.01, 0.0], LIFT[:3])  # just inside


def test_calibration_fit_is_smooth_within_two_millimetres():
    table = np.array(swing.CALIBRATION)
    fit = np.array([swing.landing_in_swing_frame(s) for s in table[:, 0]])
    assert np.abs(fit - table[:, 1:]).max() < 0.002
    assert np.all(np.diff(table[:, 1]) > 0)  # reach rises with the speed: aiming is a bisection


def test_ballistic_landing_falls_to_the_cube_centre_height():
    xy = swing.ballistic_landing([0.0, 0.0, 0.025 + 0.49], [1.0, 0.5, 0.0])
    t = math.sqrt(2 * 0.49 / swing.GRAVITY)
    np.testing.assert_allclose(xy, [t, 0.5 * t], rtol=1e-12)
    up = swing.ballistic_landing([0.0, 0.0, 0.025], [1.0, 0.0, 1.0])  # thrown up from landing height
    np.testing.assert_allclose(up, [2.0 / swing.GRAVITY, 0.0], rtol=1e-12)


def test_planned_rates_reproduce_the_plan_through_the_jacobian():
    plan = swing.plan_throw_configs(LIFT, None, speed=0.9, swing_start=LIFT[:3])
    C = np.vstack((LIFT, plan.configs))
    speeds, twists = swing.planned_rates(C)
    assert speeds.shape == (len(C) - 1, 9) and twists.shape == (len(C) - 1, 6)
    assert np.abs(speeds[:, 4:]).max() <= 2.8 + 1e-9


# --- landing metrics (engine-neutral, synthetic flights) -------------------------------------------


def _flight(v0, p0=(0.0, 0.0, 0.7), dt=0.002, held_steps=3):
    rec = FlightRecorder(0.0)
    p, v = np.array(p0, float), np.array(v0, float)
    t = 0.0
    for k in range(2000):
        held = k < held_steps
        if rec.add(t, p, np.eye(3), held):
            return rec
        if not held:
            v = v + np.array([0.0, 0.0, -swing.GRAVITY]) * dt
            p = p + v * dt
        t += dt
    return rec


def test_landing_is_where_the_lowest_corner_meets_the_floor():
    assert lowest_corner([0, 0, 0.025], np.eye(3)) == pytest.approx(0.0)
    rec = _flight([2.0, 0.0, 0.0])
    fall = math.sqrt(2 * (0.7 - 0.025) / swing.GRAVITY)
    assert rec.landing_point[0] == pytest.approx(2.0 * fall, abs=0.005)
    assert rec.landing_point[2] == pytest.approx(0.025, abs=1e-3)
    ok, fig, reasons = throw_verdict(rec, [2.0 * fall, 0.0], rec.landing_point)
    assert ok and not reasons and fig["flight_distance_m"] > 0.5


def test_a_drop_is_not_a_throw():
    rec = _flight([0.0, 0.0, 0.0])  # the fingers open with {e} at rest: it falls straight down
    ok, fig, reasons = throw_verdict(rec, [0.0, 0.0], rec.landing_point)
    assert not ok and fig["flight_distance_m"] < 0.01 and "flew" in reasons[0]
    never = throw_verdict(None, [0.0, 0.0], [0.0, 0.0])
    assert not never[0] and "never left" in never[2][0]


def _rot(phi):
    return np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])


# --- the planned throw through the control loop, and the CLI ----------------------------------------


def _cli(*argv: str) -> int:
    from youbot_capstone.cli import main

    return main(list(argv))


def test_throw_with_a_goal_exits_2_and_writes_nothing(tmp_path, capsys):
    (tmp_path / "task.toml").write_text("[cube]\ngoal = [0.0, -1.0, 0.0]\n[throw]\ntarget = [1.5, 0.5]\n")
    assert _cli("run", str(tmp_path)) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: cube.goal:") and "throw" in err and len(err.splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["task.toml"]


def test_target_out_of_range_exits_2_with_the_reason(tmp_path, capsys):
    (tmp_path / "task.toml").write_text("[throw]\ntarget = [6.0, 0.0]\n")
    assert _cli("run", str(tmp_path)) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: throw.target:") and "out of range" in err and len(err.splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["task.toml"]


@pytest.fixture(scope="module")
def results_throw():
    from youbot_capstone.csv_io import read_csv
    from youbot_capstone.task import load_task

    folder = RESULTS / "throw"
    return load_task(folder), read_csv(folder / "youbot.csv"), folder


@pytest.fixture(scope="module")
def results_run(results_throw):
    from youbot_capstone.simulation import simulate

    return simulate(results_throw[0])


def test_the_control_loop_reproduces_the_planned_swing(results_run):
    result = results_run
    plan = result.plan
    kinds = [seg.kind for seg in plan.segments]
    assert kinds == ["transit", "approach", "grasp", "lift", "windup", "swing", "throw", "stop"]
    (a, _), = plan.line_ranges("swing")
    planned = np.vstack([seg.configs[1:] for seg in plan.segments[4:]])
    # from the swing on, the CSV is the plan (the wind-up pulled the lift's end onto it)
    first = a - plan.line_ranges("windup")[0][0]
    np.testing.assert_allclose(result.configs[a + 1 :, :8], planned[first:, :8], atol=1e-5)
    assert np.abs(result.xerr[a:]).max() < 1e-5
    assert plan.event_lines("open") == [plan.line_ranges("throw")[0][0] + 1]


def test_check_of_the_results_throw_judges_the_release_mid_air(results_throw):
    from youbot_capstone.check import check_csv

    task, configs, _ = results_throw
    verdict = check_csv(task, configs)
    assert verdict.ok, verdict.problems
    assert verdict.rules == "throw" and verdict.result("release_position") is None
    release = verdict.result("release_in_flight")
    assert release is not None and release.verdict == "pass"
    assert verdict.figures["predicted_landing_error_mm"] < 100.0 and verdict.figures["release_speed_m_s"] > 1.5


mujoco = pytest.importorskip("mujoco")


def test_results_throw_lands_within_5cm_and_a_1ms_step_moves_it_less_than_1cm(results_throw):
    from youbot_capstone.physics.replay import replay

    task, configs, _ = results_throw
    coarse, fine = replay(task, configs), replay(task, configs, timestep=0.001)
    for rep in (coarse, fine):
        assert rep.success, rep.reasons
        assert rep.landing_error_m <= 0.05 and rep.flight_distance_m >= 0.5
    shift = math.hypot(coarse.landing_point[0] - fine.landing_point[0], coarse.landing_point[1] - fine.landing_point[1])
    assert shift < 0.01
    d = coarse.to_dict()
    assert {"landing_point", "landing_error_m", "flight_distance_m", "rest_point"} <= set(d)


def test_a_drop_is_not_a_throw_in_the_replay(results_throw, results_run):
    from youbot_capstone.physics.replay import replay

    task, configs, _ = results_throw
    plan = results_run.plan
    (_, still), = plan.line_ranges("windup")  # the wind-up ends at rest, the cube held up high
    drop = np.vstack((configs[: still + 1], np.repeat(configs[still : still + 1], 150, axis=0)))
    drop[still + 1 :, 12] = 0.0  # open the gripper with {e} at rest
    rep = replay(task, drop)
    assert not rep.success and rep.landing_point is not None
    assert rep.flight_distance_m < 0.1 and any("flew" in r for r in rep.reasons)


def test_runscript_reproduces_results_throw(tmp_path, results_throw, capsys):
    import runpy

    _, _, folder = results_throw
    module = runpy.run_path(str(folder.parent.parent / "code" / "run_throw.py"), run_name="runscript")
    assert module["main"](["--out", str(tmp_path)]) == 0
    assert (tmp_path / "youbot.csv").read_bytes() == (folder / "youbot.csv").read_bytes()
    readme = (tmp_path / "README.txt").read_text()
    assert "physics replay (MuJoCo, 2 ms step)" in readme and "SUCCESS" in readme


def test_null_space_heading_pull_takes_the_nearer_turn():
    from youbot_capstone._control_kernels import null_motion_floats
    from youbot_capstone.planning import plan_task
    from youbot_capstone.simulation import control_constants
    from youbot_capstone.task import default_task

    task = default_task()
    c = control_constants(task, plan_task(task))
    cfg = [0.3, 0.0, 0.0, 0.0, -0.5, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    near = null_motion_floats(c, cfg, [0.2] + cfg[1:8])
    wrapped = null_motion_floats(c, cfg, [0.2 + 2 * math.pi * 3] + cfg[1:8])  # three turns away
    np.testing.assert_allclose(wrapped, near, atol=1e-9)


def test_sweep_throw_reports_landing_percentiles(capsys):
    from youbot_capstone.sweep import SweepOptions, run_sweep

    assert run_sweep(2, seed=3, progress=False, options=SweepOptions(physics=True, throw=True)) == 0
    out = capsys.readouterr().out
    assert "throws: 2/2 landed within 50 mm" in out and "90th percentile" in out and "1 ms physics step" in out
