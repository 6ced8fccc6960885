"""grade on submissions as students write them: each defect class as a named reproducer, then a
synthetic corpus (built from this project's own results) whose item verdicts are those a careful
human grader following the course page would give."""

import json
import math
import os
import shutil
import struct
import warnings
import zipfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import RESULTS, ROOT
from youbot_capstone.cli import main
from youbot_capstone.csv_io import csv_text
from youbot_capstone.grade import FAIL, PASS, SKIP, WARN, grade
from youbot_capstone.grade.archive import ArchiveError, unpacked
from youbot_capstone.grade.physics_items import PhysicsPlan, physics_item
from youbot_capstone.grade.readme import MAX_NUMBERS, find_pose, mostly_words, numbers
from youbot_capstone.grade.tables import read_table
from youbot_capstone.lie import se3_exp
from youbot_capstone.youbot import end_effector_pose

DEFAULT_GOAL = (0.0, -1.0, -math.pi / 2)


def item(report, folder, name):
    f = next(f for f in report.folders if f.name == folder)
    return next(i for i in f.items if i.name == name)


def top(report, name):
    return next(i for i in report.items if i.name == name)


def fails(report):
    out = {("submission", i.name) for i in report.items if i.verdict == FAIL}
    return out | {(f.name, i.name) for f in report.folders for i in f.items if i.verdict == FAIL}


def copy_folder(name, dest):
    shutil.copytree(RESULTS / name, dest)
    for extra in ("task.toml", "youbot_still.png"):
        (dest / extra).unlink(missing_ok=True)
    return dest


def reproducer_1(tmp_path):
    r = tmp_path / "r"
    (r / "code").mkdir(parents=True)
    shutil.copy(ROOT / "README.md", r / "README.txt")
    shutil.copy(ROOT / "code/run_best.py", r / "code")
    for name in ("best", "overshoot"):
        copy_folder(name, r / "results" / name)
    copy_folder("newTask", r / "results/new_task")
    return r


# --- 1. layouts ----------------------------------------------------------------------------------


def test_results_folder_new_task_and_result_singular_are_recognised(tmp_path):
    r = reproducer_1(tmp_path)
    rep = grade(r, physics=False)
    assert fails(rep) == set() and [f.kind for f in rep.folders] == ["best", "overshoot", "newTask"]
    assert "new_task taken for newTask" in top(rep, "results").reason
    (r / "results").rename(r / "result")
    rep = grade(r, physics=False)
    assert fails(rep) == set() and "result/ taken for results/" in top(rep, "results").reason


@pytest.mark.parametrize("name", ["new task", "newtask", "NewTask", "New_Task", "newTask_FFPI"])
def test_role_folder_spellings(tmp_path, name):
    r = reproducer_1(tmp_path)
    (r / "results/new_task").rename(r / "results" / name)
    (r / "results/best").rename(r / "results/Best")
    rep = grade(r, physics=False)
    assert fails(rep) == set() and {f.kind for f in rep.folders} == {"best", "overshoot", "newTask"}


def test_a_submission_one_folder_down_with_macos_litter(tmp_path):
    r = reproducer_1(tmp_path / "zipme")
    outer = tmp_path / "zipme"
    (outer / "__MACOSX").mkdir()
    (outer / ".DS_Store").write_bytes(b"\0\0\0\1Bud1")
    r.rename(outer / "final project")
    rep = grade(outer, physics=False)
    assert fails(rep) == set() and "the submission is the folder final project/" in top(rep, "results").reason


def test_split_variants_are_each_graded(tmp_path):
    r = reproducer_1(tmp_path)
    shutil.rmtree(r / "results/overshoot")
    for kp in ("kp=2.5", "kp=2.6"):
        copy_folder("overshoot", r / "results/overshoot" / kp)
    rep = grade(r, physics=False)
    names = [f.name for f in rep.folders]
    assert names == ["best", "overshoot/kp=2.5", "overshoot/kp=2.6", "newTask"] and fails(rep) == set()
    assert "2 variants" in top(rep, "results").reason


def test_unnamed_results_folders_get_their_roles_by_content(tmp_path):
    r = reproducer_1(tmp_path)
    for old, new in (("best", "run1"), ("overshoot", "run2"), ("new_task", "run3")):
        (r / "results" / old).rename(r / "results" / new)
    rep = grade(r, physics=False)
    res = top(rep, "results")
    assert res.verdict == WARN and res.figures["mapped"] == {"best": "run1", "overshoot": "run2", "newTask": "run3"}
    assert "run2 taken for overshoot by its content" in res.reason and fails(rep) == set()


