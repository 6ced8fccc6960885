"""Render a replay offscreen to an MP4 (H.264, yuv420p, via imageio-ffmpeg).

The physics run is ``replay``'s (the MuJoCo backend); a frame is taken at every CSV line whose time
is a multiple of 1/fps, so the video lasts as long as the CSV (0.01 s a line): ``ceil(N·0.01·fps)``
frames.  The replay records the scene's positions (``qpos``) at each such line; the frames are then
rendered from those states (``frames.FrameRenderer``), in ``jobs`` processes at once (each with its
own offscreen context, writing into shared memory), and piped to ffmpeg in order.  The camera looks
at the midpoint of the chassis and the cube from a fixed direction, backing off as they separate,
smoothed so it does not jitter.  The goal (green) and the start (blue) are outlined on the floor;
neither is respondable.
"""

from __future__ import annotations

import importlib
import math
import multiprocessing
import os
import sys
import time
from collections import deque
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .. import files
from ..csv_io import validate_configs
from ..youbot import DT
from .core import HOLD, Player, ReplayResult, check_hold, substeps_per_line
from .frames import FrameRenderer
from .mujoco_backend import MujocoBackend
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

#: libx264 settings: ``veryfast`` at CRF 21 matches the PSNR the earlier ``medium`` at CRF 25 had
#: (38.0 vs 37.8 dB against the uncompressed frames) for under half the encoding CPU (6 vs 13 ms a
#: frame), at ~20 % more bytes.  One encoder thread: the output does not depend on the core count.
X264_OPTIONS = ("-preset", "veryfast", "-crf", "21", "-threads", "1")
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

    Examples
    --------
    Half a second of CSV at 25 fps, 13 frames:

    >>> frame_lines(50, 25)
    [0, 4, 8, 12, 16, 20, 24, 28, 32, 36, 40, 44, 48]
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


