"""Runscript for results/obstacles: the default cube poses with obstacles on the floor.

Usage (from the repository root, after `pip install -e ".[plan]"`)::

    python code/run_obstacles.py              # writes youbot.csv, Xerr.csv, Xerr.pdf, log.txt, README.txt
                                             # and top_view.png into results/obstacles
    python code/run_obstacles.py --out DIR    # ... into DIR instead

It is `youbot-capstone run results/obstacles` plus a top view of the obstacles, the planned chassis
paths of segments 1 and 5 and the chassis path of the CSV (top_view.png).  The inputs (the two walls,
the clearance, the planner's seed) are in results/obstacles/task.toml.
"""

from __future__ import annotations

import argparse
import io
import os
import sys
from pathlib import Path

from youbot_capstone import files
from youbot_capstone.cli import main as cli_main

FOLDER = Path(__file__).resolve().parent.parent / "results" / "obstacles"  # task.toml lives here
TOP_VIEW = "top_view.png"


def write_top_view(task_folder: Path, out: Path) -> Path:
    """Plan the task again (deterministic: the same plan) and draw it with the written CSV."""
    from youbot_capstone.csv_io import read_csv
    from youbot_capstone.obstacles.figure import top_view_figure
    from youbot_capstone.planning import plan_task
    from youbot_capstone.task import load_task

    task = load_task(task_folder)
    fig = top_view_figure(task, read_csv(out / "youbot.csv"), plan_task(task))
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", metadata={"Software": None})
    return files.write_bytes(out / TOP_VIEW, buffer.getvalue(), "--out")  # atomically, like every other output


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", metavar="DIR", help="output folder (default: results/obstacles)")
    args = parser.parse_args(argv)
    task = os.path.relpath(FOLDER) if FOLDER.is_relative_to(Path.cwd()) else str(FOLDER)
    status = cli_main(["run", task] + (["--out", args.out] if args.out else []))
    if status == 0:
        path = write_top_view(FOLDER, Path(args.out) if args.out else FOLDER)
        print(f"  wrote {path.name}")
    return status


if __name__ == "__main__":
    sys.exit(main())