def test_one_results_folder_split_in_variants_is_graded_each(tmp_path, capsys):
    for kp in ("kp=2.5", "kp=2.6"):
        copy_folder("overshoot", tmp_path / "overshoot" / kp)
    assert main(["grade", str(tmp_path / "overshoot"), "--no-physics", "--json"]) == 0
    d = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert [(f["name"], f["kind"]) for f in d["folders"]] == [("overshoot/kp=2.5", "overshoot"),
                                                              ("overshoot/kp=2.6", "overshoot")]
    assert "each graded: kp=2.5, kp=2.6" in d["notes"][0]


# --- 2. file roles by content --------------------------------------------------------------------


def test_a_table_named_error_log_is_the_xerr_file(tmp_path):
    t = copy_folder("best", tmp_path / "t1/best")
    (t / "Xerr.csv").rename(t / "error log.csv")
    rep = grade(t, physics=False)
    assert fails(rep) == set() and item(rep, "best", "files").figures["X_err data"] == "error log.csv"
    (t / "error log.csv").rename(t / "log_Xerr_Configuration.csv")
    assert item(grade(t, physics=False), "best", "X_err").verdict == PASS


def test_a_reference_trajectory_beside_the_csv_is_not_the_csv(tmp_path):
    t = copy_folder("best", tmp_path / "t2/best")
    (t / "youbot.csv").rename(t / "youbot_configs.csv")
    assert main(["reference", str(RESULTS / "best"), "--out", str(t / "trajectory.csv")]) == 0
    rep = grade(t, physics=False)
    assert item(rep, "best", "files").figures["CSV"] == "youbot_configs.csv" and fails(rep) == set()
    assert "trajectory.csv: a reference trajectory" in item(rep, "best", "files").reason


def test_readme_variants_numpy_printed_xerr_and_a_log_screenshot(tmp_path):
    t = copy_folder("best", tmp_path / "best")
    (t / "README.txt").rename(t / "readMeBEST.txt")
    E = read_table(t / "Xerr.csv").values
    with np.printoptions(threshold=10**9, linewidth=60):
        (t / "Xerr.csv").unlink()
        (t / "Xerr.txt").write_text(str(E))  # rows wrapped over several lines, as numpy prints them
    (t / "log.txt").unlink()
    shutil.copy(t / "Xerr.png", t / "log.png")
    rep = grade(t, physics=False)
    files = item(rep, "best", "files")
    assert files.verdict == WARN and "the log is a screenshot (log.png)" in files.reason
    assert files.figures["plot"] != "log.png" and files.figures["README"] == "readMeBEST.txt"
    assert item(rep, "best", "X_err").verdict == PASS and fails(rep) == set()


def test_tables_written_by_pandas_with_their_index(tmp_path):
    t = copy_folder("best", tmp_path / "best")
    E = read_table(t / "Xerr.csv").values
    np.savetxt(t / "Xerr.csv", np.column_stack([np.arange(len(E)), E]), delimiter=",", header=",0,1,2,3,4,5",
               comments="")
    rep = grade(t, physics=False)
    assert item(rep, "best", "X_err").verdict == PASS and "row index (dropped)" in item(rep, "best", "X_err").reason
    C = read_table(t / "youbot.csv").values
    np.savetxt(t / "youbot.csv", np.column_stack([np.arange(len(C)), C]), delimiter=",")
    rep = grade(t, physics=False)
    assert "a row index (pandas' to_csv?)" in item(rep, "best", "files").reason
    assert item(rep, "best", "files").verdict == FAIL


def test_an_unreadable_xerr_is_said_not_missing(tmp_path):
    t = copy_folder("best", tmp_path / "best")
    (t / "Xerr.csv").unlink()
    (t / "Xerror.txt").write_text("X_err log\nomega_x omega_y\n0.1 0.2 zz\n")
    rep = grade(t, physics=False)
    assert "found Xerror.txt: not a numeric table" in item(rep, "best", "X_err").reason


# --- 3-4. X_err and the initial error ------------------------------------------------------------


def test_a_5_mm_bump_inside_the_band_is_not_overshoot(tmp_path):
    t = copy_folder("best", tmp_path / "best")
    E = read_table(t / "Xerr.csv").values
    E[500:520, 4] += 0.005 * np.sin(np.linspace(0, np.pi, 20))  # 5 mm at 5 s, |X_err| stays ≤ 0.01
    np.savetxt(t / "Xerr.csv", E, delimiter=",")
    x = item(grade(t, physics=False), "best", "X_err")
    assert x.verdict == PASS and x.figures["overshoot"] < 0.02, x.reason


