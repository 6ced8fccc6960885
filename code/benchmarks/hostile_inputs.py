"""Generate odd and hostile inputs for the command line and count how many break the one-line contract.

The contract: a command exits 0, 1 or 2; on 2 it prints exactly one line ``error: ...`` on stderr and
no traceback; it ends within a time limit; it never changes one of its inputs, never replaces a
device, FIFO or link it was pointed at, and leaves no temporary file behind.

The inputs are of the kinds a hostile user tries on the output, bound and option surfaces: outputs
that are the command's inputs (directly, through a symbolic or a hard link), FIFOs with and without a
reader, a character device node, a link to ``/proc/self/fd/1``, sockets, files under /proc, names of
250, 256 and 300 bytes and paths of 5,000, names with invalid UTF-8 and escape sequences, trailing
slashes, empty names; task files with ``[planner] iterations`` and obstacle counts past their bounds;
``sweep`` sizes, seeds and obstacle counts past theirs, and scheduler addresses that are garbage or
point at loopback listeners that never answer, answer HTTP, echo, or trickle a byte a second; negative
numbers in scientific notation for every numeric option; ``replay --margins`` at tiny time steps.

Each case runs ``youbot_capstone.cli.main`` in this process (stdout and stderr captured, an alarm as
the time limit); a few that need a real stdout run as a subprocess.  Run::

    python code/benchmarks/hostile_inputs.py --cases 300 --seed 1

and it prints each broken case and the totals: how many were tried, how many broke the contract.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import random
import signal
import socket
import stat
import subprocess
import sys
import tempfile
import threading
import time
import zipfile
from pathlib import Path

from youbot_capstone.cli import main

LIMIT_S = 60  #: [s] a case that runs longer breaks the contract (nothing should take more than seconds)
GOOD_ROW = "0.5,-0.2,0.1,0,-0.3,-0.6,-1.3,0.2,0,0,0,0,0"
NUMBERS = ["-1e-3", "-1E-3", "-2.5e+0", "-.5", "-inf", "-nan", "1e308", "-1e308", "5e-324", "0", "-0", "abc", "",
           "0x10", "1_0", "１", "-1e-3,0", "9" * 400, "+1", "inf"]


class _Timeout(Exception):
    pass


def _alarm(*_):
    raise _Timeout


class Listener:
    """A loopback TCP server that is not a Dask scheduler."""

    def __init__(self, kind: str) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(16)
        self.sock.settimeout(0.2)
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.kind, self.stop = kind, threading.Event()
        threading.Thread(target=self._serve, daemon=True).start()

    def _serve(self) -> None:
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            threading.Thread(target=self._one, args=(conn,), daemon=True).start()

    def _one(self, conn: socket.socket) -> None:
        with contextlib.suppress(OSError), conn:
            conn.settimeout(30)
            if self.kind == "http" and conn.recv(1024):
                conn.sendall(b"HTTP/1.1 400 Bad Request\r\n\r\n")
            elif self.kind == "echo":
                while data := conn.recv(1024):
                    conn.sendall(data)
            elif self.kind == "trickle":
                while not self.stop.wait(1.0):
                    conn.sendall(b"\x01")
            elif self.kind == "huge":
                conn.sendall(b"\xff" * 16)
            self.stop.wait(30)


class Sandbox:
    """A temporary folder of inputs and odd targets, with a snapshot of what must not change."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.task = root / "T"
        self.task.mkdir()
        (self.task / "task.toml").write_text("# the task\n")
        (self.task / "youbot.csv").write_text((GOOD_ROW + "\n") * 40)
        self.zip = root / "SUB.zip"
        with zipfile.ZipFile(self.zip, "w") as z:
            z.writestr("README.txt", "a submission")
        os.link(self.zip, root / "hard.zip")
        (root / "soft.toml").symlink_to(self.task / "task.toml")
        (root / "stdout").symlink_to("/proc/self/fd/1")
        (root / "devnull").symlink_to("/dev/null")  # links, never the devices' own names: a writer that
        (root / "devfull").symlink_to("/dev/full")  # renames replaces the link in the sandbox, not /dev
        self.fifo = root / "fifo"
        os.mkfifo(self.fifo)
        self.device = root / "nul"
        try:
            os.mknod(self.device, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        except OSError:
            self.device = None
        self.sock = socket.socket(socket.AF_UNIX)
        self.sock.bind(str(root / "sock"))
        (root / "O").mkdir()
        self.inputs = {p: p.read_bytes() for p in (self.task / "task.toml", self.task / "youbot.csv", self.zip)}

    def targets(self) -> list[str]:
        r = self.root
        names = [r / "O" / "x.csv", r / "O" / "new" / "deep" / "x.csv", self.task / "task.toml", r / "soft.toml",
                 self.zip, r / "hard.zip", self.fifo, r / "stdout", r / "sock", "/proc/version", "/proc/self/x",
                 r / "O" / ("a" * 250), r / "O" / ("a" * 256), r / ("b" * 300) / "x", r / "/".join(["c" * 200] * 25),
                 os.fsdecode(os.fsencode(str(r / "O")) + b"/\xff\x1b[31m.csv"), str(r / "O" / "new.csv") + "/", "",
                 r / "O", r / "T", r / "devnull", r / "devfull"]
        if self.device is not None:
            names.append(self.device)
        return [str(n) for n in names]

    def read_by(self, argv: list[str]) -> list[Path]:
        """The sandbox's files that the command ``argv`` reads (its inputs)."""
        if argv[0] == "grade":
            return [self.zip]
        if argv[0] in ("reference", "replay", "run", "check") and argv[1] == str(self.task):
            return [self.task / "task.toml", self.task / "youbot.csv"]
        return []

    def broken(self, argv: list[str]) -> list[str]:
        """What the command ``argv`` may not have done to the sandbox."""
        out = []
        for p in self.read_by(argv):
            if not p.exists() or p.read_bytes() != self.inputs[p]:
                out.append(f"input {p.name} changed")
        self.inputs = {p: p.read_bytes() if p.is_file() else b"" for p in self.inputs}  # outputs may replace others
        if not stat.S_ISFIFO(os.lstat(self.fifo).st_mode):
            out.append("the FIFO was replaced")
            self.fifo.unlink()
            os.mkfifo(self.fifo)  # repaired: the next case finds it as it was
        if self.device is not None and not stat.S_ISCHR(os.lstat(self.device).st_mode):
            out.append("the device node was replaced")
            self.device.unlink()
            os.mknod(self.device, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        for link, to in (("stdout", "/proc/self/fd/1"), ("devnull", "/dev/null"), ("devfull", "/dev/full")):
            if not os.path.islink(self.root / link):
                out.append(f"the link {link} was replaced")
                (self.root / link).unlink()
                (self.root / link).symlink_to(to)
        if not stat.S_ISCHR(os.stat("/dev/null").st_mode):
            out.append("/dev/null is no longer a character device")
        for _folder, _, names in os.walk(self.root):
            out += [f"left {name}" for name in names
                    if name.startswith(".") and name.endswith((".tmp", ".bak", ".mp4"))]
        return out


def task_text(rng: random.Random) -> str:
    kind = rng.choice(["iterations", "count", "work", "big", "throw"])
    if kind == "iterations":
        return f"[planner]\niterations = {rng.choice([100_001, 10**6, 2**63, 10**40])}\n"
    if kind in ("count", "big"):
        k = rng.choice([65, 1000, 15_000]) if kind == "count" else 64
        text = "".join(f"[[obstacles]]\ncenter = [{-3 - (i % 20) * 0.5}, {3 + (i // 20) * 0.5}]\nradius = 0.1\n"
                       "height = 0.3\n" for i in range(k))
        return (f"[planner]\niterations = {rng.choice([20_000, 50_000])}\n" if kind == "big" else "") + text
    if kind == "work":
        return "[trajectory]\nk = 100\nsettle = 600\n"
    return f"[throw]\ntarget = [{rng.choice(NUMBERS)}, 0.5]\n"


def make_case(rng: random.Random, box: Sandbox, listeners: dict[str, Listener], light: bool = False) -> list[str]:
    """One argv of the kinds above (``light``: only the output and option kinds, no unbounded work)."""
    target = rng.choice(box.targets())
    kinds = ["drive", "drive", "reference", "grade", "replay", "sweep", "sweep", "task", "numbers"]
    kind = rng.choice(kinds[:5] + kinds[-1:] if light else kinds)
    if kind == "drive":
        return ["drive", "--sample", rng.choice(["spin", "forward"]), "--seconds", rng.choice(["0.05", "0.004"]),
                "--out", target]
    if kind == "reference":
        return ["reference", str(box.task), "--out", target]
    if kind == "grade":
        return ["grade", str(box.zip), "--no-physics", "--html", target]
    if kind == "replay":
        option = rng.choice(["--video", "--still", "--margins", "--timestep"])
        if option == "--video":
            return ["replay", str(box.task), "--video", target if target.endswith(".mp4") else target + ".mp4"]
        if option == "--still":
            return ["replay", str(box.task), "--video", str(box.root / "O" / "v.mp4"), "--still", f"0:{target}"]
        if option == "--margins" and not light:
            return ["replay", str(box.task), "--margins", "--timestep", rng.choice(["0.0001", "0.0002"])]
        return ["replay", str(box.task), "--timestep", rng.choice(NUMBERS[:7] if light else NUMBERS)]
    if kind == "sweep":
        which = rng.choice(["n", "obstacles", "seed", "engine", "scheduler", "listener"])
        base = ["sweep", "2", "--out", str(box.root / "O" / "S")]
        if which == "n":
            return ["sweep", rng.choice(["1000000000", "0", "-1", str(2**63)]), "--out", str(box.root / "O" / "S")]
        if which == "obstacles":
            return base + ["--obstacles", rng.choice(["1000", "-1", str(2**63), "65"])]
        if which == "seed":
            return base + ["--seed", rng.choice(["-1", str(2**64), "1e9"])]
        if which == "engine":
            return base + ["--engine", rng.choice(["bullet", "both"])]
        if which == "scheduler":
            return base + ["--scheduler", rng.choice(["garbage", "", "tcp://127.0.0.1:abc", "tcp://", "x" * 10_000,
                                                      "ucx://127.0.0.1:8786", "tls://127.0.0.1:8786", "tcp://:1"])]
        return base + ["--scheduler", rng.choice(list(listeners.values())).address]
    if kind == "task":
        folder = Path(tempfile.mkdtemp(dir=box.root / "O"))
        (folder / "task.toml").write_text(task_text(rng))
        return [rng.choice(["run", "check", "reference"]), str(folder)]
    option = rng.choice(["--controls", "--start", "--tse-initial", "--max-speed"])
    if option == "--controls":
        return ["drive", "--controls", *[rng.choice(NUMBERS[:10]) for _ in range(9)], "--out", target]
    if option == "--start":
        start = [rng.choice(NUMBERS[:10]) for _ in range(rng.choice([12, 13]))]
        return ["drive", "--sample", "spin", "--start", *start, "--out", str(box.root / "O" / "s.csv")]
    if option == "--tse-initial":
        return ["grade", str(box.zip), "--no-physics", "--tse-initial", *[rng.choice(NUMBERS) for _ in range(12)]]
    return ["drive", "--sample", "spin", "--max-speed", rng.choice(NUMBERS), "--out", str(box.root / "O" / "m.csv")]


def run_case(argv: list[str]) -> tuple[int | None, str, str, float]:
    """``main(argv)`` with stdout and stderr captured and the time limit; (status, stdout, stderr, seconds)."""
    out, err = io.StringIO(), io.StringIO()
    t0 = time.perf_counter()
    signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(LIMIT_S)
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status: int | None = main(argv)
    except _Timeout:
        status = None
        err.write(f"(ran past {LIMIT_S} s)")
    except BaseException as exc:  # noqa: BLE001 - anything escaping main breaks the contract
        status = None
        err.write(f"(escaped main: {type(exc).__name__}: {exc})")
    finally:
        signal.alarm(0)
    return status, out.getvalue(), err.getvalue(), time.perf_counter() - t0


def breaks(status: int | None, stderr: str) -> str | None:
    """Why a result breaks the contract, or None."""
    if status not in (0, 1, 2):
        return f"status {status}: {stderr[-300:]!r}"
    if "Traceback" in stderr:
        return "a traceback"
    if status == 2 and not (stderr.count("\n") == 1 and stderr.startswith("error: ")):
        return f"exit 2 without exactly one error line: {stderr[:300]!r}"
    return None


def subprocess_cases(box: Sandbox) -> list[tuple[list[str], dict[str, str]]]:
    """Cases that need a real process: a strict UTF-8 stdout, this process's own stdout as the output."""
    strict = {**os.environ, "PYTHONIOENCODING": "utf-8:strict"}
    odd = os.fsdecode(os.fsencode(str(box.root / "O")) + b"/\xff\x1b[31m.csv")
    return [(["drive", "--sample", "spin", "--out", odd], strict),
            (["reference", str(box.task), "--out", odd], strict),
            (["drive", "--sample", "spin", "--seconds", "0.05", "--out", str(box.root / "stdout")], dict(os.environ))]


def main_(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", type=int, default=300, help="generated cases (default 300)")
    parser.add_argument("--seed", type=int, default=1, help="random seed (default 1)")
    parser.add_argument("--light", action="store_true",
                        help="only outputs and options: no case that asks for unbounded work (for trying an older "
                             "version without its hangs and gigabytes)")
    args = parser.parse_args(argv)
    rng = random.Random(args.seed)
    os.environ.setdefault("YOUBOT_CAPSTONE_PLOT_PROCESS", "0")
    from youbot_capstone import cluster

    cluster.CONNECT_TIMEOUT = 2.0  # the listeners' cases end within 2 × this
    listeners = {kind: Listener(kind) for kind in ("silent", "http", "echo", "trickle", "huge")}
    tried = broke = 0
    slowest = (0.0, [])
    with tempfile.TemporaryDirectory() as folder:
        box = Sandbox(Path(folder))
        for _ in range(args.cases):
            case = make_case(rng, box, listeners, args.light)
            status, _, stderr, seconds = run_case(case)
            tried += 1
            why = breaks(status, stderr) or "; ".join(box.broken(case)) or None
            slowest = max(slowest, (seconds, case), key=lambda s: s[0])
            if why:
                broke += 1
                print(f"BROKE {why}\n  argv: {[a[:80] for a in case]}")
        for case, env in subprocess_cases(box):
            proc = subprocess.run([sys.executable, "-m", "youbot_capstone.cli", *case], capture_output=True, env=env,
                                  timeout=LIMIT_S)
            tried += 1
            why = breaks(proc.returncode, proc.stderr.decode("utf-8", "replace"))
            if why is None and b"\x1b" in proc.stdout:
                why = "an escape sequence printed raw"
            why = why or "; ".join(box.broken(case)) or None
            if why:
                broke += 1
                print(f"BROKE {why}\n  argv: {[a[:80] for a in case]}")
        box.sock.close()
    for listener in listeners.values():
        listener.stop.set()
    print(f"{tried} cases tried, {broke} broke the contract; slowest {slowest[0]:.1f} s: "
          f"{[a[:60] for a in slowest[1]]}")
    return 0 if broke == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main_())
