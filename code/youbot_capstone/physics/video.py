"""Render a replay offscreen to an MP4 (H.264, yuv420p, via imageio-ffmpeg).

The physics run is the same as ``replay``'s; a frame is grabbed at every CSV line whose time is a
multiple of 1/fps, so the video lasts as long as the CSV (0.01 s a line): ``ceil(N·0.01·fps)`` frames.
The camera looks at the midpoint of the chassis and the cube from a fixed direction, backing off as
they separate, smoothed so it does not jitter.  The goal (green) and the start (blue) are outlined
on the floor; neither is respondable.
"""

from __future__ import annotations

import importlib
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ..outputs import write_files
from ..youbot import DT
from .replay import SETTLE, Player, ReplayResult, validate_configs
from .scene import MissingSimDependency, PhysicsParameters

__all__ = ["render_video", "frame_lines", "import_imageio"]

CAMERA_AZIMUTH = 135.0  # [deg] looking from behind-left of the start (+x is ahead of the default robot)
CAMERA_ELEVATION = -30.0  # [deg]
CAMERA_MIN_DISTANCE = 1.0  # [m] distance when chassis and cube coincide: the whole youBot in view
CAMERA_SPREAD = (
    0.9  # [m per m] extra distance per metre between chassis and cube (the 4:3 view is ~1.1·d wide)
)
CAMERA_LAG = 0.5  # [s] time constant of the camera's smoothing
VIDEO_HINT = 'videos need imageio and imageio-ffmpeg: pip install -e ".[sim]"'


def import_imageio() -> Any:
    """``imageio.v2`` with its ffmpeg plugin, or ``MissingSimDependency`` with the one-line fix."""
    try:
        iio = importlib.import_module("imageio.v2")
        importlib.import_module("imageio_ffmpeg")
    except ImportError as exc:
        raise MissingSimDependency(VIDEO_HINT) from exc
    return iio


def frame_lines(n_lines: int, fps: float) -> list[int]:
    """The CSV line shown in each frame: frame k shows time k/fps, for every k/fps inside the CSV.

    Example Input: ``frame_lines(50, 25)``
    Output: ``[0, 4, 8, ..., 48]`` (13 frames)
    """
    n_frames = math.ceil(n_lines * DT * fps - 1e-9)
    return [min(n_lines - 1, int(math.floor(k / (fps * DT) + 1e-9))) for k in range(n_frames)]


