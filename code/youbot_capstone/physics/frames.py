"""The video's offscreen frame renderer: one GL context, frames drawn from recorded ``qpos``.

On a software rasteriser (Mesa llvmpipe, what a headless machine has) 4× multisampling of the
whole frame costs more than everything else together: each sample is cleared, depth-tested and
written, and the resolve to one colour a pixel is a pass of its own.  Yet in this scene only the
robot, the cube and the floor markers have silhouettes: the floor is one textured plane, which
looks the same with and without multisampling (its fragment is shaded once a pixel, at the pixel's
centre, either way).  So an antialiased frame is drawn in two kinds of pass:

1. the floor alone over the whole frame, one sample a pixel;
2. for each screen rectangle around the other geoms (their bounding boxes projected with the
   frame's camera, grouped so that few rectangles cover them), the whole scene again with 4×
   multisampling, through the sub-frustum of that rectangle only, resolved and pasted in.

Every pixel of a rectangle is then the pixel the 4× multisampled frame has (the same camera, the
same pixel grid), and every pixel outside one sees only the floor, which both draw alike:
``tests/test_video_frames.py`` compares the two.  With shadows (cast from the robot onto the floor
outside the rectangles), with a scene that draws anything but geoms after its planes, and
for frames whose rectangles would cover most of it, the frame is one multisampled pass.

The floor's texture is sampled from the nearest mipmap level (``GL_LINEAR_MIPMAP_NEAREST``) instead
of blending two (trilinear): on the low-contrast checker this changes pixels by at most 4 levels of
255 (57.6 dB) and saves a third of the floor's cost.
"""

from __future__ import annotations

import copy
import time
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

__all__ = ["FrameRenderer", "screen_rects", "merge_rects"]

#: Grid spacing [m] the floor plane is drawn with (``geom_size[2]`` of a plane is for rendering only).
#: The scene's 5 cm makes the renderer light the floor on its maximum 200×200 grid, a quarter of a
#: frame's CPU; at 1 m the pixels differ by at most one level in a tenth of a percent of them.
FLOOR_GRID = 1.0
MSAA_SAMPLES = 4  #: multisamples where edges are drawn (llvmpipe offers 4 only: 2 is rounded up)
#: Tessellation of the built-in shapes: 8 stacks (MuJoCo's default 16) along capsules and cylinders
#: and one quad a box face (4×4) — the lighting is per vertex and constant along a cylinder, so only
#: a few pixels where shapes intersect change (0.02 % of a frame), for a sixth less CPU a frame.
RENDER_STACKS, RENDER_QUADS = 8, 1
#: Pixels [px] added around each projected bounding box: a multisampled edge colours the pixel it
#: touches, and the frustum is single precision.
RECT_MARGIN = 2
#: Two rectangles are drawn as their bounding rectangle when that adds at most this many pixels
#: [px²]: a pass costs about as much as multisampling this many more pixels (its draw calls).
MERGE_AREA = 12_000
#: Beyond this fraction of the frame in rectangles, one multisampled pass costs less than the floor
#: pass and the rectangles (results/obstacles' frames, 20–40 % in rectangles, cost the same either way).
MOST_OF_FRAME = 0.4
_GL_LINEAR_MIPMAP_NEAREST = 0x2701
_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)


def merge_rects(rects: NDArray[np.int64], merge_area: int = MERGE_AREA) -> list[tuple[int, int, int, int]]:
    """Group pixel rectangles ``(x0, y0, x1, y1)``: each joins the first group whose bounding
    rectangle grows by at most ``merge_area`` pixels [px²] beyond the two (their overlap counted once)
    by taking it in, until no two groups would; every input pixel stays covered.

    Examples
    --------
    >>> merge_rects(np.array([[0, 0, 10, 10], [5, 5, 20, 20], [300, 300, 310, 310]]))
    [(0, 0, 20, 20), (300, 300, 310, 310)]
    """
    groups = [tuple(int(v) for v in r) for r in np.asarray(rects).reshape(-1, 4)]
    merged = True
    while merged and len(groups) > 1:  # a pass of first fits; a few rectangles, so plain Python
        merged = False
        out: list[tuple[int, int, int, int]] = []
        for a in groups:
            for k, b in enumerate(out):
                u = (min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]), max(a[3], b[3]))
                iw, ih = min(a[2], b[2]) - max(a[0], b[0]), min(a[3], b[3]) - max(a[1], b[1])
                both = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1])
                if iw > 0 and ih > 0:
                    both -= iw * ih
                if (u[2] - u[0]) * (u[3] - u[1]) - both <= merge_area:
                    out[k], merged = u, True
                    break
            else:
                out.append(a)
        groups = out
    return groups


