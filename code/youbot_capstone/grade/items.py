"""The items of one results folder, each PASS / WARN / FAIL (or SKIP) with its figures and reason.

Every rule and threshold is a constant here and in ``xerr.py`` / ``readme.py``, and docs/grading.md
states them; a reason names the limit it was judged by.
"""

from __future__ import annotations

import math
import os
import stat
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..csv_io import CSVError, validate_configs
from .infer import DEFAULT_CUBE_GOAL, DEFAULT_CUBE_INITIAL, CsvFacts, initial_error, pose_distance
from .layout import FolderFiles
from .readme import README_POSITION, README_YAW, find_pose, mentions_controller, numbers, readme_text
from .xerr import CONVERGED, XerrSeries, analyse, fmt_time, time_base

__all__ = ["Item", "PASS", "WARN", "FAIL", "SKIP", "worst", "files_item", "scene6_item", "cube_poses_item",
           "initial_error_item", "xerr_item", "readme_item", "physics_item", "load_csv", "load_xerr", "THRESHOLDS",
           "task_for"]

PASS, WARN, FAIL, SKIP = "PASS", "WARN", "FAIL", "SKIP"
_RANK = {SKIP: 0, PASS: 1, WARN: 2, FAIL: 3}

MIN_INITIAL_POSITION = 0.2  # [m] the page: at least 0.2 m of position error ...
MIN_INITIAL_ANGLE = math.radians(30.0)  # [rad] ... and 30° of orientation error at the start
POSE_SAME = (0.01, math.radians(5.0))  # [m, rad] inferred pose "is" the default pose
POSE_NEAR = (0.10, math.radians(15.0))  # [m, rad] within this: near it (WARN); beyond: another task
BEST_SLIGHT = 0.02  # best: overshoot up to 2 % counts as none
BEST_MAX = 0.05  # best: over 2 % a WARN, over 5 % visible overshoot: FAIL
OVERSHOOT_VISIBLE = 0.05  # overshoot: at least 5 % past zero
OSCILLATION_CROSSINGS = 2  # overshoot: past zero and back again (else WARN)
BEST_PARTWAY = 0.5  # best: converged within the first half of the time before the first grasp
MAX_REPLAY_LINES = 30_000  # a longer CSV (5 min) is not replayed: an untrusted input must not take hours
MARGIN_WARN = 0.005  # [m] the robustness probe: WARN when the smallest physics margin is below 5 mm
MARGIN_TOLERANCE = 0.001  # [m] resolution of the margin's bisection when it is below MARGIN_WARN

THRESHOLDS = {
    "initial_position_m": MIN_INITIAL_POSITION,
    "initial_angle_deg": math.degrees(MIN_INITIAL_ANGLE),
    "pose_same_m": POSE_SAME[0],
    "pose_same_deg": math.degrees(POSE_SAME[1]),
    "pose_near_m": POSE_NEAR[0],
    "pose_near_deg": math.degrees(POSE_NEAR[1]),
    "converged_norm": CONVERGED,
    "best_overshoot_slight": BEST_SLIGHT,
    "best_overshoot_max": BEST_MAX,
    "overshoot_visible": OVERSHOOT_VISIBLE,
    "oscillation_crossings": OSCILLATION_CROSSINGS,
    "best_partway_fraction": BEST_PARTWAY,
    "max_replay_lines": MAX_REPLAY_LINES,
    "margin_warn_m": MARGIN_WARN,
}


@dataclass
class Item:
    """One graded item."""

    name: str
    verdict: str
    reason: str
    figures: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "verdict": self.verdict, "reason": self.reason, "figures": _plain(self.figures)}


