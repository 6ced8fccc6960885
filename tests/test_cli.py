"""The command line: runscripts, bad input (one line, exit 2, nothing written), atomic writes."""

import os
import runpy
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT
from youbot_capstone import outputs
from youbot_capstone.cli import main

GOOD = """
[cube]
initial = [1.0, 0.0, 0.0]
goal = [0.0, -1.0, -1.5707963267948966]
[controller]
Kp = 1.5
"""


def write_task(folder, text):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "task.toml").write_text(text)
    return folder


@pytest.mark.parametrize("name", ["best", "overshoot", "newTask"])
def test_runscripts_smoke_run_into_tmp_path(name, tmp_path, capsys):
    module = runpy.run_path(str(ROOT / "code" / f"run_{name}.py"), run_name="runscript")
    assert "Usage" in module["__doc__"] and f"run_{name}.py" in module["__doc__"]
    out = tmp_path / name
    assert module["main"](["--out", str(out)]) == 0
    for f in ("youbot.csv", "Xerr.csv", "Xerr.pdf", "log.txt", "README.txt"):
        assert (out / f).stat().st_size > 0
    printed = capsys.readouterr().out
    assert "Generating animation csv file." in printed and "Writing error plot data." in printed
    assert printed.rstrip().endswith("Done.")
    assert (out / "youbot.csv").read_text() == (ROOT / "results" / name / "youbot.csv").read_text()


def test_run_writes_into_the_task_folder_by_default(tmp_path):
    folder = write_task(tmp_path / "t", GOOD)
    assert main(["run", str(folder), "--quiet"]) == 0
    lines = (folder / "youbot.csv").read_text().splitlines()
    assert all(len(line.split(",")) == 13 for line in lines)
    assert len((folder / "Xerr.csv").read_text().splitlines()) == len(lines)
    assert (folder / "Xerr.pdf").read_bytes().startswith(b"%PDF")
    log = (folder / "log.txt").read_text()
    assert "Kp = 1.5·I" in log and "Done." in log


