"""A submission .zip is untrusted input: unpack it into a temporary folder, with limits, or refuse it.

Refused, with one ``ArchiveError`` line and before anything is written when the central directory
already shows it:

* a member whose name is absolute (``/x``, ``\\x``, ``C:x``), holds a ``..`` component or a NUL, or
  is nested deeper than ``MAX_DEPTH``; two members with the same name, or a file where a folder is;
* a member that is a symlink, device or FIFO (the Unix file type in ``external_attr``): only
  regular files and folders are unpacked, and nothing is ever written through a link;
* an encrypted member, a compression method other than stored or deflated (zipfile decompresses
  bzip2 and LZMA without an output bound per read), a corrupt or truncated archive (no
  end-of-central-directory record, a bad CRC, a deflate stream that ends early);
* more than ``MAX_MEMBERS`` members, or declared sizes above ``MAX_MEMBER_BYTES`` / ``MAX_TOTAL_BYTES``
  (a zip bomb whose header tells the truth).  The member count is read from the end record *before*
  ``zipfile`` builds its list, so a forged count cannot exhaust memory;
* a member that inflates to more bytes than it declared (a header that lies): the bytes actually
  written are counted, and unpacking stops at the declared size, so no more than ``MAX_TOTAL_BYTES``
  ever reach the disk.

Files are created with ``O_EXCL | O_NOFOLLOW`` inside the extraction folder only; the caller owns
that folder (``unpacked`` makes it and removes it, whatever happens).
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import stat
import struct
import tempfile
import zipfile
import zlib
from collections.abc import Iterator
from pathlib import Path

__all__ = [
    "ArchiveError",
    "unpacked",
    "extract_zip",
    "MAX_MEMBERS",
    "MAX_MEMBER_BYTES",
    "MAX_TOTAL_BYTES",
    "MAX_ZIP_BYTES",
    "MAX_CENTRAL_BYTES",
]

MAX_MEMBERS = 5_000  # a capstone submission: code, three results folders; hundreds of files at most
MAX_MEMBER_BYTES = 200 * 2**20  # [bytes] one member (a long video is tens of MB)
MAX_TOTAL_BYTES = 400 * 2**20  # [bytes] everything unpacked together
MAX_ZIP_BYTES = 400 * 2**20  # [bytes] the archive itself
MAX_DEPTH = 32  # folder levels of a member's name
MAX_CENTRAL_BYTES = 16 * 2**20  # [bytes] central directory: 5,000 entries with long names take ~3 MB
_CHUNK = 2**20  # [bytes] read and write in 1 MiB pieces

#: Stored and deflated only: zipfile inflates those with a bound on the output of each read, but
#: decompresses bzip2 and LZMA input without one, so a small bzip2 chunk could fill the memory.
_SUPPORTED = {zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED}
_DRIVE = re.compile(r"^[A-Za-z]:")


class ArchiveError(ValueError):
    """An archive refused: ``str()`` is one line naming the archive (and member) and the reason."""


def _declared_member_count(path: Path) -> int:
    """Entry count from the end-of-central-directory record (zip64 aware), read without zipfile.

    The central directory itself is then walked record by record (at most ``MAX_MEMBERS`` + 1 of
    them, within ``MAX_CENTRAL_BYTES``), so an end record that understates the count (3 million
    entries behind a claim of 7) is refused before ``zipfile`` would parse them all.
    """
    size = path.stat().st_size
    with path.open("rb") as f:
        tail_len = min(size, 22 + 65_535)
        f.seek(size - tail_len)
        tail = f.read(tail_len)
        at = tail.rfind(b"PK\x05\x06")
        if at < 0 or at + 22 > len(tail):
            raise ArchiveError(f"{path}: not a zip archive, or truncated (no end-of-central-directory record)")
        count = struct.unpack("<H", tail[at + 10 : at + 12])[0]
        cd_size, cd_offset = struct.unpack("<II", tail[at + 12 : at + 20])
        if count == 0xFFFF or cd_size == 0xFFFFFFFF or cd_offset == 0xFFFFFFFF:
            # zip64: the locator sits just before the end record and points to the zip64 end record.
            loc = at - 20
            if loc < 0 or tail[loc : loc + 4] != b"PK\x06\x07":
                raise ArchiveError(f"{path}: corrupt archive (zip64 end record missing)")
            offset = struct.unpack("<Q", tail[loc + 8 : loc + 16])[0]
            if offset + 56 > size:
                raise ArchiveError(f"{path}: corrupt or truncated archive (zip64 end record beyond the file)")
            f.seek(offset)
            rec = f.read(56)
            if rec[:4] != b"PK\x06\x06":
                raise ArchiveError(f"{path}: corrupt archive (bad zip64 end record)")
            count = int(struct.unpack("<Q", rec[32:40])[0])
            cd_size, cd_offset = struct.unpack("<QQ", rec[40:56])
        if count > MAX_MEMBERS:
            return count
        if cd_size > MAX_CENTRAL_BYTES:
            raise ArchiveError(f"{path}: a central directory of {cd_size:,} bytes for {count} members "
                               f"(at most {MAX_CENTRAL_BYTES:,}): refused")
        # the directory ends where the end record (or the zip64 record) starts; offsets may be shifted
        # by a prefix (a self-extracting stub), so walk it back from its end.
        end = size - tail_len + at
        start = end - cd_size
        if start < 0:
            raise ArchiveError(f"{path}: corrupt archive (central directory beyond the start of the file)")
        f.seek(start)
        cd = f.read(cd_size)
    pos = found = 0
    while pos + 46 <= len(cd) and found <= MAX_MEMBERS:
        if cd[pos : pos + 4] != b"PK\x01\x02":
            break
        n, m, k = struct.unpack("<HHH", cd[pos + 28 : pos + 34])
        pos += 46 + n + m + k
        found += 1
    if found != count and count <= MAX_MEMBERS and found > count:
        raise ArchiveError(f"{path}: the end record declares {count:,} members but the central directory holds "
                           f"{'more than ' if found > MAX_MEMBERS else ''}{found:,}: refused as corrupt")
    return max(count, found)


def _member_parts(path: Path, name: str) -> list[str]:
    """The safe path components of a member name, or ArchiveError."""
    shown = repr(name[:120])
    if "\x00" in name:
        raise ArchiveError(f"{path}: member {shown}: NUL in its name")
    norm = name.replace("\\", "/")
    if norm.startswith("/") or _DRIVE.match(norm):
        raise ArchiveError(f"{path}: member {shown}: absolute path (it would land outside the extraction folder)")
    parts = [p for p in norm.split("/") if p not in ("", ".")]
    if any(p == ".." for p in parts):
        raise ArchiveError(f"{path}: member {shown}: '..' in its path (it would land outside the extraction folder)")
    if len(parts) > MAX_DEPTH:
        raise ArchiveError(f"{path}: member {shown}: nested deeper than {MAX_DEPTH} folders")
    if any(len(p.encode("utf-8", "surrogateescape")) > 255 for p in parts):
        raise ArchiveError(f"{path}: member {shown}: a path component longer than 255 bytes")
    return parts


def _plan(path: Path, zf: zipfile.ZipFile) -> list[tuple[zipfile.ZipInfo, list[str], bool]]:
    """Check every member's metadata; return (info, parts, is_dir) for each.  Writes nothing."""
    infos = zf.infolist()
    if len(infos) > MAX_MEMBERS:
        raise ArchiveError(f"{path}: {len(infos)} members (at most {MAX_MEMBERS})")
    plan = []
    seen: dict[tuple[str, ...], bool] = {}
    total = 0
    for info in infos:
        parts = _member_parts(path, info.filename)
        shown = "/".join(parts)[:120]
        if not parts:  # "", ".", "./": names no place to put anything
            continue
        mode = info.external_attr >> 16
        kind = stat.S_IFMT(mode)
        if stat.S_ISLNK(mode):
            raise ArchiveError(f"{path}: member {shown!r} is a symbolic link (links are never unpacked)")
        is_dir = info.filename.endswith(("/", "\\")) or stat.S_ISDIR(mode)
        if kind and not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
            raise ArchiveError(f"{path}: member {shown!r} is not a regular file or folder (mode {oct(mode)})")
        if info.flag_bits & 0x1:
            raise ArchiveError(f"{path}: member {shown!r} is encrypted (encrypted archives are refused)")
        if not is_dir and info.compress_type not in _SUPPORTED:
            raise ArchiveError(f"{path}: member {shown!r}: compression method {info.compress_type} refused "
                               "(only stored and deflated members are unpacked)")
        key = tuple(parts)
        if key in seen and not (is_dir and seen[key]):
            raise ArchiveError(f"{path}: member {shown!r} appears twice")
        for i in range(1, len(parts)):
            if seen.get(tuple(parts[:i])) is False:
                raise ArchiveError(f"{path}: member {shown!r}: {'/'.join(parts[:i])} is a file, not a folder")
        if is_dir and seen.get(key) is False:
            raise ArchiveError(f"{path}: member {shown!r}: a file and a folder of that name")
        seen[key] = is_dir
        if not is_dir:
            if info.file_size > MAX_MEMBER_BYTES:
                raise ArchiveError(f"{path}: member {shown!r} declares {info.file_size:,} bytes "
                                   f"(at most {MAX_MEMBER_BYTES:,}): refused as a zip bomb")
            total += info.file_size
            if total > MAX_TOTAL_BYTES:
                raise ArchiveError(f"{path}: members declare more than {MAX_TOTAL_BYTES:,} bytes "
                                   f"uncompressed: refused as a zip bomb")
        plan.append((info, parts, is_dir))
    # a file whose name is also a folder's (a later member's parent), in either order
    folders = {key[:i] for key in seen for i in range(1, len(key))}
    for key, is_dir in seen.items():
        if not is_dir and key in folders:
            raise ArchiveError(f"{path}: {'/'.join(key)} is both a file and a folder")
    return plan


