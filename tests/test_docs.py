"""The package's text describes the package, and its examples run.

Two checks:

* **No diary.**  README.md, docs/, the text files under code/ (.py, .md, .txt, .toml, .ipynb), the
  results folders' README.txt and every command's ``--help`` are searched for words that belong in
  commit messages, not in a package's text: dates, load averages, issue numbers, who measured what,
  sessions, and "tried and not kept" lists.  A hit fails naming the file and the line.
* **Examples that run.**  Every module of the package that imports in this environment is run
  through ``doctest`` (modules whose optional extra is missing are skipped, saying which).
"""

from __future__ import annotations

import contextlib
import doctest
import importlib
import io
import pkgutil
import re
from pathlib import Path

import numpy as np
import pytest

import youbot_capstone
from youbot_capstone import cli

ROOT = Path(__file__).resolve().parent.parent
CODE = ROOT / "code"
TEXT_SUFFIXES = {".py", ".md", ".txt", ".toml", ".ipynb"}

#: Each pattern names a kind of history.  They are written to catch a diary entry, not a word:
#: "the loop keeps no integral" or "the planner tried and failed" describe the package and pass.
DIARY = {
    "a date": r"\b20\d\d-[01]\d-[0-3]\d\b",
    "a time of day": r"\b(at|until|since) [0-2]\d:[0-5]\d\b",
    "a load average": r"\bload( average)?s? (of )?(~|≈)?\d|\bat load\b|\bloaded machine\b",
    "an issue number": r"\bissues? #?\d+|\bissue's\b|\bthe issue\b",
    "the lead": r"\bthe lead's\b|\bthe lead (measured|merged|ran|said|asked)",
    "developers": r"\bdevelopers?\b",
    "a session": r"\b(this|previous|earlier|last|that) session\b|\bsession before\b|\bsessions?'s?\b.{0,20}\bwork\b",
    "an earlier round": r"\bbefore last\b|\bearlier rounds?\b|\bprevious rounds?\b|\bfirst landing\b",
    "a before/after story": r"\bwhat did it\b|\bbefore this (change|session|work)\b"
                            r"|\bat the start of the (previous|last|session|day|round)\b",
    "tried and not kept": r"\b(tried|measured) and (not kept|removed|dropped)\b|\btried first and failed\b",
}
DIARY_RE = {name: re.compile(pattern, re.IGNORECASE) for name, pattern in DIARY.items()}
THIS_FILE = Path(__file__).resolve()


def _text_files() -> list[Path]:
    files = [ROOT / "README.md"]
    files += sorted((ROOT / "docs").glob("**/*.md"))
    files += sorted(p for p in CODE.rglob("*") if p.is_file() and p.suffix in TEXT_SUFFIXES
                    and "__pycache__" not in p.parts and ".ipynb_checkpoints" not in p.parts)
    files += sorted((ROOT / "results").glob("*/README.txt"))
    return [p for p in files if p.exists()]


def diary_hits(text: str, where: str) -> list[str]:
    """Every line of ``text`` holding a diary word, as ``where:line: kind: the line``."""
    hits = []
    for number, line in enumerate(text.splitlines(), 1):
        for kind, pattern in DIARY_RE.items():
            if pattern.search(line):
                hits.append(f"{where}:{number}: {kind}: {line.strip()[:160]}")
    return hits


def test_the_diary_patterns_catch_diary_and_pass_descriptions():
    for line in ("measured 2026-12-14 at load average 2.4", "issue 7's target", "the issue's box",
                 "when several developers shared the machine", "at the start of the session before last",
                 "Tried and not kept: a second copy", "the lead's measurement", "in this session"):
        assert diary_hits(line, "x"), line
    for line in ("None when it is not kept (no integral gain)", "one the planner tried and failed",
                 "the cube no longer arrives", "loads matplotlib", "the lead screw", "12:30"):
        assert not diary_hits(line, "x"), line


