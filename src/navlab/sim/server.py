"""Serve simulated drones over TCP: one port per drone, each a virtual Pluto.

``navlab sim serve --drones N --base-port P`` listens on ``P .. P+N-1`` (127.0.0.1 by
default) and runs the simulation in real time. One network thread multiplexes
every socket with :mod:`selectors`; one simulation thread advances the backend to
the wall clock. Both take the server's lock, so the backend itself stays
single-threaded. Any MSP client that works with a real Pluto on port 23 works
against these ports.
"""

from __future__ import annotations

import contextlib
import logging
import selectors
import socket
import threading
import time
from collections.abc import Callable, Sequence
from functools import partial
from types import TracebackType
from typing import Protocol, Self

from navlab.errors import InputError
from navlab.sim.backend import DroneBackend
from navlab.sim.virtual_pluto import PlutoIdentity, VirtualPluto
from navlab.sim.wifi_bridge import VirtualBridge

__all__ = ["DEFAULT_BASE_PORT", "PlutoServer", "SteppedBackend"]

_log = logging.getLogger(__name__)

DEFAULT_BASE_PORT = 2323


class SteppedBackend(DroneBackend, Protocol):
    """A backend the server can advance in time."""

    def run_until(self, t_s: float) -> int:
        """Advance the simulation clock to ``t_s`` (s); returns steps taken."""
        ...