def _plain(v: Any) -> Any:
    """JSON-safe values: floats finite or None, numpy scalars and arrays unwrapped, paths as strings."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_plain(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, Path):
        return str(v)
    return v


def worst(verdicts: list[str]) -> str:
    """The overall verdict of several: FAIL over WARN over PASS; all SKIP (or none) is PASS."""
    top = max(verdicts, key=lambda v: _RANK[v], default=PASS)
    return PASS if top == SKIP else top


def _pose_text(p: tuple[float, float, float] | None) -> str:
    if p is None:
        return "none"
    x, y, th = (round(v, 3) + 0.0 for v in (p[0], p[1], math.degrees(p[2])))  # + 0.0: no "-0.000"
    return f"({x:.3f}, {y:.3f}, {th:.1f}°)"


# --- files ---------------------------------------------------------------------------------------

_MAGIC = {".png": (b"\x89PNG",), ".pdf": (b"%PDF",), ".jpg": (b"\xff\xd8",), ".jpeg": (b"\xff\xd8",),
          ".gif": (b"GIF8",)}


def _head(path: Path, n: int = 4096) -> bytes:
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        try:
            return os.read(fd, n) if stat.S_ISREG(os.fstat(fd).st_mode) else b""
        finally:
            os.close(fd)
    except OSError:
        return b""


def mp4_duration(path: Path) -> float | None:
    """Duration [s] of an MP4/MOV from its ``mvhd`` box (box headers only; None if not found)."""
    try:
        with path.open("rb") as f:
            size = path.stat().st_size

            def boxes(start: int, end: int):
                pos, count = start, 0
                while pos + 8 <= end and count < 10_000:
                    f.seek(pos)
                    head = f.read(8)
                    if len(head) < 8:
                        return
                    n, kind = struct.unpack(">I4s", head)
                    body = pos + 8
                    if n == 1:
                        n = struct.unpack(">Q", f.read(8))[0]
                        body += 8
                    elif n == 0:
                        n = end - pos
                    if n < 8:
                        return
                    yield kind, body, pos + n
                    pos += n
                    count += 1

            for kind, body, end in boxes(0, size):
                if kind != b"moov":
                    continue
                for k2, b2, _ in boxes(body, end):
                    if k2 == b"mvhd":
                        f.seek(b2)
                        version = f.read(4)[0]
                        if version == 1:
                            f.seek(b2 + 4 + 16)
                            scale, dur = struct.unpack(">IQ", f.read(12))
                        else:
                            f.seek(b2 + 4 + 8)
                            scale, dur = struct.unpack(">II", f.read(8))
                        return dur / scale if scale else None
    except (OSError, struct.error, IndexError):
        return None
    return None


def files_item(ff: FolderFiles, csv_duration: float | None) -> Item:
    """Each of the six files the page asks for, which file was taken, and what is missing."""
    roles = {"README": ff.readme, "CSV": ff.csv, "video": ff.video, "X_err data": ff.xerr, "plot": ff.plot,
             "log": ff.log}
    figures: dict[str, Any] = {role: (p.name if p else None) for role, p in roles.items()}
    missing = [role for role, p in roles.items() if p is None]
    empty = [role for role, p in roles.items() if p is not None and p.stat().st_size == 0]
    warnings = list(ff.notes)
    for p in (ff.plot, ff.video):
        if p is None:
            continue
        magic = _MAGIC.get(p.suffix.lower())
        head = _head(p)
        if magic and not head.startswith(magic):
            warnings.append(f"{p.name} does not look like a {p.suffix.lower()[1:].upper()} file")
        if p.suffix.lower() == ".svg" and b"<svg" not in head.lower():
            warnings.append(f"{p.name} does not look like an SVG file")
    if ff.video is not None and ff.video.suffix.lower() in (".mp4", ".mov"):
        d = mp4_duration(ff.video)
        figures["video_s"] = d
        if d is not None and csv_duration and d < 0.5 * csv_duration:
            warnings.append(f"the video lasts {d:.1f} s, the CSV {csv_duration:.1f} s")
    if ff.csv_table is not None and ff.csv_table.header_lines:
        n = ff.csv_table.header_lines
        warnings.append(f"{ff.csv.name} starts with {n} non-numeric line{'s' if n > 1 else ''} (Scene 6 reads "
                        "numbers only)")
    for name, why in ff.unreadable.items():
        warnings.append(f"{name}: not a numeric table ({why.split(': ', 1)[-1]})")
    taken = ", ".join(f"{role} {p.name}" for role, p in roles.items() if p is not None)
    if missing or empty:
        parts = ([f"missing: {', '.join(missing)}"] if missing else []) + (
            [f"empty: {', '.join(empty)}"] if empty else [])
        return Item("files", FAIL, "; ".join(parts) + (f" (found {taken})" if taken else ""), figures)
    if warnings:
        return Item("files", WARN, f"{taken}; " + "; ".join(warnings), figures)
    return Item("files", PASS, taken, figures)


# --- the CSV -------------------------------------------------------------------------------------


def load_csv(ff: FolderFiles) -> tuple[NDArray[np.float64] | None, str | None]:
    """(configs, None) or (None, why not): the CSV table as validated Scene 6 rows."""
    if ff.csv is None or ff.csv_table is None:
        return None, "no CSV of 13 numbers a line"
    t = ff.csv_table
    if t.columns == 12:
        return None, f"{ff.csv.name} has 12 columns: the gripper state (column 13) is missing"
    try:
        return validate_configs(t.values), None
    except CSVError as exc:
        return None, f"{ff.csv.name}: {str(exc).removeprefix('configs: ')}"


def task_for(start: tuple[float, float, float], goal: tuple[float, float, float]) -> Any:
    """A Task with these cube poses and everything else at the defaults (joint limits off, as Scene 6).

    Raises TaskError for poses out of the task file's ranges (a cube 20 m away).
    """
    from ..task import parse_task

    return parse_task({"cube": {"initial": list(start), "goal": list(goal)}, "limits": {"joint_limits": False}},
                      source="<grade>")


def scene6_item(configs: NDArray[np.float64] | None, why: str | None, facts: CsvFacts | None) -> Item:
    """``check --scene6`` on the CSV, with the cube where the CSV takes and puts it.

    Judged with the inferred poses, the Scene 6 rules say whether the CSV is one Scene 6 can act on:
    the gripper closes and later opens, stays closed 63 lines, and the fingers reach down over the
    cube they close on; odometry, speeds and joint limits are reported.  Whether those are the page's
    poses is the "cube poses" item's question, whether the cube arrives the physics item's.
    """
    from ..check import check_csv
    from ..task import TaskError

    if configs is None:
        return Item("Scene 6 rules", FAIL, f"cannot check: {why}")
    have = facts is not None and facts.cube_start is not None and facts.cube_goal is not None
    start = facts.cube_start if have else DEFAULT_CUBE_INITIAL
    goal = facts.cube_goal if have else DEFAULT_CUBE_GOAL
    try:
        task = task_for(start, goal)
    except TaskError as exc:
        return Item("Scene 6 rules", FAIL, f"cannot check with the inferred cube poses: {exc}")
    v = check_csv(task, configs, rules="scene6")
    fig = v.to_dict()
    judged = [r for r in v.results if r.required]
    where = "the cube where the CSV takes and puts it" if have else "the default cube poses (none inferred)"
    if not v.ok:
        return Item("Scene 6 rules", FAIL, f"check --scene6 with {where}: " + "; ".join(v.problems), fig)
    shown = [r.message for r in judged if r.name in ("gripper_events", "held_closed", "finger_overlap")]
    return Item("Scene 6 rules", PASS, f"check --scene6 with {where}: {len(judged)} rules pass"
                + (f" ({'; '.join(shown)})" if shown else ""), fig)


def cube_poses_item(kind: str | None, facts: CsvFacts | None, why: str | None) -> Item:
    """Where the CSV takes and puts the cube, against the page's default poses."""
    if facts is None:
        return Item("cube poses", FAIL, f"cannot infer: {why}")
    fig: dict[str, Any] = {"events": facts.events, "grasp_line": facts.grasp_line,
                           "release_line": facts.release_line, "start": facts.cube_start, "goal": facts.cube_goal}
    if facts.cube_start is None:
        return Item("cube poses", FAIL, "the gripper never closes: the CSV picks nothing up", fig)
    if facts.cube_goal is None:
        return Item("cube poses", FAIL, f"the gripper closes at line {facts.grasp_line} and never opens after", fig)
    ds, ys = pose_distance(facts.cube_start, DEFAULT_CUBE_INITIAL)
    dg, yg = pose_distance(facts.cube_goal, DEFAULT_CUBE_GOAL)
    fig.update(start_from_default_mm=1000 * ds, start_from_default_deg=math.degrees(ys),
               goal_from_default_mm=1000 * dg, goal_from_default_deg=math.degrees(yg),
               release_height_mm=1000 * facts.release_height_m, release_tilt_deg=facts.release_tilt_deg)
    said = (f"taken at {_pose_text(facts.cube_start)} (line {facts.grasp_line}), put at "
            f"{_pose_text(facts.cube_goal)} (line {facts.release_line}); from the default poses: "
            f"start {1000 * ds:.1f} mm / {math.degrees(ys):.1f}°, goal {1000 * dg:.1f} mm / {math.degrees(yg):.1f}°"
            f" (θ modulo 90°)")
    if len(facts.events) > 2:
        said += f"; {len(facts.events)} gripper changes"

    def within(d: float, y: float, lim: tuple[float, float]) -> bool:
        return d <= lim[0] and y <= lim[1]

    same = f"{1000 * POSE_SAME[0]:.0f} mm and {math.degrees(POSE_SAME[1]):.0f}°"
    near = f"{1000 * POSE_NEAR[0]:.0f} mm and {math.degrees(POSE_NEAR[1]):.0f}°"
    near_or = near.replace(" and ", " or ")
    if kind in ("best", "overshoot"):
        if within(ds, ys, POSE_SAME) and within(dg, yg, POSE_SAME):
            return Item("cube poses", PASS, f"{said}: the default task (within {same})", fig)
        if within(ds, ys, POSE_NEAR) and within(dg, yg, POSE_NEAR):
            return Item("cube poses", WARN, f"{said}: near the default poses but more than {same} off "
                        "(the physics replay with the default poses decides)", fig)
        return Item("cube poses", FAIL, f"{said}: {kind} must solve the default task (more than {near_or} off)",
                    fig)
    if kind == "newTask":
        start_new, goal_new = not within(ds, ys, POSE_NEAR), not within(dg, yg, POSE_NEAR)
        if start_new and goal_new:
            return Item("cube poses", PASS, f"{said}: both differ from the default (by more than {near_or})", fig)
        if start_new or goal_new:
            return Item("cube poses", WARN, f"{said}: only the {'start' if start_new else 'goal'} differs from "
                        f"the default (by more than {near_or})", fig)
        return Item("cube poses", FAIL, f"{said}: newTask must differ from the default poses "
                    f"(both within {near})", fig)
    return Item("cube poses", PASS, said, fig)


