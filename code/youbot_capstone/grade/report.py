"""The grade as text (stdout), one JSON line, and a self-contained HTML page.

The HTML page is one file that opens anywhere: no script, nothing loaded from outside the page,
no absolute path.  Inline CSS, an inline SVG plot of each folder's X_err drawn from the data (the
components, and |X_err| on a log scale with the convergence band), the items as a table, and the
submission's own plot (shown) and video (playable), embedded as ``data:`` URIs up to
``EMBED_LIMIT``; a larger file of a folder submission is linked relative to the page when the page's
path is known (``html_report(report, page)``), else named only.  The title names the submission
(its folder or zip name, also when given as ``.``).  Every string from the submission is escaped.
"""

from __future__ import annotations

import base64
import json
import os
from html import escape
from pathlib import Path
from urllib.parse import quote, unquote, urlparse

from .. import files
from ..errors import safe_text
from .grading import EMBED_LIMIT, FolderReport, Media, Report, overall_line
from .items import THRESHOLDS
from .svgplot import xerr_svg

__all__ = ["text_report", "json_line", "html_report", "write_html", "submission_name"]


def submission_name(path: str | os.PathLike) -> str:
    """What the report calls the submission: its folder's or zip's own name (``.`` is the folder it
    stands for; a trailing slash is dropped).

    Example Input: ``submission_name("/home/me/Smith_capstone.zip")``
    Output: ``"Smith_capstone.zip"``
    """
    p = Path(path)
    name = p.name
    if name in ("", ".", ".."):
        name = p.resolve().name or str(p.resolve())
    return name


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
.media img { max-width: 100%; width: 640px; border: 1px solid #ddd; }
.media video { max-width: 100%; width: 640px; }
.media div { margin: 0.4em 0; }
svg.xerr-plot { max-width: 100%; height: auto; }
code { background: #f4f4f4; padding: 0 0.2em; }
@media print {
  body { max-width: none; margin: 0; font-size: 10pt; }
  h2 { break-after: avoid; }
  figure, table.items tr, .media div { break-inside: avoid; }
  .badge, td.v, .PASS, .WARN, .FAIL, .SKIP, svg rect { -webkit-print-color-adjust: exact; print-color-adjust: exact; }
  .media video { display: none; }
  a[href^="data:"]::after { content: ""; }
}
"""


def _items_table(items: list) -> str:
    rows = "".join(f'<tr><td class="v {i.verdict}">{i.verdict}</td><td>{_e(i.name)}</td>'
                   f"<td>{_e(i.reason)}</td></tr>" for i in items)
    return f'<table class="items"><thead><tr><th>verdict</th><th>item</th><th>figures and reason</th></tr>' \
           f"</thead><tbody>{rows}</tbody></table>"


def _data_uri(m: Media) -> str | None:
    """``m`` as a ``data:`` URI: as given (a zip's small file), or read from its ``file://`` URI when
    it is at most ``EMBED_LIMIT`` bytes; None when too large or unreadable."""
    if m.href is None:
        return None
    if m.href.startswith("data:"):
        return m.href
    url = urlparse(m.href)
    if url.scheme != "file" or m.size > EMBED_LIMIT:
        return None
    try:
        data = Path(unquote(url.path)).read_bytes()
    except OSError:
        return None
    return f"data:{m.mime};base64," + base64.b64encode(data).decode("ascii")


def _relative_href(m: Media, page: Path | None) -> str | None:
    """A link to ``m``'s file relative to the report's folder (a folder submission), or None."""
    if page is None or m.href is None or not m.href.startswith("file:"):
        return None
    target = Path(unquote(urlparse(m.href).path))
    try:
        rel = os.path.relpath(target, Path(page).resolve().parent)
    except ValueError:  # another drive (Windows)
        return None
    return quote(Path(rel).as_posix())


def _media_html(role: str, m: Media, page: Path | None = None) -> str:
    name = _e(m.name)
    size = f"{m.size / 2**20:.1f} MB" if m.size >= 2**20 else f"{m.size / 1024:.0f} kB"
    data = _data_uri(m)
    filename = escape(safe_text(Path(m.name).name), quote=True)
    if data is not None:
        href = escape(data, quote=True)  # base64: ASCII already
        out = f'<div>{role}: <a href="{href}" download="{filename}">{name}</a> ({size}, in this page)</div>'
    else:
        rel = _relative_href(m, page)
        if rel is None:
            return f"<div>{role}: <code>{name}</code> ({size}; too large to put in this page)</div>"
        href = escape(rel, quote=True)  # a link only: the page itself loads nothing from outside
        return f'<div>{role}: <a href="{href}">{name}</a> ({size}; not in this page: linked relative to it)</div>'
    if role.startswith("plot") and m.mime.startswith("image/"):
        out += f'<div><img src="{href}" alt="the submission\'s own X_err plot"></div>'
    elif role.startswith("video") and m.mime.startswith("video/"):
        out += (f'<div><video controls preload="metadata" src="{href}" '
                f'aria-label="the submission\'s video"></video></div>')
    return out


def _folder_html(f: FolderReport, page: Path | None = None) -> str:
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
                     f"({escape(f.xerr.time_source)}). Top: the six components; below: |X_err| on a log "
                     f"scale, where the green band is |X_err| ≤ {THRESHOLDS['converged_norm']} (converged). "
                     f"Dashed lines: the gripper closes and opens (from the CSV).</figcaption></figure>")
    else:
        parts.append("<p>No X_err data to plot.</p>")
    if f.media:
        parts.append('<div class="media"><p>The submission\'s own files:</p>'
                     + "".join(_media_html(role, m, page) for role, m in f.media.items()) + "</div>")
    return "\n".join(parts)


def html_report(report: Report, page: str | os.PathLike | None = None) -> str:
    """The self-contained report page (see the module docstring); ``page``: where it will be written
    (links to files too large to embed are made relative to its folder)."""
    page = None if page is None else Path(page)
    c = report.counts()
    summary = ", ".join(f"{n} {v}" for v, n in c.items() if n)
    title = _e(submission_name(report.path))
    body = [f"<h1>Capstone grade of {title}: <span class=\"badge {report.verdict}\">{report.verdict}</span></h1>",
            f'<p class="sub"><code>{_e(submission_name(report.path))}</code> — {report.kind} ({report.source}); '
            f"{escape(summary)}; {'physics replayed' if report.physics else 'physics not replayed'}; "
            f"graded in {report.elapsed_s:.2f} s. Nothing from the submission was run.</p>"]
    failing = [("submission", i) for i in report.items if i.verdict == "FAIL"] + [
        (f.path, i) for f in report.folders for i in f.items if i.verdict == "FAIL"]
    if failing:
        body.append("<p>Failing: " + ", ".join(f"<b>{_e(where)}</b> {_e(i.name)}" for where, i in failing)
                    + ".</p>")
    if report.items:
        body.append("<h2>Submission</h2>" + _items_table(report.items))
    body.extend(_folder_html(f, page) for f in report.folders)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>Capstone grade of {title}: {report.verdict}</title><link rel=\"icon\" href=\"data:,\">"
            f"<style>{_CSS}</style></head>\n<body>\n" + "\n".join(body) + "\n</body></html>\n")


def write_html(path: str | Path, text: str, inputs: dict[str, str | Path | None] | None = None) -> None:
    """Write ``text`` to ``path`` atomically (``files.write_bytes``: a temporary in the same folder,
    then a rename; never over a device or one of ``inputs``); ``files.OutputError`` naming --html."""
    files.write_bytes(path, text.encode("utf-8"), "--html", inputs=inputs, create=False)
