"""The ODE engine: its ctypes layer, geometry, sharp edges and verdicts; marginal grasps in three engines."""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import sys

import numpy as np
import pytest

from conftest import RESULTS
from youbot_capstone import load_task
from youbot_capstone.physics import core, isolate, odelib
from youbot_capstone.physics.cli import add_replay_arguments, run_replay
from youbot_capstone.physics.core import FINGER_MAX, FINGER_MIN, Player, replay
from youbot_capstone.physics.isolate import EngineCrashed, call_in_child
from youbot_capstone.physics.replay import read_csv
from youbot_capstone.physics.scene import FINGER_THICKNESS, MissingSimDependency
from youbot_capstone.task import dumps_toml
from youbot_capstone.youbot import FINGER_LENGTH, end_effector_pose

try:
    odelib.load()
    HAVE_ODE = True
except MissingSimDependency:
    HAVE_ODE = False

needs_ode = pytest.mark.skipif(not HAVE_ODE, reason="the ODE library (libode8) is not installed")
SHIFT = np.array([0.0, 0.08, 0.0])  # [m] the cube 8 cm sideways (along the closing axis)
STILL = np.zeros(8)


@pytest.fixture(scope="module")
def task():
    return load_task(RESULTS / "best")


@pytest.fixture(scope="module")
def configs():
    return read_csv(RESULTS / "best" / "youbot.csv")


def cli(*argv: str) -> int:
    return run_replay(add_replay_arguments(argparse.ArgumentParser()).parse_args(list(argv)))


def backend(task, **params):
    from youbot_capstone.physics.ode_backend import OdeBackend, OdeParameters

    timestep = params.pop("timestep", 0.005)
    return OdeBackend(task, timestep=timestep, params=OdeParameters(**params))


def in_process(task, configs, timestep=0.005, hold=1.0, **params):
    """A replay in this process (not in a child), with ``OdeParameters(**params)``, and its backend's messages."""
    b = backend(task, timestep=timestep, **params)
    try:
        player = Player(b, np.asarray(configs, dtype=float), task.cube_initial, task.cube_goal)
        player.run()
        player.hold(hold)
        return player.result(hold, 0.0), b.messages
    finally:
        b.close()


# --- the ctypes layer and the child process ---------------------------------------------------------


@needs_ode
def test_dcollide_fills_the_contact_structs_a_resting_box_on_the_floor():
    lib = odelib.load()
    plane, box = lib.dCreatePlane(None, 0.0, 0.0, 1.0, 0.0), lib.dCreateBox(None, 0.05, 0.05, 0.05)
    world = lib.dWorldCreate()
    body = lib.dBodyCreate(world)
    lib.dGeomSetBody(box, body)
    lib.dBodySetPosition(body, 0.3, -0.2, 0.0249)  # 0.1 mm into the floor
    contacts = (odelib.dContact * 8)()
    n = lib.dCollide(box, plane, 8, ctypes.addressof(contacts) + odelib.dContact.geom.offset,
                     ctypes.sizeof(odelib.dContact))
    try:
        assert n == 4  # the four bottom corners
        for c in contacts[:n]:
            assert c.geom.depth == pytest.approx(1e-4, abs=1e-9)
            assert list(c.geom.normal)[:3] == pytest.approx([0.0, 0.0, 1.0])
            assert abs(c.geom.pos[0] - 0.3) == pytest.approx(0.025) and abs(c.geom.pos[1] + 0.2) == pytest.approx(0.025)
            assert (c.geom.g1, c.geom.g2) == (box, plane)
        assert contacts[n].geom.g1 is None  # nothing written past the n reported
        assert lib.dCheckConfiguration(b"ODE_double_precision") == 1
    finally:
        lib.dGeomDestroy(box)
        lib.dGeomDestroy(plane)
        lib.dWorldDestroy(world)


@needs_ode
@pytest.mark.parametrize(("call", "status"), [("dError", "exit status 1"), ("dDebug", "signal 6")])
def test_a_fatal_ode_error_ends_the_child_not_the_caller(call, status):
    def fatal():
        getattr(odelib.load(), call)(7, b"the test's own fatal error")
        return "not reached"

    with pytest.raises(EngineCrashed) as exc:
        call_in_child(fatal)
    message = str(exc.value)
    assert "the test's own fatal error" in message and status in message and "\n" not in message
    assert call_in_child(lambda: 6 * 7) == 42  # this process goes on, and so do its children


def test_call_in_child_returns_values_and_raises_exceptions():
    assert call_in_child(lambda a, b=1: (a, b, isolate.in_child()), 2, b=3) == (2, 3, True)
    assert not isolate.in_child()
    with pytest.raises(ValueError, match="from the child"):
        call_in_child(lambda: (_ for _ in ()).throw(ValueError("from the child")))


