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
