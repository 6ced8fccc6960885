"""The HTML report as a reader meets it: one file that opens anywhere (nothing loaded from outside it,
no absolute path), titled by the submission's name, its plots visible at the default size in
headless Chromium at 1280 px, and readable printed to PDF."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import RESULTS
from youbot_capstone.grade import report as report_module
from youbot_capstone.grade.grading import grade
from youbot_capstone.grade.report import html_report, submission_name, write_html
from youbot_capstone.grade.svgplot import _ticks, xerr_svg

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run", "--hide-scrollbars",
         "--enable-logging=stderr", "--v=1"]
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (.ci/run "
                                    "installs it with apt-get where it can)")


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    """The report of a copy of results/best, written in a folder of its own elsewhere."""
    base = tmp_path_factory.mktemp("report")
    shutil.copytree(RESULTS / "best", base / "Smith_capstone" / "best")
    out = base / "mailed"
    out.mkdir()
    path = out / "report.html"
    write_html(path, html_report(grade(base / "Smith_capstone" / "best", physics=False), path))
    return path


def _references(html: str) -> list[str]:
    return re.findall(r'(?:src|href)="([^"]*)"', html)


def test_the_page_loads_nothing_and_names_no_absolute_path(page):
    html = page.read_text()
    assert "<script" not in html and "file:" not in html and str(page.parent.parent) not in html
    for ref in _references(html):
        assert ref.startswith(("data:", "#")), ref[:80]  # embedded, or a place in the page
    assert "<title>Capstone grade of best: PASS</title>" in html
    assert 'src="data:video/mp4;base64,' in html and 'src="data:image/png;base64,' in html


def test_a_file_too_large_to_embed_is_linked_relative_to_the_page(tmp_path, monkeypatch):
    shutil.copytree(RESULTS / "best", tmp_path / "sub" / "best")
    monkeypatch.setattr(report_module, "EMBED_LIMIT", 0)
    path = tmp_path / "out" / "r.html"
    path.parent.mkdir()
    html = html_report(grade(tmp_path / "sub" / "best", physics=False), path)
    links = [ref for ref in _references(html) if ref.endswith(".mp4")]
    assert links == ["../sub/best/youbot.mp4"] and (path.parent / links[0]).resolve().is_file()
    assert "<video" not in html and "<img" not in html  # nothing outside the page is loaded


def test_the_title_names_the_submission_also_when_given_as_dot(tmp_path, monkeypatch):
    shutil.copytree(RESULTS / "best", tmp_path / "Jones_results")
    monkeypatch.chdir(tmp_path / "Jones_results")
    html = html_report(grade(".", physics=False))
    assert "<title>Capstone grade of Jones_results: " in html and "Grade: ." not in html
    assert submission_name("/a/b/Smith.zip") == "Smith.zip" and submission_name("b/") == "b"


def test_ticks_and_plot_stay_finite_for_absurd_values():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _ticks(-1e308, 1e308) == [-1e308, -5e307, 0.0, 5e307, 1e308]
        assert _ticks(0.0, 3 * 5e-324) == [0.0, 1.5e-323]
        assert _ticks(-1.7976931348623157e308, 1.7976931348623157e308) == [-1e308, 0.0, 1e308]
        assert _ticks(0.0, 1.0)[-1] == 1.0 and _ticks(2.0, 2.0) == [2.0] and _ticks(0.0, float("inf")) == []
        t = np.arange(5) * 5e-324
        E = np.tile([1e308, -1e308, 0.0, 5e-324, 0.0, 0.0], (5, 1))
        svg = xerr_svg(t, E)
    numbers = re.findall(r' (?:x|y|x1|x2|y1|y2|height|width)="([^"]+)"', svg)
    assert numbers and all(np.isfinite(float(v)) for v in numbers)
    assert "nan" not in svg.lower() and "inf" not in svg.lower()


def _chromium(page: Path, *args: str, profile: Path) -> subprocess.CompletedProcess:
    return subprocess.run([CHROMIUM, *FLAGS, f"--user-data-dir={profile}", *args, page.as_uri()],
                          capture_output=True, text=True, timeout=180)


@needs_chromium
def test_at_1280_px_every_visual_the_caption_names_is_visible(page, tmp_path):
    from PIL import Image

    png = tmp_path / "shot.png"
    proc = _chromium(page, "--window-size=1280,1700", f"--screenshot={png}", profile=tmp_path / "profile")
    assert png.exists(), proc.stderr[-2000:]
    # what the page asked for: nothing outside its own folder (data: URIs are not requests)
    asked = re.findall(r"(?:file|https?)://[^\s\"')]+", proc.stderr)
    assert all(Path(u.removeprefix("file://")).resolve().parent == page.parent for u in asked
               if u.startswith("file://")), asked
    # Chromium's own services (time, components) are the browser's, not the page's requests
    own = re.compile(r"https?://[^/]*(google\.com|googleapis\.com|gstatic\.com)/")
    assert not [u for u in asked if u.startswith("http") and not own.match(u)], asked
    img = np.asarray(Image.open(png).convert("RGB")).astype(int)
    band = np.all(np.abs(img - (0xC8, 0xE6, 0xC9)) <= 6, axis=2)  # the log panel's green band
    assert band.sum() > 20_000, band.sum()
    rows = np.flatnonzero(band.any(axis=1))
    assert rows.max() - rows.min() > 40  # a band, not a line
    assert img.std() > 20


@needs_chromium
def test_printed_to_pdf_the_report_reads(page, tmp_path):
    pypdf = pytest.importorskip("pypdf")
    pdf = tmp_path / "report.pdf"
    proc = _chromium(page, f"--print-to-pdf={pdf}", "--no-pdf-header-footer", profile=tmp_path / "profile")
    assert pdf.exists() and pdf.stat().st_size > 10_000, proc.stderr[-2000:]
    reader = pypdf.PdfReader(str(pdf))
    text = "\n".join(p.extract_text() for p in reader.pages)
    assert "Capstone grade of best" in text and "PASS" in text and "|X_err|" in text
    assert "verdict" in text and "Scene 6" in text
    first = reader.pages[0].mediabox
    assert float(first.width) < 700  # a printed page, not one long screenshot
