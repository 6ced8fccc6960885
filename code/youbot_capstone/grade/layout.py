"""Where things are in a submission: the page's layout as students write it, and which file plays which role.

A submission (the page, "What to submit") is a folder holding ``README.txt`` or ``README.pdf``, a
``code`` folder and ``results/{best,overshoot,newTask}``.  What is recognised:

* **the submission's folder**: PATH itself, or the one folder a zip (or a folder) wraps it in, up to
  ``MAX_WRAP`` levels down (``final project/``), ``__MACOSX``, ``.DS_Store`` and dot files aside;
* **the results folder**: ``results``, ``result``, ``Results``, ``RESULTS`` ... (the name with case,
  spaces, ``_`` and ``-`` ignored); without one, role folders at the top (``best/`` beside ``code/``);
* **the role folders** inside it, by normalised name: ``best`` (``Best``, ``best_PI``), ``overshoot``
  (``Overshoot``, ``overshoot_kp2``), ``newTask`` (``new_task``, ``new task``, ``newtask``,
  ``NewTask``, ``new-Task``); each mapping other than the exact name is said in the results item;
* **variants**: a role folder without a CSV of its own whose subfolders hold one each
  (``overshoot/kp=2.5/``, ``overshoot/kp=2.6/``) is graded once per subfolder, named
  ``overshoot/kp=2.5``.

Each results folder holds a README, the Scene 6 CSV, a video, the X_err data file, a plot of X_err
and a log.  Names are free, so roles are given by **content** first (``classify``):

* a table (any text file, ``.npy`` too) of 13 numbers a line is the **robot's CSV** unless its columns
  1-9 form an orthonormal matrix on every line: then it is a Milestone-2 **reference trajectory**
  (reported, never taken for the CSV); 12 such numbers is a CSV without its gripper column;
* a table of 6 numbers a line (7 with a time column first) is the **X_err** data file ("err" in
  the name preferred when several qualify);
* **README**: a file whose name starts with "readme" (``readMe.txt``, ``README_best.pdf``,
  ``readmeOVERSHOOT.txt``): .txt/.pdf preferred, then .md, .docx, no suffix;
* **video**: mp4/avi/mov/mkv/webm/ogv/m4v/wmv/flv (a GIF animation with a warning);
* **log**: a text file named ``*log*``/``*output*``/``*console*`` or ``*.log`` that is not a numeric
  table; a screenshot named so (``log.png``) is accepted with a warning, and never taken for the plot;
* **plot**: pdf/png/jpg/jpeg/svg/gif other than the README, the log screenshot and still frames
  ("err" or "plot" in the name preferred).

A file found for a role but unreadable is reported by name and reason ("found Xerror.txt: not a
numeric table"), not as missing.  Symbolic links are never followed (a folder submission is
untrusted too): they are listed and skipped; a folder that cannot be listed is said, never a traceback.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .tables import Table, TableError, read_table

__all__ = ["Layout", "FolderFiles", "find_layout", "folder_files", "NotASubmission", "RESULT_NAMES",
           "VIDEO_SUFFIXES", "PLOT_SUFFIXES", "role_of", "is_reference", "classify"]

RESULT_NAMES = ("best", "overshoot", "newTask")
VIDEO_SUFFIXES = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".ogv", ".m4v", ".wmv", ".flv")
PLOT_SUFFIXES = (".pdf", ".png", ".jpg", ".jpeg", ".svg", ".gif")
TABLE_SUFFIXES = (".csv", ".txt", ".dat", ".tsv", ".out", ".log", ".npy", "")
README_SUFFIXES = (".txt", ".pdf", ".md", ".docx", ".rtf", ".doc", ".odt", ".html", "")
CODE_SUFFIXES = (".py", ".m", ".nb", ".wl", ".mlx", ".jl", ".cpp", ".c", ".h", ".hpp", ".java", ".rs", ".r",
                 ".ipynb", ".js", ".ts", ".go")
MAX_FILES = 20_000  # entries walked in a folder submission
MAX_WRAP = 3  # folder levels a submission may be wrapped in
MAX_TABLE_FILES = 200  # text files of one results folder read as tables
_IGNORED = {"__MACOSX", ".DS_Store", "Thumbs.db", ".git", "desktop.ini", ".ipynb_checkpoints", "__pycache__"}
_LOG_WORDS = ("log", "output", "console", "terminal", "cmd", "command")
_STILL_WORDS = ("still", "frame", "snapshot", "scene")


class NotASubmission(ValueError):
    """PATH is neither a submission nor a results folder; ``str()`` is one line."""


@dataclass
class Layout:
    """What PATH turned out to be."""

    root: Path  #: the submission's (or the results folder's) own folder
    kind: str  #: "submission" or "results folder"
    readme: Path | None = None  #: the top-level README (submissions)
    code: Path | None = None  #: the code folder (submissions)
    results: dict[str, Path] = field(default_factory=dict)  #: "best"/"overshoot"/"newTask" -> folder
    variants: dict[str, list[Path]] = field(default_factory=dict)  #: role -> its variant subfolders
    extra_results: list[str] = field(default_factory=list)  #: other folders inside results/
    notes: list[str] = field(default_factory=list)  #: names mapped to roles, skipped links, wrappers
    results_folder: Path | None = None  #: the folder holding the role folders


def _norm(name: str) -> str:
    return re.sub(r"[\s_\-.+=()]+", "", name.lower())


def _entries(folder: Path, problems: list[str] | None = None) -> list[os.DirEntry]:
    """The folder's entries (sorted, ignored names dropped); a folder that cannot be listed gives []."""
    try:
        with os.scandir(folder) as it:
            out = []
            for e in it:
                if e.name in _IGNORED or e.name.startswith("._"):
                    continue
                out.append(e)
                if len(out) > MAX_FILES:
                    break
            return sorted(out, key=lambda e: e.name)
    except OSError as exc:
        if problems is not None:
            problems.append(f"cannot list {folder.name or folder}: {exc.strerror or exc}")
        return []


