"""Runscript for results/throw: pick the cube and throw it at a target (results/throw/task.toml).

Usage (from the repository root, after `pip install -e ".[sim]"`)::

    python code/run_throw.py              # writes youbot.csv, Xerr.csv, Xerr.pdf, log.txt, README.txt
                                          # into results/throw (README.txt with the replay's landing)
    python code/run_throw.py --out DIR    # ... into DIR instead

It is the same as `youbot-capstone run results/throw`; the inputs (cube start, throw target, robot
start, gains) are in results/throw/task.toml.  The video: `youbot-capstone replay results/throw
--video results/throw/youbot.mp4 --still 18.25:results/throw/youbot_still.png`.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from youbot_capstone.cli import main as cli_main

FOLDER = Path(__file__).resolve().parent.parent / "results" / "throw"  # task.toml lives here


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", metavar="DIR", help="output folder (default: results/throw)")
    args = parser.parse_args(argv)
    from youbot_capstone.physics.scene import MissingSimDependency, import_mujoco

    try:  # README.txt and log.txt hold the replay's landing: without MuJoCo they could not be these results
        import_mujoco()
    except MissingSimDependency as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    task = os.path.relpath(FOLDER) if FOLDER.is_relative_to(Path.cwd()) else str(FOLDER)
    return cli_main(["run", task] + (["--out", args.out] if args.out else []))


if __name__ == "__main__":
    sys.exit(main())
