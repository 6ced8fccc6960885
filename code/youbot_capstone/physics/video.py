"""Render a replay offscreen to an MP4 (H.264, yuv420p, via imageio-ffmpeg).

The physics run is ``replay``'s (the MuJoCo backend); a frame is taken at every CSV line whose time
is a multiple of 1/fps, so the video lasts as long as the CSV (0.01 s a line): ``ceil(N·0.01·fps)``
frames.  The replay records the scene's positions (``qpos``) at each such line; the frames are then
rendered from those states (``frames.FrameRenderer``), in ``jobs`` processes at once (each with its
own offscreen context, writing into shared memory), and piped to ffmpeg in order.

What a viewer sees (``framing``, ``captions``, ``draw_overlay``):

* the camera looks from a fixed direction at the cube, the gripper and the goal (a throw's target),
  as close as keeps all three inside the frame (and no closer than ``FRAMING_MIN_DISTANCE``): the
  goal is in view from the first frame, and the chassis may leave the frame while the cube is far
  from it;
* a caption band on top: the time, the phase of the eight segments (from the CSV's gripper
  column: the course's 63-line gripper holds start at its changes) and the gripper's state;
* the goal ringed in green and labelled (a throw's target in orange), over the translucent outline
  the scene draws on the floor (the start's is blue); neither is respondable;
* once the cube is put down (a thrown cube comes down), the replay's verdict and the cube's
  distance from the goal (the target).
"""

from __future__ import annotations

import importlib
import math
import multiprocessing
import os
import re
import sys
import time
from collections import deque
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, NamedTuple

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

__all__ = ["render_video", "frame_lines", "framing", "phases", "draw_overlay", "import_imageio"]

CAMERA_AZIMUTH = 135.0  # [deg] looking from behind-left of the start (+x is ahead of the default robot)
CAMERA_ELEVATION = -30.0  # [deg]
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


#: The framing: the cube, the gripper and the goal fill at most this share of the frame's half-width
#: and half-height from its centre (the rest: the cube's and gripper's own size, the caption band).
FRAME_FILL = (0.72, 0.62)
FRAMING_MIN_DISTANCE = 1.4  # [m] closest the camera comes (cube, gripper and goal together: the arm in view)
FRAMING_WINDOW = 0.6  # [s] each frame's distance is the largest needed within ± this, so the framing
#: leads fast motion (a throw) instead of following it
FRAMING_SMOOTH = 0.35  # [s] time constant of the zero-phase smoothing of the aim and the distance
FOVY = 45.0  # [deg] MuJoCo's default vertical field of view (the scene sets none)
GRIPPER_HOLD = 0.63  # [s] the course's gripper segments: 63 CSV lines from the change of the gripper column
VERDICT_SECONDS = 1.0  # [s] without a release, the verdict shows over the film's last second
LANDED = 0.03  # [m] a thrown cube's centre this low (0.025 resting) has come down
BAND = 44  # [px] height of the caption band (two lines)
GOAL_COLOUR, TARGET_COLOUR = (40, 200, 70), (255, 150, 20)


