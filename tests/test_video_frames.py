"""The video's frame renderer: antialiasing by regions draws the frame one multisampled pass draws."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("mujoco")

from youbot_capstone.physics.frames import FrameRenderer, merge_rects, screen_rects  # noqa: E402
from youbot_capstone.physics.mujoco_backend import MujocoBackend  # noqa: E402
from youbot_capstone.simulation import simulate  # noqa: E402
from youbot_capstone.task import default_task  # noqa: E402


def test_merge_rects_example_and_every_pixel_stays_covered():
    got = merge_rects(np.array([[0, 0, 10, 10], [5, 5, 20, 20], [300, 300, 310, 310]]))
    assert got == [(0, 0, 20, 20), (300, 300, 310, 310)]
    rng = np.random.default_rng(7)
    lo = rng.integers(0, 600, (30, 2))
    rects = np.hstack([lo, lo + rng.integers(1, 80, (30, 2))])
    merged = merge_rects(rects, merge_area=5000)
    assert 1 <= len(merged) < len(rects)
    for x0, y0, x1, y1 in rects:
        assert any(a <= x0 and b <= y0 and x1 <= c and y1 <= d for a, b, c, d in merged)
    assert merge_rects(rects, merge_area=-10**9) == [tuple(r) for r in rects.tolist()]  # nothing merged


def _camera(**kw):
    """An mjvGLCamera-like camera at the origin looking along +x with +z up: its near plane at 1/8 m,
    a pixel of a 640×480 frame 2⁻¹¹ m there (binary fractions: the projections below are exact)."""
    half = 240 * 2.0**-11
    base = dict(pos=(0.0, 0.0, 0.0), forward=(1.0, 0.0, 0.0), up=(0.0, 0.0, 1.0), frustum_near=0.125,
                frustum_bottom=-half, frustum_top=half, frustum_center=0.0)
    return SimpleNamespace(**{**base, **kw})


def test_screen_rects_project_through_the_frustum():
    # right = forward × up = -y.  1 m ahead: y = -1/8 m is 1/64 m right at the near plane = 32 px
    # right of column 320; z = 1/2 m is 1/16 m up = 128 px above row 240; z = 1 m is above the frame.
    corners = np.array([[[1.0, 0.0, 0.0]], [[1.0, -0.125, 0.0]], [[1.0, 0.0, 0.5]], [[1.0, 0.0, 1.0]]])
    got = screen_rects(corners, _camera(), 640, 480, margin=2)
    assert got.tolist() == [[318, 238, 322, 242], [350, 238, 354, 242], [318, 366, 322, 370]]
    assert screen_rects(corners, _camera(), 640, 480, margin=0).size == 0  # points cover no pixel
    # groups: the first two points as one rectangle, then the third
    grouped = screen_rects(corners, _camera(), 640, 480, margin=2, starts=np.array([0, 2, 3]))
    assert grouped.tolist() == [[318, 238, 354, 242], [318, 366, 322, 370]]
    # the frustum's centre moved 1/64 m right: the axis point is 32 px left of the middle
    assert screen_rects(corners[:1], _camera(frustum_center=2.0**-6), 640, 480, margin=1).tolist() == [
        [287, 239, 289, 241]
    ]
    behind = np.array([[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]])
    assert screen_rects(behind, _camera(), 640, 480) is None  # unbounded: the whole frame is drawn


@pytest.fixture(scope="module")
def scene():
    task = default_task()
    backend = MujocoBackend(task)
    configs = simulate(task).configs
    states = []
    for line in (0, 640, 1000, 1500):  # driving, reaching, carrying, placing
        backend.index.set_robot(backend.data, configs[line])
        chassis, cube = configs[line, 1:3], np.asarray(task.cube_initial[:2])
        aim = np.array([*(chassis + cube) / 2, 0.15])  # the video's camera, unsmoothed
        states.append((backend.data.qpos.copy(), aim, 1.0 + 0.9 * float(np.hypot(*(chassis - cube)))))
    states.append((states[1][0], states[1][1], 0.45))  # close up: the robot runs off the frame's edges
    yield backend.model, states
    backend.close()


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = np.mean((a.astype(float) - b.astype(float)) ** 2)
    return float("inf") if mse == 0 else 10 * np.log10(255**2 / mse)


def test_regions_draw_the_multisampled_frame(scene):
    model, states = scene
    by_regions = FrameRenderer(model, 640, 480)
    one_pass = FrameRenderer(model, 640, 480, regions=False)
    stepped = FrameRenderer(model, 640, 480, antialias=False)
    try:
        for qpos, lookat, distance in states:
            frames = [np.frombuffer(r.render(qpos, lookat, distance), np.uint8).reshape(480, 640, 3)
                      for r in (by_regions, one_pass, stepped)]
            smooth, reference, steps = (f.astype(np.int16) for f in frames)
            assert _psnr(smooth, reference) > 60, distance
            assert np.mean(np.abs(smooth - reference).max(axis=2) > 8) < 1e-4
            assert _psnr(steps, reference) < 45  # without multisampling the edges differ: the test can fail
            out = np.empty((480, 640, 3), np.uint8)
            by_regions.render_into(qpos, lookat, distance, out)
            assert out.tobytes() == frames[0].tobytes()
        assert by_regions.regions_drawn >= len(states) and one_pass.regions_drawn == 0
        # the rectangles covered a fraction of the frame (the point of drawing by regions)
        assert by_regions.region_pixels < 0.6 * 2 * len(states) * 640 * 480
    finally:
        for r in (by_regions, one_pass, stepped):
            r.close()


def test_shadows_are_drawn_in_one_multisampled_pass(scene):
    model, states = scene
    renderer = FrameRenderer(model, 640, 480, shadows=True)
    try:
        frame = renderer.render(*states[0])
        assert len(frame) == 640 * 480 * 3 and renderer.regions_drawn == 0
    finally:
        renderer.close()


def test_an_error_while_frames_stream_leaves_no_file_and_no_shared_memory(tmp_path, monkeypatch):
    """The first frame arrives, then rendering fails: that error reaches the caller; no MP4, no
    temporary file, and the shared memory of the frames is unlinked."""
    from multiprocessing import shared_memory

    from youbot_capstone.physics import video

    created = []

    class Recorded(shared_memory.SharedMemory):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            if kwargs.get("create"):
                created.append(self.name)

    real = video._pooled_frames

    def failing(pool, batches, slots):
        frames = real(pool, batches, slots)
        yield next(frames)
        raise RuntimeError("a render process failed")

    monkeypatch.setattr(shared_memory, "SharedMemory", Recorded)
    monkeypatch.setattr(video, "_pooled_frames", failing)
    path = tmp_path / "v.mp4"
    with pytest.raises(RuntimeError, match="a render process failed"):
        video.render_video(default_task(), simulate(default_task()).configs[:40], path, progress=False, jobs=2)
    assert list(tmp_path.iterdir()) == [] and len(created) == 1
    with pytest.raises(FileNotFoundError):
        shared_memory.SharedMemory(name=created[0]).close()  # unlinked


# --- what a viewer sees: the framing, the captions, the overlay ---------------------------------------


def test_phases_name_the_segments_from_the_gripper_column():
    from youbot_capstone.physics.video import phases

    g = [0] * 100 + [1] * 200 + [0] * 100
    got = phases(g)
    assert got[0] == ("segments 1-2: to the cube", "open")
    assert got[100] == ("segment 3: grasping the cube", "closing") and got[162][1] == "closing"
    assert got[163] == ("segments 4-6: carrying the cube to the goal", "closed")
    assert got[300] == ("segment 7: letting go of the cube", "opening")
    assert got[363] == ("segment 8: backing away", "open")
    assert phases(g, throw=True)[300][0] == "released: the cube in flight"
    assert {p for p, _ in phases([0] * 50)} == {"segments 1-2: to the cube"}  # never closes


def test_framing_keeps_every_point_inside_the_frame_it_renders(scene):
    """The cube, the gripper and the goal of a moving film, through the renderer's own camera: all
    inside the frame, off its edges and below the caption band."""
    from youbot_capstone.physics import video

    model, _ = scene
    rng = np.random.default_rng(3)
    walk = np.cumsum(rng.normal(0, 0.02, (60, 2, 3)), axis=0) + [[1.0, 0.0, 0.025], [0.5, -0.2, 0.4]]
    goal = np.broadcast_to([0.0, -1.0, 0.0], (60, 1, 3))
    points = np.concatenate([walk, goal], axis=1)
    lookat, distance = video.framing(points, 25)
    assert np.all(distance >= video.FRAMING_MIN_DISTANCE - 1e-9)
    renderer = FrameRenderer(model, 640, 480, camera=(video.CAMERA_AZIMUTH, video.CAMERA_ELEVATION))
    try:
        qpos = np.array(MujocoBackend(default_task()).data.qpos)
        for k in range(0, 60, 7):
            renderer.render(qpos, lookat[k], float(distance[k]))
            px = video._projector(renderer)(points[k])
            assert px is not None
            assert np.all((px[:, 0] > 20) & (px[:, 0] < 620)), (k, px)
            assert np.all((px[:, 1] > video.BAND) & (px[:, 1] < 470)), (k, px)
    finally:
        renderer.close()


def _colour_share(frame: np.ndarray, rgb, tol: int = 40) -> float:
    return float(np.mean(np.all(np.abs(frame.astype(int) - rgb) <= tol, axis=2)))


def test_the_video_says_where_it_is_and_how_it_ended(tmp_path):
    """A short film: the caption band on every frame, the goal ringed in green from the first frame,
    the verdict box over its last second (here: the whole of it), and the still is a frame of it."""
    iio = pytest.importorskip("imageio.v2")
    pytest.importorskip("imageio_ffmpeg")
    from youbot_capstone.physics import video

    task = default_task()
    configs = simulate(task).configs[:60]
    path, still = tmp_path / "v.mp4", tmp_path / "still.png"
    result = video.render_video(task, configs, path, progress=False, still=(0.0, still))
    reader = iio.get_reader(str(path))
    frames = [reader.get_data(k) for k in range(reader.count_frames())]
    reader.close()
    assert len(frames) == 15
    for frame in (frames[0], frames[-1]):
        band = frame[: video.BAND].astype(int)
        assert np.abs(band - video.BAND_COLOUR).max(axis=2).mean() < 40  # the band, mostly its colour
        assert (band.min(axis=2) > 180).mean() > 0.01  # with white text on it
        assert _colour_share(frame, video.GOAL_COLOUR) > 2e-4  # the goal's ring
        bottom = frame[-60:].astype(int)
        box = video.verdict_text(result)
        assert box.startswith("SUCCESS") or box.startswith("FAILURE")
        green, red = (20, 120, 40), (170, 25, 25)
        assert _colour_share(bottom, green if result.success else red) > 0.05  # the verdict's box
    png = np.asarray(iio.imread(still))
    assert png.shape == (480, 640, 3) and _colour_share(png[: video.BAND], video.BAND_COLOUR, 20) > 0.5


def test_the_verdict_in_words_says_the_distance():
    from types import SimpleNamespace

    from youbot_capstone.physics.video import verdict_text

    ok = SimpleNamespace(throw_target=None, landing_error_m=None, success=True, position_error_m=0.0032,
                         yaw_error_rad=np.radians(0.4), reasons=[])
    assert verdict_text(ok) == "SUCCESS: the cube rests at the goal, 3.2 mm and 0.4° off"
    bad = SimpleNamespace(throw_target=None, landing_error_m=None, success=False, position_error_m=0.25,
                          yaw_error_rad=0.0, reasons=["the cube was never grasped"])
    assert verdict_text(bad) == "FAILURE: the cube was never grasped (250 mm from the goal)"
    throw = SimpleNamespace(throw_target=[0.3, -1.2], landing_error_m=0.0026, success=True, position_error_m=0.1,
                            yaw_error_rad=0.0, reasons=[])
    assert verdict_text(throw) == "SUCCESS: the cube landed 2.6 mm from the target"


def test_the_verdict_shows_once_the_outcome_is_on_screen():
    from types import SimpleNamespace

    from youbot_capstone.physics.video import GRIPPER_HOLD, captions

    configs = np.zeros((1001, 13))
    configs[100:600, 12] = 1  # closes at 1.00 s, opens at 6.00 s; the film lasts 10 s
    result = SimpleNamespace(throw_target=None, landing_error_m=None, success=True, position_error_m=0.001,
                             yaw_error_rad=0.0, reasons=[])
    task = SimpleNamespace(cube_goal=[0.0, -1.0, 0.0], throw_target=None)
    lines = list(range(0, 1001, 4))
    shown = [c.time for c in captions(task, configs, lines, result, 25) if c.verdict is not None]
    assert shown[0] == pytest.approx(6.0 + GRIPPER_HOLD, abs=0.04) and shown[-1] == 10.0
    throw = SimpleNamespace(cube_goal=[0.3, -1.2, 0.0], throw_target=np.array([0.3, -1.2]))
    heights = np.where(np.array(lines) * 0.01 < 6.4, 0.3, 0.025)  # the thrown cube comes down at 6.4 s
    thrown = SimpleNamespace(**{**vars(result), "throw_target": [0.3, -1.2], "landing_error_m": 0.002})
    shown = [c.time for c in captions(throw, configs, lines, thrown, 25, heights) if c.verdict is not None]
    assert shown[0] == pytest.approx(6.4, abs=0.04)
    configs[:, 12] = 0  # never closes: the verdict over the last second only
    shown = [c.time for c in captions(task, configs, lines, result, 25) if c.verdict is not None]
    assert shown[0] == pytest.approx(9.0, abs=0.04)
