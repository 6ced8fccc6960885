"""Where a point let go in flight comes down: the ballistics a throw is planned and judged by.

One place for gravity and the landing formula: the throw planner (``throw.swing``) aims with it and
``check``'s throw criterion predicts the landing with it, each from its own inputs.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .youbot import CUBE_SIZE

__all__ = ["GRAVITY", "ballistic_landing"]

GRAVITY = 9.81  # [m/s²] the replay's gravity, pointing down (-z)


def ballistic_landing(p: npt.ArrayLike, v: npt.ArrayLike, height: float = CUBE_SIZE / 2) -> NDArray[np.float64]:
    """Where a point at ``p`` moving at ``v`` (world, z up) comes down to ``height`` under gravity.

    ``z(t) = p_z + v_z t - g t²/2`` reaches ``height`` at the later root; returns (x, y) there.

    Example Input: ``ballistic_landing([0, 0, 0.515], [1, 0, 0])``
    Output: ``[0.3161, 0]`` (a 0.49 m fall takes 0.316 s)
    """
    p = np.asarray(p, dtype=float)
    v = np.asarray(v, dtype=float)
    drop = p[2] - height
    t = (v[2] + math.sqrt(max(0.0, v[2] * v[2] + 2.0 * GRAVITY * drop))) / GRAVITY
    return p[:2] + v[:2] * t
