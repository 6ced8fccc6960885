"""The edges of the one-line contract: one regression test per cause found by the hostile-user run.

Bad input prints exactly one line ``error: ...`` on stderr and exits 2 (a planner that tried and
failed: 1), before any work, writing nothing; nothing blocks; nothing is left behind.
"""

import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest

from conftest import RESULTS
from youbot_capstone import outputs
from youbot_capstone.check import check_csv
from youbot_capstone.cli import main
from youbot_capstone.csv_io import MAX_CSV_LINES, CSVError, read_csv
from youbot_capstone.errors import PlanningError, UserError, folder_problem, safe_text
from youbot_capstone.feasibility import MAX_CONTROL_STEPS, MAX_REPLAY_STEPS
from youbot_capstone.settling import error_response, settle_time
from youbot_capstone.task import (  # the public names of task.py survive its split
    TASK_KEYS,
    Task,
    TaskError,
    default_task,
    dumps_toml,
    load_task,
    parse_task,
    task_path,
)

GOOD_ROW = "0.5,-0.2,0.1,0,-0.3,-0.6,-1.3,0.2,0,0,0,0,0"


def one_line_error(capsys, contains=""):
    """The captured stderr is exactly one line starting with 'error: ' (and holding ``contains``)."""
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.endswith("\n") and err.startswith("error: "), repr(err)
    assert contains in err, err
    assert "Traceback" not in err
    return err


def task_folder(tmp_path, text="", name="t"):
    folder = tmp_path / name
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "task.toml").write_text(text, encoding="utf-8")
    return folder


def csv_file(tmp_path, text, name="c.csv"):
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return path


def test_task_module_split_keeps_its_public_names():
    assert isinstance(default_task(), Task) and "controller" in TASK_KEYS
    assert parse_task({}).k == 1 and "[controller]" in dumps_toml({"controller": {"Kp": 1.0}})
    assert callable(load_task) and callable(task_path) and issubclass(TaskError, UserError)
    assert issubclass(CSVError, UserError) and issubclass(PlanningError, UserError)


# --- tracebacks that were exit 1 -----------------------------------------------------------------


@pytest.mark.parametrize("text, field", [
    ("[controller]\nKp = 1" + "0" * 400 + "\n", "controller.Kp"),
    ("[cube]\ninitial = [1" + "0" * 400 + ", 0, 0]\n", "cube.initial[0]"),
    ("[trajectory]\nsettle = -1" + "0" * 400 + "\n", "trajectory.settle"),
    ("[trajectory]\nk = 1" + "0" * 400 + "\n", "trajectory.k"),
    ("[trajectory]\nTse_initial = [[1,0,0,0],[0,1,0,0],[0,0,1,1" + "0" * 400 + "],[0,0,0,1]]\n",
     "trajectory.Tse_initial"),
])
def test_overflow_error_of_a_huge_toml_integer_is_one_line(tmp_path, capsys, text, field):
    assert main(["run", str(task_folder(tmp_path, text))]) == 2
    one_line_error(capsys, field)


@pytest.mark.parametrize("text", [
    "[controller]\nKp = " + "[" * 500 + "]" * 500 + "\n",
    "x = " + "{a = " * 1000 + "1" + "}" * 1000 + "\n",
])
def test_recursion_error_of_deeply_nested_toml_is_one_line(tmp_path, capsys, text):
    assert main(["check", str(task_folder(tmp_path, text))]) == 2
    one_line_error(capsys, "error: task: ")


@pytest.mark.parametrize("where", ["task", "csv", "out", "video"])
def test_path_names_too_long_are_one_line(tmp_path, capsys, where):
    long_name = "a" * 300
    long_path = str(tmp_path / "/".join(["b" * 200] * 25))  # over 4,096 bytes
    folder = task_folder(tmp_path, "")
    if where == "task":
        for path in (str(tmp_path / long_name), long_path):
            assert main(["run", path]) == 2
            one_line_error(capsys, "too long")
    elif where == "csv":
        for path in (str(tmp_path / long_name), long_path):
            assert main(["check", str(folder), "--csv", path]) == 2
            one_line_error(capsys, "too long")
    elif where == "out":
        for path in (str(tmp_path / long_name), long_path):
            assert main(["run", str(folder), "--out", path]) == 2
            one_line_error(capsys, "--out: ")
    else:
        csv_file(folder, "\n".join([GOOD_ROW] * 3), "youbot.csv")
        assert main(["replay", str(folder), "--video", str(tmp_path / (long_name + ".mp4"))]) == 2
        one_line_error(capsys, "--video: ")