def initial_error_item(configs: NDArray[np.float64] | None, why: str | None, Tse_initial: NDArray[np.float64],
                       series: XerrSeries | None) -> Item:
    """{e} at the first line against T_se,initial: at least 0.2 m and 30°."""
    if configs is None:
        return Item("initial error", FAIL, f"cannot judge: {why}")
    pos, ang = initial_error(configs[0], Tse_initial)
    fig: dict[str, Any] = {"position_m": pos, "angle_deg": math.degrees(ang)}
    said = f"{pos:.3f} m and {math.degrees(ang):.1f}° from T_se,initial at the first line"
    if series is not None and len(series.E):
        e0 = series.E[0]
        fig["xerr_first_row"] = {"omega_deg": math.degrees(float(np.linalg.norm(e0[:3]))),
                                 "v_m": float(np.linalg.norm(e0[3:]))}
        said += (f" (the X_err file starts at |ω| {fig['xerr_first_row']['omega_deg']:.1f}°, "
                 f"|v| {fig['xerr_first_row']['v_m']:.3f} m)")
    short = []
    if pos < MIN_INITIAL_POSITION:
        short.append(f"position below {MIN_INITIAL_POSITION} m")
    if ang < MIN_INITIAL_ANGLE:
        short.append(f"orientation below {math.degrees(MIN_INITIAL_ANGLE):.0f}°")
    if short:
        return Item("initial error", FAIL, f"{said}: {' and '.join(short)} (the page asks for at least "
                    f"{MIN_INITIAL_POSITION} m and {math.degrees(MIN_INITIAL_ANGLE):.0f}°)", fig)
    return Item("initial error", PASS, f"{said} (≥ {MIN_INITIAL_POSITION} m and "
                f"{math.degrees(MIN_INITIAL_ANGLE):.0f}°)", fig)


