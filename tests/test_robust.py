"""Robust planning and control: joint limits, self-collision, singularities, half-turns, options, sweeps."""

import itertools
import math

import numpy as np
import pytest

from youbot_capstone import commanded_speeds, joints_outside_limits, simulate
from youbot_capstone.check import check_csv
from youbot_capstone.collision import collides, min_clearance
from youbot_capstone.lie import rotation_angle
from youbot_capstone.sweep import ENVELOPE, random_task_dict, run_one
from youbot_capstone.task import default_task, parse_task
from youbot_capstone.youbot import DEFAULT_JOINT_LIMITS, jacobian

LIM = DEFAULT_JOINT_LIMITS
START_BOX = ENVELOPE["arm_box"]
RNG = np.random.default_rng(11)


# --- joint limits ------------------------------------------------------------------------------


def test_joints_outside_limits_lists_the_violated_joints():
    assert joints_outside_limits([0, 0, -0.5, -1.0, 0]) == []
    assert joints_outside_limits([0, 0, 0.1, -1.0, 0]) == [2]
    assert joints_outside_limits([3.0, 0, -0.5, -0.1, 0]) == [0, 3]
    assert joints_outside_limits([0, 0, 0.1, 0.1, 0], limits=None) == []


def test_limits_keep_j3_j4_off_the_straight_arm_and_contain_the_start_box():
    assert LIM.upper[2] <= -0.2 and LIM.upper[3] <= -0.2
    for j, (lo, hi) in enumerate(START_BOX):
        assert LIM.lower[j] <= lo and hi <= LIM.upper[j]


def test_each_limit_is_inside_its_joint_s_collision_free_interval():
    """The derivation: one joint at a time from the centre of the start box, the capsule model is
    free over the whole limited range (and the bound is not at the edge of the free interval)."""
    centre = np.array([(lo + hi) / 2 for lo, hi in START_BOX])
    for j in range(5):
        values = np.linspace(LIM.lower[j] - 0.05, LIM.upper[j] + 0.05, 400)
        configs = np.tile(centre, (len(values), 1))
        configs[:, j] = values
        assert not collides(configs).any(), f"J{j + 1}"


def test_capsule_model_sees_the_collisions_a_box_cannot_exclude():
    # the forearm hanging down in front of the chassis, inside every box that allows floor grasps
    assert collides([[0.0, -1.1, -1.8, -0.37, 0.0]])[0]
    # the gripper folded back over the chassis
    assert collides([[0.0, -1.0, -1.8, -1.2, 0.0]])[0]
    # home-like and grasp postures are free
    assert not collides([[0.0, 0.0, -0.5, -0.5, 0.0], [0.0, -0.85, -1.71, -0.32, 0.0]]).any()


def test_commanded_speeds_never_cross_a_limit():
    for _ in range(300):
        theta = np.array([RNG.uniform(lo, hi) for lo, hi in zip(LIM.lower, LIM.upper)])
        # park some joints right at a limit
        for j in RNG.choice(5, size=2, replace=False):
            theta[j] = LIM.lower[j] if RNG.uniform() < 0.5 else LIM.upper[j]
        config = np.concatenate([RNG.uniform(-1, 1, 3), theta, np.zeros(4)])
        V = RNG.normal(size=6) * 2.0
        q = commanded_speeds(config, V, LIM, dt=0.01)
        nxt = theta + q[4:9] * 0.01
        assert np.all(nxt >= LIM.lower - 1e-12) and np.all(nxt <= LIM.upper + 1e-12)


# --- singularities and speed limits ------------------------------------------------------------


@pytest.mark.parametrize(
    "theta",
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],  # arm straight up: J2-J4 and J1-J5 degenerate
        [0.0, -0.5, -1.0, -1.0 - (math.pi - 2.5), 0.0],  # z_e vertical: J1 and J5 in line
    ],
)
def test_speeds_stay_bounded_at_singular_configurations(theta):
    config = np.concatenate([[0.3, 0.1, -0.2], theta, np.zeros(4)])
    J = jacobian(config)
    assert np.linalg.svd(J, compute_uv=False).min() < 1e-6  # really singular
    worst = 0.0
    for _ in range(50):
        V = RNG.normal(size=6)
        V /= np.linalg.norm(V)
        worst = max(worst, float(np.abs(commanded_speeds(config, V)).max()))
    assert worst < 1.0 / 1e-3 * 1.01  # never more than 1/tolerance per unit of twist
    capped = commanded_speeds(config, V * 100, max_speed=[25] * 4 + [3] * 5)
    assert np.all(np.abs(capped) <= np.array([25] * 4 + [3] * 5) * (1 + 1e-12))