def test_a_zero_first_row_is_not_trusted(tmp_path):
    t = copy_folder("best", tmp_path / "t5/best")
    (t / "Xerr.csv").write_text("0,0,0,0,0,0\n" + (RESULTS / "best/Xerr.csv").read_text())
    rep = grade(t, physics=False)
    x = item(rep, "best", "X_err")
    assert x.verdict == PASS and x.figures["start_row"] == 1 and "row 0 unlike" in x.reason
    assert item(rep, "best", "initial error").verdict == PASS


def test_a_stray_first_row_is_not_trusted(tmp_path):
    t = copy_folder("best", tmp_path / "best")
    E = read_table(t / "Xerr.csv").values
    E[0] *= 26.0  # "2614 %"
    np.savetxt(t / "Xerr.csv", E, delimiter=",")
    assert item(grade(t, physics=False), "best", "X_err").verdict == PASS


def _thirty_degrees(tmp_path, csv_angle_deg):
    """best's CSV and X_err with T_se,initial placed so the X_err row 0 is exactly 30.0° and 0.3 m."""
    t = copy_folder("best", tmp_path / "best")
    C = read_table(t / "youbot.csv").values
    X0 = end_effector_pose(C[0])
    axis = np.array([0.0, 1.0, 0.0])

    def twist(deg):
        return np.concatenate([math.radians(deg) * axis, [0.3, 0.0, 0.0]])

    Tse = X0 @ se3_exp(twist(csv_angle_deg))
    E = read_table(t / "Xerr.csv").values
    E = E * (np.linalg.norm(twist(30.0)) / np.linalg.norm(E[0]))
    E[0] = twist(30.0)
    np.savetxt(t / "Xerr.csv", E, delimiter=",")
    return t, Tse


def test_a_csv_that_starts_one_step_late_is_judged_by_its_xerr(tmp_path):
    t, Tse = _thirty_degrees(tmp_path, 29.7)
    rep = grade(t, physics=False, tse_initial=Tse)
    ie = item(rep, "best", "initial error")
    assert ie.verdict == PASS and ie.figures["witness"] == "X_err's first row", ie.reason
    assert abs(ie.figures["decided_angle_deg"] - 30.0) < 1e-6 and abs(ie.figures["angle_deg"] - 29.7) < 1e-6


def test_a_reference_that_starts_at_the_robot_fails_initial_error(tmp_path):
    t = copy_folder("best", tmp_path / "best")
    E = read_table(t / "Xerr.csv").values
    np.savetxt(t / "Xerr.csv", E * 0.0, delimiter=",")
    ie = item(grade(t, physics=False), "best", "initial error")
    assert ie.verdict == FAIL and "reference starts where the robot is" in ie.reason


# --- 5. READMEs ----------------------------------------------------------------------------------


NEWTASK_POSES = "initial (-1.0, 0.8, 0.6) rad and goal (1.4, -0.6, 2.0)"


def _pdf(path, text):
    from matplotlib.figure import Figure

    fig = Figure()
    fig.text(0.05, 0.5, text, fontsize=8)
    fig.savefig(path)


def test_a_readme_pdf_is_read_with_pypdf(tmp_path):
    t = copy_folder("newTask", tmp_path / "newTask")
    (t / "README.txt").unlink()
    _pdf(t / "README_newTask.pdf", f"Feedforward plus PI, gains Kp = 2. Cube {NEWTASK_POSES}.")
    r = item(grade(t, physics=False), "newTask", "README")
    assert r.verdict == PASS and "README_newTask.pdf names the cube's initial" in r.reason


def test_without_pypdf_a_pdf_readme_asks_for_the_grade_extra(tmp_path, monkeypatch):
    import builtins

    t = copy_folder("newTask", tmp_path / "newTask")
    (t / "README.txt").unlink()
    _pdf(t / "README.pdf", f"PI control. Cube {NEWTASK_POSES}.")
    real = builtins.__import__

    def no_pypdf(name, *a, **k):
        if name == "pypdf":
            raise ImportError("no pypdf")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pypdf)
    r = item(grade(t, physics=False), "newTask", "README")
    assert r.verdict == WARN and "install the grade extra" in r.reason


def test_a_readme_that_is_not_words_is_read_by_hand(tmp_path):
    t = copy_folder("best", tmp_path / "best")
    (t / "README.txt").write_text(" ".join(["\u25a1\u25a0\u2592%$#"] * 200))
    r = item(grade(t, physics=False), "best", "README")
    assert r.verdict == WARN and "read it by hand" in r.reason


@pytest.mark.parametrize("text", [
    "youbot-capstone: feedforward + PI control; see results/*/README.txt",
    "Kp=1.5, Ki=0 (FF+P). X_err converges by t=2.3s; code in code/run_best.py",
    "Le contrôleur FF+PI converge ; voir Xerr.csv et youbot.mp4",
])
def test_a_short_readme_of_names_paths_and_gains_is_words(text):
    assert mostly_words(text)