# --- X_err ---------------------------------------------------------------------------------------


def load_xerr(ff: FolderFiles, csv_lines: int | None) -> tuple[XerrSeries | None, str | None]:
    if ff.xerr is None or ff.xerr_table is None:
        return None, "no X_err data file (a table of 6 or 7 numbers a line)"
    try:
        return time_base(ff.xerr_table.values, csv_lines), None
    except ValueError as exc:
        return None, f"{ff.xerr.name}: {exc}"


def xerr_item(kind: str | None, series: XerrSeries | None, why: str | None, facts: CsvFacts | None,
              ff: FolderFiles) -> Item:
    """The X_err rules of the page for each folder (see ``xerr.py`` for the figures)."""
    if series is None:
        return Item("X_err", FAIL, f"cannot judge: {why}")
    grasp = facts.grasp_time if facts is not None else None
    a = analyse(series, grasp)
    t = ff.xerr_table
    read = f"{ff.xerr.name}: {a['rows']} rows, {series.time_source}"
    if t is not None and t.header_lines:
        read += f", {t.header_lines} header line{'s' if t.header_lines > 1 else ''} skipped"
    conv, over, cross = a["converged_s"], a["overshoot"], a["crossings"]
    where = f"first grasp at {fmt_time(grasp)}" if grasp is not None else "no grasp in the CSV"
    settled = (f"≤ {CONVERGED} from {conv:.2f} s on" if conv is not None
               else f"not ≤ {CONVERGED} for good before the grasp")
    said = (f"{read}; |X_err| {a['initial_norm']:.3f} at the start, {settled} ({where}); "
            f"overshoot {100 * over:.1f} % ({a['overshoot_component']}), {cross} zero crossing"
            f"{'' if cross == 1 else 's'}")
    found: list[tuple[str, str]] = []  # (verdict, why)
    if kind == "best":
        if over > BEST_MAX:
            found.append((FAIL, f"overshoot {100 * over:.1f} % > {100 * BEST_MAX:.0f} %: best must not overshoot"))
        elif over > BEST_SLIGHT:
            found.append((WARN, f"slight overshoot ({100 * over:.1f} % > {100 * BEST_SLIGHT:.0f} %)"))
        if conv is None:
            found.append((FAIL, f"the error is not gone (≤ {CONVERGED}) by the first grasp"))
        elif grasp is not None and conv > BEST_PARTWAY * grasp:
            found.append((WARN, f"converged only after {BEST_PARTWAY:.0%} of the time to the first grasp "
                                f"({BEST_PARTWAY * grasp:.2f} s): not 'partway through segment 1'"))
    elif kind == "overshoot":
        if over < OVERSHOOT_VISIBLE:
            found.append((FAIL, f"overshoot {100 * over:.1f} % < {100 * OVERSHOOT_VISIBLE:.0f} %: not visible"))
        elif cross < OSCILLATION_CROSSINGS:
            found.append((WARN, f"{cross} zero crossing{'' if cross == 1 else 's'}: overshoot without oscillation"))
        if conv is None:
            found.append((FAIL, f"the error is not gone (≤ {CONVERGED}) before the first grasp"))
    elif conv is None:
        if a["final_norm"] <= CONVERGED:
            found.append((WARN, "converges only after the first grasp"))
        else:
            found.append((FAIL, f"does not converge (|X_err| {a['final_norm']:.3f} at the end)"))
    found.extend((WARN, note) for note in series.notes)
    verdict = worst([v for v, _ in found])
    why_not = [w for v, w in found if v == FAIL] + [w for v, w in found if v != FAIL]
    return Item("X_err", verdict, "; ".join(why_not + [said]), a)


