"""Everything ``run`` writes: youbot.csv, Xerr.csv, Xerr.pdf, log.txt, README.txt — atomically.

All outputs are produced in memory first, then written through ``files.write_files``: each to a
temporary file in the output folder, then renamed into place (``os.replace`` is atomic on POSIX).  A crash or Ctrl-C
therefore never leaves a half-written file, and until the renames the previous outputs are intact.
The text outputs contain no timestamps or timings, so a fresh run reproduces them byte for byte.
"""

from __future__ import annotations

import math
import os
import shlex
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from . import __version__
from .check import Verdict
from .csv_io import csv_text
from .errors import safe_text
from .feedback_control import gain_diagonal
from .files import write_files as write_all
from .lie import rotation_angle
from .manipulability import ACTIVE_BELOW, ELBOW_AREA, elbow_manipulability
from .plot_data import COMPONENTS, PLOT_DPI, PLOT_NAME, PNG_NAME, PlotData, plot_data
from .settling import SETTLE_TOLERANCE
from .simulation import Result
from .youbot import DT, end_effector_pose

__all__ = [
    "csv_text",
    "xerr_text",
    "plot_data",
    "PlotData",
    "error_stats",
    "ErrorStats",
    "log_text",
    "readme_text",
    "render_outputs",
    "write_files",
    "CSV_NAME",
    "XERR_NAME",
    "PLOT_NAME",
    "PNG_NAME",
    "PLOT_DPI",
    "COMPONENTS",
]

CSV_NAME = "youbot.csv"
XERR_NAME = "Xerr.csv"
LOG_NAME = "log.txt"
README_NAME = "README.txt"

def xerr_text(xerr: npt.ArrayLike) -> str:
    """X_err log: ωx, ωy, ωz, vx, vy, vz per CSV line (no header; 0.01 s apart)."""
    x = np.asarray(xerr, dtype=float).reshape(-1, 6)
    # what np.savetxt(fmt="%.10e", delimiter=",") writes, formatted in one % instead of row by row
    return ("%.10e,%.10e,%.10e,%.10e,%.10e,%.10e\n" * len(x)) % tuple(x.ravel().tolist())


@dataclass
class ErrorStats:
    """How X_err converged (figures for README.txt and the tests)."""

    initial_position_m: float  #: |p_d - p| at t = 0
    initial_angle_deg: float  #: rotation between X and X_d at t = 0
    initial_norm: float  #: |X_err(0)|
    converged_time: float | None  #: first time after which |X_err| stays < 1e-3 [s]
    segment1_end: float  #: [s]
    grasp_time: float  #: the gripper starts closing [s]
    overshoot: tuple[float, ...]  #: per component: largest excursion past zero / |initial value|
    max_after_convergence: float  #: largest |X_err| after converged_time


def error_stats(result: Result) -> ErrorStats:
    """Convergence figures of a run's X_err."""
    e = result.xerr
    norm = np.linalg.norm(e, axis=1)
    above = np.flatnonzero(norm >= SETTLE_TOLERANCE)
    conv_line = 0 if len(above) == 0 else int(above[-1]) + 1
    converged = None if conv_line >= len(norm) else conv_line * DT
    X0 = end_effector_pose(result.configs[0])
    Xd0 = result.reference[0]
    R_d = Xd0[0:9].reshape(3, 3)
    p_d = Xd0[9:12]
    over = []
    for i in range(6):
        e0 = e[0, i]
        if abs(e0) < 1e-9:
            over.append(0.0)
            continue
        past = -np.sign(e0) * e[:, i]
        over.append(float(max(0.0, past.max()) / abs(e0)))
    plan = result.plan
    return ErrorStats(
        initial_position_m=float(np.linalg.norm(p_d - X0[:3, 3])),
        initial_angle_deg=math.degrees(rotation_angle(X0[:3, :3].T @ R_d)),
        initial_norm=float(norm[0]),
        converged_time=converged,
        segment1_end=plan.line_ranges()[0][1] * DT,
        grasp_time=plan.event_lines("close")[0] * DT,
        overshoot=tuple(over),
        max_after_convergence=float(norm[conv_line:].max()) if conv_line < len(norm) else float("nan"),
    )