def test_mathtext_dollars_in_the_folder_name_are_drawn_literally(default_result):
    import io

    verdict = check_csv(default_result.task, default_result.configs)
    for folder in ("$\\foo$", "$^$", "a$b$c\n"):
        fig = outputs.error_plot(default_result, f"{folder}: feedforward + P")
        fig.savefig(io.BytesIO(), format="png", dpi=20)  # mathtext would raise here
        assert safe_text(folder, plot=True).count("\\$") == folder.count("$")
        readme = outputs.readme_text(default_result, verdict, safe_text(folder))
        assert readme.splitlines()[0].startswith(safe_text(folder)) and "\n" not in safe_text(folder)


def test_output_folder_with_an_invalid_utf8_byte(tmp_path, capsys):
    folder = task_folder(tmp_path, "")
    out = os.fsdecode(os.fsencode(str(tmp_path)) + b"/o\xff$^$")
    # a real process: its stdout is strict UTF-8, so printing the raw name would fail too
    proc = subprocess.run([sys.executable, "-m", "youbot_capstone.cli", "run", str(folder), "--out", out],
                          capture_output=True, timeout=300)
    assert proc.returncode == 0 and proc.stderr == b"", proc.stderr
    assert b"o\\xff$^$" in proc.stdout
    written = os.listdir(os.fsencode(str(tmp_path)) + b"/o\xff$^$")
    assert b"Xerr.pdf" in written and b"README.txt" in written


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/null"])
def test_check_of_a_special_file_refuses_without_reading_it(tmp_path, capsys, special):
    folder = task_folder(tmp_path, "")
    assert main(["check", str(folder), "--csv", special]) == 2
    one_line_error(capsys, "not a regular file")
    assert main(["check", special]) == 2
    one_line_error(capsys, "not a regular file")


def test_replay_video_into_an_immutable_folder_fails_before_any_work(tmp_path, capsys, monkeypatch):
    folder = task_folder(tmp_path, "")
    csv_file(folder, "\n".join([GOOD_ROW] * 3), "youbot.csv")
    locked = tmp_path / "locked"
    locked.mkdir()
    from youbot_capstone import errors
    from youbot_capstone.physics import cli as physics_cli

    def no_work(*args, **kwargs):
        raise AssertionError("replayed although the video cannot be written")

    monkeypatch.setattr(physics_cli, "render_video", no_work)
    monkeypatch.setattr(physics_cli, "replay", no_work)
    monkeypatch.setattr(errors, "inode_flags", lambda path, **_: errors.FS_IMMUTABLE_FL if path == locked else 0)
    assert main(["replay", str(folder), "--video", str(locked / "v.mp4")]) == 2
    one_line_error(capsys, "immutable")
    monkeypatch.undo()
    if os.geteuid() == 0 and subprocess.run(["chattr", "+i", str(locked)], capture_output=True).returncode == 0:
        try:  # the real thing, where the file system allows it
            assert folder_problem(locked, create=False) is not None
            assert main(["replay", str(folder), "--video", str(locked / "v.mp4")]) == 2
            one_line_error(capsys, "--video: ")
        finally:
            subprocess.run(["chattr", "-i", str(locked)])


@pytest.mark.parametrize("text", [
    "[trajectory]\nk = 100\nsettle = 600\n",
    "[cube]\ninitial = [15.0, 15.0, 0.0]\n[trajectory]\nk = 100\nmax_linear_speed = 0.05\nmax_angular_speed = 0.1\n",
])
def test_work_a_task_implies_is_bounded_up_front(tmp_path, capsys, monkeypatch, text):
    from youbot_capstone import simulation

    def no_rows(*args, **kwargs):
        raise AssertionError("the reference was allocated before the bound was checked")

    monkeypatch.setattr(simulation, "trajectory_rows", no_rows)
    folder = task_folder(tmp_path, text)
    assert main(["run", str(folder)]) == 2
    one_line_error(capsys, f"more than {MAX_CONTROL_STEPS:,}")
    assert sorted(os.listdir(folder)) == ["task.toml"]


