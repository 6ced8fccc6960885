"""Grade a submission (folder or .zip) or one results folder: the whole report, as data.

Nothing from the submission is ever run: its files are only read (tables, README text, file headers),
a zip is unpacked into a temporary folder under limits (``archive.py``) and removed afterwards, and
its CSVs are judged by this package's own code (inference, replay).
"""

from __future__ import annotations

import base64
import errno
import stat
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from .archive import ArchiveError, unpacked
from .infer import PAGE_TSE_INITIAL, CsvFacts, infer_csv
from .items import (
    FAIL,
    PASS,
    SKIP,
    WARN,
    Item,
    cube_poses_item,
    files_item,
    initial_error_item,
    load_csv,
    load_xerr,
    readme_item,
    scene6_item,
    worst,
    xerr_item,
)
from .layout import (
    RESULT_NAMES,
    FolderFiles,
    Layout,
    NotASubmission,
    code_files,
    find_layout,
    folder_files,
    role_of,
)
from .physics_items import PhysicsPlan, physics_item, physics_plan
from .xerr import XerrSeries

__all__ = ["Report", "FolderReport", "grade", "GradeError", "EMBED_LIMIT"]

#: README suffixes a reviewer opens as the page's README.txt / README.pdf (Markdown is plain text).
README_AS_ASKED = (".txt", ".pdf", ".md", "")
EMBED_LIMIT = 12 * 2**20  # [bytes] a zip's plot or video is embedded in the HTML report up to this size
_MIME = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".gif": "image/gif",
         ".svg": "image/svg+xml", ".pdf": "application/pdf", ".mp4": "video/mp4", ".webm": "video/webm",
         ".ogv": "video/ogg", ".mov": "video/quicktime", ".mkv": "video/x-matroska", ".avi": "video/x-msvideo"}


class GradeError(ValueError):
    """Not a submission or bad input: ``str()`` is one line (the CLI exits 2)."""


@dataclass
class Media:
    """A file of the submission the HTML report links to (or embeds, for a zip)."""

    name: str  #: as inside the submission, e.g. results/best/Xerr.pdf
    mime: str
    href: str | None  #: a file:// URI (folder submissions) or a data: URI (small files of a zip)
    size: int


@dataclass
class FolderReport:
    """The graded items of one results folder, with what the HTML report draws."""

    name: str
    kind: str | None  #: "best", "overshoot", "newTask", or None (another folder name)
    path: str  #: relative to the submission
    items: list[Item]
    xerr: XerrSeries | None = None
    facts: CsvFacts | None = None
    media: dict[str, Media] = field(default_factory=dict)  #: "plot", "video" (when present)
    plan: PhysicsPlan | None = field(default=None, repr=False)  #: the replay still to run for the physics item

    @property
    def verdict(self) -> str:
        return worst([i.verdict for i in self.items])

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "kind": self.kind, "path": self.path, "verdict": self.verdict,
                "items": [i.to_dict() for i in self.items]}


@dataclass
class Report:
    """Everything ``grade`` found."""

    path: str
    source: str  #: "folder" or "zip"
    kind: str  #: "submission" or "results folder"
    items: list[Item]  #: submission-level items (README, code, results)
    folders: list[FolderReport]
    physics: bool
    elapsed_s: float = 0.0
    notes: list[str] = field(default_factory=list)
    margins: bool = True
    engine: str = "mujoco"

    @property
    def verdict(self) -> str:
        return worst([i.verdict for i in self.items] + [f.verdict for f in self.folders])

    @property
    def exit_code(self) -> int:
        return 1 if self.verdict == FAIL else 0

    def counts(self) -> dict[str, int]:
        all_items = self.items + [i for f in self.folders for i in f.items]
        return {v: sum(i.verdict == v for i in all_items) for v in ("PASS", "WARN", "FAIL", "SKIP")}

    def to_dict(self) -> dict[str, Any]:
        return {"path": self.path, "source": self.source, "kind": self.kind, "verdict": self.verdict,
                "exit_status": self.exit_code, "physics": self.physics, "engine": self.engine,
                "counts": self.counts(),
                "elapsed_s": round(self.elapsed_s, 3), "notes": list(self.notes),
                "items": [i.to_dict() for i in self.items], "folders": [f.to_dict() for f in self.folders]}