def __getattr__(name: str) -> Any:
    """``outputs.error_plot``, ``outputs.figure_bytes`` and ``outputs.plot_files`` are ``plot``'s, importing
    matplotlib only when asked for."""
    if name in ("error_plot", "figure_bytes", "plot_files"):
        from . import plot

        return getattr(plot, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _fmt_vec(v: npt.ArrayLike, digits: int = 4) -> str:
    return "(" + ", ".join(f"{x:.{digits}f}" for x in np.asarray(v, dtype=float)) + ")"


def _gain_text(K: np.ndarray) -> str:
    d = gain_diagonal(K)
    if d is not None:
        if np.all(d == d[0]):
            return f"{d[0]:g}·I" if d[0] else "0"
        return "diag" + _fmt_vec(d, 3)
    return "full 6×6 " + np.array2string(K, precision=3)


def controller_name(result: Result) -> str:
    """The variant: 'feedforward only', 'feedforward + P', 'feedforward + PI', 'P only', 'PI only', ...

    From the gains and ``[controller] feedforward`` (the course page's five variants, and the rest).
    """
    kp, ki = bool(result.task.Kp.any()), bool(result.task.Ki.any())
    fb = {(False, False): "", (True, False): "P", (False, True): "I", (True, True): "PI"}[(kp, ki)]
    if result.task.feedforward:
        return "feedforward " + (f"+ {fb}" if fb else "only")
    return f"{fb} only" if fb else "no control (no feedforward, Kp = Ki = 0)"


def _settle_text(plan, task) -> str:
    seg1 = plan.segments[0].steps * DT
    if task.settle is not None:
        need = f"the task asks for at least {task.settle:.2f} s"
    elif plan.settle_capped:
        need = (f"the feedback needs more than {plan.settle:.0f} s to bring |X_err| below {SETTLE_TOLERANCE:g} "
                "(a slow integral mode): capped there")
    elif plan.settle > 0:
        need = f"the feedback needs {plan.settle:.2f} s (twice its time to |X_err| < {SETTLE_TOLERANCE:g})"
    else:
        need = "no feedback settling is needed"
    longer = "the motion" if plan.motion_time >= plan.settle else "the feedback"
    return (f"segment 1: {seg1:.2f} s, set by {longer} ({plan.motion_time:.2f} s for the motion at the "
            f"reference speeds; {need})")


def manipulability_text(result: Result) -> str:
    """The smallest manipulability of the arm along the run, and whether the singularity term was on."""
    mu = elbow_manipulability(result.configs[:, 5])
    i = int(np.argmin(mu))
    g = result.task.singularity_gain
    term = (f"singularity term on (gain {g:g} 1/s, acts below {ACTIVE_BELOW:.4f} m²)" if g > 0
            else "singularity term off")
    return (f"smallest arm manipulability μ = L2·L3·|sin θ3|: {mu[i]:.3g} m² ({mu[i] / ELBOW_AREA:.3f} of the "
            f"largest) at t = {i * DT:.2f} s; {term}")


def _initial_text(task) -> str:
    if not task.initial_on_reference:
        return ""
    return ' — computed for robot.initial = "on_reference": {e} exactly at Tse_initial'


def log_text(result: Result, verdict: Verdict, command: str, physics: tuple[Any, str | None] = (None, None)) -> str:
    """log.txt: how the program was called, with what, what it did (no timings: reproducible)."""
    if result.task.throw_target is not None:
        from .throw.report import replay_lines, throw_lines
    task, plan = result.task, result.plan
    st = error_stats(result)
    lines = [
        f"$ {command}",
        f"youbot-capstone {__version__}",
        f"task file: {task.source}",
        "",
        "--- task file ---",
        task.text.rstrip() if task.text.strip() else "(empty: every key at its default)",
        "--- end of task file ---",
        "",
        f"cube initial (x, y, θ): {_fmt_vec(task.cube_initial)}   goal: {_fmt_vec(task.cube_goal)}",
        f"robot initial: {_fmt_vec(task.robot_initial)}{_initial_text(task)}",
        f"controller: {controller_name(result)}, Kp = {_gain_text(task.Kp)}, Ki = {_gain_text(task.Ki)}, "
        f"k = {task.k}; J_e at each step's "
        + ("predicted midpoint (second order in Δt)" if task.jacobian_at == "midpoint" else "start (Euler)"),
        f"weights: wheels {task.wheel_weight:g}, joints {task.joint_weight:g}; posture gain "
        f"{task.posture_gain:g} 1/s; singular-value tolerance {task.sv_tolerance:g}",
        "joint limits: "
        + ("off" if task.joint_limits is None else ", ".join(
            f"J{j + 1} [{lo:g}, {hi:g}]" for j, (lo, hi) in enumerate(zip(task.joint_limits.lower,
                                                                           task.joint_limits.upper)))),
        f"speed limits: wheels {task.max_wheel_speed:g} rad/s, joints {task.max_joint_speed:g} rad/s",
        f"initial error: {st.initial_position_m:.4f} m, {st.initial_angle_deg:.2f}°, |X_err| = "
        f"{st.initial_norm:.4f}",
        f"symmetric grasp chosen: pick Rz({plan.pick_symmetry}·90°), place Rz({plan.place_symmetry}·90°)",
        _settle_text(plan, task),
        "reference segments:",
    ]
    start = 0
    for i, seg in enumerate(plan.segments, 1):
        lines.append(f"  {i}. {seg.name:22s} {seg.steps * DT:6.2f} s  (lines {start}-{start + seg.steps})")
        start += seg.steps
    lines += [
        "",
        "Generating animation csv file.",
        f"  {len(result.configs)} lines, {len(result.reference) - 1} control steps of {DT / task.k:g} s; "
        f"joint-limit zeroing in {result.limited_steps} steps, speed scaling in {result.scaled_steps}",
        f"  {manipulability_text(result)}",
        "Writing error plot data.",
        f"  |X_err| < {SETTLE_TOLERANCE:g} from t = "
        + (f"{st.converged_time:.2f} s" if st.converged_time is not None else "never")
        + f" (segment 1 ends at {st.segment1_end:.2f} s, the gripper closes at {st.grasp_time:.2f} s)",
        verdict.summary(),
        *(throw_lines(result) + replay_lines(*physics) if result.task.throw_target is not None else []),
        "Done.",
    ]
    return "\n".join(lines) + "\n"


def _obstacle_lines(result: Result, verdict: Verdict) -> list[str]:
    """What README.txt says about obstacles (nothing for a task without them)."""
    transits = getattr(result.plan, "transits", None)
    if transits is None:
        return []
    f = verdict.figures
    t1, t5 = transits.transit1, transits.transit5
    return [
        f"  Obstacles: {len(result.task.obstacles)}; segments 1 and 5 planned around them (OMPL RRT-Connect, "
        f"seed {result.task.planner_seed}: {t1.iterations} and {t5.iterations} iterations, "
        f"{t1.vertices} and {t5.vertices} vertices after shortcutting and smoothing); picked with grasp "
        f"{transits.pick.symmetry} and J1 = {transits.pick.standoff[3]:+.1f} rad, placed with grasp "
        f"{transits.place.symmetry} and J1 = {transits.place.standoff[3]:+.1f} rad.",
        f"  Smallest distance to an obstacle: {f.get('obstacle_clearance_mm', float('nan')):.1f} mm (the "
        f"{f.get('obstacle_clearance_part', '?')} at line {f.get('obstacle_clearance_line', '?')}); "
        f"clearance {1000 * result.task.clearance:.0f} mm.",
    ]


def readme_text(result: Result, verdict: Verdict, folder: str, physics: tuple[Any, str | None] = (None, None),
                task_arg: str | None = None) -> str:
    """README.txt of a results folder: controller, gains, cube poses, initial error, what it shows.

    ``task_arg`` is the TASK its replay and Reproduce commands name (default: ``folder``, which holds the
    task.toml); it is shell-quoted there, so the commands work when pasted.

    For a throw task also the throw's plan and ``physics`` = (its ``ReplayResult`` or None, why not).
    """
    task = result.task
    throw = task.throw_target is not None
    if throw:
        from .throw import report as throw_report
    st = error_stats(result)
    worst = max(range(6), key=lambda i: st.overshoot[i])
    conv = (f"|X_err| stays below {SETTLE_TOLERANCE:g} from t = {st.converged_time:.2f} s"
            if st.converged_time is not None else f"|X_err| never settles below {SETTLE_TOLERANCE:g}")
    shown = shlex.quote(folder if task_arg is None else task_arg)
    lines = [
        f"{folder} — youbot-capstone {__version__}",
        "",
        *([task.description.strip(), ""] if task.description.strip() else []),
        f"Controller: {controller_name(result)} (task-space, Eq. 13.37), Kp = {_gain_text(task.Kp)}, "
        f"Ki = {_gain_text(task.Ki)}",
        f"Cube initial (x, y, θ) = {_fmt_vec(task.cube_initial, 3)} (m, m, rad)",
        (f"Throw target (x, y) = {_fmt_vec(task.throw_target, 3)}" if throw
         else f"Cube goal    (x, y, θ) = {_fmt_vec(task.cube_goal, 3)}"),
        f"Robot initial configuration: {_fmt_vec(task.robot_initial, 3)}{_initial_text(task)}",
        f"Initial end-effector error from Tse_initial: {st.initial_position_m:.3f} m and "
        f"{st.initial_angle_deg:.1f}° (|X_err| = {st.initial_norm:.3f})",
        "",
        "What the run shows:",
        f"  {conv}; segment 1 ends at {st.segment1_end:.2f} s and the gripper closes at "
        f"{st.grasp_time:.2f} s.",
        f"  Largest overshoot past zero: {100 * st.overshoot[worst]:.1f} % of the initial value "
        f"({COMPONENTS[worst]}); per component: "
        + ", ".join(f"{c} {100 * o:.1f} %" for c, o in zip(COMPONENTS, st.overshoot)) + ".",
        f"  Kinematic check: {'right' if verdict.ok else 'WRONG'} — "
        + (("; ".join(verdict.problems)) if not verdict.ok else throw_report.check_sentence(verdict) if throw
           else f"grasp {verdict.figures['grasp_horizontal_mm']:.1f} mm / "
           f"{verdict.figures['grasp_vertical_mm']:.1f} mm from the grasp pose, release "
           f"{verdict.figures['release_position_mm']:.1f} mm and "
           f"{verdict.figures['release_yaw_deg']:.1f}° from the goal."),
        f"  Joint limits {'on' if task.joint_limits is not None else 'off'}; speeds at most "
        f"{verdict.figures.get('max_wheel_speed', 0):.1f} rad/s (wheels), "
        f"{verdict.figures.get('max_joint_speed', 0):.2f} rad/s (joints).",
        f"  The {manipulability_text(result)[0].lower()}{manipulability_text(result)[1:]}.",
        *_obstacle_lines(result, verdict),
        *(["", *throw_report.throw_lines(result), *throw_report.replay_lines(*physics)] if throw else []),
        "",
        "Files (all written by the program from task.toml):",
        f"  youbot.csv  CoppeliaSim Scene 6 CSV, {len(result.configs)} lines, 0.01 s apart",
        "  Xerr.csv    X_err (ωx, ωy, ωz, vx, vy, vz) for each CSV line",
        "  Xerr.pdf    plot of the six components of X_err against time (Xerr.png: the same)",
        "  log.txt     the program called with this input, and what it did",
        "",
        f"Physics (optional [sim] extra): `youbot-capstone replay {shown}` plays the CSV in the",
        "MuJoCo stand-in for Scene 6; render a video with",
        f"`youbot-capstone replay {shown} --video FILE.mp4`.",
        "",
        f"Reproduce: youbot-capstone run {shown}",
    ]
    return "\n".join(lines) + "\n"


def render_outputs(result: Result, verdict: Verdict, *, command: str, folder: str,
                   physics: tuple[Any, str | None] = (None, None), csv: str | None = None,
                   plotter: Any = None, task_arg: str | None = None) -> dict[str, bytes]:
    """All output files of a run, by name, as bytes (nothing is written yet).

    ``command`` and ``folder`` are user text: made safe (one line, no undecodable bytes) here, as is
    ``task_arg``, the TASK that README.txt's commands name (default: ``folder``, see ``readme_text``).
    ``physics`` is a throw task's replay (``ReplayResult`` or None, and why not), for README.txt and log.txt.
    ``csv`` is ``csv_text(result.configs)`` when the caller has it already (``run`` checks it).
    ``plotter`` is a started ``plot_process.PlotProcess`` to draw the plot (None: drawn here); if it
    fails the plot is drawn here after all, so the files are the same either way.
    """
    command, folder = safe_text(command), safe_text(folder)
    title = f"{folder}: {controller_name(result)}, Kp = {_gain_text(result.task.Kp)}, Ki = {_gain_text(result.task.Ki)}"
    data = plot_data(result, title)
    # the texts first: a plot process draws meanwhile
    texts = (
        (csv_text(result.configs) if csv is None else csv).encode(),
        xerr_text(result.xerr).encode(),
        log_text(result, verdict, command, physics).encode(),
        readme_text(result, verdict, folder, physics, None if task_arg is None else safe_text(task_arg)).encode(),
    )
    plots = plotter.plot_files(data) if plotter is not None else None
    if plots is None:
        from .plot import plot_files

        plots = plot_files(data)
    csv_bytes, xerr_bytes, log_bytes, readme_bytes = texts
    return {CSV_NAME: csv_bytes, XERR_NAME: xerr_bytes, PLOT_NAME: plots[PLOT_NAME], PNG_NAME: plots[PNG_NAME],
            LOG_NAME: log_bytes, README_NAME: readme_bytes}


def write_files(out_dir: str | os.PathLike[str], files: Mapping[str, bytes], option: str = "--out") -> list[Path]:
    """Write several files into ``out_dir`` all-or-nothing (``files.write_files``: all temporaries
    first, then all renames, the replaced files restored if one fails; never over a device or an
    input).  Every ``OSError`` is raised as ``files.OutputError`` naming ``option``."""
    return write_all(out_dir, files, option)