# --- README --------------------------------------------------------------------------------------


def readme_item(kind: str | None, ff: FolderFiles, facts: CsvFacts | None) -> Item:
    """best/overshoot: controller and gains named; newTask: the cube's poses named, as the CSV shows them."""
    if ff.readme is None:
        return Item("README", FAIL, "no README in the folder")
    text = readme_text(ff.readme)
    letters = sum(ch.isalpha() for ch in text)
    if letters < 20:
        return Item("README", WARN, f"{ff.readme.name}: no readable text (a PDF with embedded fonts?): "
                    "read it by hand")
    controller, gains = mentions_controller(text)
    missing = [w for w, ok in (("the controller type", controller), ("the gains", gains)) if not ok]
    fig: dict[str, Any] = {"controller": controller, "gains": gains}
    if kind == "newTask":
        if facts is None or facts.cube_start is None or facts.cube_goal is None:
            return Item("README", FAIL, "the CSV shows no grasp and release to compare the README with", fig)
        nums = numbers(text)
        start, goal = find_pose(nums, facts.cube_start), find_pose(nums, facts.cube_goal)
        fig.update(start=start, goal=goal)
        lim = f"{1000 * README_POSITION:.0f} mm, {math.degrees(README_YAW):.0f}°"
        found = [f"{w} as {p['as']} {tuple(round(v, 4) for v in p['values'])}"
                 for w, p in (("initial", start), ("goal", goal)) if p]
        if start and goal:
            return Item("README", PASS, f"{ff.readme.name} names the cube's {' and '.join(found)}, "
                        f"matching the CSV (within {lim})", fig)
        lack = [f"{w} {_pose_text(p)}" for w, p, got in (("initial", facts.cube_start, start),
                                                          ("goal", facts.cube_goal, goal)) if not got]
        return Item("README", FAIL, f"{ff.readme.name} does not name the cube's {' and '.join(lack)} that the "
                    f"CSV shows (no (x, y, θ) or T_sc within {lim})" + (f"; found {', '.join(found)}" if found
                                                                         else ""), fig)
    if missing:
        return Item("README", WARN, f"{ff.readme.name} does not name {' or '.join(missing)}", fig)
    return Item("README", PASS, f"{ff.readme.name} names the controller and its gains", fig)