@pytest.mark.parametrize("text", [
    "initial x = -1 m, y = 0.8 m, theta = 0.6 rad; goal x = 1.4, y = -0.6, theta = 2.0",
    "T_sc,initial at (-1, 0.8, 34.38°) and T_sc,goal at (1.4, -0.6, 114.6 deg)",
    "start: (-1.0, 0.8, 0.6), end: (1.4, -0.6, 2*pi/3 - 0.094)",
    "initial [[0.825, -0.565, 0, -1], [0.565, 0.825, 0, 0.8], [0, 0, 1, 0.025], [0, 0, 0, 1]] "
    "goal [[-0.416, -0.909, 0, 1.4], [0.909, -0.416, 0, -0.6], [0, 0, 1, 0.025], [0, 0, 0, 1]]",
])
def test_newtask_pose_forms(tmp_path, text):
    t = copy_folder("newTask", tmp_path / "newTask")
    (t / "README.txt").write_text(f"PI controller (feedforward + PI), Kp = 2, Ki = 0.1.\n{text}\n")
    r = item(grade(t, physics=False), "newTask", "README")
    assert r.verdict == PASS, r.reason


def test_numbers_read_pi_forms_and_not_the_pi_controller():
    vals = [round(v, 4) for v, *_ in numbers("PI controller; np.pi/2, pi/4, -1.5708, 90°, -45 deg, 3*pi/4, -PI/2")]
    assert vals == [1.5708, 0.7854, -1.5708, 1.5708, -0.7854, 2.3562, -1.5708]


def test_a_pose_triple_never_spans_two_poses():
    text = "initial (x, y, θ) = (1, 0, 0); goal (x, y, θ) = (0, -1.5, -pi/2)"
    assert find_pose(numbers(text), (0.0, -1.5, 0.0)) is not None  # the goal, read whole (θ modulo 90°)
    stitched = "initial (1, 0, 0) then goal (0, -1, -pi/2)"
    assert find_pose(numbers(stitched), (0.0, 0.0, -1.0)) is None  # (0, 0) of the start and x of the goal
    assert find_pose(numbers(stitched), (0.0, -1.5, 0.0)) is None


def test_a_top_readme_that_cannot_be_read_is_read_by_hand(tmp_path):
    r = reproducer_1(tmp_path)
    (r / "README.txt").unlink()
    (r / "README.pdf").write_bytes(b"%PDF-1.4\n" + bytes(range(256)) * 20)
    t = top(grade(r, physics=False), "README")
    assert t.verdict == WARN and "read it by hand" in t.reason


def test_the_repository_s_own_readme_md_is_a_readme(tmp_path):
    r = reproducer_1(tmp_path)
    (r / "README.txt").unlink()
    shutil.copy(ROOT / "README.md", r / "README.md")
    assert top(grade(r, physics=False), "README").verdict == PASS


# --- 6. truncated CSVs ---------------------------------------------------------------------------


def test_a_truncated_csv_fails_scene6_and_cube_poses_as_check_does(tmp_path, capsys):
    t = copy_folder("newTask", tmp_path / "t8/newTask")
    C = read_table(RESULTS / "newTask/youbot.csv").values
    r = np.flatnonzero(np.diff(C[:, 12]) < 0)[0] + 1
    (t / "youbot.csv").write_text(csv_text(np.vstack([C[: r - 300], np.zeros((1, 13))])))
    rep = grade(t, physics=False)
    s6 = item(rep, "newTask", "Scene 6 rules")
    assert s6.verdict == FAIL and "all zeros" in s6.reason and "jumps" in s6.reason
    assert item(rep, "newTask", "cube poses").verdict == FAIL
    shutil.copy(RESULTS / "newTask/task.toml", t / "task.toml")
    assert main(["check", str(t), "--scene6"]) == 1 and "WRONG" in capsys.readouterr().out


# --- 7. physics tiers ----------------------------------------------------------------------------


def _fake_replay(dx, dy, yaw_deg=0.0, **kw):
    gx, gy, gth = DEFAULT_GOAL
    # the goal's own axes are turned -90°: its x axis is -y_s
    final = [gx + dy, gy - dx, gth]
    r = SimpleNamespace(cube_goal=list(DEFAULT_GOAL), cube_final=final, yaw_error_rad=math.radians(yaw_deg),
                        position_error_m=math.hypot(dx, dy), max_slip_m=0.001, grasped=True, wall_time_s=1.0,
                        success=math.hypot(dx, dy) <= 0.02 and yaw_deg <= 10, lifted=True, held_at_end=False,
                        resting_on_floor=kw.get("resting", True), settled=True, obstacle_contacts=[])
    r.to_dict = lambda: {"success": r.success}
    return r