# --- more than one line --------------------------------------------------------------------------


@pytest.mark.parametrize("text", ['"a\\nb" = 1\n', '["a\\nb"]\nc = 1\n', '[controller]\n"K\\np" = 1\n',
                                  '[cube]\ninitial = "x\\ny"\n'])
def test_newline_in_a_toml_key_or_value_stays_on_one_line(tmp_path, capsys, text):
    assert main(["run", str(task_folder(tmp_path, text))]) == 2
    one_line_error(capsys)


def test_newline_in_a_path_stays_on_one_line(tmp_path, capsys):
    assert main(["run", str(tmp_path / "no\nsuch")]) == 2
    one_line_error(capsys, "no\\nsuch")


def test_huge_rotation_entry_gives_no_numpy_warnings(tmp_path, capsys):
    text = "[trajectory]\nTse_initial = [[1e308,0,0,0],[0,1,0,0],[0,0,1,0.5],[0,0,0,1]]\n"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning would fail the test
        assert main(["run", str(task_folder(tmp_path, text))]) == 2
    one_line_error(capsys, "trajectory.Tse_initial[0][0]")


@pytest.mark.parametrize("argv, contains", [
    (["sweep", "abc"], "invalid int value"),
    (["replay", "x", "--timestep", "abc"], "invalid float value"),
    (["frobnicate"], "invalid choice"),
    (["run"], "required"),
    (["run", "x", "--bogus"], "unrecognized arguments"),
])
def test_argparse_errors_are_one_line_without_usage(capsys, argv, contains):
    assert main(argv) == 2
    err = one_line_error(capsys, contains)
    assert "usage" not in err


def test_no_arguments_prints_help_on_stdout_and_exits_2(capsys):
    assert main([]) == 2
    captured = capsys.readouterr()
    assert captured.out.startswith("usage: youbot-capstone") and captured.err == ""


# --- hangs ---------------------------------------------------------------------------------------


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_fifo_as_task_or_csv_is_refused_without_blocking(tmp_path):
    folder = tmp_path / "t"
    folder.mkdir()
    os.mkfifo(folder / "task.toml")
    other = task_folder(tmp_path, "", "u")
    os.mkfifo(other / "pipe.csv")
    for argv in (["run", str(folder)], ["check", str(other), "--csv", str(other / "pipe.csv")]):
        proc = subprocess.run([sys.executable, "-m", "youbot_capstone.cli", *argv], capture_output=True, text=True,
                              timeout=120)
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "FIFO" in proc.stderr, proc.stderr


def test_replay_work_is_bounded_with_a_stated_limit(tmp_path, capsys):
    folder = task_folder(tmp_path, "")
    row = "0,0,0,0,0,-0.5,-1,-1,0,0,0,0,0\n"
    csv_file(folder, row * 1_000_000, "youbot.csv")  # a million lines: refused while reading
    assert main(["replay", str(folder)]) == 2
    one_line_error(capsys, f"more than {MAX_CSV_LINES:,} lines")
    assert main(["check", str(folder)]) == 2
    one_line_error(capsys, f"more than {MAX_CSV_LINES:,} lines")
    csv_file(folder, row * 20_001, "youbot.csv")  # readable, but 100 physics steps a line is too much
    assert main(["replay", str(folder), "--timestep", "0.0001"]) == 2
    one_line_error(capsys, f"more than {MAX_REPLAY_STEPS:,}")


# --- accepted although malformed ------------------------------------------------------------------


@pytest.mark.parametrize("value", ["0.5_0000000", "-０.２", "٠", "1e5_0", "0x10", "1,5".replace(",", "٫"),
                                   "infinity", "\u00a00.5"])
def test_csv_numbers_are_ascii_decimal_or_scientific_only(tmp_path, capsys, value):
    folder = task_folder(tmp_path, "")
    bad = GOOD_ROW.split(",")
    bad[1] = value
    csv_file(folder, "\n".join([GOOD_ROW, ",".join(bad), GOOD_ROW]) + "\n", "youbot.csv")
    assert main(["check", str(folder)]) == 2
    one_line_error(capsys, "line 2 column 2")


