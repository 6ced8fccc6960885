"""The kernel layer: public milestone functions as views of the loop's kernel, the structured
pseudoinverse, the plan as data, and the feedforward switch."""

import importlib
import math

import numpy as np
import pytest

from youbot_capstone import commanded_speeds, simulate
from youbot_capstone.check import check_csv
from youbot_capstone.feedback_control import feedback_control
from youbot_capstone.next_state import next_state
from youbot_capstone.outputs import controller_name
from youbot_capstone.planning import plan_task
from youbot_capstone.simulation import control_constants, control_step_floats
from youbot_capstone.task import TaskError, default_task, parse_task
from youbot_capstone.trajectory_generator import SEGMENT_KINDS, rows_to_transforms
from youbot_capstone.youbot import DEFAULT_JOINT_LIMITS, end_effector_pose, jacobian, kinematics_floats

fc = importlib.import_module("youbot_capstone._control_kernels")  # the loop's kernels under feedback_control
RNG = np.random.default_rng(7)


def test_public_milestone_functions_reproduce_simulate_step_for_step(default_result):
    """Chaining feedback_control -> commanded_speeds -> next_state, as a student would, gives the
    loop's configurations and X_err (default task: weights, posture term, joint limits on)."""
    task, r = default_task(), default_result
    T = rows_to_transforms(r.reference)
    weights = [task.wheel_weight] * 4 + [task.joint_weight] * 5
    config, integral, speeds = task.robot_initial[:12].copy(), np.zeros(6), np.zeros(9)
    steps = 400
    assert steps <= len(r.configs) - 1
    for i in range(steps):
        fb = feedback_control(end_effector_pose(config), T[i], T[i + 1], task.Kp, task.Ki, 0.01, integral)
        integral = fb.integral
        null = np.concatenate([np.zeros(4), task.posture_gain * (r.plan.posture - config[3:8])])
        midpoint = config.copy()  # J_e at the step's predicted midpoint: θ + ½ θ̇ Δt with the last step's θ̇
        midpoint[3:8] += 0.005 * speeds[4:]
        speeds = commanded_speeds(config, fb.V, task.joint_limits, dt=0.01, tolerance=task.sv_tolerance,
                                  weights=weights, max_speed=task.max_speeds, null_motion=null,
                                  jacobian_at=midpoint)
        np.testing.assert_allclose(fb.Xerr, r.xerr[i], rtol=0, atol=1e-12)
        config = next_state(config, speeds, 0.01, task.max_speeds)
        np.testing.assert_allclose(config, r.configs[i + 1, :12], rtol=0, atol=1e-12)


def _dense_speeds(config, V, weights, tol, null=None, frozen=()):
    """Reference: q̇ = S (J S)⁺ (V - J n) + n with numpy's SVD pseudoinverse (absolute cut-off)."""
    J = jacobian(config)
    S = 1.0 / np.sqrt(np.asarray(weights, float))
    S[list(frozen)] = 0.0
    n = np.zeros(9) if null is None else np.where(S > 0, null, 0.0)
    Js = J * S
    sv = np.linalg.svd(Js, compute_uv=False)
    pinv = np.linalg.pinv(Js, rcond=tol / sv.max()) if sv.max() > 0 else np.zeros((9, 6))
    return S * (pinv @ (V - J @ n)) + n, sv


@pytest.mark.parametrize("weights", [[1.0] * 9, [1.0] * 4 + [100.0] * 5, [1, 2, 3, 4, 10, 20, 30, 40, 50]])
def test_structured_pseudoinverse_matches_the_svd_one(weights):
    c = fc.ControlConstants.make(dt=0.01, weights=weights)
    checked = 0
    for _ in range(200):
        config = np.concatenate([RNG.uniform(-3, 3, 3), RNG.uniform(-2.5, 2.5, 5), np.zeros(4)])
        V, null = RNG.normal(size=6), np.concatenate([RNG.normal(size=4) * 0.5, RNG.normal(size=5)])
        for frozen, n in (((), None), ((), null), ((0, 1, 2, 3), null)):
            expected, sv = _dense_speeds(config, V, weights, 1e-3, n, frozen)
            if np.any(np.abs(sv - 1e-3) < 2e-4):  # right at the cut-off the two may differ
                continue
            _, arm = kinematics_floats(config[:8].tolist())
            q, limited, scaled = fc.speeds_floats(c, config[3:8].tolist(), arm, V.tolist(),
                                                  None if n is None else n.tolist(), bool(frozen))
            assert not limited and not scaled
            np.testing.assert_allclose(q, expected, rtol=1e-8, atol=1e-8 * max(1.0, np.abs(expected).max()))
            checked += 1
    assert checked > 400


def test_near_singular_configurations_take_the_truncated_path():
    # arm straight up: J2..J4 in line and J1, J5 about the same axis; the fast path must refuse
    config = np.array([0.3, 0.1, -0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0, 0, 0, 0])
    for V in RNG.normal(size=(20, 6)):
        expected, _ = _dense_speeds(config, V, [1.0] * 9, 1e-3)
        np.testing.assert_allclose(commanded_speeds(config, V), expected, atol=1e-8)