def _is_dir(e: os.DirEntry) -> bool:
    try:
        return not e.is_symlink() and e.is_dir(follow_symlinks=False)
    except OSError:
        return False


def _is_file(e: os.DirEntry) -> bool:
    try:
        return not e.is_symlink() and e.is_file(follow_symlinks=False)
    except OSError:
        return False


def role_of(name: str) -> tuple[str | None, bool]:
    """(the results role a folder name stands for, exactly the page's name) — or (None, False).

    Example Input: ``role_of("new_task")``
    Output: ``("newTask", False)``
    """
    n = _norm(name)
    if name in RESULT_NAMES:
        return name, True
    if n in ("best", "overshoot", "newtask"):
        return {"best": "best", "overshoot": "overshoot", "newtask": "newTask"}[n], False
    if "overshoot" in n or "oscillat" in n:
        return "overshoot", False
    if "newtask" in n or ("new" in n and "task" in n) or n in ("new", "newcube", "custom", "customtask"):
        return "newTask", False
    if n.startswith("best") or n.endswith("best") or "besttune" in n or "welltuned" in n:
        return "best", False
    return None, False


def _is_results_name(name: str) -> bool:
    n = _norm(name)
    return n in ("results", "result", "resultsfolder", "resultfiles", "resultsfiles", "output", "outputs")


def _readme_in(folder: Path, entries: list[os.DirEntry] | None = None) -> Path | None:
    files = [Path(e.path) for e in (entries if entries is not None else _entries(folder)) if _is_file(e)]
    cands = [f for f in files if f.name.lower().startswith("readme") and f.suffix.lower() in README_SUFFIXES]
    for suffix in README_SUFFIXES:
        for exact in (True, False):
            for f in cands:
                if f.suffix.lower() == suffix and (f.stem.lower() == "readme") == exact:
                    return f
    return None


def _table_files(folder: Path, entries: list[os.DirEntry]) -> list[Path]:
    return [Path(e.path) for e in entries if _is_file(e) and Path(e.name).suffix.lower() in TABLE_SUFFIXES
            and not e.name.lower().startswith("readme")]


def _has_robot_csv(folder: Path) -> bool:
    for f in _table_files(folder, _entries(folder))[:MAX_TABLE_FILES]:
        try:
            t = read_table(f)
        except TableError:
            continue
        if (t.columns == 13 and not is_reference(t.values)) or (t.columns == 14 and _is_index(t.values[:, 0])):
            return True
    return False


