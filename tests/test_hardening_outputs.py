"""The edges of the one-line contract on the surfaces added since the first hardening: outputs that
would overwrite an input or replace a device, work without a bound, OS errors outside the one error
path, negative numbers taken for options, paths printed raw, options accepted half done, scheduler
addresses.  One regression test per cause (test_hardening.py's style).

Every output goes through ``youbot_capstone.files``: these tests hold each command to its rules.
"""

import contextlib
import os
import socket
import stat
import subprocess
import sys
import threading
import time
import zipfile

import pytest

from test_hardening import GOOD_ROW, one_line_error, task_folder  # the first hardening's helpers
from youbot_capstone import files
from youbot_capstone.cli import main
from youbot_capstone.files import OutputError, output_target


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


def test_grade_html_over_a_file_of_the_submission_folder_is_refused(tmp_path, capsys):
    sub = tmp_path / "sub"
    sub.mkdir()
    (sub / "README.txt").write_text("a submission", encoding="utf-8")
    (sub / "youbot.csv").write_text(GOOD_ROW + "\n", encoding="utf-8")
    before = (sub / "youbot.csv").read_bytes()
    assert main(["grade", str(sub), "--html", str(sub / "youbot.csv"), "--no-physics"]) == 2
    one_line_error(capsys, "a file of the submission being graded")
    assert (sub / "youbot.csv").read_bytes() == before
    main(["grade", str(sub), "--html", str(sub / "report.html"), "--no-physics"])  # a new file there is allowed
    assert (sub / "report.html").is_file() and (sub / "youbot.csv").read_bytes() == before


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


# --- cause 2: work without a bound ----------------------------------------------------------------


def obstacle_text(k, iterations=None):
    tables = "".join(f"[[obstacles]]\ncenter = [{3 + (i % 20) * 0.5}, {3 + (i // 20) * 0.5}]\nradius = 0.1\n"
                     "height = 0.3\n" for i in range(k))
    return ("" if iterations is None else f"[planner]\niterations = {iterations}\n") + tables


@pytest.mark.parametrize("text, contains", [
    (obstacle_text(0, 1_000_000), "planner.iterations: 1,000,000: more than 100,000"),
    (obstacle_text(65), "obstacles: 65 obstacles: more than 64"),
    (obstacle_text(15_000), "obstacles: 15,000 obstacles: more than 64"),  # a 1 MB file of cylinders
    (obstacle_text(64, 20_000), "is 1,280,000: more than 1,000,000"),
])
def test_planner_iterations_and_obstacle_counts_are_bounded(tmp_path, capsys, monkeypatch, text, contains):
    from youbot_capstone.obstacles import geometry

    def no_work(*args, **kwargs):
        raise AssertionError("obstacles were checked before the bound")

    monkeypatch.setattr(geometry, "check_obstacle_task", no_work)
    folder = task_folder(tmp_path, text)
    assert main(["run", str(folder)]) == 2
    one_line_error(capsys, contains)
    assert listing(folder) == ["task.toml"]


@pytest.mark.parametrize("argv, contains", [
    (["sweep", "1", "--obstacles", "1000"], "--obstacles: must be from 0 to 64"),
    (["sweep", "1", "--obstacles", str(2**63)], "--obstacles: must be from 0 to 64"),
    (["sweep", "1", "--obstacles", "-1"], "--obstacles: must be from 0 to 64"),
    (["sweep", "1000000000"], "N: must be a number of tasks from 1 to 1,000,000"),
    (["sweep", "1", "--seed", str(2**64)], "--seed: must be at most"),
])
def test_sweep_sizes_are_bounded_before_anything_is_made(tmp_path, capsys, argv, contains):
    out = tmp_path / "NEW"
    assert main([*argv, "--out", str(out)]) == 2
    one_line_error(capsys, contains)
    assert not out.exists()