def screen_rects(
    corners: NDArray[np.float64],
    camera: Any,
    width: int,
    height: int,
    margin: int = RECT_MARGIN,
    starts: NDArray[np.intp] | None = None,
) -> NDArray[np.int64] | None:
    """Pixel rectangles ``(x0, y0, x1, y1)`` (G, 4), rows counted from the bottom as OpenGL does, that
    hold each group of world points ``corners`` (G, K, 3) — or each run of groups that begins at an
    index of ``starts`` — seen by ``camera`` (an ``mjvGLCamera``:
    position, forward, up and the frustum at its near plane) in a ``width``×``height`` frame; clipped
    to the frame, empty ones dropped.  ``None`` when a point is not in front of the near plane (the
    projection of what lies there is unbounded): then draw the whole frame.

    Example Input: the point 1 m ahead on the axis of a camera at the origin looking along +x, +z up,
    near plane 1/8 m, frustum ±0.15625 × ±0.1171875 there; 640×480, ``margin=2``
    Output: ``[[318, 238, 322, 242]]`` (pixel (320, 240), 2 pixels around it)
    """
    (fx, fy, fz), (ux, uy, uz) = camera.forward, camera.up
    # right = forward × up (written out: np.cross costs more than the rest of this function)
    basis = np.array([[fy * uz - fz * uy, fz * ux - fx * uz, fx * uy - fy * ux], [ux, uy, uz], [fx, fy, fz]])
    near, bottom, top = float(camera.frustum_near), float(camera.frustum_bottom), float(camera.frustum_top)
    pixel = (top - bottom) / height  # [m] a pixel's side at the near plane
    origin = np.array([float(camera.frustum_center) - 0.5 * width * pixel, bottom])
    g, k = corners.shape[:2]
    view = (corners.reshape(-1, 3) - np.array(camera.pos, dtype=float)) @ basis.T
    depth = view[:, 2]
    if not depth.min() > near:
        return None
    xy = (view[:, :2] * (near / depth)[:, None]).reshape(g, k, 2)
    lo, hi = xy.min(axis=1), xy.max(axis=1)
    if starts is not None:
        lo, hi = np.minimum.reduceat(lo, starts), np.maximum.reduceat(hi, starts)
    lo = np.floor((lo - origin) / pixel) - margin
    hi = np.ceil((hi - origin) / pixel) + margin
    r = np.minimum(np.maximum(np.concatenate([lo, hi], axis=1), 0), [width, height, width, height]).astype(np.int64)
    return r[(r[:, 2] > r[:, 0]) & (r[:, 3] > r[:, 1])]