def _code_in(root: Path, entries: list[os.DirEntry], notes: list[str]) -> Path | None:
    dirs = [e for e in entries if _is_dir(e)]
    for exact in (True, False):
        for e in dirs:
            n = _norm(e.name)
            if (e.name == "code") if exact else n in ("code", "src", "source", "sourcecode", "codes", "scripts"):
                if not exact:
                    notes.append(f"{e.name}/ taken for code/")
                return Path(e.path)
    return None


def _wrapped(path: Path, notes: list[str]) -> Path:
    """The submission's own folder: PATH, or the one folder it is wrapped in (up to MAX_WRAP levels)."""
    root = path
    for _ in range(MAX_WRAP):
        entries = _entries(root)
        if any(_is_dir(e) and (_is_results_name(e.name) or _norm(e.name) == "code") for e in entries):
            return root
        dirs = [e for e in entries if _is_dir(e)]
        files = [e for e in entries if _is_file(e)]
        if len(dirs) == 1 and not any(Path(e.name).suffix.lower() in (".csv",) for e in files) \
                and role_of(dirs[0].name)[0] is None:
            root = Path(dirs[0].path)
            notes.append(f"the submission is the folder {root.relative_to(path).as_posix()}/")
        else:
            return root
    return root


def find_layout(path: Path) -> Layout:
    """Recognise a submission or a single results folder at ``path`` (a folder), else NotASubmission.

    Example Input: ``find_layout(Path("submission"))``
    Output: ``Layout(kind="submission", results={"best": ..., "overshoot": ..., "newTask": ...})``
    """
    notes: list[str] = []
    problems: list[str] = []
    if not _entries(path, problems) and problems:
        raise NotASubmission(f"{path}: {problems[0].split(': ', 1)[-1]}")
    root = _wrapped(path, notes)
    entries = _entries(root)
    results = None
    for exact in (True, False):
        for e in entries:
            if _is_dir(e) and ((e.name == "results") if exact else _is_results_name(e.name)):
                results = Path(e.path)
                if not exact:
                    notes.append(f"{e.name}/ taken for results/")
                break
        if results is not None:
            break
    role_dirs_at_top = [e for e in entries if _is_dir(e) and role_of(e.name)[0] is not None]
    if results is None and role_dirs_at_top:
        results = root
        notes.append("no results/ folder: the role folders at the top taken as results")
    if results is None:
        if _has_robot_csv(root):
            return Layout(root, "results folder", results={root.name: root}, notes=notes)
        subs = [Path(e.path) for e in entries if _is_dir(e)][:50]
        variants = [s for s in subs if _has_robot_csv(s)]
        if variants:  # one results folder split into variants (overshoot/kp=2.5/, overshoot/kp=2.6/)
            notes.append(f"{root.name}/ holds no CSV of its own but {len(variants)} folder"
                         f"{'s' if len(variants) > 1 else ''} that do, each graded: "
                         + ", ".join(v.name for v in variants))
            return Layout(root, "results folder", results={root.name: root}, variants={root.name: variants},
                          notes=notes)
        raise NotASubmission(f"{path}: not a submission (no results/ folder) and not a results folder "
                             f"(no Scene 6 CSV of 13 numbers a line)")
    layout = Layout(root, "submission", readme=_readme_in(root, entries), code=_code_in(root, entries, notes),
                    notes=notes, results_folder=results)
    rentries = _entries(results, notes)
    dirs = [e for e in rentries if _is_dir(e) and (results != root or role_of(e.name)[0] is not None)]
    for e in rentries:
        if e.is_symlink():
            notes.append(f"{e.name}: a symbolic link, not followed")
    taken: set[str] = set()
    for exact in (True, False):
        for e in dirs:
            role, is_exact = role_of(e.name)
            if role is None or role in layout.results or e.name in taken or (exact and not is_exact):
                continue
            layout.results[role] = Path(e.path)
            taken.add(e.name)
            if not is_exact:
                notes.append(f"{e.name} taken for {role}")
    layout.extra_results = [e.name for e in dirs if e.name not in taken and _norm(e.name) != "code"]
    for role, folder in layout.results.items():
        if _has_robot_csv(folder):
            continue
        subs = [Path(e.path) for e in _entries(folder) if _is_dir(e)]
        variants = [s for s in subs if _has_robot_csv(s)]
        if variants:
            layout.variants[role] = variants
            notes.append(f"{folder.name}/ holds {len(variants)} variants, each graded: "
                         + ", ".join(v.name for v in variants))
    return layout