def extract_zip(path: str | Path, dest: str | Path) -> None:
    """Unpack the zip ``path`` into the existing empty folder ``dest`` under the limits above.

    Raises ArchiveError (one line) on anything refused; ``dest`` may then hold a partial tree (the
    caller removes it: ``unpacked`` does).

    Example Input: ``extract_zip("submission.zip", tmp)``
    Output: ``None``; ``tmp/README.txt``, ``tmp/code/...``, ``tmp/results/...`` exist
    """
    path = Path(path)
    root = Path(dest).resolve()
    try:
        size = path.stat().st_size
        if size > MAX_ZIP_BYTES:
            raise ArchiveError(f"{path}: the archive is {size:,} bytes (at most {MAX_ZIP_BYTES:,})")
        count = _declared_member_count(path)
    except OSError as exc:
        raise ArchiveError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except struct.error:
        raise ArchiveError(f"{path}: corrupt or truncated archive (end records)") from None
    if count > MAX_MEMBERS:
        raise ArchiveError(f"{path}: {count:,} members declared (at most {MAX_MEMBERS})")
    try:
        with zipfile.ZipFile(path) as zf:
            plan = _plan(path, zf)
            declared = sum(info.file_size for info, _, d in plan if not d)
            free = shutil.disk_usage(root).free
            if declared + 16 * 2**20 > free:
                raise ArchiveError(f"{path}: {declared:,} bytes to unpack but only {free:,} free in {root}")
            written_total = 0
            for info, parts, is_dir in plan:
                target = root.joinpath(*parts)
                if is_dir:
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                if not target.parent.resolve().is_relative_to(root):  # cannot happen: no links exist
                    raise ArchiveError(f"{path}: member {'/'.join(parts)!r} would land outside the folder")
                flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
                fd = os.open(target, flags, 0o600)
                written = 0
                with os.fdopen(fd, "wb") as out, zf.open(info) as src:
                    while True:
                        chunk = src.read(_CHUNK)
                        if not chunk:
                            break
                        written += len(chunk)
                        written_total += len(chunk)
                        if written > info.file_size or written_total > MAX_TOTAL_BYTES:
                            raise ArchiveError(f"{path}: member {'/'.join(parts)!r} inflates beyond its "
                                               f"declared {info.file_size:,} bytes: refused as a zip bomb")
                        out.write(chunk)
                if written != info.file_size:
                    raise ArchiveError(f"{path}: member {'/'.join(parts)!r}: {written:,} bytes instead of "
                                       f"the declared {info.file_size:,} (corrupt archive)")
    except ArchiveError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, struct.error) as exc:
        raise ArchiveError(f"{path}: corrupt or truncated archive ({exc})") from None
    except (NotImplementedError, RuntimeError) as exc:  # unsupported feature, password required
        raise ArchiveError(f"{path}: cannot unpack ({exc})") from None
    except OSError as exc:
        raise ArchiveError(f"{path}: cannot unpack: {exc.strerror or exc}") from None
    except ValueError as exc:  # zipfile's complaints about odd headers (e.g. negative offsets)
        raise ArchiveError(f"{path}: corrupt archive ({exc})") from None


@contextlib.contextmanager
def unpacked(path: str | Path) -> Iterator[Path]:
    """Context manager: ``path`` unpacked into a fresh temporary folder, removed on leaving.

    Example Input: ``with unpacked("sub.zip") as root: ...``
    Output: ``root`` is the temporary folder holding the members
    """
    tmp = tempfile.mkdtemp(prefix="youbot-grade-")
    try:
        extract_zip(path, tmp)
        yield Path(tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
