"""One CSV replayed in one engine, or in several and compared: a sweep's figures and problems (``sweep --physics``).

``replay_figures(task, configs, "all")`` replays in MuJoCo, Bullet and ODE and compares (``"both"``:
MuJoCo and Bullet): the verdicts must agree, and the landing points are reported (``engines_gap_mm``,
the largest distance between two engines' final cube centres, and each pair's ``gap_<a>_<b>_mm``).
A disagreement is a problem of that task, so the sweep prints it with the task file: a finding to
explain, not to tune away.  Each engine replays at its own default step (``Backend.default_timestep``).
"""

from __future__ import annotations

import itertools
import math
from typing import Any

import numpy as np

from .replay import ReplayResult, replay

__all__ = ["ENGINE_CHOICES", "PREFIX", "engines_of", "replay_figures"]

#: What ``sweep --engine`` accepts: one engine, both (MuJoCo and Bullet) or all three (compared).
ENGINE_CHOICES = ("mujoco", "bullet", "ode", "both", "all")

#: Figure-key prefix of each engine's results (MuJoCo keeps the sweep's original "physics_" keys).
PREFIX = {"mujoco": "physics", "bullet": "bullet", "ode": "ode"}

_GROUPS = {"both": ("mujoco", "bullet"), "all": ("mujoco", "bullet", "ode")}


def engines_of(choice: str) -> tuple[str, ...]:
    """The engines a choice of ``ENGINE_CHOICES`` replays in, MuJoCo first.

    Example Input: ``engines_of("all")``
    Output: ``("mujoco", "bullet", "ode")``
    """
    if choice not in ENGINE_CHOICES:
        raise ValueError(f"engine must be one of {', '.join(ENGINE_CHOICES)}, got {choice!r}")
    return _GROUPS.get(choice, (choice,))


def _describe(r: ReplayResult) -> str:
    verdict = "arrives" if r.success else "fails"
    return f"{r.engine} {verdict} ({1000 * r.position_error_m:.1f} mm, {math.degrees(r.yaw_error_rad):.1f}°)"


def replay_figures(task: Any, configs: np.ndarray, choice: str = "mujoco") -> tuple[dict[str, Any], list[str]]:
    """(figures, problems) of replaying ``configs`` in the engine(s) of ``choice``.

    Per engine: ``<prefix>_position_mm``, ``<prefix>_yaw_deg``, ``<prefix>_slip_mm`` and
    ``<prefix>_success`` (prefix ``physics`` for MuJoCo, ``bullet``, ``ode``).  With several:
    ``engines_agree`` (every verdict the same), ``engines_gap_mm`` (the largest horizontal distance
    between two engines' final cube centres) and ``gap_<a>_<b>_mm`` for each pair.  Problems: each
    engine's failure, and a disagreement.
    """
    results = {e: replay(task, configs, engine=e) for e in engines_of(choice)}
    figures: dict[str, Any] = {}
    problems: list[str] = []
    for engine, r in results.items():
        key = PREFIX[engine]
        figures[f"{key}_position_mm"] = 1000 * r.position_error_m
        figures[f"{key}_yaw_deg"] = math.degrees(r.yaw_error_rad)
        figures[f"{key}_slip_mm"] = 1000 * r.max_slip_m
        figures[f"{key}_success"] = bool(r.success)
        if not r.success:
            prefix = "physics" if len(results) == 1 else f"physics ({engine})"
            problems.append(
                f"{prefix}: the cube ended {1000 * r.position_error_m:.1f} mm and "
                f"{math.degrees(r.yaw_error_rad):.1f}° from the goal"
            )
    if len(results) > 1:
        verdicts = {r.success for r in results.values()}
        figures["engines_agree"] = len(verdicts) == 1
        gaps = {}
        for (a, ra), (b, rb) in itertools.combinations(results.items(), 2):
            gaps[f"gap_{a}_{b}_mm"] = 1000 * math.dist(ra.cube_final[:2], rb.cube_final[:2])
        figures["engines_gap_mm"] = max(gaps.values())
        if len(results) > 2:
            figures.update(gaps)
        if len(verdicts) > 1:
            problems.append("the engines disagree: " + ", ".join(_describe(r) for r in results.values()))
    return figures, problems
