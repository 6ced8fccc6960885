"""Reaching a Dask scheduler: the address parsed before anything connects, the scheduler's handshake
read with a deadline, then a ``distributed.Client``; every failure is one line (``SchedulerError``).

``sweep --scheduler`` and ``grade --scheduler`` both connect through here, so neither imports the other.
The ``cluster`` extra (dask distributed) is imported only when a client is made.
"""

from __future__ import annotations

import re
import socket
import struct
import time
from typing import Any

__all__ = ["SchedulerError", "CLUSTER_HINT", "CONNECT_TIMEOUT", "parse_address", "probe", "connect"]

CLUSTER_HINT = 'sweeps on a Dask cluster need the cluster extra: pip install -e ".[cluster]"'
#: Seconds to wait for a Dask scheduler before giving up: the TCP connection and the scheduler's
#: handshake together (``probe``), then the client's registration again at most this long, so an
#: address that never answers ends within 2 × 5 s.
CONNECT_TIMEOUT = 5.0
#: The longest scheduler address [characters] (a host name has at most 253).
MAX_ADDRESS = 300
#: The schemes a scheduler address may have: tcp:// only (tls:// needs certificates, ucx:// a
#: package this project does not install).
SCHEMES = ("tcp",)
#: The Dask scheduler's default port, when the address names none.
DASK_PORT = 8786
#: The largest handshake a scheduler sends [bytes] (it is a small dict, ~100 bytes).
MAX_HANDSHAKE = 1 << 16


class SchedulerError(RuntimeError):
    """The Dask scheduler cannot be reached or used; ``str()`` is one line naming its address."""


_HOST = re.compile(r"[A-Za-z0-9]([A-Za-z0-9.-]*[A-Za-z0-9])?|\[[0-9A-Fa-f:.]+\]")


def parse_address(address: str) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of a scheduler address (``tcp://host:port``, ``host:port``, ``tcp://host``),
    or ``SchedulerError`` naming what is wrong — before anything connects.

    Example Input: ``parse_address("tcp://127.0.0.1:8786")``
    Output: ``('tcp', '127.0.0.1', 8786)``
    """
    from .errors import safe_text

    shown = safe_text(address, limit=80)
    if len(address) > MAX_ADDRESS:
        raise SchedulerError(f"--scheduler: the address is {len(address):,} characters long: more than {MAX_ADDRESS}")
    if not address.strip():
        raise SchedulerError("--scheduler: the address is empty (e.g. tcp://scheduler-host:8786)")
    scheme, sep, rest = address.partition("://")
    if not sep:
        scheme, rest = "tcp", address
    if scheme not in SCHEMES:
        raise SchedulerError(f"--scheduler: {shown}: the protocol {safe_text(scheme, limit=20)}:// is not supported "
                             f"(only {', '.join(s + '://' for s in SCHEMES)})")
    host, port_text = rest, ""
    if rest.startswith("["):  # [IPv6]:port
        close = rest.find("]")
        host, port_text = rest[: close + 1], rest[close + 1 :].removeprefix(":")
        if close < 0 or (rest[close + 1 :] and not rest[close + 1 :].startswith(":")):
            raise SchedulerError(f"--scheduler: {shown}: not tcp://host:port")
    elif ":" in rest:
        host, _, port_text = rest.rpartition(":")
    if not host or not _HOST.fullmatch(host) or len(host) > 253:
        raise SchedulerError(f"--scheduler: {shown}: no host name or address (e.g. tcp://scheduler-host:8786)")
    if port_text == "" and ":" not in rest.removeprefix(host):
        if not sep:  # a bare word: a typo far more often than a host name
            raise SchedulerError(f"--scheduler: {shown}: not an address (write tcp://host:port, e.g. "
                                 "tcp://scheduler-host:8786)")
        port = DASK_PORT
    elif port_text.isascii() and port_text.isdigit() and 1 <= int(port_text) <= 65535:
        port = int(port_text)
    else:
        raise SchedulerError(f"--scheduler: {shown}: the port must be a number from 1 to 65535")
    return scheme, host.strip("[]"), port


def probe(host: str, port: int, timeout: float | None = None, where: str | None = None) -> None:
    """Connect and read the scheduler's handshake (a Dask server sends one at once), all within
    ``timeout`` seconds; ``SchedulerError`` (one line) for no answer or an answer that is not Dask's.

    Dask's own client bounds the connection but not this first read: a listener that accepts and
    never answers (or answers HTTP, or one byte a second) would hold it forever."""
    where = where or f"tcp://{host}:{port}"
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    deadline = time.monotonic() + timeout

    def left() -> float:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise TimeoutError
        return remaining

    def read(sock: socket.socket, n: int) -> bytes:
        data = b""
        while len(data) < n:
            sock.settimeout(left())
            chunk = sock.recv(n - len(data))
            if not chunk:
                raise SchedulerError(f"--scheduler: {where} closed the connection: not a Dask scheduler")
            data += chunk
        return data

    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            size = struct.unpack("<Q", read(sock, 8))[0]
            if not 16 <= size <= MAX_HANDSHAKE:
                raise SchedulerError(f"--scheduler: {where} answered, but not as a Dask scheduler does")
            body = read(sock, size)
            try:
                from distributed.protocol.core import loads
                from distributed.protocol.utils import unpack_frames

                info = loads(unpack_frames(body), deserialize=False)
            except Exception:
                info = None
            if not isinstance(info, dict) or "compression" not in info:
                raise SchedulerError(f"--scheduler: {where} answered, but not as a Dask scheduler does")
    except TimeoutError:
        raise SchedulerError(f"--scheduler: no answer from a Dask scheduler at {where} within {timeout:g} s") \
            from None
    except OSError as exc:
        raise SchedulerError(f"--scheduler: cannot reach the Dask scheduler at {where} "
                             f"({exc.strerror or type(exc).__name__})") from None


def connect(address: str, timeout: float | None = None) -> Any:
    """A ``dask.distributed.Client`` on ``address`` (``tcp://host:port``), or ``SchedulerError``.

    The address is parsed first (``parse_address``), the scheduler's handshake read with a deadline
    (``probe``), and only then is the client made: every failure is one line within 2 × ``timeout``.
    """
    timeout = CONNECT_TIMEOUT if timeout is None else timeout
    scheme, host, port = parse_address(address)
    try:
        from distributed import Client
    except ImportError:
        raise SchedulerError(CLUSTER_HINT) from None
    url = f"{scheme}://{f'[{host}]' if ':' in host else host}:{port}"
    probe(host, port, timeout, url)
    try:
        return Client(url, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError, TypeError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise SchedulerError(f"--scheduler: cannot reach the Dask scheduler at {url} "
                             f"within {timeout:g} s ({reason[:120]})") from None
