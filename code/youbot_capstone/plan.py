"""The planner's output, ``Plan``: the segments of the reference (data) and the choices made.

Code downstream asks the plan where things happen (``line_ranges("transit")``, ``event_lines("close")``,
``base_still_steps(k)``) instead of counting segments.  ``planning.plan_task`` builds it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .lie import relative_twists
from .trajectory_generator import Segment, trajectory_rows
from .youbot import DT

if TYPE_CHECKING:
    from .obstacles.transits import ObstaclePlan
    from .throw.swing import ThrowPlan

__all__ = ["Plan"]


@dataclass(frozen=True, kw_only=True, eq=False)
class Plan:
    """The planner's output: the segments (data, see ``Segment``) plus the choices made.

    Code downstream asks the plan where things happen (``line_ranges("transit")``,
    ``event_lines("close")``, ``base_still_steps(k)``) instead of counting segments.
    """

    segments: tuple[Segment, ...]
    Tsc_pick: NDArray[np.float64]  #: cube frame used at the pick (a symmetric copy of the initial)
    Tsc_place: NDArray[np.float64]  #: cube frame used at the place
    Tce_grasp: NDArray[np.float64]
    Tce_standoff: NDArray[np.float64]
    pick_symmetry: int  #: j of Rz(jπ/2) chosen at the pick
    place_symmetry: int
    initial_error: NDArray[np.float64]  #: X_err at t = 0, (ω, v)
    settle: float  #: minimum segment-1 duration for convergence [s] (the task's, or settle_time's)
    posture: NDArray[np.float64]  #: nominal arm posture (J1..J5) of the null-space term
    motion_time: float = 0.0  #: segment 1's duration from the reference speeds alone [s]
    settle_capped: bool = False  #: the feedback needs more than ``settling.MAX_SETTLE``
    #: when segments 1 and 5 were planned around obstacles
    transits: ObstaclePlan | None = None
    throw: ThrowPlan | None = None  #: a throw task's ``throw.ThrowPlan`` (segments 5-8 are then the throw phase's)

    def line_ranges(self, kind: str | None = None) -> list[tuple[int, int]]:
        """CSV line ranges ``(first, last)`` of the segments of ``kind`` (all segments if None), in order.

        A segment runs from the line where it starts (the previous one's last) to its own last line.
        """
        out, start = [], 0
        for seg in self.segments:
            if kind is None or seg.kind == kind:
                out.append((start, start + seg.steps))
            start += seg.steps
        return out

    def event_lines(self, event: str) -> list[int]:
        """The CSV lines at which the gripper event ``"close"`` or ``"open"`` happens, in order."""
        lines, start = [], 0
        for seg in self.segments:
            if seg.event == event:
                lines.append(start + 1)  # the segment's first own line carries the new gripper state
            start += seg.steps
        return lines

    @property
    def lines(self) -> int:
        """CSV lines of the reference (one more than its 0.01 s steps)."""
        return 1 + sum(seg.steps for seg in self.segments)

    def reference(self, k: int = 1) -> NDArray[np.float64]:
        """The (N, 13) reference rows at 100·k Hz (``trajectory_rows``)."""
        return trajectory_rows(self.segments, k)

    def feedforward(self, T: NDArray[np.float64], k: int = 1, midpoint: bool = False) -> NDArray[np.float64]:
        """The feedforward twist of every control step along the reference poses ``T`` (N, 4, 4):
        ``log(X_d⁻¹ X_d,next)/Δt``, except in segments that know their own (``twists``: a
        configuration-space segment's planned motion ``J_e(q) q̇``, as for a throw, with J_e where the
        loop evaluates it: ``midpoint`` as ``ControlConstants.midpoint``)."""
        V = relative_twists(T, DT / k)
        start, before = 0, None  # the planned speeds of the step before (a midpoint needs them)
        for seg in self.segments:
            twists = getattr(seg, "twists", None)
            if twists is not None:
                V[start : start + seg.steps * k] = twists(k, midpoint, before)
            before = seg.last_speeds() if twists is not None else None
            start += seg.steps * k
        return V

    def base_still_steps(self, k: int = 1) -> list[bool]:
        """For each control step (0.01/k s), whether the wheels are frozen during it."""
        out: list[bool] = []
        for seg in self.segments:
            out += [seg.base_still] * (seg.steps * k)
        return out

    def configuration_targets(self, k: int = 1) -> list[list[float] | None] | None:
        """For each control step, the planned configuration (φ, x, y, J1..J5) the null-space motion
        pulls toward (None: the nominal posture), or None when no segment has targets."""
        if all(seg.targets is None for seg in self.segments):
            return None
        out: list[list[float] | None] = []
        for seg in self.segments:
            if seg.targets is None:
                out += [None] * (seg.steps * k)
            else:
                targets = np.asarray(seg.targets, dtype=float).reshape(seg.steps, -1)
                out += np.repeat(targets, k, axis=0).tolist()
        return out
