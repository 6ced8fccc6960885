"""The optional physics layer: a headless MuJoCo stand-in for CoppeliaSim Scene 6.

It reads only what Scene 6 reads, the task's cube poses and the written CSV, and answers what the
physics did: where the cube ended, whether it was lifted and held without slipping, and a video.

* ``scene``  — the MJCF model, built from ``youbot.py``'s constants (``build_mjcf``, ``PhysicsParameters``)
* ``replay`` — ``read_csv``, ``replay(task, configs) -> ReplayResult``
* ``video``  — ``render_video(task, configs, path)``: an MP4 of the same replay
* ``cli``    — ``add_replay_arguments`` / ``run_replay`` for ``youbot-capstone replay``

MuJoCo and imageio are imported only when a replay or a video is made, so importing this package
works without them (``pip install -e ".[sim]"`` adds them).

Example::

    from youbot_capstone.task import load_task
    from youbot_capstone.physics import read_csv, replay
    result = replay(load_task("results/best"), read_csv("results/best/youbot.csv"))
    print(result.success, result.position_error_m)
"""

from .replay import CsvError, ReplayResult, read_csv, replay
from .scene import MissingSimDependency, PhysicsParameters, build_mjcf
from .video import render_video

__all__ = [
    "CsvError",
    "MissingSimDependency",
    "PhysicsParameters",
    "ReplayResult",
    "build_mjcf",
    "read_csv",
    "render_video",
    "replay",
]