@dataclass
class FolderFiles:
    """The file taken for each role in one results folder (None: missing), and why."""

    readme: Path | None = None
    csv: Path | None = None
    csv_table: Table | None = None
    video: Path | None = None
    xerr: Path | None = None
    xerr_table: Table | None = None
    plot: Path | None = None
    log: Path | None = None
    log_is_image: bool = False  #: the log is a screenshot (accepted with a warning)
    reference: Path | None = None  #: a Milestone-2 reference trajectory found beside the CSV
    notes: list[str] = field(default_factory=list)  #: what makes the files item a WARN
    info: list[str] = field(default_factory=list)  #: what is said without a WARN (a table read turned round)
    unreadable: dict[str, str] = field(default_factory=dict)  #: table file -> why it is not a table
    found: dict[str, str] = field(default_factory=dict)  #: role -> a file named for it but unreadable


def is_reference(values: np.ndarray) -> bool:
    """Whether 13- (or 12-) column rows hold r11..r33 of an orthonormal matrix first: a Milestone-2 reference.

    A robot CSV's first nine numbers are φ, x, y and six angles: they form a rotation matrix on every
    line only by accident, never for a whole run.  Checked on up to 50 rows spread over the table.

    Example Input: ``is_reference(read_table("results/milestone2/reference.csv").values)``
    Output: ``True``
    """
    V = np.asarray(values, dtype=float)
    if V.ndim != 2 or V.shape[1] < 12 or len(V) == 0:
        return False
    rows = V[np.linspace(0, len(V) - 1, min(len(V), 50)).astype(int), :9].reshape(-1, 3, 3)
    with np.errstate(all="ignore"):
        gram = np.einsum("nij,nkj->nik", rows, rows)
        ok = np.abs(gram - np.eye(3)).max(axis=(1, 2)) < 1e-3
        det = np.linalg.det(rows)
    return bool(np.all(ok & (det > 0)))


def classify(table: Table) -> str:
    """The role of a numeric table by its content: "csv", "csv12", "reference", "xerr" or "other"."""
    c = table.columns
    if c in (12, 13) and is_reference(table.values):
        return "reference"
    if c == 13:
        return "csv"
    if c == 12:
        return "csv12"
    if c in (6, 7):
        return "xerr"
    return "other"


def _is_index(col: np.ndarray) -> bool:
    n = len(col)
    return bool(np.array_equal(col, np.arange(n)) or np.array_equal(col, np.arange(1, n + 1)))


def _prefer(paths: list[Path], words: tuple[str, ...]) -> Path | None:
    for p in paths:
        if any(w in p.name.lower() for w in words):
            return p
    return paths[0] if paths else None


def _named(path: Path, words: tuple[str, ...]) -> bool:
    return any(w in path.stem.lower() for w in words)


