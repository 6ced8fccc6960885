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


def variants_figure(results: list, names: list[str]):
    """|X_err| of each variant against time, with the segment boundaries and the gripper events."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 5.5))
    ax = fig.subplots()
    for result, name in zip(results, names):
        ax.semilogy(result.times, np.maximum(np.linalg.norm(result.xerr, axis=1), 1e-9), linewidth=1.3, label=name)
    ax.axhline(CONVERGED, color="0.4", linestyle="-.", linewidth=0.9, label=f"{CONVERGED:g}")
    ranges = results[0].segment_lines  # every variant tracks the same reference
    for i, (first, last) in enumerate(ranges):
        if i:
            ax.axvline(first * 0.01, color="0.6", linestyle=":", linewidth=0.8)
        ax.annotate(f"{i + 1}", (0.5 * (first + last) * 0.01, 1.0), xycoords=("data", "axes fraction"),
                    ha="center", va="bottom", fontsize=8, color="0.35")
    ax.axvline((ranges[2][0] + 1) * 0.01, color="tab:green", linestyle="--", linewidth=1.0, label="gripper closes")
    ax.axvline((ranges[6][0] + 1) * 0.01, color="tab:red", linestyle="--", linewidth=1.0, label="gripper opens")
    ax.set_xlabel("time [s]   (numbers on top: trajectory segments)")
    ax.set_ylabel("|X_err|")
    ax.set_ylim(1e-7, 3.0)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(loc="lower left", fontsize=8, ncol=2)
    fig.suptitle("Controller variants on the default task (start 0.46 m, 45° off; the last: exact start)")
    fig.tight_layout()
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
