"""User errors, once: their types, how user text is shown, and how user files are read.

Everything a user can get wrong ends as a ``UserError``: ``TaskError`` (the task file),
``CSVError`` (a CSV, in ``csv_io``) or ``PlanningError`` (a valid task the planner cannot do).
Each carries the exit status the CLI returns (2 for bad input) and a one-line message.

* ``safe_text`` renders any user text — a path, a TOML key, a folder name — so that it stays on one
  line and means nothing to matplotlib's mathtext: control characters are escaped, undecodable
  bytes of a path (``os.fsdecode`` turns them into lone surrogates) become ``\\xNN``.
* ``read_user_file`` is the one reader of user files: it refuses what is not a regular file (a FIFO,
  ``/dev/zero``) without blocking, bounds the size, and turns every exception of reading — ``OSError``
  (a name too long, no permission), ``UnicodeDecodeError`` — into the caller's error type.
* ``user_input_errors`` does the same for decoding and validating what was read: ``RecursionError``
  (deeply nested TOML), ``OverflowError`` (an integer beyond a float), ``MemoryError``.
* ``folder_problem`` says, before any work, why outputs cannot go into a folder (missing, not a
  folder, no permission, immutable or append-only, a name too long).

Examples
--------
>>> safe_text("a\\nb $x$")
'a\\\\nb $x$'
>>> safe_text("$x$", plot=True)
'\\\\$x\\\\$'
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

__all__ = [
    "UserError",
    "TaskError",
    "PlanningError",
    "EXIT_USAGE",
    "safe_text",
    "read_user_file",
    "user_input_errors",
    "path_problem",
    "folder_problem",
    "is_dir",
]

EXIT_USAGE = 2  #: the exit status of every bad-input error
EXIT_FAILED = 1  #: the exit status of "the program ran, the answer is no"

#: The longest user text echoed in a message [characters]: a 10 kB key would otherwise fill the screen.
MAX_ECHO = 200


class UserError(ValueError):
    """A problem the user can fix; ``str()`` is one line; ``exit_status`` is what the CLI returns."""

    exit_status = EXIT_USAGE


class TaskError(UserError):
    """A problem with the task a user can fix; ``str()`` is one line starting with the field name."""

    def __init__(self, field_name: str, problem: str) -> None:
        self.field = field_name
        self.problem = problem
        super().__init__(f"{field_name}: {problem}" if field_name else problem)

    def __reduce__(self):  # picklable (sweep workers send errors back): rebuilt from its two fields
        return type(self), (self.field, self.problem), self.__dict__


class PlanningError(UserError):
    """A valid task the planner cannot do (an unreachable pitch, a reference too long, no free path).

    ``kind`` names the reason; ``exit_status`` is 2 for a task that is unreasonable as given (fix
    the input) and 1 for one the planner tried and failed ("no collision-free path").
    """

    def __init__(self, field_name: str, problem: str, *, kind: str = "infeasible",
                 exit_status: int = EXIT_USAGE) -> None:
        self.field = field_name
        self.problem = problem
        self.kind = kind
        self.exit_status = exit_status
        super().__init__(f"{field_name}: {problem}" if field_name else problem)

    def __reduce__(self):
        return type(self), (self.field, self.problem), self.__dict__


_CONTROL_ESCAPES = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def safe_text(text: object, *, plot: bool = False, limit: int | None = None) -> str:
    """``text`` as one printable line: control characters and undecodable bytes escaped.

    With ``plot=True`` the result is also literal for matplotlib: every ``$`` is escaped (``\\$``),
    so a folder named ``$\\foo$`` is drawn as typed instead of parsed as mathtext.  ``limit``
    shortens the text to that many characters (with an ellipsis).
    """
    s = text if isinstance(text, str) else str(text)
    out = []
    for ch in s:
        code = ord(ch)
        if ch in _CONTROL_ESCAPES:
            out.append(_CONTROL_ESCAPES[ch])
        elif 0xDC80 <= code <= 0xDCFF:  # os.fsdecode's surrogateescape of an invalid byte
            out.append(f"\\x{code - 0xDC00:02x}")
        elif 0xD800 <= code <= 0xDFFF:  # any other lone surrogate cannot be encoded at all
            out.append(f"\\u{code:04x}")
        elif code < 0x20 or 0x7F <= code < 0xA0 or code in (0x2028, 0x2029, 0x85):
            out.append(f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}")
        elif plot and ch == "$":
            out.append("\\$")
        else:
            out.append(ch)
    result = "".join(out)
    if limit is not None and len(result) > limit:
        result = result[: max(0, limit - 1)] + "…"
    return result


def path_problem(exc: OSError) -> str:
    """A short reason for an ``OSError`` on a user path ("the name is too long", "permission denied")."""
    if exc.errno == errno.ENAMETOOLONG:
        return "the path is too long (a name over 255 bytes or a path over 4,096)"
    if exc.errno == errno.ENOENT:
        return "no such file or folder"
    if exc.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    if exc.errno == errno.ELOOP:
        return "too many symbolic links"
    if exc.errno == errno.ENOTDIR:
        return "a part of the path is not a folder"
    return exc.strerror or type(exc).__name__


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a named pipe (FIFO)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def read_regular_bytes(path: str | os.PathLike[str], *, max_bytes: int,
                       error: Callable[[str], Exception] = OSError, shown: str | None = None) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``, read without ever blocking.

    Opened with ``O_NONBLOCK`` and checked with ``fstat`` on the open descriptor (a FIFO swapped in
    cannot hang it), then read in bounded chunks (a file that grows cannot exceed the bound).  A file
    that is not regular or is too large raises ``error(message)``, the message prefixed by ``shown``
    (a safely rendered name) when given; other ``OSError``s pass through.
    """
    prefix = "" if shown is None else f"{shown}: "
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{prefix}{_kind(st.st_mode)}, not a regular file")
        if st.st_size > max_bytes:
            raise error(f"{prefix}{st.st_size:,} bytes is too large (at most {max_bytes:,})")
        chunks, size = [], 0
        while size <= max_bytes:
            chunk = os.read(fd, min(1 << 20, max_bytes + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    finally:
        os.close(fd)
    if size > max_bytes:
        raise error(f"{prefix}larger than {max_bytes:,} bytes")
    return b"".join(chunks)


def read_user_file(path: str | os.PathLike[str], *, max_bytes: int,
                   error: Callable[[str], Exception]) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes`` bytes, or ``error(message)``.

    Never blocks: the file is checked with ``stat`` before it is opened, and opened with
    ``O_NONBLOCK`` (so a FIFO swapped in between cannot hang it either), then checked again.
    ``message`` names the path (safely rendered) and the problem.
    """
    shown = safe_text(os.fspath(path), limit=MAX_ECHO)
    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{shown}: {_kind(st.st_mode)}, not a regular file")
        if st.st_size > max_bytes:
            raise error(f"{shown}: {st.st_size:,} bytes is too large (at most {max_bytes:,})")
        data = read_regular_bytes(path, max_bytes=max_bytes, error=error, shown=shown)
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise error(f"{shown}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})") from None
    except OSError as exc:
        raise error(f"{shown}: cannot read: {path_problem(exc)}") from None


@contextmanager
def user_input_errors(error: Callable[[str], Exception], where: str) -> Iterator[None]:
    """Turn the exceptions decoding or validating user input can raise into ``error(message)``.

    ``where`` (the file, safely rendered by the caller) starts the message.  ``UserError`` passes
    through unchanged.
    """
    try:
        yield
    except UserError:
        raise
    except RecursionError:
        raise error(f"{where}: nested too deeply") from None
    except OverflowError:
        raise error(f"{where}: a number is too large") from None
    except MemoryError:
        raise error(f"{where}: too large to read") from None
    except UnicodeError as exc:
        raise error(f"{where}: {safe_text(exc, limit=MAX_ECHO)}") from None
    except OSError as exc:
        raise error(f"{where}: {path_problem(exc)}") from None
    except ValueError as exc:  # e.g. int("...") beyond Python's 4,300-digit limit
        raise error(f"{where}: {safe_text(exc, limit=MAX_ECHO)}") from None


def is_dir(path: Path) -> bool:
    """``path.is_dir()`` that answers False for a path the system cannot even look up (too long)."""
    try:
        return path.is_dir()
    except (OSError, ValueError):
        return False


_FS_IOC_GETFLAGS = 0x80086601  # Linux ioctl: the inode flags chattr sets
FS_IMMUTABLE_FL, FS_APPEND_FL = 0x10, 0x20  # chattr +i, +a


def inode_flags(path: Path, *, folder: bool = True) -> int:
    """chattr flags of a folder, or with ``folder=False`` of a file (Linux; 0 where they cannot be read).

    The file is opened without blocking and without becoming a controlling terminal (a FIFO or a
    terminal device opens at once)."""
    try:
        import array
        import fcntl

        mode = getattr(os, "O_DIRECTORY", 0) if folder else getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
        fd = os.open(path, os.O_RDONLY | mode)
    except (ImportError, OSError):
        return 0
    try:
        buf = array.array("l", [0])
        fcntl.ioctl(fd, _FS_IOC_GETFLAGS, buf, True)
        return int(buf[0])
    except OSError:
        return 0
    finally:
        os.close(fd)


def folder_problem(path: Path, *, create: bool = True) -> str | None:
    """Why outputs cannot be renamed into ``path`` (None: they can).  Creates nothing.

    With ``create`` the folder may be missing: its nearest existing ancestor is checked instead.
    Outputs are written to temporaries and renamed into place, so the folder must allow creating,
    renaming and removing entries: an append-only (``chattr +a``) folder allows only the first,
    and would keep every temporary, so it is refused before anything is written.
    """
    shown = safe_text(str(path), limit=MAX_ECHO)
    try:
        p = path
        while create and not p.exists():
            if p.parent == p:
                break
            p = p.parent
        if not p.exists():
            return f"no folder {shown}"
        if not p.is_dir():
            return f"cannot create the folder {shown}: {safe_text(str(p), limit=MAX_ECHO)} is not a folder"
        flags = inode_flags(p)
        if flags & FS_IMMUTABLE_FL:
            return f"cannot write into {safe_text(str(p), limit=MAX_ECHO)}: the folder is immutable (chattr +i)"
        if flags & FS_APPEND_FL:
            return (f"cannot write into {safe_text(str(p), limit=MAX_ECHO)}: the folder is append-only "
                    "(chattr +a), so outputs could not be renamed into place nor temporaries removed")
        if not os.access(p, os.W_OK | os.X_OK):
            return f"cannot write into {safe_text(str(p), limit=MAX_ECHO)}"
    except (OSError, ValueError) as exc:
        return f"{shown}: {path_problem(exc) if isinstance(exc, OSError) else safe_text(exc)}"
    return None
