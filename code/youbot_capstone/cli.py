"""The ``youbot-capstone`` command: run, check, replay, drive, reference, grade, sweep.

Every option of every command: docs/cli.md.

``main(argv) -> int`` is the entry point.  Errors a user can cause print one line on stderr,
``error: <field>: <problem>``, and exit with status 2; nothing in the output folder changes.
That includes argparse's errors (an unknown option, ``--timestep abc``): one line, no usage block.
``youbot-capstone`` with no arguments prints the help on stdout and exits 2.  Every message goes
through ``errors.safe_text``, so user text (a path, a TOML key) can never break it over lines.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import shlex
import sys
import textwrap
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from . import __version__
from .commandline import EXIT_USAGE, UsageError, run_guarded
from .commandline import OneLineParser as _Parser
from .commandline import fail as _fail
from .errors import UserError, folder_problem, is_dir, safe_text

EXIT_OK, EXIT_WRONG = 0, 1
MAX_JOBS = 256  # sweep worker processes: more than any machine here has cores, fewer than a fork bomb


# --- run ---------------------------------------------------------------------------------------

RUN_HELP = """\
Plan the eight-segment reference for TASK, simulate the youBot tracking it with feedforward + PI
control, and write into DIR (default: the task's folder):

  youbot.csv   the CoppeliaSim Scene 6 CSV: 13 values a line (φ, x, y, J1..J5, W1..W4, gripper),
               one line per 0.01 s, no header
  Xerr.csv     X_err (ωx, ωy, ωz, vx, vy, vz) for each CSV line, no header
  Xerr.pdf     the six components of X_err against time, gripper events marked (and Xerr.png)
  log.txt      how the program was called, its inputs, gains and what it did
  README.txt   controller, gains, cube poses, initial error and what the run shows

Every file is written to a temporary name and renamed into place, so a crash or Ctrl-C never leaves
a half-written file and earlier outputs survive until the new ones are complete.  An output that is
already a character device or a FIFO (a link to /dev/null, a named pipe) is written into in place,
never replaced; one that is the task file itself is refused.  The run ends with
the kinematic check of its own CSV (see `youbot-capstone check --help`).  On Linux the plot is drawn
by a second process that imports matplotlib while this one simulates (the same files, sooner);
YOUBOT_CAPSTONE_PLOT_PROCESS=0 in the environment draws it in this process.

exit status: 0 the CSV is right, 1 the program's own CSV failed the check, 2 bad input
"""


def _output_dir(task_arg: str, out: str | None) -> Path:
    if out is not None:
        if not out.strip():
            raise UsageError("--out: the folder name is empty (write --out . for the current folder)")
        return Path(out)
    p = Path(task_arg)
    return p if is_dir(p) else p.parent


def _display(path: Path) -> str:
    """A folder as the user would type it: relative to the working directory when inside it."""
    absolute = path.resolve()
    try:
        return str(absolute.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(absolute)


#: The files ``run`` writes into its folder (``outputs.render_outputs``'s names).
RUN_FILES = ("youbot.csv", "Xerr.csv", "Xerr.pdf", "Xerr.png", "log.txt", "README.txt")


def _check_outputs(folder: Path, names: Sequence[str], inputs: dict[str, Any], option: str = "--out") -> None:
    """Each output ``folder/name`` can be written and is none of ``inputs`` (``files.output_target``)."""
    from .files import output_target

    for name in names:
        output_target(folder / name, option, inputs=inputs)


def _check_dir(path: Path) -> None:
    """Fail early (before any work) if ``path`` cannot become an output folder; creates nothing."""
    problem = folder_problem(path)
    if problem is not None:
        raise UsageError(f"--out: {problem}")


def _prepare_dir(path: Path) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out: cannot create the folder {path}: {exc.strerror or exc}") from None
    problem = folder_problem(path, create=False)
    if problem is not None:
        raise UsageError(f"--out: {problem}")


def cmd_run(args: argparse.Namespace) -> int:
    import numpy as np

    from .check import check_csv
    from .csv_io import csv_text
    from .outputs import render_outputs, write_files
    from .plot_process import PlotProcess
    from .simulation import simulate
    from .task import TaskError, load_task, task_path

    try:
        task = load_task(args.task)
    except TaskError as exc:
        return _fail(str(exc))
    try:
        out = _output_dir(args.task, args.out)
        _check_dir(out)
        shown_task, task_copy = _task_in_outputs(task_path(args.task), task.text, out)
        _check_outputs(out, RUN_FILES, {"the task file": task_path(args.task)})
    except UserError as exc:
        return _fail(str(exc))
    say = (lambda *a: None) if args.quiet else (lambda *a: print(*a, flush=True))
    command = "youbot-capstone run " + " ".join(shlex.quote(a) for a in args.argv)
    say("Generating animation csv file.")
    # the plot's process imports matplotlib meanwhile (plot_process: None where that does not pay)
    with PlotProcess.start() or contextlib.nullcontext() as plotter:
        t0 = time.perf_counter()
        try:
            result = simulate(task)  # planning can still refuse the task (e.g. an unreachable pitch)
        except UserError as exc:  # TaskError, PlanningError (which carries its own exit status)
            return _fail(str(exc), exc.exit_status)
        t_sim = time.perf_counter() - t0
        # Check the CSV as it is written (8 decimals), not the unrounded simulation.
        csv = csv_text(result.configs)
        written = np.array([*map(float, csv.replace("\n", ",").split(",")[:-1])]).reshape(-1, 13)
        verdict = check_csv(task, written)
        physics = _throw_replay(task, written)
        say("Writing error plot data.")
        files = render_outputs(result, verdict, command=command, folder=_display(out), physics=physics, csv=csv,
                               plotter=plotter, task_arg=shown_task)
        files.update(task_copy)
    try:
        paths = write_files(out, files, "--out")  # creates DIR (removed again if writing fails)
    except UserError as exc:  # files.OutputError: every OSError of writing, naming --out
        return _fail(str(exc))
    say(
        f"  {len(result.configs)} lines; control loop {result.elapsed * 1e3:.0f} ms "
        f"({result.elapsed / max(1, len(result.reference) - 1) * 1e6:.1f} µs per step); "
        f"simulation {t_sim:.2f} s"
    )
    say(f"  wrote {', '.join(safe_text(p.name) for p in paths)} to {safe_text(out)}")
    say(verdict.summary())
    say("Done.")
    return EXIT_OK if verdict.ok else EXIT_WRONG


def _task_in_outputs(task_file: Path, text: str, out: Path) -> tuple[str, dict[str, bytes]]:
    """The TASK that README.txt's commands name, and the task file to write beside the outputs.

    Outputs in the task file's own folder: its commands name that folder (or the file, if it is not
    called task.toml), and nothing more is written.  Outputs elsewhere (``--out DIR``): DIR gets the
    task.toml they were made from, so that DIR, like a results folder, reproduces and replays on its
    own; a DIR/task.toml holding another task is refused (it is the user's, not an output)."""
    from .task import TASK_FILE

    try:
        home = out.exists() and os.path.samefile(out, task_file.parent)
    except OSError:
        home = False
    if home:
        return _display(out if task_file.name == TASK_FILE else task_file), {}
    data, there = text.encode(), out / TASK_FILE
    held: bytes | None = None  # what DIR/task.toml holds (None: nothing; b"" anything not a readable file)
    if there.is_symlink() or there.exists():
        try:
            held = there.read_bytes() if there.is_file() and there.stat().st_size <= len(data) else b""
        except OSError:
            held = b""
    if held == data:
        return _display(out), {}
    if held is not None:
        raise UsageError(f"--out: {safe_text(str(there))} holds another task (a run writes the task.toml of its "
                         "outputs there): choose another folder, or remove that file")
    return _display(out), {TASK_FILE: data}


def _throw_replay(task, configs) -> tuple[object | None, str | None]:
    """A throw's outcome is physical: replay it (if the sim extra is installed) for README.txt and log.txt."""
    if task.throw_target is None:
        return None, None
    from .physics.scene import MissingSimDependency, import_mujoco

    try:
        import_mujoco()
    except MissingSimDependency as exc:
        return None, str(exc)
    from .physics.replay import replay

    return replay(task, configs), None


# --- check -------------------------------------------------------------------------------------

CHECK_HELP = """\
The kinematic verdict on a CSV for TASK, without physics.  Two rule sets, kept apart:

this project's planning rules (the default), every one required:
{project}
  and wheel and joint speeds within the task's limits, joints within its joint limits, no line with
  the arm in the chassis or itself (capsule model), no gripper change after the release.

--scene6: only what CoppeliaSim Scene 6 and the course page judge (its joint limits are off and the
arm may pass through the chassis).  Required: 13 numbers a line; the gripper closes and later opens
(each change is reported with its line and time);
{scene6}
  Reported, not judged: the first line against robot.initial, odometry, speeds, joint limits, {{e}}'s
  stillness during the holds, the carried cube's lowest corner, its height and tilt at the open.
  The physics replay (youbot-capstone replay: MuJoCo by default, --engine bullet or ode) stays the judge of
  whether the cube arrives.

With --json the last line of stdout is one JSON object: "ok", "rules", "problems", "criteria" (each
criterion's name, verdict pass/fail/reported, figure, limit, unit, message) and every figure.

exit status: 0 right, 1 wrong, 2 bad input (missing or malformed task or CSV)
"""


def check_help() -> str:
    """CHECK_HELP with each rule set's thresholds written from the check's own tables."""
    from .check import thresholds_text

    def rows(rules: str) -> str:
        return "\n".join(textwrap.fill(t, 100, initial_indent="  - ", subsequent_indent="    ")
                         for t in thresholds_text(rules))

    return CHECK_HELP.format(project=rows("project"), scene6=rows("scene6"))


def cmd_check(args: argparse.Namespace) -> int:
    from .check import check_csv
    from .csv_io import CSVError, read_csv
    from .outputs import CSV_NAME
    from .task import TaskError, load_task, task_path

    try:
        task = load_task(args.task)
    except TaskError as exc:
        return _fail(str(exc))
    if args.csv is not None and not args.csv.strip():
        return _fail("--csv: the file name is empty")
    csv = Path(args.csv) if args.csv else task_path(args.task).parent / CSV_NAME
    try:
        configs = read_csv(csv)
    except CSVError as exc:
        return _fail(str(exc))
    verdict = check_csv(task, configs, rules="scene6" if args.scene6 else "project")
    print(verdict.summary())
    if args.json:
        print(json.dumps(verdict.to_dict(), sort_keys=True, allow_nan=False))
    return EXIT_OK if verdict.ok else EXIT_WRONG


# --- replay (physics extra) --------------------------------------------------------------------

REPLAY_HELP = """\
Replay a CSV in the MuJoCo stand-in for CoppeliaSim Scene 6 (contact physics for the fingers, the
cube and the floor; every other joint follows the CSV exactly) and say where the cube ended.  The
cube starts at TASK's cube.initial; success means it rests on the floor within 2 cm and 10° of
cube.goal.  --video renders the replay to an MP4 (offscreen; set MUJOCO_GL=egl on a headless machine),
written atomically (or copied into a character device or FIFO in place); neither --video nor --still
may be the task file or the CSV.
--engine bullet replays in PyBullet instead (a second, independently built model), --engine ode in
the Open Dynamics Engine, Scene 6's default engine, with CoppeliaSim's ODE defaults (a 5 ms step;
--timestep 0.01 is Scene 6's simulation step); --margins also finds how far the cube's start may
move, and the friction drop, before the cube no longer arrives.  docs/engines.md compares the three.

Needs the optional extra:  pip install -e ".[sim]"  (for --engine bullet: ".[bullet]"; for --engine
ode the system's ODE library: apt-get install libode8, or brew install ode)

exit status: 0 the cube ended at the goal, 1 it did not, 2 bad input
"""


def cmd_replay(args: argparse.Namespace) -> int:
    from .physics.cli import run_replay

    return int(run_replay(args))  # it reports a missing MuJoCo itself, in one line


def _replay_arguments(parser: argparse.ArgumentParser) -> None:
    from .physics.cli import add_replay_arguments  # imports no MuJoCo: --help works without the extra

    add_replay_arguments(parser)


# --- grade -------------------------------------------------------------------------------------


def cmd_grade(args: argparse.Namespace) -> int:
    from .grade.cli import run_grade

    return int(run_grade(args))


def _grade_arguments(parser: argparse.ArgumentParser) -> None:
    from .grade.cli import add_grade_arguments  # stdlib only: the grading code loads when it runs

    add_grade_arguments(parser)


# --- sweep -------------------------------------------------------------------------------------

SWEEP_HELP = """\
Run N random tasks from the envelope the program must handle (cube start and goal 0.4-2.5 m from the
robot, any yaw; the robot at any heading within 0.3 m of the origin, the arm in J1, J5 ∈ [-0.5, 0.5],
J2 ∈ [-0.4, 0.4], J3, J4 ∈ [-1.2, -0.3]) and check each CSV; with --physics also replay each in
MuJoCo.  With --throw each task throws the cube at a random target within 2.5 m of its start instead
of placing it (replayed, also at a 1 ms step).  Prints a progress bar, the success rate, the worst
figures, and the task file of every failure (written to DIR/failures).

Each task is a pure function of (seed, index): task i of a seed is the same whatever N, --jobs or the
machine.  --scheduler ADDRESS runs the tasks on a Dask distributed cluster instead of local processes
(start one with `dask scheduler` and `dask worker ADDRESS` on each machine, in an environment with
this package installed; needs the cluster extra): the summary, the failure files and the exit status
are the same as a local run of the same seed.  ADDRESS is tcp://host:port (or host:port); it is
checked before anything connects, and a scheduler that does not answer with Dask's handshake within
5 s (twice that in all) is an error.  N is at most 1,000,000, --obstacles at most 64.  With --out DIR:
DIR/sweep.txt (the report without timings), DIR/tasks.jsonl (every task's figures, one JSON line each,
in task order), DIR/failures/.

exit status: 0 every task succeeded, 1 some failed, 2 bad input (or an unreachable scheduler)
"""


def cmd_sweep(args: argparse.Namespace) -> int:
    from .feasibility import MAX_OBSTACLES
    from .sweep import MAX_SEED, MAX_TASKS, SchedulerError, SweepOptions, parse_address, run_sweep

    # every option first (nothing created, nothing connected), then the scheduler, then --out
    if not 1 <= args.n <= MAX_TASKS:
        return _fail(f"N: must be a number of tasks from 1 to {MAX_TASKS:,}")
    if args.seed < 0:
        return _fail("--seed: must be >= 0")
    if args.seed > MAX_SEED:
        return _fail(f"--seed: must be at most {MAX_SEED} (2**63 - 1)")
    if not 1 <= args.jobs <= MAX_JOBS:
        return _fail(f"--jobs: must be from 1 to {MAX_JOBS}")
    if not 0 <= args.obstacles <= MAX_OBSTACLES:
        return _fail(f"--obstacles: must be from 0 to {MAX_OBSTACLES}")
    if args.engine != "mujoco" and not (args.physics or args.throw):
        return _fail(f"--engine: {args.engine} replays only with --physics (add --physics, or drop --engine)")
    if args.obstacles and args.physics and args.engine != "mujoco":
        return _fail(f"--engine: {args.engine} does not model obstacles yet; use --engine mujoco with --obstacles")
    if args.throw and args.engine != "mujoco":
        return _fail("--engine: throw tasks are replayed in MuJoCo only; drop --engine with --throw")
    if args.out is not None and not args.out.strip():
        return _fail("--out: the folder name is empty (write --out . for the current folder)")
    if args.scheduler is not None:
        try:
            parse_address(args.scheduler)
        except SchedulerError as exc:
            return _fail(str(exc))
    if args.physics or args.throw:
        from .physics.agreement import engines_of
        from .physics.cli import ENGINE_IMPORTS
        from .physics.scene import MissingSimDependency

        try:
            for engine in engines_of(args.engine):
                ENGINE_IMPORTS[engine]()
        except MissingSimDependency as exc:
            return _fail(str(exc))
    if args.obstacles:
        from .obstacles.planner import MissingPlanDependency, import_ompl

        try:
            import_ompl()
        except MissingPlanDependency as exc:
            return _fail(str(exc))
    out = Path(args.out) if args.out else None
    if out is not None:
        try:
            _check_dir(out)
            _check_outputs(out, ("sweep.txt", "tasks.jsonl"), {})
        except UserError as exc:
            return _fail(str(exc))
    if args.scheduler is not None:
        from .sweep import connect

        try:  # reach the scheduler before any work (and before creating --out)
            connect(args.scheduler).close()
        except SchedulerError as exc:
            return _fail(str(exc))
    from .files import make_parents, remove_created

    created = []
    try:
        if out is not None:
            created = make_parents(out, "--out")
        status = run_sweep(args.n, seed=args.seed, jobs=args.jobs, out=out, progress=not args.quiet,
                           scheduler=args.scheduler,
                           options=SweepOptions(physics=args.physics or args.throw, obstacles=args.obstacles,
                                                throw=args.throw, engine=args.engine))
        created = []
        return status
    except SchedulerError as exc:
        return _fail(str(exc))
    finally:
        remove_created(created)  # a sweep that ended early leaves no folder it made


# --- milestones ----------------------------------------------------------------------------------

DRIVE_HELP = """\
Milestone 1: drive the youBot with constant controls through next_state for --seconds (default 1)
and write the Scene 6 CSV to FILE: 13 values a line (φ, x, y, J1..J5, W1..W4, gripper = 0), one line
per 0.01 s, the start as line 1.  --sample gives the page's wheel controls (forward: u = (10, 10, 10,
10), sideways: (-10, 10, -10, 10), spin: (-10, 10, 10, -10)) with arm speeds θ̇ = (0.2, -0.2, -0.3,
-0.4, 0.5) rad/s; --controls gives all nine (u1..u4, θ̇1..θ̇5) yourself.  --max-speed is next_state's
limit (the page's second test: 5 halves each motion).  The last line printed names the chassis's
final (φ, x, y).  Load FILE into Scene 6 (CSV Mobile Manipulation youBot) with "Play File".
FILE is written atomically (missing folders are created); FILE may also be a character device or a
FIFO (--out /dev/stdout, --out /dev/null, a named pipe with a reader): written into in place, as Unix
tools do, never replaced.

exit status: 0 written, 2 bad input
"""

REFERENCE_HELP = """\
Milestone 2: the reference trajectory of TASK's end-effector — the eight segments, exactly the rows
the control loop tracks (with trajectory.k > 1, all k·100 rows per second) — as the CSV that Scene 8
animates: r11, r12, r13, r21, r22, r23, r31, r32, r33, px, py, pz, gripper a line.  Written to FILE
(default: reference.csv beside the task file) atomically, or into FILE in place if it is a character
device or a FIFO (--out /dev/stdout); FILE may not be the task file.

exit status: 0 written, 2 bad input
"""


def _check_one(out: str, inputs: dict[str, Any] | None = None) -> None:
    """Before any work: FILE (``--out``) can be written, and is none of ``inputs``."""
    from .files import output_target

    if is_dir(Path(out)):
        raise UsageError(f"--out: {out} is a folder, not a file name")
    output_target(out, "--out", inputs=inputs)


def _write_one(out: str, text: str, inputs: dict[str, Any] | None = None) -> None:
    """Write FILE through ``files.write_bytes``: atomically, missing folders created (and removed
    again if writing fails), a device or FIFO written in place; ``OutputError`` naming --out."""
    from .files import write_bytes

    _check_one(out, inputs)
    write_bytes(out, text.encode(), "--out", inputs=inputs)


def cmd_drive(args: argparse.Namespace) -> int:
    import math

    import numpy as np

    from .milestones import drive, drive_text, sample_controls

    if (args.sample is None) == (args.controls is None):
        return _fail("--sample / --controls: give exactly one of them")
    controls = sample_controls(args.sample) if args.sample else np.array(args.controls, dtype=float)
    if not np.all(np.isfinite(controls)) or np.abs(controls).max() > 1e4:
        return _fail("--controls: nine finite speeds of at most 1e4 rad/s")
    if not (math.isfinite(args.seconds) and 0.0 < args.seconds <= 600.0):
        return _fail("--seconds: must be more than 0 and at most 600")
    if args.max_speed is not None and not (math.isfinite(args.max_speed) and args.max_speed > 0):
        return _fail("--max-speed: must be a positive number of rad/s")
    try:
        _check_one(args.out)
    except UserError as exc:
        return _fail(str(exc))
    if round(args.seconds / 0.01) < 1:  # one line is no motion: check and replay refuse it
        return _fail("--seconds: at least 0.01 (one step of 0.01 s, two CSV lines)")
    start = np.zeros(12) if args.start is None else np.array(args.start, dtype=float)
    if len(start) not in (12, 13):
        return _fail(f"--start: needs 12 or 13 values (φ, x, y, J1..J5, W1..W4[, gripper]), got {len(start)}")
    if len(start) == 13:
        if start[12] != 0.0:
            return _fail("--start: the 13th value (gripper) must be 0 for Milestone 1")
        start = start[:12]
    if not np.all(np.isfinite(start)) or np.abs(start).max() > 1e3:
        return _fail("--start: 12 (or 13) finite values of at most 1e3")
    rows = drive(start, controls, args.seconds, args.max_speed)
    try:
        _write_one(args.out, drive_text(rows))
    except UserError as exc:
        return _fail(str(exc))
    phi, x, y = rows[-1, :3]
    print(f"wrote {len(rows)} lines to {safe_text(args.out)}")
    print(f"chassis final (φ, x, y) = ({phi:.4f} rad, {x:.4f} m, {y:.4f} m)")
    return EXIT_OK


def cmd_reference(args: argparse.Namespace) -> int:
    from .milestones import reference_text
    from .simulation import reference_of
    from .task import load_task, task_path

    if args.out is not None and not args.out.strip():
        return _fail("--out: the file name is empty")
    out = args.out if args.out is not None else str(task_path(args.task).parent / "reference.csv")
    inputs = {"the task file": task_path(args.task)}
    try:
        task = load_task(args.task)
        _check_one(out, inputs)
        reference = reference_of(task)
        _write_one(out, reference_text(reference), inputs)
    except UserError as exc:  # a PlanningError carries its own exit status
        return _fail(str(exc), exc.exit_status)
    print(f"wrote {len(reference)} reference rows ({(len(reference) - 1) * 0.01 / task.k:.2f} s, k = {task.k}) "
          f"to {safe_text(out)}")
    return EXIT_OK


# --- parser ------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="youbot-capstone",
        description="The Modern Robotics capstone, mobile manipulation with the KUKA youBot: plan, "
        "simulate and control, write CoppeliaSim Scene 6 CSVs, and check them.",
        epilog="Each command has its own --help.  TASK is a task.toml or a folder holding one; "
        "see docs/task-file.md for every task-file key.",
    )
    parser.add_argument("--version", action="version", version=f"youbot-capstone {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("run", help="plan, simulate and write the CSV, X_err, plot and log",
                       description=RUN_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task", metavar="TASK", help="a task.toml, or a folder holding one")
    p.add_argument("--out", metavar="DIR", help="output folder (default: the task's folder); created if needed")
    p.add_argument("--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("check", help="kinematic verdict on a CSV (no physics)",
                       description=check_help(), formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task", metavar="TASK", help="a task.toml, or a folder holding one")
    p.add_argument("--csv", metavar="FILE", help="the CSV to check (default: youbot.csv beside the task)")
    p.add_argument("--json", action="store_true", help="end with one JSON line of every figure")
    p.add_argument("--scene6", action="store_true",
                   help="judge by Scene 6's rules (the cube's fate), not this project's planning rules")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("replay", help="replay a CSV in the MuJoCo Scene 6 stand-in [sim extra]",
                       description=REPLAY_HELP, formatter_class=argparse.RawDescriptionHelpFormatter,
                       add_arguments=_replay_arguments)  # the physics package loads only for `replay`
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("drive", help="Milestone 1: constant controls through next_state, a Scene 6 CSV",
                       description=DRIVE_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sample", choices=("forward", "sideways", "spin"), help="one of the page's sample controls")
    p.add_argument("--controls", type=float, nargs=9, metavar="V", help="u1 u2 u3 u4 θ̇1 θ̇2 θ̇3 θ̇4 θ̇5 [rad/s]")
    p.add_argument("--seconds", type=float, default=1.0, help="duration (default 1)")
    p.add_argument("--max-speed", type=float, default=None, help="speed limit of every wheel and joint [rad/s]")
    p.add_argument("--start", type=float, nargs="+", metavar="V", help="the first line: 12 or 13 values")
    p.add_argument("--out", required=True, metavar="FILE", help="the CSV to write")
    p.set_defaults(func=cmd_drive)

    p = sub.add_parser("reference", help="Milestone 2: the reference trajectory as the CSV Scene 8 plays",
                       description=REFERENCE_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("task", metavar="TASK", help="a task.toml, or a folder holding one")
    p.add_argument("--out", metavar="FILE", help="the CSV to write (default: reference.csv beside the task)")
    p.set_defaults(func=cmd_reference)

    from .grade.cli import GRADE_HELP  # grade/cli.py imports only the standard library

    p = sub.add_parser("grade", help="grade a submission (folder or .zip) by the course page's rules",
                       description=GRADE_HELP, formatter_class=argparse.RawDescriptionHelpFormatter,
                       add_arguments=_grade_arguments)
    p.set_defaults(func=cmd_grade)

    p = sub.add_parser("sweep", help="run and check N random tasks from the envelope",
                       description=SWEEP_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("n", metavar="N", type=int, help="number of random tasks")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0): the same seed, the same tasks")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="worker processes (default: all cores)")
    p.add_argument("--physics", action="store_true", help="also replay each CSV in MuJoCo [sim extra]")
    p.add_argument("--throw", action="store_true",
                   help="throw tasks: random targets in the throw envelope, each replayed (landing error "
                        "median / 90th percentile / worst, success rate, shift at a 1 ms step) [sim extra]")
    p.add_argument("--engine", choices=("mujoco", "bullet", "ode", "both", "all"), default="mujoco",
                   help="with --physics: the engine; both (MuJoCo and Bullet) or all (and ODE): verdicts "
                        "compared [bullet extra; ode: the system's libode]")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="run the tasks on a Dask distributed cluster, e.g. tcp://scheduler-host:8786 [cluster extra]")
    p.add_argument("--obstacles", type=int, default=0, metavar="K",
                   help="add K random boxes and cylinders to each task (planned with OMPL) [plan extra]")
    p.add_argument("--out", metavar="DIR",
                   help="write the report, per-task figures (tasks.jsonl) and failing task files here")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if args.command is None:  # documented: no command prints the help on stdout and exits 2
        parser.print_help()
        return EXIT_USAGE
    args.argv = argv[1:]
    return run_guarded(args.func, args)


if __name__ == "__main__":
    raise SystemExit(main())