# --- half-turns --------------------------------------------------------------------------------


def test_goal_turned_by_half_a_turn_without_symmetric_grasps():
    t = default_task()
    t = t.with_changes(symmetric_grasps=False, cube_goal=np.array([0.0, -1.0, t.cube_initial[2] + math.pi]))
    r = simulate(t)
    seg5 = r.plan.segments[4]
    np.testing.assert_allclose(rotation_angle(seg5.start[:3, :3].T @ seg5.end[:3, :3]), math.pi, atol=1e-9)
    assert np.all(np.isfinite(r.configs))
    assert check_csv(t, r.configs).ok


def test_start_facing_backward_gives_a_half_turn_error_and_still_works():
    t = default_task()
    start = t.robot_initial.copy()
    start[0] = math.pi  # chassis facing -x: {e} starts about a half-turn from Tse_initial
    t = t.with_changes(robot_initial=start)
    r = simulate(t)
    assert np.linalg.norm(r.plan.initial_error[:3]) > 2.5
    v = check_csv(t, r.configs)
    assert v.ok, v.problems


# --- planning options --------------------------------------------------------------------------


def test_base_still_keeps_the_wheels_still_in_segments_2_4_6_8():
    t = default_task().with_changes(base_still=True)
    r = simulate(t)
    assert check_csv(t, r.configs).ok
    still = [rng for rng, seg in zip(r.segment_lines, r.plan.segments) if seg.base_still]
    assert len(still) == 4  # segments 2, 4, 6, 8: the straight up/down moves
    for a, b in still:
        np.testing.assert_allclose(r.configs[a + 1 : b + 1, 8:12], r.configs[a : b, 8:12], atol=0)
    assert np.ptp(r.configs[:, 8:12]) > 1.0  # it does move elsewhere


def test_weighting_and_posture_keep_the_arm_out_of_its_limits_and_itself():
    """Equal weights, no posture term: the arm does the work, runs into its limits and folds into
    itself (the check says so); the defaults keep it clear."""
    plain = simulate(default_task().with_changes(joint_weight=1.0, posture_gain=0.0))
    default = simulate(default_task())
    arm_travel = [float(np.abs(np.diff(r.configs[:, 3:8], axis=0)).sum()) for r in (plain, default)]
    assert arm_travel[1] < 0.6 * arm_travel[0]
    assert plain.limited_steps > 100 and default.limited_steps == 0
    v = check_csv(plain.task, plain.configs)
    assert not v.ok and any("capsule model" in p for p in v.problems)
    assert check_csv(default.task, default.configs).figures["self_clearance_mm"] > 20


def test_run_says_no_to_its_own_self_colliding_csv(tmp_path, capsys):
    from youbot_capstone.cli import main

    (tmp_path / "task.toml").write_text("[controller]\njoint_weight = 1.0\nposture_gain = 0.0\n")
    assert main(["run", str(tmp_path)]) == 1
    assert "capsule model" in capsys.readouterr().out


@pytest.mark.parametrize("changes", [{"method": "screw"}, {"time_scaling": 3}, {"k": 3}, {"joint_limits": None},
                                     {"max_linear_speed": 0.15}, {"joint_weight": 1000.0}])
def test_options_still_give_a_right_csv(changes):
    t = default_task().with_changes(**changes)
    v = check_csv(t, simulate(t).configs)
    assert v.ok, v.problems


# --- the envelope ------------------------------------------------------------------------------


def test_envelope_tasks_are_in_the_envelope():
    for i in range(200):
        d = random_task_dict(3, i)
        robot = np.array(d["robot"]["initial"])
        assert math.hypot(robot[1], robot[2]) <= 0.3 + 1e-12
        for j, (lo, hi) in enumerate(START_BOX):
            assert lo <= robot[3 + j] <= hi
        for key in ("initial", "goal"):
            x, y, _ = d["cube"][key]
            assert 0.4 - 1e-9 <= math.hypot(x - robot[1], y - robot[2]) <= 2.5 + 1e-9
        parse_task(d)  # every generated task is valid