@pytest.mark.parametrize("dx, dy, yaw, verdict", [
    (0.022, 0.0, 0.0, PASS),  # 22 mm: the video shows the cube on the goal
    (0.0195, 0.0195, 0.0, PASS),  # 27.5 mm diagonally: its centre inside the outline
    (0.0275, 0.0, 0.0, WARN),  # 27.5 mm along an axis: on the outline's edge
    (0.0, 0.045, 5.0, WARN),
    (0.055, 0.0, 0.0, FAIL),  # beside the goal
    (0.0, 0.0, 25.0, FAIL),
])
def test_physics_tiers_from_the_cube_and_the_goal_outline(dx, dy, yaw, verdict):
    plan = PhysicsPlan(SimpleNamespace(cube_initial=[1, 0, 0], cube_goal=list(DEFAULT_GOAL)), None,
                       "the default cube poses")
    it = physics_item(plan, _fake_replay(dx, dy, yaw), None)
    assert it.verdict == verdict and "MuJoCo" in it.reason and it.figures["engine"] == "mujoco", it.reason


def test_a_cube_not_resting_fails_whatever_its_offset():
    plan = PhysicsPlan(SimpleNamespace(cube_initial=[1, 0, 0], cube_goal=list(DEFAULT_GOAL)), None, "x")
    it = physics_item(plan, _fake_replay(0.001, 0.0, resting=False), None)
    assert it.verdict == FAIL


def test_physics_in_parallel_names_the_engine(tmp_path):
    t = copy_folder("best", tmp_path / "best")
    rep = grade(t, jobs=2)  # one plain replay and four probes, in two processes
    ph = item(rep, "best", "physics")
    assert ph.verdict == PASS and "replayed in MuJoCo" in ph.reason and "4 probe replays" in ph.reason
    assert rep.to_dict()["engine"] == "mujoco"


# --- 8. --json on exit 2, bad options --------------------------------------------------------------


def test_json_on_exit_2_and_bad_engine(tmp_path, capsys):
    assert main(["grade", str(tmp_path), "--json"]) == 2
    cap = capsys.readouterr()
    assert json.loads(cap.out.strip().splitlines()[-1])["error"].endswith("not a results folder "
                                                                           "(no Scene 6 CSV of 13 numbers a line)")
    assert main(["grade", str(RESULTS / "best"), "--engine", "nonsense"]) == 2
    assert capsys.readouterr().err.startswith("error: --engine: must be one of")


# --- 9. a folder of many submissions -------------------------------------------------------------


def test_a_class_folder_is_graded_one_line_each(tmp_path, capsys):
    cls = tmp_path / "class"
    reproducer_1(cls / "alice")
    with zipfile.ZipFile(cls / "bob.zip", "w") as zf:
        for p in sorted((cls / "alice").rglob("*")):
            zf.write(p, "bob/" + p.relative_to(cls / "alice").as_posix())
    (cls / "carol").mkdir()
    (cls / "carol/notes.txt").write_text("nothing here")
    html = tmp_path / "index.html"
    assert main(["grade", str(cls), "--no-physics", "--json", "--html", str(html)]) == 1  # carol is not graded
    out = capsys.readouterr().out.splitlines()
    assert out[1].startswith("  PASS  alice: ") and out[2].startswith("  PASS  bob.zip: ")
    assert out[3].startswith("  ----  carol: not graded")
    d = json.loads(out[-1])
    assert [Path(s["path"]).name for s in d["submissions"]] == ["alice", "bob.zip"]
    assert d["table"]["best: X_err"]["PASS"] == 2
    assert "alice" in html.read_text() and (tmp_path / "index-001.html").exists()


# --- issue 24's grade-side causes ------------------------------------------------------------------


def test_long_names_and_link_loops_are_one_line(tmp_path, capsys):
    assert main(["grade", str(tmp_path / ("x" * 300))]) == 2
    assert main(["grade", "/" + "/".join(["y" * 200] * 25)]) == 2
    loop = tmp_path / "loop"
    loop.symlink_to(loop)
    assert main(["grade", str(loop)]) == 2
    r = reproducer_1(tmp_path)
    (r / "results/best/cycle").symlink_to(r / "results")
    (r / "results/inner").symlink_to(r / "results/inner")
    assert main(["grade", str(r), "--no-physics"]) == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err and all(line.startswith("error: ") for line in err.splitlines())


