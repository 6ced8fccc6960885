"""The pieces every rule set is made of: limits, one criterion's result, the verdict, the CSV's facts.

A *criterion* is a function ``(Facts) -> CriterionResult | None``: it reads what it needs from ``Facts`` (the
CSV, the task, {e} on every line, the gripper events), compares one figure with one ``Limit`` and
returns a ``CriterionResult`` whose message is written from that limit.  ``None`` means the criterion does not
apply (it needs a close or an open the CSV does not have; the ``gripper_events`` criterion says so).
A rule set is a list of criteria; the ``Verdict`` is the list of their results.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..gripper import GripperEvent, carried_cube, cube_in_gripper, gripper_events
from ..lie import wrap_quarter_turn
from ..task import Task
from ..youbot import DT, GRIPPER_LINES, cube_pose, end_effector_poses

__all__ = [
    "PASS", "FAIL", "REPORTED", "Limit", "CriterionResult", "Verdict", "Facts", "GripperEvent", "Criterion",
    "judge", "report", "amount", "wrap_quarter_turn",
]

PASS, FAIL, REPORTED = "pass", "fail", "reported"

#: How each unit is shown: SI value × scale, and how the number is joined to the unit.
_SCALE = {"mm": 1000.0, "°": math.degrees(1.0), "rad/s": 1.0, "rad": 1.0, "": 1.0, "lines": 1.0}


def amount(value: float, unit: str, fmt: str = ".4g") -> str:
    """``10 mm``, ``10°``, ``1e-06`` (no unit), ``63 lines``: a shown value with its unit."""
    text = format(value, fmt)
    if not unit:
        return text
    return f"{text}{unit}" if unit == "°" else f"{text} {unit}"


@dataclass(frozen=True)
class Limit:
    """One threshold: its SI value (m, rad, rad/s), the unit it is shown in, and the rule in words.

    ``rule`` is a sentence with ``{limit}`` where the shown limit goes (``"within {limit} of ..."``).
    """

    value: float
    unit: str
    rule: str

    @property
    def shown(self) -> float:
        """The limit in its shown unit (mm, degrees, ...)."""
        return self.value * _SCALE[self.unit]

    def text(self) -> str:
        """The rule with its threshold filled in."""
        return self.rule.format(limit=amount(self.shown, self.unit))


@dataclass(frozen=True)
class CriterionResult:
    """What one criterion found.

    ``verdict`` is ``"pass"``, ``"fail"`` or ``"reported"`` (a figure this rule set shows but does not
    judge); ``figure`` and ``limit`` are in ``unit``; ``figures`` are the named figures the criterion
    adds to ``Verdict.figures`` (their keys and units are part of the public JSON).
    """

    name: str
    verdict: str
    message: str
    figure: float | None = None
    limit: float | None = None
    unit: str = ""
    figures: Mapping[str, Any] = field(default_factory=dict)

    @property
    def required(self) -> bool:
        """Whether this result counts towards the verdict (else it is only reported)."""
        return self.verdict != REPORTED

    @property
    def failed(self) -> bool:
        return self.verdict == FAIL

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "verdict": self.verdict, "required": self.required,
                "figure": _plain(self.figure), "limit": _plain(self.limit), "unit": self.unit,
                "message": self.message}


def judge(name: str, figure: float, limit: Limit | float, text: str, *, unit: str | None = None,
          fmt: str = ".1f", signed: bool = False, at_least: bool = False, strict: bool = False,
          required: bool = True, failing: bool | None = None,
          figures: Mapping[str, Any] | None = None) -> CriterionResult:
    """A result that compares ``figure`` (already in the shown unit) with ``limit``.

    ``text`` is the sentence with ``{figure}`` for the figure; the comparison with the limit is
    appended from the limit itself (``"(> 10 mm)"`` or ``"(≤ 10 mm)"``).  ``signed`` compares |figure|
    and shows the limit as ``±``; ``at_least`` makes the limit a lower bound (``strict``: the figure
    must exceed it).  ``failing`` overrides the comparison (when a slack is added to the shown limit).
    With ``required=False`` the same sentence is only reported.
    """
    if isinstance(limit, Limit):
        shown, unit = limit.shown, limit.unit if unit is None else unit
    else:
        shown, unit = float(limit), unit or ""
    value = abs(figure) if signed else figure
    # (written so that NaN fails)
    if at_least:
        good = value > shown if strict else value >= shown
        ops = ("≤", ">") if strict else ("<", "≥")
    else:
        good = value < shown if strict else value <= shown
        ops = ("≥", "<") if strict else (">", "≤")
    bad = (not good) if failing is None else failing
    op = ops[0] if bad else ops[1]
    lim = ("±" if signed else "") + amount(shown, unit)
    fig_text = format(figure, ("+" if signed else "") + fmt)
    msg = f"{text.format(figure=fig_text)} ({op} {lim})"
    verdict = (FAIL if bad else PASS) if required else REPORTED
    return CriterionResult(name, verdict, msg, float(figure), shown, unit, dict(figures or {}))


def report(name: str, message: str, *, figure: float | None = None, unit: str = "",
           figures: Mapping[str, Any] | None = None, verdict: str = REPORTED) -> CriterionResult:
    """A result without a threshold: only reported, or a plain ``PASS``/``FAIL`` (``verdict``)."""
    return CriterionResult(name, verdict, message, None if figure is None else float(figure), None, unit,
                  dict(figures or {}))


# --- the CSV's facts, computed once and shared by the criteria --------------------------------------


class Facts:
    """What the criteria share about one CSV and one task, each computed at most once."""

    def __init__(self, task: Task, configs: NDArray[np.float64]) -> None:
        self.task = task
        self.C = configs

    @cached_property
    def events(self) -> list[GripperEvent]:
        """Every change of the gripper column, in order."""
        return gripper_events(self.C)

    def first(self, kind: str, after: int = -1) -> GripperEvent | None:
        """The first ``"close"`` or ``"open"`` event after line ``after``."""
        return next((e for e in self.events if e.kind == kind and e.line > after), None)

    @cached_property
    def close(self) -> int | None:
        """Line of the close: the first change to 1."""
        e = self.first("close")
        return None if e is None else e.line

    @cached_property
    def open(self) -> int | None:
        """Line of the open after the close."""
        e = None if self.close is None else self.first("open", after=self.close)
        return None if e is None else e.line

    @cached_property
    def poses(self) -> NDArray[np.float64]:
        """T_se of every line, shape (N, 4, 4)."""
        return end_effector_poses(self.C)

    @cached_property
    def _span(self) -> tuple[int, NDArray[np.float64]]:
        """(first line, T_se of the lines from it) over the lines the grasp and release criteria
        read: from the close to the end of the hold after the open (about half the CSV)."""
        assert self.close is not None
        end = min(len(self.C), (self.open if self.open is not None else self.close) + GRIPPER_LINES)
        return self.close, end_effector_poses(self.C[self.close : end])

    def poses_of(self, first: int, end: int) -> NDArray[np.float64]:
        """T_se of lines ``first`` to ``end - 1`` (the same floats as ``poses[first:end]``: each
        line's pose is computed on its own), computing only the span the criteria need."""
        if "poses" in self.__dict__:
            return self.poses[first:end]
        lo, T = self._span
        if lo <= first and end - lo <= len(T):
            return T[first - lo : end - lo]
        return self.poses[first:end]

    def pose(self, line: int) -> NDArray[np.float64]:
        """T_se of one line (``poses[line]``)."""
        return self.poses_of(line, line + 1)[0]

    @cached_property
    def rates(self) -> NDArray[np.float64]:
        """|Δ| / Δt of the arm joints and wheels between lines, (N - 1, 9) [rad/s]."""
        return np.abs(np.diff(self.C[:, 3:12], axis=0)) / DT

    @cached_property
    def cube_start(self) -> NDArray[np.float64]:
        return cube_pose(self.task.cube_initial)

    @cached_property
    def cube_goal(self) -> NDArray[np.float64]:
        return cube_pose(self.task.cube_goal)

    @cached_property
    def T_ec(self) -> NDArray[np.float64]:
        """The cube in {e} from the close on: where it was, centred along y_e by the closing fingers."""
        assert self.close is not None
        return cube_in_gripper(self.pose(self.close), self.cube_start)

    @cached_property
    def carried(self) -> NDArray[np.float64]:
        """T_sc of the rigidly carried cube from the close to the open (inclusive)."""
        assert self.close is not None and self.open is not None
        return carried_cube(self.poses_of(self.close, self.open + 1), self.T_ec)

    def held_lines(self, line: int) -> int:
        """How many lines from ``line`` on keep the gripper value of ``line``."""
        g = self.C[line:, 12]
        changed = np.flatnonzero(g != g[0])
        return int(changed[0]) if len(changed) else len(g)


Criterion = Callable[[Facts], "CriterionResult | None"]


# --- the verdict ---------------------------------------------------------------------------------


def _plain(v: Any) -> Any:
    """JSON-safe values: non-finite floats become None, numpy scalars and arrays plain Python."""
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.ndarray):
        return [_plain(x) for x in v.tolist()]
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