def folder_files(folder: Path) -> FolderFiles:
    """Assign a file to each role (see the module docstring); reads only the text tables.

    Example Input: ``folder_files(Path("results/best"))``
    Output: ``FolderFiles(csv=.../youbot.csv, xerr=.../Xerr.csv, plot=.../Xerr.pdf, ...)``
    """
    ff = FolderFiles()
    files = []
    entries = _entries(folder, ff.notes)
    for e in entries:
        if e.is_symlink():
            ff.notes.append(f"{e.name}: a symbolic link, not followed")
        elif _is_file(e):
            files.append(Path(e.path))
    ff.readme = _readme_in(folder, entries)
    if ff.readme is not None and ff.readme.suffix.lower() not in (".txt", ".pdf", ".md"):
        ff.notes.append(f"{ff.readme.name}: the page asks for README.txt or README.pdf")
    csvs, xerrs, refs = [], [], []
    for f in _table_files(folder, entries)[:MAX_TABLE_FILES]:
        if f == ff.readme:
            continue
        try:
            table = read_table(f)
        except TableError as exc:
            why = str(exc).split(": ", 1)[-1]
            if f.suffix.lower() in (".csv", ".dat", ".tsv", ".npy") or _named(f, ("err", "traj", "config", "youbot")):
                ff.unreadable[f.name] = why
                role = "xerr" if _named(f, ("err",)) else "csv"
                ff.found.setdefault(role, f"found {f.name}: not a numeric table ({why})")
            continue
        kind = classify(table)
        if kind == "other" and table.columns == 14 and _is_index(table.values[:, 0]):
            ff.found.setdefault("csv", f"found {f.name}: 14 numbers a line, the first a row index (pandas' "
                                       "to_csv?): Scene 6 reads 13")
            ff.unreadable[f.name] = "14 columns, the first a row index"
        if table.transposed:
            ff.info.append(f"{f.name}: one row per component, read turned round")
        if kind in ("csv", "csv12"):
            csvs.append((f, table))
        elif kind == "xerr":
            xerrs.append((f, table))
        elif kind == "reference":
            refs.append(f)
    if refs:
        ff.reference = refs[0]
        ff.info.append(f"{', '.join(r.name for r in refs)}: a reference trajectory (T_se rows), not the robot's CSV")
    if csvs:
        full = [f for f, t in csvs if t.columns == 13] or [f for f, _ in csvs]
        pick = _prefer([f for f in full if "err" not in f.name.lower()] or full,
                       ("youbot", "robot", "anim", "config", "coppelia", "final", "traj"))
        ff.csv, ff.csv_table = next((f, t) for f, t in csvs if f == pick)
        if len(csvs) > 1:
            ff.notes.append(f"several 13-column tables: {ff.csv.name} taken as the CSV")
    if xerrs:
        pick = _prefer([f for f, _ in xerrs], ("err",))
        ff.xerr, ff.xerr_table = next((f, t) for f, t in xerrs if f == pick)
        if len(xerrs) > 1:
            ff.notes.append(f"several 6/7-column tables: {ff.xerr.name} taken as the X_err file")
    tables = {p for p, _ in csvs} | {p for p, _ in xerrs} | set(refs)
    ff.video = _prefer([f for f in files if f.suffix.lower() in VIDEO_SUFFIXES], ("youbot", "video", "anim"))
    if ff.video is None:
        gif = [f for f in files if f.suffix.lower() == ".gif" and not _named(f, ("err", "plot") + _LOG_WORDS)]
        if gif:
            ff.video = gif[0]
            ff.notes.append(f"{gif[0].name}: a GIF taken for the video")
    logs = [f for f in files if f != ff.readme and f not in tables and f.suffix.lower() in (".txt", ".log", "", ".out")
            and (_named(f, _LOG_WORDS) or f.suffix.lower() == ".log")]
    log_images = [f for f in files if f.suffix.lower() in (".png", ".jpg", ".jpeg", ".gif", ".bmp")
                  and _named(f, _LOG_WORDS) and not _named(f, ("err", "plot"))]
    if logs:
        ff.log = logs[0]
    elif log_images:
        ff.log, ff.log_is_image = log_images[0], True
        ff.notes.append(f"the log is a screenshot ({log_images[0].name}): accepted, read it by hand")
    plots = [f for f in files if f.suffix.lower() in PLOT_SUFFIXES and f != ff.readme and f not in log_images
             and f != ff.video and not (f.suffix.lower() != ".pdf" and f.name.lower().startswith("readme"))]
    ff.plot = _prefer([f for f in plots if _named(f, ("err", "plot", "error"))]
                      or [f for f in plots if not _named(f, _STILL_WORDS)] or plots, ("err", "plot"))
    return ff


def code_files(code: Path) -> dict[str, int]:
    """Source files under ``code`` by suffix (links not followed, at most ``MAX_FILES`` entries)."""
    counts: dict[str, int] = {}
    seen = 0
    for dirpath, dirnames, filenames in os.walk(code, followlinks=False, onerror=lambda _e: None):
        dirnames[:] = [d for d in dirnames if d not in _IGNORED and not d.startswith(".")]
        for name in filenames:
            seen += 1
            if seen > MAX_FILES:
                return counts
            suffix = Path(name).suffix.lower()
            try:
                link = Path(dirpath, name).is_symlink()
            except OSError:
                continue
            if suffix in CODE_SUFFIXES and not link:
                counts[suffix] = counts.get(suffix, 0) + 1
    return counts