BAD = [
    ("[controller]\nKp = -1\n", "controller.Kp: must be >= 0"),
    ("[controller]\nKp = [1, 2, 3]\n", "controller.Kp: must have 6 values"),
    ("[controller]\nKi = 'a lot'\n", "controller.Ki"),
    ("[cube]\ninitial = [1, 2]\n", "cube.initial: must have 3 values"),
    ("[cube]\ninitial = [1, nan, 0]\n", "cube.initial[1]: must be finite"),
    ("[cube]\ngoal = [1, inf, 0]\n", "cube.goal[1]: must be finite"),
    ("[cube]\ngoal = [1, 'x', 0]\n", "cube.goal[1]: must be a number"),
    ("[robot]\ninitial = [0, 0, 0]\n", "robot.initial: must have 12 or 13 values"),
    ("[robot]\ninitial = [0,0,0, 0,0,-0.5,-1,0, 0,0,0,0, 2]\n", "robot.initial[12]"),
    ("[trajectory]\nk = 0\n", "trajectory.k"),
    ("[trajectory]\nk = 1.5\n", "trajectory.k: must be an integer"),
    ("[trajectory]\nk = true\n", "trajectory.k: must be an integer"),
    ("[trajectory]\nTse_initial = [[1,0,0],[0,1,0],[0,0,1]]\n", "trajectory.Tse_initial: must be a 4x4"),
    ("[trajectory]\nTse_initial = [[1,0,0,0],[0,1,0,0],[0,0,1,0.5],[0,0,1,1]]\n", "last row"),
    ("[trajectory]\nTse_initial = [[1,0.2,0,0],[0,1,0,0],[0,0,1,0.5],[0,0,0,1]]\n", "not orthonormal"),
    ("[trajectory]\nTse_initial = [[-1,0,0,0],[0,1,0,0],[0,0,1,0.5],[0,0,0,1]]\n", "reflection"),
    ("[trajectory]\nTse_initial = [[1,0,0,0],[0,1,0,0],[0,0,1,-0.2],[0,0,0,1]]\n", "below the floor"),
    ("[controller]\nKd = 1\n", "controller.Kd: unknown key"),
    ("[controler]\nKp = 1\n", "controler: unknown key"),
    ("speed = 3\n", "speed: unknown key"),
    ("[cube\ninitial = [1, 0, 0]\n", "TOML syntax error"),
    ("[robot]\ninitial = [0,0,0, 0,0,0.1,-1,0, 0,0,0,0, 0]\n", "outside its joint limits"),
    ("[robot]\ninitial = [0,0,0, 0,-0.4,-2.0,-1.9,0, 0,0,0,0, 0]\n", "starts inside the chassis or itself"),
    ("[controller]\nsv_tolerance = 0.0\n", "controller.sv_tolerance: must be >= 1e-09"),
    ("[controller]\nKp = 250\n", "controller.Kp: too large for the control step"),
    ("[controller]\nKi = 60\n", "controller.Ki: too large for the control step"),
    ("[controller]\nwheel_weight = 1e300\n", "controller.wheel_weight: must be <= 1e+06"),
    ("[cube]\ninitial = [1e300, 0, 0]\n", "cube.initial[0]: 1e+300 is out of range"),
    ("[cube]\ninitial = [1e4, 0, 0]\n", "cube.initial[0]: 10000 is out of range"),
    ("[robot]\ninitial = [1e300,0,0, 0,0,-0.5,-1,0, 0,0,0,0, 0]\n", "robot.initial[0]"),
    ("[trajectory]\nTse_initial = [[1,0,0,1e300],[0,1,0,0],[0,0,1,0.5],[0,0,0,1]]\n", "out of range"),
    ("[trajectory]\nmax_linear_speed = 1e-9\n", "trajectory.max_linear_speed: must be >= 0.01"),
    ("[trajectory]\nmax_angular_speed = 1e-12\n", "trajectory.max_angular_speed: must be >= 0.01"),
    ("[trajectory]\ngrasp_pitch = 2.356\n", "trajectory.grasp_pitch: at 135° the arm cannot reach"),
    ("[cube]\ninitial = [19.0, 19.0, 0]\ngoal = [-19.0, -19.0, 0]\n[trajectory]\nmax_linear_speed = 0.01\n",
     "cube: the reference would be"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_task_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, text, message):
    folder = write_task(tmp_path / "t", text)
    (folder / "youbot.csv").write_text("previous\n")
    before = sorted(os.listdir(folder))
    assert main(["run", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and message in err, err
    assert sorted(os.listdir(folder)) == before
    assert (folder / "youbot.csv").read_text() == "previous\n"


def test_missing_task_file(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nothing.toml")]) == 2
    assert capsys.readouterr().err.startswith("error: task: no task file")


def test_output_folder_that_cannot_be_created(tmp_path, capsys):
    folder = write_task(tmp_path / "t", GOOD)
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["run", str(folder), "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --out: cannot create") and err.count("\n") == 1


def test_no_traceback_from_the_console_script(tmp_path):
    folder = write_task(tmp_path / "t", "[controller]\nKp = -1\n")
    proc = subprocess.run([sys.executable, "-m", "youbot_capstone.cli", "run", str(folder)],
                          capture_output=True, text=True)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.strip().count("\n") == 0


def test_crash_mid_write_leaves_previous_outputs(tmp_path, monkeypatch):
    folder = write_task(tmp_path / "t", GOOD)
    assert main(["run", str(folder), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    calls = []

    def failing_replace(src, dst):
        calls.append(dst)
        raise KeyboardInterrupt  # Ctrl-C just before the first rename

    monkeypatch.setattr(outputs.os, "replace", failing_replace)
    (folder / "task.toml").write_text(GOOD.replace("Kp = 1.5", "Kp = 2.5"))
    assert main(["run", str(folder), "--quiet"]) == 130
    assert calls
    after = {p.name: p.read_bytes() for p in folder.iterdir()}
    assert after.keys() == before.keys()  # no temporary left behind
    for name in before:
        if name != "task.toml":
            assert after[name] == before[name]


def test_a_folder_in_the_way_changes_nothing(tmp_path, capsys):
    folder = write_task(tmp_path / "t", GOOD)
    assert main(["run", str(folder), "--quiet"]) == 0
    (folder / "log.txt").unlink()
    (folder / "log.txt").mkdir()  # the last file's target is a folder: its rename must fail
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    (folder / "task.toml").write_text(GOOD.replace("Kp = 1.5", "Kp = 2.5"))
    assert main(["run", str(folder), "--quiet"]) == 2
    assert "cannot write" in capsys.readouterr().err
    after = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}
    for name in before:
        if name != "task.toml":
            assert after[name] == before[name], name
    assert sorted(after) == sorted(before)


def test_rename_failure_midway_is_rolled_back(tmp_path, monkeypatch):
    (tmp_path / "a").write_bytes(b"old a")
    (tmp_path / "b").write_bytes(b"old b")
    real_replace = outputs.os.replace
    calls = []

    def replace(src, dst):
        calls.append(dst)
        if len(calls) == 2 and str(dst).endswith("b"):
            raise OSError(5, "Input/output error")
        return real_replace(src, dst)

    monkeypatch.setattr(outputs.os, "replace", replace)
    with pytest.raises(OSError):
        outputs.write_files(tmp_path, {"a": b"new a", "b": b"new b", "c": b"new c"})
    assert (tmp_path / "a").read_bytes() == b"old a" and (tmp_path / "b").read_bytes() == b"old b"
    assert sorted(os.listdir(tmp_path)) == ["a", "b"]


def test_write_files_is_all_or_nothing(tmp_path, monkeypatch):
    (tmp_path / "a").write_bytes(b"old a")
    from youbot_capstone import files

    real_stage = files._stage

    def stage(folder, name, data):
        if name == "b":
            raise OSError(28, "No space left on device")
        return real_stage(folder, name, data)

    monkeypatch.setattr(files, "_stage", stage)
    with pytest.raises(OSError):
        outputs.write_files(tmp_path, {"a": b"new a", "b": b"new b"})
    assert (tmp_path / "a").read_bytes() == b"old a"
    assert sorted(os.listdir(tmp_path)) == ["a"]


@pytest.mark.parametrize("command", [[], ["run"], ["check"], ["replay"], ["sweep"]])
def test_help_on_every_command(command, capsys):
    assert main(command + ["--help"]) == 0
    assert "usage: youbot-capstone" in capsys.readouterr().out


def test_check_command(tmp_path, capsys):
    folder = write_task(tmp_path / "t", GOOD)
    assert main(["run", str(folder), "--quiet"]) == 0
    assert main(["check", str(folder), "--json"]) == 0
    import json

    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert data["ok"] is True and data["grasp_horizontal_mm"] < 10
    # a CSV for another cube position is wrong
    (folder / "task.toml").write_text(GOOD.replace("initial = [1.0, 0.0, 0.0]", "initial = [1.0, 0.05, 0.0]"))
    assert main(["check", str(folder)]) == 1


@pytest.mark.parametrize(
    "content, message",
    [
        ("1,2,3\n", "expected 13 comma-separated values, got 3"),
        ("0,0,0,0,0,0,0,0,0,0,0,0,x\n" * 3, "not a number"),
        ("0,0,0,0,0,0,0,0,0,0,0,nan,0\n" * 3, "is not a finite number"),
        ("0,0,0,0,0,0,0,0,0,0,0,0,0.5\n" * 3, "must be 0 or 1, got 0.5"),
    ],
)
def test_check_bad_csv(tmp_path, capsys, content, message):
    folder = write_task(tmp_path / "t", GOOD)
    (folder / "youbot.csv").write_text(content)
    assert main(["check", str(folder)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert main(["check", str(folder), "--csv", str(tmp_path / "missing.csv")]) == 2


def test_check_json_is_strict_json_even_for_absurd_csvs(tmp_path, capsys):
    import json

    folder = write_task(tmp_path / "t", GOOD)
    row = "0,0,0,0,0,-0.5,-1,0,{w},0,0,0,0"
    (folder / "youbot.csv").write_text("\n".join(row.format(w=w) for w in ("1e308", "-1e308", "0")) + "\n")
    assert main(["check", str(folder), "--json"]) == 2  # absurd values are bad input
    assert "out of range" in capsys.readouterr().err
    # the largest values a CSV may hold still give strict JSON
    (folder / "youbot.csv").write_text("\n".join(row.format(w=w) for w in ("1e6", "-1e6", "0")) + "\n")
    assert main(["check", str(folder), "--json"]) == 1
    data = json.loads(capsys.readouterr().out.strip().splitlines()[-1])  # fails on NaN/Infinity
    assert data["ok"] is False and data["problems"]


def test_sweep_rejects_a_negative_seed(capsys):
    assert main(["sweep", "2", "--seed", "-1"]) == 2
    assert capsys.readouterr().err.strip() == "error: --seed: must be >= 0"


def test_twelve_value_robot_start_and_matrix_gains(tmp_path):
    rows = ", ".join("[" + ", ".join("0.1" if i == j else "0" for j in range(6)) + "]" for i in range(6))
    text = GOOD + f"Ki = [{rows}]\n"
    text += "[robot]\ninitial = [0.5, -0.2, 0.1, 0.0, -0.3, -0.6, -1.3, 0.2, 0.0, 0.0, 0.0, 0.0]\n"
    folder = write_task(tmp_path / "t", text)
    assert main(["run", str(folder), "--quiet"]) == 0
    C = np.loadtxt(folder / "youbot.csv", delimiter=",")
    assert C[0, 12] == 0
