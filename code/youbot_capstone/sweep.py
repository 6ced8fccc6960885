"""Random tasks from the envelope the program must handle, run and checked: ``youbot-capstone sweep``.

The envelope (issue "robust planning and control"):

* the robot starts at any heading with its chassis within 0.3 m of the origin, wheels at any angle,
  the arm anywhere in J1 ∈ [-0.5, 0.5], J2 ∈ [-0.4, 0.4], J3, J4 ∈ [-1.2, -0.3], J5 ∈ [-0.5, 0.5];
* the cube's start and goal anywhere on the floor 0.4-2.5 m from the robot's start (uniform in
  area), at any yaw; one task in ten turns the goal by exactly π from the start;
* ``Tse_initial`` and the gains are the defaults (the course's Tse_initial), as a user who only
  moves the cube would leave them.

Each task is run with ``simulate`` and judged by ``check_csv``; with ``physics`` also replayed in
MuJoCo.  Tasks are generated from ``numpy.random.default_rng([seed, i])``, so task i of a seed is
the same whatever N and the number of jobs.
"""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .task import dumps_toml, parse_task

__all__ = ["random_task_dict", "run_one", "run_sweep", "SweepOutcome"]

ENVELOPE = {
    "chassis_radius": 0.3,  # [m]
    "arm_box": [(-0.5, 0.5), (-0.4, 0.4), (-1.2, -0.3), (-1.2, -0.3), (-0.5, 0.5)],  # [rad]
    "cube_distance": (0.4, 2.5),  # [m] from the robot's start
    "half_turn_share": 0.1,
}


def _floor_point(rng: np.random.Generator, centre: np.ndarray) -> list[float]:
    lo, hi = ENVELOPE["cube_distance"]
    d = math.sqrt(rng.uniform(lo * lo, hi * hi))  # uniform in area
    bearing = rng.uniform(-math.pi, math.pi)
    return [float(centre[0] + d * math.cos(bearing)), float(centre[1] + d * math.sin(bearing))]


def random_task_dict(seed: int, index: int) -> dict[str, Any]:
    """Task ``index`` of the sweep with ``seed``, as the dict of a task file."""
    rng = np.random.default_rng([seed, index])
    rho = ENVELOPE["chassis_radius"] * math.sqrt(rng.uniform())
    ang = rng.uniform(-math.pi, math.pi)
    chassis = np.array([rng.uniform(-math.pi, math.pi), rho * math.cos(ang), rho * math.sin(ang)])
    arm = [rng.uniform(lo, hi) for lo, hi in ENVELOPE["arm_box"]]
    wheels = rng.uniform(-math.pi, math.pi, 4).tolist()
    start_yaw = rng.uniform(-math.pi, math.pi)
    if rng.uniform() < ENVELOPE["half_turn_share"]:
        goal_yaw = start_yaw + math.pi
    else:
        goal_yaw = rng.uniform(-math.pi, math.pi)
    return {
        "description": f"sweep seed {seed} task {index}",
        "cube": {
            "initial": _floor_point(rng, chassis[1:]) + [float(start_yaw)],
            "goal": _floor_point(rng, chassis[1:]) + [float(goal_yaw)],
        },
        "robot": {"initial": chassis.tolist() + arm + wheels + [0.0]},
    }


@dataclass
class SweepOutcome:
    """One task's result."""

    index: int
    ok: bool
    problems: list[str] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)
    toml: str = ""
    seconds: float = 0.0


def run_one(args: tuple[int, int, bool]) -> SweepOutcome:
    """Generate, run and check one task (top-level so worker processes can call it)."""
    from .check import check_csv
    from .simulation import simulate

    seed, index, physics = args
    t0 = time.perf_counter()
    data = random_task_dict(seed, index)
    toml = dumps_toml(data)
    try:
        task = parse_task(data, source=f"sweep:{seed}:{index}", text=toml)
        result = simulate(task)
        configs = np.round(result.configs, 8)  # the values the CSV's 8 decimals hold
        verdict = check_csv(task, configs)
        problems, figures = list(verdict.problems), dict(verdict.figures)
        figures["lines"] = len(configs)
        if physics:
            from .physics.replay import replay

            rep = replay(task, configs)
            figures["physics_position_mm"] = 1000 * rep.position_error_m
            figures["physics_yaw_deg"] = math.degrees(rep.yaw_error_rad)
            figures["physics_slip_mm"] = 1000 * rep.max_slip_m
            if not rep.success:
                problems.append(
                    f"physics: the cube ended {1000 * rep.position_error_m:.1f} mm and "
                    f"{math.degrees(rep.yaw_error_rad):.1f}° from the goal"
                )
    except Exception as exc:  # a task the program refuses or crashes on is a failure to report
        problems, figures = [f"{type(exc).__name__}: {exc}"], {}
    return SweepOutcome(index, not problems, problems, figures, toml, time.perf_counter() - t0)


