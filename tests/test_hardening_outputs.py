"""The edges of the one-line contract on the surfaces added since the first hardening: outputs that
would overwrite an input or replace a device, work without a bound, OS errors outside the one error
path, negative numbers taken for options, paths printed raw, options accepted half done, scheduler
addresses.  One regression test per cause (test_hardening.py's style).

Every output goes through ``youbot_capstone.files``: these tests hold each command to its rules.
"""

import errno
import os
import socket
import stat
import subprocess
import sys
import threading
import time
import zipfile

import pytest

from youbot_capstone import files
from youbot_capstone.cli import main
from youbot_capstone.files import OutputError, output_target, write_bytes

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


def cli(*argv, timeout=120, env=None):
    """The CLI in a real process (its own stdout), bounded in time."""
    return subprocess.run([sys.executable, "-m", "youbot_capstone.cli", *argv], capture_output=True,
                          timeout=timeout, env=env)


def listing(folder):
    return sorted(os.listdir(folder))


# --- cause 1: an input overwritten, a special file replaced -------------------------------------


def test_grade_html_over_the_submission_being_graded_is_refused(tmp_path, capsys):
    sub = tmp_path / "SUB.zip"
    with zipfile.ZipFile(sub, "w") as z:
        z.writestr("README.txt", "a submission")
    before = sub.read_bytes()
    os.link(sub, tmp_path / "hard.zip")
    (tmp_path / "soft.zip").symlink_to(sub)
    for html in (sub, tmp_path / "hard.zip", tmp_path / "soft.zip"):
        assert main(["grade", str(sub), "--html", str(html), "--no-physics"]) == 2
        one_line_error(capsys, "--html: ")
    assert sub.read_bytes() == before and (tmp_path / "soft.zip").is_symlink()
    assert listing(tmp_path) == ["SUB.zip", "hard.zip", "soft.zip"]


def test_reference_out_over_its_task_file_is_refused(tmp_path, capsys):
    folder = task_folder(tmp_path, "# my task\n")
    (tmp_path / "link.toml").symlink_to(folder / "task.toml")
    for out in (folder / "task.toml", tmp_path / "link.toml", folder):
        assert main(["reference", str(folder), "--out", str(out)]) == 2
        one_line_error(capsys, "--out: ")
    assert (folder / "task.toml").read_text() == "# my task\n" and listing(folder) == ["task.toml"]
    # run's outputs are never its task file either (a task file named like an output)
    (folder / "youbot.csv").write_text("")
    assert main(["run", str(folder / "youbot.csv"), "--quiet"]) == 2
    one_line_error(capsys, "input")
    assert (folder / "youbot.csv").read_text() == ""


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_a_fifo_output_is_written_as_a_stream_never_replaced(tmp_path):
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    proc = cli("drive", "--sample", "forward", "--out", str(fifo), timeout=60)  # nobody reads: refused at once
    assert proc.returncode == 2 and proc.stderr.count(b"\n") == 1 and b"no process reads" in proc.stderr
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()))
    reader.start()
    proc = cli("drive", "--sample", "forward", "--out", str(fifo), timeout=60)
    reader.join(60)
    assert proc.returncode == 0 and got and got[0].count(b"\n") == 101, proc.stderr
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode) and listing(tmp_path) == ["pipe.csv"]


@pytest.mark.skipif(os.geteuid() != 0, reason="making a device node needs root")
def test_a_character_device_output_is_written_in_place_never_replaced(tmp_path, capsys):
    node = tmp_path / "null"
    try:
        os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # a /dev/null of our own
    except OSError:
        pytest.skip("no device nodes on this file system")
    (tmp_path / "link").symlink_to(node)
    folder = task_folder(tmp_path, "")
    for out in (node, tmp_path / "link"):
        assert main(["drive", "--sample", "spin", "--out", str(out)]) == 0
        assert main(["reference", str(folder), "--out", str(out)]) == 0
    (folder / "log.txt").symlink_to(node)  # one of run's files
    assert main(["run", str(folder), "--quiet"]) == 0
    capsys.readouterr()
    assert stat.S_ISCHR(os.lstat(node).st_mode) and os.path.islink(tmp_path / "link")
    assert os.path.islink(folder / "log.txt") and stat.S_ISCHR(os.stat(folder / "log.txt").st_mode)
    assert not [n for n in os.listdir(tmp_path) + os.listdir(folder) if n.startswith(".")]
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_a_link_to_this_process_stdout_is_a_stream(tmp_path):
    link = tmp_path / "out.csv"
    link.symlink_to("/proc/self/fd/1")
    for out in (str(link), "/dev/stdout"):
        proc = cli("drive", "--sample", "sideways", "--seconds", "0.05", "--out", out, timeout=60)
        assert proc.returncode == 0 and proc.stderr == b"", proc.stderr
        assert proc.stdout.startswith(b"0.00000000,") and proc.stdout.count(b"\n") == 6 + 2
    assert link.is_symlink() and listing(tmp_path) == ["out.csv"]


def test_other_special_files_are_refused_in_one_line(tmp_path, capsys):
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(tmp_path / "s.csv"))
    try:
        assert main(["drive", "--sample", "spin", "--out", str(tmp_path / "s.csv")]) == 2
        one_line_error(capsys, "socket")
    finally:
        sock.close()
    with pytest.raises(OutputError, match="under /proc"):
        output_target("/proc/self/no-such-file", "--out")
    assert main(["drive", "--sample", "spin", "--out", "/proc/version"]) == 2  # a /proc file: not writable
    one_line_error(capsys, "--out: cannot write /proc/version")


def test_the_one_writer_is_used_by_every_output():
    """No output module writes files itself any more: each one calls ``files``."""
    import inspect

    from youbot_capstone import outputs, sweep
    from youbot_capstone.grade import report

    for module in (outputs, sweep, report):
        source = inspect.getsource(module)
        assert "os.replace(" not in source and "mkstemp" not in source and ".write_text(" not in source, module
    video = (files.__file__.rsplit("/", 1)[0]) + "/physics/video.py"
    text = open(video, encoding="utf-8").read()
    assert "os.replace(" not in text and "files.temporary" in text and "files.commit" in text
    imported = {line.split()[1] for line in inspect.getsource(files).splitlines()
                if line.startswith(("import ", "from "))}
    assert imported <= {"__future__", "contextlib", "errno", "os", "shutil", "stat", "tempfile", "collections.abc",
                        "dataclasses", "pathlib", ".errors"}, imported