@pytest.mark.parametrize("text", [
    GOOD_ROW.replace(",", ", ") + "\n" + GOOD_ROW + "\n",  # spaces after the commas, or none
    GOOD_ROW + ",\n" + GOOD_ROW + ",\n",  # a trailing comma
    GOOD_ROW + "\r\n" + GOOD_ROW + "\r\n",  # CRLF
    " " + GOOD_ROW.replace(",", " , ") + " \n\n" + GOOD_ROW,  # blanks, a blank line, no final newline
    "+0.5,-2e-1,1E-1,.0,-.3,-0.6,-1.3,0.2,0.,0,0,0,0\n" + GOOD_ROW,  # signs, exponents, bare points
])
def test_csv_accepts_what_students_write(tmp_path, text):
    configs = read_csv(csv_file(tmp_path, text))
    np.testing.assert_allclose(configs[-1], [float(v) for v in GOOD_ROW.split(",")], atol=0)


def test_csv_reports_a_header_line_and_twelve_columns_as_such(tmp_path):
    header = "phi,x,y,J1,J2,J3,J4,J5,W1,W2,W3,W4,gripper\n"
    with pytest.raises(CSVError, match="line 1: looks like a header"):
        read_csv(csv_file(tmp_path, header + (GOOD_ROW + "\n") * 3))
    twelve = ",".join(GOOD_ROW.split(",")[:12]) + "\n"
    with pytest.raises(CSVError, match="got 12 \\(12: the gripper state, column 13, is missing\\)"):
        read_csv(csv_file(tmp_path, twelve * 3))
    with pytest.raises(CSVError, match="separated by commas"):
        read_csv(csv_file(tmp_path, (GOOD_ROW.replace(",", ";") + "\n") * 3))


def test_csv_errors_of_reading_are_csv_errors(tmp_path):
    with pytest.raises(CSVError, match="not UTF-8"):
        read_csv(csv_file(tmp_path, b"\xff\xfe" + GOOD_ROW.encode()))
    with pytest.raises(CSVError, match="a folder"):
        read_csv(tmp_path)


# --- files written that should not be ------------------------------------------------------------


def test_violent_replay_leaves_no_mujoco_log_in_the_working_directory(tmp_path, capsys, monkeypatch):
    pytest.importorskip("mujoco")
    folder = task_folder(tmp_path, "")
    rows = [GOOD_ROW.split(",") for _ in range(40)]
    for i, row in enumerate(rows):
        row[3] = str(999.0 if i % 2 else -999.0)  # J1 alternating ±999 rad
    csv_file(folder, "\n".join(",".join(r) for r in rows) + "\n", "youbot.csv")
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    assert main(["replay", str(folder)]) in (0, 1)
    capsys.readouterr()
    assert not (work / "MUJOCO_LOG.TXT").exists()
    assert os.listdir(work) == []


def test_append_only_output_folder_is_refused_before_anything_is_written(tmp_path, capsys, monkeypatch):
    folder = task_folder(tmp_path, "")
    (folder / "youbot.csv").write_text("previous\n")
    from youbot_capstone import errors

    monkeypatch.setattr(errors, "inode_flags", lambda path, **_: errors.FS_APPEND_FL if path == folder else 0)
    assert main(["run", str(folder)]) == 2
    one_line_error(capsys, "append-only")
    assert sorted(os.listdir(folder)) == ["task.toml", "youbot.csv"]
    monkeypatch.undo()
    if os.geteuid() == 0 and subprocess.run(["chattr", "+a", str(folder)], capture_output=True).returncode == 0:
        try:  # the real thing, where the file system allows it
            assert main(["run", str(folder)]) == 2
            one_line_error(capsys, "append-only")
            assert sorted(os.listdir(folder)) == ["task.toml", "youbot.csv"]
        finally:
            subprocess.run(["chattr", "-a", str(folder)])


def test_write_files_removes_every_temporary_it_can_even_when_one_removal_fails(tmp_path, monkeypatch):
    real_unlink = os.unlink
    refused = []

    def unlink(path, *args, **kwargs):
        if os.path.basename(str(path)).startswith(".a."):
            refused.append(path)
            raise PermissionError(1, "Operation not permitted", str(path))
        return real_unlink(path, *args, **kwargs)

    def replace(src, dst):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(outputs.os, "unlink", unlink)
    monkeypatch.setattr(outputs.os, "replace", replace)
    with pytest.raises(OSError, match="Input/output"):  # the original error, not the cleanup's
        outputs.write_files(tmp_path, {"a": b"1", "b": b"2", "c": b"3"})
    left = sorted(os.listdir(tmp_path))
    assert refused and all(name.startswith(".a.") for name in left), left


