"""A top view of a task with obstacles: footprints, the planned chassis path, the driven one.

Library code: a ``matplotlib.figure.Figure``, never pyplot.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from ..youbot import CUBE_SIZE

__all__ = ["top_view_figure"]


def _rect(x: float, y: float, phi: float, hx: float, hy: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ np.array([[c, s], [-s, c]]) + (x, y)


#: the planned chassis paths: (colour, label) of segments 1 and 5
PLANNED = (("tab:blue", "planned chassis path, segment 1 (to the cube)"),
           ("tab:orange", "planned chassis path, segment 5 (to the goal)"))
OUTLINE = "0.45"  #: the chassis outlines: grey, a colour no path or marker has


def obstacle_label(i: int, ob) -> str:
    """The words written on obstacle ``i``: what it is, its size and height.

    Example Input: ``obstacle_label(0, Obstacle(kind="box", center=(0.72, 0.0), height=0.3, size=(0.1, 0.9)))``
    Output: ``"obstacle 1\nbox 0.10 × 0.90 m\n0.30 m high"``
    """
    shape = (f"box {ob.size[0]:.2f} × {ob.size[1]:.2f} m" if ob.kind == "box"
             else f"cylinder r = {ob.radius:.2f} m")
    return f"obstacle {i + 1}\n{shape}\n{ob.height:.2f} m high"


def top_view_figure(task, configs: npt.ArrayLike, plan=None, *, every: float = 2.0) -> Figure:
    """Obstacles (grey, each labelled in words), the clearance around them (dashed), the cube's start
    (blue) and goal (green), the planned chassis paths of segments 1 and 5 (from ``plan.transits``)
    and the CSV's chassis path, with the chassis outline (grey) every ``every`` seconds; the legend
    below the axes, every item in the colour it has in the drawing."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    C = np.asarray(configs, dtype=float)
    fig = Figure(figsize=(7.5, 8.0), dpi=110)
    ax = fig.add_subplot(1, 1, 1)
    handles = []
    for i, ob in enumerate(task.obstacles):
        outline = ob.footprint()
        ax.add_patch(Polygon(outline, closed=True, facecolor="0.55", edgecolor="0.25", zorder=2))
        cx, cy = ob.center
        # the words above the obstacle, on a white box, so that they read over paths and outlines
        top = outline[np.argmax(outline[:, 1])]
        ax.annotate(obstacle_label(i, ob), (cx, float(top[1]) + task.clearance), xytext=(0, 4),
                    textcoords="offset points", ha="center", va="bottom", fontsize=7, color="0.1", zorder=7,
                    bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": "0.4", "lw": 0.5, "alpha": 0.85})
        # the clearance band: the footprint grown by the clearance
        if ob.kind == "cylinder":
            a = np.linspace(0, 2 * math.pi, 90)
            r = ob.radius + task.clearance
            ring = np.stack((cx + r * np.cos(a), cy + r * np.sin(a)), axis=1)
        else:
            grown = ob.size[0] / 2 + task.clearance, ob.size[1] / 2 + task.clearance
            ring = np.vstack((_rect(cx, cy, ob.yaw, *grown), _rect(cx, cy, ob.yaw, *grown)[:1]))
        ax.plot(ring[:, 0], ring[:, 1], "--", color="0.45", lw=0.7, zorder=2)
    if task.obstacles:
        handles.append(Patch(facecolor="0.55", edgecolor="0.25", label="obstacle"))
        handles.append(Line2D([], [], ls="--", color="0.45", lw=0.7,
                              label=f"clearance {1000 * task.clearance:.0f} mm around it"))
    for pose, colour, label in ((task.cube_initial, "tab:blue", "cube start"), (task.cube_goal, "tab:green", "goal")):
        sq = _rect(float(pose[0]), float(pose[1]), float(pose[2]), CUBE_SIZE / 2, CUBE_SIZE / 2)
        ax.add_patch(Polygon(sq, closed=True, facecolor=colour, edgecolor="k", lw=0.5, zorder=4))
        ax.annotate(label, (float(pose[0]), float(pose[1])), xytext=(0, -10), textcoords="offset points",
                    ha="center", va="top", fontsize=7, color=colour, zorder=7)
        handles.append(Patch(facecolor=colour, edgecolor="k", lw=0.5, label=label))
    step = max(1, int(round(every / 0.01)))
    for q in C[::step]:
        box = _rect(q[1], q[2], q[0], 0.30, 0.20)
        ax.add_patch(Polygon(box, closed=True, fill=False, edgecolor=OUTLINE, lw=0.6, alpha=0.8, zorder=3))
    handles.append(Patch(fill=False, edgecolor=OUTLINE, lw=0.6, label=f"chassis outline every {every:g} s"))
    transits = getattr(plan, "transits", None) if plan is not None else None
    if transits is not None:
        for path, (colour, label) in zip((transits.transit1.configs, transits.transit5.configs), PLANNED):
            handles += ax.plot(path[:, 1], path[:, 2], "-", color=colour, lw=2.6, alpha=0.6, zorder=4, label=label)
    handles += ax.plot(C[:, 1], C[:, 2], "k-", lw=0.8, zorder=5, label="chassis path driven (the CSV)")
    handles += ax.plot(C[0, 1], C[0, 2], "ko", ms=4, ls="none", zorder=5, label="chassis start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.06)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, lw=0.3)
    fig.legend(handles=handles, loc="lower center", ncol=2, fontsize=7.5, frameon=False)
    ax.set_title(f"Top view: obstacles, the planned and the driven chassis paths\n"
                 f"(clearance {1000 * task.clearance:.0f} mm, chassis outline every {every:g} s)", fontsize=9)
    fig.subplots_adjust(left=0.1, right=0.97, top=0.93, bottom=0.2)
    return fig
