"""A hostile loopback TCP proxy between an MSP client and a drone (real or virtual).

:class:`FaultProxy` listens on a free 127.0.0.1 port and forwards every connection to
``target``. One thread runs every socket through :mod:`selectors` and a heap of timed
deliveries. Traffic is cut into MSP frames by the proxy's own splitter (written here,
independent of :mod:`navlab.msp`), and faults apply per frame:

- :meth:`FaultProxy.stall` / :meth:`FaultProxy.resume`: the path goes silent. Nothing
  is delivered in either direction; what the ends send meanwhile is *held*, as a
  sender's TCP holds unacknowledged segments, up to ``hold_bytes`` per direction
  (then the proxy stops reading, so the sender's socket buffer fills as it would).
  On resume the held frames are delivered in order, unless the sender reset its
  connection meanwhile (an abortive close discards what its TCP still held; a
  graceful close does not).
- ``delay_s`` / ``jitter_s``: each frame is delivered ``delay_s + U(0, jitter_s)``
  after it arrived, in order (TCP never reorders a stream).
- ``drop``, ``duplicate``, ``reorder``: probabilities per frame (what a broken bridge
  between Wi-Fi and the flight controller's UART could do).
- :meth:`FaultProxy.reset`: reset every connection (RST both ways).
- :meth:`FaultProxy.inject`: bytes written to the clients as if the drone sent them.

Every frame delivered to the drone is recorded (:attr:`FaultProxy.delivered`) with its
time, connection number, command and payload, so tests can count stale RC frames.
"""

from __future__ import annotations

import contextlib
import heapq
import itertools
import random
import selectors
import socket
import struct
import threading
import time
from dataclasses import dataclass, field
from types import TracebackType
from typing import Self

__all__ = ["Delivered", "FaultProxy", "split_frames"]

SET_RAW_RC = 200
SET_COMMAND = 217


def split_frames(buf: bytearray) -> list[bytes]:
    """Cut complete MSP v1/v2 frames (and non-MSP bytes) off the front of ``buf``.

    Returns the pieces in order; an incomplete frame stays in ``buf``.
    """
    out: list[bytes] = []
    while buf:
        start = buf.find(b"$")
        if start < 0:
            out.append(bytes(buf))
            buf.clear()
            break
        if start > 0:
            out.append(bytes(buf[:start]))
            del buf[:start]
            continue
        if len(buf) < 3:
            break
        proto, direction = buf[1], buf[2]
        if proto == ord("M") and direction in b"<>!":
            if len(buf) < 5:
                break
            total = 6 + buf[3]
        elif proto == ord("X") and direction in b"<>!":
            if len(buf) < 8:
                break
            size = struct.unpack_from("<H", buf, 6)[0]
            total = 9 + size
        else:
            out.append(b"$")
            del buf[:1]
            continue
        if len(buf) < total:
            break
        out.append(bytes(buf[:total]))
        del buf[:total]
    return out


@dataclass(frozen=True, slots=True)
class Delivered:
    """One frame the proxy delivered to the drone.

    Attributes
    ----------
    t_s : float
        ``time.monotonic()`` when it was written to the drone's socket, s.
    conn : int
        Connection number (0, 1, ... in the order clients connected).
    cmd : int or None
        MSP v1 command id (None for non-MSP bytes).
    payload : bytes
    """

    t_s: float
    conn: int
    cmd: int | None
    payload: bytes


@dataclass(eq=False)
class _Direction:
    src: socket.socket
    dst: socket.socket
    upstream: bool
    buf: bytearray = field(default_factory=bytearray)
    held: list[bytes] = field(default_factory=list)
    held_bytes: int = 0
    out: bytearray = field(default_factory=bytearray)
    last_due: float = 0.0
    eof: bool = False
    in_flight: int = 0


@dataclass(eq=False)
class _Conn:
    number: int
    client: socket.socket
    server: socket.socket
    up: _Direction
    down: _Direction
    closed: bool = False


