"""Run a call in a child process, so that an engine which ends the process on an internal error cannot end ours.

ODE's fatal errors do not return: ``dError`` calls ``exit(1)`` and ``dDebug`` calls ``abort()``, after
any handler.  ``call_in_child(fn, *args)`` forks, runs ``fn`` in the child, and sends its return value
(or its exception) back through a pipe, pickled.  A child that dies instead raises ``EngineCrashed``
here, with the last words the engine's handler gave ``report_fatal`` and the child's exit status.

Where ``os.fork`` does not exist (Windows) the call runs in this process.
"""

from __future__ import annotations

import faulthandler
import os
import pickle
import signal
import struct
import sys
from collections.abc import Callable
from typing import Any, TypeVar

__all__ = ["EngineCrashed", "call_in_child", "in_child", "report_fatal"]

T = TypeVar("T")

_OK, _RAISED, _FATAL = b"O", b"E", b"F"
_pipe: int | None = None  # in a child of call_in_child: the write end of its pipe


class EngineCrashed(RuntimeError):
    """A physics engine ended the child process it ran in (``str()`` says why, in one line)."""


def in_child() -> bool:
    """True inside a child of ``call_in_child`` (a nested call then runs directly)."""
    return _pipe is not None


def _send(fd: int, kind: bytes, payload: bytes) -> None:
    data = kind + struct.pack("<Q", len(payload)) + payload
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def report_fatal(text: str) -> None:
    """The engine's last words before it ends the process: sent to the parent (or to stderr outside a child)."""
    if _pipe is not None:
        try:
            _send(_pipe, _FATAL, text.encode("utf-8", "replace"))
            return
        except OSError:
            pass
    try:
        os.write(2, (text + "\n").encode("utf-8", "replace"))
    except OSError:
        pass


def _read_all(fd: int) -> bytes:
    chunks = []
    while True:
        chunk = os.read(fd, 1 << 20)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)


def _frames(data: bytes) -> list[tuple[bytes, bytes]]:
    out, i = [], 0
    while i + 9 <= len(data):
        kind, (n,) = data[i:i + 1], struct.unpack("<Q", data[i + 1:i + 9])
        out.append((kind, data[i + 9:i + 9 + n]))
        i += 9 + n
    return out


def call_in_child(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """``fn(*args, **kwargs)``, computed in a forked child process; its exception is raised here.

    Raises ``EngineCrashed`` if the child ends without an answer (an engine's ``exit`` or ``abort``).
    The arguments reach the child by the fork itself; the result comes back pickled.
    """
    global _pipe
    if not hasattr(os, "fork") or in_child():
        return fn(*args, **kwargs)
    read_end, write_end = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # the child: answer once, then leave without running the parent's clean-ups
        status = 0
        try:
            os.close(read_end)
            _pipe = write_end
            if faulthandler.is_enabled():  # an abort here is reported by the parent, not dumped twice
                faulthandler.disable()
            try:
                value = fn(*args, **kwargs)
                kind, payload = _OK, pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
            except BaseException as exc:  # noqa: BLE001 - every exception goes back to the caller
                try:
                    kind, payload = _RAISED, pickle.dumps(exc, protocol=pickle.HIGHEST_PROTOCOL)
                except Exception:  # noqa: BLE001 - an exception that does not pickle
                    kind, payload = _RAISED, pickle.dumps(RuntimeError(f"{type(exc).__name__}: {exc}"))
            _send(write_end, kind, payload)
        except BaseException:  # noqa: BLE001
            status = 3
        finally:
            try:
                sys.stdout.flush()
                sys.stderr.flush()
            finally:
                os._exit(status)
    os.close(write_end)
    try:
        data = _read_all(read_end)
    except BaseException:  # interrupted here (Ctrl-C): the child is not left running
        os.kill(pid, signal.SIGKILL)
        raise
    finally:
        os.close(read_end)
        _, wait_status = os.waitpid(pid, 0)
    frames = _frames(data)
    for kind, payload in frames:
        if kind == _OK:
            return pickle.loads(payload)  # noqa: S301 - our own child's answer
        if kind == _RAISED:
            raise pickle.loads(payload)  # noqa: S301
    last = next((p.decode("utf-8", "replace") for k, p in reversed(frames) if k == _FATAL), "")
    if os.WIFSIGNALED(wait_status):
        how = f"signal {os.WTERMSIG(wait_status)}"
    else:
        how = f"exit status {os.WEXITSTATUS(wait_status)}"
    raise EngineCrashed(f"{last or 'the engine ended its process without a message'} ({how})")