@needs_ode
def test_cli_reports_an_engine_crash_in_one_line(monkeypatch, capsys):
    from youbot_capstone.physics import ode_backend

    def crash(self, joints, rates, target):
        self.lib.dError(1, b"simulated internal error")

    monkeypatch.setattr(ode_backend.OdeBackend, "step", crash)  # the child inherits it
    assert cli(str(RESULTS / "best"), "--engine", "ode") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --engine ode: the engine crashed")
    assert "simulated internal error" in err[0] and "exit status 1" in err[0]


def test_cli_without_the_ode_library_exits_2_naming_what_to_install(monkeypatch, capsys):
    monkeypatch.setattr(odelib, "_LIBRARY", None)
    monkeypatch.setattr(odelib, "_CANDIDATES", ())
    monkeypatch.setattr(odelib.ctypes.util, "find_library", lambda name: None)
    assert cli(str(RESULTS / "best"), "--engine", "ode") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")
    assert "apt-get install libode8" in err[0] and "brew install ode" in err[0]


# --- the scene ---------------------------------------------------------------------------------------


@needs_ode
def test_palm_and_pads_follow_end_effector_pose_on_random_configurations(task):
    b = backend(task.with_changes(cube_initial=np.array([9.0, 9.0, 0.0])), timestep=0.005)
    rng = np.random.default_rng(5)
    checked = 0
    try:
        while checked < 20:
            q = np.concatenate((rng.uniform(-2, 2, 3), rng.uniform(-math.pi, math.pi, 5)))
            finger = rng.uniform(FINGER_MIN, FINGER_MAX)
            b.reset(q, finger)
            if b.pad_clearance() < 0.01:  # a pad in the floor would be pushed: not a geometry case
                continue
            checked += 1
            T = end_effector_pose(q)
            np.testing.assert_allclose(b.ee_pose(), T, rtol=0, atol=1e-9)
            assert [f for f, _ in b.fingers()] == pytest.approx([finger, finger], abs=1e-9)
            for (centre, R), sign in zip(b.pad_boxes(), (1.0, -1.0), strict=True):
                local = np.array([0.0, sign * (finger + FINGER_THICKNESS / 2), -FINGER_LENGTH / 2, 1.0])
                np.testing.assert_allclose(centre, (T @ local)[:3], rtol=0, atol=1e-9)
                np.testing.assert_allclose(R, T[:3, :3], rtol=0, atol=1e-9)
            # One step with the robot moving: the kinematic palm arrives where the kinematics say.
            rates = rng.uniform(-1.0, 1.0, 8)
            b.step(q, rates, finger)
            np.testing.assert_allclose(b.ee_pose(), end_effector_pose(q + b.timestep * rates), rtol=0, atol=1e-5)
    finally:
        b.close()


@needs_ode
@pytest.mark.parametrize("timestep", [0.01, 0.005])
def test_gripper_stroke_ends_within_0625_s_both_ways(task, timestep):
    row = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -0.5, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    rows = np.tile(row, (300, 1))
    rows[10:150, 12] = 1.0
    far = task.with_changes(cube_initial=np.array([3.0, 3.0, 0.0]))
    opening = replay(far, rows, engine="ode", timestep=timestep, hold=0.0).trace.opening
    assert opening[9] == pytest.approx(2 * FINGER_MAX, abs=1e-4)
    assert opening[10 + 62] == pytest.approx(2 * FINGER_MIN, abs=5e-4)
    assert opening[150 + 62] == pytest.approx(2 * FINGER_MAX, abs=5e-4)
    assert opening[10 + 30] > 0.04


def test_timestep_range_is_a_fact_of_each_engine(configs, task):
    assert core.engine_fact("ode", "min_substeps") == 1 and core.engine_fact("mujoco", "min_substeps") == 5
    assert core.engine_fact("ode", "default_timestep") == 0.005
    assert core.engine_fact("bullet", "default_timestep") == 0.002
    assert core.substeps_per_line(0.01, 1) == 1 and core.substeps_per_line(0.005, 1) == 2
    for bad in (0.003, 0.02):
        with pytest.raises(ValueError, match="1 to 100 equal steps"):
            replay(task, configs[:10], engine="ode", timestep=bad)
    with pytest.raises(ValueError, match="5 to 100 equal steps"):
        replay(task, configs[:10], engine="bullet", timestep=0.005)


# --- sharp edges, each pinned ----------------------------------------------------------------------


