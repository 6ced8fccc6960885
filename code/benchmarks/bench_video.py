"""Video speed: the default task's replay rendered to a 640×480, 25 fps MP4 (525 frames, 21 s of film).

    python code/benchmarks/bench_video.py [--repeat 2] [--lines N] [--stages 40] [--one-process]

Needs the sim extra.  Prints, best of ``--repeat`` each, run side by side in this one process:

* the whole video (``render_video``, 2 render processes and ffmpeg), wall time and CPU-seconds
  (this process plus its children: the render workers and ffmpeg): antialiased by regions (the
  default: the floor in one sample a pixel, 4× multisampling in rectangles around the rest), the
  same film antialiased in one pass (one 4× multisampled pass, trilinear floor texture:
  ``FrameRenderer(regions=False, nearest_mipmap=False)``), and without multisampling; beside the
  target (<= 8 s on 2 cores) and the one-pass renderer's figures on the reference machine (15.8 s; 31.6 CPU-s).
  On a shared machine the wall time says little: the CPU-seconds are the proxy — the pipeline
  overlaps, so on a quiet 2-core machine the wall time is about half of them (<= 16 CPU-s for <= 8 s);
* ``--stages N``: CPU per frame of each stage, in this process, for N frames spread over the film
  (each the best of 3 renderings, ``time.process_time`` after ``mjr_finish``; the film's camera),
  for each of the three renderers, and ffmpeg's encoding (its CPU for the same frames, piped in;
  frames far apart: an upper bound), and how far each renderer's frames are from the one-pass 4×
  multisampled ones (PSNR, largest difference);
* ``--one-process``: also ``jobs=1``, and whether its MP4 equals the 2-process one byte for byte.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from youbot_capstone.physics import video
from youbot_capstone.physics.video import X264_OPTIONS, render_video
from youbot_capstone.simulation import simulate
from youbot_capstone.task import default_task

REFERENCE_S, REFERENCE_CPU_S, TARGET_S = 15.8, 31.6, 8.0  # one-pass render on the reference machine: s, CPU-s; target
CORES = 2


def _cpu() -> float:
    """CPU-seconds of this process and its waited-for children so far."""
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _whole(task, configs, path: Path, repeat: int, **kwargs) -> tuple[float, float]:
    """Best wall time and best CPU-seconds of ``render_video`` over ``repeat`` runs."""
    walls, cpus = [], []
    for _ in range(repeat):
        c0, t0 = _cpu(), time.perf_counter()
        render_video(task, configs, path, progress=False, **kwargs)
        walls.append(time.perf_counter() - t0)
        cpus.append(_cpu() - c0)
    return min(walls), min(cpus)


RENDERERS = {  # label: FrameRenderer keywords (render_video's through video._RENDER_OPTIONS)
    "by regions (default)": {},
    "one 4× pass": {"regions": False, "nearest_mipmap": False},
    "no multisampling": {"antialias": False},
}


def _film_states(task, configs):
    """The film's recorded states and camera, as ``render_video`` computes them."""
    import mujoco

    from youbot_capstone.physics.core import Player
    from youbot_capstone.physics.mujoco_backend import MujocoBackend

    backend = MujocoBackend(task)
    model = backend.model
    lines = sorted(set(video.frame_lines(len(configs), 25)))
    row = {line: k for k, line in enumerate(lines)}
    states = np.empty((len(lines), model.nq))
    player = Player(backend, configs, task.cube_initial, task.cube_goal)

    def record(i: int) -> None:
        k = row.get(i)
        if k is not None:
            states[k] = backend.frame_state(player.joints[i, 0])

    t0 = time.process_time()
    player.run(record)
    physics_ms = (time.process_time() - t0) * 1e3 / len(lines)
    scratch = mujoco.MjData(model)
    points = np.empty((len(lines), 3, 3))
    points[:, 2] = (float(task.cube_goal[0]), float(task.cube_goal[1]), 0.0)
    for k, qpos in enumerate(states):
        scratch.qpos[:] = qpos
        mujoco.mj_kinematics(model, scratch)
        points[k, 0], points[k, 1] = scratch.xpos[backend.index.cube_body], scratch.site_xpos[backend.index.ee_site]
    lookat, distance = video.framing(points, 25)
    backend.close()
    return model, states, lookat, distance, physics_ms


