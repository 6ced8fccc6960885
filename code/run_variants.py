"""Runscript for results/variants: the course page's five controller variants on the default task,
and its feedforward test from an exact start.

Usage (from the repository root, after `pip install -e ".[sim]"`: the table has a physics column)::

    python code/run_variants.py             # writes results/variants/{Xerr_variants.png, .pdf, README.txt}
                                            # and each variant's task.toml in results/variants/<variant>/
    python code/run_variants.py --out DIR   # ... into DIR instead

The page ("Final Step"): "Once you get good behavior with feedforward-plus-P control, try
experimenting with other variants: P control only; PI control only; and feedforward-plus-PI
control."  Each variant is the default cube task from the start of results/best (0.46 m and 45°
from T_se,initial) with segment 1 fixed at results/best's 9.10 s, so all five track the same
reference and differ only in the controller.  A sixth run is the page's "Testing feedforward
control": feedforward only with {e} starting exactly on the reference (robot.initial =
"on_reference").  Each variant's task file reproduces its run:

    youbot-capstone run results/variants/p_only --out /tmp/p_only
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np

FOLDER = Path(__file__).resolve().parent.parent / "results" / "variants"
CONVERGED = 1e-3  # |X_err| counted as converged (settling.SETTLE_TOLERANCE)
SEGMENT1 = 9.10  # [s] results/best's segment 1, fixed for every variant (trajectory.settle)

#: (folder, name, gains and feedforward, why these gains).  Kp and Ki in 1/s and 1/s².
VARIANTS = [
    ("ff_only", "feedforward only", {"Kp": 0.0, "Ki": 0.0, "feedforward": True},
     "nothing corrects the initial error"),
    ("ff_p", "feedforward + P", {"Kp": 1.5, "Ki": 0.0, "feedforward": True},
     "results/best's controller"),
    ("ff_pi", "feedforward + PI", {"Kp": 1.5, "Ki": 2.0, "feedforward": True},
     "results/overshoot's gains: damping ratio 0.53"),
    ("p_only", "P only", {"Kp": 10.0, "Ki": 0.0, "feedforward": False},
     "stiff enough to grasp: its lag while moving is about V_d/Kp"),
    ("pi_only", "PI only", {"Kp": 10.0, "Ki": 25.0, "feedforward": False},
     "the same Kp, critically damped integral (Ki = Kp²/4)"),
    # not one of the five: the page's "Testing feedforward control", {e} starting exactly on the reference
    ("ff_only_exact", "feedforward only, exact start", {"Kp": 0.0, "Ki": 0.0, "feedforward": True,
                                                         "start": "on_reference"},
     "the page's feedforward test: robot.initial = on_reference"),
]
BEST_START = "[0.5, -0.2, 0.1, 0.0, -0.3, -0.6, -1.3, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0]"  # results/best's

TASK_TEMPLATE = """\
# results/variants/{folder}: {name} on the default cube task.
# Written by code/run_variants.py; reproduce with: youbot-capstone run results/variants/{folder} --out DIR
description = "Controller variant '{name}' ({why}); segment 1 fixed at {segment1:.2f} s as in results/best."

[cube]
initial = [1.0, 0.0, 0.0]
goal = [0.0, -1.0, -1.5707963267948966]

[robot]
initial = {start}

[trajectory]
Tse_initial = [[0, 0, 1, 0], [0, 1, 0, 0], [-1, 0, 0, 0.5], [0, 0, 0, 1]]
settle = {segment1:.2f}

