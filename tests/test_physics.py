"""The MuJoCo stand-in for Scene 6: geometry, the verdict on good and bad CSVs, the CLI, the video."""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from youbot_capstone.physics import core  # noqa: E402
from youbot_capstone.physics.cli import add_replay_arguments, run_replay  # noqa: E402
from youbot_capstone.physics.replay import CsvError, read_csv, replay, yaw_error  # noqa: E402
from youbot_capstone.physics.scene import (  # noqa: E402
    FINGER_MAX,
    FINGER_MIN,
    SceneIndex,
    build_model,
)
from youbot_capstone.physics.video import frame_lines, render_video  # noqa: E402
from youbot_capstone.simulation import simulate  # noqa: E402
from youbot_capstone.task import default_task, dumps_toml  # noqa: E402
from youbot_capstone.youbot import end_effector_pose  # noqa: E402

SHIFT = np.array([0.0, 0.08, 0.0])  # [m] the cube 8 cm sideways (along the closing axis y_e)


@pytest.fixture(scope="module")
def configs() -> np.ndarray:
    return simulate(default_task()).configs


@pytest.fixture(scope="module")
def good(configs):
    return replay(default_task(), configs)


def write_case(folder, configs, task: dict | None = None) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "task.toml").write_text(dumps_toml(task or {}), encoding="utf-8")
    np.savetxt(folder / "youbot.csv", configs, delimiter=",", fmt="%.8f")


def cli(*argv: str) -> int:
    return run_replay(add_replay_arguments(argparse.ArgumentParser()).parse_args(list(argv)))


# --- the scene -----------------------------------------------------------------------------------


def test_model_ee_site_matches_poe_on_random_configurations():
    model = build_model([1.0, 0.0, 0.0], [0.0, -1.0, -math.pi / 2])
    data = mujoco.MjData(model)
    index = SceneIndex(model)
    rng = np.random.default_rng(7)
    for _ in range(25):
        config = np.concatenate((rng.uniform(-2, 2, 3), rng.uniform(-math.pi, math.pi, 9)))
        index.set_robot(data, config)
        mujoco.mj_kinematics(model, data)
        T_model, T_poe = index.ee_pose(data), end_effector_pose(config)
        np.testing.assert_allclose(T_model[:3, 3], T_poe[:3, 3], rtol=0, atol=1e-9)
        # Rotation error angle from the skew part of R_model^T R_poe (acos of the trace is ill-conditioned).
        R_err = T_model[:3, :3].T @ T_poe[:3, :3]
        skew = (R_err - R_err.T) / 2
        assert np.linalg.norm([skew[2, 1], skew[0, 2], skew[1, 0]]) <= 1e-9
        assert np.trace(R_err) > 2.9  # ... and not a half turn


def test_only_floor_fingers_and_cube_are_respondable():
    model = build_model([1.0, 0.0, 0.0], [0.0, -1.0, 0.0])
    names = {
        mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
        for g in range(model.ngeom)
        if model.geom_contype[g] or model.geom_conaffinity[g]
    }
    assert names == {"floor", "pad_left", "pad_right", "cube"}


def test_timestep_must_split_a_line_into_five_to_100_steps(configs):
    for bad in (0.003, 0.005, 1e-300, 5e-5):
        with pytest.raises(ValueError, match="5 to 100 equal steps"):
            replay(default_task(), configs[:10], timestep=bad)


# --- the verdict ---------------------------------------------------------------------------------


def test_default_csv_places_the_cube_at_the_goal(good):
    assert good.success, good.reasons
    assert good.grasped and good.lifted
    assert good.position_error_m < 0.005
    assert good.yaw_error_rad < math.radians(2.0)
    assert good.max_slip_m < 0.003
    assert good.resting_on_floor and good.settled and not good.held_at_end
    assert good.min_finger_clearance_m > 0.0 and good.finger_floor_contact_s == 0.0
    # The fingers closed on the 5 cm cube, not to their stop.
    assert good.grasp_opening_m == pytest.approx(0.05, abs=0.001)


def test_prescribed_joints_follow_the_csv_even_while_holding(configs, good):
    # {e} of every line, as the physics saw it, is the PoE pose of the CSV line: contacts never pushed.
    poses = np.array([end_effector_pose(c)[:3, 3] for c in configs])
    np.testing.assert_allclose(good.trace.ee_pos, poses, rtol=0, atol=1e-9)
    assert good.trace.held.sum() > 500  # ... including the lines where the cube was carried


def test_halving_the_timestep_keeps_the_verdict(configs, good):
    fine = replay(default_task(), configs, timestep=0.001)
    assert fine.success == good.success
    assert fine.lifted == good.lifted
    np.testing.assert_allclose(fine.cube_final[:2], good.cube_final[:2], rtol=0, atol=0.002)


