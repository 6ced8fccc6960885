"""The optional physics layer: headless stand-ins for CoppeliaSim Scene 6 in three engines (MuJoCo, Bullet, ODE).

It reads only what Scene 6 reads, the task's cube poses and the written CSV, and answers what the
physics did: where the cube ended, whether it was lifted and held without slipping, and a video.

* ``core``           — the engine-neutral replay: ``replay(task, configs, engine=...)``, ``Player``,
  ``ReplayResult``, the ``Backend`` interface and the ``ENGINES`` registry
* ``mujoco_backend`` — ``MujocoBackend``: the MuJoCo scene stepped and read for ``core``
* ``bullet``         — ``BulletBackend``, ``BulletParameters``: the second engine (PyBullet, ``.[bullet]``)
* ``ode_backend``    — ``OdeBackend``, ``OdeParameters``: the third, Scene 6's default engine with CoppeliaSim's
  ODE defaults (the system's libode: ``apt-get install libode8`` or ``brew install ode``)
* ``odelib``         — the ctypes layer over libode that ``ode_backend`` calls
* ``isolate``        — ``call_in_child``: an engine that may end its process (ODE) runs in a child
* ``margins``        — ``replay_margins(task, configs, engine=...) -> Margins``: how far a CSV is from failing
* ``agreement``      — ``replay_figures``: one CSV in one engine or several, compared (``sweep --engine all``)
* ``scene``          — the MJCF model, built from ``youbot.py``'s constants (``build_mjcf``, ``PhysicsParameters``)
* ``replay``         — the public names (``replay.replay`` the function, ``read_csv``, ``CsvError``,
  ``ReplayResult``); ``physics.replay`` is this module, never the function
* ``video``          — ``render_video(task, configs, path)``: an MP4 of the same replay (MuJoCo)
* ``cli``            — ``add_replay_arguments`` / ``run_replay`` for ``youbot-capstone replay``

Nothing here imports MuJoCo, pybullet, libode, imageio or matplotlib when the package is imported: an
engine's package is loaded when a replay or a video is made (``pip install -e ".[sim]"`` adds MuJoCo).
docs/engines.md compares the three engines.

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
