"""Every command the program writes, and every command the documentation shows, works when pasted.

* The commands in the README.txt and log.txt files the program writes: "Reproduce: youbot-capstone
  run ...", the replay line, milestone 1's drives, milestone 2's reference, the variants' lines.  They
  are taken from the committed results (which are what the program writes: tests/test_reproduce.py
  and friends) and from fresh runs into the layouts the committed results do not show (``run --out
  DIR``, a task file not called task.toml), and run from the repository root of a temporary copy.
  Placeholders are filled in (``<variant>``: ff_p, ``DIR``: a new folder); a ``--video FILE.mp4``
  line is not run (a video of a whole run takes minutes; tests/test_physics.py renders short ones).
* In README.md and docs/*.md, every line of a fenced ```bash block that starts with
  ``youbot-capstone `` or ``python code/``, in order, one file after another in a temporary copy of
  the repository.  It must exit 0, or the status its trailing comment names (``# exit 1``).  A
  ```text block is shown, never run; pip lines are not run.  A command must finish within
  COMMAND_SECONDS: longer ones belong in a ```text block.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from conftest import RESULTS, ROOT
from youbot_capstone.cli import main

COMMAND_SECONDS = 60  # [s] per documented command: the docs' bash blocks are meant to run in seconds

COMMAND = re.compile(r"(?:youbot-capstone [a-z]+\b|python code/\S+)[^`]*")  # not "youbot-capstone 0.1.0"
EXIT = re.compile(r"#\s*exit\s+(\d+)\s*$")
FENCE = re.compile(r"^(`{3,})\s*([\w+-]*)")
PLACEHOLDERS = {"<variant>": "ff_p", "DIR": "reproduced"}  # the variants' README.txt; run --out DIR


def repo_copy(dest: Path) -> Path:
    """The repository as a clone has it (no .git, virtual environments or caches), under ``dest``."""
    ignore = shutil.ignore_patterns(".git", ".ci-venv*", ".venv", "venv", "__pycache__", ".pytest_cache",
                                    ".ruff_cache", "*.egg-info", "build", "dist")
    return Path(shutil.copytree(ROOT, dest, ignore=ignore))


def shell_env(tmp: Path) -> dict[str, str]:
    """The environment of a pasted command: this interpreter as ``python``, its ``youbot-capstone``."""
    shims = tmp / "bin"
    shims.mkdir(exist_ok=True)
    here = Path(sys.executable).parent
    (shims / "python").write_text(f'#!/bin/sh\nexec {shlex.quote(sys.executable)} "$@"\n')
    if not (here / "youbot-capstone").is_file():  # not installed as a script: the same entry point
        (shims / "youbot-capstone").write_text(
            f'#!/bin/sh\nexec {shlex.quote(sys.executable)} -m youbot_capstone.cli "$@"\n')
    for shim in shims.iterdir():
        shim.chmod(0o755)
    env = dict(os.environ, PATH=os.pathsep.join([str(shims), str(here), os.environ.get("PATH", "")]))
    env.setdefault("MUJOCO_GL", "egl")
    if env.get("PYTHONPATH"):  # a development checkout on the path stays on it from another folder
        env["PYTHONPATH"] = os.pathsep.join(str(Path(p).resolve()) for p in env["PYTHONPATH"].split(os.pathsep))
    return env


def run_all(commands: list[tuple[str, int, str]], cwd: Path, env: dict[str, str]) -> list[str]:
    """Run (command, expected status, where) in order; what went wrong, one entry per failure."""
    failures = []
    for command, expected, where in commands:
        try:
            done = subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True, text=True,
                                  stdin=subprocess.DEVNULL, timeout=COMMAND_SECONDS)
        except subprocess.TimeoutExpired:
            failures.append(f"{where}: {command!r} took over {COMMAND_SECONDS} s (show it in a ```text block)")
            continue
        if done.returncode != expected:
            tail = (done.stderr.strip() or done.stdout.strip()).splitlines()[-3:]
            failures.append(f"{where}: {command!r} exited {done.returncode}, not {expected}: " + " | ".join(tail))
    return failures


def run_groups(groups: list[tuple[Path, list[tuple[str, int, str]]]], env: dict[str, str]) -> list[str]:
    """``run_all`` of independent groups (cwd, commands), two at a time (the machine has two cores)."""
    with ThreadPoolExecutor(max_workers=2) as pool:
        return [f for failures in pool.map(lambda g: run_all(g[1], g[0], env), groups) for f in failures]


# --- the commands the program writes -----------------------------------------------------------


def written_commands(text: str) -> list[str]:
    """The commands in a README.txt or log.txt the program wrote, placeholders filled in."""
    found = []
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("$ "):  # log.txt: how the program was called
            line = line[2:]
        for m in COMMAND.finditer(line):
            if m.start() and line[m.start() - 1] not in " `:":  # part of a word (e.g. a path)
                continue
            command = m[0].rstrip(" .")
            command = command.replace("<variant>", PLACEHOLDERS["<variant>"])
            command = re.sub(r"(?<![\w/.-])DIR(?![\w/.-])", PLACEHOLDERS["DIR"], command)
            if "--video" not in command and command not in found:
                found.append(command)
    return found


def test_written_commands_are_found_with_their_placeholders_filled():
    readme = (RESULTS / "variants" / "README.txt").read_text()
    assert written_commands(readme) == ["youbot-capstone run results/variants/ff_p --out reproduced",
                                        "python code/run_variants.py"]
    best = written_commands((RESULTS / "best" / "README.txt").read_text())
    assert best == ["youbot-capstone replay results/best", "youbot-capstone run results/best"]


def test_the_commands_in_the_committed_results_work(tmp_path):
    repo = repo_copy(tmp_path / "repo")
    groups, seen = [], set()
    for folder in sorted(p for p in RESULTS.iterdir() if p.is_dir()):  # each folder's commands touch only it
        commands = []
        for path in sorted(folder.glob("*.txt")):
            where = str(path.relative_to(ROOT))
            commands += [(c, 0, where) for c in written_commands(path.read_text()) if c not in seen]
            seen.update(c for c, _, _ in commands)
        groups.append((repo, commands))
    assert {"youbot-capstone run results/best", "youbot-capstone replay results/throw",
            "youbot-capstone reference results/milestone2 --out results/milestone2/reference.csv"} <= seen
    assert any(c.startswith("youbot-capstone drive --sample spin") for c in seen)
    failures = run_groups(groups, shell_env(tmp_path))
    assert not failures, "\n".join(failures)


LAYOUTS = {  # TASK argument(s) of the run, the folder of its outputs, what README.txt's commands name
    "in place": (["tasks"], "tasks", "tasks"),
    "--out DIR": (["tasks", "--out", "out"], "out", "out"),
    "task file not called task.toml": (["tasks/best.toml"], "tasks", "tasks/best.toml"),
}


def test_the_commands_a_fresh_run_writes_work_where_it_wrote_them(tmp_path, monkeypatch, capsys):
    task = (RESULTS / "best" / "task.toml").read_text()
    groups = []
    for i, (layout, (argv, out, shown)) in enumerate(LAYOUTS.items()):
        work = tmp_path / f"layout{i}"
        (work / "tasks").mkdir(parents=True)
        (work / "tasks" / ("best.toml" if argv[0].endswith(".toml") else "task.toml")).write_text(task)
        monkeypatch.chdir(work)
        assert main(["run", *argv, "--quiet"]) == 0, layout
        readme, log = (written_commands((work / out / name).read_text()) for name in ("README.txt", "log.txt"))
        assert readme == [f"youbot-capstone replay {shown}", f"youbot-capstone run {shown}"], layout
        assert log == [f"youbot-capstone run {' '.join(argv)} --quiet"], layout
        commands = [(c, 0, f"{layout}: README.txt") for c in readme]
        if layout == "--out DIR":  # the command as called, then without the task's folder: DIR reproduces alone
            assert (work / out / "task.toml").read_text() == task  # as results/best holds its task.toml
            commands = [(log[0], 0, f"{layout}: log.txt"), ("rm -r tasks", 0, "the test"), *commands]
        groups.append((work, commands))
    failures = run_groups(groups, shell_env(tmp_path))
    assert not failures, "\n".join(failures)


def test_run_out_refuses_a_folder_holding_another_task_and_writes_nothing(tmp_path, monkeypatch, capsys):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "task.toml").write_text("[controller]\nKp = 2.0\n")
    monkeypatch.chdir(tmp_path)
    assert main(["run", str(RESULTS / "best"), "--out", "out", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --out: out/task.toml holds another task"), err
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["task.toml"]
    assert (tmp_path / "out" / "task.toml").read_text() == "[controller]\nKp = 2.0\n"


# --- the commands the documentation shows --------------------------------------------------------


def documented_commands(text: str) -> list[tuple[str, int, int]]:
    """(command, expected exit status, line number) of each command line in the text's ```bash blocks."""
    found, fence, lang = [], None, ""
    for number, line in enumerate(text.splitlines(), 1):
        command = line.strip()
        if fence is None:
            if m := FENCE.match(command):
                fence, lang = m[1], m[2].lower()
            continue
        if set(command) == {"`"} and len(command) >= len(fence):  # the closing fence
            fence = None
            continue
        if lang in ("bash", "sh", "shell", "console") and command.startswith(("youbot-capstone ", "python code/")):
            status = EXIT.search(command)
            found.append((command, int(status[1]) if status else 0, number))
    return found