@needs_ode
def test_travel_stop_kick_is_avoided_by_the_stops_margin(task):
    # A finger resting on its stop and powered away from it gets fudge × FMax for the whole step:
    # at 10 ms, with the stops at the ramp's own ends, round-off alone throws the open fingers shut.
    far = task.with_changes(cube_initial=np.array([3.0, 3.0, 0.0]))
    q = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -0.5, -1.0, 0.0])
    moved = {}
    for margin in (0.0, 0.001):
        b = backend(far, timestep=0.01, limit_margin=margin)
        try:
            b.reset(q, FINGER_MAX)
            for _ in range(3):
                b.step(q, STILL, FINGER_MAX - 1e-9)
            moved[margin] = max(abs(f - FINGER_MAX) for f, _ in b.fingers())
        finally:
            b.close()
    assert moved[0.0] > 0.005  # kicked by millimetres
    assert moved[0.001] < 1e-6  # the default margin: still


@needs_ode
def test_equal_finger_forces_leave_the_cube_floating(task, configs):
    # Two force-limited fingers with the same limit balance exactly: the cube drifts along y_e.
    equal, _ = in_process(task, configs, follower_force_ratio=1.0)
    default, _ = in_process(task, configs)
    assert equal.max_slip_m > 0.005 and default.max_slip_m < 0.001
    assert default.success


@needs_ode
def test_two_replays_in_one_process_are_identical_and_the_seed_matters(task, configs):
    def three():
        return [in_process(task, configs[:1300], timestep=0.01, seed=s)[0].trace.cube_pos for s in (0, 0, 1)]

    a, b, c = call_in_child(three)  # in one process, one after the other
    np.testing.assert_array_equal(a, b)
    assert np.abs(a - c).max() > 1e-7  # QuickStep's order is random: seeded per scene, it repeats
    forked = replay(task, configs[:1300], engine="ode", timestep=0.01, hold=1.0).trace.cube_pos
    np.testing.assert_array_equal(forked, a)


@needs_ode
def test_lcp_messages_are_counted_not_printed(task, configs, capfd):
    # dWorldStep (the big-matrix LCP) with contact CFM 0 floods "LCP internal error, s <= 0".
    def run(cfm):
        result, messages = in_process(task, configs[:1100], timestep=0.01, hold=0.0, quickstep=False, soft_cfm=cfm)
        return messages, odelib.load().messages.last

    flooded, last = call_in_child(run, 0.0)
    clean, _ = call_in_child(run, 1e-5)
    out, err = capfd.readouterr()
    assert flooded > 50 and "LCP internal error" in last and clean == 0
    assert "LCP" not in err and "LCP" not in out


# --- verdicts ------------------------------------------------------------------------------------------


@needs_ode
@pytest.mark.parametrize("timestep", [0.005, 0.01])
@pytest.mark.parametrize("name", ["best", "overshoot", "newTask"])
def test_results_place_the_cube_at_5_and_10_ms(name, timestep):
    result = replay(load_task(RESULTS / name), read_csv(RESULTS / name / "youbot.csv"), engine="ode",
                    timestep=timestep)
    assert result.success, result.reasons
    assert result.engine == "ode" and result.substeps == round(0.01 / timestep)
    assert result.position_error_m < 0.005 and result.max_slip_m < 0.003
    assert result.grasp_opening_m == pytest.approx(0.05, abs=0.0015)


@needs_ode
@pytest.mark.parametrize("timestep", [0.005, 0.01])
def test_cube_moved_8cm_sideways_fails(task, configs, timestep):
    moved = task.with_changes(cube_initial=task.cube_initial + SHIFT)
    result = replay(moved, configs, engine="ode", timestep=timestep)
    assert not result.success and not result.grasped
    np.testing.assert_allclose(result.cube_final[:2], moved.cube_initial[:2], rtol=0, atol=0.005)


@needs_ode
def test_cli_engine_ode_json_and_margins_of_a_failing_csv(tmp_path, task, capsys):
    (tmp_path / "task.toml").write_text(
        dumps_toml({"cube": {"initial": (task.cube_initial + SHIFT).tolist(), "goal": task.cube_goal.tolist()}}),
        encoding="utf-8",
    )
    csv = str(RESULTS / "best" / "youbot.csv")
    assert cli(str(tmp_path / "task.toml"), "--csv", csv, "--engine", "ode", "--margins", "--json") == 1
    out = capsys.readouterr().out
    record = json.loads(out.strip().splitlines()[-1])
    assert record["engine"] == "ode" and record["success"] is False and record["timestep_s"] == 0.005
    assert record["margins"]["engine"] == "ode" and record["margins"]["replays"] == 0
    assert "ode, timestep 5 ms" in out.splitlines()[0]