[controller]
Kp = {Kp!r}
Ki = {Ki!r}
feedforward = {feedforward}
"""


def task_text(folder: str, name: str, keys: dict, why: str) -> str:
    """The task.toml of one variant."""
    start = f'"{keys["start"]}"' if "start" in keys else BEST_START
    return TASK_TEMPLATE.format(folder=folder, name=name, why=why, segment1=SEGMENT1, Kp=float(keys["Kp"]),
                                Ki=float(keys["Ki"]), feedforward="true" if keys["feedforward"] else "false",
                                start=start)


def run_variant(task):
    """Simulate, check and replay one variant: (result, row of the table)."""
    from youbot_capstone.check import check_csv
    from youbot_capstone.csv_io import csv_text
    from youbot_capstone.outputs import error_stats
    from youbot_capstone.physics.replay import replay
    from youbot_capstone.simulation import simulate

    result = simulate(task)
    written = np.loadtxt(csv_text(result.configs).splitlines(), delimiter=",")  # as Scene 6 reads it
    verdict = check_csv(task, written)
    physics = replay(task, written)
    st = error_stats(result)
    norm = np.linalg.norm(result.xerr, axis=1)
    seg2 = result.segment_lines[1][0]
    if norm[0] < 1e-9:  # starts on the reference: say how far it drifts instead
        converged = f"starts at 0, drifts to {norm.max():.1e}"
    else:
        converged = "never" if st.converged_time is None else f"{st.converged_time:.2f} s"
    row = {
        "converged": converged,
        "overshoot": f"{100 * max(st.overshoot):.1f} %",
        "steady": f"{norm[seg2:].max():.1e}",
        "check": "right" if verdict.ok else f"wrong: {verdict.problems[0]}",
        "physics": (f"cube at the goal ({1000 * physics.position_error_m:.1f} mm off)" if physics.success
                    else f"cube NOT at the goal ({1000 * physics.position_error_m:.0f} mm off)"),
    }
    return result, row


#: one colour a controller (Okabe-Ito, distinguishable in colour-blind vision); the event marks are black
EXACT = 1e-12  # |X_err| below this at t = 0 is a start on the reference (float rounding, not an error)
VARIANT_COLOURS = ["#0072B2", "#E69F00", "#009E73", "#D55E00", "#CC79A7", "#56B4E9"]


def variants_figure(results: list, names: list[str]):
    """|X_err| of each variant against time, with the segment boundaries and the gripper events.

    One colour a controller; the gripper events are black (dashed: closes, dash-dotted: opens) and
    the segment boundaries thin grey, so no mark shares a colour with a curve; the legend sits to
    the right of the axes, outside the curves; the log axis shows every value of every curve
    (``plot.log_limits``).
    """
    from matplotlib.figure import Figure

    from youbot_capstone.plot import log_limits

    curves = []
    for result, name in zip(results, names):
        norm = np.linalg.norm(result.xerr, axis=1)
        if norm[0] < EXACT:  # starts on the reference: 0 at t = 0 (rounding), drawn from the next line
            curves.append((result.times[1:], norm[1:], f"{name}\n(|X_err| = {norm[0]:.0e} at t = 0)"))
        else:
            curves.append((result.times, norm, name))
    lo, hi = log_limits(np.concatenate([norm for _, norm, _ in curves]))
    fig = Figure(figsize=(11.0, 5.5))
    ax = fig.subplots()
    for (times, norm, label), colour in zip(curves, VARIANT_COLOURS):
        ax.semilogy(times, norm, linewidth=1.3, color=colour, label=label)
    ax.axhline(CONVERGED, color="0.45", linestyle=(0, (6, 2, 1, 2)), linewidth=0.9,
               label=f"|X_err| = {CONVERGED:g}")
    ranges = results[0].segment_lines  # every variant tracks the same reference
    for i, (first, last) in enumerate(ranges):
        if i:
            ax.axvline(first * 0.01, color="0.75", linestyle="-", linewidth=0.7, zorder=0.5)
        ax.annotate(f"{i + 1}", (0.5 * (first + last) * 0.01, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(0, 2), textcoords="offset points", ha="center", va="bottom", fontsize=8, color="0.3")
    for line, style, label in ((ranges[2][0] + 1, "--", "gripper closes"), (ranges[6][0] + 1, "-.", "gripper opens")):
        ax.axvline(line * 0.01, color="k", linestyle=style, linewidth=1.0, label=label)
    ax.set_xlim(0.0, results[0].times[-1])
    ax.set_ylim(lo, hi)
    ax.set_xlabel("time [s]   (numbers on top: trajectory segments)")
    ax.set_ylabel("|X_err|  (log)")
    ax.grid(True, which="major", alpha=0.3)
    ax.grid(True, which="minor", alpha=0.1)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8.5, borderaxespad=0.0)
    fig.suptitle("Controller variants on the default task (start 0.46 m, 45° off; the last: exact start)")
    fig.subplots_adjust(left=0.07, right=0.78, bottom=0.1, top=0.88)
    return fig


def readme_text(rows: list[dict], shown: str) -> str:
    """results/variants/README.txt: the table and what each variant shows."""
    head = ["variant", "gains", "|X_err| < 1e-3 from", "largest overshoot", "max |X_err|, segments 2-8",
            "kinematic check", "physics replay"]
    table = [[r["name"], r["gains"], r["converged"], r["overshoot"], r["steady"], r["check"], r["physics"]]
             for r in rows]
    widths = [max(len(h), *(len(t[i]) for t in table)) for i, h in enumerate(head)]

    def line(cells):
        return "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()

    out = [
        "variants — the course page's controller variants on the default cube task",
        "",
        "The page's five variants start where results/best starts ({e} 0.46 m and 45° from T_se,initial);",
        "the last row is the page's feedforward test, {e} starting exactly on the reference",
        '(robot.initial = "on_reference").  All track the same reference (segment 1 fixed at '
        f"{SEGMENT1:.2f} s).",
        "Xerr_variants.png (and .pdf): |X_err| of each against time, segments and gripper events marked.",
        "",
        line(head),
        line(["-" * w for w in widths]),
        *(line(t) for t in table),
        "",
        "Gains [1/s, 1/s²], and why:",
        *(f"  {r['name']}: {r['why']}" for r in rows),
        "",
        "Largest overshoot: the largest excursion of an X_err component past zero, as a share of its",
        "initial value; without feedforward it is mostly lag behind the moving reference (the error",
        "changes sign when the reference starts moving), not ringing.  Kinematic check: this project's",
        "planning rules (youbot-capstone check); physics replay: the MuJoCo stand-in for Scene 6",
        "(youbot-capstone replay), which judges only where the cube ends.",
        "",
        "Each variant's task file: <variant>/task.toml; reproduce one with",
        f"  youbot-capstone run {shown}/<variant> --out DIR",
        f"and all of this with: python code/run_variants.py{'' if shown == 'results/variants' else ' --out ' + shown}",
    ]
    return "\n".join(out) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", metavar="DIR", help="output folder (default: results/variants)")
    args = parser.parse_args(argv)
    from youbot_capstone.physics.scene import MissingSimDependency, import_mujoco

    try:  # the table's physics column needs MuJoCo: say so before anything is written
        import_mujoco()
    except MissingSimDependency as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    from youbot_capstone.outputs import write_files
    from youbot_capstone.plot import figure_bytes
    from youbot_capstone.task import load_task

    out = Path(args.out) if args.out else FOLDER
    shown = os.path.relpath(out) if out.resolve().is_relative_to(Path.cwd()) else str(out)
    results, rows = [], []
    for folder, name, keys, why in VARIANTS:
        (out / folder).mkdir(parents=True, exist_ok=True)
        write_files(out / folder, {"task.toml": task_text(folder, name, keys, why).encode()})
        task = load_task(out / folder)
        result, row = run_variant(task)
        ff = "" if keys["feedforward"] else ", no feedforward"
        row.update(name=name, gains=f"Kp = {keys['Kp']:g}, Ki = {keys['Ki']:g}{ff}", why=why)
        results.append(result)
        rows.append(row)
        print(f"{name:18s} {row['converged']:>8s}  overshoot {row['overshoot']:>7s}  segments 2-8 {row['steady']}  "
              f"check {row['check']}; {row['physics']}", flush=True)
    fig = variants_figure(results, [r["name"] for r in rows])
    write_files(out, {
        "Xerr_variants.png": figure_bytes(fig, "png"),  # the run's own writer: no date, RGB PNG
        "Xerr_variants.pdf": figure_bytes(fig, "pdf"),
        "README.txt": readme_text(rows, shown).encode(),
    })
    print(f"wrote Xerr_variants.png, Xerr_variants.pdf, README.txt and {len(VARIANTS)} task files to {shown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