_WORST = [
    ("grasp_horizontal_mm", "grasp, horizontal", "mm", abs),
    ("grasp_vertical_mm", "grasp, vertical", "mm", abs),
    ("grasp_axis_deg", "closing axis", "°", abs),
    ("grasp_hold_mm", "motion during close", "mm", abs),
    ("release_position_mm", "release position", "mm", abs),
    ("release_yaw_deg", "release yaw", "°", abs),
    ("release_height_mm", "release height", "mm", abs),
    ("release_hold_mm", "motion during open", "mm", abs),
    ("max_wheel_speed", "wheel speed", "rad/s", abs),
    ("max_joint_speed", "joint speed", "rad/s", abs),
    ("joint_limit_excess_rad", "joint-limit excess", "rad", abs),
    ("odometry_error", "odometry error", "", abs),
    ("self_clearance_mm", "self-clearance (smallest)", "mm", lambda v: -v),
    ("physics_position_mm", "physics: cube position error", "mm", abs),
    ("physics_yaw_deg", "physics: cube yaw error", "°", abs),
    ("physics_slip_mm", "physics: slip in the grasp", "mm", abs),
]


def _bar(done: int, total: int, failed: int, t0: float) -> str:
    width = 30
    filled = int(width * done / total)
    rate = done / max(1e-9, time.perf_counter() - t0)
    return (f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total}  failed {failed}  "
            f"{rate:.1f} tasks/s")


def summarise(outcomes: list[SweepOutcome], elapsed: float) -> list[str]:
    """The sweep's report: success rate, worst figures, failures."""
    n = len(outcomes)
    ok = sum(o.ok for o in outcomes)
    lines = [f"{ok}/{n} tasks right ({100.0 * ok / n:.1f} %) in {elapsed:.1f} s "
             f"({elapsed / n * 1000:.0f} ms a task of wall time)"]
    lines.append("worst figures over all tasks:")
    for key, label, unit, f in _WORST:
        vals = [(f(o.figures[key]), o.figures[key], o.index) for o in outcomes if key in o.figures]
        if vals:
            _, v, i = max(vals)
            lines.append(f"  {label:30s} {abs(v) if f is abs else v:10.4g} {unit:6s} (task {i})")
    return lines


def run_sweep(n: int, *, seed: int = 0, jobs: int = 1, physics: bool = False, out: Path | None = None,
              progress: bool = True) -> int:
    """Run ``n`` random tasks; print the report; 0 if all were right, else 1."""
    t0 = time.perf_counter()
    work = [(seed, i, physics) for i in range(n)]
    outcomes: list[SweepOutcome] = []
    failed = 0
    show = progress and n > 1

    def collect(o: SweepOutcome) -> None:
        nonlocal failed
        outcomes.append(o)
        failed += not o.ok
        if show:
            print(_bar(len(outcomes), n, failed, t0), end="", file=sys.stderr, flush=True)

    if jobs <= 1:
        for w in work:
            collect(run_one(w))
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            for o in pool.map(run_one, work, chunksize=max(1, min(16, n // (4 * jobs) or 1))):
                collect(o)
    if show:
        print(file=sys.stderr)
    elapsed = time.perf_counter() - t0
    outcomes.sort(key=lambda o: o.index)
    report = summarise(outcomes, elapsed)
    failures = [o for o in outcomes if not o.ok]
    if out is not None:
        fail_dir = out / "failures"
        if failures:
            fail_dir.mkdir(parents=True, exist_ok=True)
        for o in failures:
            (fail_dir / f"task_{seed}_{o.index:05d}.toml").write_text(o.toml)
        (out / "sweep.txt").write_text("\n".join(report) + "\n")
    print("\n".join(report))
    for o in failures[:20]:
        where = f" (saved as {out / 'failures' / f'task_{seed}_{o.index:05d}.toml'})" if out else ""
        print(f"\nFAILED task {o.index}{where}: " + "; ".join(o.problems))
        print(o.toml.rstrip())
    if len(failures) > 20:
        print(f"\n... and {len(failures) - 20} more failures" + (f" in {out / 'failures'}" if out else ""))
    return 0 if not failures else 1


if __name__ == "__main__":  # pragma: no cover - convenience
    raise SystemExit(run_sweep(int(sys.argv[1]) if len(sys.argv) > 1 else 10, jobs=os.cpu_count() or 1))