def test_friction_scaling_of_the_ode_pairs():
    from youbot_capstone.physics.margins import scale_friction
    from youbot_capstone.physics.ode_backend import OdeParameters

    scaled, mu = scale_friction("ode", OdeParameters(friction_scale=0.5), 0.2)
    assert mu == pytest.approx(0.1)
    assert scaled.pair_friction() == pytest.approx((0.1, 0.07, 0.1))


@needs_ode
def test_sweep_task_replayed_in_all_three_engines_agrees():
    pytest.importorskip("mujoco")
    pytest.importorskip("pybullet")
    from youbot_capstone.physics.agreement import engines_of
    from youbot_capstone.sweep import Summary, SweepOptions, run_one

    outcome = run_one((0, 3, SweepOptions(physics=True, engine="all")))
    assert outcome.ok, outcome.problems
    f = outcome.figures
    assert f["engines_agree"] is True and f["physics_success"] and f["bullet_success"] and f["ode_success"]
    gaps = [f["gap_mujoco_bullet_mm"], f["gap_mujoco_ode_mm"], f["gap_bullet_ode_mm"]]
    assert f["engines_gap_mm"] == max(gaps) < 5.0
    summary = Summary(1)
    summary.add(outcome)
    report = "\n".join(summary.lines())
    assert "verdicts agree on 1/1 tasks" in report and "engines: bullet-ode apart" in report
    assert engines_of("all") == ("mujoco", "bullet", "ode") and engines_of("both") == ("mujoco", "bullet")


# --- marginal grasps: synthetic CSVs from results/best ---------------------------------------------------


def _first_close(rows):
    return int(np.flatnonzero((rows[1:, 12] == 1.0) & (rows[:-1, 12] == 0.0))[0]) + 1


def _lower_e(rows, depth_of_line):
    """The CSV with {e} lowered by ``depth_of_line(i)`` [m] (world z) by the arm joints, its rotation kept."""
    out = rows.copy()
    for i in range(len(rows)):
        dz = depth_of_line(i)
        if dz == 0.0:
            continue
        goal = end_effector_pose(rows[i])
        goal[2, 3] -= dz
        q = out[i].copy()
        for _ in range(10):  # Gauss-Newton on the five arm joints, numerical Jacobian
            T = end_effector_pose(q)
            err = np.concatenate((goal[:3, 3] - T[:3, 3], 0.5 * sum(np.cross(T[:3, k], goal[:3, k]) for k in range(3))))
            if np.linalg.norm(err) < 1e-11:
                break
            J = np.empty((6, 5))
            for k in range(5):
                dq = q.copy()
                dq[3 + k] += 1e-7
                Tk = end_effector_pose(dq)
                R = Tk[:3, :3] @ T[:3, :3].T
                J[:3, k] = (Tk[:3, 3] - T[:3, 3]) / 1e-7
                J[3:, k] = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2e-7
            q[3:8] += np.linalg.lstsq(J, err, rcond=None)[0]
        out[i] = q
    return out


def _pad_clearance(row, finger=FINGER_MAX):
    """Height of the lowest corner of the open pads above the floor at ``row`` [m] (geometry only)."""
    T = end_effector_pose(row)
    corners = [(x, s * (finger + t), z, 1.0) for x in (-0.01, 0.01) for s in (-1, 1) for t in (0.0, FINGER_THICKNESS)
               for z in (-FINGER_LENGTH, 0.0)]
    return float(min((T @ np.array(c))[2] for c in corners))


def fingers_in_the_floor_and_creeping(rows, depth=0.002, creep=0.01):
    """results/best with the fingertips ``depth`` [m] into the floor while they close, and the chassis
    creeping at ``creep`` [m/s] along its heading from the arrival at the grasp to just after the lift."""
    g = _first_close(rows)
    z = np.array([end_effector_pose(r)[2, 3] for r in rows])
    arrive = g - int(np.argmax(np.abs(z[:g][::-1] - z[g]) > 1e-3))
    lift = g + int(np.argmax(z[g:] > z[g] + 1e-3))
    drop = _pad_clearance(rows[g]) + depth

    def depth_of_line(i):  # cosine ramps down over 0.6 s before the arrival and up after the lift
        if i < arrive - 60 or i > lift + 60:
            return 0.0
        if i < arrive:
            return drop * 0.5 * (1 - math.cos(math.pi * (i - arrive + 60) / 60))
        if i <= lift:
            return drop
        return drop * 0.5 * (1 + math.cos(math.pi * (i - lift) / 60))

    out = _lower_e(rows, depth_of_line)
    heading = np.array([math.cos(rows[g, 0]), math.sin(rows[g, 0])])
    steps = np.clip(np.arange(len(rows)) - arrive, 0, lift + 30 - arrive)
    out[:, 1:3] += creep * 0.01 * steps[:, None] * heading
    return out


