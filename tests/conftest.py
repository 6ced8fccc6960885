"""Shared fixtures: the repository layout and one cached default-task simulation."""

import os
from pathlib import Path

# Offscreen rendering for the video tests: EGL works on a headless machine with Mesa.
os.environ.setdefault("MUJOCO_GL", "egl")

import pytest

from youbot_capstone.simulation import simulate
from youbot_capstone.task import default_task

ROOT = Path(__file__).resolve().parent.parent
RESULTS = ROOT / "results"


@pytest.fixture(scope="session")
def default_result():
    return simulate(default_task())
