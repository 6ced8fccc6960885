"""Scene 6's rules: where the gripper takes and puts the cube, judged as loosely as the scene would.

Scene 6 plays any CSV: its joint limits are off, the arm passes through the chassis, only the floor,
the fingers and the cube touch.  So the only things a CSV can get wrong there are the cube's: does
it lie between the fingers when they close, do they stay closed long enough, and is it put down
near the goal.  Everything else (first line, odometry, speeds, joint limits, stillness) is reported.
The physics replay, not this check, says whether the cube arrives.

The geometry at the close, in {e} (x_e the fingers' width direction, y_e the closing axis, z_e the
approach): ``p`` is the cube's centre, ``h`` its half-extent along each axis (5 cm square-on, more
when it is turned: ``h_k = s/2 · Σ_j |R_ec[k, j]|``).  The fingers, open to 7 cm, span
``y ∈ [-3.5, 3.5] cm`` and, 3.5 cm long with {e} at their tips, ``z ∈ [-3.5, 0] cm``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..gripper import infer_cube_poses
from ..lie import se3_inv
from ..youbot import CUBE_SIZE, FINGER_LENGTH
from .core import CriterionResult, Facts, judge, report
from .criteria import SCENE6_LIMITS, closing_axis_off_faces, released_position, released_yaw, to_mm

__all__ = ["between_fingers_y", "between_fingers_x", "finger_overlap", "grasp_pose", "put_down_position",
           "put_down_yaw", "put_down_pose", "cube_poses_from_csv", "NOTE"]

_S = SCENE6_LIMITS
NOTE = ("Scene 6 rules: the physics replay (youbot-capstone replay TASK --csv FILE: MuJoCo, or --engine bullet "
        "or ode) is the judge of whether the cube arrives; this check says where {e} takes and puts it")


def _cube_in_e(f: Facts) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The cube's centre in {e} at the close, and its half-extents along x_e, y_e, z_e."""
    T_ec = se3_inv(f.pose(f.close)) @ f.cube_start
    h = CUBE_SIZE / 2 * np.abs(T_ec[:3, :3]).sum(axis=1)
    return T_ec[:3, 3], h


def between_fingers_y(f: Facts) -> CriterionResult | None:
    if f.close is None:
        return None
    p, h = _cube_in_e(f)
    room = _S["between_fingers_y"].value - h[1]  # [m] how far the centre may be off {e} along y_e
    return judge("between_fingers_y", to_mm(abs(p[1])), to_mm(room),
                 f"cube centre {{figure}} mm from {{{{e}}}} along the closing axis y_e (its width there "
                 f"{to_mm(2 * h[1]):.1f} mm, the open fingers 70 mm apart)", unit="mm",
                 figures={"grasp_offset_ye_mm": to_mm(p[1])})


def between_fingers_x(f: Facts) -> CriterionResult | None:
    if f.close is None:
        return None
    p, h = _cube_in_e(f)
    return judge("between_fingers_x", to_mm(abs(p[0])), to_mm(h[0]),
                 "cube centre {figure} mm from {{e}} along x_e (the fingers' centre line on its faces)", unit="mm",
                 figures={"grasp_offset_xe_mm": to_mm(p[0])})


def finger_overlap(f: Facts) -> CriterionResult | None:
    if f.close is None:
        return None
    p, h = _cube_in_e(f)
    overlap = min(0.0, p[2] + h[2]) - max(-FINGER_LENGTH, p[2] - h[2])
    return judge("finger_overlap", to_mm(overlap), _S["finger_overlap"],
                 f"the fingers (35 mm, {{{{e}}}} at their tips) overlap the cube by {{figure}} mm along the "
                 f"approach axis (cube centre {to_mm(p[2]):+.1f} mm along z_e)", at_least=True, strict=True,
                 figures={"grasp_offset_ze_mm": to_mm(p[2]), "finger_overlap_mm": to_mm(overlap)})


def grasp_pose(f: Facts) -> CriterionResult | None:
    """Reported: {e} at the close against the cube's start (horizontal offset, height, approach, faces)."""
    if f.close is None:
        return None
    Te = f.pose(f.close)
    d = Te[:3, 3] - f.cube_start[:3, 3]
    horizontal, height = to_mm(math.hypot(d[0], d[1])), to_mm(d[2])
    down = math.degrees(math.acos(max(-1.0, min(1.0, -float(Te[2, 2])))))
    faces = closing_axis_off_faces(f)
    return report("grasp_pose", f"at line {f.close} {{e}} is {horizontal:.1f} mm from the cube's centre "
                  f"horizontally, {height:+.1f} mm above it ({to_mm(Te[2, 3]):.1f} mm above the floor); approach "
                  f"axis {down:.1f}° from straight down, closing axis {faces:.1f}° off a pair of faces",
                  figure=horizontal, unit="mm",
                  figures={"grasp_horizontal_mm": horizontal, "grasp_height_mm": height,
                           "grasp_e_height_mm": to_mm(Te[2, 3]), "approach_from_down_deg": down,
                           "grasp_axis_deg": faces})


def put_down_position(f: Facts) -> CriterionResult | None:
    return released_position(f, "put_down_position", _S["put_down_position"], True)


def put_down_yaw(f: Facts) -> CriterionResult | None:
    return released_yaw(f, "put_down_yaw", _S["put_down_yaw"], True)


def put_down_pose(f: Facts) -> CriterionResult | None:
    """Reported: where the cube would be put (carried from the task's start), and what the CSV alone implies."""
    if f.open is None:
        return None
    put = f.carried[-1]
    x, y, th = _xytheta(put)
    implied = cube_poses_from_csv(f.C)
    figures: dict[str, object] = {"put_pose": [x, y, th]}
    text = ""
    if implied is not None:
        figures["implied_taken_pose"], figures["implied_put_pose"] = implied
        text = ("; from the CSV alone (cube under {e}): taken at (" + ", ".join(f"{v:.3f}" for v in implied[0])
                + "), put at (" + ", ".join(f"{v:.3f}" for v in implied[1]) + ")")
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(put[2, 2])))))
    return report("put_down_pose", f"the cube would be put at ({x:.3f} m, {y:.3f} m, {th:.3f} rad), its centre "
                  f"{to_mm(put[2, 3] - CUBE_SIZE / 2):+.1f} mm from resting height, tilted {tilt:.1f}°" + text,
                  figures=figures)


def _xytheta(T: NDArray[np.float64]) -> list[float]:
    return [float(T[0, 3]), float(T[1, 3]), float(math.atan2(T[1, 0], T[0, 0]))]


def cube_poses_from_csv(configs: NDArray[np.float64]) -> tuple[list[float], list[float]] | None:
    """The cube poses a CSV implies, knowing nothing of the task: ``(x, y, θ)`` where it is taken and put.

    ``gripper.infer_cube_poses``, the reading ``grade`` makes too: the cube is taken under {e} at
    the first close (θ the yaw of the closing axis y_e, modulo 90°, in (-π/4, π/4]) and rides rigidly
    to the next open.  None when the gripper does not close and then open.

    Example Input: ``cube_poses_from_csv(read_csv("results/best/youbot.csv"))``
    Output: ``([1.000, 0.000, 0.000], [0.000, -1.000, 0.000])`` (to about 1 mm; -π/2 ≡ 0 mod 90°)
    """
    found = infer_cube_poses(configs)
    if found is None or found.put is None:
        return None
    return list(found.taken), list(found.put)
