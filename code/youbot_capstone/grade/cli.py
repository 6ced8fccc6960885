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

__all__ = ["add_grade_arguments", "run_grade", "GRADE_HELP", "parse_tse", "default_jobs"]

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
MAX_TSE_DISTANCE = 20.0  #: [m] |x|, |y|, |z| of --tse-initial's translation: task.MAX_DISTANCE, the floor's size

GRADE_HELP = """\
Grade a capstone submission by the course page's rules, as a careful reviewer would.  PATH is a
folder or a .zip holding README.txt (or .pdf), code/ and results/{best,overshoot,newTask} (also
result/, Results/, new_task, "new task", a wrapping folder, role folders split into variants), one
results folder, or a folder of many submissions (one line each and a summary table).  Files are
given roles by content (a 13-column CSV, a 6/7-column X_err table, a Milestone-2 reference is not the
CSV).  For each results folder, each item is PASS, WARN or FAIL with its figures and reason:

  files          README, CSV, video, X_err data, plot, log: which was taken (unreadable ones named)
  Scene 6 rules  check --scene6 with the cube where the CSV takes and puts it; a CSV cut short
                 (trailing zero lines, a 0.1 m jump in one line, an opening it never finishes) fails
  cube poses     inferred from the CSV; best and overshoot: the default poses (PASS within 1 cm
                 and 5°, WARN within 10 cm and 15°), newTask: other poses; the cube put down flat
  initial error  >= 0.2 m and 30° from the reference's first pose: X_err's first row decides (the
                 CSV's first line against T_se,initial without one); the witness is named
  physics        the replay (--engine, default MuJoCo) with the default or inferred poses: PASS the
                 cube on the goal (centre inside its 5 cm outline, <= 10°), WARN on its edge (< 50
                 mm, <= 20°), FAIL beside it; then the 5 mm margin probe (4 replays; --no-margins)
  X_err          |X_err| <= 0.01 converged; overshoot on the transient, relative to the initial
                 |X_err| (row 0 set aside when unlike the next); best: <= 2 % (5 % WARN),
                 converged partway; overshoot: >= 5 %, two zero crossings; newTask: converged
  README         best/overshoot: controller and gains; newTask: the cube's poses the CSV shows
                 (PDF through pypdf, the grade extra); text that is not words: read it by hand

Rules and thresholds in full: docs/grading.md.  Nothing from the submission is run.  A zip is
unpacked into a temporary folder with limits and removed.  The replays run in --jobs processes or on
the Dask cluster at --scheduler.

exit status: 0 every item PASS or WARN, 1 some item FAIL, 2 not a submission or bad input
"""


