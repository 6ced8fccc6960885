"""Physics replay speed: the default task's CSV (2,100 lines) at a 2 ms step, no video.

    python code/benchmarks/bench_replay.py [--timestep 0.002] [--repeat 5]

Needs the sim extra.  Side by side in one process, best of ``--repeat`` each (the machine is shared:
absolute times drift, the ratio is what to read):

* ``replay``: the engine-neutral core driving the MuJoCo backend (this package);
* the reference: a straightforward stepping loop (0.40 s on the reference machine): per physics step it writes the
  prescribed joints through index arrays, computes the finger target in a method, and per line
  reads every body, geom and contact through MjData's attributes.  Both play the same model and
  the same steps, so their traces must be identical (printed).

Target: 0.25 s where the reference takes 0.40 s, i.e. a ratio <= 0.625.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from youbot_capstone.physics.core import FINGER_MAX, FINGER_MIN, PREROLL, replay, substeps_per_line
from youbot_capstone.physics.mujoco_backend import MujocoBackend
from youbot_capstone.simulation import simulate
from youbot_capstone.task import default_task
from youbot_capstone.youbot import DT

REFERENCE_S, TARGET_S = 0.40, 0.25  # [s] the reference loop on the reference machine, and the target


def reference_replay(task, configs, timestep: float = 0.002, hold: float = 1.0) -> np.ndarray:
    """The replay's old stepping loop, kept for this comparison: (N, 4) cube position and opening."""
    b = MujocoBackend(task, timestep=timestep)
    mujoco, m, d, idx = b.mujoco, b.model, b.data, b.index
    n, speed = substeps_per_line(timestep), b.params.finger_speed
    pos = configs[:, idx.csv_cols]
    step = np.zeros_like(pos)
    step[:-1] = np.diff(pos, axis=0)
    vel, grip = step / DT, configs[:, 12]
    out = np.empty((len(configs), 4))
    state = {"t": -PREROLL, "from": 0.0, "t0": 0.0, "dir": 0.0}

    def substep(q, v):
        d.qpos[idx.qpos_adr] = q
        d.qvel[idx.dof_adr] = v
        t = state["t"] + timestep
        d.ctrl[0] = min(FINGER_MAX, max(FINGER_MIN, state["from"] + state["dir"] * speed * (t - state["t0"])))
        mujoco.mj_step(m, d)
        state["t"] += timestep

    def record(i):
        g = d.contact.geom[: d.ncon]
        cube = (g == idx.geom_cube).any(axis=1)
        floor = (g == idx.geom_floor).any(axis=1)
        pads = [(g == p).any(axis=1) for p in idx.geom_pads]
        _ = bool((cube & pads[0]).any() and (cube & pads[1]).any()), bool(((pads[0] | pads[1]) & floor).any())
        _ = d.xmat[idx.cube_body].reshape(3, 3).copy(), d.site_xpos[idx.ee_site].copy()
        _ = d.site_xmat[idx.ee_site].reshape(3, 3).copy(), d.qvel[idx.finger_dof[0]]
        _ = min(d.geom_xpos[p, 2] - np.abs(d.geom_xmat[p, 6:9]) @ m.geom_size[p] for p in idx.geom_pads)
        out[i, :3], out[i, 3] = d.xpos[idx.cube_body], d.qpos[idx.finger_qpos].sum()

    mujoco.mj_resetData(m, d)
    idx.set_robot(d, configs[0])
    d.qpos[idx.finger_qpos] = state["from"] = FINGER_MIN if grip[0] == 1.0 else FINGER_MAX
    d.ctrl[0] = state["from"]
    mujoco.mj_forward(m, d)
    for _ in range(round(PREROLL / timestep)):
        substep(pos[0], np.zeros(12))
    state["t"] = 0.0
    for i in range(len(configs)):
        if i > 0 and grip[i] != grip[i - 1]:
            state.update({"from": float(d.qpos[idx.finger_qpos[0]]), "t0": state["t"],
                          "dir": -1.0 if grip[i] == 1.0 else 1.0})
        for k in range(n):
            substep(pos[i] + (k / n) * step[i], vel[i])
            if k == 0:
                record(i)
    for _ in range(round(hold / timestep)):
        substep(pos[-1], np.zeros(12))
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timestep", type=float, default=0.002, help="physics step [s] (default 0.002)")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each; the best is reported")
    args = parser.parse_args(argv)
    task = default_task()
    configs = np.round(simulate(task).configs, 8)
    new, ref = [], []
    result = replay(task, configs, timestep=args.timestep)  # compile once, warm caches
    for _ in range(args.repeat):  # interleaved, so a load spike hits both
        t0 = time.perf_counter()
        result = replay(task, configs, timestep=args.timestep)
        new.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        old = reference_replay(task, configs, timestep=args.timestep)
        ref.append(time.perf_counter() - t0)
    trace = result.trace
    same = np.array_equal(old[:, :3], trace.cube_pos) and np.array_equal(old[:, 3], trace.opening)
    ratio = min(new) / min(ref)
    print(f"replay of {len(configs)} lines at {args.timestep * 1000:g} ms, best of {args.repeat}:")
    print(f"  replay (core + MuJoCo backend): {min(new):.3f} s ({min(new) / len(configs) * 1e6:.0f} µs a line)")
    print(f"  reference (a plain loop):       {min(ref):.3f} s  (reference machine: {REFERENCE_S:.2f} s)")
    print(f"  ratio {ratio:.2f} (target <= {TARGET_S / REFERENCE_S:.3f}: {TARGET_S:.2f} s where the reference took "
          f"{REFERENCE_S:.2f} s) -> {ratio * REFERENCE_S:.3f} s at the reference's {REFERENCE_S:.2f} s")
    print(f"  identical trace (cube position, opening, every line): {'yes' if same else 'NO'}; "
          f"success {result.success}, {result.position_error_m * 1000:.4f} mm from the goal, "
          f"slip {result.max_slip_m * 1000:.4f} mm")


if __name__ == "__main__":
    main()
