"""Every output file is written here: atomically, never over an input, never over a device.

One writer for every command (``run``'s folder of files, ``drive``/``reference --out``, ``grade
--html``, ``replay --video``/``--still``, ``sweep --out``), with one set of rules:

* **Before any work** ``output_target(path, option, inputs=...)`` says whether the output can be
  written, as an ``OutputError`` (a ``UserError``: one line naming the option, exit 2).  It refuses
  an output that is one of the command's inputs — the same file after resolving links and hard links
  (``st_dev`` and ``st_ino``), e.g. ``grade SUB.zip --html SUB.zip`` or ``reference TASK --out
  TASK/task.toml`` — a folder, a name ending in ``/``, a name over 255 bytes, an immutable file, and a
  folder that cannot take new entries (``errors.folder_problem``: missing, unwritable, immutable or
  append-only).
* **A new or regular file** is written to a temporary in the same folder and renamed into place
  (``os.replace``): a crash never leaves half a file, and the previous file survives until the new
  one is complete.  A symbolic link to a regular file is followed: the file it names is replaced,
  the link stays.  The temporary's name is ``.{name}.XXXXXXXX.tmp`` with ``name`` cut to
  ``TEMP_NAME_BYTES``, so any name the file system takes (255 bytes) still has a temporary.
* **An existing character device or FIFO** (``/dev/null``, ``/dev/stdout``, a named pipe) and
  anything reached through ``/proc`` or ``/sys`` (``/dev/stdout`` is a link to ``/proc/self/fd/1``)
  is a *stream*: written in place, as Unix tools write, never renamed over (a rename would replace
  the device by a regular file).  Nothing is created beside it; a FIFO no process reads is refused
  at once instead of blocking.  A block device or a socket is refused.
* **Every ``OSError`` of writing** (a name too long, no permission, a read-only or full file system,
  an immutable file) becomes an ``OutputError``; on any failure nothing is left behind: no
  temporary, and no folder this module created (``make_parents``) for the output.

This module imports only ``errors`` and the standard library, so every layer can write through it.

Example Input: ``write_bytes("out/reference.csv", b"1,0,0\\n", "--out")``
Output: ``PosixPath('out/reference.csv')`` (out/ created if missing; removed again if writing fails)
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

from .errors import (
    FS_APPEND_FL,
    FS_IMMUTABLE_FL,
    MAX_ECHO,
    UserError,
    folder_problem,
    inode_flags,
    path_problem,
    safe_text,
)

__all__ = [
    "OutputError",
    "Target",
    "output_target",
    "check_not_input",
    "write_bytes",
    "write_files",
    "staged",
    "temporary",
    "commit",
    "make_parents",
    "remove_created",
    "MAX_NAME_BYTES",
    "TEMP_NAME_BYTES",
]

#: The longest file name (bytes) the common Linux file systems take.
MAX_NAME_BYTES = 255
#: Bytes of the final name kept in a temporary's name: ``.`` + name + ``.XXXXXXXX.tmp.mp4`` stays
#: under 255 whatever the name (the suffixes add at most 18).
TEMP_NAME_BYTES = 200
#: Pseudo file systems: a path through them is written as a stream, never renamed into.
_STREAM_ROOTS = ("/proc/", "/sys/")


class OutputError(UserError, OSError):
    """An output that cannot be written; ``str()`` is one line starting with the option's name.

    A ``UserError`` (the CLI prints it, exit 2) and an ``OSError`` (what a caller of a writer that
    fails expects to catch)."""

    def __init__(self, option: str, problem: str) -> None:
        self.field = option
        self.problem = problem
        super().__init__(f"{option}: {problem}" if option else problem)

    def __reduce__(self):
        return type(self), (self.field, self.problem), self.__dict__


@dataclass(frozen=True)
class Target:
    """Where an output's bytes go: ``path`` (links followed for a regular file) and whether it is a
    stream (a device, a FIFO, a file under /proc: written in place) or a file (renamed into place)."""

    path: Path
    stream: bool


def _shown(path: object) -> str:
    return safe_text(os.fspath(path) if isinstance(path, (str, os.PathLike)) else path, limit=MAX_ECHO)


def _oserror(option: str, path: object, exc: OSError) -> OutputError:
    """The one-line error of an ``OSError`` raised writing ``path``."""
    if exc.errno == errno.EROFS:
        why = "the file system is read-only"
    elif exc.errno == errno.ENOSPC:
        why = "no space left on the device"
    elif exc.errno == errno.EPERM:
        why = "operation not permitted (an immutable or append-only file or folder?)"
    elif exc.errno == errno.ENXIO:
        why = "no process reads this FIFO"
    else:
        why = path_problem(exc)
    return OutputError(option, f"cannot write {_shown(path)}: {why}")


def _through_pseudo_fs(path: Path) -> bool:
    """Whether ``path`` or a link it passes through lies under /proc or /sys (e.g. /dev/stdout)."""
    p = os.path.abspath(path)
    for _ in range(40):  # the kernel's limit on links followed
        parent = os.path.realpath(os.path.dirname(p))
        if any((parent + "/").startswith(root) for root in _STREAM_ROOTS):
            return True
        p = os.path.join(parent, os.path.basename(p))
        if any(p.startswith(root) for root in _STREAM_ROOTS):
            return True
        if not os.path.islink(p):
            return False
        p = os.path.join(os.path.dirname(p), os.readlink(p))
    return False


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "it is a folder, not a file name"
    if stat.S_ISBLK(mode):
        return "it is a block device (only regular files, character devices and FIFOs are written)"
    if stat.S_ISSOCK(mode):
        return "it is a socket (only regular files, character devices and FIFOs are written)"
    return "it is not a regular file, a character device or a FIFO"


def resolve(path: str | os.PathLike[str], option: str = "output") -> Target:
    """The ``Target`` of ``path`` as it is now, or ``OutputError`` for what is never written."""
    raw = os.fspath(path)
    if isinstance(raw, bytes):
        raw = os.fsdecode(raw)
    if not raw.strip():
        raise OutputError(option, "the file name is empty")
    p = Path(raw)
    if raw.endswith(("/", os.sep)) or p.name in ("", ".", ".."):
        raise OutputError(option, f"{_shown(raw)} names a folder, not a file")
    try:
        st = os.stat(p)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise OutputError(option, f"{_shown(raw)}: {path_problem(exc)}") from None
    except ValueError as exc:  # an embedded NUL
        raise OutputError(option, f"{_shown(raw)}: {safe_text(exc)}") from None
    try:
        pseudo = _through_pseudo_fs(p)
    except (OSError, ValueError):
        pseudo = False
    if st is None:
        if pseudo:
            raise OutputError(option, f"cannot create {_shown(raw)}: it lies under /proc or /sys")
        return Target(Path(os.path.realpath(p)) if os.path.islink(p) else p, False)
    if stat.S_ISCHR(st.st_mode) or stat.S_ISFIFO(st.st_mode):
        return Target(p, True)
    if not stat.S_ISREG(st.st_mode):
        raise OutputError(option, f"cannot write {_shown(raw)}: {_kind(st.st_mode)}")
    if pseudo:
        return Target(p, True)
    return Target(Path(os.path.realpath(p)) if os.path.islink(p) else p, False)


def check_not_input(path: str | os.PathLike[str], option: str,
                    inputs: Mapping[str, str | os.PathLike[str] | None]) -> None:
    """``OutputError`` if ``path`` is the same file as one of ``inputs`` (label -> path)."""
    try:
        out = os.stat(path)
    except (OSError, ValueError):
        return  # nothing there yet: it cannot be an input
    for label, source in inputs.items():
        if source is None:
            continue
        try:
            st = os.stat(source)
        except (OSError, ValueError):
            continue
        if (st.st_dev, st.st_ino) == (out.st_dev, out.st_ino):
            raise OutputError(option, f"{_shown(path)} is {label}, an input of this command: "
                              "refused, it would be overwritten (write the output elsewhere)")


def output_target(path: str | os.PathLike[str], option: str, *,
                  inputs: Mapping[str, str | os.PathLike[str] | None] | None = None, create: bool = True) -> Target:
    """Check, before any work, that ``path`` can be written as the output of ``option``.

    ``inputs`` (label -> path) are the command's input files: the output may be none of them.
    ``create``: missing parent folders may be created (else the parent must exist).
    Returns the ``Target``; raises ``OutputError`` (one line naming ``option``).  Creates nothing.
    """
    target = resolve(path, option)
    if inputs:
        check_not_input(path, option, inputs)
    if target.stream:
        return target
    name = os.fsencode(target.path.name)
    if len(name) > MAX_NAME_BYTES:
        raise OutputError(option, f"the file name is {len(name)} bytes long: more than {MAX_NAME_BYTES}")
    parent = target.path.parent
    problem = folder_problem(parent, create=create)
    if problem is not None:
        raise OutputError(option, problem)
    if target.path.exists() and inode_flags(target.path, folder=False) & (FS_IMMUTABLE_FL | FS_APPEND_FL):
        raise OutputError(option, f"{_shown(path)} is immutable or append-only (chattr +i / +a): it cannot be "
                          "replaced")
    return target


# --- folders created for an output ---------------------------------------------------------------


def make_parents(folder: str | os.PathLike[str], option: str = "output") -> list[Path]:
    """Create ``folder`` and its missing parents; the folders created, outermost first.

    ``remove_created`` of the list undoes it (for an output that then fails)."""
    created: list[Path] = []
    p = Path(folder)
    missing = []
    try:
        while not p.exists():
            missing.append(p)
            if p.parent == p:
                break
            p = p.parent
        for q in reversed(missing):
            q.mkdir()
            created.append(q)
    except OSError as exc:
        remove_created(created)
        raise OutputError(option, f"cannot create the folder {_shown(folder)}: {path_problem(exc)}") from None
    return created


def remove_created(created: list[Path]) -> None:
    """Remove the folders ``make_parents`` created (innermost first), where they are still empty."""
    for q in reversed(created):
        with contextlib.suppress(OSError):
            q.rmdir()


# --- writing ---------------------------------------------------------------------------------------


def _temp_prefix(name: str) -> str:
    short = os.fsdecode(os.fsencode(name)[:TEMP_NAME_BYTES])
    return f".{short}."


def _remove(path: str | Path) -> None:
    """Remove a temporary; if the folder forbids it, it stays (nothing else can be done)."""
    with contextlib.suppress(OSError):
        os.unlink(path)


def _stage(folder: Path, name: str, data: bytes, suffix: str = ".tmp") -> str:
    """Write ``data`` to a new temporary file in ``folder`` (mode as for a normal file); its path."""
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=_temp_prefix(name), suffix=suffix)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; outputs are ordinary files
    except BaseException:
        _remove(tmp)
        raise
    return tmp


def _open_stream(path: Path) -> int:
    """Open an existing device, FIFO or /proc file for writing in place, without blocking: a FIFO
    no process reads raises ENXIO at once.  Once open, writes block as usual (the reader reads)."""
    flags = os.O_WRONLY | os.O_APPEND | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_NONBLOCK", 0)
    fd = os.open(path, flags)
    try:
        import fcntl

        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
    except (ImportError, OSError):
        pass
    return fd


def _write_stream(path: Path | int, chunks: Iterator[bytes] | list[bytes]) -> None:
    """Write ``chunks`` into a stream (a path, or a descriptor from ``_open_stream``, then closed)."""
    fd = path if isinstance(path, int) else _open_stream(path)
    try:
        for chunk in chunks:
            view = memoryview(chunk)
            while view:
                view = view[os.write(fd, view):]
    finally:
        os.close(fd)


def _backup(path: Path) -> str | None:
    """A hard link (or, where links are not allowed, a copy) of ``path`` beside it; None if absent."""
    if not path.exists():
        return None
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=_temp_prefix(path.name), suffix=".bak")
    os.close(fd)
    os.unlink(name)
    try:
        os.link(path, name)
    except OSError:
        shutil.copy2(path, name)
    return name


def _replace_all(pairs: list[tuple[str, Path]], option: str) -> list[Path]:
    """Rename each temporary onto its target, all or nothing (targets restored from backups)."""
    backups: list[tuple[str | None, Path]] = []
    done: list[Path] = []
    try:
        for _, final in pairs:
            if final.is_dir():
                raise IsADirectoryError(errno.EISDIR, "Is a directory", str(final))
            try:
                mode = os.lstat(final).st_mode
            except FileNotFoundError:
                mode = None
            if mode is not None and not stat.S_ISREG(mode):  # swapped in since it was checked
                raise OutputError(option, f"{_shown(final)} is no longer a regular file: not replaced")
        for _, final in pairs:
            backups.append((_backup(final), final))
        for tmp, final in pairs:
            os.replace(tmp, final)
            done.append(final)
        return done
    except BaseException:
        for backup, final in backups:
            if final in done:
                if backup is None:
                    with contextlib.suppress(OSError):
                        final.unlink()
                else:
                    with contextlib.suppress(OSError):
                        os.replace(backup, final)
        raise
    finally:
        for backup, _ in backups:
            if backup is not None:
                _remove(backup)


def write_files(folder: str | os.PathLike[str], files: Mapping[str, bytes], option: str = "--out", *,
                inputs: Mapping[str, str | os.PathLike[str] | None] | None = None,
                create: bool = True) -> list[Path]:
    """Write several files into ``folder`` all-or-nothing: all temporaries first, then all renames.

    ``folder`` is created if missing (``create``) and removed again if writing fails.  If a rename
    fails, the files already replaced are restored from hard-link backups taken just before, so on
    any error (disk full, a folder in the way, Ctrl-C) the folder holds what it held before.  A name
    that is a stream (``/dev/null`` linked in, a FIFO) is written in place after the renames.
    Every ``OSError`` is raised as ``OutputError`` naming ``option``.  Returns the paths written.
    """
    out = Path(folder)
    created: list[Path] = []
    staged: list[tuple[str, Path]] = []
    streams: list[tuple[Path, bytes, int]] = []
    current: object = out
    try:
        if create:
            created = make_parents(out, option)
        problem = folder_problem(out, create=False)
        if problem is not None:
            raise OutputError(option, problem)
        targets = {}
        for name in files:
            target = resolve(out / name, option)
            if inputs:
                check_not_input(out / name, option, inputs)
            if not target.stream and target.path.parent != out:  # a link to a file in another folder
                problem = folder_problem(target.path.parent, create=False)
                if problem is not None:
                    raise OutputError(option, problem)
            targets[name] = target
        for name, data in files.items():
            target = targets[name]
            current = target.path
            if target.stream:  # opened now: a FIFO nobody reads fails before anything is renamed
                streams.append((target.path, data, _open_stream(target.path)))
            else:
                staged.append((_stage(target.path.parent, target.path.name, data), target.path))
        _replace_all(staged, option)
        while streams:
            path, data, fd = streams.pop(0)
            current = path
            _write_stream(fd, [data])
        created = []  # kept: the outputs are in them
        return [out / name for name in files]
    except OutputError:
        raise
    except OSError as exc:
        raise _oserror(option, current, exc) from None
    finally:
        for _, _, fd in streams:  # not written (an error before): closed unwritten
            with contextlib.suppress(OSError):
                os.close(fd)
        # Each removal on its own: one that fails (a folder turned append-only under us) must not
        # keep the others, nor hide the error being raised.
        for tmp, _ in staged:
            _remove(tmp)
        remove_created(created)


def write_bytes(path: str | os.PathLike[str], data: bytes, option: str = "--out", *,
                inputs: Mapping[str, str | os.PathLike[str] | None] | None = None, create: bool = True) -> Path:
    """Write one file atomically (or into a stream, see the module docstring); its path.

    Missing parent folders are created (``create``) and removed again if writing fails.
    Raises ``OutputError`` naming ``option`` for every reason it cannot.
    """
    target = output_target(path, option, inputs=inputs, create=create)
    if target.stream:
        try:
            _write_stream(target.path, [data])
        except OutputError:
            raise
        except OSError as exc:
            raise _oserror(option, path, exc) from None
        return Path(path)
    write_files(target.path.parent, {target.path.name: data}, option, create=create)
    return Path(path)


def temporary(path: str | os.PathLike[str], option: str = "output", *, suffix: str = ".tmp",
              inputs: Mapping[str, str | os.PathLike[str] | None] | None = None) -> tuple[Target, Path]:
    """A new empty temporary file for the output ``path`` (checked by ``output_target``), and its Target.

    For a writer that needs a file name (ffmpeg): write the temporary, then ``commit`` it; remove
    it on failure.  It lies beside the target (in the system's temporary folder for a stream) and
    ends in ``suffix`` (a video's ``.mp4``, which ffmpeg reads as its format)."""
    target = output_target(path, option, inputs=inputs, create=False)
    folder = Path(tempfile.gettempdir()) if target.stream else target.path.parent
    try:
        fd, name = tempfile.mkstemp(dir=folder, prefix=_temp_prefix(target.path.name), suffix=suffix)
        os.close(fd)
    except OSError as exc:
        raise _oserror(option, path, exc) from None
    return target, Path(name)


def commit(tmp: str | os.PathLike[str], target: Target, option: str = "output") -> None:
    """Put the written temporary ``tmp`` in place: renamed onto a file, copied into a stream (then
    removed).  ``OutputError`` naming ``option`` if it cannot be."""
    try:
        if target.stream:
            with open(tmp, "rb") as f:
                _write_stream(target.path, iter(lambda: f.read(1 << 20), b""))
            _remove(tmp)
        else:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; outputs are ordinary files
            _replace_all([(os.fspath(tmp), target.path)], option)
    except OutputError:
        raise
    except OSError as exc:
        raise _oserror(option, target.path, exc) from None


@contextlib.contextmanager
def staged(path: str | os.PathLike[str], option: str = "output", *, suffix: str = ".tmp",
           inputs: Mapping[str, str | os.PathLike[str] | None] | None = None) -> Iterator[Path]:
    """``temporary`` and ``commit`` as a context: the body writes the temporary it is given; when
    the body ends without an exception it is put in place, on any exception it is removed."""
    target, tmp = temporary(path, option, suffix=suffix, inputs=inputs)
    try:
        yield tmp
        commit(tmp, target, option)
    finally:
        _remove(tmp)
