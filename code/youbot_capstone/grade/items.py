"""The items of one results folder, each PASS / WARN / FAIL (or SKIP) with its figures and reason.

The physics item lives in ``physics_items.py``.  Every rule and threshold is a constant here and in
``xerr.py`` / ``readme.py`` / ``physics_items.py``, and docs/grading.md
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
from ..lie import se3_exp
from ..youbot import CUBE_SIZE, end_effector_poses
from .infer import DEFAULT_CUBE_GOAL, DEFAULT_CUBE_INITIAL, CsvFacts, initial_error, pose_distance
from .layout import FolderFiles
from .readme import (
    README_GOAL,
    README_START,
    README_YAW,
    find_pose,
    mentions_controller,
    mostly_words,
    numbers,
    readme_text,
)
from .xerr import CONVERGED, XerrSeries, analyse, fmt_time, robust_start, time_base

__all__ = ["Item", "PASS", "WARN", "FAIL", "SKIP", "worst", "files_item", "scene6_item", "cube_poses_item",
           "initial_error_item", "xerr_item", "readme_item", "load_csv", "load_xerr", "THRESHOLDS", "task_for",
           "broken_csv"]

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
RELEASE_TILT_DEG = 10.0  # [°] a cube let go tilted more than this is not put down flat
MAX_REPLAY_LINES = 30_000  # a longer CSV (5 min) is not replayed: an untrusted input must not take hours
MARGIN_WARN = 0.005  # [m] WARN when the smallest physics margin is below 5 mm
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
    "physics_pass_offset_m": CUBE_SIZE / 2,
    "physics_pass_yaw_deg": 10.0,
    "physics_warn_offset_m": CUBE_SIZE,
    "physics_warn_yaw_deg": 20.0,
    "jump_m": 0.10,
    "readme_start_m": README_START,
    "readme_goal_m": README_GOAL,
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
    for role, key in (("X_err data", "xerr"), ("CSV", "csv")):
        if role in missing and key in ff.found:
            missing[missing.index(role)] = f"{role} ({ff.found[key]})"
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
        return Item("files", FAIL, "; ".join(parts + warnings) + (f" (found {taken})" if taken else ""), figures)
    info = "".join(f"; {note}" for note in ff.info)
    if warnings:
        return Item("files", WARN, f"{taken}; " + "; ".join(warnings) + info, figures)
    return Item("files", PASS, taken + info, figures)


# --- the CSV -------------------------------------------------------------------------------------


def load_csv(ff: FolderFiles) -> tuple[NDArray[np.float64] | None, str | None]:
    """(configs, None) or (None, why not): the CSV table as validated Scene 6 rows."""
    if ff.csv is None or ff.csv_table is None:
        return None, ff.found.get("csv") or "no CSV of 13 numbers a line"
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
    broken = broken_csv(configs)
    held_open = next((r for r in v.results if r.name == "held_open"), None)
    if held_open is not None and held_open.figure is not None and held_open.limit is not None \
            and held_open.figure < held_open.limit and facts is not None and facts.release_line is not None \
            and facts.release_line + held_open.figure >= len(configs):
        broken.append(f"the gripper opens at line {facts.release_line}, {int(held_open.figure)} line"
                      f"{'' if held_open.figure == 1 else 's'} before the CSV ends: Scene 6 never finishes "
                      f"putting the cube down (an opening takes {int(held_open.limit)} lines)")
    fig["broken"] = broken
    if not v.ok or broken:
        return Item("Scene 6 rules", FAIL, f"check --scene6 with {where}: " + "; ".join(broken + v.problems), fig)
    shown = [r.message for r in judged if r.name in ("gripper_events", "held_closed", "finger_overlap")]
    return Item("Scene 6 rules", PASS, f"check --scene6 with {where}: {len(judged)} rules pass"
                + (f" ({'; '.join(shown)})" if shown else ""), fig)


JUMP_POSITION = 0.10  # [m] {e} or the chassis moving this far in one 0.01 s line (10 m/s) is a broken CSV


def broken_csv(configs: NDArray[np.float64]) -> list[str]:
    """What shows a CSV was cut short or never filled: trailing all-zero lines, a jump between two lines.

    A jump is {e} or the chassis moving more than ``JUMP_POSITION`` in one line (no robot does 10 m/s;
    angles are not used: a CSV may wrap them by 2π).

    Example Input: ``broken_csv(np.vstack([C[:1500], np.zeros((1, 13))]))``
    Output: ``["the last line is all zeros (an array never filled?)", "the CSV jumps at line 1500: ..."]``
    """
    C = np.asarray(configs, dtype=float)
    out = []
    zero = np.all(C == 0.0, axis=1)
    if zero[-1] and not zero.all():
        n = int(len(zero) - np.flatnonzero(~zero)[-1] - 1)
        out.append(f"the last {n} line{'s are' if n > 1 else ' is'} all zeros (an array never filled?)")
    with np.errstate(all="ignore"):
        p = end_effector_poses(C)[:, :3, 3]
        step = np.maximum(np.linalg.norm(np.diff(p, axis=0), axis=1),
                          np.linalg.norm(np.diff(C[:, 1:3], axis=0), axis=1))
    if len(step) and float(step.max()) > JUMP_POSITION:
        i = int(np.argmax(step))
        out.append(f"the CSV jumps at line {i + 1}: {1000 * float(step[i]):.0f} mm in one 0.01 s line "
                   "(cut short or pasted together?)")
    return out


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
    grasped = facts.grasp_height_m is not None and facts.grasp_height_m <= CUBE_SIZE + 0.01  # else Scene 6's
    if grasped and facts.release_height_m is not None and (abs(facts.release_height_m - CUBE_SIZE / 2) > CUBE_SIZE / 2
                                               or (facts.release_tilt_deg or 0.0) > RELEASE_TILT_DEG):
        return Item("cube poses", FAIL, f"{said}; but the cube is let go {1000 * facts.release_height_m:.0f} mm "
                    f"above the floor (its centre rests at {1000 * CUBE_SIZE / 2:.0f} mm), tilted "
                    f"{facts.release_tilt_deg:.0f}°: not put down", fig)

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


def _xerr_start_error(e: NDArray[np.float64]) -> tuple[float, float]:
    """(position error [m], angle [rad]) that the twist X_err = (ω, v) stands for: exp([X_err]) = X⁻¹X_d."""
    T = se3_exp(np.asarray(e, dtype=float))
    return float(np.linalg.norm(T[:3, 3])), float(np.linalg.norm(e[:3]))


def initial_error_item(configs: NDArray[np.float64] | None, why: str | None, Tse_initial: NDArray[np.float64],
                       series: XerrSeries | None, reference: NDArray[np.float64] | None = None) -> Item:
    """At least 0.2 m and 30° between {e} at the start and the reference's first pose, from the evidence.

    Witnesses: the CSV's first line against T_se,initial (the page's, or ``--tse-initial``); the X_err
    file's first trusted row (the error at t = 0 by the page's definition, against the submission's
    own reference); the first row of a reference trajectory found in the folder.  The X_err row
    decides when it is readable (it is the page's quantity; a CSV may start one step late); the CSV's
    first line when there is no X_err file.  Disagreement between them is said.
    """
    if configs is None and series is None:
        return Item("initial error", FAIL, f"cannot judge: {why}")
    fig: dict[str, Any] = {}
    said: list[str] = []
    csv_w = None
    if configs is not None:
        csv_w = initial_error(configs[0], Tse_initial)
        fig.update(position_m=csv_w[0], angle_deg=math.degrees(csv_w[1]))
        said.append(f"the CSV's first line is {csv_w[0]:.3f} m and {math.degrees(csv_w[1]):.1f}° from T_se,initial")
    if reference is not None and configs is not None:
        T_ref = np.eye(4)
        T_ref[:3, :3] = reference[0, :9].reshape(3, 3)
        T_ref[:3, 3] = reference[0, 9:12]
        ref_w = initial_error(configs[0], T_ref)
        fig["reference_first_row"] = {"position_m": ref_w[0], "angle_deg": math.degrees(ref_w[1])}
        said.append(f"{ref_w[0]:.3f} m and {math.degrees(ref_w[1]):.1f}° from the reference file's first row")
    x_w = None
    if series is not None and len(series.E):
        with np.errstate(all="ignore"):
            first = robust_start(np.linalg.norm(series.E, axis=1))
        e0 = series.E[first]
        x_w = _xerr_start_error(e0)
        swapped = _xerr_start_error(np.concatenate([e0[3:], e0[:3]]))
        fig["xerr_first_row"] = {"row": first, "omega_deg": math.degrees(x_w[1]), "v_m": float(np.linalg.norm(e0[3:])),
                                 "position_m": x_w[0]}
        order = ""
        if csv_w is not None and not _agree(x_w, csv_w) and _agree(swapped, csv_w):
            x_w, order = swapped, " (columns read as (v, ω): that order matches the CSV)"
            fig["xerr_first_row"]["order"] = "v, omega"
        said.append(f"the X_err file's {'first' if first == 0 else 'second'} row stands for {x_w[0]:.3f} m and "
                    f"{math.degrees(x_w[1]):.1f}°{order}" + (" (row 0 unlike the next, set aside)" if first else ""))
    if x_w is not None:
        decided, witness = x_w, "X_err's first row"
        if x_w[0] < 0.02 and x_w[1] < math.radians(2.0) and csv_w is not None and (
                csv_w[0] >= MIN_INITIAL_POSITION or csv_w[1] >= MIN_INITIAL_ANGLE):
            fig["witness"] = witness
            return Item("initial error", FAIL, f"{'; '.join(said)}: the X_err file starts at zero, so the "
                        "reference starts where the robot is: there is no initial error for the controller to "
                        f"remove (the page asks for {MIN_INITIAL_POSITION} m and "
                        f"{math.degrees(MIN_INITIAL_ANGLE):.0f}° from the reference's first pose)", fig)
        if csv_w is not None and not _agree(x_w, csv_w):
            said.append("the two disagree: the reference does not start at this T_se,initial")
    else:
        decided, witness = csv_w, "the CSV's first line"
    fig["witness"] = witness
    pos, ang = decided
    fig.update(decided_position_m=pos, decided_angle_deg=math.degrees(ang))
    short = []
    if pos < MIN_INITIAL_POSITION:
        short.append(f"position below {MIN_INITIAL_POSITION} m")
    if ang < MIN_INITIAL_ANGLE:
        short.append(f"orientation below {math.degrees(MIN_INITIAL_ANGLE):.0f}°")
    text = f"{'; '.join(said)}; {witness} decides: {pos:.3f} m and {math.degrees(ang):.1f}°"
    if short:
        return Item("initial error", FAIL, f"{text}: {' and '.join(short)} (the page asks for at least "
                    f"{MIN_INITIAL_POSITION} m and {math.degrees(MIN_INITIAL_ANGLE):.0f}°)", fig)
    return Item("initial error", PASS, f"{text} (≥ {MIN_INITIAL_POSITION} m and "
                f"{math.degrees(MIN_INITIAL_ANGLE):.0f}°)", fig)


def _agree(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Two (position, angle) witnesses tell the same story: within 3 cm and 3° (a step or two of motion)."""
    return abs(a[0] - b[0]) <= 0.03 and abs(a[1] - b[1]) <= math.radians(3.0)


# --- X_err ---------------------------------------------------------------------------------------


def load_xerr(ff: FolderFiles, csv_lines: int | None) -> tuple[XerrSeries | None, str | None]:
    if ff.xerr is None or ff.xerr_table is None:
        return None, ff.found.get("xerr") or "no X_err data file (a table of 6 or 7 numbers a line)"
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
    if a["start_row"]:
        read += ", row 0 unlike the next ones set aside"
    said = (f"{read}; |X_err| {a['initial_norm']:.3f} at the start, {settled} ({where}); "
            f"overshoot {100 * over:.1f} % of the initial |X_err| ({a['overshoot_component']}), {cross} zero crossing"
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
    """best/overshoot: controller and gains named; newTask: the cube's poses named, as the CSV shows them.

    A README whose text cannot be read (a PDF without pypdf, custom-encoded fonts, a binary file) or is
    not mostly words is a WARN asking for a reading by hand: nothing is judged from it.
    """
    if ff.readme is None:
        return Item("README", FAIL, "no README in the folder")
    text = readme_text(ff.readme)
    if text.problem:
        return Item("README", WARN, f"{ff.readme.name}: {text.problem}: read it by hand", {"readable": False})
    if not mostly_words(text):
        return Item("README", WARN, f"{ff.readme.name}: its text is not mostly words (a PDF with embedded "
                    "fonts? a scan?): read it by hand", {"readable": False})
    controller, gains = mentions_controller(text)
    missing = [w for w, ok in (("the controller type", controller), ("the gains", gains)) if not ok]
    fig: dict[str, Any] = {"controller": controller, "gains": gains, "readable": True}
    if kind == "newTask":
        if facts is None or facts.cube_start is None or facts.cube_goal is None:
            return Item("README", FAIL, "the CSV shows no grasp and release to compare the README with", fig)
        nums = numbers(text)
        start = find_pose(nums, facts.cube_start, README_START)
        goal = find_pose(nums, facts.cube_goal, README_GOAL)
        fig.update(start=start, goal=goal)
        put_down = facts.release_height_m is not None and abs(facts.release_height_m - CUBE_SIZE / 2) <= CUBE_SIZE / 2
        if start and not goal and not put_down:
            return Item("README", PASS, f"{ff.readme.name} names the cube's initial as {start['as']} "
                        f"{tuple(round(v, 4) for v in start['values'])}, matching the CSV; its goal is not compared "
                        "(the CSV does not put the cube down: see cube poses)", fig)
        lim = (f"{1000 * README_START:.0f} mm for the start, {1000 * README_GOAL:.0f} mm for the goal, "
               f"{math.degrees(README_YAW):.0f}°")
        found = [f"{w} as {p['as']} {tuple(round(v, 4) for v in p['values'])}"
                 for w, p in (("initial", start), ("goal", goal)) if p]
        if start and goal:
            return Item("README", PASS, f"{ff.readme.name} names the cube's {' and '.join(found)}, "
                        f"matching the CSV (within {lim}: what Scene 6 accepts)", fig)
        lack = [f"{w} {_pose_text(p)}" for w, p, got in (("initial", facts.cube_start, start),
                                                          ("goal", facts.cube_goal, goal)) if not got]
        return Item("README", FAIL, f"{ff.readme.name} does not name the cube's {' and '.join(lack)} that the "
                    f"CSV shows (no (x, y, θ) or T_sc within {lim})" + (f"; found {', '.join(found)}" if found
                                                                         else ""), fig)
    if missing:
        return Item("README", WARN, f"{ff.readme.name} does not name {' or '.join(missing)}", fig)
    return Item("README", PASS, f"{ff.readme.name} names the controller and its gains", fig)
