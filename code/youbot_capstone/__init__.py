"""youbot-capstone: the Modern Robotics capstone, mobile manipulation with the KUKA youBot.

The milestone functions and the full program, importable from the package::

    from youbot_capstone import NextState, TrajectoryGenerator, FeedbackControl, load_task, simulate
    result = simulate(load_task("results/best"))
    result.configs          # (N, 13) rows of the CoppeliaSim Scene 6 CSV

``NextState``, ``TrajectoryGenerator`` and ``FeedbackControl`` are the course's names of the three
milestone functions, ``next_state.next_state``, ``trajectory_generator.trajectory_generator`` and
``feedback_control.feedback_control``; ``youbot_capstone.next_state`` (and the other two) are the
modules.  Importing the package imports nothing else: each name below loads its module when it is
first used, so ``import youbot_capstone.grade.cli`` loads neither numpy nor the control code.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Each public name -> the module that defines it (relative to this package) and its name there.
_HOME = {
    "NextState": ("next_state", "next_state"),
    "TrajectoryGenerator": ("trajectory_generator", "trajectory_generator"),
    "FeedbackControl": ("feedback_control", "feedback_control"),
    "FeedbackResult": ("feedback_control", "FeedbackResult"),
    "commanded_speeds": ("feedback_control", "commanded_speeds"),
    "load_task": ("task", "load_task"),
    "Task": ("task", "Task"),
    "TaskError": ("task", "TaskError"),
    "simulate": ("simulation", "simulate"),
    "Result": ("simulation", "Result"),
    "end_effector_pose": ("youbot", "end_effector_pose"),
    "jacobian": ("youbot", "jacobian"),
    "joints_outside_limits": ("youbot", "joints_outside_limits"),
}

__all__ = list(_HOME)

__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    """The public names of ``_HOME``, each imported from its module when first asked for."""
    if name not in _HOME:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module, attribute = _HOME[name]
    value = getattr(importlib.import_module(f".{module}", __name__), attribute)
    globals()[name] = value  # asked once: later lookups are plain attribute reads
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOME))