def test_an_unreadable_folder_and_zip_are_one_line(tmp_path, monkeypatch, capsys):
    r = reproducer_1(tmp_path)
    real = os.scandir

    def deny(path="."):
        if str(path).endswith("best"):
            raise PermissionError(13, "Permission denied", str(path))
        return real(path)

    monkeypatch.setattr(os, "scandir", deny)
    rep = grade(r, physics=False)
    assert "cannot list best: Permission denied" in item(rep, "best", "files").reason
    monkeypatch.setattr(os, "scandir", real)
    z = tmp_path / "s.zip"
    z.write_bytes(b"PK")
    real_open = type(z).open

    def no_open(self, *a, **k):
        if self == z:
            raise PermissionError(13, "Permission denied")
        return real_open(self, *a, **k)

    monkeypatch.setattr(type(z), "open", no_open)
    assert main(["grade", str(z)]) == 2
    assert capsys.readouterr().err.strip() == f"error: {z}: cannot read: Permission denied"


@pytest.mark.parametrize("rows", [
    "1e308,1e308,1e308,1e308,1e308,1e308\n" + "0.1,0,0,0,0,0\n" * 50,
    "1e200,0,0,0,0,0\n" * 50,
    "".join(f"{t!r},0.1,0,0,0,0,0\n" for t in [-(10.0 ** k) for k in range(308, 0, -12)] + [10.0 ** k for k in
                                                                                            range(0, 309, 12)]),
    "".join(f"{i * 5e-324!r},0.1,0,0,0,0,0\n" for i in range(50)),
])
def test_xerr_numbers_at_the_edge_are_unreadable_without_warnings(tmp_path, rows, capsys):
    t = copy_folder("best", tmp_path / "best")
    (t / "Xerr.csv").write_text(rows)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["grade", str(t), "--no-physics", "--json"]) == 1
    out = capsys.readouterr().out.splitlines()
    x = next(i for f in json.loads(out[-1])["folders"] for i in f["items"] if i["name"] == "X_err")
    assert x["verdict"] == FAIL


@pytest.mark.parametrize("names", [["."], ["./"], [""], ["results/./best/x"]])
def test_zip_members_dot_and_empty(tmp_path, names):
    z = tmp_path / "m.zip"
    with zipfile.ZipFile(z, "w") as zf:
        for n in names:
            zf.writestr(zipfile.ZipInfo(n), "x")
    with unpacked(z) as root:
        assert all(p.name == "x" for p in root.rglob("*") if p.is_file())


def test_an_end_record_that_understates_the_count_is_refused_before_parsing(tmp_path):
    z = tmp_path / "lie.zip"
    with zipfile.ZipFile(z, "w") as zf:
        for i in range(300):
            zf.writestr(f"f{i}", "")
    b = bytearray(z.read_bytes())
    at = b.rfind(b"PK\x05\x06")
    b[at + 8: at + 12] = struct.pack("<HH", 7, 7)
    z.write_bytes(bytes(b))
    with pytest.raises(ArchiveError, match="declares 7 members but the central directory holds 300"):
        with unpacked(z):
            pass


def test_readme_work_is_bounded(tmp_path):
    many = " ".join(["1.5"] * 200_000)
    assert len(numbers(many)) <= MAX_NUMBERS
    assert find_pose(numbers("goal (0, 1e400, -1) or (1e300 pi, -1, 0) and (0, -1, 0)"), (0, -1, 0))["values"] == [
        0.0, -1.0, 0.0]  # numbers beyond any pose are dropped, never stitched over
    t = copy_folder("best", tmp_path / "best")
    (t / "README.pdf").write_bytes(b"%PDF-1.4\n" + b"(" * 300_000 + b"\nstream\n" + b"[" * 300_000)
    (t / "README.txt").unlink()
    r = item(grade(t, physics=False), "best", "README")
    assert r.verdict == WARN and "read it by hand" in r.reason


# --- the synthetic corpus --------------------------------------------------------------------------


def _xerr_whitespace(folder, name="Xerr.txt"):
    E = read_table(folder / "Xerr.csv").values
    (folder / "Xerr.csv").unlink()
    np.savetxt(folder / name, E, fmt="%.7e")  # MATLAB's save -ascii look


def _with_time_and_header(folder):
    E = read_table(folder / "Xerr.csv").values
    t = np.arange(len(E)) * 0.01
    np.savetxt(folder / "Xerr.csv", np.column_stack([t, E]), delimiter=",", header="t,wx,wy,wz,vx,vy,vz",
               comments="")


def _transposed(folder):
    E = read_table(folder / "Xerr.csv").values
    np.savetxt(folder / "Xerr.csv", E.T, delimiter=",")  # dlmwrite of a 6 × N matrix


def _csv_header(folder):
    text = (folder / "youbot.csv").read_text()
    (folder / "youbot.csv").write_text("phi,x,y,J1,J2,J3,J4,J5,W1,W2,W3,W4,gripper\n" + text)


def _best_is_overshoot(sub):
    shutil.rmtree(sub / "results/best")
    copy_folder("overshoot", sub / "results/best")