@pytest.mark.parametrize("path", _text_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_diary_words_in_the_package_text(path):
    text = path.read_text(encoding="utf-8", errors="replace")
    hits = diary_hits(text, str(path.relative_to(ROOT)))
    assert not hits, "history belongs in commit messages, not in the package's text:\n" + "\n".join(hits)


def _commands() -> list[str]:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return [""] + sorted(sub.choices)


@pytest.mark.parametrize("command", _commands())
def test_no_diary_words_in_the_help(command):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = cli.main([command, "--help"] if command else ["--help"])
    assert status == 0
    hits = diary_hits(out.getvalue(), f"youbot-capstone {command} --help".replace("  ", " "))
    assert not hits, "\n".join(hits)


# --- examples that run -----------------------------------------------------------------------------

#: Top-level modules a missing optional extra makes unimportable, and the extra to install.
EXTRAS = {"mujoco": "sim", "imageio": "sim", "imageio_ffmpeg": "sim", "pybullet": "bullet", "ompl": "plan",
          "distributed": "cluster", "dask": "cluster", "pypdf": "grade",
          "nbclient": "notebook", "nbformat": "notebook"}


def _module_names() -> list[str]:
    names = [youbot_capstone.__name__]
    for info in pkgutil.walk_packages(youbot_capstone.__path__, prefix="youbot_capstone."):
        if info.name.rsplit(".", 1)[-1] != "__main__":
            names.append(info.name)
    return sorted(names)


def _import_or_skip(name: str):
    try:
        return importlib.import_module(name)
    except ImportError as exc:
        missing = (getattr(exc, "name", None) or "").split(".")[0]
        if missing in EXTRAS:
            pytest.skip(f"{name} needs the {EXTRAS[missing]} extra ({missing} is not installed)")
        extra = re.search(r'\.\[(\w+)\]', str(exc))
        if extra:  # the package's own one-line "pip install -e .[extra]" errors
            pytest.skip(f"{name} needs the {extra.group(1)} extra: {exc}")
        raise


class _Runner(doctest.DocTestRunner):
    """A doctest runner that tells the examples stopped by a missing optional extra from real failures.

    A docstring whose example raises an ImportError (``MissingSimDependency`` and the like) counts as
    missing an extra: its later examples fail for that reason alone.
    """

    def run(self, test, *args, **kwargs):  # type: ignore[override]
        before = self.failures
        result = super().run(test, *args, **kwargs)
        if self.failures > before:
            self.failed_tests.add(test.name)
        return result

    def report_unexpected_exception(self, out, test, example, exc_info):  # type: ignore[override]
        if issubclass(exc_info[0], ImportError):
            self.missing[test.name] = str(exc_info[1])
        super().report_unexpected_exception(out, test, example, exc_info)


@pytest.mark.parametrize("name", _module_names())
def test_docstring_examples_run(name, monkeypatch):
    monkeypatch.chdir(ROOT)  # examples name files as from the repository root: "results/best"
    module = _import_or_skip(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = _Runner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.missing, runner.failed_tests = {}, set()
    report = io.StringIO()
    with np.printoptions(legacy=False):
        for test in finder.find(module, name, extraglobs={"np": np}):
            if test.docstring and test.filename and Path(test.filename).resolve() == THIS_FILE:
                continue
            runner.run(test, out=report.write)
    result = runner.summarize(verbose=False)
    if result.failed and runner.failed_tests <= set(runner.missing):
        pytest.skip("an optional extra is missing: " + "; ".join(f"{k}: {v}" for k, v in runner.missing.items()))
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} examples failed\n{report.getvalue()}"


def _toml_blocks() -> list[tuple[str, int, str]]:
    blocks = []
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        text = path.read_text(encoding="utf-8")
        for m in re.finditer(r"^```toml\n(.*?)^```", text, re.MULTILINE | re.DOTALL):
            blocks.append((str(path.relative_to(ROOT)), text.count("\n", 0, m.start()) + 1, m.group(1)))
    return blocks


@pytest.mark.parametrize("where, line, block", _toml_blocks(), ids=[f"{w}:{n}" for w, n, _ in _toml_blocks()])
def test_task_files_shown_in_the_docs_are_valid(where, line, block):
    import tomllib

    from youbot_capstone.task import parse_task

    parse_task(tomllib.loads(block), source=f"{where}:{line}")


@pytest.mark.parametrize("path", [p for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
                                  if ">>> " in p.read_text(encoding="utf-8")], ids=lambda p: p.name)
def test_examples_in_the_docs_run(path, monkeypatch):
    monkeypatch.chdir(ROOT)
    text = re.sub(r"^```.*$", "", path.read_text(encoding="utf-8"), flags=re.MULTILINE)  # a fence ends an example
    test = doctest.DocTestParser().get_doctest(text, {"np": np}, path.name, str(path), 0)
    runner = _Runner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    runner.missing, runner.failed_tests = {}, set()
    report = io.StringIO()
    runner.run(test, out=report.write)
    if runner.failures and runner.failed_tests <= set(runner.missing):
        pytest.skip("an optional extra is missing: " + "; ".join(runner.missing.values()))
    assert runner.failures == 0, report.getvalue()


#: Pages other branches of the project write; until they exist a link to them is reported, not failed.
PAGES_WRITTEN_ELSEWHERE = {"docs/engines.md", "docs/grading.md"}


def _slug(heading: str) -> str:
    """GitHub's anchor of a markdown heading: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r"[`*]", "", heading.strip().lower())
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def _anchors(path: Path) -> set[str]:
    text = re.sub(r"^```.*?^```", "", path.read_text(encoding="utf-8"), flags=re.MULTILINE | re.DOTALL)
    return {_slug(m.group(1)) for m in re.finditer(r"^#+ (.+)$", text, re.MULTILINE)}


@pytest.mark.parametrize("path", [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
                                  CODE / "benchmarks" / "README.md"], ids=lambda p: str(p.relative_to(ROOT)))
def test_links_in_the_docs_lead_somewhere(path):
    text = re.sub(r"^```.*?^```", "", path.read_text(encoding="utf-8"), flags=re.MULTILINE | re.DOTALL)
    broken, elsewhere = [], []
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+:", target):
            continue
        file, _, anchor = target.partition("#")
        dest = (path.parent / file).resolve() if file else path
        shown = f"{path.relative_to(ROOT)}: {target}"
        if not dest.exists():
            rel = dest.relative_to(ROOT).as_posix() if dest.is_relative_to(ROOT) else str(dest)
            (elsewhere if rel in PAGES_WRITTEN_ELSEWHERE else broken).append(shown)
        elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
            broken.append(f"{shown} (no such heading)")
    assert not broken, "\n".join(broken)
    if elsewhere:
        pytest.skip("not yet written: " + ", ".join(elsewhere))


def test_the_readme_is_a_guide_one_screenful_long_with_every_page_one_link_away():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 250
    assert "## Contents" in text
    linked = set(re.findall(r"\]\((docs/[^)#\s]+\.md)", text))
    pages = {p.relative_to(ROOT).as_posix() for p in (ROOT / "docs").glob("*.md")}
    assert pages <= linked, f"docs pages the README does not link: {sorted(pages - linked)}"