def _stages(task, configs, n: int, repeat: int = 3) -> None:
    """Print CPU [ms] per frame of each stage of each renderer: ``n`` frames spread over the film, each
    the best of ``repeat`` renderings, averaged; then the encoding and the frames' differences."""
    from youbot_capstone.physics.frames import FrameRenderer

    model, states, lookat, distance, physics_ms = _film_states(task, configs)
    picked = range(0, len(states), max(1, len(states) // n))
    frames: dict[str, list[bytes]] = {}
    print(f"  physics replay, recording the states: {physics_ms:.2f} ms a frame")
    for label, options in RENDERERS.items():
        renderer = FrameRenderer(model, 640, 480, camera=(video.CAMERA_AZIMUTH, video.CAMERA_ELEVATION), **options)
        sums: dict[str, float] = {}
        frames[label] = []
        for k in picked:
            best: dict[str, float] = {}
            for _ in range(repeat):
                renderer.stages = {}
                frame = renderer.render(states[k], lookat[k], float(distance[k]))
                for name, sec in renderer.stages.items():
                    best[name] = min(best.get(name, np.inf), sec * 1e3)
            frames[label].append(frame)
            for name, ms in best.items():
                sums[name] = sums.get(name, 0.0) + ms / len(picked)
        regions = renderer.regions_drawn / (repeat * len(picked))
        cover = renderer.region_pixels / (repeat * len(picked) * 640 * 480)
        renderer.close()
        extra = f"; {regions:.2f} rectangles a frame, {cover:.1%} of its pixels" if regions else ""
        print(f"  CPU per frame by stage, {label} ({len(picked)} frames, best of {repeat} each{extra}):")
        for name, ms in sums.items():
            print(f"    {name:50s} {ms:6.2f} ms")
        print(f"    {'sum':50s} {sum(sums.values()):6.2f} ms")
    import imageio_ffmpeg

    cmd = [imageio_ffmpeg.get_ffmpeg_exe(), "-y", "-v", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", "640x480", "-r", "25", "-i", "-", "-an", "-vcodec", "libx264", "-pix_fmt", "yuv420p",
           *X264_OPTIONS, "-f", "mp4", os.devnull]
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, input=b"".join(frames["by regions (default)"]), check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    encode = after.ru_utime + after.ru_stime - kids.ru_utime - kids.ru_stime
    # Frames far apart share less than a film's consecutive ones: an upper bound of the film's cost.
    print(f"  encoding (ffmpeg {' '.join(X264_OPTIONS[:4])}): {encode * 1e3 / len(picked):.2f} ms a frame")
    reference = np.frombuffer(b"".join(frames["one 4× pass"]), np.uint8).astype(np.int16)
    for label in RENDERERS:
        diff = np.abs(np.frombuffer(b"".join(frames[label]), np.uint8).astype(np.int16) - reference)
        mse = float(np.mean(diff.astype(float) ** 2))
        psnr = "identical" if mse == 0 else f"PSNR {10 * np.log10(255**2 / mse):5.1f} dB"
        print(f"  {label:22s} vs one 4× pass: {psnr}, largest difference {diff.max()} levels, "
              f"{np.mean(diff.reshape(-1, 3).max(axis=1) > 8):.3%} of pixels more than 8")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=2, help="runs of each; the best is reported")
    parser.add_argument("--lines", type=int, default=0, help="only the first N CSV lines (default: all)")
    parser.add_argument("--stages", type=int, default=0, help="also CPU per stage, best of N frames")
    parser.add_argument("--one-process", action="store_true", help="also jobs=1, compared byte for byte")
    args = parser.parse_args(argv)
    task = default_task()
    configs = np.round(simulate(task).configs, 8)
    if args.lines:
        configs = configs[: args.lines]
    n_frames = len(video.frame_lines(len(configs), 25))
    print(f"video of {len(configs)} lines: {n_frames} frames, 640×480, 25 fps; best of {args.repeat}; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory() as tmp:  # first: a GL context opened here makes the pool spawn
        files = {}
        for label, options in RENDERERS.items():
            path = files[label] = Path(tmp) / f"{len(files)}.mp4"
            antialias = options.get("antialias", True)
            video._RENDER_OPTIONS.update({k: v for k, v in options.items() if k != "antialias"})
            try:
                wall, cpu = _whole(task, configs, path, args.repeat, antialias=antialias)
            finally:
                video._RENDER_OPTIONS.clear()
            print(f"  {label:22s}: wall {wall:5.1f} s, {cpu:5.1f} CPU-s -> ~{cpu / CORES:4.1f} s on a quiet "
                  f"{CORES}-core machine; {path.stat().st_size / 1e6:.2f} MB; load {os.getloadavg()[0]:.1f}")
        print(f"  (whole video: target <= {TARGET_S:.0f} s, i.e. <= {TARGET_S * CORES:.0f} CPU-s; "
              f"the reference machine's one-pass figures: {REFERENCE_S} s, {REFERENCE_CPU_S} CPU-s)")
        if args.one_process:
            one = Path(tmp) / "one.mp4"
            wall, cpu = _whole(task, configs, one, 1, jobs=1)
            same = one.read_bytes() == files["by regions (default)"].read_bytes()
            print(f"  1 render process:            wall {wall:5.1f} s, {cpu:5.1f} CPU-s; "
                  f"MP4 byte for byte the 2-process one: {'yes' if same else 'NO'}")
    if args.stages:
        _stages(task, configs, args.stages)


if __name__ == "__main__":
    main()
