"""The error plot drawn in a second process while ``run`` plans, simulates and checks.

Importing matplotlib costs ~0.65 s of CPU, about half of a ``run``; planning, simulating and
checking cost ~0.35 s and need no matplotlib.  So ``run`` forks once its inputs are valid: the child
imports ``plot`` (and with it matplotlib) while the parent works, then draws the plot from the
``PlotData`` the parent sends and sends the two files back.  On two cores a run then takes about
as long as the import and the plot alone, and no more CPU than in one process (a little less: the
child, which holds matplotlib, skips Python's teardown).

Only where it pays and is safe: on Linux (``os.fork``; macOS discourages a fork without exec), and
only if this process has not imported matplotlib already (a notebook, the test suite: nothing to
gain).  ``YOUBOT_CAPSTONE_PLOT_PROCESS=0`` (or ``false``, ``no``, ``off``) in the environment turns
it off.  If the child fails in any way (it raised, died or was killed, or has not answered after
``TIMEOUT``), ``plot_files`` returns None and the caller draws the plot itself, so the files, and
any error with its traceback, are those of a run without it.  The child writes no file and prints
nothing of its own; it leaves through ``os._exit``, so none of the parent's buffers or exit
handlers run twice.  Ctrl-C is the parent's to handle (the child ignores SIGINT): the parent's
``close`` stops the child.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import sys
import time
import warnings
from typing import Any

ENV = "YOUBOT_CAPSTONE_PLOT_PROCESS"
TIMEOUT = 300.0  # [s] for the reply; a first run may build matplotlib's font cache (seconds)


class PlotProcess:
    """A forked process that draws one error plot: ``start()``, later ``plot_files(data)``, and
    ``close()`` in any case (also a context manager)."""

    def __init__(self, pid: int, request_fd: int, reply_fd: int) -> None:
        self.pid: int | None = pid
        self._request: int | None = request_fd
        self._reply: int | None = reply_fd

    @classmethod
    def start(cls, *, force: bool = False) -> PlotProcess | None:
        """Fork the drawing process, or None where it would not pay (see the module docstring);
        ``force`` skips those conditions (tests), but not the need for ``os.fork``."""
        if not hasattr(os, "fork"):
            return None
        off = os.environ.get(ENV, "").strip().lower() in ("0", "false", "no", "off")
        if not force and (sys.platform != "linux" or "matplotlib" in sys.modules or off):
            return None
        for stream in (sys.stdout, sys.stderr):  # nothing buffered may be written by both processes
            try:
                stream.flush()
            except (AttributeError, OSError, ValueError):
                pass
        request_r, request_w = os.pipe()
        reply_r, reply_w = os.pipe()
        try:
            with warnings.catch_warnings():
                # Python 3.12+ warns about forking a process with threads: numpy's OpenBLAS has a pool
                # it re-creates in the child (its own fork handlers), and the child starts no thread
                warnings.filterwarnings("ignore", message=".*fork.*", category=DeprecationWarning)
                pid = os.fork()
        except OSError:
            for fd in (request_r, request_w, reply_r, reply_w):
                os.close(fd)
            return None
        if pid == 0:  # the child: never returns
            os.close(request_w)
            os.close(reply_r)
            _serve(request_r, reply_w)
        os.close(request_r)
        os.close(reply_w)
        return cls(pid, request_w, reply_r)

    def plot_files(self, data: Any) -> dict[str, bytes] | None:
        """Send ``data`` (an ``outputs.PlotData``), wait for the child's ``plot.plot_files(data)``
        and stop the child; None if it failed."""
        try:
            if self._request is None or self._reply is None:
                return None
            deadline = time.monotonic() + TIMEOUT
            sent = self._send(pickle.dumps(data, protocol=pickle.HIGHEST_PROTOCOL), deadline)
            reply = self._read_reply(deadline) if sent else None
            files = pickle.loads(reply) if reply else None
        except (OSError, EOFError, pickle.PickleError, ValueError, TypeError, AttributeError):
            files = None
        finally:
            self.close()
        if not isinstance(files, dict) or not all(isinstance(v, bytes) and v for v in files.values()):
            return None
        return files

    def _send(self, request: bytes, deadline: float) -> bool:
        """Write the request (larger than a pipe holds: the child reads it once its import is done)
        and close the pipe, which tells the child it is complete; False at the deadline."""
        fd, self._request = self._request, None
        try:
            os.set_blocking(fd, False)
            view = memoryview(request)
            while view:
                if not _ready(fd, select.POLLOUT, deadline):
                    return False
                try:
                    view = view[os.write(fd, view):]
                except BlockingIOError:
                    pass
            return True
        finally:
            os.close(fd)

    def _read_reply(self, deadline: float) -> bytes | None:
        """Everything the child writes until it closes the pipe; None at the deadline."""
        chunks = []
        while _ready(self._reply, select.POLLIN, deadline):  # (POLLHUP at the end too: then b"")
            chunk = os.read(self._reply, 1 << 20)
            if not chunk:
                return b"".join(chunks)
            chunks.append(chunk)
        return None

    def close(self) -> None:
        """Close the pipes, stop the child if it still runs, and reap it.  Safe to call twice."""
        for name in ("_request", "_reply"):
            fd = getattr(self, name)
            if fd is not None:
                setattr(self, name, None)
                try:
                    os.close(fd)
                except OSError:
                    pass
        if self.pid is not None:
            pid, self.pid = self.pid, None
            try:
                os.kill(pid, signal.SIGKILL)  # done or not: it has nothing left to say
            except ProcessLookupError:
                pass
            try:
                os.waitpid(pid, 0)
            except ChildProcessError:
                pass

    def __enter__(self) -> PlotProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _ready(fd: int, event: int, deadline: float) -> bool:
    """Wait until ``fd`` is ready for ``event`` (or hung up); False at the ``time.monotonic`` deadline.
    (poll, not select.select: that refuses descriptors above 1023.)"""
    poller = select.poll()
    poller.register(fd, event)
    while (left := deadline - time.monotonic()) > 0.0:
        if poller.poll(left * 1000.0):
            return True
    return False


def _serve(request_fd: int, reply_fd: int) -> None:
    """The child: import the plot module, read one request, draw, answer, exit."""
    status = 1
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        from .plot import plot_files

        with os.fdopen(request_fd, "rb") as f:
            request = f.read()
        if request:  # empty: the parent stopped before it had a plot to ask for
            files = plot_files(pickle.loads(request))
            with os.fdopen(reply_fd, "wb") as f:
                f.write(pickle.dumps(files, protocol=pickle.HIGHEST_PROTOCOL))
            status = 0
    except BaseException:  # the parent draws the plot itself, and reports any error as usual
        pass
    finally:
        os._exit(status)
