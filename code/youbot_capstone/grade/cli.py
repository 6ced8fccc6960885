"""Command-line glue for ``youbot-capstone grade``: arguments, then grade and print (and write HTML).

Importing this module imports only the standard library (numpy and the grading code load in
``run_grade``), so the main CLI can offer the command and its help cheaply.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path
from typing import Any

__all__ = ["add_grade_arguments", "run_grade", "GRADE_HELP", "parse_tse"]

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2

GRADE_HELP = """\
Grade a capstone submission by the course page's rules: PATH is a folder or a .zip holding README.txt
(or README.pdf), code/ and results/{best,overshoot,newTask}, or one results folder.  For each results
folder, each item is PASS, WARN or FAIL with its figures and reason:

  files          README, CSV, video, X_err data file, plot (pdf/png/jpg/svg), log: which was taken
  Scene 6 rules  check --scene6 with the cube where the CSV takes it: closes, stays closed 63 lines,
                 the fingers reach over the cube, opens later (odometry, speeds, limits reported)
  cube poses     inferred from the CSV ({e} where the gripper closes and opens); best and overshoot
                 must use the default poses (PASS within 1 cm and 5°, WARN within 10 cm and 15°),
                 newTask must differ from them (by more than 10 cm or 15°)
  initial error  {e} at the first line against the page's T_se,initial: at least 0.2 m and 30°
  physics        MuJoCo replay with the default (best, overshoot) or inferred (newTask) poses: the cube
                 lands within 2 cm and 10° of the goal (needs the sim extra; --no-physics skips it);
                 WARN when it no longer arrives with the cube's start moved 5 mm along the
                 gripper's approach or closing axis (4 more replays; --no-margins skips them)
  X_err          |X_err| <= 0.01 counts as converged; best: converged within the first half of the time
                 to the first grasp, overshoot <= 2 % (<= 5 % WARN); overshoot: >= 5 % overshoot, two
                 zero crossings (else WARN), converged before the first grasp; newTask: converged
  README         best/overshoot: names the controller and gains (else WARN); newTask: names the cube's
                 initial and goal poses matching the CSV (within 2 cm and 10°)

Nothing from the submission is run.  A zip is unpacked into a temporary folder with limits (no member
outside it, no links, bounded size and count; encrypted or corrupt archives refused) and removed.

exit status: 0 every item PASS or WARN, 1 some item FAIL, 2 not a submission or bad input
"""


def add_grade_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the grade options to ``parser`` and return it."""
    parser.add_argument("path", metavar="PATH", help="a submission folder or .zip, or one results folder")
    parser.add_argument("--json", action="store_true", help="end with one JSON line holding every item")
    parser.add_argument("--html", metavar="FILE", type=Path, default=None,
                        help="also write a self-contained HTML report (plots inline) to FILE")
    parser.add_argument("--no-physics", action="store_true", help="skip the physics replays (fast)")
    parser.add_argument("--no-margins", action="store_true",
                        help="replay each CSV once only: skip the 5 mm robustness probe (4 more replays a CSV)")
    parser.add_argument("--tse-initial", metavar="NUMBER", nargs="+", default=None,
                        help="T_se,initial as 16 (or 12: the top three rows) numbers, row by row, "
                             "separated by commas or spaces (default: the page's)")
    return parser


def _fail(message: str) -> int:
    from ..errors import safe_text

    print(f"error: {safe_text(message)}", file=sys.stderr, flush=True)
    return EXIT_USAGE


def parse_tse(tokens: list[str]) -> Any:
    """T_se,initial from 16 or 12 numbers (row by row); ValueError (one line) if not a rigid transform.

    Example Input: ``parse_tse(["0,0,1,0", "0,1,0,0", "-1,0,0,0.5"])``
    Output: the page's T_se,initial, shape (4, 4)
    """
    import numpy as np

    cells = [c for tok in tokens for c in re.split(r"[,;\s\[\]]+", tok) if c]
    try:
        vals = [float(c) for c in cells]
    except ValueError:
        raise ValueError("needs 16 (or 12) numbers") from None
    if len(vals) not in (12, 16) or not all(math.isfinite(v) for v in vals):
        raise ValueError(f"needs 16 (or 12) finite numbers, got {len(vals)}")
    T = np.eye(4)
    T[: len(vals) // 4] = np.array(vals).reshape(-1, 4)
    R = T[:3, :3]
    if not np.allclose(T[3], [0, 0, 0, 1]) or not np.allclose(R.T @ R, np.eye(3), atol=1e-6) \
            or np.linalg.det(R) < 0:
        raise ValueError("is not a rigid transform (rotation part orthonormal with det +1, last row 0 0 0 1)")
    return T


def run_grade(args: argparse.Namespace) -> int:
    """Grade ``args.path`` and print the report; 0 no FAIL, 1 a FAIL, 2 bad input (one line)."""
    from .grading import GradeError, grade
    from .report import html_report, json_line, text_report, write_html

    tse = None
    if args.tse_initial is not None:
        try:
            tse = parse_tse(args.tse_initial)
        except ValueError as exc:
            return _fail(f"--tse-initial: {exc}")
    html = args.html
    if html is not None:
        if html.is_dir():
            return _fail(f"--html: {html} is a folder")
        parent = html.parent if str(html.parent) else Path(".")
        if not parent.is_dir():
            return _fail(f"--html: no folder {parent} to write {html.name} into")
    try:
        report = grade(args.path, physics=not args.no_physics, tse_initial=tse, margins=not args.no_margins)
    except GradeError as exc:
        return _fail(str(exc))
    print(text_report(report))
    if html is not None:
        try:
            write_html(html, html_report(report, html))
        except OSError as exc:
            return _fail(f"--html: cannot write {html}: {exc.strerror or exc}")
        from ..errors import safe_text

        print(f"report: {safe_text(html)}")
    if args.json:
        print(json_line(report))
    return report.exit_code


def main(argv: list[str] | None = None) -> int:
    """A stand-alone entry point (``python -m youbot_capstone.grade.cli PATH ...``)."""
    parser = add_grade_arguments(argparse.ArgumentParser(prog="youbot-capstone grade", description=GRADE_HELP,
                                                         formatter_class=argparse.RawDescriptionHelpFormatter))
    return run_grade(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