class FrameRenderer:
    """Frames of ``model`` from a free camera, as RGB bytes (``height``·``width``·3, top row first).

    ``antialias`` draws the edges with 4× multisampling: by regions (the module's docstring) unless
    ``shadows`` or ``regions=False``, then the whole frame multisampled in one pass.  ``close()``
    frees the GL context.  ``nearest_mipmap=False`` keeps MuJoCo's trilinear texture filtering.
    """

    opened: ClassVar[bool] = False  #: this process has opened a GL context (a fork of it can deadlock)

    def __init__(
        self,
        model: Any,
        width: int,
        height: int,
        *,
        shadows: bool = False,
        antialias: bool = True,
        regions: bool = True,
        camera: tuple[float, float] = (135.0, -30.0),
        nearest_mipmap: bool = True,
    ) -> None:
        from .scene import import_mujoco

        self.mujoco = mujoco = import_mujoco()
        self.width, self.height = int(width), int(height)
        model = copy.copy(model)  # the render settings below stay out of the physics model
        floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        if floor >= 0 and model.geom_type[floor] == mujoco.mjtGeom.mjGEOM_PLANE:
            model.geom_size[floor, 2] = FLOOR_GRID
        model.vis.quality.numstacks, model.vis.quality.numquads = RENDER_STACKS, RENDER_QUADS
        self.model = model
        self.data = mujoco.MjData(model)
        FrameRenderer.opened = True
        self._gl = mujoco.GLContext(self.width, self.height)
        self._gl.make_current()
        self._contexts: list[Any] = []
        self._nearest_mipmap = nearest_mipmap
        self.scene = mujoco.MjvScene(model, maxgeom=max(1000, 2 * model.ngeom))
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
        self.option = mujoco.MjvOption()
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.azimuth, self.camera.elevation = camera
        self._full = mujoco.MjrRect(0, 0, self.width, self.height)
        self._most = MOST_OF_FRAME * self.width * self.height
        self._frame = np.empty((self.height, self.width, 3), np.uint8)  # bottom row first, as GL reads
        self._patch = np.empty(self.width * self.height * 3, np.uint8)
        # One pass draws with this context (4× multisampled if antialiased), and so do the rectangles;
        # the floor pass with a one-sample context of its own.
        self._one_pass = self._context(MSAA_SAMPLES if antialias else 0)
        self._floor_pass = self._context(0) if antialias and regions and not shadows else None
        if self._floor_pass is not None:
            self._plan_regions()
        self.stages: dict[str, float] | None = None  #: a dict: CPU-seconds by stage are added to it
        self._clock = 0.0
        self.regions_drawn = 0  #: rectangles drawn multisampled so far (by regions only)
        self.region_pixels = 0  #: and their pixels

    def _context(self, samples: int) -> Any:
        mujoco = self.mujoco
        m = copy.copy(self.model)
        m.vis.quality.offsamples = samples
        context = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_150.value)
        self._contexts.append(context)
        if self._nearest_mipmap:
            _sample_nearest_mipmap(context)
        return context

    def _plan_regions(self) -> None:
        """Which scene geoms are the floor (drawn alone first) and the model geoms of the others, with
        their local bounding boxes; no regions when the scene holds anything else."""
        mujoco, m, scn = self.mujoco, self.model, self.scene
        mujoco.mj_forward(m, self.data)
        mujoco.mjv_updateScene(m, self.data, self.option, None, self.camera, mujoco.mjtCatBit.mjCAT_ALL.value, scn)
        kinds = [(int(g.type), int(g.objtype), int(g.objid)) for g in (scn.geoms[i] for i in range(scn.ngeom))]
        plane, geom = int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtObj.mjOBJ_GEOM)
        n_floor = 0
        while n_floor < len(kinds) and kinds[n_floor][0] == plane:
            n_floor += 1
        others = kinds[n_floor:]
        if n_floor == 0 or any(t == plane or o != geom for t, o, _ in others):
            self._floor_pass = None  # one multisampled pass
            return
        self._n_geoms, self._n_floor = len(kinds), n_floor
        # One rectangle a robot, cube or other tree of bodies (their geoms overlap on screen anyway),
        # one a geom fixed to the world (the markers' sides, obstacles): the merge groups the rest.
        ids = np.array([i for _, _, i in others], dtype=np.intp)
        root = m.body_rootid[m.geom_bodyid[ids]]
        key = np.where(root == 0, -1 - ids, root)
        order = np.argsort(key, kind="stable")
        self._ids = ids[order]
        self._starts = np.flatnonzero(np.r_[True, np.diff(key[order]) != 0])
        aabb = m.geom_aabb[self._ids]  # (center, half-size) in each geom's frame
        self._local = aabb[:, None, :3] + _SIGNS[None] * aabb[:, None, 3:]  # (G, 8, 3)

    def render(self, qpos: NDArray[np.float64], lookat: NDArray[np.float64], distance: float) -> bytes:
        """The frame of the scene at ``qpos`` seen from ``lookat`` at ``distance`` [m]."""
        self._draw(qpos, lookat, distance)
        frame = np.flipud(self._frame).tobytes()
        self._mark("flip + copy out")
        return frame

    def render_into(
        self, qpos: NDArray[np.float64], lookat: NDArray[np.float64], distance: float, out: NDArray[np.uint8]
    ) -> None:
        """``render`` into ``out`` (height, width, 3), e.g. shared memory."""
        self._draw(qpos, lookat, distance)
        np.copyto(out, self._frame[::-1])
        self._mark("flip + copy out")

    def _draw(self, qpos: NDArray[np.float64], lookat: NDArray[np.float64], distance: float) -> None:
        mujoco, m, d, scn = self.mujoco, self.model, self.data, self.scene
        self._gl.make_current()  # a process may hold several renderers
        self._mark(None)
        d.qpos[:] = qpos
        mujoco.mj_forward(m, d)
        self.camera.lookat[:] = lookat
        self.camera.distance = distance
        mujoco.mjv_updateScene(m, d, self.option, None, self.camera, mujoco.mjtCatBit.mjCAT_ALL.value, scn)
        self._mark("scene (mj_forward, mjv_updateScene)")
        rects = None
        if self._floor_pass is not None and scn.ngeom == self._n_geoms:
            corners = d.geom_xpos[self._ids, None, :] + np.einsum(
                "gij,gkj->gki", d.geom_xmat[self._ids].reshape(-1, 3, 3), self._local
            )
            eye = mujoco.mjv_averageCamera(scn.camera[0], scn.camera[1])
            rects = screen_rects(corners, eye, self.width, self.height, starts=self._starts)
            rects = None if rects is None else merge_rects(rects)
            if rects is not None and sum((x1 - x0) * (y1 - y0) for x0, y0, x1, y1 in rects) > self._most:
                rects = None  # most of the frame has edges (obstacles near the camera): one pass is cheaper
            self._mark("rectangles (project, merge)")
        frame = self._frame
        if rects is None:  # one pass, multisampled if antialiased
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._one_pass)
            mujoco.mjr_render(self._full, scn, self._one_pass)
            self._mark("one pass: draw")
            mujoco.mjr_readPixels(frame, None, self._full, self._one_pass)
            self._mark("one pass: resolve + read back")
        else:
            self._draw_by_regions(rects)

    def _draw_by_regions(self, rects: list[tuple[int, int, int, int]]) -> None:
        mujoco, scn, frame = self.mujoco, self.scene, self._frame
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._floor_pass)
        n_geoms, scn.ngeom = scn.ngeom, self._n_floor
        try:
            mujoco.mjr_render(self._full, scn, self._floor_pass)
        finally:
            scn.ngeom = n_geoms
        self._mark("floor pass: draw")
        mujoco.mjr_readPixels(frame, None, self._full, self._floor_pass)
        self._mark("floor pass: read back")
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._one_pass)
        eyes = list(scn.camera)
        saved = [(e.frustum_center, e.frustum_bottom, e.frustum_top) for e in eyes]
        try:
            for x0, y0, x1, y1 in rects:
                w, h = x1 - x0, y1 - y0
                for e, (center, bottom, top) in zip(eyes, saved, strict=True):
                    pixel = (top - bottom) / self.height
                    e.frustum_bottom, e.frustum_top = bottom + y0 * pixel, bottom + y1 * pixel
                    e.frustum_center = center + (0.5 * (x0 + x1) - 0.5 * self.width) * pixel
                viewport = mujoco.MjrRect(0, 0, w, h)
                mujoco.mjr_render(viewport, scn, self._one_pass)
                self._mark("regions 4×: draw")
                patch = self._patch[: w * h * 3].reshape(h, w, 3)
                mujoco.mjr_readPixels(patch, None, viewport, self._one_pass)
                frame[y0:y1, x0:x1] = patch
                self._mark("regions 4×: resolve + read back + paste")
                self.regions_drawn += 1
                self.region_pixels += w * h
        finally:
            for e, (center, bottom, top) in zip(eyes, saved, strict=True):
                e.frustum_center, e.frustum_bottom, e.frustum_top = center, bottom, top

    def _mark(self, stage: str | None) -> None:
        """With ``stages`` a dict: add the CPU time since the last mark to ``stages[stage]``, after the
        GL commands so far have finished (a benchmark's breakdown; off, this costs nothing)."""
        if self.stages is None:
            return
        self.mujoco.mjr_finish()
        now = time.process_time()
        if stage is not None:
            self.stages[stage] = self.stages.get(stage, 0.0) + now - self._clock
        self._clock = now

    def close(self) -> None:
        if self._gl is None:
            return
        self._gl.make_current()
        for context in self._contexts:
            context.free()
        self._contexts.clear()
        self._gl.free()
        self._gl = None


def _sample_nearest_mipmap(context: Any) -> None:
    """Sample ``context``'s 2-D textures from the nearest mipmap level (bilinear within it)."""
    try:
        from OpenGL import GL
    except ImportError:  # PyOpenGL comes with mujoco; without it the filtering stays trilinear
        return
    for i in range(context.ntexture):
        if int(context.textureType[i]) == 0:  # mjTEXTURE_2D
            GL.glBindTexture(GL.GL_TEXTURE_2D, int(context.texture[i]))
            GL.glTexParameteri(GL.GL_TEXTURE_2D, GL.GL_TEXTURE_MIN_FILTER, _GL_LINEAR_MIPMAP_NEAREST)
    GL.glBindTexture(GL.GL_TEXTURE_2D, 0)
