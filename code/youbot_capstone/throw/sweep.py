"""Random throw tasks for ``youbot-capstone sweep N --throw``, and the report of their landings.

Task ``index`` of a seed is the general sweep's task (robot start, cube start from its envelope)
with the goal replaced by a throw target drawn uniformly in area within ``TARGET_RADIUS`` of the
cube's start, at any bearing: the supported envelope (``swing.aim`` turns the chassis toward the
target and drives it along the line to the target when the target is nearer or farther than the
swing reaches from where the lift ends).  Each is run, checked and replayed (physics is implied).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..envelope import random_task_dict

__all__ = ["TARGET_RADIUS", "random_throw_task_dict", "replay_throw", "throw_summary"]

TARGET_RADIUS = 2.5  # [m] targets anywhere within this distance of the cube's start


def random_throw_task_dict(seed: int, index: int) -> dict[str, Any]:
    """Task ``index`` of the throw sweep with ``seed``, as the dict of a task file."""
    data = random_task_dict(seed, index)
    cube = data["cube"]
    del cube["goal"]
    rng = np.random.default_rng([seed, index, 13])  # its own stream: the pick stays the general sweep's
    d = TARGET_RADIUS * math.sqrt(rng.uniform())
    bearing = rng.uniform(-math.pi, math.pi)
    x, y = cube["initial"][0], cube["initial"][1]
    data["throw"] = {"target": [float(x + d * math.cos(bearing)), float(y + d * math.sin(bearing))]}
    data["description"] = f"throw sweep seed {seed} task {index}"
    return data


def replay_throw(task: Any, configs: np.ndarray, figures: dict[str, Any], plan: Any = None) -> list[str]:
    """Replay a throw at the default step and at half of it; add its figures; return its problems."""
    from ..physics.replay import replay

    rep = replay(task, configs)
    fine = replay(task, configs, timestep=rep.timestep_s / 2)
    throw = getattr(plan, "throw", None)
    if throw is not None:
        figures["throw_speed"] = throw.speed
    if rep.landing_error_m is not None:
        figures["landing_error_mm"] = 1000 * rep.landing_error_m
        figures["flight_m"] = rep.flight_distance_m
    if rep.landing_point is not None and fine.landing_point is not None:
        figures["landing_dt_shift_mm"] = 1000 * math.hypot(rep.landing_point[0] - fine.landing_point[0],
                                                           rep.landing_point[1] - fine.landing_point[1])
    return [] if rep.success else ["physics: " + "; ".join(rep.reasons)]


def throw_summary(figures: list[dict[str, Any]], n: int) -> list[str]:
    """Report lines over the throw figures of a sweep of ``n`` tasks: landing error median / 90th
    percentile / worst, and how many landed within 5 cm (of all n: a refused or crashed task counts
    as a miss)."""
    errs = np.array([f["landing_error_mm"] for f in figures if f.get("landing_error_mm") is not None])
    lines: list[str] = []
    if n == 0:
        return lines
    landed = len(errs)
    within = int((errs <= 50.0).sum()) if landed else 0
    lines.append(f"throws: {within}/{n} landed within 50 mm of the target ({100.0 * within / n:.1f} %)")
    if landed:
        worst = int(np.argmax(errs))
        lines.append(
            f"  landing error: median {np.median(errs):.1f} mm, 90th percentile {np.percentile(errs, 90):.1f} mm, "
            f"worst {errs[worst]:.1f} mm"
        )
    flights = [f["flight_m"] for f in figures if f.get("flight_m") is not None]
    if flights:
        lines.append(f"  flight: {min(flights):.2f}-{max(flights):.2f} m")
    shifts = np.array([f["landing_dt_shift_mm"] for f in figures if f.get("landing_dt_shift_mm") is not None])
    if len(shifts):
        lines.append(f"  landing shift between a 2 ms and a 1 ms physics step: median {np.median(shifts):.1f} mm, "
                     f"worst {shifts.max():.1f} mm")
    speeds = [f["throw_speed"] for f in figures if f.get("throw_speed") is not None]
    if speeds:
        lines.append(f"  speed parameter s: {min(speeds):.3f}-{max(speeds):.3f}")
    return lines