# --- physics -------------------------------------------------------------------------------------


def _margin_probe(task: Any, configs: NDArray[np.float64], nominal: Any) -> tuple[str, str, dict[str, Any]]:
    """(verdict, text, figures) of the robustness probe: does the cube still arrive with its start 5 mm off?

    ``physics.margins.replay_margins`` with the search limited to ``MARGIN_WARN``: one replay per
    direction (approach ±, closing ±) when the margin is at least that, a short bisection (1 mm) when not.
    """
    from ..physics.margins import replay_margins

    m = replay_margins(task, configs, friction=False, shift_limit=MARGIN_WARN, tolerance=MARGIN_TOLERANCE,
                       nominal=nominal)
    fig = {"margins": m.to_dict()}
    if not m.shifts:
        return PASS, "; ".join(m.notes) or "no shift margins", fig
    smallest = m.smallest_shift_m
    worst_dir = min(m.shifts.values(), key=lambda sm: sm.holds_m)
    if smallest < MARGIN_WARN:
        edge = f", {1000 * worst_dir.fails_m:.0f} mm fails" if worst_dir.fails_m is not None else ""
        return WARN, (f"it arrives, but only just: the cube's start may move only {1000 * smallest:.0f} mm along "
                      f"{worst_dir.direction}{edge} (a margin below {1000 * MARGIN_WARN:.0f} mm; "
                      f"{m.replays} replays)"), fig
    return PASS, (f"the cube still arrives with its start moved {1000 * MARGIN_WARN:.0f} mm along the approach and "
                  f"closing axes, each way ({m.replays} replays)"), fig


def physics_item(kind: str | None, configs: NDArray[np.float64] | None, why: str | None,
                 facts: CsvFacts | None, *, run: bool, margins: bool = True) -> Item:
    """The MuJoCo replay with the default (best, overshoot) or inferred (newTask) cube poses.

    With ``margins`` a success is probed for robustness (``_margin_probe``): a WARN when the cube's
    start cannot move 5 mm in some direction without the cube failing to arrive.
    """
    if not run:
        return Item("physics", SKIP, "not replayed (--no-physics)")
    if configs is None:
        return Item("physics", FAIL, f"nothing to replay: {why}")
    if len(configs) > MAX_REPLAY_LINES:
        return Item("physics", WARN, f"not replayed: {len(configs)} lines (more than {MAX_REPLAY_LINES})")
    if kind in ("best", "overshoot") or facts is None or facts.cube_goal is None:
        start, goal, source = DEFAULT_CUBE_INITIAL, DEFAULT_CUBE_GOAL, "the default cube poses"
    else:
        start, goal, source = facts.cube_start, facts.cube_goal, "the cube poses inferred from the CSV"
    from ..physics.scene import MissingSimDependency
    from ..task import TaskError

    try:
        task = task_for(start, goal)
    except TaskError as exc:
        return Item("physics", FAIL, f"cannot replay with {source}: {exc}")
    try:
        from ..physics.replay import replay

        r = replay(task, configs)
    except MissingSimDependency as exc:
        return Item("physics", SKIP, f"not replayed: {exc}")
    fig = {"cube_initial": list(start), "cube_goal": list(goal), **r.to_dict()}
    said = (f"replayed with {source}: the cube ends {1000 * r.position_error_m:.1f} mm and "
            f"{math.degrees(r.yaw_error_rad):.1f}° from the goal"
            + (f", slip {1000 * r.max_slip_m:.1f} mm" if r.grasped else "") + f" ({r.wall_time_s:.2f} s)")
    if not r.success:
        return Item("physics", FAIL, f"{said}: " + "; ".join(r.reasons), fig)
    if not margins:
        return Item("physics", PASS, said + " — at the goal", fig)
    verdict, text, extra = _margin_probe(task, configs, r)
    fig.update(extra)
    return Item("physics", verdict, f"{said} — at the goal; {text}", fig)
