"""Command-line glue for ``youbot-capstone replay``: arguments, then replay (and render) one CSV.

Importing this module does not import MuJoCo, so the main CLI can always offer the subcommand; a
missing MuJoCo (or pybullet, with ``--engine bullet``, or libode, with ``--engine ode``) is reported by
``run_replay`` as one line and exit status 2.

Example::

    youbot-capstone replay results/best                      # results/best/youbot.csv
    youbot-capstone replay results/best --json --video results/best/youbot_mujoco.mp4
    youbot-capstone replay results/best --engine bullet --margins
    youbot-capstone replay results/best --engine ode --timestep 0.01
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from pathlib import Path

from ..commandline import OneLineParser, run_guarded
from ..errors import UserError, safe_text
from ..feasibility import MARGIN_REPLAYS, check_replay_work
from ..files import output_target
from ..task import TaskError, load_task, task_path
from .bullet import import_pybullet
from .core import engine_fact
from .isolate import EngineCrashed
from .margins import replay_margins
from .ode_backend import import_ode
from .replay import ENGINES, CsvError, read_csv, replay, validate_configs
from .scene import MissingSimDependency, PhysicsParameters, import_mujoco, substeps_per_line
from .video import import_imageio, render_video

__all__ = ["add_replay_arguments", "run_replay", "main", "CSV_FILE"]

CSV_FILE = "youbot.csv"  #: the CSV a TASK folder holds (``outputs.CSV_NAME``), played without --csv
ENGINE_CHOICES = tuple(ENGINES)  #: --engine's choices, "mujoco" first
#: engine -> the function that loads its package (or library), raising MissingSimDependency with the fix
ENGINE_IMPORTS = {"mujoco": import_mujoco, "bullet": import_pybullet, "ode": import_ode}
EXIT_OK, EXIT_MISSED, EXIT_USAGE = 0, 1, 2


def add_replay_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the replay options to ``parser`` (a subcommand's parser) and return it."""
    parser.add_argument(
        "task", metavar="TASK", help="the task.toml, or a folder holding one (and youbot.csv)"
    )
    parser.add_argument(
        "--csv",
        metavar="FILE",
        type=Path,
        default=None,
        help=f"the CSV to play (default: {CSV_FILE} next to the task file)",
    )
    parser.add_argument(
        "--json", action="store_true", help="end the output with one line of JSON holding the result"
    )
    parser.add_argument(
        "--video", metavar="FILE.mp4", type=Path, default=None, help="also render an MP4 video"
    )
    parser.add_argument(
        "--still",
        metavar="SECONDS:FILE.png",
        default=None,
        help="with --video, also save the frame at that time of the CSV as a PNG (e.g. 9:still.png)",
    )
    parser.add_argument(
        "--engine",
        choices=ENGINE_CHOICES,
        default="mujoco",
        help='the physics engine (default: mujoco); bullet needs pip install -e ".[bullet]", ode the system\'s '
        "libode (apt-get install libode8, brew install ode); videos are MuJoCo's",
    )
    parser.add_argument(
        "--margins",
        action="store_true",
        help="also find, by bisection (~36 replays), how far the cube's start may move along the approach "
        "and the closing axis, and how low the friction may go, before the cube no longer arrives",
    )
    parser.add_argument(
        "--timestep",
        metavar="SECONDS",
        type=float,
        default=None,
        help="physics step: 0.01 s divided by an integer >= 5, for ode >= 1 (default: 0.002; ode 0.005, "
        "CoppeliaSim's ODE step; 0.01 is Scene 6's simulation step)",
    )
    parser.add_argument(
        "--respondable-chassis",
        action="store_true",
        help="the chassis and wheels collide with the cube too (they push it), not Scene 6's ghost chassis",
    )
    return parser


def _fail(message: str) -> int:
    print(f"error: {safe_text(message)}", file=sys.stderr, flush=True)
    return EXIT_USAGE