def add_grade_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the grade options to ``parser`` and return it."""
    parser.add_argument("path", metavar="PATH", help="a submission folder or .zip, one results folder, or a folder "
                        "of many submissions (zips or folders: one line each, a summary table)")
    parser.add_argument("--json", action="store_true", help="end with one JSON line holding every item "
                        "(on exit 2 too: {\"error\": ...})")
    parser.add_argument("--html", metavar="FILE", type=Path, default=None,
                        help="also write a self-contained HTML report (plots inline) to FILE (atomically; into a "
                             "character device or FIFO in place; never over the submission)")
    parser.add_argument("--no-physics", action="store_true", help="skip the physics replays (fast)")
    parser.add_argument("--no-margins", action="store_true",
                        help="replay each CSV once only: skip the 5 mm robustness probe (4 more replays a CSV)")
    parser.add_argument("--engine", default="mujoco", metavar="ENGINE",
                        help="the physics engine that judges (default mujoco; others as replay --engine offers)")
    parser.add_argument("--jobs", "-j", type=int, default=None, metavar="J",
                        help="run the replays in J local processes (default: the idle CPUs, 1 to 4)")
    parser.add_argument("--scheduler", metavar="ADDRESS", default=None,
                        help="run the replays on the Dask cluster at ADDRESS (tcp://host:port), as sweep does")
    parser.add_argument("--tse-initial", metavar="NUMBER", nargs="+", default=None,
                        help="T_se,initial as 16 (or 12: the top three rows) numbers, row by row, "
                             "separated by commas or spaces (default: the page's)")
    return parser


def _fail(message: str, as_json: bool = False) -> int:
    from ..errors import safe_text

    print(f"error: {safe_text(message)}", file=sys.stderr, flush=True)
    if as_json:
        import json

        print(json.dumps({"error": safe_text(message), "exit_status": EXIT_USAGE}))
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
    if np.abs(T[:3, 3]).max() > MAX_TSE_DISTANCE:
        raise ValueError(f"the translation must be within {MAX_TSE_DISTANCE:g} m of the origin (as a task file's)")
    R = T[:3, :3]
    if not np.allclose(T[3], [0, 0, 0, 1]) or not np.allclose(R.T @ R, np.eye(3), atol=1e-6) \
            or np.linalg.det(R) < 0:
        raise ValueError("is not a rigid transform (rotation part orthonormal with det +1, last row 0 0 0 1)")
    return T


def default_jobs() -> int:
    """Processes for the replays: the idle CPUs (the CPU count less the 1-minute ``os.getloadavg()``), 1 to 4.

    A replay takes a fraction of a second; on cores other work already keeps busy, more processes
    only share them (and pay their start), so with every core busy it takes one.
    """
    import os

    try:
        load = os.getloadavg()[0]
    except OSError:
        load = 0.0
    return max(1, min(4, (os.cpu_count() or 1) - int(load + 0.5)))


def run_grade(args: argparse.Namespace) -> int:
    """Grade ``args.path`` and print the report; 0 no FAIL, 1 a FAIL, 2 bad input (one line)."""
    from .grading import GradeError

    as_json = bool(getattr(args, "json", False))
    tse = None
    if args.tse_initial is not None:
        try:
            tse = parse_tse(args.tse_initial)
        except ValueError as exc:
            return _fail(f"--tse-initial: {exc}", as_json)
    jobs = getattr(args, "jobs", None)
    if jobs is not None and not 1 <= jobs <= 256:
        return _fail(f"--jobs: must be 1 to 256, got {jobs}", as_json)
    if jobs is None:
        jobs = default_jobs()
    engine = getattr(args, "engine", "mujoco") or "mujoco"
    if not args.no_physics:
        from ..physics.core import ENGINES

        if engine not in ENGINES:
            return _fail(f"--engine: must be one of {', '.join(sorted(ENGINES))}, got {engine!r}", as_json)
    html = args.html
    inputs = {"the submission being graded (PATH)": args.path}
    if html is not None:
        from ..errors import UserError
        from ..files import output_target

        try:  # before grading: not the submission, not a folder or device, a writable folder (not append-only)
            if Path(html).is_dir():
                return _fail(f"--html: {html} is a folder", as_json)
            if _inside_submission(Path(html), Path(args.path)):
                return _fail(f"--html: {html} is a file of the submission being graded (PATH); write the report "
                             "elsewhere", as_json)
            output_target(html, "--html", inputs=inputs, create=False)
        except (UserError, OSError) as exc:
            return _fail(str(exc), as_json)
    client = None
    if getattr(args, "scheduler", None) is not None and not args.no_physics:
        from ..cluster import SchedulerError, connect

        try:
            client = connect(args.scheduler)
        except SchedulerError as exc:
            return _fail(str(exc), as_json)
    try:
        from .many import is_class_folder

        path = Path(args.path)
        try:
            many = path.is_dir() and not path.is_symlink() and is_class_folder(path)
        except OSError:
            many = False
        options = {"physics": not args.no_physics, "tse_initial": tse, "margins": not args.no_margins,
                   "engine": engine, "jobs": jobs, "client": client}
        if many:
            return _run_class(path, options, html, as_json, inputs)
        from .grading import grade

        try:
            report = grade(args.path, **options)
        except GradeError as exc:
            return _fail(str(exc), as_json)
    finally:
        if client is not None:
            client.close()
    from .report import html_report, json_line, text_report, write_html

    print(text_report(report))
    if html is not None:
        try:
            write_html(html, html_report(report, html), inputs)
        except OSError as exc:  # files.OutputError: one line naming --html
            return _fail(str(exc), as_json)
        from ..errors import safe_text

        print(f"report: {safe_text(html)}")
    if as_json:
        print(json_line(report))
    return report.exit_code


def _inside_submission(html: Path, path: Path) -> bool:
    """Whether ``html`` names an existing file (or link) inside the submission folder ``path``: each of
    its files is one of grade's inputs, never to be written over (a new file there is allowed)."""
    try:
        if not (html.exists() or html.is_symlink()) or path.is_symlink() or not path.is_dir():
            return False
        return html.resolve().is_relative_to(path.resolve()) or html.absolute().is_relative_to(path.absolute())
    except (OSError, RuntimeError):  # a link loop or an unreadable folder: output_target says what is wrong
        return False


def _run_class(path: Path, options: dict[str, Any], html: Path | None, as_json: bool,
               inputs: dict[str, Any]) -> int:
    import json

    from ..errors import safe_text
    from .many import class_html_index, class_json, class_text, grade_class
    from .report import _clean, html_report, write_html

    cr = grade_class(path, **options)
    print(class_text(cr))
    if html is not None:
        links = []
        try:
            for n, r in enumerate(cr.reports, start=1):
                page = html.with_name(f"{html.stem}-{n:03d}.html")
                write_html(page, html_report(r, page), inputs)
                links.append(page.name)
            write_html(html, class_html_index(cr, links), inputs)
        except OSError as exc:  # files.OutputError: one line naming --html
            return _fail(str(exc), as_json)
        print(f"report: {safe_text(html)} (and {len(links)} pages beside it)")
    if as_json:
        print(json.dumps(_clean(class_json(cr)), ensure_ascii=False, allow_nan=False))
    return cr.exit_code


def main(argv: list[str] | None = None) -> int:
    """A stand-alone entry point (``python -m youbot_capstone.grade.cli PATH ...``)."""
    parser = add_grade_arguments(argparse.ArgumentParser(prog="youbot-capstone grade", description=GRADE_HELP,
                                                         formatter_class=argparse.RawDescriptionHelpFormatter))
    return run_grade(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