def test_documented_commands_are_the_bash_lines_with_their_exit_status():
    text = "\n".join([
        "```bash", "pip install -e .", "youbot-capstone run results/best", "python code/run_best.py  # note",
        "youbot-capstone check x --csv y  # exit 1", "```", "```text", "youbot-capstone sweep 100000", "```",
        "````bash", "```", "youbot-capstone replay results/best", "````", "youbot-capstone outside a block",
    ])
    assert documented_commands(text) == [("youbot-capstone run results/best", 0, 3),
                                         ("python code/run_best.py  # note", 0, 4),
                                         ("youbot-capstone check x --csv y  # exit 1", 1, 5),
                                         ("youbot-capstone replay results/best", 0, 12)]


DOCUMENTS = ["README.md", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "docs").glob("*.md"))]


@pytest.mark.parametrize("document", DOCUMENTS)
def test_the_commands_the_documentation_shows_work(tmp_path, document):
    text = (ROOT / document).read_text()
    commands = [(c, status, f"{document} line {n}") for c, status, n in documented_commands(text)]
    if not commands:
        pytest.skip(f"{document} shows no command in a ```bash block")
    repo = repo_copy(tmp_path / "repo")
    failures = run_all(commands, repo, shell_env(tmp_path))
    assert not failures, "\n".join(failures)