class PlutoServer:
    """N virtual Plutos on TCP ports, simulated in real time.

    Parameters
    ----------
    backend : SteppedBackend
        The simulated drones (``backend.n`` ports are opened).
    host : str, optional
        Interface to bind; loopback unless you mean otherwise.
    base_port : int, optional
        First port; drone i listens on ``base_port + i``. 0 picks free ports.
    ports : sequence of int, optional
        Explicit ports, one per drone (overrides ``base_port``).
    identity : PlutoIdentity, optional
        What each drone reports (firmware variant, version, board).
    realtime : bool, optional
        Advance the simulation with the wall clock (False: the caller steps it).
    on_client : callable, optional
        Called from the network thread with (drone index, peer "host:port", connected)
        when a client connects or goes away.
    """

    def __init__(
        self,
        backend: SteppedBackend,
        *,
        host: str = "127.0.0.1",
        base_port: int = DEFAULT_BASE_PORT,
        ports: Sequence[int] | None = None,
        identity: PlutoIdentity | None = None,
        realtime: bool = True,
        on_client: Callable[[int, str, bool], None] | None = None,
    ) -> None:
        self.backend = backend
        self.on_client = on_client
        self.host = host
        if ports is not None and len(ports) != backend.n:
            raise InputError(f"ports: need {backend.n} ports, got {len(ports)}")
        self._wanted = (
            list(ports)
            if ports is not None
            else [0 if base_port == 0 else base_port + i for i in range(backend.n)]
        )
        self.identity = identity or PlutoIdentity()
        self.realtime = realtime
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self._selector: selectors.BaseSelector | None = None
        self._listeners: list[socket.socket] = []
        self._clients: dict[socket.socket, VirtualPluto] = {}
        self.bridges = [VirtualBridge() for _ in range(backend.n)]
        """Each drone's Wi-Fi bridge (``+++AT`` configuration), kept across connections."""
        self._peers: dict[socket.socket, str] = {}
        self._threads: list[threading.Thread] = []
        self.ports: list[int] = []
        self.stopped_why: str | None = None
        """Why the first server thread ended (None while all run)."""

    def start(self) -> Self:
        """Bind every port and start serving.

        Raises
        ------
        InputError
            A port is in use or the host cannot be bound (names the address).
        """
        selector = selectors.DefaultSelector()
        try:
            for i, port in enumerate(self._wanted):
                sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                try:
                    sock.bind((self.host, port))
                except OSError as err:
                    sock.close()
                    raise InputError(
                        f"cannot listen on {self.host}:{port} for drone {i}: {err.strerror or err}"
                    ) from err
                sock.listen(4)
                sock.setblocking(False)
                selector.register(sock, selectors.EVENT_READ, i)
                self._listeners.append(sock)
                self.ports.append(sock.getsockname()[1])
        except BaseException:
            for sock in self._listeners:
                sock.close()
            self._listeners.clear()
            selector.close()
            raise
        self._selector = selector
        net = partial(self._supervised, "network", self._net_forever)
        self._threads = [threading.Thread(target=net, name="pluto-net", daemon=True)]
        if self.realtime:
            sim = partial(self._supervised, "simulation", self._sim_forever)
            self._threads.append(threading.Thread(target=sim, name="pluto-sim", daemon=True))
        for thread in self._threads:
            thread.start()
        _log.info("serving %d virtual Plutos on %s ports %s", self.backend.n, self.host, self.ports)
        return self

    def stop(self) -> None:
        """Close every connection and listening socket, stop the threads."""
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._threads.clear()
        for sock in [*self._clients, *self._listeners]:
            sock.close()
        self._clients.clear()
        self._listeners.clear()
        if self._selector is not None:
            self._selector.close()
            self._selector = None

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until :meth:`stop` (True) or ``timeout_s`` passes (False)."""
        return self._stop.wait(timeout_s)

    @property
    def connections(self) -> int:
        """Open client connections."""
        return len(self._clients)

    @property
    def running(self) -> bool:
        """Every server thread is alive (False once one stopped, see :attr:`stopped_why`)."""
        return bool(self._threads) and all(t.is_alive() for t in self._threads)

    def _supervised(self, name: str, body: Callable[[], None]) -> None:
        """Run a server thread's ``body``; whatever ends it is logged and kept (``stopped_why``)."""
        why = "stopped"
        try:
            body()
        except Exception as err:  # logged with its traceback: a server must say why it stops
            why = f"failed: {type(err).__name__}: {err}"
            _log.exception("virtual Pluto %s thread failed", name)
        finally:
            self.stopped_why = self.stopped_why or f"{name} thread {why}"
            level = logging.INFO if self._stop.is_set() else logging.ERROR
            _log.log(level, "virtual Pluto server: %s thread %s", name, why)

    def _net_forever(self) -> None:
        selector = self._selector
        assert selector is not None
        while not self._stop.is_set():
            try:
                events = selector.select(timeout=0.05)
            except (OSError, ValueError) as err:
                if self._stop.is_set():
                    return
                raise RuntimeError(f"select failed: {err}") from err
            for key, _ in events:
                sock = key.fileobj
                assert isinstance(sock, socket.socket)
                if sock in self._listeners:
                    self._accept(sock, key.data)
                else:
                    self._serve(sock)

    def _accept(self, listener: socket.socket, index: int) -> None:
        try:
            conn, peer = listener.accept()
        except OSError:
            return
        conn.setblocking(False)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._clients[conn] = VirtualPluto(self.backend, index, self.identity)
        assert self._selector is not None
        self._selector.register(conn, selectors.EVENT_READ)
        self._peers[conn] = f"{peer[0]}:{peer[1]}"
        _log.info("drone %d: client %s connected", index, peer)
        if self.on_client is not None:
            self.on_client(index, self._peers[conn], True)

    def _drop(self, conn: socket.socket) -> None:
        if self._selector is not None:
            with contextlib.suppress(KeyError, ValueError):
                self._selector.unregister(conn)
        pluto = self._clients.pop(conn, None)
        peer = self._peers.pop(conn, "?")
        conn.close()
        if pluto is not None and self.on_client is not None:
            self.on_client(pluto.index, peer, False)

    def _serve(self, conn: socket.socket) -> None:
        pluto = self._clients.get(conn)
        if pluto is None:
            return
        try:
            data = conn.recv(4096)
        except BlockingIOError:
            return
        except OSError:
            self._drop(conn)
            return
        if not data:
            self._drop(conn)
            return
        if data.startswith(b"+++AT"):  # the ESP8266 bridge's own configuration command
            answer, restart = self.bridges[pluto.index].handle(data)
            with contextlib.suppress(OSError):
                conn.sendall(answer)
            if restart:
                _log.info("drone %d: Wi-Fi bridge restarts (mode changed)", pluto.index)
                self._drop(conn)
            return
        try:
            with self.lock:
                reply = pluto.handle(data)
        except Exception:  # one client's bad bytes must not stop the others
            _log.exception(
                "drone %d: failed to handle bytes from %s: dropping it",
                pluto.index,
                self._peers.get(conn, "?"),
            )
            self._drop(conn)
            return
        if reply:
            try:
                conn.sendall(reply)
            except OSError as err:
                _log.info(
                    "drone %d: client %s dropped: %s", pluto.index, self._peers.get(conn, "?"), err
                )
                self._drop(conn)

    def _sim_forever(self) -> None:
        t0 = time.monotonic() - self.backend.time_s
        while not self._stop.wait(0.002):
            target = time.monotonic() - t0
            with self.lock:
                behind = target - self.backend.time_s
                if behind > 0.25:  # we were suspended: do not replay the gap
                    t0 += behind - 0.25
                    target = time.monotonic() - t0
                self.backend.run_until(target)