def framing(
    points: NDArray[np.float64],
    fps: float,
    *,
    aspect: float = 4 / 3,
    azimuth: float = 135.0,
    elevation: float = -30.0,
    fovy: float = FOVY,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The camera of each frame: (lookat (F, 3) [m], distance (F,) [m]) that keeps ``points`` (F, K, 3)
    — the cube, the gripper, the goal — inside ``FRAME_FILL`` of a free camera's view from
    ``azimuth``/``elevation`` [deg], as close as that allows (at least ``FRAMING_MIN_DISTANCE``).

    The aim is the middle of the points' extents across the view; the distance is the largest any
    point needs within ``FRAMING_WINDOW`` of the frame.  Both are smoothed forwards and backwards by a first-order
    filter of ``FRAMING_SMOOTH`` (no lag: the whole film is known before it is rendered).

    Example Input: ``framing(np.zeros((3, 2, 3)), 25)``
    Output: lookat ``[[0, 0, 0]] * 3``, distance ``[1.4] * 3`` (``FRAMING_MIN_DISTANCE``)
    """
    P = np.asarray(points, dtype=float)
    az, el = math.radians(azimuth), math.radians(elevation)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    aim = 0.5 * (P.min(axis=1) + P.max(axis=1))  # (F, 3)
    # centred on the points as the camera sees them: the middle of their extents across the view
    across = (P - aim[:, None, :]) @ np.stack([right, up]).T  # (F, K, 2)
    aim += 0.5 * (across.min(axis=1) + across.max(axis=1)) @ np.stack([right, up])
    rel = P - aim[:, None, :]
    tan_v = math.tan(math.radians(fovy) / 2)
    tan_x, tan_y = FRAME_FILL[0] * tan_v * aspect, FRAME_FILL[1] * tan_v
    depth = rel @ forward  # beyond the aim: farther from the camera
    need = np.maximum(np.abs(rel @ right) / tan_x, np.abs(rel @ up) / tan_y) - depth
    need = np.maximum(need.max(axis=1), FRAMING_MIN_DISTANCE)
    half = max(0, int(round(FRAMING_WINDOW * fps)))
    padded = np.pad(need, half, mode="edge")
    window = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1).max(axis=1)
    alpha = 1.0 - math.exp(-1.0 / (fps * FRAMING_SMOOTH))
    return _smooth(aim, alpha), _smooth(window[:, None], alpha)[:, 0]


def _smooth(x: NDArray[np.float64], alpha: float) -> NDArray[np.float64]:
    """``x`` (F, D) through a first-order filter forwards, then backwards (zero phase)."""
    out = np.array(x, dtype=float)
    for rows in (range(1, len(out)), range(len(out) - 2, -1, -1)):
        step = 1 if rows.step == 1 else -1
        for k in rows:
            out[k] = out[k - step] + alpha * (out[k] - out[k - step])
    return out


class Caption(NamedTuple):
    """What the overlay writes and marks on one frame."""

    time: float  #: [s] the CSV line's time
    phase: str  #: the band's first line, after the time: the phase of the segments
    gripper: str  #: its second line: the gripper's state
    verdict: str | None  #: the replay's verdict once the outcome is on screen, else None
    ok: bool  #: the verdict is a success (green) or not (red)
    marks: tuple[tuple[tuple[float, float, float], str, tuple[int, int, int]], ...]  #: (point [m], label, RGB)


def phases(gripper: npt.ArrayLike, throw: bool = False) -> list[tuple[str, str]]:
    """(phase, gripper state) of each CSV line, from the gripper column alone.

    The eight segments of a pick and place, named from the gripper's changes: the course's gripper
    segments (3 and 7) are ``GRIPPER_HOLD`` long and start where the column changes; what comes
    before, between and after them is segments 1-2, 4-6 and 8.  A throw lets go mid-swing.

    Example Input: ``phases([0] * 2 + [1] * 70 + [0] * 70)[0]``
    Output: ``("segments 1-2: to the cube", "open")``
    """
    g = np.asarray(gripper, dtype=float) > 0.5
    hold = int(round(GRIPPER_HOLD / DT))
    changes = np.flatnonzero(g[1:] != g[:-1]) + 1
    close = next((int(i) for i in changes if g[i]), None)
    open_ = next((int(i) for i in changes if close is not None and i > close and not g[i]), None)
    out = []
    for i in range(len(g)):
        if close is None or i < close:
            out.append(("segments 1-2: to the cube", "closed" if g[i] else "open"))
        elif i < close + hold and (open_ is None or i < open_):
            out.append(("segment 3: grasping the cube", "closing"))
        elif open_ is None or i < open_:
            out.append(("wind-up and swing: the cube held" if throw else
                        "segments 4-6: carrying the cube to the goal", "closed"))
        elif i < open_ + hold:
            out.append(("released: the cube in flight" if throw else "segment 7: letting go of the cube", "opening"))
        else:
            out.append(("after the throw" if throw else "segment 8: backing away", "open"))
    return out


def verdict_text(result: ReplayResult) -> str:
    """The verdict in a line: what the physics did and how far the cube is from the goal (the target).

    Example Input: a successful pick and place whose cube ends 3.2 mm and 0.4° from the goal
    Output: ``"SUCCESS: the cube rests at the goal, 3.2 mm and 0.4° off"``
    """
    if result.throw_target is not None and result.landing_error_m is not None:
        where = f"landed {1000 * result.landing_error_m:.1f} mm from the target"
        return f"SUCCESS: the cube {where}" if result.success else f"FAILURE: the cube {where}"
    off = f"{1000 * result.position_error_m:.1f} mm and {math.degrees(result.yaw_error_rad):.1f}° off"
    if result.success:
        return f"SUCCESS: the cube rests at the goal, {off}"
    reason = result.reasons[0] if result.reasons else "not at the goal"
    return f"FAILURE: {reason} ({1000 * result.position_error_m:.0f} mm from the goal)"


def captions(task: Any, configs: NDArray[np.float64], lines: Sequence[int], result: ReplayResult,
             fps: float, cube_z: npt.ArrayLike | None = None) -> list[Caption]:
    """The caption of each rendered line ``lines`` of ``configs``: time, phase, gripper, the verdict and
    the goal (or the throw's target) to mark.

    The verdict shows once the outcome is on screen, never before: from the end of the release (the
    gripper's open hold, ``GRIPPER_HOLD``) of a pick and place, from the frame a thrown cube comes down
    (``cube_z`` [m], the cube's height in each rendered line, at most ``LANDED``); over the film's last
    ``VERDICT_SECONDS`` when the gripper never lets go (or a thrown cube never comes down).
    """
    throw_target = getattr(task, "throw_target", None)
    if throw_target is not None:
        marks = (((float(throw_target[0]), float(throw_target[1]), 0.0), "target", TARGET_COLOUR),)
    else:
        marks = (((float(task.cube_goal[0]), float(task.cube_goal[1]), 0.0), "goal", GOAL_COLOUR),)
    named = phases(configs[:, 12], throw_target is not None)
    verdict = verdict_text(result)
    last = (len(configs) - 1) * DT
    shown_from = last - VERDICT_SECONDS
    released = [i for i in range(1, len(named)) if named[i][1] == "opening" and named[i - 1][1] != "opening"]
    if released:
        start = released[-1] * DT + (0.0 if throw_target is not None else GRIPPER_HOLD)
        if throw_target is not None and cube_z is not None:
            z = np.asarray(cube_z, dtype=float)
            down = [line for line, h in zip(lines, z) if line * DT >= start and h <= LANDED]
            start = down[0] * DT if down else shown_from
        shown_from = min(start, last)
    out = []
    for line in lines:
        t = line * DT
        phase, state = named[line]
        out.append(Caption(t, phase, f"gripper: {state}", verdict if t >= shown_from - 1e-9 else None,
                           bool(result.success), marks))
    return out


_FONTS: dict[int, Any] = {}
_MASKS: dict[tuple[str, int], NDArray[np.uint8]] = {}  #: (text, size) → its coverage (alpha) mask


def _font(size: int) -> Any:
    from PIL import ImageFont

    if size not in _FONTS:
        _FONTS[size] = ImageFont.load_default(size=size)
    return _FONTS[size]


def _mask(text: str, size: int, stroke: int = 0) -> NDArray[np.uint8]:
    """The coverage (0-255) of ``text`` in the overlay's font, ``size`` px, from its ascent line, with
    ``stroke`` px of outline around it; made once a process (the captions repeat)."""
    key = (text, size * 16 + stroke)
    mask = _MASKS.get(key)
    if mask is None:
        from PIL import Image, ImageDraw

        font = _font(size)
        left, top, right, bottom = font.getbbox(text, stroke_width=stroke)
        img = Image.new("L", (max(1, right - min(0, left)), max(1, bottom - min(0, top))), 0)
        ImageDraw.Draw(img).text((-min(0, left), -min(0, top)), text, font=font, fill=255, stroke_width=stroke,
                                 stroke_fill=255 if stroke else None)
        mask = _MASKS[key] = np.asarray(img, dtype=np.uint8)
    return mask


def _blit(frame: NDArray[np.uint8], mask: NDArray[np.uint8], x: int, y: int, colour: tuple[int, int, int]) -> int:
    """Paint ``colour`` into ``frame`` through ``mask`` with its top left at (x, y), clipped to the frame;
    returns the mask's width (the pen's advance)."""
    h, w = mask.shape
    x0, y0, x1, y1 = max(0, x), max(0, y), min(frame.shape[1], x + w), min(frame.shape[0], y + h)
    if x1 > x0 and y1 > y0:
        a = mask[y0 - y : y1 - y, x0 - x : x1 - x, None].astype(np.uint16)
        region = frame[y0:y1, x0:x1]
        region[:] = (region * (255 - a) + np.array(colour, np.uint16) * a + 127) // 255
    return w


def _text(frame: NDArray[np.uint8], text: str, x: int, y: int, size: int, colour: tuple[int, int, int],
          outline: tuple[int, int, int] | None = None) -> int:
    """Write ``text`` at (x, y) (top left); a digit-bearing text character by character from cached
    masks (a new time every frame costs no font rendering); returns the x after it."""
    pen = float(x)
    for part in _PARTS.findall(text):
        if not part.isspace():
            if outline is not None:
                _blit(frame, _mask(part, size, 1), int(round(pen)) - 1, y - 1, outline)
            _blit(frame, _mask(part, size), int(round(pen)), y, colour)
        pen += _advance(part, size)
    return int(round(pen))


_PARTS = re.compile(r"\d|[^\d]+")  #: a text's parts: each digit alone, the runs between them whole
_ADVANCES: dict[tuple[str, int], float] = {}


def _advance(part: str, size: int) -> float:
    key = (part, size)
    if key not in _ADVANCES:
        _ADVANCES[key] = float(_font(size).getlength(part))
    return _ADVANCES[key]


_RINGS: dict[int, NDArray[np.uint8]] = {}


def _ring(radius: int, width: int) -> NDArray[np.uint8]:
    """An antialiased elliptical ring (the floor seen at an angle: 0.6 as high as wide), as a mask."""
    key = radius * 100 + width
    if key not in _RINGS:
        yy, xx = np.mgrid[-radius - width : radius + width + 1, -radius - width : radius + width + 1].astype(float)
        r = np.hypot(xx, yy / 0.6)
        _RINGS[key] = (np.clip(width / 2 + 0.5 - np.abs(r - radius), 0.0, 1.0) * 255).astype(np.uint8)
    return _RINGS[key]


BAND_COLOUR = (34, 34, 34)  #: the caption band's background (opaque: it is cached whole)
_BANDS: dict[tuple[str, str, int], NDArray[np.uint8]] = {}
_GLYPHS: dict[str, NDArray[np.uint8]] = {}


def _time_end() -> int:
    """[px] where the time's digits end: after "t = " and room for "99.99"."""
    return 10 + int(round(_advance("t = ", 16) + _advance("99.99", 16)))


def _glyph(ch: str) -> NDArray[np.uint8]:
    """One character of the time on the band's background, as an RGB patch one advance wide."""
    if ch not in _GLYPHS:
        patch = np.empty((19, max(1, int(round(_advance(ch, 16)))), 3), np.uint8)  # line 1: rows 5-23
        patch[:] = BAND_COLOUR
        if not ch.isspace():
            _blit(patch, _mask(ch, 16), 0, 0, (255, 255, 255))
        _GLYPHS[ch] = patch
    return _GLYPHS[ch]


def _band(phase: str, gripper: str, width: int) -> NDArray[np.uint8]:
    """The caption band without the time's digits: "t = ", " s", the phase and the gripper line."""
    key = (phase, gripper, width)
    band = _BANDS.get(key)
    if band is None:
        if len(_BANDS) > 64:  # a film has a handful of phases; a long-lived process stays small
            _BANDS.clear()
        band = np.empty((BAND, width, 3), np.uint8)
        band[:] = BAND_COLOUR
        _text(band, "t = ", 10, 5, 16, (255, 255, 255))
        end = _text(band, " s", _time_end(), 5, 16, (255, 255, 255))
        _text(band, phase, end + 16, 5, 16, (255, 255, 255))
        _text(band, gripper, 10, 25, 15, (215, 215, 215))
        _BANDS[key] = band
    return band


def draw_overlay(frame: NDArray[np.uint8], caption: Caption, project: Any) -> None:
    """Draw ``caption`` on ``frame`` (H, W, 3, top row first) in place: the band on top, the rings
    around the marked points (``project``: world points (K, 3) → pixels (K, 2) from the top left, or
    None when one is behind the camera) and the verdict box at the bottom.

    Everything is a blit of a cached mask (about a tenth of a millisecond a frame): the text's masks
    come from Pillow's default font, made once a process."""
    h, w = frame.shape[:2]
    pixels = project(np.array([p for p, _, _ in caption.marks], dtype=float)) if caption.marks else None
    if pixels is not None:
        for (x, y), (_, label, colour) in zip(pixels, caption.marks):
            if -40 <= x <= w + 40 and -40 <= y <= h + 40:
                r = 17
                dark, light = _ring(r, 5), _ring(r, 3)
                _blit(frame, dark, int(round(x)) - dark.shape[1] // 2, int(round(y)) - dark.shape[0] // 2, (0, 0, 0))
                _blit(frame, light, int(round(x)) - light.shape[1] // 2, int(round(y)) - light.shape[0] // 2, colour)
                m = _mask(label, 15)
                _text(frame, label, int(round(x)) - m.shape[1] // 2, int(round(y)) - 32, 15, colour, (0, 0, 0))
    frame[:BAND] = _band(caption.phase, caption.gripper, w)
    x = _time_end()
    for ch in reversed(f"{caption.time:5.2f}"):  # the time right-aligned, from cached patches
        patch = _glyph(ch)
        x -= patch.shape[1]
        frame[5 : 5 + patch.shape[0], x : x + patch.shape[1]] = patch
    if caption.verdict is not None:
        m = _mask(caption.verdict, 17)
        bw, bh = m.shape[1] + 20, m.shape[0] + 14
        x0, y0 = (w - bw) // 2, h - bh - 8
        box = frame[y0 : y0 + bh, x0 : x0 + bw]
        box[:] = (255, 255, 255)
        box[1:-1, 1:-1] = (20, 120, 40) if caption.ok else (170, 25, 25)
        _blit(frame, m, x0 + 10, y0 + 7, (255, 255, 255))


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


_State = tuple[NDArray[np.float64], NDArray[np.float64], float, "Caption | None"]  # qpos, lookat, distance, caption


def _projector(renderer: FrameRenderer) -> Any:
    """World points (K, 3) → pixels (K, 2), from the top left, through the camera of ``renderer``'s
    last frame (None if one is not in front of its near plane)."""
    mujoco, scn = renderer.mujoco, renderer.scene
    camera = mujoco.mjv_averageCamera(scn.camera[0], scn.camera[1])
    width, height = renderer.width, renderer.height

    def project(points: NDArray[np.float64]) -> NDArray[np.float64] | None:
        f, u = np.array(camera.forward, dtype=float), np.array(camera.up, dtype=float)
        basis = np.array([np.cross(f, u), u, f])
        near, bottom, top = float(camera.frustum_near), float(camera.frustum_bottom), float(camera.frustum_top)
        pixel = (top - bottom) / height
        view = (np.asarray(points, dtype=float).reshape(-1, 3) - np.array(camera.pos, dtype=float)) @ basis.T
        if not view[:, 2].min() > near:
            return None
        xy = view[:, :2] * (near / view[:, 2])[:, None]
        col = (xy[:, 0] - float(camera.frustum_center)) / pixel + 0.5 * width
        row = height - (xy[:, 1] - bottom) / pixel
        return np.stack([col, row], axis=1)

    return project


def _render_frames(batch: Sequence[_State]) -> list[bytes]:
    """Render (qpos, lookat, distance, caption) states with this process's renderer: RGB bytes (H·W·3)
    each, the caption drawn over."""
    renderer = _RENDER["renderer"]
    out = []
    for qpos, lookat, distance, caption in batch:
        if caption is None:
            out.append(renderer.render(qpos, lookat, distance))
            continue
        frame = np.empty((renderer.height, renderer.width, 3), np.uint8)
        renderer.render_into(qpos, lookat, distance, frame)
        draw_overlay(frame, caption, _projector(renderer))
        out.append(frame.tobytes())
    return out


def _render_shared(batch: Sequence[_State], first: int) -> None:
    """Render ``batch`` into the shared frames ``first``, ``first + 1``, … (a worker)."""
    renderer, slots = _RENDER["renderer"], _RENDER["slots"]
    for j, (qpos, lookat, distance, caption) in enumerate(batch):
        renderer.render_into(qpos, lookat, distance, slots[first + j])
        if caption is not None:
            draw_overlay(slots[first + j], caption, _projector(renderer))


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
    overlay: bool = True,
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
    overlay : bool
        Draw the caption band (time, phase, gripper), the goal's ring and, at the end, the verdict
        (``draw_overlay``); off, the frames are the scene alone.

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

        # The camera frames the cube, the gripper and the goal (the throw's target) as the frames'
        # kinematics place them; the captions come from the CSV and the verdict.
        mujoco, scratch = backend.mujoco, backend.mujoco.MjData(model)
        goal = task.cube_goal if throw_target is None else throw_target
        points = np.empty((len(shown), 3, 3))
        points[:, 2] = (float(goal[0]), float(goal[1]), 0.0)
        for k, qpos in enumerate(states):
            scratch.qpos[:] = qpos
            mujoco.mj_kinematics(model, scratch)
            points[k, 0] = scratch.xpos[backend.index.cube_body]
            points[k, 1] = scratch.site_xpos[backend.index.ee_site]
        lookat, distance = framing(points, fps, aspect=width / height, azimuth=CAMERA_AZIMUTH,
                                   elevation=CAMERA_ELEVATION)
        notes = captions(task, c, shown, result, fps, points[:, 0, 2]) if overlay else [None] * len(shown)
        work = [(states[k], lookat[k], float(distance[k]), notes[k]) for k in range(len(shown))]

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
