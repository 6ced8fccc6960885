"""The grasp frames the trajectory generator is given: ``T_ce`` at the grasp and the standoff, and
which of the cube's four symmetric grasps to use.

* ``grasp_transforms``: {e} relative to the cube from the task's pitch, grasp height and standoff;
* ``choose_symmetric``: of the cube's four symmetric frames (rotations by multiples of 90° about its
  vertical axis), the one whose grasp needs the least rotation from where the gripper comes from
  (``Tse_initial`` for the pick, the pick grasp for the place).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .lie import rot_z, rotation_angle

__all__ = ["grasp_transforms", "choose_symmetric"]


def grasp_transforms(
    pitch: float, standoff_height: float, grasp_height: float = 0.0
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(Tce_grasp, Tce_standoff)``: {e} pitched by ``pitch`` about the cube's y axis.

    ``pitch = π`` points the gripper straight down, ``3π/4`` 45° forward of straight down.  {e} is
    ``grasp_height`` above the cube's centre when grasping and ``standoff_height`` higher still at the
    standoff.  The fingers close along y_e = y_c: on a pair of faces.
    """
    c, s = math.cos(pitch), math.sin(pitch)
    R = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    grasp = np.eye(4)
    grasp[:3, :3] = R
    grasp[2, 3] = grasp_height
    standoff = grasp.copy()
    standoff[2, 3] = grasp_height + standoff_height
    return grasp, standoff


def choose_symmetric(
    T_from: npt.ArrayLike, Tsc: npt.ArrayLike, Tce: npt.ArrayLike
) -> tuple[NDArray[np.float64], int]:
    """The cube frame ``Tsc·Rz(jπ/2)`` (j = 0..3) whose grasp ``·Tce`` is the least rotation from T_from.

    Returns the rotated cube frame and j.  Ties go to the smallest j.
    """
    T_from = np.asarray(T_from, dtype=float)
    Tsc = np.asarray(Tsc, dtype=float)
    Tce = np.asarray(Tce, dtype=float)
    best, best_j, best_angle = Tsc, 0, math.inf
    for j in range(4):
        Rz = np.eye(4)
        Rz[:3, :3] = rot_z(j * math.pi / 2)
        cand = Tsc @ Rz
        angle = rotation_angle(T_from[:3, :3].T @ (cand @ Tce)[:3, :3])
        if angle < best_angle - 1e-9:
            best, best_j, best_angle = cand, j, angle
    return best, best_j