class FaultProxy:
    """A loopback TCP proxy with faults you switch on and off while it runs.

    Parameters
    ----------
    target : tuple of (str, int)
        Where the drone listens.
    seed : int
        Seed of the fault dice.
    hold_bytes : int
        Bytes a stalled path holds per direction before the proxy stops reading.
    """

    def __init__(self, target: tuple[str, int], *, seed: int = 0, hold_bytes: int = 8192) -> None:
        self.target = target
        self.hold_bytes = hold_bytes
        self.delay_s = 0.0
        self.jitter_s = 0.0
        self.drop = 0.0
        self.duplicate = 0.0
        self.reorder = 0.0
        self.delivered: list[Delivered] = []
        self.connections = 0
        self.resets_seen = 0
        self._rng = random.Random(seed)
        self._lock = threading.Lock()
        self._stalled = False
        self._stop = threading.Event()
        self._listener = socket.socket()
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listener.bind(("127.0.0.1", 0))
        self._listener.listen(8)
        self._listener.setblocking(False)
        self.port: int = self._listener.getsockname()[1]
        self._sel = selectors.DefaultSelector()
        self._conns: list[_Conn] = []
        self._heap: list[tuple[float, int, _Direction, bytes]] = []
        self._tie = itertools.count()
        self._pending_reset = False
        self._inject: list[bytes] = []
        self._thread = threading.Thread(target=self._run, name="fault-proxy", daemon=True)

    @property
    def address(self) -> str:
        """``127.0.0.1:PORT`` for :class:`~navlab.msp.DroneLink`."""
        return f"127.0.0.1:{self.port}"

    # -- control ----------------------------------------------------------------------
    def start(self) -> Self:
        """Start forwarding."""
        self._sel.register(self._listener, selectors.EVENT_READ, None)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop and close every socket."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        for conn in self._conns:
            self._close(conn, abortive=True)
        self._listener.close()
        self._sel.close()

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def stall(self) -> None:
        """The path goes silent (both directions)."""
        with self._lock:
            self._stalled = True

    def resume(self) -> None:
        """The path comes back: held frames of live connections are delivered."""
        with self._lock:
            self._stalled = False

    def reset(self) -> None:
        """Reset every open connection, both ways."""
        with self._lock:
            self._pending_reset = True

    def inject(self, data: bytes) -> None:
        """Deliver ``data`` to every connected client as if the drone had sent it."""
        with self._lock:
            self._inject.append(data)

    def rc_frames(self, *, conn: int | None = None, after_s: float = -1.0) -> list[Delivered]:
        """SET_RAW_RC frames delivered to the drone (optionally of one connection, after a time)."""
        with self._lock:
            return [
                d
                for d in self.delivered
                if d.cmd == SET_RAW_RC and d.t_s > after_s and (conn is None or d.conn == conn)
            ]

    def set_commands(self, command: int) -> list[Delivered]:
        """MSP_SET_COMMAND frames of one Pluto command (1 take-off, 2 land) delivered."""
        with self._lock:
            return [
                d
                for d in self.delivered
                if d.cmd == SET_COMMAND and d.payload[:1] == bytes((command,))
            ]

    # -- the loop ---------------------------------------------------------------------
    def _run(self) -> None:
        was_stalled = False
        while not self._stop.is_set():
            now = time.monotonic()
            wait = 0.005
            if self._heap:
                wait = min(wait, max(self._heap[0][0] - now, 0.0))
            for key, _ in self._sel.select(wait):
                if key.data is None:
                    self._accept()
                else:
                    conn, direction = key.data
                    self._read(conn, direction)
            with self._lock:
                stalled = self._stalled
                reset, self._pending_reset = self._pending_reset, False
                inject, self._inject = self._inject, []
            if reset:
                for conn in self._conns:
                    if not conn.closed:
                        self._close(conn, abortive=True)
            for data in inject:
                for conn in self._conns:
                    if not conn.closed:
                        conn.down.out += data
            if not stalled:
                if was_stalled:
                    self._notice_resets()  # a reset sent during the stall discards its held bytes
                self._release_held()
                self._deliver_due(time.monotonic())
            was_stalled = stalled
            self._flush()

    def _notice_resets(self) -> None:
        """Read every connection once, without waiting, so resets already sent are seen."""
        for key, _ in self._sel.select(0):
            if key.data is not None:
                conn, direction = key.data
                self._read(conn, direction)

    def _accept(self) -> None:
        try:
            client, _ = self._listener.accept()
        except OSError:
            return
        try:
            server = socket.create_connection(self.target, timeout=1.0)
        except OSError:
            client.close()
            return
        for sock in (client, server):
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn = _Conn(
            self.connections,
            client,
            server,
            _Direction(client, server, upstream=True),
            _Direction(server, client, upstream=False),
        )
        self.connections += 1
        self._conns.append(conn)
        self._sel.register(client, selectors.EVENT_READ, (conn, conn.up))
        self._sel.register(server, selectors.EVENT_READ, (conn, conn.down))

    def _read(self, conn: _Conn, d: _Direction) -> None:
        if conn.closed:
            return
        try:
            data = d.src.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:  # reset by that end: what its TCP still held is gone
            self.resets_seen += 1
            self._close(conn, abortive=True)
            return
        if not data:
            d.eof = True
            with contextlib.suppress(KeyError, ValueError):
                self._sel.unregister(d.src)
            self._maybe_finish(conn)
            return
        d.buf += data
        with self._lock:
            stalled = self._stalled
        for piece in split_frames(d.buf):
            if stalled:
                d.held.append(piece)
                d.held_bytes += len(piece)
            else:
                self._schedule(d, piece)
        if stalled and d.held_bytes >= self.hold_bytes:
            with contextlib.suppress(KeyError, ValueError):
                self._sel.unregister(d.src)  # the path is full: the sender's buffer fills

    def _release_held(self) -> None:
        for conn in self._conns:
            if conn.closed:
                continue
            for d in (conn.up, conn.down):
                if d.held:
                    held, d.held, d.held_bytes = d.held, [], 0
                    for piece in held:
                        self._schedule(d, piece)
                    if not d.eof:
                        with contextlib.suppress(KeyError, ValueError):
                            self._sel.register(d.src, selectors.EVENT_READ, (conn, d))

    def _schedule(self, d: _Direction, piece: bytes) -> None:
        rng = self._rng
        if piece.startswith(b"$") and rng.random() < self.drop:
            return
        copies = 2 if piece.startswith(b"$") and rng.random() < self.duplicate else 1
        due = time.monotonic() + self.delay_s + (rng.uniform(0.0, self.jitter_s))
        due = max(due, d.last_due)
        if piece.startswith(b"$") and rng.random() < self.reorder and self._heap:
            due = d.last_due - 1e-4  # ahead of the frame before it
        else:
            d.last_due = due
        for _ in range(copies):
            heapq.heappush(self._heap, (due, next(self._tie), d, piece))
            d.in_flight += 1

    def _deliver_due(self, now: float) -> None:
        while self._heap and self._heap[0][0] <= now:
            _, _, d, piece = heapq.heappop(self._heap)
            d.in_flight -= 1
            d.out += piece

    def _flush(self) -> None:
        for conn in self._conns:
            if conn.closed:
                continue
            for d in (conn.up, conn.down):
                if not d.out:
                    continue
                try:
                    sent = d.dst.send(d.out)
                except (BlockingIOError, InterruptedError):
                    continue
                except OSError:
                    self._close(conn, abortive=True)
                    break
                if d.upstream:
                    self._record(conn, bytes(d.out[:sent]))
                del d.out[:sent]
            else:
                self._maybe_finish(conn)

    def _record(self, conn: _Conn, data: bytes) -> None:
        t = time.monotonic()
        rows = []
        for piece in split_frames(bytearray(data)):
            if piece.startswith(b"$M") and len(piece) >= 6:
                rows.append(Delivered(t, conn.number, piece[4], piece[5 : 5 + piece[3]]))
            else:
                rows.append(Delivered(t, conn.number, None, piece))
        with self._lock:
            self.delivered.extend(rows)

    def _maybe_finish(self, conn: _Conn) -> None:
        """Half-close a direction whose source ended once all it sent has been delivered."""
        for d in (conn.up, conn.down):
            if d.eof and not d.held and not d.in_flight and not d.out and not conn.closed:
                with contextlib.suppress(OSError):
                    d.dst.shutdown(socket.SHUT_WR)
        if conn.up.eof and conn.down.eof:
            self._close(conn, abortive=False)

    def _close(self, conn: _Conn, *, abortive: bool) -> None:
        if conn.closed:
            return
        conn.closed = True
        for d in (conn.up, conn.down):
            d.held.clear()
            d.out.clear()
        for sock in (conn.client, conn.server):
            with contextlib.suppress(KeyError, ValueError):
                self._sel.unregister(sock)
            if abortive:
                with contextlib.suppress(OSError):
                    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            sock.close()