def camera_path(
    chassis: NDArray[np.float64], cube: NDArray[np.float64], fps: float, target: npt.ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The camera of each rendered line: (lookat (F, 3) [m], distance (F,) [m]).

    It aims at the midpoint of chassis and cube (x, y of each, (F, ≥2)) at 0.15 m and backs off as
    they separate, each smoothed by a first-order lag of ``CAMERA_LAG`` at ``fps`` frames a second.
    A throw's ``target`` (x, y) is kept in view too: the camera aims at the middle of the three
    points' bounding box and backs off with the box's diagonal.

    Example Input: ``camera_path(np.zeros((2, 2)), np.ones((2, 2)), 25)``
    Output: lookat ``[[0.5, 0.5, 0.15]] * 2``, distance ``[1 + 0.9·√2] * 2``
    """
    alpha = 1.0 - math.exp(-1.0 / (fps * CAMERA_LAG))
    lookat = np.empty((len(chassis), 3))
    distance = np.empty(len(chassis))
    state: NDArray[np.float64] | None = None
    dist = 0.0
    extra = None if target is None else np.asarray(target, dtype=float)[:2]
    for k, (ch, cu) in enumerate(zip(chassis, cube, strict=True)):
        if extra is None:
            aim = np.array([(ch[0] + cu[0]) / 2, (ch[1] + cu[1]) / 2, 0.15])
            d = CAMERA_MIN_DISTANCE + CAMERA_SPREAD * math.hypot(ch[0] - cu[0], ch[1] - cu[1])
        else:
            pts = np.array([ch[:2], cu[:2], extra])
            lo, hi = pts.min(axis=0), pts.max(axis=0)
            aim = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, 0.15])
            d = CAMERA_MIN_DISTANCE + CAMERA_SPREAD * math.hypot(*(hi - lo))
        if state is None:
            state, dist = aim, d
        else:
            state = state + alpha * (aim - state)
            dist += alpha * (d - dist)
        lookat[k], distance[k] = state, dist
    return lookat, distance


# --- rendering, in this process or in worker processes ------------------------------------------

_RENDER: dict[str, Any] = {}  #: this process's renderer (one offscreen context per process)


def _start_renderer(
    model: Any,
    width: int,
    height: int,
    shadows: bool,
    worker: bool,
    antialias: bool = True,
    shared: tuple[str, int] | None = None,
) -> None:
    """Create this process's ``FrameRenderer`` for ``model``; a worker closes it when it exits.

    ``shared`` = (name, frames): the shared memory of that many frames a worker renders into."""
    if worker:  # one software-rasteriser thread a process: the processes are the parallelism
        os.environ.setdefault("LP_NUM_THREADS", "1")

    _RENDER["renderer"] = FrameRenderer(
        model, width, height, shadows=shadows, antialias=antialias,
        camera=(CAMERA_AZIMUTH, CAMERA_ELEVATION), **_RENDER_OPTIONS,
    )
    if shared is not None:
        from multiprocessing import shared_memory

        memory = shared_memory.SharedMemory(name=shared[0])
        _RENDER["memory"] = memory
        _RENDER["slots"] = np.ndarray((shared[1], height, width, 3), np.uint8, memory.buf)
    if worker:  # a context left open makes some GL back ends fail at interpreter exit
        from multiprocessing.util import Finalize

        Finalize(None, _stop_renderer, exitpriority=10)


def _stop_renderer() -> None:
    renderer = _RENDER.pop("renderer", None)
    if renderer is not None:
        renderer.close()
    _RENDER.pop("slots", None)  # the view first: memory with a view exported cannot close
    memory = _RENDER.pop("memory", None)
    if memory is not None:
        memory.close()
    _RENDER.clear()


_State = tuple[NDArray[np.float64], NDArray[np.float64], float]  # qpos, lookat [m], distance [m]


def _render_frames(batch: Sequence[_State]) -> list[bytes]:
    """Render (qpos, lookat, distance) states with this process's renderer: RGB bytes (H·W·3) each."""
    render = _RENDER["renderer"].render
    return [render(qpos, lookat, distance) for qpos, lookat, distance in batch]


def _render_shared(batch: Sequence[_State], first: int) -> None:
    """Render ``batch`` into the shared frames ``first``, ``first + 1``, … (a worker)."""
    render_into, slots = _RENDER["renderer"].render_into, _RENDER["slots"]
    for j, (qpos, lookat, distance) in enumerate(batch):
        render_into(qpos, lookat, distance, slots[first + j])


def _pooled_frames(pool: Any, batches: list[Sequence[_State]], slots: NDArray[np.uint8]) -> Iterator[Any]:
    """The frames of ``batches`` in order, rendered by ``pool`` into ``slots`` (S, H, W, 3) of shared
    memory: a ring of S // batch-size batches in flight; a batch's frames are rendered over only
    after the caller has taken them (the next one is asked for)."""
    size = len(batches[0])
    ring = len(slots) // size
    pending: deque[Any] = deque()
    for b in range(min(ring, len(batches))):
        pending.append(pool.apply_async(_render_shared, (batches[b], (b % ring) * size)))
    for b in range(len(batches)):
        pending.popleft().get()  # a worker's exception is raised here
        first = (b % ring) * size
        yield from slots[first : first + len(batches[b])]
        if b + ring < len(batches):
            pending.append(pool.apply_async(_render_shared, (batches[b + ring], first)))


def _batches(items: Sequence[Any], size: int) -> Iterator[Sequence[Any]]:
    for a in range(0, len(items), size):
        yield items[a : a + size]


FRAMES_PER_BATCH = 8  #: frames a worker renders per request (ordered results stream to ffmpeg)
SHARED_BYTES = 32 * 2**20  #: [B] at most this much shared memory a render process (fewer frames a batch)
#: Extra ``FrameRenderer`` keywords (benchmarks compare the one-pass renderer: ``regions=False``).
_RENDER_OPTIONS: dict[str, Any] = {}


def default_jobs() -> int:
    """Render processes by default: 2, or 1 on a one-core machine."""
    return max(1, min(2, os.cpu_count() or 1))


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
    hold: float = HOLD,
    params: PhysicsParameters | None = None,
    shadows: bool = False,
    still: tuple[float, str | Path] | None = None,
    jobs: int | None = None,
    antialias: bool = True,
) -> ReplayResult:
    """Replay ``configs`` with physics (MuJoCo) and write the video to ``path`` (atomically); return the result.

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
    timestep, hold, params
        As for ``replay``; the verdict is judged after the final hold, which is not filmed.
    shadows : bool
        Render shadows (about three times slower on a software renderer).
    still : (seconds, path), optional
        Also save the frame nearest that time of the CSV as a PNG (written atomically).
    jobs : int, optional
        Render processes (default ``default_jobs()``: 2 on a multi-core machine); 1 renders here.
    antialias : bool
        Smooth edges: 4× multisampling where there are edges (``frames.FrameRenderer``: the floor
        in one sample a pixel, rectangles around the robot, cube and markers multisampled — the
        frame one multisampled pass draws, for two thirds of its CPU).  Off, a frame costs about
        half again less on a software renderer, but the silhouettes show steps.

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
    jobs = default_jobs() if jobs is None else int(jobs)
    if jobs < 1:
        raise ValueError(f"jobs must be >= 1, got {jobs}")
    c = validate_configs(configs)
    hold = check_hold(hold)
    substeps_per_line(timestep)
    path = Path(path)
    if path.suffix.lower() != ".mp4":
        raise ValueError(f"{path}: the video file must end in .mp4")
    iio = import_imageio()
    import imageio_ffmpeg

    start = time.perf_counter()
    backend = MujocoBackend(task, timestep=timestep, params=params, offscreen=(width, height))
    model = backend.model
    lines = frame_lines(len(c), fps)
    shown = sorted(set(lines))  # each line rendered once (a line shows in one frame at 25-30 fps)
    row = {line: k for k, line in enumerate(shown)}

    pool = memory = None
    frame_bytes = width * height * 3
    per_batch = max(1, min(FRAMES_PER_BATCH, SHARED_BYTES // (2 * frame_bytes)))
    if jobs > 1:  # the workers open their contexts while this process plays the CSV
        # Frames come back through shared memory (a ring of 2 batches a worker), not pickled.
        from multiprocessing import shared_memory

        n_slots = 2 * jobs * per_batch
        memory = shared_memory.SharedMemory(create=True, size=n_slots * frame_bytes)
        # Forked (fast, and no re-import of the caller's script), unless this process has opened a
        # GL context itself (jobs=1 earlier): a fork of it can deadlock, so then spawned.
        methods = multiprocessing.get_all_start_methods()
        fork = "fork" in methods and not FrameRenderer.opened
        ctx = multiprocessing.get_context("fork" if fork else "spawn")
        pool = ctx.Pool(
            jobs, initializer=_start_renderer,
            initargs=(model, width, height, shadows, True, antialias, (memory.name, n_slots)),
        )
    target, tmp = files.temporary(path, "--video", suffix=".mp4")  # never over a device or an input
    writer = None
    bar = _ProgressBar(len(lines), progress)
    finished = False
    try:
        throw_target = getattr(task, "throw_target", None)
        player = Player(backend, c, task.cube_initial, task.cube_goal, throw_target)
        states = np.empty((len(shown), model.nq))

        def record(i: int) -> None:
            k = row.get(i)
            if k is not None:
                states[k] = backend.frame_state(player.joints[i, 0])

        player.run(record)
        player.hold(hold)
        result = player.result(hold, 0.0)

        # The camera follows the chassis and the cube as the frames' kinematics place them.
        mujoco, scratch = backend.mujoco, backend.mujoco.MjData(model)
        chassis, cube = np.empty((len(shown), 3)), np.empty((len(shown), 3))
        for k, qpos in enumerate(states):
            scratch.qpos[:] = qpos
            mujoco.mj_kinematics(model, scratch)
            chassis[k] = scratch.xpos[backend.index.chassis_body]
            cube[k] = scratch.xpos[backend.index.cube_body]
        lookat, distance = camera_path(chassis, cube, fps, throw_target)
        work = [(states[k], lookat[k], float(distance[k])) for k in range(len(shown))]

        # Raw RGB bytes straight into ffmpeg's pipe (no per-frame checks or copies), which encodes
        # in its own process while the frames are rendered.
        writer = imageio_ffmpeg.write_frames(
            str(tmp),
            (width, height),
            pix_fmt_in="rgb24",
            pix_fmt_out="yuv420p",
            fps=fps,
            quality=None,
            codec="libx264",
            macro_block_size=2,
            ffmpeg_log_level="error",
            output_params=list(X264_OPTIONS),
        )
        writer.send(None)  # starts ffmpeg
        batches = list(_batches(work, per_batch))
        slots = None
        if pool is None:
            _start_renderer(model, width, height, shadows, False, antialias)
            frames: Iterator[Any] = (f for batch in map(_render_frames, batches) for f in batch)
        else:
            slots = np.ndarray((2 * jobs * per_batch, height, width, 3), np.uint8, memory.buf)
            frames = _pooled_frames(pool, batches, slots)
        still_frame = None if still is None else min(len(lines) - 1, max(0, round(still[0] * fps)))
        still_image = None
        done = 0
        for k, frame in enumerate(frames):
            # Frames in CSV order; a line shown twice (fps > 100 only) is written twice.
            while done < len(lines) and row[lines[done]] == k:
                if done == still_frame:
                    still_image = np.frombuffer(frame, np.uint8).reshape(height, width, 3).copy()
                writer.send(frame)
                done += 1
                bar.update(done)
        del frames, slots  # no view of the shared memory outlives its mapping
        writer.close()
        writer = None
        files.commit(tmp, target, "--video")
        if still_image is not None and still is not None:  # after the video is complete, atomically
            files.write_bytes(still[1], iio.imwrite("<bytes>", still_image, format="PNG"), "--still", create=False)
        finished = True
    finally:
        bar.close()
        if writer is not None:
            writer.close()
        if pool is not None and finished:
            pool.close()
            pool.join()  # the workers close their renderers as they exit
        elif pool is not None:
            pool.terminate()
        else:
            _stop_renderer()
        if memory is not None:
            memory.unlink()  # first: the name goes even if closing the mapping fails
            memory.close()
        backend.close()
        if tmp.exists():
            tmp.unlink()
    result.wall_time_s = float(time.perf_counter() - start)
    return result
