"""Byte transports under a :class:`~navlab.msp.link.DroneLink`, chosen by URI scheme.

``tcp://host:port`` (or just ``host[:port]``; port 23 by default, as a Pluto's
ESP8266 bridge listens) opens a non-blocking TCP socket with ``TCP_NODELAY``, a small
send buffer and ``TCP_USER_TIMEOUT``. Reading and writing never share a timeout:
:meth:`Transport.recv` waits for readability with its own timeout, and
:meth:`Transport.send` takes what the socket accepts now and never blocks, so the
caller keeps the rest of a frame and completes it first (frames are never torn).
:meth:`Transport.abort` resets the connection (``SO_LINGER`` 0): bytes still queued in
the kernel are discarded instead of being delivered when a stalled path returns. Betaflight and
INAV software-in-the-loop builds listen on TCP 5761. Transports are plain objects
behind the :class:`Transport` protocol, so tests and other runtimes can inject
their own (cflib's ``crtp`` drivers are the model).
"""

from __future__ import annotations

import contextlib
import select
import socket
import struct
from dataclasses import dataclass
from typing import Final, Protocol
from urllib.parse import urlsplit

from navlab.msp.errors import LinkUnreachableError

__all__ = ["DEFAULT_PORT", "DroneAddress", "TcpTransport", "Transport", "parse_address"]

DEFAULT_PORT: Final = 23


class Transport(Protocol):
    """A connected byte stream to one drone."""

    def send(self, data: bytes) -> int:
        """Send what the connection takes now, without blocking; returns the byte count.

        Raises :class:`OSError` if the connection is gone.
        """
        ...

    def recv(self, timeout_s: float) -> bytes:
        """Bytes received within ``timeout_s`` (``b""`` if none); raises on a closed peer."""
        ...

    def close(self) -> None:
        """Close the connection, delivering what is queued (idempotent)."""
        ...

    def abort(self) -> None:
        """Reset the connection, discarding what is queued (idempotent)."""
        ...


@dataclass(frozen=True, slots=True)
class DroneAddress:
    """Where a drone is reached: ``scheme://host:port``."""

    host: str
    port: int = DEFAULT_PORT
    scheme: str = "tcp"

    def __str__(self) -> str:
        return f"{self.scheme}://{self.host}:{self.port}"


def parse_address(text: str, *, default_port: int = DEFAULT_PORT) -> DroneAddress:
    """Parse ``tcp://host:port``, ``host:port`` or ``host`` into a :class:`DroneAddress`.

    Raises
    ------
    LinkUnreachableError
        If the text is not such an address (an :class:`~navlab.errors.InputError`).

    Examples
    --------
    >>> parse_address("192.168.4.1")
    DroneAddress(host='192.168.4.1', port=23, scheme='tcp')
    >>> str(parse_address("tcp://127.0.0.1:5761"))
    'tcp://127.0.0.1:5761'
    """
    raw = text.strip()
    if not raw:
        raise LinkUnreachableError(
            "drone address is empty; expected HOST[:PORT] or tcp://HOST:PORT"
        )
    url = raw if "://" in raw else f"tcp://{raw}"
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError as err:
        raise LinkUnreachableError(f"bad drone address {text!r}: {err}") from err
    if parts.scheme != "tcp":
        raise LinkUnreachableError(
            f"bad drone address {text!r}: scheme {parts.scheme!r} is not supported (use tcp://)"
        )
    if not parts.hostname or parts.path not in ("", "/"):
        raise LinkUnreachableError(f"bad drone address {text!r}: expected HOST[:PORT]")
    return DroneAddress(host=parts.hostname, port=default_port if port is None else port)


class TcpTransport:
    """A TCP connection with Nagle's algorithm off (one MSP frame = one small segment).

    Use :meth:`connect` to open one.
    """

    def __init__(self, sock: socket.socket, address: DroneAddress) -> None:
        self._sock = sock
        self.address = address

    @classmethod
    def connect(
        cls,
        address: DroneAddress,
        timeout_s: float,
        *,
        send_buffer_bytes: int = 0,
        user_timeout_s: float = 0.0,
    ) -> TcpTransport:
        """Connect within ``timeout_s`` seconds.

        Parameters
        ----------
        send_buffer_bytes : int
            ``SO_SNDBUF`` in bytes (0: the system default).
        user_timeout_s : float
            ``TCP_USER_TIMEOUT`` in s where the platform has it (0: the system default).

        Raises
        ------
        LinkUnreachableError
            Refused, unreachable, unknown host or timed out; the message names the address.
        """
        try:
            sock = socket.create_connection((address.host, address.port), timeout=timeout_s)
        except TimeoutError as err:
            raise LinkUnreachableError(
                f"no answer from drone at {address} within {timeout_s:g} s"
            ) from err
        except ConnectionRefusedError as err:
            raise LinkUnreachableError(
                f"connection refused by {address}: nothing listens on port {address.port}"
            ) from err
        except OSError as err:
            raise LinkUnreachableError(
                f"cannot reach drone at {address}: {err.strerror or err}"
            ) from err
        try:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_KEEPALIVE, 1)
            if send_buffer_bytes > 0:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, send_buffer_bytes)
            user_timeout = getattr(socket, "TCP_USER_TIMEOUT", None)
            if user_timeout is not None and user_timeout_s > 0.0:
                sock.setsockopt(socket.IPPROTO_TCP, user_timeout, round(user_timeout_s * 1e3))
            sock.setblocking(False)
        except OSError as err:
            sock.close()
            raise LinkUnreachableError(f"cannot set up the connection to {address}: {err}") from err
        return cls(sock, address)

    def send(self, data: bytes) -> int:
        """Send what the socket takes now (0 when its buffer is full); never blocks."""
        if not data:
            return 0
        try:
            return self._sock.send(data)
        except (BlockingIOError, InterruptedError):
            return 0

    def recv(self, timeout_s: float) -> bytes:
        """Receive what arrives within ``timeout_s``; raises ConnectionError on EOF."""
        try:
            readable, _, _ = select.select([self._sock], [], [], max(timeout_s, 0.0))
        except ValueError as err:  # closed by another thread meanwhile
            raise ConnectionAbortedError(f"connection to {self.address} was closed") from err
        if not readable:
            return b""
        try:
            data = self._sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return b""
        if not data:
            raise ConnectionResetError(f"drone at {self.address} closed the connection")
        return data

    def close(self) -> None:
        """Close the socket; queued bytes are still delivered."""
        with contextlib.suppress(OSError):
            self._sock.shutdown(socket.SHUT_RDWR)
        self._sock.close()

    def abort(self) -> None:
        """Reset the connection (RST): queued bytes are discarded, never delivered."""
        with contextlib.suppress(OSError):
            self._sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        self._sock.close()