def run_replay(args: argparse.Namespace) -> int:
    """Replay the CSV of ``args`` (from ``add_replay_arguments``) and print the verdict.

    Returns 0 when the cube ends at the goal, 1 when it does not, 2 on a bad task, CSV, option, a
    missing engine package, or an engine that crashed (one line on stderr each).
    """
    try:
        task = load_task(args.task)
    except TaskError as exc:
        return _fail(str(exc))
    csv_path = args.csv if args.csv is not None else task_path(args.task).parent / CSV_FILE
    try:
        configs = read_csv(csv_path)
    except CsvError as exc:
        return _fail(str(exc))
    timestep = args.timestep if args.timestep is not None else engine_fact(args.engine, "default_timestep")
    try:
        substeps = substeps_per_line(timestep, engine_fact(args.engine, "min_substeps"))
    except ValueError as exc:
        return _fail(f"--timestep: {exc}")
    too_much = check_replay_work(len(configs), substeps, MARGIN_REPLAYS if args.margins else 1)
    if too_much is not None:
        return _fail(f"{csv_path}: {too_much}")
    try:
        configs = validate_configs(configs)
    except CsvError as exc:
        return _fail(f"{csv_path}: {exc}")
    video = args.video
    inputs = {"the task file": task_path(args.task), "the CSV": csv_path}
    if video is not None:
        if video.suffix.lower() != ".mp4":
            return _fail(f"--video: {video} must end in .mp4")
        try:  # a folder, a device, an input, an unwritable or append-only folder: before any work
            output_target(video, "--video", inputs=inputs, create=False)
        except UserError as exc:
            return _fail(str(exc))
    still = None
    if args.still is not None:
        seconds, _, name = args.still.partition(":")
        try:
            still = (float(seconds), Path(name))
        except ValueError:
            return _fail(f"--still: {args.still!r} is not SECONDS:FILE.png")
        if not (math.isfinite(still[0]) and still[0] >= 0.0):
            return _fail(f"--still: the time must be a number of seconds >= 0, not {seconds}")
        if video is None or not name.lower().endswith(".png"):
            return _fail("--still: needs --video and SECONDS:FILE.png")
        try:
            output_target(still[1], "--still", inputs={**inputs, "the --video file": video}, create=False)
        except UserError as exc:
            return _fail(str(exc))
        if os.path.abspath(still[1]) == os.path.abspath(video):
            return _fail("--still: the same file as --video")
    if args.engine != "mujoco":
        if video is not None:
            return _fail(f"--video: videos are rendered by MuJoCo only, not with --engine {args.engine}")
        if getattr(args, "respondable_chassis", False):
            return _fail(f"--respondable-chassis: MuJoCo only, not with --engine {args.engine}")
        if getattr(task, "obstacles", ()):
            return _fail(f"--engine: {args.engine} does not model obstacles yet; replay this task with mujoco")
    try:
        ENGINE_IMPORTS[args.engine]()
        if video is not None:
            import_imageio()
    except MissingSimDependency as exc:
        return _fail(str(exc))

    params = PhysicsParameters(respondable_chassis=True) if getattr(args, "respondable_chassis", False) else None
    try:  # files.OutputError (one line) for every OSError of writing the video or the still
        if video is None:
            result = replay(task, configs, engine=args.engine, timestep=timestep, params=params)
        else:
            result = render_video(task, configs, video, timestep=timestep, progress=True, still=still,
                                  params=params)
    except EngineCrashed as exc:
        return _fail(f"--engine {args.engine}: the engine crashed on this CSV: {exc}")
    except UserError as exc:
        return _fail(str(exc))

    print(
        f"replay: {safe_text(csv_path)} ({result.lines} lines, {result.duration_s:.2f} s) on {task.source}, "
        f"{result.engine}, timestep {1000 * result.timestep_s:g} ms, {result.wall_time_s:.2f} s"
    )
    for line in result.summary():
        print(line)
    if video is not None:
        print(f"video: {safe_text(video)}")
    margins = None
    if args.margins:
        def progress(step: str) -> None:  # a live line on a terminal only (the search takes ~36 replays)
            print(f"\rmargins: {step:60.60s}", end="", file=sys.stderr, flush=True)

        try:
            margins = replay_margins(
                task, configs, engine=args.engine, timestep=timestep, params=params, nominal=result,
                progress=progress if sys.stderr.isatty() else None,
            )
        except EngineCrashed as exc:
            return _fail(f"--margins: the {args.engine} engine crashed on a shifted replay: {exc}")
        if sys.stderr.isatty():
            print(file=sys.stderr)
        for line in margins.table():
            print(line)
    if args.json:
        record = result.to_dict()
        if margins is not None:
            record["margins"] = margins.to_dict()
        print(json.dumps(record, allow_nan=False))
    return EXIT_OK if result.success else EXIT_MISSED


def main(argv: list[str] | None = None) -> int:
    """A stand-alone entry point (``python -m youbot_capstone.physics.cli TASK ...``): exactly
    ``youbot-capstone replay TASK ...``'s options, one-line usage errors and exit statuses."""
    parser = OneLineParser(prog="youbot-capstone replay", add_arguments=add_replay_arguments,
                           description="Replay a CSV in the physics stand-in for CoppeliaSim Scene 6 "
                           "(the same as youbot-capstone replay; its --help says more).")
    try:
        args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    return run_guarded(run_replay, args)


if __name__ == "__main__":
    raise SystemExit(main())