def test_sweep_takes_its_work_as_the_workers_do_not_all_up_front():
    import itertools

    from youbot_capstone import sweep

    drawn = itertools.count()

    def work():
        for i in range(10**9):
            next(drawn)
            yield (0, i, sweep.SweepOptions())

    source = sweep._local(work(), 2, 10**9)
    first = list(itertools.islice(source, 3))
    source.close()
    assert [o.index for o in first] == [0, 1, 2]
    assert next(drawn) <= 2 * sweep.IN_FLIGHT * 4 + 4  # a window of chunks, not 10⁹ tasks


def test_obstacle_distances_of_many_lines_take_bounded_memory():
    import tracemalloc

    import numpy as np

    from youbot_capstone.obstacles import geometry
    from youbot_capstone.obstacles.geometry import Obstacle, robot_obstacle_distances

    obstacles = [Obstacle("cylinder", (3 + i * 0.3, -2.0), 0.3, radius=0.1) for i in range(32)]
    configs = np.tile([0, 0, 0, 0, -0.3, -0.6, -1.3, 0.2], (4000, 1)).astype(float)
    configs[:, 1] = np.linspace(0, 1, len(configs))
    tracemalloc.start()
    d = robot_obstacle_distances(obstacles, configs)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 64 * 2**20, peak  # unchunked: 4,000 × 64 points × 32 obstacles × 8 B = 65 MB an array
    small = robot_obstacle_distances(obstacles, configs[::500])
    for part in geometry.PART_NAMES:
        np.testing.assert_allclose(d[part][::500], small[part], rtol=0, atol=0)


def test_replay_margins_counts_every_replay_against_the_bound(tmp_path, capsys):
    from youbot_capstone.feasibility import MARGIN_REPLAYS, MAX_REPLAY_STEPS, check_replay_work

    folder = task_folder(tmp_path, "")
    (folder / "youbot.csv").write_text((GOOD_ROW + "\n") * 300)
    assert check_replay_work(300, 100) is None  # one replay at 0.1 ms: allowed
    assert main(["replay", str(folder), "--timestep", "0.0001", "--margins"]) == 2
    one_line_error(capsys, f"× {MARGIN_REPLAYS} replays (--margins) is {300 * 100 * MARGIN_REPLAYS:,} steps: "
                           f"more than {MAX_REPLAY_STEPS:,}")


class _Listener:
    """A loopback TCP server that is not a Dask scheduler: it accepts, then ``behave(conn)``."""

    def __init__(self, behave):
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.behave = behave
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self):
        self.sock.settimeout(0.2)
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            threading.Thread(target=self._one, args=(conn,), daemon=True).start()

    def _one(self, conn):
        try:
            self.behave(conn, self.stop)
        except OSError:
            pass
        finally:
            conn.close()

    def close(self):
        self.stop.set()
        self.thread.join(5)
        self.sock.close()


def _silent(conn, stop):
    stop.wait(30)