def _kind(name: str) -> str | None:
    return role_of(name)[0]


def _reference_rows(ff: FolderFiles) -> NDArray[np.float64] | None:
    from .tables import TableError, read_table

    if ff.reference is None:
        return None
    try:
        return read_table(ff.reference).values
    except TableError:
        return None


def _listing(folder: Path) -> list[Path]:
    try:
        return sorted(folder.iterdir())
    except OSError:
        return []


def _media(path: Path, root: Path, embed: bool) -> Media:
    size = path.stat().st_size
    mime = _MIME.get(path.suffix.lower(), "application/octet-stream")
    rel = path.relative_to(root).as_posix()
    if not embed:
        return Media(rel, mime, path.resolve().as_uri(), size)
    if size > EMBED_LIMIT:
        return Media(rel, mime, None, size)
    return Media(rel, mime, f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii"), size)


def grade_folder(folder: Path, name: str, root: Path, *, physics: bool, tse_initial: NDArray[np.float64],
                 embed: bool, margins: bool = True, kind: str | None = "auto", engine: str = "mujoco") -> FolderReport:
    """Grade one results folder: files, cube poses, initial error, physics, X_err, README."""
    kind = _kind(name) if kind == "auto" else kind
    ff: FolderFiles = folder_files(folder)
    configs, why = load_csv(ff)
    facts = infer_csv(configs) if configs is not None else None
    series, xwhy = load_xerr(ff, len(configs) if configs is not None else None)
    duration = (len(configs) - 1) * 0.01 if configs is not None else None
    items = [
        files_item(ff, duration),
        scene6_item(configs, why, facts),
        cube_poses_item(kind, facts, why),
        initial_error_item(configs, why, tse_initial, series, _reference_rows(ff)),
        physics_plan(kind, configs, why, facts, run=physics, engine=engine),
        xerr_item(kind, series, xwhy, facts, ff),
        readme_item(kind, ff, facts),
    ]
    media = {}
    for role, p in (("plot", ff.plot), ("video", ff.video)):
        if p is not None:
            media[role] = _media(p, root, embed)
    if ff.plot is not None and ff.plot.suffix.lower() == ".pdf":  # show an image of it too, if there is one
        image = next((q for q in _listing(folder) if q.suffix.lower() in (".png", ".jpg", ".jpeg", ".svg")
                      and q.stem.lower() == ff.plot.stem.lower() and not q.is_symlink() and q.is_file()), None)
        if image is not None:
            media["plot image"] = _media(image, root, embed)
    rel = folder.relative_to(root).as_posix() if folder != root else folder.name
    plan = items[4] if isinstance(items[4], PhysicsPlan) else None
    if plan is not None:
        items[4] = Item("physics", SKIP, "not replayed yet")
    return FolderReport(name, kind, rel, items, series, facts, media, plan)


def _submission_items(layout: Layout) -> list[Item]:
    items = []
    r = layout.readme
    if r is None:
        items.append(Item("README", FAIL, "no README.txt or README.pdf at the top of the submission"))
    else:
        try:
            size = r.stat().st_size
        except OSError as exc:
            size = -1
            items.append(Item("README", FAIL, f"found {r.name}: cannot read it ({exc.strerror or exc})",
                              {"file": r.name}))
        if size == 0:
            items.append(Item("README", FAIL, f"{r.name} is empty", {"file": r.name}))
        elif size > 0 and r.suffix.lower() in README_AS_ASKED:
            from .readme import mostly_words, readme_text

            note = "" if r.suffix.lower() in (".txt", ".pdf") else " (plain text, read as README.txt)"
            text = readme_text(r)
            if text.problem or not mostly_words(text):
                why = text.problem or "its text is not mostly words"
                items.append(Item("README", WARN, f"{r.name} ({size:,} bytes): {why}: read it by hand",
                                  {"file": r.name, "readable": False}))
            else:
                items.append(Item("README", PASS, f"{r.name} ({size:,} bytes){note}", {"file": r.name}))
        elif size > 0:
            items.append(Item("README", WARN, f"{r.name}: the page asks for README.txt or README.pdf "
                              "(read it by hand)", {"file": r.name}))
    if layout.code is None:
        items.append(Item("code", FAIL, "no code/ folder"))
    else:
        counts = code_files(layout.code)
        n = sum(counts.values())
        listed = ", ".join(f"{c} {s}" for s, c in sorted(counts.items(), key=lambda kv: -kv[1]))
        if n == 0:
            items.append(Item("code", FAIL, f"{layout.code.name}/ holds no source file", {"files": counts}))
        else:
            items.append(Item("code", PASS, f"{layout.code.name}/: {n} source file{'s' if n > 1 else ''} ({listed}); "
                              "not run (a submission is untrusted)", {"files": counts}))
    missing = [n for n in RESULT_NAMES if n not in layout.results]
    found = ", ".join(f"{layout.results[n].name}" + (f" ({len(layout.variants[n])} variants)"
                                                      if n in layout.variants else "")
                      for n in RESULT_NAMES if n in layout.results)
    extra = f"; also {', '.join(layout.extra_results)} (not graded)" if layout.extra_results else ""
    mapped = {"mapped": {n: layout.results[n].name for n in layout.results}, "missing": missing,
              "variants": {n: [v.name for v in vs] for n, vs in layout.variants.items()}}
    where = (layout.results_folder.name + "/") if layout.results_folder not in (None, layout.root) else ""
    if missing:
        hint = ""
        if layout.extra_results:
            hint = " (a folder of another name holding the role? name it best, overshoot or newTask)"
        items.append(Item("results", FAIL, f"missing results/{', results/'.join(missing)}"
                          + (f" (found {found})" if found else "") + extra + hint
                          + (f" ({'; '.join(layout.notes)})" if layout.notes else ""), mapped))
    else:
        by_content = any("by its content" in n for n in layout.notes)  # the page names the folders
        items.append(Item("results", WARN if by_content else PASS, f"{where or 'results/'}: {found}{extra}"
                          + (f" ({'; '.join(layout.notes)})" if layout.notes else ""), mapped))
    return items


#: Folder names that say they hold something else than the three runs (an enhancement, a milestone).
_OTHER_RUNS = ("milestone", "obstacle", "throw", "variant", "extra", "bonus", "enhanc", "old", "test", "debug",
               "joint", "singular", "limit", "collision", "compar", "without", "no_")


def roles_by_content(layout: Layout) -> None:
    """Give missing roles to unnamed folders of ``results/`` (``run1``, ``FF+PI``) by what they hold.

    A folder whose CSV takes the cube from and to other poses than the page's defaults (by more than
    ``POSE_NEAR``) is ``newTask``; of those that solve the default task, the one whose X_err
    overshoots most (at least ``OVERSHOOT_VISIBLE``) is ``overshoot`` and the least ``best``.  Each
    assignment is said in the results item.  Folders whose name says they hold something else
    (``milestone1``, ``obstacles``, ``throw``, ``joint_limits`` ...: ``_OTHER_RUNS``) are left alone.
    """
    from .infer import DEFAULT_CUBE_GOAL, DEFAULT_CUBE_INITIAL, pose_distance
    from .items import OVERSHOOT_VISIBLE, POSE_NEAR
    from .layout import _has_robot_csv
    from .xerr import analyse

    missing = [n for n in RESULT_NAMES if n not in layout.results]
    if not missing or layout.results_folder is None:
        return
    found: list[tuple[str, Path, bool, float]] = []  # (name, folder, default task, overshoot)
    for name in layout.extra_results[:20]:
        folder = layout.results_folder / name
        if any(w in name.lower() for w in _OTHER_RUNS) or not _has_robot_csv(folder):
            continue
        ff = folder_files(folder)
        configs, _ = load_csv(ff)
        if configs is None:
            continue
        facts = infer_csv(configs)
        if facts.cube_start is None or facts.cube_goal is None:
            continue
        ds, ys = pose_distance(facts.cube_start, DEFAULT_CUBE_INITIAL)
        dg, yg = pose_distance(facts.cube_goal, DEFAULT_CUBE_GOAL)
        default = ds <= POSE_NEAR[0] and ys <= POSE_NEAR[1] and dg <= POSE_NEAR[0] and yg <= POSE_NEAR[1]
        series, _ = load_xerr(ff, len(configs))
        over = analyse(series, facts.grasp_time)["overshoot"] if series is not None else 0.0
        found.append((name, folder, default, over))
    taken: set[str] = set()

    def give(role: str, pick: tuple[str, Path, bool, float] | None, why: str) -> None:
        if pick is None or role not in missing or pick[0] in taken:
            return
        layout.results[role] = pick[1]
        taken.add(pick[0])
        layout.notes.append(f"{pick[0]} taken for {role} by its content ({why})")

    new = [f for f in found if not f[2]]
    give("newTask", new[0] if new else None, "other cube poses than the default")
    same = sorted((f for f in found if f[2] and f[0] not in taken), key=lambda f: f[3])
    if same and same[-1][3] >= OVERSHOOT_VISIBLE:
        give("overshoot", same[-1], f"X_err overshoots {100 * same[-1][3]:.0f} %")
    rest = [f for f in same if f[0] not in taken]
    if rest:
        give("best", rest[0], f"the default task, X_err overshoots {100 * rest[0][3]:.0f} %")
    layout.extra_results = [n for n in layout.extra_results if n not in taken]


def _grade_layout(layout: Layout, display: str, source: str, *, physics: bool,
                  tse_initial: NDArray[np.float64], margins: bool, engine: str = "mujoco") -> Report:
    embed = source == "zip"
    if layout.kind == "submission":
        roles_by_content(layout)
        items = _submission_items(layout)
        folders = []
        for n in RESULT_NAMES:
            if n not in layout.results:
                continue
            for sub in layout.variants.get(n, [layout.results[n]]):
                label = n if sub == layout.results[n] else f"{n}/{sub.name}"
                folders.append(grade_folder(sub, label, layout.root, physics=physics, tse_initial=tse_initial,
                                            embed=embed, margins=margins, kind=n, engine=engine))
    else:
        items = []
        kind = _kind(layout.root.name)
        subs = layout.variants.get(layout.root.name)
        if subs:
            folders = [grade_folder(v, f"{layout.root.name}/{v.name}", layout.root.parent, physics=physics,
                                    tse_initial=tse_initial, embed=embed, margins=margins, kind=kind, engine=engine)
                       for v in subs]
        else:
            folders = [grade_folder(layout.root, layout.root.name, layout.root.parent, physics=physics,
                                    tse_initial=tse_initial, embed=embed, margins=margins, engine=engine)]
    return Report(display, source, layout.kind, items, folders, physics, notes=list(layout.notes),
                  margins=margins, engine=engine)


def grade(path: str | Path, *, physics: bool = True, tse_initial: npt.ArrayLike | None = None,
          margins: bool = True, engine: str = "mujoco", jobs: int = 1, client: Any = None) -> Report:
    """Grade ``path``: a submission folder or .zip, or one results folder.

    Parameters
    ----------
    path : str or Path
        A submission (a folder or a .zip with a README, ``code/`` and ``results/``) or one results folder.
    physics : bool
        Replay each CSV in the physics stand-in (needs the sim extra; else the item is SKIP).
    tse_initial : array-like, shape (4, 4), optional
        The reference's T_se,initial the initial error is measured from (default: the page's).
    margins : bool
        With ``physics``, also probe each success for a 5 mm robustness margin (4 more replays a CSV).
    engine : str
        The physics engine that replays: "mujoco" (default), "bullet" or "ode".
    jobs : int
        Local processes the replays and margin probes run in (1: in this process).
    client : distributed.Client, optional
        A Dask client to run the replays on instead of local processes.

    Returns
    -------
    Report
        ``verdict`` ("PASS", "WARN" or "FAIL"), the submission's ``items``, and ``folders``, each
        with its graded ``items``.

    Raises
    ------
    GradeError
        One line, when ``path`` is not a submission or a zip is refused.

    Examples
    --------
    From the repository root:

    >>> report = grade("results/best", physics=False)
    >>> report.verdict, [folder.name for folder in report.folders]
    ('PASS', ['best'])
    """
    start = time.perf_counter()
    report = _read(path, physics=physics, tse_initial=tse_initial, margins=margins, engine=engine)
    resolve_physics([report], jobs=jobs, client=client)
    report.elapsed_s = time.perf_counter() - start
    return report


def _read(path: str | Path, *, physics: bool, tse_initial: npt.ArrayLike | None, margins: bool,
          engine: str) -> Report:
    """A report with every item but physics judged (its replays planned on the folders)."""
    start = time.perf_counter()
    p = Path(path)
    T = PAGE_TSE_INITIAL if tse_initial is None else np.asarray(tse_initial, dtype=float)
    try:
        st = p.lstat()
    except OSError as exc:
        raise GradeError(f"{p}: {'no such file or folder' if exc.errno == errno.ENOENT else exc.strerror or exc}"
                         ) from None
    try:
        if stat.S_ISLNK(st.st_mode):
            st = p.stat()  # PATH itself may be a link the user made; inside it no link is followed
        if stat.S_ISDIR(st.st_mode):
            report = _grade_layout(find_layout(p), str(p), "folder", physics=physics, tse_initial=T,
                                   margins=margins, engine=engine)
        elif stat.S_ISREG(st.st_mode):
            with unpacked(p) as root:
                try:
                    layout = find_layout(root)
                except NotASubmission:
                    raise GradeError(f"{p}: not a submission (no results/ folder) and not a results folder "
                                     "(no Scene 6 CSV of 13 numbers a line)") from None
                report = _grade_layout(layout, str(p), "zip", physics=physics, tse_initial=T, margins=margins,
                                       engine=engine)
        else:
            raise GradeError(f"{p}: not a file or folder")
    except (ArchiveError, NotASubmission) as exc:
        raise GradeError(str(exc)) from None
    except OSError as exc:
        raise GradeError(f"{p}: cannot read: {exc.strerror or exc}") from None
    report.elapsed_s = time.perf_counter() - start
    return report


def resolve_physics(reports: list[Report], *, jobs: int = 1, client: Any = None) -> None:
    """Run every planned replay of ``reports`` together and fill in their physics items."""
    from .items import MARGIN_TOLERANCE, MARGIN_WARN
    from .replays import DIRECTIONS, ReplayJob, run_replays

    folders = [f for r in reports for f in r.folders if f.plan is not None]
    margins = {id(f): r.margins for r in reports for f in r.folders}
    work: list[ReplayJob] = []
    for i, f in enumerate(folders):
        plan = f.plan
        work.append(ReplayJob(i, plan.task, plan.configs, plan.engine))
        if margins[id(f)]:
            work.extend(ReplayJob(i, plan.task, plan.configs, plan.engine, d, MARGIN_WARN, MARGIN_TOLERANCE)
                        for d in DIRECTIONS)
    if not work:
        return

    def keep(job: ReplayJob, plain: dict[int, Any]) -> bool:
        r = plain.get(job.folder)
        return r is not None and not isinstance(r, Exception) and physics_item(folders[job.folder].plan, r,
                                                                               None).verdict in (PASS, WARN)

    results = run_replays(work, workers=jobs, client=client, keep=keep)
    for i, f in enumerate(folders):
        mine = [(job, res) for job, res in zip(work, results, strict=True) if job.folder == i]
        plain = next(res for job, res in mine if job.direction is None)
        probes = [res for job, res in mine if job.direction is not None and res is not None]
        f.items[4] = physics_item(f.plan, plain, probes if margins[id(f)] and probes else None)
        f.plan = None


def overall_line(report: Report) -> str:
    c = report.counts()
    return (f"grade: {report.verdict} — {c['PASS']} PASS, {c['WARN']} WARN, {c['FAIL']} FAIL"
            + (f", {c['SKIP']} SKIP" if c["SKIP"] else "") + f" ({report.elapsed_s:.2f} s)")