def _wrong_goal_readme(sub):
    r = sub / "results/newTask/README.txt"
    r.write_text(r.read_text().replace("(1.400, -0.600, 2.000)", "(1.400, -1.600, 2.000)"))


def _truncated(sub):
    f = sub / "results/newTask/youbot.csv"
    C = read_table(f).values
    r = np.flatnonzero(np.diff(C[:, 12]) < 0)[0] + 1
    f.write_text(csv_text(np.vstack([C[: r - 300], np.zeros((1, 13))])))


def _no_video(sub):
    (sub / "results/overshoot/youbot.mp4").unlink()


def _avi_mkv(sub):
    (sub / "results/best/youbot.mp4").rename(sub / "results/best/run.mkv")


def _controller_names(sub):
    for a, b in (("best", "best_FF+PI"), ("overshoot", "overshoot_PI_only"), ("newTask", "NewTask")):
        (sub / "results" / a).rename(sub / "results" / b)


def _macos_wrapper(sub):
    (sub / "__MACOSX").mkdir()
    (sub / ".DS_Store").write_bytes(b"\0")
    (sub / "results/.DS_Store").write_bytes(b"\0")


def _readme_md_and_spaces(sub):
    (sub / "README.txt").rename(sub / "README.md")
    (sub / "results/newTask").rename(sub / "results/new task")
    (sub / "results/best/README.txt").rename(sub / "results/best/readMe.txt")


def _docx_readme(sub):
    text = (sub / "results/newTask/README.txt").read_text()
    (sub / "results/newTask/README.txt").unlink()
    body = "".join(f"<w:p><w:r><w:t>{line}</w:t></w:r></w:p>" for line in text.splitlines())
    with zipfile.ZipFile(sub / "results/newTask/README.docx", "w") as zf:
        zf.writestr("word/document.xml", f"<w:document><w:body>{body}</w:body></w:document>")


def _initial_error_too_small(sub):
    f = sub / "results/best/Xerr.csv"
    E = read_table(f).values
    np.savetxt(f, E * 0.2, delimiter=",")  # 9° and 0.09 m at the start


def _xerr_row_zero(sub):
    f = sub / "results/overshoot/Xerr.csv"
    f.write_text("0,0,0,0,0,0\n" + f.read_text())
    f.rename(f.with_name("error log.csv"))


def _python_npy(sub):
    f = sub / "results/best"
    np.save(f / "Xerr.npy", read_table(f / "Xerr.csv").values)
    (f / "Xerr.csv").unlink()
    (f / "Xerr.pdf").unlink()


def _matlab_avi(sub):
    for p in (sub / "code").iterdir():
        p.unlink()
    (sub / "code/runscript.m").write_text("% runscript: calls the capstone\nX = TrajectoryGenerator(Tse, Tsc);\n")
    (sub / "code/NextState.m").write_text("function q = NextState(q, u, dt, wmax)\nend\n")
    (sub / "results/overshoot/youbot.mp4").rename(sub / "results/overshoot/overshoot.avi")


def _pdf_readmes(sub):
    (sub / "README.txt").unlink()
    _pdf(sub / "README.pdf", "Capstone project: feedforward plus PI control of the youBot; results in results/.")
    (sub / "results/best/README.txt").unlink()
    _pdf(sub / "results/best/README_best.pdf", "Best: feedforward + PI controller, gains Kp = 1.5 and Ki = 0.")


def _variants(sub):
    shutil.rmtree(sub / "results/overshoot")
    for kp in ("kp=2.5", "kp=2.6"):
        copy_folder("overshoot", sub / "results/overshoot" / kp)


def _singular_semicolons(sub):
    (sub / "results").rename(sub / "result")
    f = sub / "result/newTask/youbot.csv"
    f.write_bytes(f.read_bytes().replace(b",", b";").replace(b"\n", b"\r\n"))


def _log_screenshot(sub):
    (sub / "results/newTask/log.txt").unlink()
    shutil.copy(sub / "results/newTask/Xerr.png", sub / "results/newTask/console log.png")


def _no_readme_in_best(sub):
    (sub / "results/best/README.txt").unlink()


def _reference_beside(sub):
    assert main(["reference", str(RESULTS / "best"), "--out", str(sub / "results/best/a_trajectory.csv")]) == 0


ALL_PASS = {"files": PASS, "Scene 6 rules": PASS, "cube poses": PASS, "initial error": PASS, "physics": SKIP,
            "X_err": PASS, "README": PASS}

