"""The grade as text (stdout), one JSON line, and a self-contained HTML page.

The HTML page has no script and loads nothing from outside: inline CSS, an inline SVG plot of each
folder's X_err drawn from the data, the items as a table, and the submission's own plot and video
linked (``file://`` for a folder; for a zip, embedded as ``data:`` URIs up to ``EMBED_LIMIT``, since
the unpacked files are gone once grading ends).  Every string from the submission is escaped.
"""

from __future__ import annotations

import json
from html import escape
from pathlib import Path

from .. import files
from ..errors import safe_text
from .grading import FolderReport, Media, Report, overall_line
from .items import THRESHOLDS
from .svgplot import xerr_svg

__all__ = ["text_report", "json_line", "html_report", "write_html"]


def _e(text: object) -> str:
    """Submission text for HTML: one printable line (``safe_text``), then HTML-escaped."""
    return escape(safe_text(text))


def text_report(report: Report) -> str:
    """The human report: one line per item, grouped by folder, then the overall line.

    Every string from the submission goes through ``safe_text``: a file named with a newline or an
    escape sequence cannot forge a line of the report.
    """
    lines = [f"grade: {safe_text(report.path)} ({report.kind}, {report.source}"
             + ("" if report.physics else ", --no-physics") + ")"]
    if report.items:
        lines.append("submission")
        lines.extend(f"  {i.verdict:4}  {i.name:13} {safe_text(i.reason)}" for i in report.items)
    for f in report.folders:
        lines.append(safe_text(f.path) + ("" if f.kind else " (not one of best/overshoot/newTask: generic rules)"))
        lines.extend(f"  {i.verdict:4}  {i.name:13} {safe_text(i.reason)}" for i in f.items)
    lines.append(overall_line(report))
    return "\n".join(lines)