def test_gains_diagonal_full_and_zero_are_one_form():
    X = end_effector_pose([0, 0, 0, 0, 0, 0.2, -1.6, 0])
    Xd = X @ np.array([[1, 0, 0, 0.05], [0, 0.8, -0.6, 0.01], [0, 0.6, 0.8, -0.02], [0, 0, 0, 1]])
    Xn = Xd.copy()
    Xn[0, 3] += 0.001
    full = RNG.normal(size=(6, 6))
    full = full @ full.T
    integral = RNG.normal(size=6)
    for Kp, Ki in ((full, 0.3 * full), (np.diag(RNG.uniform(0, 2, 6)), 0.0), (0.0, 0.0)):
        fb = feedback_control(X, Xd, Xn, Kp, Ki, 0.01, integral)
        ff = feedback_control(X, Xd, Xn, 0.0, 0.0, 0.01).V
        expected = ff + fc.gain_matrix(Kp) @ fb.Xerr + fc.gain_matrix(Ki) @ fb.integral
        np.testing.assert_allclose(fb.V, expected, atol=1e-12)
    assert fc.gain_entries(0.0) == ((0.0,) * 6, ())
    assert len(fc.gain_entries(full)[1]) == 30
    assert fc.gain_diagonal(full) is None
    np.testing.assert_array_equal(fc.gain_diagonal(2.0), np.full(6, 2.0))


# --- the plan as data --------------------------------------------------------------------------


def test_plan_segments_carry_their_kind_event_and_base_still():
    plan = plan_task(default_task().with_changes(base_still=True))
    assert tuple(seg.kind for seg in plan.segments) == SEGMENT_KINDS
    assert [seg.event for seg in plan.segments] == [None, None, "close", None, None, None, "open", None]
    assert [seg.base_still for seg in plan.segments] == [False, True, False, True, False, True, False, True]
    assert [seg.hold for seg in plan.segments] == [False, False, True, False, False, False, True, False]
    ranges = plan.line_ranges()
    assert plan.line_ranges("transit") == [ranges[0], ranges[4]]
    assert plan.event_lines("close") == [ranges[2][0] + 1] and plan.event_lines("open") == [ranges[6][0] + 1]
    ref = plan.reference(1)
    assert len(ref) == plan.lines == ranges[-1][1] + 1
    # the reference's gripper column changes exactly at the event lines
    changes = list(np.flatnonzero(np.diff(ref[:, 12])) + 1)
    assert changes == plan.event_lines("close") + plan.event_lines("open")
    still = plan.base_still_steps(2)
    assert len(still) == 2 * (plan.lines - 1) and sum(still) == 2 * sum(s.steps for s in plan.segments if s.base_still)
    assert plan.configuration_targets(1) is None


def test_configuration_targets_pull_the_chassis_in_the_null_space():
    """A segment's planned configuration replaces the nominal posture as the null-space target: the
    chassis moves toward it while {e} still tracks the reference."""
    from dataclasses import replace

    task = default_task().with_changes(posture_gain=3.0)
    plan = plan_task(task)
    base = simulate(task)
    seg = plan.segments[4]  # the transit to the place standoff
    a, b = plan.line_ranges()[4]
    aim = base.configs[b, :8].copy()
    aim[2] += 0.15  # the chassis 15 cm to the side of where it went without a target
    targets = np.tile(aim, (seg.steps, 1))
    segments = plan.segments[:4] + (replace(seg, targets=targets),) + plan.segments[5:]
    plan2 = replace(plan, segments=segments)
    c = control_constants(task, plan2)
    ref = plan2.reference(1)
    T = rows_to_transforms(ref)
    from youbot_capstone.lie import relative_twists

    Vd = relative_twists(T, 0.01).tolist()
    Xd = ref[:, :12].tolist()
    steps = plan2.configuration_targets(1)
    # control step i runs from line i to line i + 1: the segment's steps are a .. b - 1
    assert steps[a - 1] is None and steps[a] is not None and steps[b - 1] is not None and steps[b] is None
    cfg, integral, qdot = task.robot_initial[:12].tolist(), [0.0] * 6, None
    errors = []
    for i in range(b):
        cfg, Xerr, integral, qdot, *_ = control_step_floats(c, cfg, Xd[i], Vd[i], integral, steps[i], False, qdot)
        errors.append(np.linalg.norm(Xerr))
    # closer to the target (the weighted null-space projection lets the chassis move sideways only as
    # far as the arm, 100 times dearer, can compensate: about 2 cm of the 15 here)
    assert abs(cfg[2] - aim[2]) < abs(base.configs[b, 2] - aim[2]) - 0.01
    assert max(errors[a:]) < 5e-3  # {e} still tracks


# --- the feedforward switch ----------------------------------------------------------------------