#: name -> (how the submission differs from the page's layout, {(folder kind, item): the human verdict})
#: (items not listed: PASS; physics: SKIP, not replayed here; top: README, code, results)
CORPUS = {
    "page layout, MATLAB-style X_err text": ([lambda s: _xerr_whitespace(s / "results/best")], {}),
    "X_err with time column and header": ([lambda s: _with_time_and_header(s / "results/overshoot")], {}),
    "X_err one row per component": ([lambda s: _transposed(s / "results/newTask")], {}),
    "CSV with a header line": ([lambda s: _csv_header(s / "results/best")], {("best", "files"): WARN}),
    "best is an overshooting run": ([_best_is_overshoot], {("best", "X_err"): FAIL}),
    "newTask README names a wrong goal": ([_wrong_goal_readme], {("newTask", "README"): FAIL}),
    "newTask CSV cut short": ([_truncated], {("newTask", "Scene 6 rules"): FAIL, ("newTask", "cube poses"): FAIL,
                                            ("newTask", "X_err"): WARN}),
    "overshoot video missing": ([_no_video], {("overshoot", "files"): FAIL}),
    "best video as mkv": ([_avi_mkv], {}),
    "folders named for their controller": ([_controller_names], {}),
    "macOS litter": ([_macos_wrapper], {}),
    "README.md, spaces, readMe.txt": ([_readme_md_and_spaces], {}),
    "newTask README.docx": ([_docx_readme], {("newTask", "files"): WARN}),
    "best initial error too small": ([_initial_error_too_small], {("best", "initial error"): FAIL}),
    "overshoot X_err row 0 zeros, named error log": ([_xerr_row_zero], {}),
    "Python: X_err .npy, plot png only": ([_python_npy], {}),
    "MATLAB code, avi video": ([_matlab_avi], {}),
    "README.pdf at the top and in best": ([_pdf_readmes], {}),
    "overshoot split in two variants": ([_variants], {}),
    "result/ singular, CSV with semicolons and CRLF": ([_singular_semicolons], {}),
    "newTask log as a console screenshot": ([_log_screenshot], {("newTask", "files"): WARN}),
    "best without its README": ([_no_readme_in_best], {("best", "files"): FAIL, ("best", "README"): FAIL}),
    "a reference trajectory beside best's CSV": ([_reference_beside], {}),
}


def _submission(dest):
    dest.mkdir(parents=True)
    (dest / "README.txt").write_text("Capstone: feedforward + PI task-space control of the youBot. See results.\n")
    (dest / "code").mkdir()
    for f in ("run_best.py", "run_overshoot.py", "run_newTask.py"):
        shutil.copy(ROOT / "code" / f, dest / "code" / f)
    for name in ("best", "overshoot", "newTask"):
        copy_folder(name, dest / "results" / name)
    return dest


@pytest.fixture(scope="module")
def corpus_reports(tmp_path_factory):
    base = tmp_path_factory.mktemp("corpus")
    out = {}
    for n, (name, (changes, _)) in enumerate(CORPUS.items()):
        sub = _submission(base / f"s{n:02d}")
        for change in changes:
            change(sub)
        if n % 3 == 2:  # every third one as a zip wrapped in a folder, as students send them
            z = base / f"s{n:02d}.zip"
            with zipfile.ZipFile(z, "w", zipfile.ZIP_DEFLATED) as zf:
                for p in sorted(sub.rglob("*")):
                    zf.write(p, "my submission/" + p.relative_to(sub).as_posix())
            out[name] = grade(z, physics=False)
        else:
            out[name] = grade(sub, physics=False)
    return out


def corpus_agreement(reports):
    """(agreeing item verdicts, all item verdicts, the disagreements)."""
    agree, total, wrong = 0, 0, []
    for name, (_, expected) in CORPUS.items():
        rep = reports[name]
        assert {f.kind for f in rep.folders} == {"best", "overshoot", "newTask"}, (name, rep.notes)
        for i in rep.items:
            total += 1
            agree += i.verdict == PASS
            if i.verdict != PASS:
                wrong.append((name, "submission", i.name, i.verdict, i.reason))
        for f in rep.folders:
            for i in f.items:
                want = expected.get((f.kind, i.name), ALL_PASS[i.name])
                total += 1
                agree += i.verdict == want
                if i.verdict != want:
                    wrong.append((name, f.kind, i.name, i.verdict, want, i.reason))
    return agree, total, wrong


def test_the_synthetic_corpus_agrees_with_a_human_grader(corpus_reports):
    agree, total, wrong = corpus_agreement(corpus_reports)
    print(f"corpus: {agree}/{total} item verdicts agree with the human grader's")
    assert wrong == [], wrong



def test_replays_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    t = copy_folder("best", tmp_path / "best")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0") as c, \
            distributed.Client(c) as client:
        rep = grade(t, margins=False, client=client)
    ph = item(rep, "best", "physics")
    assert ph.verdict == PASS and ph.figures["replay_success"] is True, ph.reason
