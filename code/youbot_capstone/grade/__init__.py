"""Grading: judge a capstone submission (folder or .zip) by the course page's own rules.

``grade(path)`` returns a ``Report`` (items PASS / WARN / FAIL with figures and reasons, per results
folder); ``report.text_report``, ``report.json_line`` and ``report.html_report`` render it.  The
package sits above ``check`` and ``physics`` and owns archive handling: a submission is untrusted
input, so nothing from it is run, and a zip is unpacked with limits (``archive.py``).

    from youbot_capstone.grade import grade
    report = grade("submission.zip", physics=False)
    report.verdict          # "PASS", "WARN" or "FAIL"

Modules: ``archive`` (safe unpacking), ``layout`` (layouts and which file plays which role, by
content), ``tables`` (numeric tables as students write them), ``infer`` (cube poses and events from
a CSV), ``xerr`` (time base and convergence figures), ``readme`` (README text and the poses it
names), ``items`` (the rules), ``physics_items`` (the physics item), ``replays`` (the physics replays of a
grade, run together), ``grading`` (the whole report), ``many`` (a folder of many submissions), ``report`` / ``svgplot``
(text, JSON, HTML), ``cli``.  The rules and thresholds: docs/grading.md.
"""

import importlib
from typing import Any

__all__ = ["grade", "Report", "FolderReport", "Item", "GradeError", "ArchiveError", "PASS", "WARN", "FAIL", "SKIP",
           "THRESHOLDS"]

#: Where each public name lives; loaded on first use, so ``youbot-capstone --help`` (which imports
#: grade.cli for its help text) does not load the grading code, numpy or the physics layer.
_HOME = {"grade": "grading", "Report": "grading", "FolderReport": "grading", "GradeError": "grading",
         "ArchiveError": "archive", "Item": "items", "PASS": "items", "WARN": "items", "FAIL": "items",
         "SKIP": "items", "THRESHOLDS": "items"}


def __getattr__(name: str) -> Any:
    if name in _HOME:
        return getattr(importlib.import_module(f".{_HOME[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
