"""Where a thrown cube first touched the floor, and the throw's verdict (engine-neutral).

The replay core records the cube at every physics step from the gripper's opening until it lands
(a CSV line is 10 ms, in which a thrown cube flies 1.5-2.5 cm: too coarse for the landing).  From
that record:

* **separation** — the first step after the open at which the two pads no longer both touch the cube;
* **landing** — the first later step at which the cube's lowest corner is at or below the floor.  The
  landing point is the cube's centre interpolated between that step and the one before, at the
  instant the lowest corner crosses the floor (linear in the corner's height: the step is 1-2 ms);
* **flight distance** — horizontal distance from the centre at separation to the landing point.

Verdict of a throw (``throw_verdict``): the cube left the fingers in the air (its lowest corner at
least ``AIRBORNE_HEIGHT`` above the floor at separation), flew at least ``MIN_FLIGHT`` and landed
within ``LANDING_TOLERANCE`` of the target.  A drop (fingers opened with {e} at rest) falls
straight down: it fails the flight distance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ..youbot import CUBE_SIZE

__all__ = [
    "AIRBORNE_HEIGHT",
    "LANDING_TOLERANCE",
    "MIN_FLIGHT",
    "FlightRecorder",
    "lowest_corner",
    "throw_verdict",
]

LANDING_TOLERANCE = 0.05  # [m] success: first touch-down within 5 cm of the target (horizontally)
MIN_FLIGHT = 0.5  # [m] ... after at least 0.5 m of flight (a throw, not a drop beside the robot)
AIRBORNE_HEIGHT = 0.01  # [m] "left the fingers in the air": lowest corner ≥ 1 cm above the floor


def lowest_corner(pos: npt.ArrayLike, rot: npt.ArrayLike) -> float:
    """Height [m] of a cube's lowest corner: centre height minus the half edges projected on z.

    Examples
    --------
    A 5 cm cube resting upright on the floor:

    >>> lowest_corner([0, 0, 0.025], np.eye(3))
    0.0
    """
    R = np.asarray(rot, dtype=float)
    return float(np.asarray(pos, dtype=float)[2] - (CUBE_SIZE / 2.0) * np.abs(R[2]).sum())


@dataclass
class FlightRecorder:
    """Collects the cube's state at each physics step from the gripper's opening until it lands.

    ``add`` returns True once the landing has been found (the caller may stop recording).
    """

    start_time: float  #: CSV time of the open [s]
    separation_time: float | None = None
    separation_point: NDArray[np.float64] | None = None  #: (3,) centre at separation [m]
    separation_velocity: NDArray[np.float64] | None = None  #: (3,) [m/s], from the steps around it
    separation_clearance: float | None = None  #: lowest corner above the floor at separation [m]
    landing_time: float | None = None
    landing_point: NDArray[np.float64] | None = None  #: (3,) centre at first touch-down [m]
    _prev: tuple[float, NDArray[np.float64], float] | None = field(default=None, repr=False)

    def add(self, t: float, pos: npt.ArrayLike, rot: npt.ArrayLike, held: bool) -> bool:
        """Record the state at CSV time ``t``: cube centre ``pos``, rotation ``rot``, pads both on it."""
        if self.landing_point is not None:
            return True
        p = np.array(pos, dtype=float)
        h = lowest_corner(p, rot)
        if self.separation_time is None:
            if not held:
                self.separation_time = t
                self.separation_point = p
                self.separation_clearance = h
                if self._prev is not None:
                    self.separation_velocity = (p - self._prev[1]) / (t - self._prev[0])
        else:
            if self.separation_velocity is None and self._prev is not None:
                self.separation_velocity = (p - self._prev[1]) / (t - self._prev[0])
            if h <= 0.0:
                self.landing_time = t
                self.landing_point = p
                if self._prev is not None and self._prev[2] > 0.0:
                    t0, p0, h0 = self._prev
                    a = h0 / (h0 - h)  # the corner crosses the floor this far into the step
                    self.landing_time = t0 + a * (t - t0)
                    self.landing_point = p0 + a * (p - p0)
                return True
        self._prev = (t, p, h)
        return False


def throw_verdict(
    recorder: FlightRecorder | None, target: npt.ArrayLike, rest: npt.ArrayLike
) -> tuple[bool, dict[str, object], list[str]]:
    """(success, figures, reasons) of a throw at ``target`` (x, y) from a flight record.

    ``figures`` holds ``landing_point`` [x, y], ``landing_error_m``, ``flight_distance_m`` and
    ``rest_point`` [x, y] (None where the event never happened).
    """
    tx, ty = (float(v) for v in target)
    rest_xy = [float(rest[0]), float(rest[1])]
    fig: dict[str, object] = {
        "throw_target": [tx, ty],
        "landing_point": None,
        "landing_error_m": None,
        "flight_distance_m": None,
        "rest_point": rest_xy,
        "rest_error_m": float(math.hypot(rest_xy[0] - tx, rest_xy[1] - ty)),
        "separation_time_s": None,
        "separation_height_m": None,
        "separation_speed_m_s": None,
    }
    reasons: list[str] = []
    if recorder is None or recorder.separation_point is None:
        reasons.append("the cube never left the fingers after the gripper opened")
        return False, fig, reasons
    sep = recorder.separation_point
    fig["separation_time_s"] = recorder.separation_time
    fig["separation_height_m"] = recorder.separation_clearance
    if recorder.separation_velocity is not None:
        fig["separation_speed_m_s"] = float(np.linalg.norm(recorder.separation_velocity))
    airborne = recorder.separation_clearance is not None and recorder.separation_clearance >= AIRBORNE_HEIGHT
    if not airborne:
        reasons.append(
            f"the cube left the fingers {1000 * (recorder.separation_clearance or 0.0):.0f} mm above the floor "
            f"(a throw leaves them at least {1000 * AIRBORNE_HEIGHT:.0f} mm up)"
        )
    if recorder.landing_point is None:
        reasons.append("the cube never touched the floor after leaving the fingers")
        return False, fig, reasons
    land = recorder.landing_point
    fig["landing_point"] = [float(land[0]), float(land[1])]
    err = float(math.hypot(land[0] - tx, land[1] - ty))
    flight = float(math.hypot(land[0] - sep[0], land[1] - sep[1]))
    fig["landing_error_m"] = err
    fig["flight_distance_m"] = flight
    if flight < MIN_FLIGHT:
        reasons.append(f"it flew {flight:.2f} m (a throw flies at least {MIN_FLIGHT:.1f} m)")
    if err > LANDING_TOLERANCE:
        reasons.append(
            f"it landed {1000 * err:.0f} mm from the target (limit {1000 * LANDING_TOLERANCE:.0f} mm)"
        )
    return not reasons, fig, reasons
