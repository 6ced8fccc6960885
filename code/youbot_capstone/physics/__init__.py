"""The optional physics layer: headless stand-ins for CoppeliaSim Scene 6 (MuJoCo; more engines plug in).

It reads only what Scene 6 reads, the task's cube poses and the written CSV, and answers what the
physics did: where the cube ended, whether it was lifted and held without slipping, and a video.

* ``core``           — the engine-neutral replay: ``replay(task, configs, engine=...)``, ``Player``,
  ``ReplayResult``, the ``Backend`` interface and the ``ENGINES`` registry
* ``mujoco_backend`` — ``MujocoBackend``: the MuJoCo scene stepped and read for ``core``
* ``bullet``         — ``BulletBackend``, ``BulletParameters``: the second engine (PyBullet, ``.[bullet]``)
* ``margins``        — ``replay_margins(task, configs, engine=...) -> Margins``: how far a CSV is from failing
* ``agreement``      — ``replay_figures``: one CSV in one engine or both, compared (``sweep --engine both``)
* ``scene``          — the MJCF model, built from ``youbot.py``'s constants (``build_mjcf``, ``PhysicsParameters``)
* ``replay``         — the public names (``replay.replay`` the function, ``read_csv``, ``CsvError``,
  ``ReplayResult``); ``physics.replay`` is this module, never the function
* ``video``          — ``render_video(task, configs, path)``: an MP4 of the same replay (MuJoCo)
* ``cli``            — ``add_replay_arguments`` / ``run_replay`` for ``youbot-capstone replay``

Nothing here imports MuJoCo, imageio or matplotlib when the package is imported: an engine's
package is loaded when a replay or a video is made (``pip install -e ".[sim]"`` adds MuJoCo).

Example::

    from youbot_capstone.task import load_task
    from youbot_capstone.physics.replay import read_csv, replay
    result = replay(load_task("results/best"), read_csv("results/best/youbot.csv"))
    print(result.success, result.position_error_m)
"""

from . import replay
from .core import ENGINES, Backend, Observation, ReplayResult
from .replay import CsvError, read_csv
from .scene import MissingSimDependency, PhysicsParameters, build_mjcf
from .video import render_video

__all__ = [
    "Backend",
    "CsvError",
    "ENGINES",
    "MissingSimDependency",
    "Observation",
    "PhysicsParameters",
    "ReplayResult",
    "build_mjcf",
    "read_csv",
    "render_video",
    "replay",
]