def _http(conn, stop):
    conn.settimeout(30)
    if conn.recv(1024):  # answers only a request, as an HTTP server does
        conn.sendall(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")
    stop.wait(30)


def _echo(conn, stop):
    conn.settimeout(30)
    while not stop.is_set():
        data = conn.recv(1024)
        if not data:
            return
        conn.sendall(data)


def _one_byte_a_second(conn, stop):
    while not stop.wait(1.0):
        conn.sendall(b"\x01")


def _huge_length(conn, stop):
    conn.sendall(b"\xff" * 8 + b"garbage")  # a frame of 2**64 - 1 bytes announced
    stop.wait(30)


def _banner(conn, stop):
    conn.sendall(b"SSH-2.0-OpenSSH_9.6\r\n")
    stop.wait(30)


@pytest.mark.parametrize("behave", [_silent, _http, _echo, _one_byte_a_second, _huge_length, _banner])
def test_sweep_scheduler_that_is_not_dask_is_one_line_within_a_stated_time(tmp_path, capsys, monkeypatch,
                                                                             behave):
    pytest.importorskip("distributed")
    from youbot_capstone import cluster

    monkeypatch.setattr(cluster, "CONNECT_TIMEOUT", 1.5)  # the bound, shortened for the test
    server = _Listener(behave)
    try:
        t0 = time.monotonic()
        assert main(["sweep", "2", "--scheduler", server.address, "--out", str(tmp_path / "o")]) == 2
        elapsed = time.monotonic() - t0
    finally:
        server.close()
    err = one_line_error(capsys, "--scheduler: ")
    assert server.address in err and elapsed < 2 * 1.5 + 1.0, (elapsed, err)
    assert not (tmp_path / "o").exists()


# --- cause 9: scheduler addresses parsed first ------------------------------------------------------


@pytest.mark.parametrize("address, contains", [
    ("garbage", "not an address"),
    ("", "the address is empty"),
    ("   ", "the address is empty"),
    ("tcp://127.0.0.1:abc", "the port must be a number"),
    ("tcp://127.0.0.1:0", "the port must be a number"),
    ("tcp://127.0.0.1:99999", "the port must be a number"),
    ("tcp://", "no host name"),
    ("tcp://:8786", "no host name"),
    ("x" * 10_000, "10,000 characters long: more than 300"),
    ("ucx://127.0.0.1:8786", "the protocol ucx:// is not supported"),
    ("tls://127.0.0.1:8786", "the protocol tls:// is not supported"),
    ("tcp://a b:1", "no host name"),
    ("tcp://\x1b[31m:1", "no host name"),
])
def test_sweep_scheduler_addresses_are_parsed_first(tmp_path, capsys, address, contains):
    t0 = time.monotonic()
    assert main(["sweep", "2", "--scheduler", address, "--out", str(tmp_path / "o")]) == 2
    assert time.monotonic() - t0 < 2.0  # at once: nothing connects
    err = one_line_error(capsys, contains)
    assert "\x1b" not in err and len(err) < 400
    assert not (tmp_path / "o").exists()


def test_scheduler_address_forms_that_parse():
    from youbot_capstone.sweep import parse_address

    assert parse_address("tcp://127.0.0.1:8786") == ("tcp", "127.0.0.1", 8786)
    assert parse_address("scheduler-host:9000") == ("tcp", "scheduler-host", 9000)
    assert parse_address("tcp://scheduler-host") == ("tcp", "scheduler-host", 8786)
    assert parse_address("tcp://[::1]:8786") == ("tcp", "::1", 8786)


# --- cause 3: OS errors outside the one error path ---------------------------------------------------


def test_a_valid_250_byte_output_name_is_written(tmp_path, capsys):
    name = "r" * 246 + ".csv"  # 250 bytes: the temporary's name must not push it past 255
    assert main(["drive", "--sample", "spin", "--out", str(tmp_path / name)]) == 0
    folder = task_folder(tmp_path, "")
    assert main(["reference", str(folder), "--out", str(tmp_path / ("e" * 245 + ".html"))]) == 0
    capsys.readouterr()
    assert listing(tmp_path) == sorted([name, "e" * 245 + ".html", "t"])
    write_bytes_name = "é" * 125  # 250 bytes of UTF-8
    files.write_bytes(tmp_path / write_bytes_name, b"x", "--html")
    assert (tmp_path / write_bytes_name).read_bytes() == b"x"
    with pytest.raises(OutputError, match="--still: .*too long"):
        output_target(tmp_path / ("a" * 256), "--still")


@pytest.mark.parametrize("code, says", [(30, "read-only"), (28, "no space left"), (1, "not permitted"),
                                        (13, "permission denied"), (36, "too long")])
def test_every_oserror_of_writing_is_one_line_naming_the_option(tmp_path, capsys, monkeypatch, code, says):
    def refuse(*args, **kwargs):
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(files, "_stage", refuse)
    new = tmp_path / "new" / "deeper"
    assert main(["drive", "--sample", "spin", "--out", str(new / "d.csv")]) == 2
    assert says in one_line_error(capsys, f"--out: cannot write {new / 'd.csv'}: ")
    folder = task_folder(tmp_path, "")
    assert main(["run", str(folder), "--out", str(new), "--quiet"]) == 2
    one_line_error(capsys, says)
    assert listing(tmp_path) == ["t"]  # the folders made for the outputs are gone again
    monkeypatch.undo()
    with pytest.raises(OutputError, match="--html: cannot write"):
        files.write_bytes("/proc/self/status", b"x", "--html")


def test_an_immutable_existing_output_is_refused_before_any_work(tmp_path, capsys, monkeypatch):
    folder = task_folder(tmp_path, "")
    (folder / "youbot.csv").write_text("\n".join([GOOD_ROW] * 3) + "\n")
    old = tmp_path / "old.png"
    old.write_bytes(b"png")
    monkeypatch.setattr(files, "inode_flags", lambda path, **_: files.FS_IMMUTABLE_FL if path == old else 0)
    with pytest.raises(OutputError, match="immutable"):
        output_target(old, "--still")
    assert main(["drive", "--sample", "spin", "--out", str(old)]) == 2
    one_line_error(capsys, "--out: ")
    monkeypatch.undo()
    if os.geteuid() == 0 and subprocess.run(["chattr", "+i", str(old)], capture_output=True).returncode == 0:
        try:  # the real thing, where the file system allows it
            proc = cli("replay", str(folder), "--video", str(old.with_suffix(".mp4")), "--still", f"0:{old}")
            assert proc.returncode == 2 and proc.stderr.count(b"\n") == 1 and b"--still: " in proc.stderr, proc.stderr
        finally:
            subprocess.run(["chattr", "-i", str(old)])
    assert old.read_bytes() == b"png" and listing(tmp_path) == ["old.png", "t"]


# --- cause 6: negative numbers in scientific notation are values ----------------------------------


def test_negative_numbers_in_any_notation_are_values_not_options(tmp_path, capsys):
    out = tmp_path / "d.csv"
    assert main(["drive", "--controls", "-1e-3", "1E-3", "-2.5e+0", "-.5", "0", "0", "0", "0", "-1e1",
                 "--out", str(out)]) == 0
    assert main(["drive", "--sample", "spin", "--start", "-1e-3", *["0"] * 10, "-2E-2", "--out", str(out)]) == 0
    capsys.readouterr()
    assert out.read_text().startswith("-0.00100000,")
    task_folder(tmp_path, "", ".")
    (tmp_path / "youbot.csv").write_text((GOOD_ROW + "\n") * 3)
    assert main(["replay", str(tmp_path), "--timestep", "-inf"]) == 2
    one_line_error(capsys, "--timestep: ")
    for value in ("-inf", "-1e-3", "-nan"):
        assert main(["drive", "--sample", "spin", "--seconds", value, "--out", str(out)]) == 2
        one_line_error(capsys, "--seconds: must be more than 0")
    from youbot_capstone.grade.cli import parse_tse

    tse = parse_tse(["0,0,1,0", "0,1,0,0", "-1,0,0,0.5"])
    assert main(["grade", str(tmp_path / "none"), "--tse-initial", "-1e-3,0,1,0", "0,1,0,0", "-1,0,0,0.5"]) == 2
    err = one_line_error(capsys)
    assert "unrecognized" not in err and "--tse-initial" in err  # parsed as numbers: -1e-3 is no rotation
    assert tse[2, 0] == -1.0


# --- cause 7: paths printed escaped ---------------------------------------------------------------------


def test_printed_paths_are_escaped_under_a_strict_utf8_stdout(tmp_path):
    env = {**os.environ, "PYTHONIOENCODING": "utf-8:strict"}
    raw = os.fsencode(str(tmp_path)) + b"/d\xff\x1b[31m.csv"
    proc = subprocess.run([sys.executable, "-m", "youbot_capstone.cli", "drive", "--sample", "spin", "--out",
                           os.fsdecode(raw)], capture_output=True, timeout=120, env=env)
    assert proc.returncode == 0 and proc.stderr == b"", proc.stderr
    assert b"\\xff\\x1b[31m.csv" in proc.stdout and b"\x1b" not in proc.stdout
    folder = task_folder(tmp_path, "")
    proc = subprocess.run([sys.executable, "-m", "youbot_capstone.cli", "reference", str(folder), "--out",
                           os.fsdecode(raw.replace(b"d\xff", b"r\xff"))], capture_output=True, timeout=120, env=env)
    assert proc.returncode == 0 and proc.stderr == b"" and b"\x1b" not in proc.stdout, proc.stderr


def test_a_closed_stdout_pipe_ends_without_a_traceback(tmp_path):
    # `drive --out /dev/stdout | head -1`: the reader goes away before the last line is printed
    for _ in range(3):
        proc = subprocess.Popen([sys.executable, "-m", "youbot_capstone.cli", "drive", "--sample", "forward",
                                 "--out", "/dev/stdout"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                cwd=tmp_path)
        proc.stdout.readline()
        proc.stdout.close()
        err = proc.stderr.read().decode()
        proc.wait(timeout=120)
        assert "Traceback" not in err and proc.returncode in (0, 2, 141), (proc.returncode, err)
        assert err == "" or (err.count("\n") == 1 and err.startswith("error: --out: ")), err


# --- cause 8: accepted silently, or half done --------------------------------------------------------


def test_half_done_cases_are_refused_or_done_whole(tmp_path, capsys, monkeypatch):
    assert main(["sweep", "1", "--engine", "bullet"]) == 2
    one_line_error(capsys, "--engine: bullet replays only with --physics")
    out = tmp_path / "d.csv"
    assert main(["drive", "--sample", "spin", "--seconds", "0.004", "--out", str(out)]) == 2
    one_line_error(capsys, "--seconds: at least 0.01")
    assert main(["drive", "--sample", "spin", "--seconds", "0.01", "--out", str(out)]) == 0
    assert main(["check", str(task_folder(tmp_path, "")), "--csv", str(out), "--scene6"]) in (0, 1)  # readable
    capsys.readouterr()
    assert main(["grade", str(tmp_path), "--tse-initial", "1,0,0,1e308", "0,1,0,0", "0,0,1,0"]) == 2
    one_line_error(capsys, "--tse-initial: the translation must be within 20 m")
    folder = task_folder(tmp_path, "", "u")
    assert main(["reference", str(folder), "--out", ""]) == 2
    one_line_error(capsys, "--out: the file name is empty")
    assert main(["drive", "--sample", "spin", "--out", str(tmp_path / "dir" / "new.csv") + "/"]) == 2
    one_line_error(capsys, "names a folder, not a file")
    assert listing(folder) == ["task.toml"] and not (tmp_path / "dir").exists()
    from youbot_capstone import errors

    locked = tmp_path / "locked"
    locked.mkdir()
    monkeypatch.setattr(errors, "inode_flags", lambda path, **_: errors.FS_APPEND_FL if path == locked else 0)
    assert main(["grade", str(tmp_path / "none"), "--html", str(locked / "r.html")]) == 2
    one_line_error(capsys, "append-only")
    assert listing(locked) == []


def test_a_cluster_sweep_that_loses_its_scheduler_ends_within_a_stated_time(monkeypatch):
    distributed = pytest.importorskip("distributed")
    from youbot_capstone import sweep

    class Client:  # a client whose scheduler went away: nothing ever completes
        status = "connecting"
        cancelled = []

        def nthreads(self):
            return {"worker": 1}

        def submit(self, *args, **kwargs):
            return object()

        def cancel(self, futures):
            self.cancelled.extend(futures)

        def as_current(self):
            return contextlib.nullcontext()

    def wait(futures, timeout, return_when):
        time.sleep(timeout)
        raise TimeoutError

    monkeypatch.setattr(distributed, "wait", wait)
    monkeypatch.setattr(sweep, "POLL_S", 0.05)
    monkeypatch.setattr(sweep, "LOST_SCHEDULER_S", 0.3)
    client = Client()
    t0 = time.monotonic()
    with pytest.raises(sweep.SchedulerError, match="lost for more than 0.3 s"):
        list(sweep._dask(((0, i, sweep.SweepOptions()) for i in range(10**9)), client))
    assert time.monotonic() - t0 < 5.0
    assert len(client.cancelled) == sweep.IN_FLIGHT  # the window, all cancelled; never 10⁹ submitted