def _clean(v: object) -> object:
    """Strings made printable (lone surrogates of undecodable file names cannot be encoded)."""
    if isinstance(v, str):
        return safe_text(v)
    if isinstance(v, dict):
        return {_clean(k): _clean(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_clean(x) for x in v]
    return v


def json_line(report: Report) -> str:
    """The report as one line of strict JSON."""
    d = report.to_dict()
    d["thresholds"] = THRESHOLDS
    return json.dumps(_clean(d), allow_nan=False, ensure_ascii=False)


_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 2em auto; max-width: 64em;
       padding: 0 1em; color: #222; line-height: 1.4; }
h1 { font-size: 1.5em; margin-bottom: 0.2em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ccc; }
.sub { color: #555; margin-top: 0; }
table.items { border-collapse: collapse; width: 100%; margin: 0.6em 0; }
table.items th, table.items td { border: 1px solid #ddd; padding: 0.35em 0.6em; vertical-align: top; text-align: left; }
table.items th { background: #f4f4f4; }
td.v { font-weight: bold; width: 4.5em; text-align: center; }
.PASS { background: #e3f4e3; color: #1b5e20; } .WARN { background: #fff4d6; color: #8a5300; }
.FAIL { background: #fde2e2; color: #b71c1c; } .SKIP { background: #eeeeee; color: #555; }
.badge { display: inline-block; padding: 0.1em 0.6em; border-radius: 0.3em; font-weight: bold; }
figure { margin: 0.8em 0; } figcaption { color: #555; font-size: 0.9em; }
.media img { max-width: 360px; max-height: 260px; border: 1px solid #ddd; }
.media video { max-width: 480px; }
.media div { margin: 0.4em 0; }
code { background: #f4f4f4; padding: 0 0.2em; }
"""


def _items_table(items: list) -> str:
    rows = "".join(f'<tr><td class="v {i.verdict}">{i.verdict}</td><td>{_e(i.name)}</td>'
                   f"<td>{_e(i.reason)}</td></tr>" for i in items)
    return f'<table class="items"><thead><tr><th>verdict</th><th>item</th><th>figures and reason</th></tr>' \
           f"</thead><tbody>{rows}</tbody></table>"


def _media_html(role: str, m: Media) -> str:
    name = _e(m.name)
    size = f"{m.size / 2**20:.1f} MB" if m.size >= 2**20 else f"{m.size / 1024:.0f} kB"
    if m.href is None:
        return f"<div>{role}: <code>{name}</code> ({size}; too large to embed from the zip)</div>"
    href = escape(m.href, quote=True)  # a file:// URI (percent-encoded) or base64: ASCII already
    link = f'<a href="{href}" download="{escape(safe_text(Path(m.name).name), quote=True)}">{name}</a>' \
        if m.href.startswith("data:") else f'<a href="{href}">{name}</a>'
    out = f"<div>{role}: {link} ({size})</div>"
    if role.startswith("plot") and m.mime.startswith("image/"):
        out += f'<div><img src="{href}" alt="the submission\'s own X_err plot"></div>'
    return out


def _folder_html(f: FolderReport) -> str:
    parts = [f'<h2 id="{escape(safe_text(f.name), quote=True)}">{_e(f.path)} '
             f'<span class="badge {f.verdict}">{f.verdict}</span></h2>', _items_table(f.items)]
    if f.xerr is not None and len(f.xerr.t) > 1:
        events = []
        if f.facts is not None:
            if f.facts.grasp_time is not None:
                events.append((f.facts.grasp_time, "close"))
            if f.facts.release_time is not None:
                events.append((f.facts.release_time, "open"))
        svg = xerr_svg(f.xerr.t, f.xerr.E, events=events, title=f"X_err of {safe_text(f.path)}")
        parts.append(f"<figure>{svg}<figcaption>X_err of <code>{_e(f.path)}</code> drawn from its data file "
                     f"({escape(f.xerr.time_source)}); dashed: the gripper closes and opens (from the CSV); "
                     f"green band: |component| ≤ {THRESHOLDS['converged_norm']}.</figcaption></figure>")
    else:
        parts.append("<p>No X_err data to plot.</p>")
    if f.media:
        parts.append('<div class="media"><p>The submission\'s own files:</p>'
                     + "".join(_media_html(role, m) for role, m in f.media.items()) + "</div>")
    return "\n".join(parts)


def html_report(report: Report) -> str:
    """The self-contained report page (see the module docstring)."""
    c = report.counts()
    summary = ", ".join(f"{n} {v}" for v, n in c.items() if n)
    body = [f"<h1>Capstone grade: <span class=\"badge {report.verdict}\">{report.verdict}</span></h1>",
            f'<p class="sub"><code>{_e(report.path)}</code> — {report.kind} ({report.source}); '
            f"{escape(summary)}; {'physics replayed' if report.physics else 'physics not replayed'}; "
            f"graded in {report.elapsed_s:.2f} s. Nothing from the submission was run.</p>"]
    failing = [("submission", i) for i in report.items if i.verdict == "FAIL"] + [
        (f.path, i) for f in report.folders for i in f.items if i.verdict == "FAIL"]
    if failing:
        body.append("<p>Failing: " + ", ".join(f"<b>{_e(where)}</b> {_e(i.name)}" for where, i in failing)
                    + ".</p>")
    if report.items:
        body.append("<h2>Submission</h2>" + _items_table(report.items))
    body.extend(_folder_html(f) for f in report.folders)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>Grade: {_e(report.path)}</title><link rel=\"icon\" href=\"data:,\">"
            f"<style>{_CSS}</style></head>\n<body>\n" + "\n".join(body) + "\n</body></html>\n")


def write_html(path: str | Path, text: str, inputs: dict[str, str | Path | None] | None = None) -> None:
    """Write ``text`` to ``path`` atomically (``files.write_bytes``: a temporary in the same folder,
    then a rename; never over a device or one of ``inputs``); ``files.OutputError`` naming --html."""
    files.write_bytes(path, text.encode("utf-8"), "--html", inputs=inputs, create=False)