def test_feedforward_key_parses_and_bad_values_name_the_field():
    assert default_task().feedforward is True
    assert parse_task({"controller": {"feedforward": False}}).feedforward is False
    with pytest.raises(TaskError, match=r"^controller\.feedforward: "):
        parse_task({"controller": {"feedforward": "yes"}})


def test_bad_feedforward_exits_2_with_one_line(tmp_path):
    import subprocess
    import sys

    (tmp_path / "task.toml").write_text('[controller]\nfeedforward = "yes"\n')
    p = subprocess.run([sys.executable, "-m", "youbot_capstone.cli", "run", str(tmp_path)],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [p.stderr.strip()] and "controller.feedforward" in p.stderr
    assert not (tmp_path / "youbot.csv").exists()


def test_p_only_lags_a_moving_reference_and_names_its_variant(default_result):
    task = default_task().with_changes(feedforward=False)
    r = simulate(task)
    assert controller_name(r) == "P only" and controller_name(default_result) == "feedforward + P"
    assert controller_name(simulate(task.with_changes(Ki=0.5 * np.eye(6)))) == "PI only"
    # without feedforward the error settles to a lag of about |V_d| / Kp on the moving segments
    transit = slice(*r.plan.line_ranges("transit")[1])
    lag = np.linalg.norm(r.xerr[transit], axis=1).max()
    assert lag > 10 * np.linalg.norm(default_result.xerr[transit], axis=1).max()
    assert lag > 0.05
    assert math.isfinite(lag) and check_csv(task, r.configs).figures["max_joint_speed"] <= task.max_joint_speed + 1e-9


def test_commanded_speeds_respect_limits_through_the_kernel():
    lim = DEFAULT_JOINT_LIMITS
    theta = np.array([0.0, lim.upper[1], -1.0, lim.lower[3], 0.0])
    config = np.concatenate([[0.0, 0.0, 0.0], theta, np.zeros(4)])
    q = commanded_speeds(config, [0, 2.0, 0, 1.0, 0, -1.0], lim, dt=0.01)
    nxt = theta + q[4:] * 0.01
    assert np.all(nxt >= lim.lower - 1e-12) and np.all(nxt <= lim.upper + 1e-12)


def test_feedback_kernel_skips_the_integral_only_when_asked():
    """integral=None (the loop without an integral gain) gives the same V and X_err, bit for bit, as
    keeping the integral, and comes back None; a nonzero K_i still reads it."""
    X = end_effector_pose([0.1, 0.2, -0.1, 0.3, -0.4, -1.0, -1.2, 0.5]).tolist()[:3]
    Xd = end_effector_pose([0.0, 0.25, -0.05, 0.2, -0.3, -1.1, -1.0, 0.4])
    row = [*Xd[:3, :3].ravel().tolist(), *Xd[:3, 3].tolist()]
    Vd = RNG.normal(size=6).tolist()
    Kp = fc.gain_entries(1.5)
    kept = fc.feedback_floats(X, row, Vd, Kp, fc.NO_GAIN, 0.01, [0.0] * 6)
    skipped = fc.feedback_floats(X, row, Vd, Kp, fc.NO_GAIN, 0.01, None)
    assert skipped[0] == kept[0] and skipped[1] == kept[1] and skipped[2] is None
    np.testing.assert_array_equal(kept[2], np.array(kept[1]) * 0.01)
    with_ki = fc.feedback_floats(X, row, Vd, Kp, fc.gain_entries(0.5), 0.01, [0.0] * 6)
    np.testing.assert_allclose(np.array(with_ki[0]) - kept[0], 0.5 * np.array(kept[2]), rtol=0, atol=1e-13)


def test_so3_log_is_the_rotation_part_of_se3_logs_kernel():
    from youbot_capstone.lie import se3_log, so3_exp, so3_log

    for angle in (1e-9, 0.3, 2.0, math.pi - 1e-9, math.pi):
        axis = RNG.normal(size=3)
        T = np.eye(4)
        T[:3, :3] = so3_exp(angle * axis / np.linalg.norm(axis))
        T[:3, 3] = RNG.normal(size=3)
        np.testing.assert_array_equal(so3_log(T[:3, :3]), se3_log(T)[:3])


def test_the_arm_frame_kernel_and_its_named_view_agree():
    """``youbot.arm_floats`` (the loop's plain tuple), ``youbot.ArmFrame`` (its named fields) and the
    kernel that unpacks it (``speeds_floats``, under the same names, in the same order) are one layout."""
    import inspect

    from youbot_capstone import youbot as yb

    theta = RNG.uniform(-1.5, 1.5, 5).tolist()
    named = yb.arm_frame(*theta)
    assert tuple(named) == yb.arm_floats(*theta) and type(yb.arm_floats(*theta)) is tuple
    unpacked = next(line.split("=")[0].replace(" ", "").split(",")
                    for line in inspect.getsource(fc.speeds_floats).splitlines() if line.strip().endswith("= arm"))
    assert tuple(unpacked) == yb.ArmFrame._fields
    np.testing.assert_allclose(named.radius, yb.J2_OFFSET_X + named.dr2, atol=1e-15)