# --- also seen -----------------------------------------------------------------------------------


def test_settle_estimate_is_exact_for_fast_modes_without_overflow():
    I = np.eye(6)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        response = error_response(5000.0, 0.0, 0.01, k=100)  # one line at 100 control steps
        time, capped = settle_time(5000.0 * I, 0.0 * I, 0.9, k=100)
    np.testing.assert_allclose(response, np.exp(-5000.0 * 1e-4 * np.arange(101)), rtol=1e-12, atol=1e-300)
    assert not capped and time == pytest.approx(2 * math.log(900) / 5000, abs=2e-4)
    # a slow PI mode sampled at k = 7 is the same curve as at k = 1
    t = np.arange(1001) * 0.01
    np.testing.assert_allclose(error_response(2.0, 1.0, 10.0, k=7)[::7], np.abs((1 - t) * np.exp(-t)), atol=1e-12)


def test_fast_gains_at_k_100_settle_and_say_so(tmp_path, capsys):
    from youbot_capstone.planning import plan_task

    task = load_task(task_folder(tmp_path, "[trajectory]\nk = 100\n[controller]\nKp = 5000\n"))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        plan = plan_task(task)
    assert not plan.settle_capped and plan.settle < 0.01


def test_empty_out_csv_and_task_are_refused(tmp_path, capsys):
    folder = task_folder(tmp_path, "")
    assert main(["run", str(folder), "--out", ""]) == 2
    one_line_error(capsys, "--out: the folder name is empty")
    assert main(["check", str(folder), "--csv", ""]) == 2
    one_line_error(capsys, "--csv: the file name is empty")
    assert main(["run", ""]) == 2
    one_line_error(capsys, "task: ")
    assert main(["sweep", "1", "--out", ""]) == 2
    one_line_error(capsys, "--out: ")
    assert sorted(os.listdir(folder)) == ["task.toml"]


def test_planning_error_carries_its_exit_status(tmp_path, capsys, monkeypatch):
    from youbot_capstone import simulation

    def no_path(task):
        raise PlanningError("obstacles", "no collision-free path\nfound", kind="no path", exit_status=1)

    monkeypatch.setattr(simulation, "simulate", no_path)
    assert main(["run", str(task_folder(tmp_path, ""))]) == 1
    one_line_error(capsys, "obstacles: no collision-free path\\nfound")
    monkeypatch.undo()
    assert main(["run", str(task_folder(tmp_path, "[trajectory]\ngrasp_pitch = 2.356\n"))]) == 2  # real one
    one_line_error(capsys, "trajectory.grasp_pitch")


def test_results_still_read_and_check(capsys):
    for name in ("best", "overshoot", "newTask"):
        assert main(["check", str(RESULTS / name)]) == 0
    capsys.readouterr()


def test_sweep_jobs_are_bounded(capsys):
    assert main(["sweep", "1", "--jobs", "1000000000"]) == 2
    one_line_error(capsys, "--jobs: must be from 1 to 256")


def test_user_errors_survive_pickling_to_and_from_sweep_workers():
    import pickle

    for exc in (TaskError("controller.Kp", "must be >= 0"),
                PlanningError("obstacles", "no collision-free path", kind="no path", exit_status=1)):
        back = pickle.loads(pickle.dumps(exc))
        assert type(back) is type(exc) and str(back) == str(exc) and back.exit_status == exc.exit_status
    assert pickle.loads(pickle.dumps(PlanningError("a", "b", kind="no path", exit_status=1))).kind == "no path"


def test_the_stand_alone_replay_entry_point_is_the_replay_command(tmp_path, capsys):
    """``python -m youbot_capstone.physics.cli`` gives ``youbot-capstone replay``'s one-line errors
    (it had argparse's usage block before), and the same exit statuses."""
    from youbot_capstone.physics import cli as physics_cli

    assert physics_cli.main([]) == 2
    one_line_error(capsys, "replay: the following arguments are required: TASK")
    assert physics_cli.main([str(tmp_path / "missing"), "--timestep", "0"]) == 2
    one_line_error(capsys)
