"""Grade a folder of many submissions (a class): one line each, a summary table, one HTML index.

``grade_class(folder)`` grades every .zip and every sub-folder of ``folder`` that is a submission (or
a results folder); the others are listed as not graded, with the reason.  Every submission's items
but physics are judged one after another (they take a fraction of a second each); then all their
replays run together (``resolve_physics``: J local processes, or a Dask cluster), which is where the
time goes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from html import escape
from pathlib import Path
from typing import Any

import numpy.typing as npt

from ..errors import safe_text
from .grading import GradeError, Report, _read, resolve_physics
from .items import FAIL, PASS, WARN

__all__ = ["ClassReport", "grade_class", "is_class_folder", "class_text", "class_json", "class_html_index"]

MAX_SUBMISSIONS = 2_000


@dataclass
class ClassReport:
    """The reports of a folder of submissions."""

    path: str
    reports: list[Report] = field(default_factory=list)
    refused: list[tuple[str, str]] = field(default_factory=list)  #: (entry, why it was not graded)
    elapsed_s: float = 0.0

    @property
    def exit_code(self) -> int:
        return 1 if any(r.verdict == FAIL for r in self.reports) or self.refused else 0

    def table(self) -> dict[str, dict[str, int]]:
        """item name (``folder kind: item``) -> verdict counts over the class."""
        out: dict[str, dict[str, int]] = {}
        for r in self.reports:
            rows = [("submission", i) for i in r.items] + [(f.kind or "other", i) for f in r.folders for i in f.items]
            for where, i in rows:
                cell = out.setdefault(f"{where}: {i.name}", {"PASS": 0, "WARN": 0, "FAIL": 0, "SKIP": 0})
                cell[i.verdict] += 1
        return out


def _candidates(folder: Path) -> list[Path]:
    from .layout import _entries, _is_dir, _is_file

    out = []
    for e in _entries(folder):
        if _is_dir(e) or (_is_file(e) and e.name.lower().endswith(".zip")):
            out.append(Path(e.path))
    return out[:MAX_SUBMISSIONS]


def is_class_folder(folder: Path) -> bool:
    """Whether ``folder`` holds several submissions rather than being one: two or more zips or
    sub-folders, none named like a part of one submission (code, results, best ...), the folder not
    named for a role itself (``overshoot/`` holding ``kp=2.5/``, ``kp=2.6/`` is one results folder in
    variants), and at least one a zip or a folder with a results folder or a role folder inside."""
    from .layout import _entries, _is_dir, _is_results_name, _wrapped, role_of

    entries = _candidates(folder)
    if len(entries) < 2 or role_of(folder.name)[0] is not None:
        return False
    if any(_is_results_name(p.name) or p.name.lower() in ("code", "src") or role_of(p.name)[0] for p in entries):
        return False
    for p in entries:
        if p.suffix.lower() == ".zip":
            return True
        root = _wrapped(p, [])
        if any(_is_dir(e) and (_is_results_name(e.name) or role_of(e.name)[0]) for e in _entries(root)):
            return True
    return False


def grade_class(folder: str | Path, *, physics: bool = True, tse_initial: npt.ArrayLike | None = None,
                margins: bool = True, engine: str = "mujoco", jobs: int = 1, client: Any = None) -> ClassReport:
    """Grade every submission in ``folder`` (see the module docstring).

    Example Input: ``grade_class("submissions", jobs=2)``
    Output: ``ClassReport(reports=[...], refused=[("notes.txt", ...)])``
    """
    start = time.perf_counter()
    cr = ClassReport(str(folder))
    for p in _candidates(Path(folder)):
        try:
            cr.reports.append(_read(p, physics=physics, tse_initial=tse_initial, margins=margins, engine=engine))
        except GradeError as exc:
            cr.refused.append((p.name, str(exc)))
    resolve_physics(cr.reports, jobs=jobs, client=client)
    cr.elapsed_s = time.perf_counter() - start
    return cr


def _counts(r: Report) -> str:
    c = r.counts()
    return f"{c['PASS']} PASS, {c['WARN']} WARN, {c['FAIL']} FAIL" + (f", {c['SKIP']} SKIP" if c["SKIP"] else "")


def class_text(cr: ClassReport) -> str:
    """One line per submission, then the summary table (item × verdict counts) and the overall line."""
    lines = [f"grade: {safe_text(cr.path)} (a folder of {len(cr.reports) + len(cr.refused)} submissions)"]
    for r in cr.reports:
        failed = [f"{f.path}: {i.name}" for f in r.folders for i in f.items if i.verdict == FAIL]
        failed = [f"{i.name}" for i in r.items if i.verdict == FAIL] + failed
        lines.append(f"  {r.verdict:4}  {safe_text(Path(r.path).name)}: {_counts(r)}"
                     + (f" — FAIL: {safe_text(', '.join(failed[:6]))}" if failed else ""))
    for name, why in cr.refused:
        lines.append(f"  ----  {safe_text(name)}: not graded ({safe_text(why)})")
    table = cr.table()
    if table:
        width = max(len(k) for k in table)
        lines.append(f"{'item':{width}}  PASS  WARN  FAIL  SKIP")
        for k, c in table.items():
            lines.append(f"{k:{width}}  {c['PASS']:4}  {c['WARN']:4}  {c['FAIL']:4}  {c['SKIP']:4}")
    verdicts = [r.verdict for r in cr.reports]
    lines.append(f"grade: {len(cr.reports)} graded — {verdicts.count(PASS)} PASS, {verdicts.count(WARN)} WARN, "
                 f"{verdicts.count(FAIL)} FAIL; {len(cr.refused)} not graded ({cr.elapsed_s:.2f} s)")
    return "\n".join(lines)


def class_json(cr: ClassReport) -> dict[str, Any]:
    return {"path": cr.path, "kind": "class", "exit_status": cr.exit_code, "elapsed_s": round(cr.elapsed_s, 3),
            "submissions": [r.to_dict() for r in cr.reports],
            "not_graded": [{"path": n, "reason": w} for n, w in cr.refused], "table": cr.table()}


def class_html_index(cr: ClassReport, links: list[str]) -> str:
    """The index page: one row per submission (linked to its own report page), then the summary table."""

    def e(v: object) -> str:
        return escape(safe_text(v))

    rows = "".join(f'<tr><td class="{r.verdict}">{r.verdict}</td><td><a href="{escape(href)}">{e(Path(r.path).name)}'
                   f"</a></td><td>{e(_counts(r))}</td></tr>" for r, href in zip(cr.reports, links, strict=True))
    rows += "".join(f"<tr><td>—</td><td>{e(n)}</td><td>not graded: {e(w)}</td></tr>" for n, w in cr.refused)
    table = "".join(f"<tr><td>{e(k)}</td>" + "".join(f"<td>{c[v]}</td>" for v in ("PASS", "WARN", "FAIL", "SKIP"))
                    + "</tr>" for k, c in cr.table().items())
    style = ("body{font-family:sans-serif;margin:2em}table{border-collapse:collapse;margin:1em 0}"
             "td,th{border:1px solid #ccc;padding:3px 8px}.PASS{background:#d9f2d9}.WARN{background:#fff1c2}"
             ".FAIL{background:#f6d0d0}")
    return (f"<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>Capstone grades</title><style>{style}"
            f"</style></head><body><h1>Capstone grades: {e(cr.path)}</h1><table><tr><th>verdict</th>"
            f"<th>submission</th><th>items</th></tr>{rows}</table><h2>Items over the class</h2><table><tr>"
            f"<th>item</th><th>PASS</th><th>WARN</th><th>FAIL</th><th>SKIP</th></tr>{table}</table></body></html>")