def test_sweep_of_50_tasks_is_all_right():
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=2) as pool:
        outcomes = list(pool.map(run_one, [(2026, i, False) for i in range(50)]))
    failures = [(o.index, o.problems) for o in outcomes if not o.ok]
    assert not failures
    assert max(o.figures["joint_limit_excess_rad"] for o in outcomes) == 0.0
    assert min(o.figures["self_clearance_mm"] for o in outcomes) > 0.0
    # the envelope includes goals turned by exactly π from the start (reduced by the symmetric grasps)
    turns = [random_task_dict(2026, i)["cube"] for i in range(50)]
    assert any(abs(c["goal"][2] - c["initial"][2] - math.pi) < 1e-12 for c in turns)


def test_sweep_command_reports_and_saves_failures(tmp_path, capsys, monkeypatch):
    from youbot_capstone import sweep
    from youbot_capstone.cli import main

    real = sweep.run_one

    def one_fails(args):
        out = real(args)
        if args[1] == 1:
            out.ok, out.problems = False, ["injected failure"]
        return out

    monkeypatch.setattr(sweep, "run_one", one_fails)
    assert main(["sweep", "3", "--jobs", "1", "--seed", "5", "--out", str(tmp_path), "--quiet"]) == 1
    out = capsys.readouterr().out
    assert "2/3 tasks right" in out and "FAILED task 1" in out and "[cube]" in out
    saved = tmp_path / "failures" / "task_5_00001.toml"
    assert saved.is_file()
    assert main(["check", str(saved)]) == 2  # a task file that can be rerun (no CSV beside it yet)
    assert main(["run", str(saved), "--out", str(tmp_path / "rerun"), "--quiet"]) == 0


def test_min_clearance_of_the_default_run_is_comfortable(default_result):
    assert min_clearance(default_result.configs[:, 3:8]).min() > 0.02


def test_grid_corner_is_why_a_box_is_not_enough():
    """Documented claim: every box containing the start box and a floor grasp has colliding corners."""
    lo = [-0.5, -0.85, -1.71, -1.2]
    hi = [0.5, 0.4, -0.3, -0.3]
    corners = np.array([list(c) + [0.0] for c in itertools.product(*zip(lo, hi))])
    assert collides(corners).any()


def test_settle_time_is_exact_across_critical_damping_and_skips_unfed_axes():
    from youbot_capstone.settling import error_response, settle_time

    I = np.eye(6)
    times = [settle_time(2.0 * I, ki * I, 0.9)[0] for ki in (0.99999999, 1.0, 1.00000001)]
    assert max(times) - min(times) <= 0.02
    # the exact response of critical damping (1 + t) e^{-t} at kp = 2, ki = 1
    t = np.arange(0, 10.001, 0.01)
    np.testing.assert_allclose(error_response(2.0, 1.0, 10.0), np.abs((1 - t) * np.exp(-t)), atol=1e-12)
    # P control: e^{-kp t}, twice the time to 1e-3
    assert abs(settle_time(1.5 * I, 0 * I, 0.9)[0] - 2 * np.log(900) / 1.5) < 0.03
    # axes without feedback do not switch settling off for the others
    assert settle_time(np.diag([0, 0, 0, 1.5, 1.5, 1.5]), 0 * I, 0.9)[0] > 5
    # a small Ki adds a slow mode of amplitude ki/kp^2: at 0.001 it stays below 1e-3 (no 60 s cap)
    small, capped = settle_time(1.5 * I, 0.001 * I, 0.9)
    assert not capped and abs(small - settle_time(1.5 * I, 0 * I, 0.9)[0]) < 1.0
    assert settle_time(1.5 * I, 0.01 * I, 0.9) == (60.0, True)  # capped, and said so


def test_full_gain_matrix_settles_on_its_slowest_eigenvalue():
    Kp = 1.5 * np.eye(6)
    Kp[3, 4] = Kp[4, 3] = 1.0  # eigenvalues 0.5 and 2.5 in the vx-vy plane
    t = default_task().with_changes(Kp=Kp)
    r = simulate(t)
    assert r.plan.settle > 2 * np.log(np.linalg.norm(r.plan.initial_error) / 1e-3) / 0.5 - 0.1
    v = check_csv(t, r.configs)
    assert v.ok, v.problems