@dataclass
class Verdict:
    """Outcome of ``check_csv``: the result of every criterion of one rule set.

    ``ok`` is true when no required criterion failed; ``problems`` are the failures' messages;
    ``figures`` every named figure (the CSV's facts and each criterion's).
    """

    results: list[CriterionResult] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)
    rules: str = "project"
    summary_of: Callable[[Verdict], str] | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not any(r.failed for r in self.results)

    @property
    def problems(self) -> list[str]:
        return [r.message for r in self.results if r.failed]

    def result(self, name: str) -> CriterionResult | None:
        """The result of the criterion ``name`` (None if it did not apply)."""
        return next((r for r in self.results if r.name == name), None)

    def summary(self) -> str:
        """A few human lines: the verdict, then the key figures (each rule set has its layout)."""
        if self.summary_of is not None:
            return self.summary_of(self)
        return generic_summary(self)

    def to_dict(self) -> dict[str, Any]:
        """The verdict as plain JSON-safe values (non-finite figures become None)."""
        return {"ok": self.ok, "rules": self.rules, "problems": list(self.problems),
                "criteria": [r.to_dict() for r in self.results], "notes": list(self.notes),
                **{k: _plain(v) for k, v in self.figures.items()}}


_MARK = {PASS: "pass", FAIL: "FAIL", REPORTED: "info"}


def generic_summary(v: Verdict, title: str = "check") -> str:
    """One line per criterion: ``pass``/``FAIL``/``info``, its name and its message."""
    lines = [f"{title}: {'RIGHT' if v.ok else 'WRONG'} ({v.figures.get('lines', 0)} lines)"]
    lines += [f"  {_MARK[r.verdict]:4s}  {r.name}: {r.message}" for r in v.results]
    lines += [f"  note: {n}" for n in v.notes]
    return "\n".join(lines)