@pytest.fixture(scope="module")
def floor_creep(task, configs):
    return fingers_in_the_floor_and_creeping(configs)


def need(engine):
    """Skip unless ``engine`` can run here."""
    if engine == "ode":
        if not HAVE_ODE:
            pytest.skip("the ODE library (libode8) is not installed")
    else:
        pytest.importorskip({"mujoco": "mujoco", "bullet": "pybullet"}[engine])


def test_synthetic_fingers_press_2mm_into_the_floor_while_closing(floor_creep, configs):
    need("mujoco")
    g = _first_close(configs)
    r = replay(load_task(RESULTS / "best"), floor_creep[: g + 70], engine="mujoco", hold=0.0)
    assert -0.0025 < r.min_finger_clearance_m < -0.0015 and r.finger_floor_contact_s > 0.6
    added = floor_creep[g:g + 60, 1:3] - configs[g:g + 60, 1:3]
    speed = np.linalg.norm(np.diff(added, axis=0), axis=1) / 0.01
    np.testing.assert_allclose(speed, 0.01, rtol=1e-9)  # the chassis creeps 1 cm/s more through the close


@pytest.mark.parametrize(("engine", "timestep"), [("mujoco", None), ("bullet", None), ("ode", 0.005), ("ode", 0.01)])
def test_fingers_in_the_floor_with_a_creeping_chassis_carry_the_cube_in_every_engine(engine, timestep, task,
                                                                                     floor_creep):
    need(engine)
    r = replay(task, floor_creep, engine=engine, timestep=timestep)
    assert r.success, r.reasons
    assert r.lifted and r.max_slip_m < 0.005 and r.position_error_m < 0.01
    assert r.finger_floor_contact_s > 0.6  # the pads did drag through the floor


def test_bullet_drops_that_cube_with_friction_anchors_on_the_pads_floor_contacts(task, floor_creep):
    # The anchor pins a pad's floor contact where it first touched: the pads dragged through the
    # floor ratchet shut on the cube's bottom edge and squeeze it up out of the grasp.
    need("bullet")
    from youbot_capstone.physics.bullet import BulletParameters

    r = replay(task, floor_creep, engine="bullet", params=BulletParameters(pad_floor_anchor=True))
    assert not r.success and r.grasped and r.lifted
    assert r.max_slip_m > 0.02  # MuJoCo, ODE and the default Bullet: < 5 mm
    assert any("from the goal" in reason for reason in r.reasons)


@pytest.mark.parametrize(("engine", "timestep", "arrives"),
                         [("mujoco", None, True), ("ode", 0.005, True), ("ode", 0.01, True), ("bullet", None, False)])
def test_a_cube_twisted_across_the_fingers(engine, timestep, arrives, task, configs):
    # The cube 17.5° off the gripper's yaw: the fingers first touch it 62.7 mm apart, across two
    # corners.  MuJoCo's and ODE's contacts let the corners creep and the cube turns square in the
    # grasp; Bullet's rigid Coulomb contacts hold it by the corners (μ 1 > tan 27.5°, the corners'
    # line off the pads' normal) and put it down 17.5° off.
    need(engine)
    twist = math.radians(17.5)
    assert 50.0 * (math.cos(twist) + math.sin(twist)) == pytest.approx(62.7, abs=0.05)  # [mm] first touch
    twisted = task.with_changes(cube_initial=task.cube_initial + np.array([0.0, 0.0, twist]))
    r = replay(twisted, configs, engine=engine, timestep=timestep)
    assert r.success is arrives, r.reasons
    assert r.lifted and r.position_error_m < 0.01
    if arrives:
        assert r.max_slip_rad > math.radians(12.0)  # turned in the grasp
    else:
        assert r.reasons == [f"yaw {math.degrees(r.yaw_error_rad):.1f}° off the goal (limit 10°)"]
        assert math.degrees(r.yaw_error_rad) == pytest.approx(17.5, abs=1.0) and r.max_slip_rad < math.radians(1.0)


def test_isolated_replay_keeps_the_callers_stdout_clean(capfd):
    # A child writes nothing of its own and flushes nothing of ours twice.
    print("before", flush=False)
    sys.stdout.flush()
    call_in_child(lambda: os.getpid())
    out, _ = capfd.readouterr()
    assert out == "before\n"