def test_cube_moved_8cm_sideways_is_left_behind(configs):
    task = default_task()
    moved = task.with_changes(cube_initial=task.cube_initial + SHIFT)
    result = replay(moved, configs)
    assert not result.success
    assert not result.grasped and not result.lifted
    # Untouched: it stays where it was put.
    np.testing.assert_allclose(result.cube_final[:2], moved.cube_initial[:2], rtol=0, atol=0.005)
    assert result.position_error_m > 1.0


def test_gripper_stroke_ends_within_0625_s_both_ways():
    # Arm up high and still; the gripper closes on nothing at line 10 and opens at line 150.
    row = np.array([0.0, 0.0, 0.0, 0.0, 0.0, -0.5, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    rows = np.tile(row, (300, 1))
    rows[10:150, 12] = 1.0
    trace = replay(default_task(), rows, hold=0.0).trace
    assert trace.opening[9] == pytest.approx(2 * FINGER_MAX, abs=1e-4)  # open before the change
    assert trace.opening[10 + 62] == pytest.approx(2 * FINGER_MIN, abs=1e-4)  # closed 0.62 s later
    assert trace.opening[10 + 30] > 2 * FINGER_MIN + 0.01  # ... and not instantly
    assert trace.opening[150 + 62] == pytest.approx(2 * FINGER_MAX, abs=1e-4)


def test_yaw_error_is_modulo_the_cubes_quarter_turn():
    assert yaw_error(math.pi / 2 + 0.1, 0.0) == pytest.approx(0.1)
    assert yaw_error(-0.1, math.pi) == pytest.approx(0.1)
    assert yaw_error(math.pi / 4, 0.0) == pytest.approx(math.pi / 4)


# --- the command line ----------------------------------------------------------------------------


def test_cli_default_task_exits_0_and_ends_with_json(tmp_path, configs, capsys):
    write_case(tmp_path / "best", configs)
    assert cli(str(tmp_path / "best"), "--json") == 0
    out = capsys.readouterr().out.strip().splitlines()
    assert any("SUCCESS" in line for line in out)
    record = json.loads(out[-1])
    for key in ("success", "cube_final", "position_error_m", "yaw_error_rad", "lifted", "max_slip_m"):
        assert key in record
    assert record["success"] is True and record["lifted"] is True
    assert len(record["cube_final"]) == 3


def test_cli_shifted_cube_exits_1(tmp_path, configs, capsys):
    task = {"cube": {"initial": (default_task().cube_initial + SHIFT).tolist()}}
    write_case(tmp_path / "moved", configs, task)
    assert cli(str(tmp_path / "moved" / "task.toml"), "--json") == 1
    record = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert record["success"] is False and record["lifted"] is False


def _bad_csvs(configs):
    good_text = "\n".join(",".join(f"{v:.6f}" for v in row) for row in configs[:5])
    lines = good_text.splitlines()
    nan = lines[2].split(",")
    nan[4] = "nan"
    half = lines[3].split(",")
    half[12] = "0.5"
    return {
        "columns": "\n".join(lines[:2] + [",".join(lines[2].split(",")[:12])] + lines[3:]),
        "nan": "\n".join(lines[:2] + [",".join(nan)] + lines[3:]),
        "gripper": "\n".join(lines[:3] + [",".join(half)] + lines[4:]),
        "text": "\n".join(lines[:1] + [lines[1].replace(lines[1].split(",")[0], "abc", 1)] + lines[2:]),
        "short": lines[0],
    }


@pytest.mark.parametrize("case", ["missing", "columns", "nan", "gripper", "text", "short"])
def test_cli_bad_csv_exits_2_with_one_line(tmp_path, configs, capsys, case):
    write_case(tmp_path, configs[:5])
    csv = tmp_path / "youbot.csv"
    if case == "missing":
        csv.unlink()
    else:
        csv.write_text(_bad_csvs(configs)[case] + "\n", encoding="utf-8")
    assert cli(str(tmp_path)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ")
    with pytest.raises(CsvError) as info:
        read_csv(csv)
    assert isinstance(info.value, ValueError) and "\n" not in str(info.value)


def test_cli_bad_task_and_bad_timestep_exit_2(tmp_path, configs, capsys):
    write_case(tmp_path, configs[:5])
    (tmp_path / "task.toml").write_text("[cube]\ninitial = [1, 0]\n", encoding="utf-8")
    assert cli(str(tmp_path)) == 2
    assert capsys.readouterr().err.strip() == "error: cube.initial: must have 3 values, got 2"
    write_case(tmp_path, configs[:5])
    assert cli(str(tmp_path), "--timestep", "0.003") == 2
    assert capsys.readouterr().err.startswith("error: --timestep")


def test_cli_without_mujoco_says_how_to_install(tmp_path, configs, capsys, monkeypatch):
    write_case(tmp_path, configs[:5])
    monkeypatch.setitem(sys.modules, "mujoco", None)  # makes `import mujoco` raise ImportError
    assert cli(str(tmp_path)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and 'pip install -e ".[sim]"' in err[0]


# --- the video -----------------------------------------------------------------------------------


def test_video_of_50_lines_has_13_frames_of_640x480(tmp_path, configs, capsys):
    iio = pytest.importorskip("imageio.v2")
    path = tmp_path / "short.mp4"
    render_video(default_task(), configs[:50], path, fps=25, progress=True)
    assert "100%" in capsys.readouterr().err  # the progress bar
    reader = iio.get_reader(path)
    try:
        assert reader.count_frames() == len(frame_lines(50, 25)) == 13  # ceil(50 · 0.01 s · 25 fps)
        assert reader.get_data(0).shape == (480, 640, 3)
    finally:
        reader.close()
    assert [p.name for p in tmp_path.iterdir()] == ["short.mp4"]  # no temporary file left


def test_frame_lines_cover_the_csv_duration():
    assert frame_lines(50, 25) == list(range(0, 50, 4))
    lines = frame_lines(2290, 30)  # 22.9 s at 30 fps
    assert len(lines) == 687 and lines[-1] <= 2289
    assert frame_lines(51, 25)[-1] == 48 and len(frame_lines(51, 25)) == 13  # 0.51 s: frames at 0..0.48 s


def test_cli_video_with_still_frame(tmp_path, configs, capsys):
    iio = pytest.importorskip("imageio.v3")
    write_case(tmp_path, configs[:40])
    video, still = tmp_path / "v.mp4", tmp_path / "still.png"
    # 0.4 s of the default CSV never reaches the grasp: the cube stays at its start, exit 1
    assert cli(str(tmp_path), "--video", str(video), "--still", f"0.2:{still}") == 1
    assert video.is_file() and iio.imread(still).shape == (480, 640, 3)
    assert cli(str(tmp_path), "--still", f"0.2:{still}") == 2  # a still needs --video
    assert "--still" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["best", "overshoot", "newTask"])
def test_results_succeed_at_the_timestep_and_at_half_of_it(name):
    from conftest import RESULTS
    from youbot_capstone import load_task

    task = load_task(RESULTS / name)
    configs = read_csv(RESULTS / name / "youbot.csv")
    verdicts = [replay(task, configs, timestep=dt) for dt in (0.002, 0.001)]
    assert all(v.success for v in verdicts), [v.reasons for v in verdicts]
    assert abs(verdicts[0].position_error_m - verdicts[1].position_error_m) < 0.002


def test_cli_refuses_bad_video_still_and_huge_values(tmp_path, configs, capsys):
    write_case(tmp_path, configs[:20])
    (tmp_path / "v.mp4").mkdir()
    assert cli(str(tmp_path), "--video", str(tmp_path / "v.mp4")) == 2
    assert "is a folder" in capsys.readouterr().err
    for still in ("nan:s.png", "inf:s.png", "-1:s.png", "x:s.png"):
        assert cli(str(tmp_path), "--video", str(tmp_path / "w.mp4"), f"--still={still}") == 2
        assert capsys.readouterr().err.startswith("error: --still")
    assert cli(str(tmp_path), "--timestep", "1e-300") == 2
    assert capsys.readouterr().err.startswith("error: --timestep")
    rows = configs[:20].copy()
    rows[5, 1] = 1e300
    write_case(tmp_path / "huge", rows)
    assert cli(str(tmp_path / "huge")) == 2
    assert "out of range" in capsys.readouterr().err
    assert not (tmp_path / "w.mp4").exists()


# --- the engine-neutral core ---------------------------------------------------------------------


class StillBackend:
    """A backend without physics (``core.Backend``): the cube never moves, the fingers sit at their
    target.  It shows what the core needs of an engine, and that the core needs nothing more."""

    name = "still"

    def __init__(self, task, *, timestep, params=None):
        self.timestep, self.finger_speed = timestep, 0.05
        self.columns = np.arange(12)
        x, y, th = task.cube_initial
        self.cube_pos = np.array([x, y, 0.025])
        c, s = math.cos(th), math.sin(th)
        self.cube_rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.steps, self.joints, self.finger = 0, None, None

    def reset(self, joints, finger):
        self.joints, self.finger = np.array(joints), finger

    def step(self, joints, rates, target):
        self.joints, self.finger, self.steps = np.array(joints), target, self.steps + 1

    def finger_position(self):
        return self.finger

    def observe(self):
        T = end_effector_pose(np.concatenate((self.joints, np.zeros(1))))
        return core.Observation(
            cube_pos=self.cube_pos, cube_rot=self.cube_rot, ee_pos=T[:3, 3], ee_rot=T[:3, :3],
            fingers=np.array([self.finger, self.finger]), finger_speeds=np.zeros(2),
            pad_clearance=T[2, 3] - 0.035,
            contacts={"held": False, "pad_on_floor": False, "cube_on_floor": True, "extra": self.steps % 5 == 1},
        )

    def refresh(self):
        pass

    def cube_velocity(self):
        return np.zeros(3), np.zeros(3)

    def close(self):
        pass


def test_core_drives_any_backend_from_the_registry(monkeypatch, configs):
    monkeypatch.setitem(core.ENGINES, "still", f"{__name__}:StillBackend")
    task = default_task()
    result = replay(task, configs[:300], engine="still", timestep=0.002, hold=0.1)
    assert result.engine == "still" and json.loads(result.to_json())["engine"] == "still"
    assert not result.success and not result.grasped
    assert result.reasons[0] == "the fingers never held the cube"
    np.testing.assert_allclose(result.cube_final[:2], task.cube_initial[:2], rtol=0, atol=1e-12)
    # The robot's {e} is the CSV's at every line; an extra contact query is kept in the trace.
    poses = np.array([end_effector_pose(c)[:3, 3] for c in configs[:300]])
    np.testing.assert_allclose(result.trace.ee_pos, poses, rtol=0, atol=1e-12)
    assert result.trace.contacts["extra"].all()  # the first of each line's 5 steps (after 100 of pre-roll)
    assert result.hold_s == 0.1 and result.substeps == 5


def test_unknown_engine_and_negative_hold_are_refused(configs):
    with pytest.raises(ValueError, match="engine must be one of"):
        replay(default_task(), configs[:10], engine="physx")
    with pytest.raises(ValueError, match="hold must be >= 0 s"):
        replay(default_task(), configs[:10], hold=-1.0)


def test_default_result_names_its_engine(good):
    record = json.loads(good.to_json())
    assert record["engine"] == "mujoco" and record["hold_s"] == 1.0


def test_video_rendered_in_two_processes_equals_one(tmp_path, configs):
    one, two = tmp_path / "one.mp4", tmp_path / "two.mp4"
    first = render_video(default_task(), configs[:60], one, progress=False, jobs=1)
    second = render_video(default_task(), configs[:60], two, progress=False, jobs=2)
    assert one.read_bytes() == two.read_bytes()
    assert first.cube_final == second.cube_final == replay(default_task(), configs[:60]).cube_final


def test_physics_layer_needs_no_matplotlib_and_run_check_no_physics(tmp_path):
    import subprocess

    code = (
        "import sys\n"
        "import youbot_capstone.physics, youbot_capstone.physics.cli, youbot_capstone.physics.video\n"
        "assert not [m for m in sys.modules if m.startswith(('matplotlib', 'mujoco', 'imageio'))], sys.modules\n"
        "from youbot_capstone.cli import build_parser\n"
        "for k in [m for m in sys.modules if m.startswith('youbot_capstone.physics')]: del sys.modules[k]\n"
        "build_parser().parse_args(['check', 'x'])\n"
        "assert not [m for m in sys.modules if m.startswith('youbot_capstone.physics')]\n"
        "build_parser().parse_args(['replay', 'x', '--json'])\n"
        "assert 'youbot_capstone.physics.cli' in sys.modules\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr


def test_video_without_multisampling_is_another_valid_video(tmp_path, configs):
    iio = pytest.importorskip("imageio.v2")
    smooth, stepped = tmp_path / "smooth.mp4", tmp_path / "stepped.mp4"
    render_video(default_task(), configs[:20], smooth, progress=False, jobs=1)
    render_video(default_task(), configs[:20], stepped, progress=False, jobs=1, antialias=False)
    assert smooth.read_bytes() != stepped.read_bytes()
    reader = iio.get_reader(stepped)
    try:
        assert reader.count_frames() == 5 and reader.get_data(0).shape == (480, 640, 3)
    finally:
        reader.close()


def test_package_replay_is_the_module_and_its_replay_the_function():
    """``physics.replay`` is the module ``physics/replay.py`` (no function shadows a module); the
    function is ``physics.replay.replay``."""
    import importlib

    import youbot_capstone.physics as physics
    from youbot_capstone.physics.core import replay as core_replay

    module = importlib.import_module("youbot_capstone.physics.replay")
    from youbot_capstone.physics.replay import replay as fn

    assert fn is core_replay and physics.replay is module and module.replay is core_replay and callable(fn)