class _ProgressBar:
    """A text bar on stderr: ``rendering [#####.....]  50%  143/286 frames  6.1 s``."""

    def __init__(self, total: int, enabled: bool, width: int = 30) -> None:
        self.total, self.enabled, self.width, self.shown = max(1, total), enabled, width, -1
        self.start = time.perf_counter()
        self.tty = sys.stderr.isatty()

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        percent = int(100 * done / self.total)
        # Redrawn in place on a terminal; in a log (not a tty) one line every 10 %.
        step = percent if self.tty else percent // 10 * 10
        if step == self.shown:
            return
        self.shown = step
        filled = int(self.width * done / self.total)
        bar = "#" * filled + "." * (self.width - filled)
        elapsed = time.perf_counter() - self.start
        text = f"rendering [{bar}] {percent:3d}%  {done}/{self.total} frames  {elapsed:5.1f} s"
        sys.stderr.write("\r" + text if self.tty else text + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            sys.stderr.write("\n")
            sys.stderr.flush()


def render_video(
    task: Any,
    configs: npt.ArrayLike,
    path: str | Path,
    *,
    fps: int = 25,
    width: int = 640,
    height: int = 480,
    progress: bool = True,
    timestep: float = 0.002,
    settle: float = SETTLE,
    params: PhysicsParameters | None = None,
    shadows: bool = False,
    still: tuple[float, str | Path] | None = None,
) -> ReplayResult:
    """Replay ``configs`` with physics and write the video to ``path`` (atomically); return the result.

    Parameters
    ----------
    task : Task
        Supplies ``cube_initial`` and ``cube_goal`` (x, y, θ).
    configs : array-like, shape (N, 13)
        The CSV rows.
    path : str or Path
        The ``.mp4`` to write; written to a temporary file in the same folder, then renamed.
    fps : int
        Frames per second, 25 to 30.
    width, height : int
        Frame size [px], at least 640×480, even.
    progress : bool
        Show a text progress bar on stderr.
    timestep, settle, params
        As for ``replay``; the verdict is judged after the settle, which is not filmed.
    shadows : bool
        Render shadows (about three times slower on a software renderer).
    still : (seconds, path), optional
        Also save the frame nearest that time of the CSV as a PNG (written atomically).

    Returns
    -------
    ReplayResult
        The same verdict ``replay`` gives for these arguments.

    Example Input: ``render_video(default_task(), configs, "results/best/youbot.mp4")``
    Output: a ``ReplayResult``; the MP4 has ``ceil(N·0.01·25)`` frames of 640×480
    """
    if not 25 <= fps <= 30:
        raise ValueError(f"fps must be between 25 and 30, got {fps}")
    if width < 640 or height < 480 or width % 2 or height % 2:
        raise ValueError(f"the frame must be at least 640×480 with even sides, got {width}×{height}")
    c = validate_configs(configs)
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise ValueError(f"{path}: the video file must end in .mp4")
    iio = import_imageio()
    start = time.perf_counter()
    player = Player(
        task.cube_initial, task.cube_goal, c, timestep=timestep, params=params, offscreen=(width, height)
    )
    mujoco = player.mujoco
    lines = frame_lines(len(c), fps)
    wanted: dict[int, int] = {}
    for line in lines:
        wanted[line] = wanted.get(line, 0) + 1  # (only 1 per line at 25-30 fps)

    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.mp4")
    renderer = mujoco.Renderer(player.model, height=height, width=width)
    writer = None
    bar = _ProgressBar(len(lines), progress)
    try:
        renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
        option = mujoco.MjvOption()
        camera = mujoco.MjvCamera()
        camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        camera.azimuth, camera.elevation = CAMERA_AZIMUTH, CAMERA_ELEVATION
        writer = iio.get_writer(
            tmp,
            format="FFMPEG",
            mode="I",
            fps=fps,
            codec="libx264",
            pixelformat="yuv420p",
            macro_block_size=2,
            quality=5,  # imageio 0-10; 5 keeps a 23 s video near 1 MB
            ffmpeg_log_level="error",
        )
        still_frame = None if still is None else min(len(lines) - 1, max(0, round(still[0] * fps)))
        state: dict[str, Any] = {"frames": 0, "lookat": None, "distance": None}
        alpha = 1.0 - math.exp(-1.0 / (fps * CAMERA_LAG))
        idx = player.index

        def on_line(i: int) -> None:
            count = wanted.get(i, 0)
            if not count:
                return
            d = player.data
            chassis = d.xpos[idx.chassis_body]
            cube = d.xpos[idx.cube_body]
            target = np.array([(chassis[0] + cube[0]) / 2, (chassis[1] + cube[1]) / 2, 0.15])
            distance = CAMERA_MIN_DISTANCE + CAMERA_SPREAD * math.hypot(
                chassis[0] - cube[0], chassis[1] - cube[1]
            )
            if state["lookat"] is None:
                state["lookat"], state["distance"] = target, distance
            else:
                state["lookat"] = state["lookat"] + alpha * (target - state["lookat"])
                state["distance"] += alpha * (distance - state["distance"])
            camera.lookat[:] = state["lookat"]
            camera.distance = state["distance"]
            renderer.update_scene(d, camera=camera, scene_option=option)
            frame = renderer.render()
            for _ in range(count):
                if state["frames"] == still_frame:
                    state["still"] = frame.copy()
                writer.append_data(frame)
                state["frames"] += 1
            bar.update(state["frames"])

        player.run(on_line)
        writer.close()
        writer = None
        os.replace(tmp, path)
        if state.get("still") is not None:  # after the video is complete, atomically
            still_path = Path(still[1])
            png = iio.imwrite("<bytes>", state["still"], format="PNG")
            write_files(still_path.parent, {still_path.name: png})
    finally:
        bar.close()
        if writer is not None:
            writer.close()
        renderer.close()
        if tmp.exists():
            tmp.unlink()
    player.settle(settle)
    result = player.result(settle, time.perf_counter() - start)
    return result
